"""The person's region in a cleaned foreground mask: the largest connected region and,
where a band of the background's colour cut the person in two, the regions near it
joined to it (:func:`mocap.views.silhouette.silhouette`'s last step)."""

from __future__ import annotations

import cv2
import numpy as np


def largest_component(mask: np.ndarray, min_area: float = 0.0, join_px: int = 0,
                      min_piece: float = 0.25) -> np.ndarray:
    """Keep the largest 8-connected region of ``mask`` (H, W) uint8, holes kept, and,
    with ``join_px``, the regions near it, joined to it.

    Returns an all-zero mask when the largest region covers less than ``min_area`` of
    the image. A region is redrawn from its outer contour and its holes' contours
    (OpenCV's two-level hierarchy), pixel for pixel the same as labelling the
    components and several times faster.

    ``join_px`` > 0: a region of at least ``min_piece`` times ``min_area`` of the image
    that comes within ``join_px`` pixels of what is kept is kept too (the person cut in
    two where a band of them matches the background: a shirt's shaded hem, a belt of
    the wall's colour), and the gap between them is filled: the pixels within
    ``join_px`` of both, so the result stays one region and no concavity of either is
    filled.
    """
    contours, hierarchy = cv2.findContours(mask, cv2.RETR_CCOMP, cv2.CHAIN_APPROX_SIMPLE)
    out = np.zeros_like(mask)
    if not contours:
        return out
    outer = [i for i in range(len(contours)) if hierarchy[0][i][3] < 0]
    areas = {i: cv2.contourArea(contours[i]) for i in outer}
    k = max(outer, key=areas.__getitem__)
    cv2.drawContours(out, contours, k, 255, cv2.FILLED, hierarchy=hierarchy, maxLevel=1)
    if cv2.countNonZero(out) < min_area * mask.size:
        return np.zeros_like(mask)
    if join_px <= 0:
        return out
    pieces = [i for i in outer if i != k and areas[i] >= min_piece * min_area * mask.size]
    near = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * join_px + 1,) * 2)
    h, w = mask.shape
    while pieces:
        kept = out.copy()  # what was kept when this round began
        joined = []
        for i in pieces:
            # in a window 2 join_px beyond the piece's box, the dilations that matter
            # (within join_px of the piece) are exact
            x, y, bw, bh = cv2.boundingRect(contours[i])
            x0, y0 = max(0, x - 2 * join_px), max(0, y - 2 * join_px)
            x1, y1 = min(w, x + bw + 2 * join_px), min(h, y + bh + 2 * join_px)
            window = kept[y0:y1, x0:x1]
            if cv2.countNonZero(window) == 0:
                continue
            own = np.zeros_like(window)
            cv2.drawContours(own, contours, i, 255, cv2.FILLED, hierarchy=hierarchy,
                             maxLevel=1, offset=(-x0, -y0))
            reach = cv2.dilate(window, near)
            if cv2.countNonZero(cv2.bitwise_and(own, reach)) == 0:
                continue
            gap = cv2.bitwise_and(cv2.dilate(own, near), reach)
            view = out[y0:y1, x0:x1]
            cv2.bitwise_or(view, cv2.bitwise_or(own, gap), dst=view)
            joined.append(i)
        if not joined:
            break
        pieces = [i for i in pieces if i not in joined]
    return out
