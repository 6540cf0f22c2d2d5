"""Seeded sensor noise and per-frame gain for the studio's cameras.

Drawing fresh Gaussian noise for six 640x480 colour frames costs more than the whole
render budget, so each image size gets a small bank of pre-drawn noise images (from
the take's seed) and every frame takes a randomly placed window from one of them; the
window positions and the gains come from a generator seeded with ``(seed, frame,
stream)``, so any frame's noise can be drawn in any order and repeats exactly.
Noise is stored as its positive and negative parts in uint8 and applied with
saturating OpenCV adds, which keeps it at about 0.3 ms a frame.
"""

from __future__ import annotations

import cv2
import numpy as np

from app.studio.scene import Noise

BANK_LAYERS = 3
BANK_PAD = 61
"""Extra rows and columns in each bank image: the range of the random window offset."""
FRAME_STREAM, PLATE_STREAM, BANK_STREAM = 0, 1, 2


class SensorNoise:
    """Gaussian pixel noise of ``settings.sigma`` grey levels and a per-frame gain.

    Args:
        settings: ``noise`` section of the scene.
        seed: the take's seed.
        sizes: (width, height) of each camera, in rig order.
    """

    def __init__(self, settings: Noise, seed: int, sizes: list[tuple[int, int]]) -> None:
        self.settings, self.seed, self.sizes = settings, int(seed), list(sizes)
        self._banks: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}
        if settings.sigma > 0:
            rng = np.random.default_rng([self.seed, BANK_STREAM])
            for w, h in sorted(set(self.sizes)):
                shape = (BANK_LAYERS, h + BANK_PAD, (w + BANK_PAD) * 3)
                n = np.rint(rng.standard_normal(shape, np.float32) * settings.sigma)
                n = np.clip(n, -255, 255)
                self._banks[(w, h)] = (
                    np.maximum(n, 0).astype(np.uint8),
                    np.maximum(-n, 0).astype(np.uint8),
                )

    def gains(self, frame: int) -> np.ndarray:
        """(C,) float64 per-camera gains of ``frame``, uniform in [1 - gain, 1 + gain]."""
        g = self.settings.gain
        if g == 0:
            return np.ones(len(self.sizes))
        rng = np.random.default_rng([self.seed, FRAME_STREAM, int(frame), 0])
        return 1.0 + rng.uniform(-g, g, size=len(self.sizes))

    def apply(self, images: list[np.ndarray], frame: int | None) -> None:
        """Add noise in place to (H, W, 3) uint8 images, in rig order; ``frame=None``
        draws the background plates' noise (a stream of its own)."""
        if self.settings.sigma <= 0:
            return
        key = [self.seed, PLATE_STREAM] if frame is None else [self.seed, FRAME_STREAM, frame, 1]
        rng = np.random.default_rng(key)
        picks = rng.integers(0, [BANK_LAYERS, BANK_PAD, BANK_PAD], size=(len(images), 3))
        for img, (layer, dy, dx), size in zip(images, picks, self.sizes, strict=True):
            w, h = size
            pos, neg = self._banks[size]
            flat = img.reshape(h, w * 3)
            cols = slice(3 * dx, 3 * (dx + w))
            cv2.add(flat, pos[layer, dy : dy + h, cols], dst=flat)
            cv2.subtract(flat, neg[layer, dy : dy + h, cols], dst=flat)
