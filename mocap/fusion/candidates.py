"""What each view offers as 2D candidates for a landmark, from its analysis record.

The fusion (:mod:`mocap.fusion.selection`) triangulates whatever the views offer; these pure
functions decide what that is: the tracked feature labels, the contour maxima the
tracking left unlabelled, the ends of skin-coloured blobs. Pixels are distorted image
pixels, ``(K, 2) float64``.
"""

from __future__ import annotations

from collections.abc import Collection, Mapping, Sequence

import numpy as np

from mocap.views.analyzer import ViewRecord

SAME_PX = 6.0
"""Candidates nearer than this (pixels) to one already offered are the same point."""


def _new(q: np.ndarray, taken: Sequence[np.ndarray]) -> bool:
    return all(np.hypot(*(q - g)) > SAME_PX for g in taken)


def labelled(
    records: Mapping[str, ViewRecord], names: Sequence[str],
    below: Mapping[str, float] | None = None,
) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Each view's features labelled as any of ``names`` (a left/right pair), pooled:
    ``(pools, labels)``, camera -> (K, 2) pixels and camera -> (K,) int, the index in
    ``names`` of the label, -1 unlabelled. A view that lost one of the labels also
    offers its unlabelled contour maxima below image row ``below[camera]`` (the feet:
    a view's labels swap or vanish as the legs cross in it)."""
    pools, labels = {}, {}
    for n, rec in records.items():
        got = [(rec.features[f], k) for k, f in enumerate(names) if f in rec.features]
        if below is not None and n in below and len(got) < len(names):
            got += [(q, -1) for q in rec.maxima
                    if q[1] > below[n] and _new(q, [g[0] for g in got])]
        if got:
            pools[n] = np.array([g[0] for g in got])
            labels[n] = np.array([g[1] for g in got])
    return pools, labels


def skin(records: Mapping[str, ViewRecord], names: Sequence[str],
         believed: Collection[str] | None = None) -> dict[str, np.ndarray]:
    """camera -> (K, 2) pixels: the features labelled as ``names`` plus both ends of
    each skin-coloured blob (a hand off the contour, in front of the body) -- of the
    views in ``believed`` only (None: every view's)."""
    out = {}
    for n, rec in records.items():
        blobs = list(rec.colour_hands) if believed is None or n in believed else []
        pts = [rec.features[f] for f in names if f in rec.features] + blobs
        if pts:
            out[n] = np.array(pts)
    return out


def skin_far_ends(
    ends: Mapping[str, np.ndarray], near: Mapping[str, np.ndarray],
    radius: float | Mapping[str, float],
) -> dict[str, np.ndarray]:
    """camera -> (K, 2) pixels: the far ends of the skin blobs that have one end within
    ``radius`` px (or ``radius[camera]``) of ``near[camera]`` (2,) (where a point
    projects in that view), from
    each view's blob ends ``ends[camera]`` ((2K, 2), as ``ViewRecord.colour_hands``): a
    forearm's blob runs from the elbow to the hand, so from a point at one end these
    are the other; views with none are left out."""
    out = {}
    for n, q in near.items():
        e = ends.get(n)
        if e is None or len(e) < 2:
            continue
        rad = radius[n] if isinstance(radius, Mapping) else radius
        close = np.flatnonzero(np.hypot(*(e - q).T) <= rad)
        if len(close):
            out[n] = e[close ^ 1]
    return out


def untracked_maxima(records: Mapping[str, ViewRecord]) -> dict[str, np.ndarray]:
    """camera -> (K, 2) pixels: each view's contour maxima that its 2D tracking did not
    call the head or a foot (one it calls a hand may be a foot kicked up: whether a
    hand can reach it is for 3D to say); views with none are left out."""
    pool = {}
    for name, rec in records.items():
        taken = [q for f, q in rec.features.items() if not f.endswith("_hand")]
        free = [q for q in rec.maxima if _new(q, taken)]
        if free:
            pool[name] = np.array(free)
    return pool
