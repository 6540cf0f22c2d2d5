"""Consensus triangulation: one landmark, or a left/right pair, from every view that
offers candidates for it, the views that disagree left out (the paper's two-view stereo
is its smallest case). Pure functions; results are ``(point (3,), RMS reprojection
error px, {camera: index of the candidate used})`` or None.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from mocap.fusion.selection import UP
from mocap.model.geometry import closest_point_midpoint, cross
from mocap.model.rig import Rig


def in_reach(points: np.ndarray, reach: tuple | None) -> np.ndarray:
    """(N,) bool: which of ``points`` (N, 3) lie inside ``reach`` = ``(centre (3,),
    radius m[, inner radius m])`` and outside its inner sphere; all True without a
    reach (or with an unknown centre)."""
    if reach is None or not np.all(np.isfinite(reach[0])):
        return np.ones(len(points), bool)
    dist = np.linalg.norm(points - reach[0], axis=1)
    return (dist < reach[1]) & (dist > (reach[2] if len(reach) > 2 else 0.0))


@dataclass(frozen=True)
class Proposals:
    """Every two-view proposal of one pool of candidates and how each view confirms
    it: the geometry of :func:`consensus_point`, which does not depend on the
    landmark's prior, reach or bonus, so that two landmarks sharing a pool (left and
    right) compute it once.

    Attributes:
        names: the views with candidates; cand: their (K, 2) pixels; rays: theirs.
        threshold: the reprojection error (px) under which a view confirms.
        points: (P, 3) the proposals (two-ray midpoints), metres.
        which: (V, P) each view's candidate nearest to the proposal's projection;
        err: (V, P) its error, px; confirms: (V, P) err < threshold;
        count: (P,) confirming views; mean_err: (P,) their mean error.
        errors: (V, K, P) every candidate's error (inf: padding or taken);
        ends: (P, 2, 2) each proposal's two candidates as (view, index) rows.
    """

    names: list
    cand: list
    rays: dict
    threshold: float
    points: np.ndarray
    which: np.ndarray
    err: np.ndarray
    confirms: np.ndarray
    count: np.ndarray
    mean_err: np.ndarray
    errors: np.ndarray
    ends: np.ndarray

    def without(self, used: dict[str, int]) -> Proposals | None:
        """The proposals of the pool less the candidates ``used`` (camera -> index,
        as a result's): those of the other candidates, each view now confirming with
        its nearest remaining one -- what :func:`propose` gives on the smaller pool, in
        the same order, with candidates still indexed as in the whole pool. None when
        no proposal is left."""
        keep = np.ones(len(self.points), bool)
        errors = self.errors.copy()
        for n, i in used.items():
            v = self.names.index(n)
            errors[v, i] = np.inf
            for end in range(2):
                keep &= ~((self.ends[:, end, 0] == v) & (self.ends[:, end, 1] == i))
        if not keep.any():
            return None
        return _scored(self.names, self.cand, self.rays, self.threshold, self.points[keep],
                       errors[:, :, keep], self.ends[keep])


def _scored(names, cand, rays, threshold, points, errors, ends) -> Proposals:
    which = np.argmin(errors, axis=1)  # (V, P)
    err = np.take_along_axis(errors, which[:, None], axis=1)[:, 0]
    inl = err < threshold
    count = inl.sum(axis=0)
    mean_err = np.where(inl, err, 0).sum(axis=0) / np.maximum(count, 1)
    return Proposals(names, cand, rays, threshold, points, which, err, inl, count, mean_err,
                     errors, ends)


@functools.lru_cache(maxsize=64)
def _pairs(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Every pair (i < j) of n candidates, read-only (shared by the cache)."""
    ii, jj = np.triu_indices(n, k=1)
    ii.setflags(write=False)
    jj.setflags(write=False)
    return ii, jj


def propose(
    rig: Rig, observations: dict[str, np.ndarray], threshold: float,
    rays: dict[str, tuple[np.ndarray, np.ndarray]] | None = None,
) -> Proposals | None:
    """The proposals of ``observations`` (camera -> (K, 2) pixels) for
    :func:`consensus_point`; None with fewer than two views or no pair."""
    names = [n for n in observations if len(observations[n])]
    if len(names) < 2:
        return None
    cand = [np.asarray(observations[n], dtype=np.float64).reshape(-1, 2) for n in names]
    sizes = [len(c) for c in cand]
    view_of = np.repeat(np.arange(len(cand)), sizes)
    index_of = np.arange(len(view_of)) - np.repeat(np.cumsum(sizes) - sizes, sizes)
    rays = rays if rays is not None else candidate_rays(rig, observations)
    origins = np.concatenate([rays[n][0] for n in names])
    dirs = np.concatenate([rays[n][1] for n in names])
    ii, jj = _pairs(len(view_of))
    keep = view_of[ii] != view_of[jj]
    ii, jj = ii[keep], jj[keep]
    if len(ii) == 0:
        return None
    props = closest_point_midpoint(origins[ii], dirs[ii], origins[jj], dirs[jj])  # (P, 3)
    projected = rig.project(props, names)  # (V, P, 2)
    # every view's candidates padded to the longest list (padding never nearest)
    kmax = max(len(c) for c in cand)
    obs_all = np.full((len(names), kmax, 2), np.inf)
    for v, c in enumerate(cand):
        obs_all[v, : len(c)] = c
    d = projected[:, None] - obs_all[:, :, None]  # (V, K, P, 2)
    e = np.sqrt(d[..., 0] ** 2 + d[..., 1] ** 2)
    e[~np.isfinite(e)] = np.inf
    ends = np.stack([np.stack([view_of[ii], index_of[ii]], 1),
                     np.stack([view_of[jj], index_of[jj]], 1)], 1)  # (P, 2, 2)
    return _scored(names, cand, rays, threshold, props, e, ends)


def clear_of(points: np.ndarray, avoid: tuple | None) -> np.ndarray:
    """(N,) bool: which of ``points`` (N, 3) lie outside every sphere of ``avoid`` =
    ``(centres (M, 3), radius m or (M,) radii)`` (unknown centres ignored); all True
    without one."""
    if avoid is None:
        return np.ones(len(points), bool)
    centres = np.asarray(avoid[0], dtype=np.float64).reshape(-1, 3)
    radii = np.broadcast_to(np.asarray(avoid[1], dtype=np.float64), (len(centres),))
    known = np.all(np.isfinite(centres), axis=1)
    d = np.linalg.norm(points[:, None] - centres[known][None], axis=2)
    return np.all(d > radii[known][None], axis=1)


def consensus_point(
    rig: Rig,
    observations: dict[str, np.ndarray],
    threshold: float,
    prior: np.ndarray | None = None,
    prior_radius: float = 0.5,
    reach: tuple[np.ndarray, float] | None = None,
    avoid: tuple[np.ndarray, float] | None = None,
    rays: dict[str, tuple[np.ndarray, np.ndarray]] | None = None,
    z_range: tuple[float, float] = (-0.2, 2.6),
    bonus: dict[str, np.ndarray] | None = None,
    proposals: Proposals | None = None,
) -> tuple[np.ndarray, float, dict[str, int]] | None:
    """Triangulate one feature from every view that reported a candidate for it,
    rejecting views whose candidates disagree (the pair-wise generalisation of the
    paper's view selection).

    Every pair of candidates in two different views proposes a point (two-ray
    midpoint); the proposal that the most views confirm (a candidate reprojecting
    within ``threshold`` px) wins, ties broken by the smaller error; then a DLT over
    the confirming candidates.

    Args:
        observations: camera name -> (K, 2) candidate pixels in that view (K >= 1).
        threshold: reprojection error in pixels for a view to count as confirming.
        prior: (3,) previous position: a proposal's score loses 0.45 per
            ``prior_radius`` metres from it (at most 0.9, less than one more view).
        reach: ``(centre (3,), radius m[, inner radius m])``: the point must lie within
            the sphere (a hand within arm's reach of its shoulder) and outside the
            inner one (a hand tip cannot touch its own shoulder).
        avoid: ``(points (M, 3), radius m or (M,) radii)``: places the point cannot
            be (a hand tip is not at either shoulder, where skin blobs also end).
        rays: camera -> (origins (K, 3), unit directions (K, 3)) of the candidates,
            when the caller has them already (see :func:`candidate_rays`).
        z_range: heights (metres) the point may have.
        bonus: camera -> (K,) score added when that candidate confirms (its 2D label
            names this landmark).
        proposals: :func:`propose` of these observations and threshold, when the
            caller has it already (another landmark of the same pool).
    Returns:
        (point (3,), RMS reprojection error px, {camera: index of the candidate
        used}), or None.
    """
    if proposals is None:
        proposals = propose(rig, observations, threshold, rays)
        if proposals is None:
            return None
    elif proposals.threshold != threshold:
        raise ValueError(f"consensus_point: proposals made with threshold "
                         f"{proposals.threshold}, asked for {threshold}")
    names, cand, rays = proposals.names, proposals.cand, proposals.rays
    props, which, inl = proposals.points, proposals.which, proposals.confirms
    count, mean_err = proposals.count, proposals.mean_err
    valid = np.all(np.isfinite(props), axis=1) & (count >= 2)
    valid &= (props[:, 2] > z_range[0]) & (props[:, 2] < z_range[1])
    valid &= in_reach(props, reach)
    valid &= clear_of(props, avoid)
    if not valid.any():
        return None
    # more confirming views win; among proposals as well confirmed, the one nearer the
    # previous position (a prior that only broke ties could never lock in a wrong point)
    score = count - mean_err / (threshold * 4)
    if bonus is not None:
        for v, n in enumerate(names):
            if n in bonus:
                b = np.asarray(bonus[n], dtype=np.float64)[which[v]]
                score = score + np.where(inl[v], b, 0.0)
    if prior is not None and np.all(np.isfinite(prior)):
        far = np.minimum(np.linalg.norm(props - prior, axis=1) / prior_radius, 2.0)
        score = score - 0.45 * far
    score = np.where(valid, score, -np.inf)
    best = int(np.argmax(score))
    used = {names[v]: int(which[v, best]) for v in range(len(names)) if inl[v, best]}
    point = refine_point(np.stack([rays[n][0][k] for n, k in used.items()]),
                         np.stack([rays[n][1][k] for n, k in used.items()]))
    e = None
    if point is not None and not (
        reach is not None and np.all(np.isfinite(reach[0]))
        and np.linalg.norm(point - reach[0]) >= reach[1]
    ):
        obs = np.stack([cand[names.index(n)][k] for n, k in used.items()])
        proj = rig.project(point[None], list(used))[:, 0]
        e = float(np.sqrt(np.mean(np.sum((proj - obs) ** 2, axis=1))))
    if e is None:
        point, e = props[best], float(mean_err[best])
    return point, e, used


def candidate_rays(rig: Rig, observations: dict[str, np.ndarray]) -> dict:
    """camera -> (origins (K, 3), unit directions (K, 3)) of its candidate pixels (K, 2)."""
    out = {}
    for n, obs in observations.items():
        if len(obs):
            out[n] = rig[n].ray(np.asarray(obs, dtype=np.float64).reshape(-1, 2))
    return out


def refine_point(origins: np.ndarray, directions: np.ndarray) -> np.ndarray | None:
    """The point nearest (least squares) to rays (V >= 2) with ``origins`` (V, 3) and
    unit ``directions`` (V, 3); None when the rays are parallel or it lies behind one."""
    if len(directions) < 2:
        return None
    d, o = directions, origins
    # sum over rays of (I - d d^T) p = (I - d d^T) o
    a = len(d) * np.eye(3) - d.T @ d
    b = o.sum(axis=0) - d.T @ np.einsum("vi,vi->v", d, o)
    if abs(np.linalg.det(a)) < 1e-9:
        return None
    point = np.linalg.solve(a, b)
    if np.any(np.einsum("vi,vi->v", point - origins, directions) <= 0):
        return None
    return point


def pair_confidence(r) -> float:
    """A result's weight as the engine reports it: two views always roughly agree
    (their rays nearly cross), so a two-view result counts half."""
    return 1.0 if r is None or len(r[2]) > 2 else 0.5


def believable(r, prior: np.ndarray | None, min_views: int, radius: float) -> bool:
    """Whether a :func:`consensus_point` result (not None) stands: confirmed by at least
    ``min_views`` views, or within ``radius`` metres of the (3,) prior (where the
    landmark just was, two views suffice)."""
    if r is None or len(r[2]) >= min_views:
        return r is not None
    return prior is not None and bool(np.all(np.isfinite(prior))) and \
        float(np.linalg.norm(r[0] - prior)) <= radius


def consensus_pair(
    rig: Rig,
    pools: dict[str, np.ndarray],
    threshold: float,
    priors: tuple[np.ndarray | None, np.ndarray | None],
    reaches: tuple[tuple | None, tuple | None],
    avoid: tuple[np.ndarray, float] | None = None,
    z_range: tuple[float, float] = (-0.2, 2.6),
    labels: dict[str, np.ndarray] | None = None,
    label_bonus: float = 0.25,
    side: np.ndarray | None = None,
    side_bonus: float = 1.0,
    side_scale: float = 0.1,
    side_slope: float = 0.0,
    prior_weight: float = 0.45,
    prior_radius: float = 0.5,
    stale: tuple[bool, bool] = (False, False),
    believe=None,
    centre: np.ndarray | None = None,
):
    """Left and right of a pair (hands, feet) from the pooled candidates of both labels.

    A view's left/right labels come from 2D tracking and can be swapped; here each
    view's candidates of both labels form one pool, the first landmark takes the
    candidates that best agree (within its reach), the second what remains; both
    orders are tried and the one with more confirming views kept.

    Args:
        pools: camera -> (K, 2) candidate pixels (either label).
        priors, reaches: per landmark (left first), as for :func:`consensus_point`; an
            assignment also loses ``prior_weight`` per ``prior_radius`` metres (at most
            two) that each landmark moved from its prior.
        stale: per landmark, whether its prior is out of date (it was not found last
            frame): then the prior is not used and costs the most it can, whatever the
            landmark takes.
        believe: ``(k, result, prior) -> bool``, whether landmark ``k``'s result stands
            (e.g. :func:`believable`: enough views, or near its prior); one that does
            not is dropped before assignments are compared: two views' rays nearly
            cross almost anywhere, so such a pair must not outscore leaving the
            landmark unfound.
        labels: camera -> (K,) int, 0 or 1 where the view labelled the candidate as the
            left or right landmark, -1 unlabelled: a confirming candidate whose label
            agrees adds ``label_bonus`` (labels count, but less than geometry).
        side: (3,) the subject's left: an assignment that puts the left landmark
            ``side_scale`` metres or more to the left of the right one gains
            ``side_bonus`` and the mirror one loses it, in proportion below that (in
            the studio's motions the hands seldom cross over, the feet seldom: measured);
            ``side_scale`` grows by ``side_slope`` per metre the two are apart front to
            back (a facing a few degrees off moves the gap of a fore-aft pair most).
        centre: (3,) the body's midline point between the two (mid-shoulders for the
            hands): with only one of them found, ``side`` scores it against this
            instead (a hand found alone still belongs on its own side).
    Returns:
        (result_left, result_right), each as :func:`consensus_point` returns, or None.
    """
    full = {n: np.asarray(p, dtype=np.float64).reshape(-1, 2) for n, p in pools.items()}
    full_rays = candidate_rays(rig, full)
    full_tags = {n: np.asarray(labels[n]) for n in full} if labels is not None else None

    def one(k, remaining, rays, tags, proposals=None):
        bonus = ({n: np.where(t == k, label_bonus, 0.0) for n, t in tags.items()}
                 if tags is not None else None)
        prior = None if stale[k] else priors[k]
        r = consensus_point(rig, remaining, threshold, prior, reach=reaches[k], avoid=avoid,
                            rays=rays, z_range=z_range, bonus=bonus, proposals=proposals)
        return r if r is None or believe is None or believe(k, r, prior) else None

    def term(k, r, tags):
        """One landmark's share of an assignment's score."""
        t = len(r[2]) - 0.01 * r[1]
        p = priors[k]
        if stale[k]:
            t -= 2.0 * prior_weight  # as far as a prior can be: no preference
        elif p is not None and np.all(np.isfinite(p)):
            t -= prior_weight * min(np.linalg.norm(r[0] - p) / prior_radius, 2.0)
        if tags is not None:
            t += label_bonus * sum(tags[n][i] == k for n, i in r[2].items())
        return t

    def side_term(results):
        if side is None or (results[0] is None and results[1] is None):
            return 0.0
        if results[0] is None or results[1] is None:
            if centre is None or not np.all(np.isfinite(centre)):
                return 0.0
            k = 0 if results[0] is not None else 1
            d = (results[k][0] - centre) * (1.0 if k == 0 else -1.0)
        else:
            d = results[0][0] - results[1][0]
        gap = float(np.asarray(side) @ d)
        # the facing's error moves the lateral gap in proportion to how far apart the
        # two are front to back: a fore-aft pair's order says less
        ahead = abs(float(cross(np.asarray(side, np.float64), UP) @ d))
        scale = side_scale + side_slope * ahead
        return side_bonus * float(np.clip(gap / scale, -1.0, 1.0))

    def reachable(k, point):
        return bool(in_reach(point[None], reaches[k])[0])

    # each landmark alone on the whole pool; when they do not compete for a candidate,
    # either order gives these same two (the best of a pool is the best of any part
    # of it that still holds it) -- or the same two the other way round
    shared = propose(rig, full, threshold, full_rays)
    if shared is None:
        return None, None
    first = [one(k, full, full_rays, full_tags, shared) for k in (0, 1)]
    if first[0] is None or first[1] is None:
        return tuple(first)
    if not any(first[1][2].get(n) == i for n, i in first[0][2].items()):
        keep = term(0, first[0], full_tags) + term(1, first[1], full_tags) + side_term(first)
        swapped = [first[1], first[0]]
        if reachable(0, swapped[0][0]) and reachable(1, swapped[1][0]):
            other = (term(0, swapped[0], full_tags) + term(1, swapped[1], full_tags)
                     + side_term(swapped))
            if other > keep:
                return tuple(swapped)
        return tuple(first)
    best, best_score = (None, None), -np.inf
    for order in ((0, 1), (1, 0)):
        results: list = [None, None]
        score = 0.0
        for step, k in enumerate(order):
            if step == 0:
                r = first[k]
            else:  # what the first left: the pool's proposals less its candidates
                rest = shared.without(results[order[0]][2])
                r = one(k, full, full_rays, full_tags, rest) if rest is not None else None
            results[k] = r
            if r is not None:
                score += term(k, r, full_tags)
        score += side_term(results)
        if score > best_score:
            best, best_score = tuple(results), score
    return best
