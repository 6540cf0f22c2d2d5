"""Colour cues (the paper's future work): skin-coloured parts of the silhouette.

A hand in front of the torso does not show on the silhouette's contour, but it still
shows by its colour. Skin is found with the conventional YCrCb box (Chai and Ngan,
"Face segmentation using skin-color map", 1999); the head's skin is removed, and each
remaining skin blob (a forearm and hand, or a hand) offers a hand-tip candidate at
the end of its long axis.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class SkinParams:
    """YCrCb skin box and blob limits.

    Attributes:
        cr, cb: inclusive ranges of the Cr and Cb channels (0-255).
        min_y: darkest luma that can still be called skin.
        min_area: smallest blob, pixels.
        head_radius: blobs reaching within this fraction of the region's height of
            the head top are the face and neck.
    """

    cr: tuple[int, int] = (135, 175)
    cb: tuple[int, int] = (80, 130)
    min_y: int = 80
    min_area: int = 25
    head_radius: float = 0.14


def skin_mask(image: np.ndarray, region: np.ndarray, box, params: SkinParams) -> np.ndarray:
    """(H, W) uint8 0/255: skin-coloured pixels of the person region inside ``box``.

    Args:
        image: (H, W, 3) uint8 BGR; region: (H, W) uint8 silhouette;
        box: ``(x0, y0, x1, y1)`` pixels to examine.
    """
    x0, y0, x1, y1 = box
    ycc = cv2.cvtColor(image[y0:y1, x0:x1], cv2.COLOR_BGR2YCrCb)
    lo = np.array([params.min_y, params.cr[0], params.cb[0]], np.uint8)
    hi = np.array([255, params.cr[1], params.cb[1]], np.uint8)
    sub = cv2.inRange(ycc, lo, hi) & region[y0:y1, x0:x1]
    out = np.zeros(region.shape, np.uint8)
    out[y0:y1, x0:x1] = cv2.morphologyEx(sub, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    return out


def hand_candidates(
    skin: np.ndarray,
    head: np.ndarray | None,
    height_px: float,
    params: SkinParams,
) -> np.ndarray:
    """Hand-tip candidates from skin blobs, (K, 2) float64 pixels.

    Each blob away from the head gives both ends of its long axis.
    """
    box = cv2.boundingRect(cv2.findNonZero(skin)) if skin.any() else None
    if box is None:
        return np.zeros((0, 2))
    bx, by, bw, bh = box
    n, labels, stats, _ = cv2.connectedComponentsWithStats(
        skin[by : by + bh, bx : bx + bw], connectivity=8)
    out = []
    for k in range(1, n):
        if stats[k, cv2.CC_STAT_AREA] < params.min_area:
            continue
        x, y, w, h = stats[k, :4]
        ys, xs = np.nonzero(labels[y : y + h, x : x + w] == k)
        pts = np.stack([xs + x + bx, ys + y + by], axis=1).astype(np.float64)
        if head is not None and np.all(np.isfinite(head)):
            if np.min(np.linalg.norm(pts - head, axis=1)) < params.head_radius * height_px:
                continue
        mean = pts.mean(axis=0)
        d = pts - mean
        _, v = np.linalg.eigh(d.T @ d)
        proj = d @ v[:, 1]
        # both ends: which one is the tip (the other the shoulder or elbow end) is
        # decided in 3D, where a hand tip cannot lie at its shoulder
        out.append(pts[np.argmin(proj)])
        out.append(pts[np.argmax(proj)])
    return np.array(out).reshape(-1, 2)

