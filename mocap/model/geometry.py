"""Point and ray geometry the rig and the fusion share: the two-ray midpoint, batched
linear (DLT) triangulation, RMS reprojection error and a fast (3,) cross product.
Pure numpy; metres, world frame, pixels as the callers give them."""

from __future__ import annotations

import numpy as np


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The cross product of two (3,) vectors, the same as ``np.cross`` (whose
    generality costs 15 times as long on one pair; the fusion takes a dozen a frame)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def closest_point_midpoint(
    o1: np.ndarray, d1: np.ndarray, o2: np.ndarray, d2: np.ndarray
) -> np.ndarray:
    """Midpoint of the shortest segment between two rays (or lines).

    Args:
        o1, o2: (N, 3) float64 ray origins, world metres.
        d1, d2: (N, 3) float64 ray directions (need not be unit).
    Returns:
        (N, 3) float64, world metres; NaN where an input is NaN or the rays are parallel.
    """
    o1, d1, o2, d2 = (np.asarray(v, dtype=np.float64).reshape(-1, 3) for v in (o1, d1, o2, d2))
    w0 = o1 - o2
    a = np.einsum("ij,ij->i", d1, d1)
    b = np.einsum("ij,ij->i", d1, d2)
    c = np.einsum("ij,ij->i", d2, d2)
    d = np.einsum("ij,ij->i", d1, w0)
    e = np.einsum("ij,ij->i", d2, w0)
    den = a * c - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        bad = np.abs(den) < 1e-12 * np.maximum(a * c, 1e-300)
        den = np.where(bad, np.nan, den)
        s = (b * e - c * d) / den
        u = (a * e - b * d) / den
    return 0.5 * ((o1 + s[:, None] * d1) + (o2 + u[:, None] * d2))


def dlt_points(P: np.ndarray, norm: np.ndarray) -> np.ndarray:
    """Batched linear triangulation.

    Args:
        P: (C, 3, 4) float64 ``[R | t]`` per camera (normalised-coordinate projections).
        norm: (C, N, 2) float64 normalised image coordinates, NaN where unseen.
    Returns:
        (N, 3) float64 world points; NaN where fewer than two views saw the point.
    """
    seen = np.all(np.isfinite(norm), axis=2)  # (C, N)
    x = np.where(seen[..., None], norm, 0.0)
    # Two rows per view: x * P[2] - P[0] and y * P[2] - P[1]; unseen views are zeroed.
    r1 = x[..., 0:1] * P[:, None, 2, :] - P[:, None, 0, :]
    r2 = x[..., 1:2] * P[:, None, 2, :] - P[:, None, 1, :]
    A = np.concatenate([r1 * seen[..., None], r2 * seen[..., None]], axis=0)
    A = np.transpose(A, (1, 0, 2))  # (N, 2C, 4)
    points = np.full((norm.shape[1], 3), np.nan)
    ok = seen.sum(axis=0) >= 2
    if ok.any():
        _, _, vt = np.linalg.svd(A[ok])
        X = vt[:, -1, :]
        with np.errstate(divide="ignore", invalid="ignore"):
            points[ok] = X[:, :3] / X[:, 3:4]
    return points


def reprojection_rms(projected: np.ndarray, observed: np.ndarray) -> np.ndarray:
    """RMS pixel distance per point over the views that saw it.

    Args:
        projected, observed: (C, N, 2) float64 pixels; NaN in ``observed`` = unseen.
    Returns:
        (N,) float64 pixels, NaN where no view contributed.
    """
    sq = np.sum((projected - observed) ** 2, axis=2)  # (C, N)
    used = np.isfinite(sq)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.sqrt(np.where(used, sq, 0.0).sum(axis=0) / used.sum(axis=0))
