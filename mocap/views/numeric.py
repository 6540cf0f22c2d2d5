"""Two numpy/OpenCV operations the per-frame image tests run many times, done faster
with the very same results.

- :func:`median`: ``np.median`` of a float array, without its generic machinery
  (about half the time on the few thousand values of a frame's samples).
- :func:`block_means`: an image's means over ``step x step`` blocks, rounded as
  ``cv2.resize(..., INTER_AREA)`` rounds them (about half the time on a VGA image in
  4 x 4 blocks: two exact halvings in float32 instead of OpenCV's area path).
"""

from __future__ import annotations

import cv2
import numpy as np


def median(values: np.ndarray) -> float:
    """``float(np.median(values))`` of a float array (any shape, NaN gives NaN), the
    same bits: the two middle values' mean is taken in the array's own type, as numpy
    takes it."""
    flat = np.asarray(values).reshape(-1)
    n = len(flat)
    if n == 0 or flat.dtype.kind != "f":
        return float(np.median(flat))
    k = n // 2
    part = np.partition(flat, (k - 1, k, n - 1) if n > 1 else (0,))
    if np.isnan(part[-1]):
        return float("nan")
    if n % 2:
        return float(part[k])
    return float((part[k - 1] + part[k]) / flat.dtype.type(2))


def block_means(image: np.ndarray, step: int) -> np.ndarray:
    """The (H / step, W / step[, C]) means of ``image``'s ``step x step`` blocks, uint8,
    equal to ``cv2.resize(image, (W // step, H // step), interpolation=cv2.INTER_AREA)``.

    Where ``step`` is 4 or 8 and divides both sides, the means come from halvings of a
    float32 copy (each an exact mean of two by two: the sums of eight-bit values and
    their quarters are exact in float32), rounded half to even as OpenCV's area path
    rounds them there; otherwise from ``cv2.resize`` itself (at 2 OpenCV rounds halves
    up, tested).
    """
    h, w = image.shape[:2]
    if step not in (4, 8) or h % step or w % step:
        return cv2.resize(image, (-(-w // step), -(-h // step)), interpolation=cv2.INTER_AREA)
    means = image.astype(np.float32)
    while step > 1:
        h, w, step = h // 2, w // 2, step // 2
        means = cv2.resize(means, (w, h), interpolation=cv2.INTER_LINEAR)
    return np.rint(means).astype(np.uint8)
