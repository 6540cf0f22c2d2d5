"""Contour analysis of a silhouette (the paper's section 3).

Centroid G, start point S where a ray straight up from G leaves the region, the
outer contour traced clockwise (as the image is seen, y down) from S, the feature
``Lv(i) = |P_i - S|^2 + |P_i - G|^2`` (eq. 1) whose local maxima are the contour's
convex points, and a k-cosine curvature for the top camera.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class Contour:
    """The outer contour of a person region.

    Attributes:
        points: (N, 2) float64 pixels (x, y), clockwise as displayed, points[0] = S.
        centroid: (2,) float64 pixels, the region centroid G.
        start: (2,) float64 pixels, the start point S.
        area: region area, pixels.
    """

    points: np.ndarray
    centroid: np.ndarray
    start: np.ndarray
    area: float

    def __len__(self) -> int:
        return len(self.points)


def region_centroid(mask: np.ndarray) -> tuple[np.ndarray, float]:
    """Centroid (2,) float64 pixels and area (pixels) of a (H, W) uint8 mask."""
    m = cv2.moments(mask, binaryImage=True)
    if m["m00"] <= 0:
        return np.full(2, np.nan), 0.0
    return np.array([m["m10"] / m["m00"], m["m01"] / m["m00"]]), float(m["m00"])


def trace_contour(mask: np.ndarray, box: tuple[int, int, int, int] | None = None
                  ) -> Contour | None:
    """Trace the region's outer contour clockwise from S; None for an empty mask.

    ``box`` ``(x0, y0, x1, y1)``, when given, must contain the whole region: only it is
    examined (faster); the result is in full-image pixels all the same.
    """
    if box is not None:
        x0, y0, x1, y1 = box
        h, w = mask.shape
        x0, y0, x1, y1 = max(0, x0 - 2), max(0, y0 - 2), min(w, x1 + 2), min(h, y1 + 2)
        c = trace_contour(mask[y0:y1, x0:x1])
        if c is None:
            return None
        off = np.array([x0, y0], dtype=np.float64)
        return Contour(points=c.points + off, centroid=c.centroid + off, start=c.start + off,
                       area=c.area)
    g, area = region_centroid(mask)
    if area == 0:
        return None
    found, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not found:
        return None
    pts = max(found, key=len).reshape(-1, 2).astype(np.float64)
    # Shoelace area in image coordinates (y down): positive = clockwise as displayed.
    x, y = pts[:, 0], pts[:, 1]
    if np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) < 0:
        pts = pts[::-1]
    s = start_point(mask, g)
    i0 = int(np.argmin(np.sum((pts - s) ** 2, axis=1)))
    pts = np.roll(pts, -i0, axis=0)
    return Contour(points=pts, centroid=g, start=pts[0].copy(), area=area)


def start_point(mask: np.ndarray, g: np.ndarray) -> np.ndarray:
    """Where a ray straight up (image -y) from ``g`` leaves the region, (2,) pixels.

    When G lies outside the region (a bent figure) the ray's first entry is used.
    """
    h, w = mask.shape
    cx = int(np.clip(round(g[0]), 0, w - 1))
    cy = int(np.clip(round(g[1]), 0, h - 1))
    col = mask[: cy + 1, cx][::-1] > 0  # from G upward
    inside = np.flatnonzero(col)
    if len(inside) == 0:
        return np.array([float(cx), float(cy)])
    first = inside[0]
    gaps = np.flatnonzero(~col[first:])
    exit_ = first + (gaps[0] if len(gaps) else len(col) - first)
    return np.array([float(cx), float(cy - exit_ + 1)])


def lv(points: np.ndarray, start: np.ndarray, centroid: np.ndarray) -> np.ndarray:
    """The paper's eq. 1, ``|P_i - S|^2 + |P_i - G|^2``: (N,) float64 pixels^2."""
    return np.sum((points - start) ** 2, axis=1) + np.sum((points - centroid) ** 2, axis=1)


def circular_smooth(values: np.ndarray, width: int) -> np.ndarray:
    """Moving average over a closed contour (wraps around), window ``2*width+1``."""
    if width <= 0:
        return values.astype(np.float64)
    k = np.ones(2 * width + 1) / (2 * width + 1)
    padded = np.concatenate([values[-width:], values, values[:width]])
    return np.convolve(padded, k, mode="valid")


def _circular_filter(values: np.ndarray, window: int, op) -> np.ndarray:
    """Running max (``cv2.dilate``) or min (``cv2.erode``) over ``±window`` on a closed
    contour's values, (N,) -> (N,)."""
    v = values.astype(np.float32)
    padded = np.concatenate([v[-window:], v, v[:window]])[None, :]
    out = op(padded, np.ones((1, 2 * window + 1), np.uint8), borderType=cv2.BORDER_REPLICATE)
    return out[0, window:-window].astype(np.float64)


def local_maxima(values: np.ndarray, window: int, prominence: float = 0.0) -> np.ndarray:
    """Indices of circular local maxima: the largest value within ``±window`` and higher
    by ``prominence`` than the lowest value on either side within that window.

    Args:
        values: (N,) float64 along a closed contour.
    Returns:
        (M,) int indices, increasing.
    """
    n = len(values)
    if n == 0:
        return np.zeros(0, dtype=int)
    window = max(1, min(window, (n - 1) // 2))
    v = values.astype(np.float32).astype(np.float64)  # the filters work in float32
    is_max = v >= _circular_filter(v, window, cv2.dilate)
    # break plateaus: keep the first index of equal neighbours
    is_max &= ~((v == np.roll(v, 1)) & np.roll(is_max, 1))
    if prominence > 0:
        # lowest value within the window on each side: a running min shifted by half
        half = (window + 1) // 2
        low = _circular_filter(v, half, cv2.erode)
        left = np.roll(low, half)  # min over [i - 2*half, i]
        right = np.roll(low, -half)  # min over [i, i + 2*half]
        is_max &= (v - np.maximum(left, right)) >= prominence
    return np.flatnonzero(is_max)


def k_cosine(points: np.ndarray, k: int) -> np.ndarray:
    """Curvature as the k-cosine: (N,) in [-1, 1], 1 = sharpest point, on a closed contour.

    cos of the angle between ``P[i-k] - P[i]`` and ``P[i+k] - P[i]``; a sharp tip gives
    a small angle (cos near 1), a straight run gives -1.
    """
    a = np.roll(points, k, axis=0) - points
    b = np.roll(points, -k, axis=0) - points
    na = np.linalg.norm(a, axis=1)
    nb = np.linalg.norm(b, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        c = np.einsum("ij,ij->i", a, b) / (na * nb)
    return np.nan_to_num(c, nan=-1.0)


def convex_sign(points: np.ndarray, k: int) -> np.ndarray:
    """(N,) float: > 0 where the clockwise contour turns convex (outward tip) at i."""
    a = points - np.roll(points, k, axis=0)
    b = np.roll(points, -k, axis=0) - points
    # clockwise on screen (y down) -> a convex corner turns right: cross > 0
    return a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
