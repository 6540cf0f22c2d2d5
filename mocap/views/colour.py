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


def skin_blobs(
    skin: np.ndarray, params: SkinParams, box: tuple[int, int, int, int] | None = None
) -> list[tuple[np.ndarray, np.ndarray]]:
    """The skin blobs of at least ``params.min_area`` pixels (their outline's area):
    per blob, its outline (P, 2) float64 pixels and both ends of its long axis (2, 2),
    found on the outline: a region's extremes along any direction lie on its boundary.

    ``box``: ``(x0, y0, x1, y1)`` outside which ``skin`` is empty (only it is traced).
    """
    if box is not None:  # only the box holds skin: trace there (a pixel's margin kept,
        # as the tracer leaves an image's edge row out)
        h, w = skin.shape
        x0, y0 = max(0, box[0] - 2), max(0, box[1] - 2)
        sub = skin[y0 : min(h, box[3] + 2), x0 : min(w, box[2] + 2)]
        contours, _ = cv2.findContours(sub, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE,
                                       offset=(x0, y0))
    else:
        contours, _ = cv2.findContours(skin, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    out = []
    for c in contours:
        m = cv2.moments(c)
        if m["m00"] < params.min_area:
            continue
        pts = c.reshape(-1, 2).astype(np.float64)
        # the long axis from the region's second moments
        angle = 0.5 * np.arctan2(2.0 * m["mu11"], m["mu20"] - m["mu02"])
        proj = pts @ np.array([np.cos(angle), np.sin(angle)])
        # both ends: which one is the tip (the other the shoulder or elbow end) is
        # decided in 3D, where a hand tip cannot lie at its shoulder
        out.append((pts, np.stack([pts[np.argmin(proj)], pts[np.argmax(proj)]])))
    return out


def blob_ends(
    blobs: list[tuple[np.ndarray, np.ndarray]],
    head: np.ndarray | None,
    height_px: float,
    params: SkinParams,
) -> np.ndarray:
    """Hand-tip candidates, (2K, 2) float64 pixels: both ends of each of
    :func:`skin_blobs`' blobs (rows 2k and 2k + 1) that does not reach within
    ``params.head_radius`` of the region's height of the head (the face and neck)."""
    out = []
    has_head = head is not None and bool(np.all(np.isfinite(head)))
    for pts, ends in blobs:
        if has_head and np.min(np.hypot(*(pts - head).T)) < params.head_radius * height_px:
            continue
        out.append(ends)
    return np.concatenate(out) if out else np.zeros((0, 2))


def hand_candidates(
    skin: np.ndarray,
    head: np.ndarray | None,
    height_px: float,
    params: SkinParams,
    box: tuple[int, int, int, int] | None = None,
) -> np.ndarray:
    """Hand-tip candidates from skin blobs, (2K, 2) float64 pixels: :func:`blob_ends`
    of :func:`skin_blobs` (the views split the two: the blobs need no hints, the
    head does)."""
    return blob_ends(skin_blobs(skin, params, box), head, height_px, params)
