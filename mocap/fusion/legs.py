"""The legs as pure functions: the feet from the views' candidates, toe tips, and
elbows and knees on their circles (eqs. 4-5). Pure so that the legs can be finished
in the analysis process (:mod:`mocap.engine.workers`) while the engine finds the hands: the
same calls either way.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import cv2
import numpy as np

from mocap.fusion import candidates, consensus, hull, limbs, selection
from mocap.fusion.hands import arm_reach
from mocap.metrics import LIMB_CHAINS, ik_pole
from mocap.model.body import Body
from mocap.model.pose import J as JI
from mocap.model.rig import Rig
from mocap.views.analyzer import ViewRecord

if TYPE_CHECKING:
    from mocap.engine.params import EngineParams

FEET = ("l_foot", "r_foot")
KNEES = (2, 3)
"""Rows of :data:`mocap.metrics.LIMB_CHAINS` that are legs."""
ELBOWS = (0, 1)


def extreme_pixel(mask: np.ndarray, near: np.ndarray, direction: np.ndarray,
                  radius: float, edge: float = 1.5) -> np.ndarray | None:
    """The front edge of the silhouette within ``radius`` px of ``near`` (2,) along the
    2D unit ``direction`` (2,) (a toe tip: the shoe's front, where the contour's
    farthest point from the centroid lies lower and further back): the mean (2,) of
    the pixels within ``edge`` px of the farthest along it, or None.

    The mean, not the single farthest pixel: where the direction tilts a little off
    the shoe's line in the image, the farthest pixel is a corner of the shoe's front
    (the sole's, most often), not the middle of its front edge (on tuning variety 15's
    kick, the farthest pixel lay 3-6 px below the true toe tip in every side view;
    docs/design.md, section 6)."""
    h, w = mask.shape
    x0, y0 = int(max(0, near[0] - radius)), int(max(0, near[1] - radius))
    x1, y1 = int(min(w, near[0] + radius + 1)), int(min(h, near[1] + radius + 1))
    if x1 <= x0 or y1 <= y0:
        return None
    ys, xs = np.nonzero(mask[y0:y1, x0:x1])
    if len(xs) == 0:
        return None
    pts = np.stack([xs + x0, ys + y0], axis=1).astype(np.float64)
    d = pts - near
    inside = np.einsum("ij,ij->i", d, d) <= radius * radius
    if not inside.any():
        return None
    along = np.where(inside, d @ direction, -np.inf)
    return pts[along >= along.max() - edge].mean(axis=0)


def toe_tip(rig: Rig, masks: dict[str, np.ndarray], point: np.ndarray, forward: np.ndarray,
            cams, radius: float = 10.0, min_px: float = 8.0) -> np.ndarray | None:
    """A foot point (3,) moved to the toe tip: in each of ``cams`` whose image shows the
    ``forward`` (3,) direction at least ``min_px`` long per 10 cm, the silhouette's most
    forward pixel near the point's projection; triangulated again (None: fewer than two
    such views)."""
    names = [n for n in cams if n in masks and masks[n] is not None]
    if len(names) < 2:
        return None
    ends = rig.project(np.stack([point, point + 0.1 * forward]), names)  # (V, 2, 2)
    px = np.full((len(rig), 1, 2), np.nan)
    index = {c.name: i for i, c in enumerate(rig)}
    for v, n in enumerate(names):
        d = ends[v, 1] - ends[v, 0]
        length = float(np.linalg.norm(d))
        if not np.isfinite(length) or length < min_px:
            continue
        q = extreme_pixel(masks[n], ends[v, 0], d / length, radius)
        if q is not None:
            px[index[n], 0] = q
    if np.isfinite(px[:, 0, 0]).sum() < 2:
        return None
    p, _ = rig.triangulate(px)
    return p[0] if np.all(np.isfinite(p[0])) else None


def find_feet(
    rig: Rig, body: Body, records: Mapping[str, ViewRecord], side: Sequence[str],
    hips: np.ndarray, shoulders: np.ndarray, mid_hip: np.ndarray, facing: np.ndarray,
    priors, stale: tuple[bool, bool], prm: EngineParams,
) -> list:
    """Both feet's ``(result, confidence)`` (left, right) for one frame, from the side
    views ``side``: the pooled foot candidates (a view's labels swap when the legs
    cross in it; a view that lost a label also offers its low contour maxima), ordered
    left/right across the facing (``prm.feet_pairing``); a foot with a ``stale`` prior
    (just found again) lets the other foot's continuity decide. A foot kicked up fast
    leaves its 2D track: then the views' other contour maxima, beyond an arm's reach
    of both ``shoulders`` (no hand), confirmed by three views or more.

    Args:
        hips, shoulders: (2, 3) this frame's (left, right) estimates, metres.
        priors: per foot, (3,) where it should be now, or None.
    """
    reach_leg = 1.15 * (body.thigh + body.shank)
    reach_arm, _ = arm_reach(body)
    thr = prm.max_stereo_error
    recs = {n: records[n] for n in side}
    low = np.array([mid_hip[0], mid_hip[1], prm.foot_search_below])
    rows = rig.project(low[None], list(side))[:, 0, 1]
    pools, labels = candidates.labelled(recs, FEET, below=dict(zip(side, rows, strict=True)))
    feet = list(consensus.consensus_pair(
        rig, pools, thr, priors, tuple((hips[k], reach_leg) for k in range(2)),
        labels=labels, side=selection.left_of(facing), z_range=(-0.2, mid_hip[2] + 0.2),
        **dict(prm.feet_pairing, stale=stale)))
    out = [(r, consensus.pair_confidence(r)) for r in feet]
    pool = proposals = None  # shared by both feet
    for k in range(2):
        if feet[k] is not None:
            continue
        if pool is None:
            pool = candidates.untracked_maxima(recs)
            proposals = consensus.propose(rig, pool, thr)
        other = feet[1 - k][0][None] if feet[1 - k] is not None else np.zeros((0, 3))
        avoid = (np.vstack([shoulders, other]),
                 np.r_[np.full(2, reach_arm), np.full(len(other), 0.15)])
        r = proposals and consensus.consensus_point(
            rig, pool, thr, None, reach=(hips[k], reach_leg), avoid=avoid,
            z_range=(-0.2, 2.4), proposals=proposals)
        if r is not None and len(r[2]) >= 3:
            feet[k] = r
            out[k] = (r, 0.6)
    return out


def heel_end(blob: hull.FloorBlob, clear: float = 0.25) -> int | None:
    """Which of the shoe's two ends (0 or 1) the leg rises from: the one the ankle
    cross-section is nearer, by ``clear`` of the shoe's length; None when unclear."""
    if blob.ankle is None:
        return None
    d = np.linalg.norm(blob.ends - blob.ankle, axis=1)
    if abs(d[0] - d[1]) < clear * blob.length:
        return None
    return int(np.argmin(d))


def toe_facing(
    rig: Rig, names: Sequence[str], masks: Sequence[np.ndarray], centre: np.ndarray,
    half: float = 0.4, cell: float = 0.02, min_cells: int = 8, min_shoe: float = 0.18,
    max_shoe: float = 0.36, min_offset: float = 0.03, miss_share: float = 0.25,
    min_elongation: float = 1.5,
) -> np.ndarray | None:
    """The way the feet point: each shoe in the hull near the floor within ``half``
    metres of ``centre`` (x, y) (:func:`mocap.fusion.hull.floor_blob`) reaches further
    forward of the leg rising from it than behind (the heel is short, the toes long),
    so its centroid lies at least ``min_offset`` m in front of the ankle's
    cross-section. (3,) unit horizontal, the mean of the shoes' directions, or None
    when no shoe tells or two disagree by more than a right angle.

    A shoe is a region between ``min_shoe`` and ``max_shoe`` long whose spread along
    its long axis is at least ``min_elongation`` times that across (variances); the
    hull's region of a shoe seen by a few cameras from its sides only is wide (tuning
    variety 8: 23 by 21 cm, five cameras and no top one), and a shorter one is part of
    a shoe, often the heel alone where a white shoe's toe matches a light floor, which
    points backwards (on the tuning kicks 1.3-3.8 % of the shoes under 18 cm long
    point more than 120 degrees off the body, 0.2-0.4 % of those 18-27 cm long).

    The strict hull is asked first; where it has no shoe, one silhouette more at a
    time may have lost it, up to ``miss_share`` of them
    (:func:`mocap.fusion.hull.misses_allowed`): a looser hull keeps the shadows
    too, which join the feet into one region too long to be a shoe. A person standing
    in the initial pose faces the way their feet point, whichever way the cameras
    stand around them."""
    n = int(np.ceil(2 * half / cell)) | 1
    grid = hull.SliceGrid((float(centre[0]), float(centre[1])), n, cell, (0.03, 0.06))
    counts = hull.hull_misses(rig, names, masks, grid).min(axis=0)
    for misses in range(hull.misses_allowed(len(names), miss_share) + 1):
        cells = (counts <= misses).view(np.uint8)
        count, _, stats, centroids = cv2.connectedComponentsWithStats(cells, connectivity=8)
        directions = []
        for k in range(1, count):
            if stats[k, cv2.CC_STAT_AREA] < min_cells:
                continue
            blob = hull.floor_blob(rig, names, masks, grid.to_world(centroids[k][None])[0],
                                   misses=misses, min_elongation=min_elongation)
            if blob is None or blob.ankle is None or not min_shoe <= blob.length <= max_shoe:
                continue  # no leg over it, not one shoe (both feet together), or part of one
            d = blob.centre - blob.ankle
            length = float(np.linalg.norm(d))
            if length >= min_offset:
                directions.append(d / length)
        if len(directions) == 2 and directions[0] @ directions[1] < 0:
            return None
        if directions:
            mean = np.mean(directions, axis=0)
            mean /= max(np.linalg.norm(mean), 1e-9)
            return np.array([mean[0], mean[1], 0.0])
    return None


def toe_tips(
    rig: Rig, masks: Mapping[str, np.ndarray], feet: np.ndarray, facing: np.ndarray,
    views: Sequence[Sequence[str]], side_names: Sequence[str], floor_names: Sequence[str],
    search_px: float, max_move: float, hips: np.ndarray | None = None,
    max_shoe: float = 0.36, max_shoe_width: float = 0.16,
) -> np.ndarray:
    """The feet (2, 3) float64, metres, world frame (left, right) moved to their toe tips
    (rows left unchanged where none is found; NaN rows stay NaN).

    In the views that saw a foot (``views``, among ``side_names``), its silhouette's
    front-most pixel near the point, triangulated; forward is ``facing`` for a raised
    foot. A foot on the floor (below 15 cm) is the hull's shoe-shaped region there
    (``floor_names``' silhouettes, the top camera's above all): the toe is the end of
    its long axis away from the one the leg rises from (:func:`heel_end`); where that
    is unclear, the end towards ``facing`` -- or, for a shoe turned out across the
    facing, the end away from the mid-hip ``hips`` (3,) -- and it gives the tip's x, y.
    """
    out = np.array(feet, dtype=np.float64)
    side = {n: masks[n] for n in side_names}
    face2 = np.asarray(facing, dtype=np.float64)[:2]
    for i, p in enumerate(out):
        if not np.all(np.isfinite(p)):
            continue
        forward, toe_xy = facing, None
        if p[2] < 0.15:
            blob = hull.floor_blob(rig, list(floor_names),
                                   [masks[n] for n in floor_names], p[:2])
            if blob is not None:
                a, ends = blob.axis, blob.ends
                heel = heel_end(blob)
                if heel is not None:
                    k = 1 - heel
                elif abs(a @ face2) >= 0.5 or hips is None:
                    k = 0 if (ends[0] - ends[1]) @ face2 >= 0 else 1
                else:
                    d = np.linalg.norm(ends - np.asarray(hips)[:2], axis=1)
                    k = int(np.argmax(d))
                direction = ends[k] - ends[1 - k]
                forward = np.array([direction[0], direction[1], 0.0])
                forward /= max(np.linalg.norm(forward), 1e-9)
                if blob.length <= max_shoe and blob.width <= max_shoe_width:
                    # one shoe seen from above, not both feet together nor a foot
                    # under a body bent over it
                    toe_xy = ends[k]
        q = toe_tip(rig, side, p, forward, views[i], radius=search_px)
        if q is not None and np.linalg.norm(q - p) < max_move:
            out[i] = q
        if toe_xy is not None and np.linalg.norm(toe_xy - out[i, :2]) < 3.5 * max_move:
            out[i, :2] = toe_xy
    return out


HEEL_SHARE = 0.25
"""The share of the foot's length behind the ankle joint (anatomy: the ankle sits
above the back quarter of the foot)."""


def ankle_to_toe(body: Body) -> float:
    """Metres from the ankle joint centre to the toe tip: the toe tip a fixed distance
    in front of the ankle (the heel's :data:`HEEL_SHARE` of ``foot`` behind it) and
    ``ankle_height`` below it."""
    return float(np.hypot((1.0 - HEEL_SHARE) * body.foot, body.ankle_height))


def knee_toe_lengths(body: Body, turns: Sequence[float], cost: float
                     ) -> list[tuple[float, float]]:
    """(knee to toe tip, cost) for each of the ankle's ``turns`` (degrees from its rest,
    plantar flexion negative: the toe pointed, up to ~10 cm farther from the knee than
    the body's ``shank``; the ankle's range is about 50 degrees down and 20-35 up): the
    toe tip turning about the ankle, which is ``lower_leg`` below the knee, at a fixed
    distance in front of it (from ``foot``, :data:`HEEL_SHARE` and ``ankle_height``); at
    the ankle's rest the knee to toe tip is ``shank``, which sets the rest angle. The
    farthest turn costs ``cost``, nearer ones in proportion."""
    if not turns:
        return []
    ll = body.lower_leg
    a = ankle_to_toe(body)
    cos0 = np.clip((body.shank**2 - ll * ll - a * a) / (2 * ll * a), -1.0, 1.0)
    phi0 = np.degrees(np.arccos(cos0))  # between the shank's line and ankle -> toe
    far = max(abs(t) for t in turns)
    out = []
    for turn in turns:
        phi = np.radians(np.clip(phi0 + turn, 0.0, 180.0))
        out.append((float(np.sqrt(ll * ll + a * a + 2 * ll * a * np.cos(phi))),
                    cost * abs(turn) / far))
    return out


def limb_joint(
    k: int, body: Body, pos: np.ndarray,
    previous: np.ndarray | None, facing: np.ndarray, method: str,
    sils: limbs.SilhouetteSet, ankle: tuple[Sequence[float], float] = ((), 0.0),
    view_floor: float | None = None, views_below: float = 1.0, shin: bool = False,
    plateau: float | None = None, anchor_weight: float = 0.2,
) -> tuple[np.ndarray, float, np.ndarray] | None:
    """Elbow or knee ``k`` (a row of LIMB_CHAINS) from its root and tip in ``pos``
    ((14, 3) metres, world frame): (joint (3,),
    confidence factor in [0, 1], IK joint (3,)), metres, world frame; None when the
    root or tip is unknown. ``ankle``: ``(turns, cost)`` of
    :func:`knee_toe_lengths`, the knees' other circles (``EngineParams.ankle_turns``,
    ``ankle_cost``); none by default. ``view_floor``, ``views_below``, ``plateau``,
    ``anchor_weight``: as for :func:`mocap.fusion.limbs.search_bone_lines` (with no
    previous joint and no IK pull, no pull towards the IK joint as the previous one
    either). ``shin``: a knee's far bone line runs through the ankle (that function's
    ``ankle``)."""
    joint, root, tip, f1, f2 = LIMB_CHAINS[k]
    r, h = pos[JI[root]], pos[JI[tip]]
    if not (np.all(np.isfinite(r)) and np.all(np.isfinite(h))):
        return None
    circle = limbs.limb_circle(r, h, getattr(body, f1), getattr(body, f2))
    ik = limbs.ik_joint(circle, ik_pole(joint, facing))
    p_prev = previous[JI[joint]] if previous is not None else None
    fresh = p_prev is None or not np.all(np.isfinite(p_prev))
    if fresh:
        p_prev = ik  # the paper: the first frame starts from analytic IK
    if method == "ik":
        return ik, 0.5, ik
    if method == "paper":
        j, ok = limbs.search_arc_paper(circle, p_prev, sils, fallback=ik)
        return j, 0.8 if ok else 0.3, ik
    others, bend = (), None
    if k in KNEES:  # the toe tip turns about the ankle: more circles
        others = [(limbs.limb_circle(r, h, body.thigh, length), cost)
                  for length, cost in knee_toe_lengths(body, *ankle)]
        if shin:  # the bone line through the ankle, not straight to the toe tip
            bend = (body.lower_leg, ankle_to_toe(body), np.asarray(facing, dtype=np.float64))
    if fresh and anchor_weight == 0.0:
        p_prev = None  # no IK preference at all: the silhouettes alone
    j, score = limbs.search_bone_lines(circle, r, h, p_prev, sils, anchor=ik, others=others,
                                       anchor_weight=anchor_weight, view_floor=view_floor,
                                       views_below=views_below, ankle=bend, plateau=plateau)
    return j, 0.3 + 0.6 * score, ik


def finish_legs(rig: Rig, body: Body, masks: Mapping[str, np.ndarray], job: dict,
                sils: limbs.SilhouetteSet | None = None) -> dict:
    """Toe tips and knees for one frame: ``job`` holds the arguments (see
    :meth:`mocap.engine.engine.Engine._fuse`), ``sils`` the frame's silhouettes when the caller
    has them; returns ``{"feet": (2, 3), "knees": {k: ...}}``.

    The knees are searched from the toe tips as the silhouettes give them; the toe tips
    returned are then held ``job["toe_floor"]`` metres above the floor or higher (None:
    not held). A toe tip triangulated below the floor is the measurement's error, but
    the knee's circle about it is the silhouettes' (on six tuning sets the mean of the
    takes' pooled medians was lower on every set with the knees searched from the tips
    as found than from the held ones: docs/design.md, section 6)."""
    names = job["found"]
    if sils is None:
        sils = limbs.SilhouetteSet(rig, names, [masks[n] for n in names])
    pos = job["pos"]
    hips = 0.5 * (pos[JI["l_hip"]] + pos[JI["r_hip"]])
    feet = toe_tips(rig, masks, pos[[JI[f] for f in FEET]], job["facing"], job["views"],
                    job["side"], job["floor"], job["search_px"], job["max_move"], hips)
    # the knees' circles from the toe tips (the feet before them are the views' foot
    # features, centimetres behind and below the tip)
    if job["knees_from_toes"]:
        pos = pos.copy()
        pos[[JI[f] for f in FEET]] = feet
    knees = {k: limb_joint(k, body, pos, job["previous"], job["facing"], job["method"], sils,
                           job["ankle"], shin=job["shin"], plateau=job["knee_plateau"],
                           anchor_weight=job["knee_anchor"])
             for k in KNEES}
    if job.get("toe_floor") is not None:  # (NaN rows stay NaN; the knees are found)
        feet[:, 2] = np.maximum(feet[:, 2], job["toe_floor"])
    return {"feet": feet, "knees": knees}
