"""The engine: camera images in, a 3D :class:`~mocap.pose.Pose` out.

``Engine(rig, body, backgrounds).process({camera: image}) -> Pose``. Per frame:

1. each camera's :class:`~mocap.views.ViewAnalyzer` turns its image into a
   :class:`~mocap.views.ViewRecord` (silhouette, contour, Lv maxima, labelled
   features; the top camera also the arm-free region and its principal axis), guided
   by hints: the previous pose projected into that view;
2. the trunk and its facing (:mod:`mocap.trunk`, from the visual hull of
   :mod:`mocap.hull` or the paper's top view) place shoulders, hips and the head;
3. the views' candidates (:mod:`mocap.candidates`) are triangulated by consensus
   (:mod:`mocap.consensus`) in the views the paper's geometry selects
   (:mod:`mocap.fusion`): the feet (:func:`mocap.legs.find_feet`) and the hands
   (:mod:`mocap.hands`);
4. the legs and arms are finished (:mod:`mocap.legs`: toe tips, elbows and knees on
   their circles, :mod:`mocap.limbs`), the legs in the analysis process when there is
   one (:mod:`mocap.workers`).

Over a sequence, :meth:`Engine.track` gives the same poses faster: with the analysis
process, that process segments the next frame set (step 1 without the hints) while
this one labels and fuses the current one (:class:`mocap.workers.SegmentWorker`).

Settings are :class:`mocap.params.EngineParams`. The engine sees only images, the rig
and the body file. State across frames: the
analyzers' previous contour positions, the previous pose and its velocity, the facing
direction and which feet were lost.
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Iterator
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from mocap import consensus, fusion, hull, legs, limbs, trunk
from mocap import hands as hands_mod
from mocap.body import Body
from mocap.hands import HANDS
from mocap.legs import FEET
from mocap.metrics import LIMB_CHAINS
from mocap.params import LIMB_METHODS, TRUNK_METHODS, EngineParams  # noqa: F401 (re-exported)
from mocap.pose import JOINTS, Pose
from mocap.pose import J as JI
from mocap.rig import Rig
from mocap.silhouette import Background, SilhouetteParams
from mocap.views import SIDE_FEATURES, TOP_FEATURES, ViewAnalyzer, ViewRecord
from mocap.workers import SegmentWorker, ViewWorker


@dataclass
class Diagnostics:
    """What the engine saw and decided in one frame.

    Attributes:
        records: per-camera 2D results.
        front, side: the cameras chosen for stereo.
        facing_deg: facing direction, degrees from world +X towards +Y.
        hand_mode: per hand, ``"front"``, ``"top+side"``, ``"top (hull)"`` (the top view
            alone, down to the silhouettes' hull) or ``"none"``, with the paper's rule.
        not_visible: landmark names that could not be estimated this frame.
        lost: tracking lost (person absent or features inconsistent); the engine
            re-initialises from the initial-pose assumption.
        ik: (4, 3) float64 elbows and knees by analytic IK (the baseline), world metres.
        views: landmark -> the cameras whose observations were used for it.
        timings: stage -> seconds.
    """

    records: dict[str, ViewRecord] = field(default_factory=dict)
    front: tuple[str, ...] = ()
    side: str | None = None
    facing_deg: float = float("nan")
    hand_mode: dict[str, str] = field(default_factory=dict)
    not_visible: list[str] = field(default_factory=list)
    lost: bool = False
    ik: np.ndarray = field(default_factory=lambda: np.full((4, 3), np.nan))
    views: dict[str, list[str]] = field(default_factory=dict)
    timings: dict[str, float] = field(default_factory=dict)


TOP_COST = 0.6  # the top view's analysis against a side view's (measured: 1.7 vs 2.7 ms)


def child_share(sides, top) -> list[str]:
    """The cameras the analysis process takes: the top one and every other side camera,
    as many as keep its share of the analysis (by :data:`TOP_COST`) at half or less --
    the calling process has the fusion to do after its own share."""
    mine = ([top] if top is not None else []) + list(sides[0::2])
    cost = {c.name: TOP_COST if c is top else 1.0 for c in [*sides, top] if c is not None}
    half = sum(cost.values()) / 2
    while len(mine) > 1 and sum(cost[c.name] for c in mine) > half:
        mine.pop()
    return [c.name for c in mine]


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
            raise ValueError(f"Engine: no background image for cameras {missing}")
        for cam in rig:
            bg = backgrounds[cam.name]
            if bg.shape[:2] != (cam.size[1], cam.size[0]):
                raise ValueError(
                    f"Engine: background of camera '{cam.name}' is {bg.shape[1]}x"
                    f"{bg.shape[0]}, the rig says size {cam.size[0]}x{cam.size[1]}"
                )
        sides = rig.by_role("side")
        if len(sides) < 2:
            raise ValueError("Engine: the rig needs at least two side cameras")
        tops = rig.by_role("top")
        self.top = tops[0] if tops else None
        # the analysis process's cameras (see below) are analysed there only
        theirs = child_share(sides, self.top) if self.params.processes > 1 else []
        self.analyzers = {
            cam.name: ViewAnalyzer(cam.name, cam.role, Background.from_plate(
                backgrounds[cam.name]), silhouette_params)
            for cam in rig if cam.name not in theirs}
        arc = np.mean([c.center for c in sides], axis=0)
        self.arc_direction = fusion.horizontal(arc)  # the initial pose faces the arc
        self.previous: np.ndarray | None = None  # (14, 3)
        self.velocity = np.zeros((len(JOINTS), 3))  # metres per frame, for priors
        self.facing = self.arc_direction.copy()
        self.missed = 0
        self.frame = 0
        self.feet_lost = (False, False)  # per foot: not found in the last frame
        self.diagnostics = Diagnostics()
        # (start, {camera: mask}, slices[, trunk]) sampled (and searched) by analyze()
        self._hull_part = None
        self._hull_time = 0.0
        # the views are independent (the paper ran one PC per camera): analyse them on
        # a few threads; OpenCV and numpy release the GIL in the heavy parts
        # (with the analysis process below the calling thread does its share alone:
        # threads beside it only crowd the two cores, measured 0.3-0.5 ms a frame slower)
        self._pool = (ThreadPoolExecutor(self.params.threads)
                      if self.params.threads > 1 and self.params.processes == 1 else None)
        # ... or half the cameras in a child process (the lock does not bind it)
        self._worker = (ViewWorker(rig, body, theirs, backgrounds, silhouette_params)
                        if theirs else None)
        # ... or, for a sequence (track), every camera's segmenting there, a frame ahead
        self._segmenter: SegmentWorker | None = None
        self._segmenting_ahead = False  # the next frame set is with the segmenter
        self._share_ahead: np.ndarray | None = None  # its hull share asked around this
        self._plates, self._silhouette_params = backgrounds, silhouette_params

    def reset(self) -> None:
        """Forget the track; the next frame re-initialises from the initial pose."""
        self.previous = None
        self.velocity = np.zeros((len(JOINTS), 3))
        self.missed = 0
        for a in self.analyzers.values():
            a.previous = {}
        if self._worker is not None:
            self._worker.reset()

    def close(self) -> None:
        """Stop the analysis process and threads, if any (the engine is then unusable)."""
        if self._worker is not None:
            self._worker.close()
            self._worker = None
        if self._segmenter is not None:
            self._segmenter.close()
            self._segmenter = None
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None

    def __enter__(self) -> Engine:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # --- per frame ----------------------------------------------------------------

    def _hints(self) -> dict[str, dict]:
        """The previous pose projected into every view (none before the first pose)."""
        if self.previous is None:
            return {}
        # all views in one projection (what view_hints does camera by camera)
        px = self.rig.project(self.previous[[JI[n] for n in SIDE_FEATURES]])  # (C, 5, 2)
        out = {}
        for cam, p in zip(self.rig, px, strict=True):
            names = TOP_FEATURES if cam.role == "top" else SIDE_FEATURES
            out[cam.name] = {n: q if np.all(np.isfinite(q)) else None
                             for n, q in zip(SIDE_FEATURES, p, strict=True) if n in names}
        return out

    def _trunk_start(self, mid_hip: np.ndarray | None = None) -> np.ndarray | None:
        """Where the hull's trunk search starts: the last torso, else above the
        centroids' mid-hip (None when neither is known)."""
        start = self.previous[JI["torso"]] if self.previous is not None else None
        if start is not None and np.all(np.isfinite(start)):
            return start
        if mid_hip is None or not np.all(np.isfinite(mid_hip)):
            return None
        return mid_hip + self.body.shoulder_height * fusion.UP

    def _check_frames(self, frames: dict[str, np.ndarray | None]) -> None:
        for cam in self.rig:
            img = frames.get(cam.name)
            if img is not None and (img.dtype != np.uint8 or img.shape != (*cam.size[::-1], 3)):
                raise ValueError(f"Engine: frame of camera '{cam.name}': expected a "
                                 f"({cam.size[1]}, {cam.size[0]}, 3) uint8 BGR image, got "
                                 f"{img.dtype} of shape {img.shape}")

    def analyze(self, frames: dict[str, np.ndarray | None]) -> dict[str, ViewRecord]:
        """Per-camera analysis (the paper's HPM/TPM) of one synchronised frame set.

        Each camera's step is independent; the hints are the previous pose projected,
        so this could run in another process (see :mod:`app.distributed`). With the
        analysis process, each process also samples its views' silhouettes on the
        trunk's hull grid (where the last torso was), which :meth:`fuse` then needs
        only to combine.
        """
        self._check_frames(frames)
        if self._segmenter is not None:
            self._restart_segmenter()
            self._segmenter.submit(frames)
            return self._segmented(None)
        hints = self._hints()
        self._hull_part, self._hull_time = None, 0.0
        start = self._trunk_start() if self.params.trunk == "hull" else None
        grid = None if start is None else (start, self._trunk_radius())
        if self._worker is not None:
            self._worker.submit(frames, hints, grid)
        todo = [(c.name, frames.get(c.name)) for c in self.rig
                if c.name in self.analyzers and frames.get(c.name) is not None]

        def one(item):
            name, img = item
            return name, self.analyzers[name].analyze(img, hints.get(name))

        out = dict(map(one, todo)) if self._pool is None else dict(self._pool.map(one, todo))
        if self._worker is None:
            return out
        part = None
        if grid is not None:
            t0 = time.perf_counter()
            part = hull.trunk_share(self.rig, {n: r.mask for n, r in out.items() if r.found},
                                    grid)
            self._hull_time = time.perf_counter() - t0
        theirs, their_part = self._worker.collect()
        out.update(theirs)
        if part is not None and their_part is not None:
            self._hull_part = (start, {n: out[n].mask for n in part[0] + their_part[0]},
                               part[1] & their_part[1])
        return {c.name: out[c.name] for c in self.rig if c.name in out}

    def _restart_segmenter(self) -> None:
        """Before a frame set that starts anew: drop what the segmenting process still
        owes a sequence left half way (a frame set read ahead, a share asked ahead)."""
        self._segmenter.drain()
        self._share_ahead = None

    def _segmented(self, following: dict[str, np.ndarray | None] | None
                   ) -> dict[str, ViewRecord]:
        """:meth:`analyze` with the segmenting process: collect the frame set it was
        handed, hand it ``following`` (the next frame set, if any, to segment while
        this one is labelled and fused), have it sample these silhouettes on the
        trunk's grid (unless it was asked to already, mid-fusion of the last frame set,
        around the torso the grid now starts from), and label the records here."""
        seg = self._segmenter
        records = seg.collect()
        hints = self._hints()
        self._hull_part, self._hull_time = None, 0.0
        start = self._trunk_start() if self.params.trunk == "hull" else None
        asked = self._share_ahead
        self._share_ahead = None
        if asked is not None and (start is None or not np.array_equal(asked, start)):
            seg.collect_share()  # asked around another start: of no use
            asked = None
        if start is not None and asked is None:
            seg.submit_share([n for n, r in records.items() if r.found],
                             (start, self._trunk_radius()))
        if following is not None:
            seg.submit(following)
        for name, rec in records.items():
            self.analyzers[name].label(rec, hints.get(name))
        if start is not None:
            names, slices, found_trunk = seg.collect_share()
            self._hull_part = (start, {n: records[n].mask for n in names}, slices,
                               found_trunk)
        return {c.name: records[c.name] for c in self.rig if c.name in records}

    def _ask_share_ahead(self, torso: np.ndarray, prev: np.ndarray | None) -> None:
        """Mid-fusion, with the next frame set handed to the segmenting process: its
        trunk grid will start from this torso (else the last one, as the pose kept
        gets it), so have that process sample its silhouettes there as soon as it has
        them (:meth:`_segmented` checks the start)."""
        start = torso if np.all(np.isfinite(torso)) else (
            prev[JI["torso"]] if prev is not None else None)
        if start is None or not np.all(np.isfinite(start)):
            return
        self._share_ahead = np.array(start, dtype=np.float64)
        self._segmenter.submit_share(None, (self._share_ahead, self._trunk_radius()))

    def track(self, frame_sets: Iterable[dict[str, np.ndarray | None]]
              ) -> Iterator[tuple[dict[str, np.ndarray | None], Pose]]:
        """Poses of a sequence of frame sets: yields ``(frames, pose)`` per frame set,
        ``self.diagnostics`` describing the pose while it is yielded.

        The poses are :meth:`process`'s, frame by frame. With the analysis process
        (``processes=2``), that process segments every view of the next frame set
        (silhouette, contour, maxima, skin blobs: the half of the analysis that needs
        no hints) while this one labels and fuses the current one, so a sequence goes
        faster than frame sets one at a time; from the first call on, :meth:`process`
        uses that process too (an engine that already processed frames one at a time
        goes on with fresh silhouette trackers). The frame sets are read one ahead.
        """
        if self.params.processes == 1:
            for frames in frame_sets:
                yield frames, self.process(frames)
            return
        if self._segmenter is None:
            if self._worker is not None:
                self._worker.close()
                self._worker = None
            self._segmenter = SegmentWorker(self.rig, self._plates, self._silhouette_params)
            for cam in self.rig:  # the labelling half of the others' analysis is here
                if cam.name not in self.analyzers:
                    self.analyzers[cam.name] = ViewAnalyzer(cam.name, cam.role, None)
        sets = iter(frame_sets)
        frames = next(sets, None)
        if frames is None:
            return
        self._check_frames(frames)
        self._restart_segmenter()
        self._segmenter.submit(frames)
        while frames is not None:
            following, refused = next(sets, None), None
            if following is not None:
                try:
                    self._check_frames(following)
                except ValueError as e:  # this frame set's pose first, then the error
                    following, refused = None, e
            records = self._segmented(following)
            self._segmenting_ahead = following is not None
            try:
                pose = self.fuse(records)
            finally:
                self._segmenting_ahead = False
            yield frames, pose
            if refused is not None:
                raise refused
            frames = following

    def _trunk_radius(self) -> float:
        return self.params.trunk_radius * self.body.shoulder_height

    def _known_hull(self, start: np.ndarray, records: dict[str, ViewRecord]):
        """The hull slices :meth:`analyze` sampled, if they are of these records' masks
        on the grid around ``start``: ``(cameras, slices)`` for :func:`hull.find_trunk`,
        and the trunk the segmenting process found in them (when it did) or ``False``."""
        part = self._hull_part
        if part is None or not np.array_equal(part[0], start):
            return None
        if any(n not in records or records[n].mask is not m for n, m in part[1].items()):
            return None
        return (list(part[1]), part[2]), (part[3] if len(part) > 3 else False)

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
            return pos, conf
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
            known, trunk_fit = self._known_hull(start, records) or (None, False)
            if trunk_fit is False or known[0] != found:  # not searched, or in other views
                trunk_fit = hull.find_trunk(rig, found, [records[n].mask for n in found],
                                            start, self._trunk_radius(), known=known)
            diag.timings["hull"] = time.perf_counter() - t0 + self._hull_time
        self._hull_part, self._hull_time = None, 0.0
        if trunk_fit is None and mid_hip is None:
            mid_hip = centroids_mid_hip()
        if trunk_fit is not None:
            mid_hip = trunk_fit.centre - trunk_fit.up * body.shoulder_height
            self.facing = trunk.hull_facing(trunk_fit, self.facing, prm.flat_below)
        elif top_rec is not None:
            self.facing = trunk.top_facing(self.top, top_rec, body, self.facing,
                                           prm.round_below)
        facing = self.facing
        diag.facing_deg = float(np.degrees(np.arctan2(facing[1], facing[0])))
        choice = fusion.select_views(rig, mid_hip, facing, side_found)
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
        head = pos[JI["head"]]
        if np.all(np.isfinite(mid_hip)):
            if trunk_fit is not None:
                mid_hip, mid_sh, up = trunk.hull_trunk(trunk_fit, body, head)
            else:
                mid_hip, mid_sh, up = trunk.paper_trunk(self.top, top_rec, body, mid_hip, head)
            c_trunk = 0.9 if trunk_fit is not None else (
                0.8 if np.all(np.isfinite(head)) else 0.5)
            for n, p in trunk.place_trunk(mid_hip, mid_sh, up, facing, body).items():
                pos[JI[n]], conf[JI[n]] = p, c_trunk
        if self._segmenting_ahead and prm.trunk == "hull":
            self._ask_share_ahead(pos[JI["torso"]], prev)
        # feet from the pooled foot candidates, ordered left/right across the facing;
        # a foot just found again has a stale prior
        shoulders = pos[[JI["l_shoulder"], JI["r_shoulder"]]]
        feet = legs.find_feet(rig, body, records, side_found, pos[[JI["l_hip"], JI["r_hip"]]],
                              shoulders, mid_hip, facing, priors_of(FEET), self.feet_lost, prm)
        feet = [put(f, r, c) for f, (r, c) in zip(FEET, feet, strict=True)]
        self.feet_lost = tuple(r is None for r in feet)
        # the legs are finished (knees on their circles, toe tips) while the hands are
        # found: in the analysis process when there is one. The knees are searched
        # from the contour's foot points (their circle was measured with them); the
        # foot landmark is the toe tip.
        feet_idx = [JI["l_foot"], JI["r_foot"]]
        job = {
            "found": found, "pos": pos.copy(), "previous": prev, "facing": self.facing,
            "method": prm.limb_method,
            "views": (diag.views.get("l_foot", []), diag.views.get("r_foot", [])),
            "side": side_found,
            "floor": side_found + ([self.top.name] if top_rec is not None else []),
            "search_px": prm.toe_search_px, "max_move": prm.toe_max_move,
        }
        t_legs = time.perf_counter()
        sils = limbs.SilhouetteSet(rig, found, [records[n].mask for n in found])
        if self._worker is not None:
            self._worker.submit_legs(job, {n: records[n].mask for n in found
                                           if n in self.analyzers})
            legs_out = None
        else:
            legs_out = legs.finish_legs(rig, body, {n: records[n].mask for n in found}, job,
                                        sils)
        t_legs = time.perf_counter() - t_legs
        hand_views = side_found + ([self.top.name] if top_rec is not None else [])
        facing_px, limit = hands_mod.rule_line(self.top, top_rec, body, mid_hip, facing,
                                               prm.hand_rule_width)
        found_hands = hands_mod.find_hands(
            rig, body, {n: records[n] for n in hand_views}, self.top, top_rec, side_found,
            sils, shoulders, pos[feet_idx], priors_of(HANDS), facing, choice.side,
            (facing_px, limit), prm)
        hands = [put(hand, r, consensus.pair_confidence(r))
                 for hand, r in zip(HANDS, found_hands, strict=True)]
        for hand, r in zip(HANDS, hands, strict=True):
            # the paper's hand rule decides which pair should see the hand ...
            tip = top_rec.features.get(hand) if top_rec is not None else None
            rule = "front"
            if tip is not None and facing_px is not None and \
                    fusion.hand_to_facing_line(top_rec, tip, facing_px) < limit:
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
        joints = {k: legs.limb_joint(k, body, pos, prev, self.facing, prm.limb_method, sils)
                  for k in legs.ELBOWS}
        if legs_out is None:
            legs_out = self._worker.collect_legs()
        joints.update(legs_out["knees"])
        pos[feet_idx] = legs_out["feet"]
        for k, got in joints.items():
            if got is None:
                continue
            joint, root, tip = LIMB_CHAINS[k][:3]
            pos[JI[joint]], diag.ik[k] = got[0], got[2]
            conf[JI[joint]] = got[1] * min(conf[JI[root]], conf[JI[tip]]) ** 0.5
        diag.timings["limbs"] = time.perf_counter() - t0 + t_legs
        if self.missed >= prm.lost_after:
            diag.lost = True
            self.reset()
        else:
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
