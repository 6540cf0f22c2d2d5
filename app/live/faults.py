"""Faults injected into the virtual studio's footage as it is delivered (``kickcap play
--studio --faults SPEC``): what a live session meets, on purpose, seeded.

Types (``--faults all`` or a list such as ``drop,freeze,light``):

- ``drop``: a camera delivers nothing for 1-4 frames;
- ``freeze``: a camera repeats its last picture for 2-4 s;
- ``corrupt``: a camera delivers a frame of the wrong size, then an all-black one,
  then one of noise (a second apart, 1-2 frames each);
- ``unplug``: a camera delivers nothing for 3-6 s, then comes back;
- ``leave``: the person is out of every view for 4-8 s (the footage shows the empty
  room, rendered so ahead: :func:`away`) and comes back wherever the program has them
  then (not in the initial pose);
- ``light``: the room's light drifts to +-30 % and back over 30 s, then steps by
  +-15 % for 6 s (every camera's image scaled, before its sensor's clipping);
- ``bump``: a camera turns by 2 degrees about its vertical axis and stays there (its
  image remapped exactly as the turned camera would see the room, lens included).

The run is cut into minutes; every minute holds each type once (``bump`` only in the
first: a camera that moved stays moved), at seeded times in its own part of the
minute, so any run of 60 s or more meets every type. Whole-scene faults (``leave``,
``light``) name no camera.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from mocap.errors import InputError

FAULT_TYPES = ("drop", "freeze", "corrupt", "unplug", "leave", "light", "bump")
SCENE_WIDE = ("leave", "light")
WARMUP_S = 5.0
"""No fault before this: the initial pose and the first seconds of tracking."""


def parse_faults(text: str | None) -> tuple[str, ...]:
    """``"all"``, ``"none"``/None or a comma list of :data:`FAULT_TYPES`."""
    if text is None or text.strip() in ("", "none"):
        return ()
    if text.strip() == "all":
        return FAULT_TYPES
    kinds = tuple(k.strip() for k in text.split(",") if k.strip())
    unknown = [k for k in kinds if k not in FAULT_TYPES]
    if unknown or not kinds:
        raise InputError(f"--faults {text!r}: expected 'all' or a list of {list(FAULT_TYPES)}")
    return kinds


@dataclass(frozen=True)
class Fault:
    """One injected fault: ``type`` on ``camera`` (None: the whole scene) from ``t``
    for ``length`` seconds; ``detail`` says which kind (corrupt: size, black, noise;
    light: drift or step) and ``amount`` by how much (light: the gain change; bump:
    degrees)."""

    type: str
    camera: str | None
    t: float
    length: float
    detail: str = ""
    amount: float = 0.0

    def active(self, t: float) -> bool:
        return self.t <= t < self.t + self.length

    def to_json(self) -> dict:
        out = {"type": self.type, "camera": self.camera, "t": round(self.t, 3),
               # None: to the end of the run (strict JSON has no infinity)
               "seconds": round(self.length, 3) if math.isfinite(self.length) else None}
        if self.detail:
            out["detail"] = self.detail
        if self.amount:
            out["amount"] = round(self.amount, 3)
        return out


def plan_faults(kinds, seconds: float, cameras: list[str], seed: int,
                fps: float = 15.0) -> list[Fault]:
    """The faults of a run of ``seconds``, seeded; sorted by time."""
    rng = np.random.default_rng([int(seed), 21])
    out: list[Fault] = []
    minute = 0
    while kinds and WARMUP_S + 60.0 * minute < seconds:
        start = max(60.0 * minute, WARMUP_S)
        end = min(60.0 * (minute + 1), seconds)
        span = end - start
        if span < 10.0:
            break
        local = [k for k in kinds if k not in ("light", "bump") or
                 (k == "bump" and minute == 0)]
        order = list(rng.permutation(local))
        part = span / max(len(order), 1)
        for i, kind in enumerate(order):
            out.extend(_one(kind, start + i * part, part, cameras, rng, fps))
        if "light" in kinds:
            sign = 1.0 if rng.random() < 0.5 else -1.0
            drift = min(30.0, span * 0.5)
            t0 = start + rng.uniform(0.0, max(0.0, span - drift - 8.0))
            out.append(Fault("light", None, t0, drift, "drift", sign * 0.3))
            out.append(Fault("light", None, t0 + drift, min(6.0, end - t0 - drift), "step",
                             -sign * 0.15))
        minute += 1
    return sorted(out, key=lambda f: f.t)


def _one(kind: str, start: float, part: float, cameras, rng, fps: float) -> list[Fault]:
    cam = str(rng.choice(cameras))
    frame = 1.0 / fps

    def at(length: float) -> float:
        return start + rng.uniform(0.5, max(0.5, part - length - 0.5))

    if kind == "drop":
        n = int(rng.integers(1, 5))
        return [Fault("drop", cam, at(n * frame), n * frame - 1e-6)]
    if kind == "freeze":
        length = float(rng.uniform(2.0, 4.0))
        return [Fault("freeze", cam, at(length), length)]
    if kind == "corrupt":
        t0 = at(3.0)
        return [Fault("corrupt", cam, t0 + k, int(rng.integers(1, 3)) * frame - 1e-6, what)
                for k, what in enumerate(("size", "black", "noise"))]
    if kind == "unplug":
        length = float(rng.uniform(3.0, 6.0))
        return [Fault("unplug", cam, at(length), length)]
    if kind == "leave":
        length = float(rng.uniform(4.0, 8.0))
        return [Fault("leave", None, at(length), length)]
    if kind == "bump":
        return [Fault("bump", cam, at(0.0), math.inf, "", 2.0)]
    raise AssertionError(kind)  # pragma: no cover


def away(faults: list[Fault]) -> list[tuple[float, float]]:
    """The intervals (seconds) with nobody in view: what the footage must show."""
    return [(f.t, f.t + f.length) for f in faults if f.type == "leave"]


def light_gain(faults: list[Fault], t: float) -> float:
    """The room's light at ``t`` against the plates' (1: unchanged)."""
    g = 1.0
    for f in faults:
        if f.type == "light" and f.active(t):
            if f.detail == "drift":
                g *= 1.0 + f.amount * math.sin(math.pi * (t - f.t) / f.length)
            else:
                g *= 1.0 + f.amount
    return g


def turn_map(camera, degrees: float) -> tuple[np.ndarray, np.ndarray]:
    """cv2.remap tables: the view of ``camera`` turned by ``degrees`` about its own
    vertical (image y) axis, from its unturned image (a rotation about the camera's
    centre: exact, distortion included)."""
    w, h = camera.size
    ys, xs = np.mgrid[0:h, 0:w].astype(np.float64)
    norm = camera.undistort(np.stack([xs.ravel(), ys.ravel()], axis=1))
    rays = np.concatenate([norm, np.ones((len(norm), 1))], axis=1)
    rot, _ = cv2.Rodrigues(np.array([0.0, math.radians(degrees), 0.0]))
    src, _ = cv2.projectPoints((rays @ rot).reshape(-1, 1, 3), np.zeros(3), np.zeros(3),
                               camera.K, camera.dist)
    src = src.reshape(h, w, 2).astype(np.float32)
    return src[..., 0].copy(), src[..., 1].copy()


class FaultyCameras:
    """A frame source with ``faults`` applied to its frames as they are delivered
    (``leave`` is the footage's: see :func:`away`).

    Args:
        source: ``source(index) -> {camera: image}`` with ``source.truth`` (a
            :class:`~app.live.footage.TakePlayer`).
        rig: its cameras. faults: from :func:`plan_faults`. seed: the noise frames'.

    ``truth`` is the source's truth for the frame just delivered (None while nobody is
    in view); ``delivered`` the faults that reached at least one delivered frame.
    """

    def __init__(self, source, rig, faults: list[Fault], seed: int = 0) -> None:
        self.source, self.rig, self.faults = source, rig, list(faults)
        self.fps = rig.fps
        self._rng = np.random.default_rng([int(seed), 22])
        self._frozen: dict[Fault, np.ndarray] = {}
        self._maps = {f: turn_map(rig[f.camera], f.amount) for f in self.faults
                      if f.type == "bump"}
        self._luts: dict[int, np.ndarray] = {}
        self.delivered: set[Fault] = set()

    @property
    def truth(self):
        return self.source.truth

    def truth_of(self, index: int):
        return self.source.truth_of(index)

    def _lut(self, gain: float) -> np.ndarray:
        key = int(round(gain * 200))
        if key not in self._luts:
            self._luts[key] = np.clip(np.arange(256) * (key / 200) + 0.5, 0, 255).astype(np.uint8)
        return self._luts[key]

    def __call__(self, index: int) -> dict[str, np.ndarray | None]:
        t = index / self.fps
        now = [f for f in self.faults if f.active(t)]
        self.delivered.update(now)
        frames: dict[str, np.ndarray | None] = dict(self.source(index))
        for f in now:
            if f.type == "bump":
                mx, my = self._maps[f]
                frames[f.camera] = cv2.remap(frames[f.camera], mx, my, cv2.INTER_LINEAR)
        gain = light_gain(now, t)
        if gain != 1.0:
            lut = self._lut(gain)
            frames = {n: cv2.LUT(img, lut) for n, img in frames.items()}
        for f in now:
            name = f.camera
            if f.type in ("drop", "unplug"):
                frames[name] = None
            elif f.type == "freeze":
                if f not in self._frozen:
                    self._frozen[f] = frames[name].copy()
                frames[name] = self._frozen[f]
            elif f.type == "corrupt":
                h, w = frames[name].shape[:2]
                if f.detail == "size":
                    frames[name] = np.zeros((h // 2, w // 2, 3), np.uint8) + 90
                elif f.detail == "black":
                    frames[name] = np.zeros((h, w, 3), np.uint8)
                else:
                    frames[name] = self._rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
        return frames


def score_session(est: np.ndarray, truth: np.ndarray, fps: float, faults: list[Fault],
                  found_within: float = 0.2) -> dict:
    """A session against the studio's truth (scoring only; the engine never sees it).

    Args:
        est, truth: (slots, 14, 3) metres, NaN where unknown (truth: nobody in view;
            est: a dropped slot or nothing seen).
        faults: what was injected.
    Returns:
        ``reacquire``: for each time the person came back into view, how many frames
        passed before the engine had them again (torso within ``found_within``);
        ``reacquire_frames_max``; ``torso_error_mm`` over the frames in view; and
        ``during``: per fault type (and ``none``: no fault under way), the frames in
        view, the share with the torso found and its median error.
    """
    from mocap.model import J

    torso = np.linalg.norm(est[:, J["torso"]] - truth[:, J["torso"]], axis=1)  # NaN: unknown
    in_view = np.isfinite(truth[:, J["torso"]]).all(axis=1)
    found = np.nan_to_num(torso, nan=np.inf) < found_within
    slots = len(est)
    back = []
    for f in faults:
        if f.type != "leave":
            continue
        first = int(math.ceil((f.t + f.length) * fps - 1e-9))
        if first >= slots:
            continue
        hit = np.flatnonzero(found[first:])
        back.append({"t": round(first / fps, 2),
                     "frames": int(hit[0]) if hit.size else None})
    frames = [b["frames"] for b in back]
    times = np.arange(slots) / fps
    active = {}
    for f in faults:
        on = (times >= f.t) & (times < f.t + f.length)
        active[f.type] = active.get(f.type, np.zeros(slots, bool)) | on
    active["none"] = ~np.any(list(active.values()), axis=0) if active else np.ones(slots, bool)

    def stats(mask) -> dict:
        m = mask & in_view
        ok = m & np.isfinite(torso)
        return {"frames": int(m.sum()),
                "found": round(float(found[m].mean()), 3) if m.any() else None,
                "torso_median_mm": round(1000 * float(np.median(torso[ok])), 1)
                if ok.any() else None}

    seen = in_view & np.isfinite(torso)
    return {
        "reacquire": back,
        "reacquire_frames_max": None if not frames or None in frames else max(frames),
        "torso_error_mm": {
            "median": round(1000 * float(np.median(torso[seen])), 1) if seen.any() else None,
            "p95": round(1000 * float(np.percentile(torso[seen], 95)), 1)
            if seen.any() else None,
            "estimated": round(float(seen.sum() / in_view.sum()), 3) if in_view.any() else None,
        },
        "during": {k: stats(v) for k, v in active.items()},
    }
