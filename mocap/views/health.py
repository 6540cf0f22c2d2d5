"""Is a camera's frame fit to use? Checks of each frame against the camera's own
background plate, on a small grey copy of both (1/4 size; about 0.5 ms a view).

What a live session meets, and what tells it (:class:`ViewHealth` keeps the count):

- a frame of the **wrong size**, **blank** (all black or one colour: almost no spread)
  or **corrupt** (noise, or another scene: too few pixels match the plate even after
  the frame's gain): not used;
- a **frozen** camera: the same picture again and again (sensor noise makes two real
  frames never equal): not used after ``frozen_after`` repeats;
- a camera that **dropped** frames or was **unplugged**: nothing delivered, for less
  or more than ``unplugged_after`` frames;
- a camera that **moved**: its static scene sits shifted against its plate. The
  shift is the translation of the thumbnail that makes the most of the plate's
  textured pixels match (an inlier count, so the person, who matches at no shift, does
  not pull it); a non-zero best shift that wins clearly in ``moved_checks`` checks in
  a row means the camera turned, and its calibration no longer holds;
- the **light** changed: the frame's gain, the median ratio of its pixels to the
  plate's (the person covers a minority of a view), departs from 1. Past
  ``relight`` the frame is scaled back by it before background subtraction, so the
  silhouettes survive a room that gets brighter or darker as a whole.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np


@dataclass(frozen=True)
class HealthParams:
    """Thresholds of the checks (grey levels, shares of pixels, frames).

    Attributes:
        shrink: the thumbnails are 1/``shrink`` of the image in each direction.
        tolerance, relative: a thumbnail pixel matches its plate within
            ``max(tolerance, relative * plate)`` grey levels (after the frame's gain).
        min_match: share of matching thumbnail pixels below which a frame is corrupt.
        blank_std: grey-level spread of the thumbnail below which a frame is blank.
        frozen_after: equal frames in a row after which the camera is frozen.
        unplugged_after: frames without delivery after which the camera is unplugged
            (fewer: dropped frames).
        search: largest shift tried (thumbnail pixels) when checking registration.
        texture: share of the plate's thumbnail pixels, its strongest gradients, that
            the registration counts; reg_tolerance, reg_relative: its tighter match.
        moved_gain: how much more of the texture the best shift must match than no
            shift; moved_checks: in that many checks in a row, the shift steady.
        check_every: frames between two registration checks of one camera.
        relight: frame gain departure from 1 beyond which the frame is scaled back.
        rough_factor: a frame rougher than this many times its plate (plus
            ``tolerance``) is noise.
        light: departure from 1 that is reported as a change of light.
    """

    shrink: int = 4
    tolerance: float = 6.0
    relative: float = 0.08
    min_match: float = 0.25
    blank_std: float = 2.0
    frozen_after: int = 3
    unplugged_after: int = 15
    search: int = 6
    texture: float = 0.1
    reg_tolerance: float = 3.0
    reg_relative: float = 0.03
    moved_gain: float = 0.01
    moved_checks: int = 5
    check_every: int = 6
    relight: float = 0.06
    light: float = 0.1
    rough_factor: float = 3.0


def _thumbs(image: np.ndarray, shrink: int) -> tuple[np.ndarray, np.ndarray, float]:
    """The thumbnail ((H // shrink, W // shrink) float32 grey, area-averaged), one of
    half its size (for the gain and the matching share) and the image's roughness
    (:func:`roughness`)."""
    grey = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    h, w = grey.shape
    thumb = cv2.resize(grey, (w // shrink, h // shrink), interpolation=cv2.INTER_AREA)
    small = cv2.resize(thumb, (thumb.shape[1] // 2, thumb.shape[0] // 2),
                       interpolation=cv2.INTER_AREA)
    return thumb.astype(np.float32), small.astype(np.float32), roughness(grey)


def roughness(grey: np.ndarray) -> float:
    """Mean absolute difference of horizontally adjacent pixels, on every 8th row:
    a few grey levels for a camera's picture (its sensor noise and edges), tens for
    a frame of noise."""
    rows = grey[::8].astype(np.int16)
    return float(np.mean(np.abs(np.diff(rows, axis=1))))


@dataclass(frozen=True)
class Plate:
    """What the checks need of one camera's background: its thumbnail, the matching
    tolerance per pixel, and the flat indices of its textured pixels under each shift
    of the registration search."""

    size: tuple[int, int]
    thumb: np.ndarray
    small: np.ndarray  # half the thumbnail's size: gain and matching share
    tol: np.ndarray  # per pixel of ``thumb``
    small_tol: np.ndarray  # per pixel of ``small``
    lit: np.ndarray  # pixels of ``small`` bright enough for a gain ratio
    rough: float  # the plate's roughness
    shifts: np.ndarray  # (S, 2) int, thumbnail pixels (dx, dy); row 0 is (0, 0)
    gathered: np.ndarray  # (S, N) flat indices into the frame's thumbnail
    texture: np.ndarray  # (N,) flat indices into the plate's thumbnail
    reg_tol: np.ndarray  # (N,) the registration's tolerance there

    @classmethod
    def of(cls, image: np.ndarray, params: HealthParams) -> Plate:
        h, w = image.shape[:2]
        thumb, small, rough = _thumbs(image, params.shrink)
        th, tw = thumb.shape
        r = params.search
        mag = np.hypot(cv2.Sobel(thumb, cv2.CV_32F, 1, 0), cv2.Sobel(thumb, cv2.CV_32F, 0, 1))
        inner = np.zeros_like(mag, bool)
        inner[r : th - r, r : tw - r] = True
        cut = np.quantile(mag[inner], 1.0 - params.texture) if inner.any() else np.inf
        ys, xs = np.nonzero(inner & (mag >= max(cut, 1e-3)))
        offsets = [(0, 0)] + [(dx, dy) for dy in range(-r, r + 1) for dx in range(-r, r + 1)
                              if (dx, dy) != (0, 0)]
        shifts = np.asarray(offsets, np.int64)
        flat = ys * tw + xs
        gathered = flat[None, :] + shifts[:, 1:2] * tw + shifts[:, 0:1]
        def tol(t):
            return np.maximum(params.tolerance, params.relative * t).astype(np.float32)

        reg_tol = np.maximum(params.reg_tolerance, params.reg_relative * thumb.ravel()[flat])
        return cls((w, h), thumb, small, tol(thumb), tol(small), small > 16.0, rough, shifts,
                   gathered, flat, reg_tol.astype(np.float32))


def frame_gain(small: np.ndarray, plate: Plate) -> float:
    """The frame's brightness against its plate: the median ratio of their pixels
    (``small``: the frame's half-size thumbnail)."""
    ratio = small[plate.lit] / plate.small[plate.lit]
    return float(np.median(ratio)) if ratio.size else 1.0


def match_share(small: np.ndarray, plate: Plate, gain: float) -> float:
    """Share of the half-size thumbnail's pixels within tolerance of the plate's,
    after ``gain``."""
    return float(np.mean(np.abs(small / gain - plate.small) < plate.small_tol))


def registration(thumb: np.ndarray, plate: Plate, gain: float) -> tuple[np.ndarray, float, float]:
    """The static scene's shift against the plate: the thumbnail shift (dx, dy) under
    which most of the plate's textured pixels match, that share, and the share at no
    shift."""
    if plate.texture.size == 0:
        return np.zeros(2, np.int64), 1.0, 1.0
    ref = plate.thumb.ravel()[plate.texture]
    got = thumb.ravel()[plate.gathered] / gain
    shares = np.mean(np.abs(got - ref[None, :]) < plate.reg_tol[None, :], axis=1)
    best = int(np.argmax(shares))
    return plate.shifts[best], float(shares[best]), float(shares[0])


def relit(image: np.ndarray, gain: float) -> np.ndarray:
    """The image scaled by ``1 / gain`` (a new array)."""
    lut = np.clip(np.arange(256) / gain + 0.5, 0, 255).astype(np.uint8)
    return cv2.LUT(image, lut)


@dataclass
class Episode:
    """One fault as a camera's checks saw it: its type, when it began and ended
    (seconds; ``until`` None while it lasts) and what was seen."""

    type: str
    camera: str | None
    t: float
    detail: str = ""
    until: float | None = None

    def to_json(self) -> dict:
        out = {"type": self.type, "camera": self.camera, "t": round(self.t, 3)}
        if self.detail:
            out["detail"] = self.detail
        if self.until is not None:
            out["until"] = round(self.until, 3)
        return out


@dataclass
class ViewHealth:
    """One camera's checks, frame after frame.

    ``check(image, t)`` returns the image to use (scaled back when the light changed),
    or None when the frame is unfit or missing; new episodes go to ``episodes`` as
    they begin, so each fault is reported once.

    Args:
        name: the camera. plate: its background image. focal: its focal length in
            pixels (to say by how much it turned).
        phase: which frames of ``check_every`` carry its registration check (cameras
            take turns).
    """

    name: str
    plate_image: np.ndarray
    focal: float = 500.0
    params: HealthParams = field(default_factory=HealthParams)
    phase: int = 0

    def __post_init__(self) -> None:
        self.plate = Plate.of(self.plate_image, self.params)
        self.episodes: list[Episode] = []
        self.gain = 1.0
        self.moved: Episode | None = None
        self._open: dict[str, Episode] = {}  # type -> the episode under way
        self._missing = 0
        self._missing_since = 0.0
        self._repeats = 0
        self._last: np.ndarray | None = None
        self._shifted: list[tuple[int, int]] = []
        self._count = 0

    def _begin(self, kind: str, t: float, detail: str = "") -> None:
        if kind not in self._open:
            ep = Episode(kind, self.name, t, detail)
            self._open[kind] = ep
            self.episodes.append(ep)

    def _end(self, kind: str, t: float) -> None:
        ep = self._open.pop(kind, None)
        if ep is not None:
            ep.until = t

    def faults_now(self) -> list[str]:
        """The types of the episodes under way."""
        return list(self._open)

    def check(self, image: np.ndarray | None, t: float) -> np.ndarray | None:
        prm = self.params
        self._count += 1
        if image is None:
            if self._missing == 0:
                self._missing_since = t
            self._missing += 1
            if self._missing == prm.unplugged_after:
                self._begin("unplug", self._missing_since)
            return None
        if self._missing:
            if self._missing < prm.unplugged_after:
                ep = Episode("drop", self.name, self._missing_since,
                             f"{self._missing} frame{'s' * (self._missing > 1)} missing", t)
                self.episodes.append(ep)
            self._end("unplug", t)
            self._missing = 0
        w, h = self.plate.size
        if (not isinstance(image, np.ndarray) or image.dtype != np.uint8
                or image.shape != (h, w, 3)):
            shape = getattr(image, "shape", None)
            self._begin("corrupt", t, f"a {shape} frame, expected ({h}, {w}, 3) uint8")
            return None
        thumb, small, rough = _thumbs(image, prm.shrink)
        if self._last is not None and np.array_equal(thumb, self._last):
            self._repeats += 1
            if self._repeats >= prm.frozen_after - 1:
                self._begin("freeze", t, "the same picture again and again")
                return None
        else:
            self._repeats = 0
            self._end("freeze", t)
        self._last = thumb
        if float(small.std()) < prm.blank_std:
            self._begin("corrupt", t, f"a blank frame (mean grey {small.mean():.0f})")
            return None
        if rough > prm.rough_factor * self.plate.rough + prm.tolerance:
            self._begin("corrupt", t, f"a frame of noise (roughness {rough:.0f} grey levels "
                        f"against {self.plate.rough:.0f})")
            return None
        gain = frame_gain(small, self.plate)
        if not 0.2 < gain < 5.0 or match_share(small, self.plate, gain) < prm.min_match:
            self._begin("corrupt", t, "a frame that does not match its background "
                        "(noise, or another scene)")
            return None
        self._end("corrupt", t)
        self.gain = gain
        if self.moved is None and self._count % prm.check_every == self.phase % prm.check_every:
            self._check_moved(thumb, gain, t)
        if self.moved is not None:
            return None
        return relit(image, gain) if abs(gain - 1.0) > prm.relight else image

    def _check_moved(self, thumb: np.ndarray, gain: float, t: float) -> None:
        prm = self.params
        shift, best, zero = registration(thumb, self.plate, gain)
        if (shift != 0).any() and best - zero >= prm.moved_gain:
            if self._shifted and np.abs(shift - self._shifted[-1]).max() > 1:
                self._shifted = []
            self._shifted.append((int(shift[0]), int(shift[1])))
        else:
            self._shifted = []
        if len(self._shifted) >= prm.moved_checks:
            dx, dy = np.median(np.asarray(self._shifted), axis=0) * prm.shrink
            deg = math.degrees(math.atan(math.hypot(dx, dy) / self.focal))
            self.moved = Episode("moved", self.name, t,
                                 f"turned by about {deg:.1f} deg ({dx:+.0f}, {dy:+.0f} px): "
                                 f"recalibrate")
            self.episodes.append(self.moved)
