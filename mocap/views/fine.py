"""The fine foreground test: colour a few grey levels off the background's, below
what one noisy pixel can tell, found on the image and the background both smoothed.

One level down the Gaussian pyramid (:func:`cv2.pyrDown`) and a further 3x3 Gaussian,
8-bit video's noise is 5-6 times smaller than a pixel's; the threshold is set from that
frame's own smoothed distortion. A shadow keeps the background's colour and never
brightens; a background clipped at white has lost its colour (a shadow on it changes
its chromaticity), so there the colour test says nothing.
:func:`mocap.views.silhouette.silhouette` joins this mask to the single-pixel test's.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import cv2
import numpy as np

from mocap.views.numeric import median

if TYPE_CHECKING:
    from mocap.views.silhouette import Background, SilhouetteParams

_ONES = np.ones((1, 3), np.float32)


def _ellipse(size: int) -> np.ndarray:
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size, size))


@dataclass(frozen=True)
class FineTest:
    """The smoothed-pair test of one camera (see the module's docstring), with the
    noise levels measured on one frame (:meth:`measured`). It works on the Gaussian
    pyramid's next level (:func:`cv2.pyrDown`: a 5x5 Gaussian, then every other pixel
    kept) smoothed once more by a 3x3 Gaussian, a quarter of the pixels, its mask
    brought back to full size: the noise of 8-bit video 5-6 times smaller.

    Attributes:
        smooth: (ceil(H / 2), ceil(W / 2), 3) float32, the background's next level (+1,
            as :class:`Background`).
        inv_norm2: the same size, float32, ``1 / |smooth|^2``.
        clipped: the same size, bool: background clipped at white (no colour test).
        chroma2: squared colour distortion above which a smoothed pixel is foreground.
        bright: brightness ratio, over the frame's gain, above which it is foreground.
    """

    smooth: np.ndarray
    inv_norm2: np.ndarray
    clipped: np.ndarray
    chroma2: float = float("inf")
    bright: float = float("inf")

    @classmethod
    def of(cls, bg: Background, params: SilhouetteParams) -> FineTest:
        smooth = cv2.GaussianBlur(cv2.pyrDown(bg.image), (3, 3), 0)
        plate = bg.image - 1.0
        clipped = cv2.dilate((plate.max(axis=2) >= params.clip).astype(np.uint8),
                             _ellipse(5))[::2, ::2] > 0
        return cls(smooth, 1.0 / cv2.transform(smooth * smooth, _ONES), clipped)

    def measured(self, image: np.ndarray, params: SilhouetteParams) -> FineTest:
        """This test with its thresholds from ``image`` (the person covering a small
        share of it): every 4th smoothed pixel's colour distortion and brightness ratio
        against the smoothed background, their spread. The distortion's typical square
        is taken from its lower quartile (for noise alone, a square of two normal
        parts: 0.575 of its median's 1.386), which the person's pixels, in the upper
        tail, hardly move."""
        alpha, chroma2 = self._ratio(_smoothed(image), np.s_[:, :])
        a, c = alpha[1::4, 1::4], chroma2[1::4, 1::4]
        gain = median(a)
        spread = 1.4826 * median(np.abs(a - gain))
        typical = float(np.percentile(c, 25)) * (1.386 / 0.575)
        return FineTest(self.smooth, self.inv_norm2, self.clipped,
                        max(params.fine_min**2, params.fine_k**2 * typical),
                        1.0 + max(params.fine_min_bright,
                                  params.fine_k * spread / max(gain, 1e-6)))

    def _ratio(self, smoothed: np.ndarray, box) -> tuple[np.ndarray, np.ndarray]:
        b = self.smooth[box]
        dot = cv2.transform(cv2.multiply(smoothed, b), _ONES)
        alpha = cv2.multiply(dot, self.inv_norm2[box])
        return alpha, cv2.subtract(cv2.transform(cv2.multiply(smoothed, smoothed), _ONES),
                                   cv2.multiply(dot, alpha))

    def mask(self, image: np.ndarray, roi: tuple[int, int, int, int], gain: float,
             params: SilhouetteParams) -> np.ndarray:
        """(y1 - y0, x1 - x0) uint8 0/255: the box's pixels the fine test calls
        foreground, eroded by ``params.fine_erode``."""
        x0, y0, x1, y1 = roi
        X0, Y0 = x0 & ~1, y0 & ~1  # on the level's grid
        small = _smoothed(image[Y0:y1, X0:x1])
        h, w = small.shape[:2]
        box = np.s_[Y0 // 2 : Y0 // 2 + h, X0 // 2 : X0 // 2 + w]
        alpha, chroma2 = self._ratio(small, box)
        sure = ((chroma2 > self.chroma2) & ~self.clipped[box]) | (alpha > gain * self.bright)
        out = np.repeat(np.repeat(sure.view(np.uint8), 2, axis=0), 2, axis=1)
        out = out[y0 - Y0 : y1 - Y0, x0 - X0 : x1 - X0] * np.uint8(255)
        return cv2.erode(out, _ellipse(params.fine_erode)) if params.fine_erode > 1 else out


def _smoothed(image: np.ndarray) -> np.ndarray:
    """The :class:`FineTest`'s level of an 8-bit image, float32, +1 (smoothed in 8
    bits, rounded: a quarter of the pixels to convert)."""
    small = cv2.GaussianBlur(cv2.pyrDown(image), (3, 3), 0).astype(np.float32)
    return cv2.add(small, (1.0, 1.0, 1.0, 0.0))
