"""The engine: camera images in, a 3D :class:`~mocap.pose.Pose` out.

``Engine(rig, body, backgrounds).process({camera: image}) -> Pose``. Per frame:

1. each camera's :class:`~mocap.views.ViewAnalyzer` turns its image into a
   :class:`~mocap.views.ViewRecord` (silhouette, contour, Lv maxima, labelled
   features; the top camera also the arm-free region and its principal axis), guided
   by hints: the previous pose projected into that view;
2. fusion (:mod:`mocap.fusion`) chooses views from the facing direction and
   triangulates head, torso, hands and feet, places shoulders and hips;
3. limbs (:mod:`mocap.limbs`) find elbows and knees on their circles.

The engine sees only images, the rig and the body file. State across frames: the
analyzers' previous contour positions, the previous pose and the facing direction.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from mocap import fusion, limbs
from mocap.body import Body
from mocap.contour import region_centroid
from mocap.metrics import LIMB_CHAINS, ik_pole
from mocap.pose import JOINTS, Pose
from mocap.pose import J as JI
from mocap.rig import Rig
from mocap.silhouette import Background, SilhouetteParams
from mocap.views import SIDE_FEATURES, TOP_FEATURES, ViewAnalyzer, ViewRecord

LIMB_METHODS = ("paper", "bones", "ik")


@dataclass(frozen=True)
class EngineParams:
    """Engine settings; defaults are the ones measured by ``kickcap eval``.

    Attributes:
        limb_method: ``"paper"`` (arc inside every silhouette, midpoint), ``"bones"``
            (bone lines scored against the silhouettes, the paper's future work) or
            ``"ik"`` (analytic IK, the baseline).
        hand_rule_width: the hand rule's threshold, in shoulder widths.
        max_stereo_error: reprojection error (px) above which a stereo pair is
            not trusted.
        lost_after: frames without a head estimate before tracking is declared lost.
    """

    limb_method: str = "paper"
    hand_rule_width: float = 1.0
    max_stereo_error: float = 12.0
    lost_after: int = 3

    def __post_init__(self) -> None:
        if self.limb_method not in LIMB_METHODS:
            raise ValueError(
                f"EngineParams: field 'limb_method': expected one of {LIMB_METHODS}, "
                f"got {self.limb_method!r}"
            )


@dataclass
class Diagnostics:
    """What the engine saw and decided in one frame.

    Attributes:
        records: per-camera 2D results.
        front, side: the cameras chosen for stereo.
        facing_deg: facing direction, degrees from world +X towards +Y.
        hand_mode: per hand, ``"front"``, ``"top+side"``, a fallback name or ``"none"``.
        not_visible: landmark names that could not be estimated this frame.
        lost: tracking lost (person absent or features inconsistent); the engine
            re-initialises from the initial-pose assumption.
        ik: (4, 3) float64 elbows and knees by analytic IK (the baseline), world metres.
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
    timings: dict[str, float] = field(default_factory=dict)


def initial_pose_template(body: Body, position: np.ndarray, facing: np.ndarray) -> np.ndarray:
    """The paper's assumed initial pose (arms spread, legs a little apart), (14, 3).

    Args:
        position: (3,) the person's floor position (z ignored); facing: (3,) unit.
    """
    f, left = fusion.body_frame(facing)
    base = np.array([position[0], position[1], 0.0])
    up = fusion.UP
    p = np.full((len(JOINTS), 3), np.nan)
    sh = base + up * body.shoulder_z
    arm = body.upper_arm + body.forearm
    droop = np.radians(35)
    for side, s in (("l", 1.0), ("r", -1.0)):
        shoulder = sh + s * left * body.shoulder_width / 2
        p[JI[f"{side}_shoulder"]] = shoulder
        dirn = s * left * np.cos(droop) - up * np.sin(droop)
        p[JI[f"{side}_elbow"]] = shoulder + dirn * body.upper_arm
        p[JI[f"{side}_hand"]] = shoulder + dirn * arm
        hip = base + up * body.hip_height + s * left * body.hip_width / 2
        p[JI[f"{side}_hip"]] = hip
        foot = base + s * left * (body.hip_width / 2 + 0.12) + f * body.foot * 0.6
        p[JI[f"{side}_foot"]] = foot
        p[JI[f"{side}_knee"]] = 0.5 * (hip + foot) + f * 0.02
    p[JI["head"]] = base + up * body.height
    p[JI["torso"]] = base + up * body.torso_height
    return p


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
        self.analyzers = {}
        for cam in rig:
            bg = backgrounds[cam.name]
            if bg.shape[:2] != (cam.size[1], cam.size[0]):
                raise ValueError(
                    f"Engine: background of camera '{cam.name}' is {bg.shape[1]}x"
                    f"{bg.shape[0]}, the rig says size {cam.size[0]}x{cam.size[1]}"
                )
            self.analyzers[cam.name] = ViewAnalyzer(
                cam.name, cam.role, Background.from_plate(bg), silhouette_params
            )
        sides = rig.by_role("side")
        if len(sides) < 2:
            raise ValueError("Engine: the rig needs at least two side cameras")
        tops = rig.by_role("top")
        self.top = tops[0] if tops else None
        arc = np.mean([c.center for c in sides], axis=0)
        self.arc_direction = fusion.horizontal(arc)  # the initial pose faces the arc
        self.previous: np.ndarray | None = None  # (14, 3)
        self.facing = self.arc_direction.copy()
        self.missed = 0
        self.frame = 0
        self.diagnostics = Diagnostics()

    def reset(self) -> None:
        """Forget the track; the next frame re-initialises from the initial pose."""
        self.previous = None
        self.missed = 0
        for a in self.analyzers.values():
            a.previous = {}

    # --- per frame ----------------------------------------------------------------

    def _hints(self, records_positions: np.ndarray | None) -> dict[str, dict]:
        p = self.previous if self.previous is not None else records_positions
        if p is None:
            return {}
        hints = {}
        for cam in self.rig:
            names = TOP_FEATURES if cam.role == "top" else SIDE_FEATURES
            px = cam.project(p[[JI[n] for n in names]])
            hints[cam.name] = {n: px[i] if np.all(np.isfinite(px[i])) else None
                               for i, n in enumerate(names)}
        return hints

    def _template_for(self, frames) -> np.ndarray | None:
        """Initial-pose template at the silhouettes' triangulated position."""
        recs = {}
        for cam in self.rig.by_role("side"):
            img = frames.get(cam.name)
            if img is None:
                continue
            an = self.analyzers[cam.name]
            g, area = region_centroid(an.silhouettes(img))
            if area > 0:
                recs[cam.name] = g
        if len(recs) < 2:
            return None
        px = np.full((len(self.rig), 1, 2), np.nan)
        for i, cam in enumerate(self.rig):
            if cam.name in recs:
                px[i, 0] = recs[cam.name]
        pos, _ = self.rig.triangulate(px)
        if not np.all(np.isfinite(pos[0])):
            return None
        facing = self.facing if self.missed == 0 else self.arc_direction
        return initial_pose_template(self.body, pos[0], facing)

    def process(self, frames: dict[str, np.ndarray | None], t: float | None = None) -> Pose:
        """Estimate the pose from one synchronised set of frames.

        Args:
            frames: camera name -> (H, W, 3) uint8 BGR image, or None for a camera
                that delivered nothing (fused from the others).
            t: the frame's time, seconds (default: frame index / rig fps).
        Returns:
            the Pose; all NaN when no person is seen. ``self.diagnostics`` describes it.
        """
        t = self.frame / self.rig.fps if t is None else t
        diag = Diagnostics()
        template = None
        if self.previous is None:
            template = self._template_for(frames)
        hints = self._hints(template)
        for cam in self.rig:
            img = frames.get(cam.name)
            if img is None:
                continue
            diag.records[cam.name] = self.analyzers[cam.name].analyze(img, hints.get(cam.name))
        for rec in diag.records.values():
            for k, v in rec.timings.items():
                diag.timings[k] = diag.timings.get(k, 0.0) + v
        t0 = time.perf_counter()
        positions, conf = self._fuse(diag, template)
        diag.timings["fusion"] = time.perf_counter() - t0 - diag.timings.get("limbs", 0.0)
        pose = Pose(positions, conf, t=t, frame=self.frame)
        diag.not_visible = [n for n, ok in zip(JOINTS, pose.known, strict=True) if not ok]
        self.frame += 1
        self.diagnostics = diag
        return pose

    def _fuse(self, diag: Diagnostics, template) -> tuple[np.ndarray, np.ndarray]:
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
        # person position: all side centroids, linear triangulation
        px = np.full((len(rig), 1, 2), np.nan)
        for i, cam in enumerate(rig):
            if cam.name in side_found:
                px[i, 0] = records[cam.name].centroid
        centre, _ = rig.triangulate(px)
        centre = centre[0]
        top_rec = records.get(self.top.name) if self.top is not None else None
        if top_rec is not None and not top_rec.found:
            top_rec = None
        # facing from the top view (sign from continuity)
        if top_rec is not None:
            f = fusion.facing_from_top(self.top, top_rec, body.shoulder_z, self.facing)
            if f is not None:
                self.facing = f
        facing = self.facing
        diag.facing_deg = float(np.degrees(np.arctan2(facing[1], facing[0])))
        choice = fusion.select_views(rig, centre, facing, side_found)
        diag.front, diag.side = choice.front, choice.side
        max_err = prm.max_stereo_error

        def put(name, result, c=1.0):
            if result is not None:
                pos[JI[name]] = result[0]
                conf[JI[name]] = c / (1.0 + result[1] / 4.0)

        def front_or_best(feature):
            r = None
            if len(choice.front) == 2:
                r = fusion.stereo(rig, records, choice.front, feature)
            if r is not None and r[1] < max_err:
                return r
            return fusion.best_pair(rig, records, feature, side_found, max_err)

        torso = front_or_best("centroid")
        if torso is None:
            torso = (centre, 0.0) if np.all(np.isfinite(centre)) else None
        put("torso", torso, 0.8)
        put("head", front_or_best("head"))
        for foot in ("l_foot", "r_foot"):
            put(foot, front_or_best(foot))
        # hands: the hand rule
        facing_px = None
        if top_rec is not None and top_rec.core_centroid is not None:
            a = self.top.project(np.array([centre, centre + 0.3 * facing]))
            facing_px = a[1] - a[0]
        limit = prm.hand_rule_width * fusion.shoulder_pixels(self.top, body, body.shoulder_z) \
            if self.top is not None else 0.0
        for hand in ("l_hand", "r_hand"):
            r, mode = None, "none"
            tip = top_rec.features.get(hand) if top_rec is not None else None
            if tip is not None and facing_px is not None and \
                    fusion.hand_to_facing_line(top_rec, tip, facing_px) < limit:
                order = sorted(side_found, key=lambda n: abs(choice.dots.get(n, 1.0)))
                for s in order:
                    cand = fusion.stereo(rig, records, (self.top.name, s), hand)
                    if cand is not None and cand[1] < max_err:
                        r, mode = cand, "top+side" if s == choice.side else f"top+{s}"
                        break
            if r is None:
                r = front_or_best(hand)
                mode = "front" if r is not None else "none"
            diag.hand_mode[hand] = mode
            put(hand, r)
        # shoulders and hips
        torso_p = pos[JI["torso"]]
        if np.all(np.isfinite(torso_p)):
            z = torso_p[2] + body.shoulder_height
            sh = None
            if top_rec is not None:
                sh = fusion.shoulders_from_top(self.top, top_rec, body, facing, z)
            left = fusion.left_of(facing)
            if sh is None or not np.all(np.isfinite(sh[0])):
                mid = torso_p + fusion.UP * body.shoulder_height
                sh = (mid + left * body.shoulder_width / 2, mid - left * body.shoulder_width / 2)
            pos[JI["l_shoulder"]], pos[JI["r_shoulder"]] = sh
            conf[JI["l_shoulder"]] = conf[JI["r_shoulder"]] = 0.7
            mid_hip = torso_p - fusion.UP * body.shoulder_height
            pos[JI["l_hip"]] = mid_hip + left * body.hip_width / 2
            pos[JI["r_hip"]] = mid_hip - left * body.hip_width / 2
            conf[JI["l_hip"]] = conf[JI["r_hip"]] = 0.6
        # tracking state
        if not np.all(np.isfinite(pos[JI["head"]])):
            self.missed += 1
        else:
            self.missed = 0
        t0 = time.perf_counter()
        self._limbs(pos, conf, diag, template)
        diag.timings["limbs"] = time.perf_counter() - t0
        if self.missed >= prm.lost_after:
            diag.lost = True
            self.reset()
        else:
            prev = self.previous if self.previous is not None else template
            merged = pos.copy()
            if prev is not None:
                bad = ~np.all(np.isfinite(merged), axis=1)
                merged[bad] = prev[bad]
            self.previous = merged
        return pos, conf

    def _limbs(self, pos, conf, diag: Diagnostics, template) -> None:
        body = self.body
        cams, masks = [], []
        for cam in self.rig:
            rec = diag.records.get(cam.name)
            if rec is not None and rec.found:
                cams.append(cam)
                masks.append(rec.mask)
        sils = limbs.SilhouetteSet(cams, masks)
        prev = self.previous if self.previous is not None else template
        for k, (joint, root, tip, f1, f2) in enumerate(LIMB_CHAINS):
            r, h = pos[JI[root]], pos[JI[tip]]
            if not (np.all(np.isfinite(r)) and np.all(np.isfinite(h))):
                continue
            circle = limbs.limb_circle(r, h, getattr(body, f1), getattr(body, f2))
            ik = limbs.ik_joint(circle, ik_pole(joint, self.facing))
            diag.ik[k] = ik
            method = self.params.limb_method
            p_prev = prev[JI[joint]] if prev is not None else None
            if p_prev is None or not np.all(np.isfinite(p_prev)):
                p_prev = ik  # the paper: the first frame starts from analytic IK
            if method == "ik":
                pos[JI[joint]], c = ik, 0.5
            elif method == "paper":
                j, ok = limbs.search_arc_paper(circle, p_prev, sils)
                pos[JI[joint]], c = j, 0.8 if ok else 0.3
            else:
                j, score = limbs.search_bone_lines(circle, r, h, p_prev, sils)
                pos[JI[joint]], c = j, 0.3 + 0.6 * score
            conf[JI[joint]] = c * min(conf[JI[root]], conf[JI[tip]]) ** 0.5
