"""The engine: camera images in, a 3D :class:`~mocap.model.pose.Pose` out.

``Engine(rig, body, backgrounds).process({camera: image}) -> Pose``. Per frame:

1. each camera's :class:`~mocap.views.analyzer.ViewAnalyzer` turns its image into a
   :class:`~mocap.views.analyzer.ViewRecord` (silhouette, contour, Lv maxima, labelled
   features; the top camera also the arm-free region and its principal axis), guided
   by hints: the previous pose projected into that view;
2. the trunk and its facing (:mod:`mocap.fusion.trunk`, from the visual hull of
   :mod:`mocap.fusion.hull` or the paper's top view) place shoulders, hips and the head;
3. the views' candidates (:mod:`mocap.fusion.candidates`) are triangulated by consensus
   (:mod:`mocap.fusion.consensus`) in the views the paper's geometry selects
   (:mod:`mocap.fusion.selection`): the feet (:func:`mocap.fusion.legs.find_feet`) and the hands
   (:mod:`mocap.fusion.hands`);
4. the legs and arms are finished (:mod:`mocap.fusion.legs`: toe tips, elbows and knees on
   their circles, :mod:`mocap.fusion.limbs`), the legs in the analysis process when there is
   one (:mod:`mocap.engine.workers`).

Over a sequence, :meth:`Engine.track` gives the same poses faster: with the analysis
process, that process segments the next frame set (step 1 without the hints) while
this one labels and fuses the current one. Where step 1 runs is
:class:`mocap.engine.analysis.ViewAnalysis`'s.

Settings are :class:`mocap.engine.params.EngineParams`. The engine sees only images, the rig
and the body file. State across frames: the
analyzers' previous contour positions, the previous pose and its velocity, the facing
direction and which feet were lost.
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Iterator

import numpy as np

from mocap.engine import facing as facing_mod
from mocap.engine.analysis import ViewAnalysis
from mocap.engine.params import LIMB_METHODS, TRUNK_METHODS, EngineParams  # noqa: F401 (re-exported)
from mocap.engine.records import Diagnostics, rig_hints
from mocap.errors import InputError
from mocap.fusion import consensus, hull, identity, legs, limbs, selection, trunk
from mocap.fusion import hands as hands_mod
from mocap.fusion.hands import HANDS
from mocap.fusion.legs import FEET
from mocap.metrics import LIMB_CHAINS
from mocap.model.body import Body
from mocap.model.pose import JOINTS, Pose
from mocap.model.pose import J as JI
from mocap.model.rig import Rig
from mocap.views.analyzer import ViewRecord
from mocap.views.silhouette import SilhouetteParams

ARMS = ("l_elbow", "r_elbow", "l_hand", "r_hand")
"""The landmarks whose last positions say whether the chest's slices are clear of the arms
(:func:`mocap.fusion.trunk.chest_clear`)."""


class Engine:
    """The multi-view pose engine (thin state around the pure functions).

    Args:
        rig: the calibrated cameras; at least two side cameras, one top camera
            for the paper's method (without it, facing is kept from the last frames).
        body: the person's dimensions.
        backgrounds: camera name -> (H, W, 3) uint8 BGR image of the empty scene.
    """

    def __init__(
        self,
        rig: Rig,
        body: Body,
        backgrounds: dict[str, np.ndarray],
        params: EngineParams | None = None,
        silhouette_params: SilhouetteParams | None = None,
    ) -> None:
        self.rig, self.body = rig, body
        self.params = params or EngineParams()
        missing = [c.name for c in rig if c.name not in backgrounds]
        if missing:
            raise InputError(f"Engine: no background image for cameras {missing}")
        for cam in rig:
            bg = backgrounds[cam.name]
            if bg.shape[:2] != (cam.size[1], cam.size[0]):
                raise InputError(
                    f"Engine: background of camera '{cam.name}' is {bg.shape[1]}x"
                    f"{bg.shape[0]}, the rig says size {cam.size[0]}x{cam.size[1]}"
                )
        sides = rig.by_role("side")
        if len(sides) < 2:
            raise InputError("Engine: the rig needs at least two side cameras")
        tops = rig.by_role("top")
        self.top = tops[0] if tops else None
        self.views = ViewAnalysis(rig, body, backgrounds, self.params.processes,
                                  self.params.threads, silhouette_params,
                                  self.params.floor_test,
                                  2 if self.params.shadow_verdicts else 0)
        prm = self.params
        self.miss_shares = ((prm.hull_miss_share, prm.hull_retry_share)
                            if prm.hull_retry_share > prm.hull_miss_share
                            else (prm.hull_miss_share,))
        arc = np.mean([c.center for c in sides], axis=0)
        self.arc_direction = selection.horizontal(arc)  # the initial pose faces the arc
        self.previous: np.ndarray | None = None  # (14, 3)
        self.velocity = np.zeros((len(JOINTS), 3))  # metres per frame, for priors
        self.facing = self.arc_direction.copy()
        self.trunk_up: np.ndarray | None = None  # (3,) the last frame's trunk axis
        self.feet = facing_mod.FeetFacing(self.params)  # the feet's word on the facing
        self.facing_filter = facing_mod.FacingTrack()  # the facing and its turn, filtered
        self.facing_filter.start(self.facing)
        wide = self.params.identity_wide_feet
        self.identity = identity.IdentityCheck(
            self.params.identity_frames,
            {} if wide is None else {"feet": (wide, self.params.identity_wide_frames)})
        self.missed = 0
        self.unseen = 0  # frames in a row with nobody in two side views
        self.frame = 0
        self.feet_lost = (False, False)  # per foot: not found in the last frame
        self.seen = identity.Sightings(len(JOINTS))  # each landmark's last sighting and step
        # which views' skin blobs to believe: the person's and the room's, kept over resets
        self.skin = (hands_mod.SkinTrust(prm.skin_trust, prm.skin_explain)
                     if prm.skin_trust > 0 else None)
        self.diagnostics = Diagnostics()

    def reset(self) -> None:
        """Forget the track; the next frame re-initialises from the initial pose."""
        self.previous = None
        self.trunk_up = None
        self.velocity = np.zeros((len(JOINTS), 3))
        self.seen = identity.Sightings(len(JOINTS))
        self.missed = 0
        self.identity.reset()
        self.views.reset()

    def close(self) -> None:
        """Stop the analysis process and threads, if any (the engine is then unusable)."""
        self.views.close()

    def __enter__(self) -> Engine:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # --- per frame ----------------------------------------------------------------

    def _hints(self) -> dict[str, dict]:
        """The previous pose projected into every view (none before the first pose)."""
        return {} if self.previous is None else rig_hints(self.rig, self.previous)

    def _trunk_start(self, mid_hip: np.ndarray | None = None) -> np.ndarray | None:
        """Where the hull's trunk search starts: the last torso, else above the
        centroids' mid-hip (None when neither is known)."""
        start = self.previous[JI["torso"]] if self.previous is not None else None
        if start is not None and np.all(np.isfinite(start)):
            return start
        if mid_hip is None or not np.all(np.isfinite(mid_hip)):
            return None
        return mid_hip + self.body.shoulder_height * selection.UP

    def _grid(self) -> tuple | None:
        """The trunk grid's ``(start, radius)`` for the analysis to sample (the last
        torso), or None."""
        start = self._trunk_start() if self.params.trunk == "hull" else None
        return None if start is None else (start, self._trunk_radius())

    def analyze(self, frames: dict[str, np.ndarray | None]) -> dict[str, ViewRecord]:
        """Per-camera analysis (the paper's HPM/TPM) of one synchronised frame set
        (:class:`mocap.engine.analysis.ViewAnalysis`).

        Each camera's step is independent; the hints are the previous pose projected,
        so it runs as well in a process of its own on another machine (a camera
        node, with :func:`rig_hints`). With the analysis process, the silhouettes are
        also sampled on the trunk's hull grid (where the last torso was), which
        :meth:`fuse` then needs only to combine.
        """
        self.views.check_frames(frames)
        return self.views.analyze(frames, self._hints(), self._grid())

    def start_sequence(self) -> None:
        """Start now what :meth:`track` starts at its first frame set (with
        ``processes=2``, the segmenting process: about half a second), so that a live
        loop's clock does not pay for it."""
        if self.params.processes != 1:
            self.views.start_segmenting()

    def track(self, frame_sets: Iterable[dict[str, np.ndarray | None]]
              ) -> Iterator[tuple[dict[str, np.ndarray | None], Pose]]:
        """Poses of a sequence of frame sets: yields ``(frames, pose)`` per frame set,
        ``self.diagnostics`` describing the pose while it is yielded.

        The poses are :meth:`process`'s, frame by frame. With the analysis process
        (``processes=2``), that process segments every view of the next frame set
        (the floor test, silhouettes and contours: the images' part of the analysis)
        while this one finishes, labels and fuses the current one, so a sequence goes
        faster than frame sets one at a time; from the first call on, :meth:`process`
        uses that process too (an engine that already processed frames one at a time
        goes on with fresh silhouette trackers). The frame sets are read one ahead.
        """
        if self.params.processes == 1:
            for frames in frame_sets:
                yield frames, self.process(frames)
            return
        views = self.views
        views.start_segmenting()
        sets = iter(frame_sets)
        frames = next(sets, None)
        if frames is None:
            return
        views.check_frames(frames)
        views.restart()
        views.submit(frames)
        while frames is not None:
            following, refused = next(sets, None), None
            if following is not None:
                try:
                    views.check_frames(following)
                except ValueError as e:  # this frame set's pose first, then the error
                    following, refused = None, e
            records = views.segmented(following, self._hints(), frames)
            pose = self.fuse(records)
            yield frames, pose
            if refused is not None:
                raise refused
            frames = following

    def _trunk_radius(self) -> float:
        return self.params.trunk_radius * self.body.shoulder_height

    def _chest_band(self) -> tuple[float, float] | None:
        """The chest's slices, (low, high) metres over the trunk's centre, or None
        (``facing_chest``)."""
        band = self.params.facing_chest
        return None if band is None else (band[0] * self.body.shoulder_height,
                                          band[1] * self.body.shoulder_height)

    def process(self, frames: dict[str, np.ndarray | None], t: float | None = None) -> Pose:
        """Estimate the pose from one synchronised set of frames.

        Args:
            frames: camera name -> (H, W, 3) uint8 BGR image, or None for a camera
                that delivered nothing (fused from the others).
            t: the frame's time, seconds (default: frame index / rig fps).
        Returns:
            the Pose; all NaN when no person is seen. ``self.diagnostics`` describes it.
        """
        return self.fuse(self.analyze(frames), t)

    def fuse(self, records: dict[str, ViewRecord], t: float | None = None) -> Pose:
        """3D fusion and limbs (the paper's 3DPM) from the per-camera records."""
        t = self.frame / self.rig.fps if t is None else t
        diag = Diagnostics(records=records)
        for rec in records.values():
            for k, v in rec.timings.items():
                diag.timings[k] = diag.timings.get(k, 0.0) + v
        t0 = time.perf_counter()
        positions, conf = self._fuse(diag)
        diag.timings["fusion"] = time.perf_counter() - t0 - diag.timings.get("limbs", 0.0)
        pose = Pose(positions, conf, t=t, frame=self.frame)
        diag.not_visible = [n for n, ok in zip(JOINTS, pose.known, strict=True) if not ok]
        self.frame += 1
        self.diagnostics = diag
        return pose

    def _check_identity(self, pos, conf, diag, pair: str, names, roots, reach, left,
                        also=()) -> None:
        """Swap a pair's labels back (``pos``, ``conf``, the views; ``also``: the pair
        that goes with them, the knees with the feet) when
        :class:`mocap.fusion.identity.IdentityCheck` says so."""
        idx = [JI[n] for n in names]
        margin = (self.params.identity_margin_feet if pair == "feet"
                  else self.params.identity_margin)
        if self.identity.check(pair, pos[idx], roots, left, reach, margin):
            identity.swap_labels(pos, conf, diag.views, names, idx, [JI[n] for n in also])
            diag.swapped.append(pair)

    def _coasted(self, names, priors, lost) -> tuple[tuple, tuple]:
        """``priors`` with each of ``names`` lost last frame (``lost``) sought where
        its last step carries it (:meth:`mocap.fusion.identity.Sightings.coast`), and
        which of them still have no prior (never seen)."""
        coast = [self.seen.coast(JI[n], self.params.coast_reach) if gone else None
                 for n, gone in zip(names, lost, strict=True)]
        return (tuple(p if c is None else c for p, c in zip(priors, coast, strict=True)),
                tuple(gone and c is None for gone, c in zip(lost, coast, strict=True)))

    @property
    def facing_assumed(self) -> bool:
        """Whether the facing is still the arc's guess
        (:class:`mocap.engine.facing.FeetFacing`)."""
        return self.feet.assumed

    def _facing_from_feet(self, found, records, mid_hip: np.ndarray,
                          diag: Diagnostics) -> None:
        """The feet's word on the facing (:meth:`mocap.engine.facing.FeetFacing.step`).
        A track already under way whose first facing from the feet is the other way,
        or that the feet turn back, starts again."""
        toes, what = self.feet.step(self.rig, found, [records[n].mask for n in found],
                                    mid_hip, self.facing, self.frame)
        if what == facing_mod.SHOES:
            self.facing_filter.signed(toes)
            return
        if what is not None:
            self.facing_filter.start(toes)
        if what == facing_mod.FROM_FEET and toes @ self.facing < 0 and \
                self.previous is not None:
            self.previous = None
            self.velocity = np.zeros_like(self.velocity)
        elif what == facing_mod.TURNED:
            self.reset()
            diag.swapped.append("facing")
        self.facing = toes

    def _update_facing(self, fit, top_rec, diag: Diagnostics) -> None:
        """The facing after this frame's shoulder line (the hull's, else the top
        view's): from :attr:`facing_filter` (``facing_track``), else the line blended
        into the last facing with the sign nearer it. A filtered facing that turns more
        than ``facing_flip_angle`` in one frame has turned the track round: it starts
        again."""
        prm = self.params
        if fit is not None:
            band = self._chest_band()
            arms = (self.previous[[JI[n] for n in ARMS]] if self.previous is not None
                    else None)
            chest = band is not None and trunk.chest_clear(fit, arms, band[0],
                                                           prm.facing_upright)
            line = trunk.hull_line(fit, prm.flat_below, prm.facing_widths, chest)
        elif top_rec is not None:
            line = trunk.top_line(self.top, top_rec, self.body, prm.round_below)
        else:
            line = None
        if not prm.facing_track:
            self.facing = trunk.continued(self.facing, line)
            return
        if line is not None:
            self.facing_filter.line(*line)
        before, self.facing = self.facing, self.facing_filter.facing()
        if self.facing @ before < np.cos(np.radians(prm.facing_flip_angle)):
            self.reset()
            diag.swapped.append("facing")

    def _check_head_width(self, found, records, fit, pos, conf, diag: Diagnostics) -> None:
        """A head top on a section narrower than a head's is a raised hand or nothing:
        of the hull's head-wide tops near where the trunk expects the head, the one
        nearest the rejected top is the head, where it is nearer that expectation than
        the rejected one (a kick's leg raised beside the head is as wide as a head;
        ``EngineParams.head_width``)."""
        body, prm = self.body, self.params
        masks = [records[n].mask for n in found]
        misses = hull.misses_allowed(len(found), prm.hull_miss_share)
        least = prm.head_width * body.head_size ** 2
        if trunk.head_section(self.rig, found, masks, pos[JI["head"]], misses=misses) >= least:
            return
        expected, radius = trunk.head_reach(body, None, fit, prm.head_radius)
        top = trunk.wide_head(self.rig, found, masks, expected, radius, least,
                              near=pos[JI["head"]], misses=misses)
        if top is not None and np.linalg.norm(top - expected) < \
                np.linalg.norm(pos[JI["head"]] - expected):
            pos[JI["head"]], conf[JI["head"]] = top, 0.6
            diag.views["head"] = ["hull"]
            diag.head_widened = True

    def _fuse(self, diag: Diagnostics) -> tuple[np.ndarray, np.ndarray]:
        rig, body, prm = self.rig, self.body, self.params
        records = diag.records
        pos = np.full((len(JOINTS), 3), np.nan)
        conf = np.zeros(len(JOINTS))
        side_found = [c.name for c in rig.by_role("side")
                      if c.name in records and records[c.name].found]
        if len(side_found) < 2:
            diag.lost = True
            self.reset()
            self.unseen += 1
            return pos, conf
        if self.unseen >= prm.facing_reset_after:
            # nobody in view for a while: the facing from before is stale; the person
            # is taken to come back facing the arc, as they stood in the initial pose
            self.facing = self.arc_direction.copy()
            self.feet.guess(self.frame)
            self.facing_filter.start(self.facing)
        self.unseen = 0
        if prm.facing_track:
            self.facing_filter.predict()
        found = [c.name for c in rig if c.name in records and records[c.name].found]
        prev = self.previous
        top_rec = records.get(self.top.name) if self.top is not None else None
        if top_rec is not None and not top_rec.found:
            top_rec = None

        def put(name, r, c=1.0):
            if r is not None:
                pos[JI[name]] = r[0]
                conf[JI[name]] = c * min(1.0, 0.4 + 0.2 * len(r[2])) / (1.0 + r[1] / 4.0)
                diag.views[name] = sorted(r[2])
            return r

        def priors_of(names):
            return tuple(prev[JI[f]] + self.velocity[JI[f]] if prev is not None else None
                         for f in names)

        def centroids_mid_hip():
            """The silhouette centroid (the paper's torso point) lies at the pelvis: the
            mid-hip, measured; all side views' centroid rays, linear triangulation."""
            px = np.full((len(rig), 1, 2), np.nan)
            for i, cam in enumerate(rig):
                if cam.name in side_found:
                    px[i, 0] = records[cam.name].centroid
            return rig.triangulate(px)[0][0]

        # (two side views saw the person: their centroids triangulate, so the hull's
        # search has a start even without a last torso)
        start, mid_hip = self._trunk_start(), None
        if start is None or prm.trunk != "hull":
            mid_hip = centroids_mid_hip()
            start = start if start is not None else self._trunk_start(mid_hip)
        trunk_fit = None
        if prm.trunk == "hull" and start is not None:
            t0 = time.perf_counter()
            trunk_fit = hull.find_trunk(rig, found, [records[n].mask for n in found],
                                        start, self._trunk_radius(),
                                        known=self.views.known_hull(start, records),
                                        miss_share=self.miss_shares,
                                        prior_up=self.trunk_up,
                                        min_elongation=prm.trunk_elongation,
                                        widths=prm.facing_widths, chest=self._chest_band(),
                                        chest_upright=prm.facing_upright)
            diag.timings["hull"] = time.perf_counter() - t0 + self.views.hull_time
        self.views.hull_part, self.views.hull_time = None, 0.0
        if trunk_fit is None and mid_hip is None:
            mid_hip = centroids_mid_hip()
        if trunk_fit is not None:
            mid_hip = trunk_fit.centre - trunk_fit.up * body.shoulder_height
        if np.all(np.isfinite(mid_hip)):
            self._facing_from_feet(found, records, mid_hip, diag)
        self._update_facing(trunk_fit, top_rec, diag)
        facing = self.facing
        diag.facing_deg = float(np.degrees(np.arctan2(facing[1], facing[0])))
        choice = selection.select_views(rig, mid_hip, facing, side_found)
        diag.front, diag.side = choice.front, choice.side
        put("head", trunk.find_head(
            rig, records, side_found, prev[JI["head"]] if prev is not None else None,
            prm.max_stereo_error, trunk.head_reach(body, mid_hip, trunk_fit, prm.head_radius),
            (mid_hip[2] + 0.1, 2.6)))
        if trunk_fit is not None and trunk_fit.top is not None and \
                len(diag.views.get("head", ())) < 2:
            # no contour maximum at the head (arms raised around it): the hull's top
            pos[JI["head"]], conf[JI["head"]] = trunk_fit.top, 0.4
            diag.views["head"] = ["hull"]
        seen_by = diag.views.get("head", [])
        if trunk_fit is not None and prm.head_above > 0 and (
                len(seen_by) < 3 or any(records[n].own_top is not None for n in side_found)):
            # (fewer than three views, or the hull's top; or views whose head and
            # shoulders joined across a band): the hull may have lost its top (a shirt
            # of the wall's colour)
            r = trunk.head_above_hull(
                rig, records, side_found, trunk_fit, body, prm.max_stereo_error,
                (mid_hip[2] + 0.1, 2.6), prm.head_above, prm.head_gap,
                prm.head_lost_views, prm.head_lost_drop)
            if r is not None:  # (three views or more: more than found it before)
                put("head", r, 0.8)
                diag.head_above_hull = True
        if trunk_fit is not None and prm.head_width > 0 and not diag.head_above_hull and \
                np.all(np.isfinite(pos[JI["head"]])):
            self._check_head_width(found, records, trunk_fit, pos, conf, diag)
        head = pos[JI["head"]]
        if np.all(np.isfinite(mid_hip)):
            if diag.head_above_hull:  # (the hull's axis is the hips' alone)
                mid_hip, mid_sh, up = trunk.trunk_to_head(trunk_fit.centre, head, body)
            elif trunk_fit is not None:
                mid_hip, mid_sh, up = trunk.hull_trunk(trunk_fit, body, head,
                                                       prm.trunk_from_head, prm.trunk_slack)
            else:
                mid_hip, mid_sh, up = trunk.paper_trunk(self.top, top_rec, body, mid_hip, head)
            self.trunk_up = up if trunk_fit is not None else None
            c_trunk = 0.9 if trunk_fit is not None else (
                0.8 if np.all(np.isfinite(head)) else 0.5)
            for n, p in trunk.place_trunk(mid_hip, mid_sh, up, facing, body).items():
                pos[JI[n]], conf[JI[n]] = p, c_trunk
        # feet from the pooled foot candidates, ordered left/right across the facing;
        # a foot just found again has a stale prior
        shoulders = pos[[JI["l_shoulder"], JI["r_shoulder"]]]
        feet_priors, stale = priors_of(FEET), self.feet_lost
        if prm.coast_feet:
            feet_priors, stale = self._coasted(FEET, feet_priors, stale)
        feet = legs.find_feet(rig, body, records, side_found, pos[[JI["l_hip"], JI["r_hip"]]],
                              shoulders, mid_hip, facing, feet_priors, stale, prm)
        feet = [put(f, r, c) for f, (r, c) in zip(FEET, feet, strict=True)]
        self.feet_lost = tuple(r is None for r in feet)
        # the legs are finished (knees on their circles, toe tips) while the hands are
        # found: in the analysis process when there is one. The knees are searched
        # from the toe tips (EngineParams.knees_from_toes; else from the contour's
        # foot points); the foot landmark is the toe tip.
        feet_idx = [JI["l_foot"], JI["r_foot"]]
        job = {
            "found": found, "pos": pos.copy(), "previous": prev, "facing": self.facing,
            "method": prm.limb_method, "ankle": (prm.ankle_turns, prm.ankle_cost),
            "shin": prm.knee_shin, "knees_from_toes": prm.knees_from_toes,
            "knee_plateau": prm.knee_plateau, "knee_anchor": prm.knee_anchor,
            "views": (diag.views.get("l_foot", []), diag.views.get("r_foot", [])),
            "side": side_found,
            "floor": side_found + ([self.top.name] if top_rec is not None else []),
            "search_px": prm.toe_search_px, "max_move": prm.toe_max_move,
            "toe_floor": prm.toe_floor,
        }
        t_legs = time.perf_counter()
        sils = limbs.SilhouetteSet(rig, found, [records[n].mask for n in found])
        worker = self.views.worker
        if worker is not None:
            worker.submit_legs(job, {n: records[n].mask for n in found
                                     if n in self.views.analyzers})
            legs_out = None
        else:
            legs_out = legs.finish_legs(rig, body, {n: records[n].mask for n in found}, job,
                                        sils)
        t_legs = time.perf_counter() - t_legs
        hand_views = side_found + ([self.top.name] if top_rec is not None else [])
        facing_px, limit = hands_mod.rule_line(self.top, top_rec, body, mid_hip, facing,
                                               prm.hand_rule_width)
        hand_priors = priors_of(HANDS)
        if prm.coast_hands:
            hand_priors, _ = self._coasted(HANDS, hand_priors,
                                           [self.seen.unseen[JI[h]] > 0 for h in HANDS])
        found_hands = hands_mod.find_hands(
            rig, body, {n: records[n] for n in hand_views}, self.top, top_rec, side_found,
            sils, shoulders, pos[feet_idx], hand_priors, facing, choice.side,
            (facing_px, limit), prm, self.skin)
        if self.skin is not None:
            diag.skin_believed = tuple(sorted(self.skin.believed(hand_views)))
        hands = [put(hand, r, consensus.pair_confidence(r))
                 for hand, r in zip(HANDS, found_hands, strict=True)]
        left = selection.left_of(facing)
        self._check_identity(pos, conf, diag, "hands", HANDS, shoulders,
                             hands_mod.arm_reach(body)[0], left)
        for hand, r in zip(HANDS, hands, strict=True):
            # the paper's hand rule decides which pair should see the hand ...
            tip = top_rec.features.get(hand) if top_rec is not None else None
            rule = "front"
            if tip is not None and facing_px is not None and \
                    selection.hand_to_facing_line(top_rec, tip, facing_px) < limit:
                rule = "top+side"
            # ... and the consensus takes every view that agrees
            mode = "none"
            if r is not None:
                mode = ("front" if self.top is None or self.top.name not in r[2] else
                        "top (hull)" if len(r[2]) == 1 else "top+side") + f" (rule: {rule})"
            diag.hand_mode[hand] = mode
        # tracking state
        seen = np.all(np.isfinite(head)) or trunk_fit is not None
        self.missed = 0 if seen else self.missed + 1
        t0 = time.perf_counter()
        joints = {k: legs.limb_joint(k, body, pos, prev, self.facing, prm.limb_method, sils,
                                     view_floor=prm.elbow_view_floor,
                                     views_below=prm.elbow_views_below,
                                     plateau=prm.elbow_plateau,
                                     anchor_weight=prm.elbow_anchor)
                  for k in legs.ELBOWS}
        if legs_out is None:
            legs_out = worker.collect_legs()
        joints.update(legs_out["knees"])
        pos[feet_idx] = legs_out["feet"]
        for k, got in joints.items():
            if got is None:
                continue
            joint, root, tip = LIMB_CHAINS[k][:3]
            pos[JI[joint]], diag.ik[k] = got[0], got[2]
            conf[JI[joint]] = got[1] * min(conf[JI[root]], conf[JI[tip]]) ** 0.5
        self._check_identity(pos, conf, diag, "feet", FEET, pos[[JI["l_hip"], JI["r_hip"]]],
                             1.1 * (body.thigh + body.shank), left, ("l_knee", "r_knee"))
        diag.timings["limbs"] = time.perf_counter() - t0 + t_legs
        if self.missed >= prm.lost_after:
            diag.lost = True
            self.reset()
        else:
            self.seen.update(pos)
            merged = pos.copy()
            if prev is not None:
                bad = ~np.all(np.isfinite(merged), axis=1)
                merged[bad] = prev[bad]
                step = merged - prev
                ok = np.all(np.isfinite(step), axis=1) & ~bad
                # constant velocity, damped and capped (a wrong frame must not fling
                # the next prior far away)
                step = np.clip(np.where(ok[:, None], step, 0.0), -0.3, 0.3)
                self.velocity = prm.velocity_damping * step
            self.previous = merged
        return pos, conf
