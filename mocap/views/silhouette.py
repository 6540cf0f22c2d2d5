"""Background subtraction: the person region in one camera image.

The background model is the empty scene (the paper captures it before the person
steps in), or, with no plate, the per-pixel median of the first frames. A pixel is
foreground when its colour departs from the background's *chromaticity* or its
brightness leaves the band a shadow or a gain change can explain (Horprasert et al.,
"A statistical approach for real-time robust background subtraction and shadow
detection", 1999): a shadow darkens a surface but keeps its colour.

That test, on single pixels, must stay above the sensor noise: clothing whose colour
differs from the wall's by less (a grey shirt before a grey wall, navy trousers before
a dark one) is lost. :class:`~mocap.views.fine.FineTest` adds the same colour test on
the image and the background both smoothed (their noise a few times smaller), its
threshold set from the smoothed pair's own measured spread, and a brightness test
above the frame's gain (a shadow never brightens); a background clipped at white gets
no fine colour test.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from mocap.errors import InputError
from mocap.views import agreement
from mocap.views.fine import FineTest
from mocap.views.floor import HULL, PERSON, SHADOW, STEP, Verdict
from mocap.views.regions import largest_component


@dataclass(frozen=True)
class SilhouetteParams:
    """Thresholds of :func:`silhouette` (defaults tuned for 8-bit video with sensor noise).

    Attributes:
        chroma: colour distortion (grey levels, after removing brightness) above which
            a pixel is foreground.
        dark: brightness ratio below which a pixel is foreground even with the
            background's colour (darker than any shadow).
        bright: brightness ratio above which a pixel is foreground.
        min_area: fraction of the image a person region must cover at least.
        open_px, close_px: sizes of the clean-up opening and closing kernels.
        step: examine every ``step``-th pixel in x and y (2: four times faster), the
            mask brought back to full resolution by interpolating its boundary.
        margin: with the other views' word (a :class:`~mocap.views.floor.Verdict`):
            a pixel the single-image test leaves to the background, darker than its
            background by more than ``margin`` (or three times the image's brightness
            spread, after its gain), is the person's where the other views say so.
        fine_k: the fine test (:class:`FineTest`) calls a pixel foreground when its
            smoothed colour distortion exceeds ``fine_k`` times the typical one of the
            smoothed background over the image (from its lower quartile,
            :meth:`FineTest.measured`), or at least ``fine_min`` grey levels, or its
            smoothed brightness exceeds the frame's gain by ``fine_k`` brightness
            spreads, or at least by ``fine_min_bright``; 0: no fine test.
        fine_erode: the fine test's mask is eroded by this kernel (pixels) before it
            joins: the smoothing spreads a strong edge outwards by a few pixels,
            where the single-pixel test is sure anyway.
        clip: a background pixel with a channel at or above this level (dilated by
            two pixels) is clipped: no fine colour test there.
        join_px: regions within this many pixels of the largest one join it, the gap
            between them filled (:func:`largest_component`); 0: the largest alone.
        stack_gap, stack_min, stack_width: regions above or below what is kept, across
            a band up to ``stack_gap`` of the two's height, of at least ``stack_min``
            of its area and ``stack_width`` of its width, join it, the band filled
            column by column (:func:`largest_component`); ``stack_gap`` 0: none.

    ``fine_k`` and ``fine_erode`` were chosen on studio varieties 1-16 (kick, 4 s;
    never on 1000 and up), by the engine's pooled median there, and on the studio's own
    look (20 s takes): 4 or 5 noise multiples found more on the varieties but let mp4
    ringing at the edges move the own look's kick left hand (p95 60 -> 354-480 mm); an
    erosion of 5 lowered its knees by 10 mm in four seeds. ``join_px`` was chosen on the
    same varieties against 5 and 13 (median of the pooled medians 56.5 mm alone, 56.0,
    55.8 and 55.9; the mean 121, 125, 119 and 116), the own look within 3 mm.
    """

    chroma: float = 18.0
    dark: float = 0.45
    bright: float = 1.25
    min_area: float = 0.002
    open_px: int = 3
    close_px: int = 7
    step: int = 1
    margin: float = 0.06
    fine_k: float = 6.0
    fine_min: float = 3.0
    fine_min_bright: float = 0.03
    fine_erode: int = 7
    clip: int = 250
    join_px: int = 9
    stack_gap: float = 0.2
    stack_min: float = 0.02
    stack_width: float = 0.6


@dataclass(frozen=True)
class Background:
    """A background model of one camera.

    Attributes:
        image: (H, W, 3) float32 BGR, grey levels.
        inv_norm2: (H, W) float32, ``1 / |B|^2`` per pixel (precomputed).
    """

    image: np.ndarray
    inv_norm2: np.ndarray

    @classmethod
    def from_plate(cls, plate: np.ndarray) -> Background:
        """From one image of the empty scene, (H, W, 3) uint8 BGR."""
        b = np.asarray(plate).astype(np.float32) + 1.0  # +1: never divide by zero
        n2 = cv2.transform(b * b, np.ones((1, 3), np.float32))
        return cls(image=b, inv_norm2=1.0 / n2)

    @classmethod
    def learn(cls, frames: Sequence[np.ndarray]) -> Background:
        """From frames in which the person moves: the per-pixel median.

        Pixels the person covers in fewer than half the frames come out as background.
        """
        if len(frames) == 0:
            raise InputError("Background.learn: no frames to learn the background from")
        return cls.from_plate(np.median(np.stack(frames), axis=0).astype(np.uint8))

    @property
    def size(self) -> tuple[int, int]:
        return self.image.shape[1], self.image.shape[0]


class Scratch:
    """Work arrays that :func:`foreground` reuses from call to call (a tracker keeps
    one): fresh temporaries cost a page fault per 4 KiB and evict the caches, which
    two processes analysing views side by side feel most (measured: the trackers of
    three views 7 % faster so, with another process doing the same)."""

    def __init__(self) -> None:
        self._buffers: dict[str, np.ndarray] = {}

    def get(self, key: str, shape: tuple[int, ...], dtype) -> np.ndarray:
        """A C-contiguous array of ``shape`` and ``dtype``, contents undefined."""
        size = math.prod(shape)
        buf = self._buffers.get(key)
        if buf is None or buf.size < size or buf.dtype != dtype:
            buf = self._buffers[key] = np.empty(size, dtype)
        return buf[:size].reshape(shape)


_ONES = np.ones((1, 3), np.float32)


@dataclass(frozen=True)
class ColourBoxes:
    """Two colour boxes around each pixel's background colour that decide most pixels
    of :func:`foreground` with two integer comparisons instead of its floating-point
    test, with the same result.

    Inside the *inner* box a colour is background: it differs from the background's
    by so little per channel that neither its colour distortion nor its brightness
    ratio can have left their bands. Outside the *outer* box it is foreground: no
    brightness in the band plus a distortion within ``chroma`` reaches it. Both keep a
    grey level or two of slack against the floating-point test's rounding. Inclusive
    bounds, (H, W, 3) uint8 each; the inner box lies inside the outer one.
    """

    inner_low: np.ndarray
    inner_high: np.ndarray
    outer_low: np.ndarray
    outer_high: np.ndarray

    @classmethod
    def of(cls, bg: Background, params: SilhouetteParams) -> ColourBoxes:
        plate = (bg.image - 1.0).astype(np.uint8)  # the test adds 1 to both colours
        level = np.arange(256, dtype=np.float64) + 1.0  # a channel's B, per plate value
        # outer: a background pixel is alpha B + r with alpha in [dark, bright] and
        # |r| <= chroma, so each channel of I + 1 lies in [dark B - chroma, bright B + chroma]
        # (per channel a function of its plate value: tables)
        outer_low = np.clip(np.floor(params.dark * level - params.chroma - 2.0), 0, 255)
        outer_high = np.clip(np.ceil(params.bright * level + params.chroma), 0, 255)
        outer_low = outer_low.astype(np.int16)[plate]
        outer_high = outer_high.astype(np.int16)[plate]
        # inner: a difference e per channel of at most t gives |e|^2 <= 3 t^2, and
        # both the distortion (<= |e|) and the ratio's departure from 1 (<= |e| / |B|)
        # must stay in their bands with a margin
        band = min(1.0 - params.dark, params.bright - 1.0)
        norm2 = cv2.transform(bg.image * bg.image, _ONES).astype(np.float64)  # |B|^2, exact
        limit = np.minimum(params.chroma**2, (band * np.sqrt(norm2)) ** 2)
        t = np.floor(np.sqrt(np.maximum(limit - 2.0, 0.0) / 3.0)).astype(np.int16)[..., None]
        if band <= 0:  # the background's own colour is foreground: no inner box
            t = np.full_like(t, -1)
        inner_low = np.maximum(plate - t, outer_low)
        inner_high = np.minimum(plate + t, outer_high)
        empty = inner_low > inner_high
        inner_low[empty], inner_high[empty] = 255, 0  # (inRange then finds nothing)
        return cls(*(a.astype(np.uint8) for a in (inner_low, inner_high, outer_low,
                                                    outer_high)))


def foreground(
    image: np.ndarray, bg: Background, params: SilhouetteParams,
    scratch: Scratch | None = None, roi: tuple[int, int, int, int] | None = None,
    boxes: ColourBoxes | None = None,
) -> np.ndarray:
    """Raw per-pixel foreground test, no clean-up.

    Args:
        image: (H, W, 3) uint8 BGR, the background's size.
        scratch: work arrays to reuse; the result then lives in it until the next call.
        roi: ``(x0, y0, x1, y1)`` pixel box to test (default: the whole image).
        boxes: the background's :class:`ColourBoxes` for ``params``: only the pixels
            they leave undecided get the floating-point test (the same mask; on studio
            frames 5-10 % of a box around the person are left; measured in the engine
            11.4 against 13.2 ns a pixel, 0.43 against 0.6 ms a view with warm caches).
    Returns:
        (y1 - y0, x1 - x0) uint8 mask of the box, 0 or 255.
    """
    s = scratch or Scratch()
    x0, y0, x1, y1 = roi if roi is not None else (0, 0, image.shape[1], image.shape[0])
    box = np.s_[y0:y1, x0:x1]
    if boxes is None:
        return _test(image[box], bg.image[box], bg.inv_norm2[box], params, s, "")
    h, w = y1 - y0, x1 - x0
    sub = image[box]
    inner = cv2.inRange(sub, boxes.inner_low[box], boxes.inner_high[box],
                        dst=s.get("inner", (h, w), np.uint8))
    fg = cv2.inRange(sub, boxes.outer_low[box], boxes.outer_high[box],
                     dst=s.get("fg", (h, w), np.uint8))  # (for now: not surely foreground)
    undecided = cv2.subtract(fg, inner, dst=inner)  # in the outer box, not the inner
    cv2.bitwise_not(fg, dst=fg)
    found = cv2.findNonZero(undecided)
    if found is not None:
        xy = found.reshape(-1, 2)
        at = (xy[:, 1] + y0) * image.shape[1] + (xy[:, 0] + x0)  # in the whole image
        pixels = np.take(image.reshape(-1, 3), at, axis=0)[None]
        back = np.take(bg.image.reshape(-1, 3), at, axis=0)[None]
        inv = np.take(bg.inv_norm2.reshape(-1), at)[None]
        fg.reshape(-1)[xy[:, 1] * w + xy[:, 0]] = _test(pixels, back, inv, params, s, "u")[0]
    return fg


def _test(image, back, inv_norm2, params, s: Scratch, key: str) -> np.ndarray:
    """The floating-point test of :func:`foreground` on (h, w, 3) uint8 pixels and
    their background (h, w, 3) and ``1 / |B|^2`` (h, w), float32; work arrays
    ``key``-prefixed in ``s``."""
    h, w = image.shape[:2]
    img, prod = s.get(key + "img", (h, w, 3), np.float32), s.get(key + "prod", (h, w, 3),
                                                                  np.float32)
    dot, ii = s.get(key + "dot", (h, w), np.float32), s.get(key + "ii", (h, w), np.float32)
    alpha = s.get(key + "alpha", (h, w), np.float32)
    chroma2 = s.get(key + "chroma2", (h, w), np.float32)
    fg, tmp = s.get(key + "fg", (h, w), np.uint8), s.get(key + "tmp", (h, w), np.uint8)
    img[...] = image
    cv2.add(img, (1.0, 1.0, 1.0, 0.0), dst=img)  # +1: never divide by zero
    cv2.transform(cv2.multiply(img, back, dst=prod), _ONES, dst=dot)  # I . B
    cv2.transform(cv2.multiply(img, img, dst=prod), _ONES, dst=ii)  # |I|^2
    cv2.multiply(dot, inv_norm2, dst=alpha)  # brightness ratio
    cv2.subtract(ii, cv2.multiply(dot, alpha, dst=chroma2), dst=chroma2)  # |I - alpha B|^2
    cv2.compare(chroma2, params.chroma**2, cv2.CMP_GT, dst=fg)
    cv2.bitwise_or(fg, cv2.compare(alpha, params.dark, cv2.CMP_LT, dst=tmp), dst=fg)
    cv2.bitwise_or(fg, cv2.compare(alpha, params.bright, cv2.CMP_GT, dst=tmp), dst=fg)
    return fg


def judged(image: np.ndarray, bg: Background, params: SilhouetteParams, verdict: Verdict,
           scratch: Scratch | None = None, roi: tuple[int, int, int, int] | None = None,
           boxes: ColourBoxes | None = None) -> np.ndarray:
    """:func:`foreground` with the other views' word: the large pieces of ``HULL``
    blocks it left out are foreground (:func:`mocap.views.agreement.filled`); in the
    blocks the other views call the person's (``PERSON``), a pixel darker than its
    background beyond ``params.margin`` (after the frame's gain) is foreground too,
    whatever its colour; in the blocks they call a shadow (``SHADOW``), a pixel is
    foreground only by its colour or by brightening, never by darkening alone. The
    single-image test decides every other pixel, and only the ``PERSON`` and
    ``SHADOW`` blocks' pixels get the extra floating-point test.

    Args:
        verdict: this view's :class:`~mocap.views.floor.Verdict` for this frame.
        roi: ``(x0, y0, x1, y1)`` box to test (default: the whole image).
    Returns:
        (y1 - y0, x1 - x0) uint8 mask of the box, 0 or 255.
    """
    s = scratch or Scratch()
    x0, y0, x1, y1 = roi if roi is not None else (0, 0, image.shape[1], image.shape[0])
    fg = foreground(image, bg, params, s, (x0, y0, x1, y1), boxes)
    fg = agreement.filled(fg, verdict.blocks == HULL, (x0, y0, x1, y1))
    h, w = fg.shape
    by0, bx0 = y0 // STEP, x0 // STEP
    sub = verdict.blocks[by0 : -(-y1 // STEP), bx0 : -(-x1 // STEP)]

    def pixels_of(blocks: np.ndarray, mask: np.ndarray):
        """The roi's pixels in ``blocks`` (bool, block grid) where ``mask`` is set:
        (x, y) in the roi, their flat index in the image, the pixels (float32, +1),
        their background colour and brightness ratio; None where there are none."""
        ask = np.repeat(np.repeat(blocks.view(np.uint8), STEP, 0), STEP, 1)
        ask = ask[y0 - by0 * STEP : y0 - by0 * STEP + h, x0 - bx0 * STEP : x0 - bx0 * STEP + w]
        found = cv2.findNonZero(cv2.bitwise_and(ask, mask))
        if found is None:
            return None
        xy = found.reshape(-1, 2)
        at = (xy[:, 1] + y0) * image.shape[1] + (xy[:, 0] + x0)  # in the whole image
        px = np.take(image.reshape(-1, 3), at, axis=0).astype(np.float32) + 1.0
        back = np.take(bg.image.reshape(-1, 3), at, axis=0)
        alpha = (px * back).sum(axis=1) * np.take(bg.inv_norm2.reshape(-1), at)
        return xy, px, back, alpha

    person = sub == PERSON
    if person.any():
        got = pixels_of(person, cv2.bitwise_not(fg))
        if got is not None:
            xy, _, _, alpha = got
            darker = alpha < verdict.gain * (1.0 - max(params.margin, 3.0 * verdict.spread))
            fg.reshape(-1)[xy[darker, 1] * w + xy[darker, 0]] = 255
    shadow = sub == SHADOW
    if shadow.any():
        got = pixels_of(shadow, fg)
        if got is not None:
            xy, px, back, alpha = got
            chroma2 = np.square(px - alpha[:, None] * back).sum(axis=1)
            dark_only = (chroma2 <= params.chroma**2) & (alpha <= params.bright)
            fg.reshape(-1)[xy[dark_only, 1] * w + xy[dark_only, 0]] = 0
    return fg


def silhouette(
    image: np.ndarray,
    bg: Background,
    params: SilhouetteParams | None = None,
    roi: tuple[int, int, int, int] | None = None,
    scratch: Scratch | None = None,
    boxes: ColourBoxes | None = None,
    verdict: Verdict | None = None,
    fine: FineTest | None = None,
    info: dict | None = None,
) -> np.ndarray:
    """The person region: foreground test, clean-up, largest connected component.

    Args:
        image: (H, W, 3) uint8 BGR, same size as the background.
        roi: optional ``(x0, y0, x1, y1)`` pixel box to examine; outside it the mask is
            0. :class:`SilhouetteTracker` picks it from the previous frame.
        scratch: work arrays to reuse (see :func:`foreground`).
        boxes: the background's :class:`ColourBoxes` for ``params`` (faster, the same
            mask; used when ``params.step`` is 1).
        verdict: the other views' word on this image's darker pixels
            (:class:`~mocap.views.floor.FloorTest`): the test is then :func:`judged`
            (``params.step`` 1 only).
        fine: the camera's :class:`FineTest`, measured: its pixels join the
            single-pixel test's (``params.step`` 1 only; the frame's gain is the
            verdict's, else 1).
        info: a dict that gets ``own_top``, the image row where the person's own
            region began before regions stacked above it joined (only where any did:
            :func:`~mocap.views.regions.largest_component`'s ``stack_gap``).
    Returns:
        (H, W) uint8 mask, 255 inside the person; all zero when no region is large
        enough to be a person.
    """
    params = params or SilhouetteParams()
    if image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] != 3:
        raise InputError(f"silhouette: expected an (H, W, 3) uint8 BGR image, got "
                         f"{image.dtype} of shape {image.shape}")
    if image.shape[:2] != bg.image.shape[:2]:
        raise InputError(
            f"silhouette: image of size {image.shape[1]}x{image.shape[0]} does not match "
            f"the background of size {bg.size[0]}x{bg.size[1]}"
        )
    h, w = image.shape[:2]
    x0, y0, x1, y1 = roi if roi is not None else (0, 0, w, h)
    k = params.step
    if k == 1:
        box = (x0, y0, x1, y1)
        fg = (judged(image, bg, params, verdict, scratch, box, boxes) if verdict is not None
              else foreground(image, bg, params, scratch, box, boxes))
        if fine is not None:
            gain = verdict.gain if verdict is not None else 1.0
            fg = cv2.bitwise_or(fg, fine.mask(image, box, gain, params))
    else:
        sub_bg = Background(bg.image[y0:y1:k, x0:x1:k], bg.inv_norm2[y0:y1:k, x0:x1:k])
        fg = foreground(image[y0:y1:k, x0:x1:k], sub_bg, params, scratch)
    fg = cv2.morphologyEx(fg, cv2.MORPH_OPEN, _kernel(max(1, params.open_px // k)))
    fg = cv2.morphologyEx(fg, cv2.MORPH_CLOSE, _kernel(max(3, params.close_px // k | 1)))
    joined: dict = {}
    fg = largest_component(fg, params.min_area * h * w / (fg.size * k * k),
                           max(0, params.join_px // k), stack_gap=params.stack_gap,
                           stack_min=params.stack_min, stack_width=params.stack_width,
                           info=joined)
    if info is not None and "own_top" in joined:
        info["own_top"] = y0 + joined["own_top"] * k
    if k > 1:  # back to full resolution, the boundary interpolated between samples
        fg = cv2.resize(fg, (x1 - x0, y1 - y0), interpolation=cv2.INTER_LINEAR)
        fg = np.where(fg > 127, np.uint8(255), np.uint8(0))
    out = np.zeros((h, w), np.uint8)
    out[y0:y1, x0:x1] = fg
    return out


def bounding_box(mask: np.ndarray, within: tuple[int, int, int, int] | None = None
                 ) -> tuple[int, int, int, int] | None:
    """``(x0, y0, x1, y1)`` of the nonzero pixels (x1, y1 exclusive), None if empty;
    ``within``: a box outside which the mask is known to be empty (only it is read)."""
    x0, y0 = (within[0], within[1]) if within is not None else (0, 0)
    sub = mask[within[1] : within[3], within[0] : within[2]] if within is not None else mask
    x, y, bw, bh = cv2.boundingRect(sub)  # of the nonzero pixels, not listing them
    if bw == 0 or bh == 0:
        return None
    return x0 + x, y0 + y, x0 + x + bw, y0 + y + bh


class SilhouetteTracker:
    """Silhouettes of one camera over time, examining only a box around the last one.

    The box is the previous region's bounding box, each edge also moved on as far as
    it moved since the frame before (constant velocity: a limb swung out keeps going),
    grown by ``margin`` of its size (and at least ``min_margin`` pixels); when the new
    region touches the box's edge, the box moved out on the sides it touched is
    examined, and when that fails too, or nothing is found, the whole image. The
    result is the same as :func:`silhouette` on the whole image (to a few pixels in a
    thousand frames where the clean-up meets the box's edge), several times faster.
    The fine test's thresholds (:meth:`FineTest.measured`) are measured on the whole
    image of the first frame and again every ``remeasure`` frames (the light drifts);
    ``fine`` is the camera's :class:`FineTest` as last measured (None: no fine test).
    """

    remeasure = 30

    def __init__(
        self, bg: Background, params: SilhouetteParams | None = None,
        margin: float = 0.2, min_margin: int = 16,
    ) -> None:
        self.bg = bg
        self.params = params or SilhouetteParams()
        self.margin = margin
        self.min_margin = min_margin
        self.roi: tuple[int, int, int, int] | None = None
        self.box: tuple[int, int, int, int] | None = None  # the last region's bounding box
        self.own_top: int | None = None  # (see silhouette's info)
        self._scratch = Scratch()
        self._boxes = ColourBoxes.of(bg, self.params)
        self.fine = (FineTest.of(bg, self.params)
                      if self.params.fine_k > 0 and self.params.step == 1 else None)
        self._frames = 0

    def __call__(self, image: np.ndarray, verdict: Verdict | None = None) -> np.ndarray:
        """The silhouette of ``image`` (``verdict``: see :func:`silhouette`)."""
        if self.fine is not None and self._frames % self.remeasure == 0:
            self.fine = self.fine.measured(image, self.params)
        self._frames += 1
        mask = None
        roi = self.roi
        info: dict = {}
        for _ in range(2):  # the box, then the box moved out where the region touched it
            if roi is None:
                break
            info = {}
            mask = silhouette(image, self.bg, self.params, roi, self._scratch, self._boxes,
                              verdict, self.fine, info)
            box = bounding_box(mask, roi)
            if box is not None and not _touches(box, roi, image.shape):
                break
            mask = None
            roi = None if box is None else _extend(roi, box, 2 * self.margin + 0.3,
                                                   2 * self.min_margin, image.shape)
        if mask is None:
            info = {}
            mask = silhouette(image, self.bg, self.params, scratch=self._scratch,
                              boxes=self._boxes, verdict=verdict, fine=self.fine, info=info)
            box = bounding_box(mask)
        self.own_top = info.get("own_top")
        last, self.box = self.box, box
        if box is not None and last is not None:  # where each edge is going
            ahead = [2 * b - a for b, a in zip(box, last, strict=True)]
            box = (min(box[0], ahead[0]), min(box[1], ahead[1]),
                   max(box[2], ahead[2]), max(box[3], ahead[3]))
        self.roi = None if box is None else _grow(box, self.margin, self.min_margin, image.shape)
        return mask


def _grow(box, margin, min_margin, shape):
    x0, y0, x1, y1 = box
    mx = max(min_margin, int(margin * (x1 - x0)))
    my = max(min_margin, int(margin * (y1 - y0)))
    h, w = shape[:2]
    return max(0, x0 - mx), max(0, y0 - my), min(w, x1 + mx), min(h, y1 + my)


def _extend(roi, box, margin, min_margin, shape):
    """``roi`` moved out by ``margin`` of ``box``'s size (at least ``min_margin``
    pixels) on each side where ``box`` touches it."""
    mx = max(min_margin, int(margin * (box[2] - box[0])))
    my = max(min_margin, int(margin * (box[3] - box[1])))
    h, w = shape[:2]
    x0, y0, x1, y1 = roi
    return (max(0, x0 - mx) if box[0] <= x0 else x0, max(0, y0 - my) if box[1] <= y0 else y0,
            min(w, x1 + mx) if box[2] >= x1 else x1, min(h, y1 + my) if box[3] >= y1 else y1)


def _touches(box, roi, shape) -> bool:
    h, w = shape[:2]
    return (
        (box[0] <= roi[0] and roi[0] > 0)
        or (box[1] <= roi[1] and roi[1] > 0)
        or (box[2] >= roi[2] and roi[2] < w)
        or (box[3] >= roi[3] and roi[3] < h)
    )


def _kernel(size: int) -> np.ndarray:
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size, size))
