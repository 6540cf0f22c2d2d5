"""The hands: from what the views offer to a left and a right hand point, per frame.

In order, each step only for what the one before left unfound:

1. the views' labelled hand tips, pooled and assigned as a pair
   (:func:`mocap.fusion.consensus.consensus_pair`: priors, left/right of the facing, a hand
   found alone on its own side of the mid-shoulders);
2. the ends of skin-coloured blobs (a hand in front of the body is off the contour),
   as a pair when both hands are missing -- of the views whose blobs have ended at
   the hands the contours confirm (:class:`SkinTrust`);
3. a hand found where its elbow is moves to its forearm blob's far end
   (:func:`beyond_elbow`);
4. a hand only the top camera sees: the topmost body point down its ray
   (:func:`first_hull_point`).

A result is as :func:`mocap.fusion.consensus.consensus_point` returns: ``(point (3,), RMS px,
{camera: candidate index})``, or None. Pure functions of the frame's records, the
silhouettes and the previous pose.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np

from mocap.fusion import candidates, consensus, limbs, selection
from mocap.model.body import Body
from mocap.model.rig import Camera, Rig
from mocap.views.analyzer import ViewRecord

if TYPE_CHECKING:
    from mocap.engine.params import EngineParams

HANDS = ("l_hand", "r_hand")


def arm_reach(body: Body) -> tuple[float, float]:
    """(outer, inner) metres: how far from its shoulder a hand tip can be (the arm
    straight, with a margin) and how near (folded)."""
    return 1.15 * (body.upper_arm + body.forearm), 0.8 * abs(body.forearm - body.upper_arm)


def rule_line(top: Camera | None, top_rec: ViewRecord | None, body: Body,
              mid_hip: np.ndarray, facing: np.ndarray, width: float):
    """The paper's hand rule in the top image: ``(facing_px, limit)``, the facing
    direction as a 2D pixel vector (None without a top view or a trunk) and the
    distance (px) from the facing line under which a hand goes to the top + side pair
    (``width`` shoulder widths)."""
    limit = width * selection.shoulder_pixels(top, body, body.shoulder_z) if top is not None \
        else 0.0
    if top_rec is None or not np.all(np.isfinite(mid_hip)):
        return None, limit
    a = top.project(np.array([mid_hip, mid_hip + 0.3 * facing]))
    return a[1] - a[0], limit


TIP_INSET_PX = 3.0  # how far inside the top view's region a hand tip's ray is cast


def skin_explained(rig: Rig, records: Mapping[str, ViewRecord], hands: np.ndarray,
                   radius: float) -> dict[str, tuple[int, int]]:
    """Per view with skin blobs: ``(blobs, explained)``, how many it has and how many of
    them end within ``radius`` metres (as seen at that depth) of either hand (2, 3)."""
    out = {}
    for n, rec in records.items():
        ends = np.asarray(rec.colour_hands, dtype=np.float64).reshape(-1, 2, 2)
        if not len(ends):
            continue
        cam = rig[n]
        px = cam.project(hands)  # (2, 2)
        depth = np.maximum(cam.to_camera(hands)[:, 2], 0.1)
        r = radius * cam.K[0, 0] / depth  # (2,) px
        d = np.linalg.norm(ends[:, :, None] - px[None, None], axis=3)  # (B, 2 ends, 2 hands)
        with np.errstate(invalid="ignore"):
            near = (d <= r[None, None]).any(axis=(1, 2))
        out[n] = (len(ends), int(near.sum()))
    return out


class SkinTrust:
    """Which views' skin blobs are believed, learned from the person as the track goes.

    The skin box (:mod:`mocap.views.colour`) is fixed, and people are not: a shirt of
    the skin's own colour, bare legs, a wall behind of that colour all make blobs, and
    a very dark skin none. In the frames whose hands the contours confirm (both, by
    ``min_hand_views`` views), each view's blobs are counted, and those with an end at
    either hand (:func:`skin_explained`); a view's blobs are believed while
    ``(explained + 1) / (blobs + 2)`` is ``threshold`` or more (so, with a threshold
    over one half, none before any evidence). On the studio's own look (bare arms)
    81-91 % of the blobs end at a hand; on tuning varieties most views 2-55 %.

    Args:
        threshold: the share of blobs at a hand above which a view is believed.
        radius: metres from a hand within which a blob's end explains it.
    """

    def __init__(self, threshold: float, radius: float) -> None:
        self.threshold, self.radius = threshold, radius
        self.blobs: dict[str, int] = {}
        self.explained: dict[str, int] = {}

    def update(self, counts: Mapping[str, tuple[int, int]]) -> None:
        """Add one frame's :func:`skin_explained` counts."""
        for n, (b, e) in counts.items():
            self.blobs[n] = self.blobs.get(n, 0) + b
            self.explained[n] = self.explained.get(n, 0) + e

    def believed(self, names: Iterable[str]) -> set[str]:
        """Those of the views ``names`` whose blobs are believed now."""
        return {n for n in names if (self.explained.get(n, 0) + 1) / (self.blobs.get(n, 0) + 2)
                >= self.threshold}


def find_hands(
    rig: Rig, body: Body, records: Mapping[str, ViewRecord], top: Camera | None,
    top_rec: ViewRecord | None, side: Sequence[str], sils: limbs.SilhouetteSet,
    shoulders: np.ndarray, feet: np.ndarray, priors, facing: np.ndarray,
    selected_side: str | None, rule, prm: EngineParams, skin: SkinTrust | None = None,
) -> list:
    """Both hands' results (left, right) for one frame.

    Args:
        records: the views that may offer a hand (found side views and the top).
        top, top_rec: the top camera and its record (None when it saw nothing).
        side: the side cameras with a silhouette; ``sils`` every found view's.
        shoulders, feet: (2, 3) this frame's (left, right) estimates, metres.
        priors: per hand, (3,) where it should be now, or None.
        selected_side: the side camera the view selection chose (the paper's pair).
        rule: :func:`rule_line`'s ``(facing_px, limit)``.
        prm: the engine's parameters (stereo threshold, view counts, radii).
        skin: the views' skin blobs' trust, updated here from this frame's contour
            hands; None: every view's blobs are used.
    """
    reach_arm, fold_arm = arm_reach(body)
    thr = prm.max_stereo_error
    reaches = tuple((shoulders[k], reach_arm, fold_arm) for k in range(2))
    avoid = (np.vstack([shoulders, feet]), np.array([fold_arm, fold_arm, 0.15, 0.15]))
    facing_px, limit = rule
    left = selection.left_of(facing)
    mid_sh = shoulders.mean(axis=0)

    def believe(k, r, prior):
        """Enough views or near the prior -- or the paper's own top + side pair (the
        top camera and the selected side camera, for a hand the hand rule sends to
        that pair: near the facing line)."""
        if consensus.believable(r, prior, prm.min_hand_views, prm.pair_radius):
            return True
        if facing_px is None or set(r[2]) != {top.name, selected_side}:
            return False
        tip = top.project(r[0][None])[0]
        return selection.hand_to_facing_line(top_rec, tip, facing_px) < limit

    pools, labels = candidates.labelled(records, HANDS)
    hands = list(consensus.consensus_pair(rig, pools, thr, priors, reaches, avoid, labels=labels,
                                       side_slope=prm.hands_side_slope,
                                       side=left, believe=believe, centre=mid_sh))
    # a hand off the contour (in front of the body): its skin-coloured blob ends, in
    # the views that agree. A forearm's blob ends at the elbow too, an upper arm from
    # its shoulder: nothing that near either shoulder is a hand; nor where the other
    # hand is. Both hands missing: the skin candidates assigned as a pair.
    believed = None
    if skin is not None:
        if all(h is not None and len(h[2]) >= prm.min_hand_views for h in hands):
            skin.update(skin_explained(rig, records, np.array([h[0] for h in hands]),
                                       skin.radius))
        believed = skin.believed(records)
    skin_pool = candidates.skin(records, HANDS, believed)
    skin_avoid = (avoid[0], np.r_[np.full(2, max(fold_arm, prm.skin_shoulder_gap)),
                                  avoid[1][2:]])
    if hands[0] is None and hands[1] is None:
        hands = list(consensus.consensus_pair(rig, skin_pool, thr, priors, reaches, skin_avoid,
                                           side=left, believe=believe, centre=mid_sh))
    alone = [k for k in range(2) if hands[k] is not None]  # the contours gave one
    alone = alone[0] if len(alone) == 1 else None
    skin_proposals = None  # the pool's geometry, shared by both hands
    for k in range(2):
        if hands[k] is not None:
            continue
        pts, radii = skin_avoid
        if hands[1 - k] is not None:
            pts, radii = np.vstack([pts, hands[1 - k][0][None]]), np.r_[radii, fold_arm]
        skin_proposals = skin_proposals or consensus.propose(rig, skin_pool, thr)
        r = skin_proposals and consensus.consensus_point(
            rig, skin_pool, thr, priors[k], reach=reaches[k], avoid=(pts, radii),
            proposals=skin_proposals)
        hands[k] = r if r is not None and believe(k, r, priors[k]) else None
    if alone is not None and hands[1 - alone] is not None and \
            crossed(hands, priors, reaches, prm.hands_crossed):
        # the contours' lone hand took its side of the body, the skin found the other
        # hand there: each is where the other just was
        hands.reverse()
    ends = {n: rec.colour_hands for n, rec in records.items()
            if believed is None or n in believed}
    for k in range(2):
        if hands[k] is not None:
            other = hands[1 - k][0][None] if hands[1 - k] is not None else np.zeros((0, 3))
            hands[k] = beyond_elbow(rig, hands[k], ends, thr, shoulders[k],
                                           shoulders[1 - k], reaches[k], body.upper_arm,
                                           prm.elbow_margin, avoid=(other, fold_arm))
    if top_rec is not None:
        rows = [sils.names.index(n) for n in side]

        def from_above(pixel, z_top, z_bottom):
            # a contour tip is on the region's very edge, where the side views'
            # silhouettes are too: look a few pixels in, towards the region's centroid
            inward = top_rec.centroid - pixel
            pixel = pixel + TIP_INSET_PX * inward / max(float(np.hypot(*inward)), 1e-9)
            return first_hull_point(top, pixel, lambda p: sils.inside(p)[rows],
                                           z_top, z_bottom)

        hands_from_above(hands, top, top_rec, from_above, reaches, fold_arm, priors,
                         (feet, np.full(len(feet), 0.15)))
    return hands


def crossed(hands, priors, reaches, margin: float) -> bool:
    """Whether the two results (left, right), labels swapped, lie nearer both priors by
    more than ``margin`` metres (the sum of the distances), each within the other
    hand's reach."""
    if any(p is None or not np.all(np.isfinite(p)) for p in priors):
        return False
    d = [[float(np.linalg.norm(hands[i][0] - priors[k])) for k in range(2)] for i in range(2)]
    if d[0][1] + d[1][0] + margin >= d[0][0] + d[1][1]:
        return False
    return all(consensus.in_reach(hands[i][0][None], reaches[1 - i])[0] for i in range(2))


def beyond_elbow(
    rig: Rig, r, ends: dict[str, np.ndarray], threshold: float, shoulder: np.ndarray,
    other_shoulder: np.ndarray, reach, upper_arm: float, margin: float,
    avoid: tuple[np.ndarray, float] | None = None, blob_reach: float = 0.2,
):
    """A hand found where its elbow is, moved to the hand; else ``r`` unchanged.

    A bent arm's elbow sticks out of the silhouette while its hand is held against
    the body, so the views' contours offer the elbow as the hand tip. A forearm's skin
    blob runs from the elbow to the hand: when ``r``'s point lies within ``3 * margin``
    of the upper arm's length from ``shoulder`` (3,), and the blobs that end near it
    (within ``blob_reach`` metres, as seen in each view: the contour's elbow tip is the
    arm's outer edge, and the sleeve ends short of it) in
    two views or more have far ends that agree (within ``threshold`` px, within
    ``reach`` of the shoulder, away from ``avoid``: the other hand), and ``r``'s point
    lies at the ``upper_arm`` length from the shoulder by ``margin`` metres better
    than that far end does, the far end is the hand -- unless the far end is as
    likely the other arm's elbow (within ``2 * margin`` of the upper arm's length from
    ``other_shoulder``: then the blob is the other forearm, ending at its hand).

    Args:
        r: a :func:`consensus_point` result for the hand.
        ends: camera -> (2K, 2) skin blob ends, as ``ViewRecord.colour_hands``.
        avoid: as for :func:`consensus_point`.
    Returns:
        ``r`` or the far end's :func:`consensus_point` result.
    """
    def off(p, s):
        return abs(float(np.linalg.norm(p - s)) - upper_arm)

    if off(r[0], shoulder) > 3 * margin or not ends:
        return r  # not where an elbow can be, or no blobs to follow
    names = list(ends)
    near = dict(zip(names, rig.project(r[0][None], names)[:, 0], strict=True))
    depth = {n: max(float(rig[n].to_camera(r[0][None])[0, 2]), 0.1) for n in names}
    radius = {n: blob_reach * rig[n].K[0, 0] / depth[n] for n in names}
    far = candidates.skin_far_ends(ends, near, radius)
    y = consensus.consensus_point(rig, far, threshold, None, reach=reach, avoid=avoid)
    if y is None or np.linalg.norm(y[0] - r[0]) < margin:
        return r
    if off(r[0], shoulder) + margin < off(y[0], shoulder) and \
            off(y[0], other_shoulder) > 2 * margin:
        return y
    return r

def first_hull_point(
    camera: Camera, pixel: np.ndarray, inside, z_top: float, z_bottom: float,
    step: float = 0.02, run: int = 2,
) -> np.ndarray | None:
    """The first point (3,) down ``camera``'s ray through ``pixel`` (2,) (a top camera:
    the ray falls from ``z_top`` to ``z_bottom`` metres) that the other views'
    silhouettes all hold, for ``run`` samples ``step`` metres apart in a row: what that
    pixel shows, seen from above, is the topmost body there. ``inside``: (K, 3) points
    -> (C, K) bool, as :meth:`mocap.fusion.limbs.SilhouetteSet.inside` for the other views.
    None when the ray never enters."""
    o, d = camera.ray(np.asarray(pixel, np.float64)[None])
    o, d = o[0], d[0]
    if not np.all(np.isfinite(d)) or d[2] > -1e-3:
        return None
    zs = np.arange(z_top, z_bottom, -step)
    pts = o + ((zs - o[2]) / d[2])[:, None] * d
    hit = inside(pts).all(axis=0)
    ok = np.convolve(hit, np.ones(run), "valid") >= run
    if not ok.any():
        return None
    return pts[int(np.argmax(ok))]


def hands_from_above(hands: list, top: Camera, top_rec: ViewRecord, from_above, reaches,
                     fold_arm: float, priors, avoid=None) -> None:
    """Hands the side cameras miss (held in front of the body, hidden against it) from
    the top camera alone: the topmost body point down its ray through a hand tip it
    sees (``from_above(pixel, z_top, z_bottom)``, the side views' silhouettes in
    :func:`first_hull_point`), for a hand not found otherwise. A hand found twice gives
    one place to a point the top camera sees (:func:`one_for_two`); otherwise two
    hands on one top-camera ray cannot both rest on that view and a single side view
    (one of those side candidates is something else): such results are dropped. The top
    view's own left/right labels are not trusted (the tips are near each other when
    this happens): each missing hand takes the tip whose point is within its reach,
    away from the other hand, nearest its prior. In ``hands``, in place; ``avoid``:
    as for :func:`one_for_two`."""
    tips = [top_rec.features[h] for h in HANDS if h in top_rec.features]
    if not tips:  # none labelled a hand: the view's sharp convex points
        tips = list(top_rec.maxima)
    if hands[0] is not None and hands[1] is not None:
        a, b = top.project(np.array([hands[0][0], hands[1][0]]))
        one_ray = bool(np.hypot(*(a - b)) < 2 * candidates.SAME_PX)
        # ... and where the hands were: two hands close together seen from above
        # make one blunt bump, no tip
        was = [top.project(p[None])[0] for p in priors
               if p is not None and np.all(np.isfinite(p))]
        if one_for_two(hands, tips + [w for w in was if np.all(np.isfinite(w))], from_above,
                       reaches, priors, top.name, avoid, close=one_ray):
            return
        if not one_ray:
            return
        for k in range(2):
            if len(hands[k][2]) <= 2 and top.name in hands[k][2]:
                hands[k] = None
    if not tips:
        return
    for k in range(2):
        shoulder, reach = reaches[k][0], reaches[k][1]
        if hands[k] is not None or not np.all(np.isfinite(shoulder)):
            continue
        best, best_d = None, np.inf
        for tip in tips:
            hit = from_above(tip, shoulder[2] + reach, 0.1)
            if hit is None or not consensus.in_reach(hit[None], reaches[k])[0]:
                continue
            other = hands[1 - k]
            if other is not None and np.linalg.norm(hit - other[0]) < fold_arm:
                continue
            p = priors[k]
            d = np.linalg.norm(hit - p) if p is not None and np.all(np.isfinite(p)) else 0.0
            if d < best_d:
                best, best_d = hit, d
        if best is None:
            continue
        hands[k] = (best, 0.0, {top.name: 0})


def one_for_two(hands: list, tips, from_above, reaches, priors, top_name: str, avoid=None,
                together: float = 0.35, explained: float = 0.15, close: bool = False) -> bool:
    """Both hands found within ``together`` metres of each other, where the top camera
    sees a hand tip whose topmost body point (``from_above``) neither is near (within
    ``explained``): one hand was found twice -- a hand raised over the other, seen
    from above one tip over the other hand and against the body from the side -- and
    the other is that point. The hand within reach of it whose prior it suits better
    than its own result does takes it; no point within ``avoid`` (``(points (M, 3),
    radii (M,))``: the feet; a kicked foot is a sharp tip from above too). In
    ``hands``, in place; ``close``: the two count as near each other whatever the
    distance (one top-camera ray holds both). Returns whether one moved."""
    if not close and np.linalg.norm(hands[0][0] - hands[1][0]) >= together:
        return False
    top_z = max(float(r[0][2]) + r[1] for r in reaches if np.all(np.isfinite(r[0])))
    for tip in tips:
        hit = from_above(tip, top_z, 0.1)
        if hit is None or min(np.linalg.norm(hit - h[0]) for h in hands) < explained or \
                not consensus.clear_of(hit[None], avoid)[0]:
            continue
        best, gain = None, 0.0
        for k in range(2):
            p = priors[k]
            if p is None or not np.all(np.isfinite(p)) or \
                    not consensus.in_reach(hit[None], reaches[k])[0]:
                continue
            g = float(np.linalg.norm(hands[k][0] - p) - np.linalg.norm(hit - p))
            if g > gain:
                best, gain = k, g
        if best is not None:
            hands[best] = (hit, 0.0, {top_name: 0})
            return True
    return False
