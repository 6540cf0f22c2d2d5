"""The person's region in a cleaned foreground mask: the largest connected region and,
where a band of the background's colour cut the person in two, the regions near it
joined to it (:func:`mocap.views.silhouette.silhouette`'s last step)."""

from __future__ import annotations

import cv2
import numpy as np


def largest_component(mask: np.ndarray, min_area: float = 0.0, join_px: int = 0,
                      min_piece: float = 0.25, stack_gap: float = 0.0,
                      stack_min: float = 0.02, stack_width: float = 0.6,
                      info: dict | None = None) -> np.ndarray:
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

    ``stack_gap`` > 0: then a region of at least ``stack_min`` times the kept area and
    ``stack_width`` times its width that lies above or below what is kept, across a
    band up to ``stack_gap`` times the height of the two, joins too (:func:`_stack`):
    the person cut across by a band wider than ``join_px`` (a shirt of the wall's
    colour between the head and shoulders and trousers that are not; the stripes of
    a shirt whose other colour is the wall's). ``info``: a dict that then gets
    ``own_top``, the top row of what was kept before any such region joined (only where
    one did).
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
    if join_px > 0:
        _join_near(out, contours, hierarchy, [i for i in outer if i != k and areas[i] >=
                                              min_piece * min_area * mask.size], join_px)
    if stack_gap > 0:
        kept = cv2.countNonZero(out)
        top = int(np.flatnonzero(cv2.reduce(out, 1, cv2.REDUCE_MAX).ravel())[0])
        pieces = [i for i in outer if i != k and areas[i] >= stack_min * kept]
        _stack(out, contours, hierarchy, pieces, stack_gap, stack_width)
        if info is not None and cv2.countNonZero(out) > kept:
            info["own_top"] = top
    return out


def _join_near(out: np.ndarray, contours, hierarchy, pieces: list[int], join_px: int) -> None:
    """:func:`largest_component`'s ``join_px`` step, in place on ``out``."""
    near = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * join_px + 1,) * 2)
    h, w = out.shape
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


MIN_COLUMNS = 3
"""The least columns a stacked piece's band is filled in (no one-pixel bridges)."""


def _stack(out: np.ndarray, contours, hierarchy, pieces: list[int], gap: float,
           min_width: float) -> None:
    """Join to ``out`` (in place) each of ``pieces`` (contour indices) not yet in it, at
    least ``min_width`` times as wide, that lies above or below it across a band of at
    most ``gap`` times the height of the two together: in every column both hold, the
    rows between the piece's edge and the kept region's facing edge are filled where
    they are that close (a torso's width of band, no lens). In rounds: a stripe may
    reach what is kept only through the one below it. (A narrower piece, a head alone
    above a shirt lost whole, would stand on a neck the band makes up; the trunk is
    then found from the head above the hull: :func:`mocap.fusion.trunk.head_above_hull`.)"""
    h = out.shape[0]
    while pieces:  # (a piece may reach what is kept only through another one: rounds)
        joined = []
        ys = np.flatnonzero(cv2.reduce(out, 1, cv2.REDUCE_MAX).ravel())
        xs = np.flatnonzero(cv2.reduce(out, 0, cv2.REDUCE_MAX).ravel())
        for i in pieces:
            x, y, bw, bh = cv2.boundingRect(contours[i])
            if bw < min_width * (xs[-1] - xs[0] + 1) or x > xs[-1] or x + bw <= xs[0]:
                continue
            limit = gap * (max(ys[-1], y + bh - 1) - min(ys[0], y) + 1)
            # (the rows a band can reach: the piece's and ``limit`` beyond them)
            r0, r1 = max(0, y - int(limit) - 2), min(h, y + bh + int(limit) + 2)
            own = np.zeros((r1 - r0, bw), np.uint8)
            cv2.drawContours(own, contours, i, 255, cv2.FILLED, hierarchy=hierarchy,
                             maxLevel=1, offset=(-x, -r0))
            kept = out[r0:r1, x : x + bw]
            o, q = own > 0, kept > 0
            if np.any(o & q):
                joined.append(i)  # (already in: joined as near, or under a band)
                continue
            cols = o.any(axis=0) & q.any(axis=0)
            if not cols.any():
                continue
            rows = np.arange(r0, r1)[:, None]
            o_top = np.where(o, rows, h).min(axis=0)
            o_bot = np.where(o, rows, -1).max(axis=0)
            # the kept region's nearest rows below the piece's bottom, above its top
            q_below = np.where(q & (rows > o_bot), rows, h).min(axis=0)
            q_above = np.where(q & (rows < o_top), rows, -1).max(axis=0)
            down = cols & (q_below < h) & (q_below - o_bot - 1 <= limit)
            up = cols & (q_above >= 0) & (o_top - q_above - 1 <= limit)
            if np.count_nonzero(down) + np.count_nonzero(up) < MIN_COLUMNS:
                continue
            fill = down & (rows > o_bot) & (rows < q_below)
            fill |= up & (rows < o_top) & (rows > q_above)
            kept[o | fill] = 255
            joined.append(i)
        if not joined:
            break
        pieces = [i for i in pieces if i not in joined]
