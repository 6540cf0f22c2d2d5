"""Live capture: one grabber thread per camera, each keeping only its newest frame.

A grabber reads ``cv2.VideoCapture(device)`` (an index, a URL or — for tests and
replays — a video file, paced at the file's frame rate as a camera would be) as fast
as frames come and keeps the newest with its timestamp, so the 15 fps loop never
waits on a slow camera and never works on stale queued frames. :class:`CameraSet`
gathers the newest frame of every camera, measures the inter-camera skew (spread of
the timestamps of the frames it hands out) and reports cameras that stopped
delivering; the loop goes on with the others.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from mocap.errors import InputError
from mocap.model import Rig


@dataclass
class Grabbed:
    """The newest frame of one camera: (H, W, 3) uint8 BGR, its capture time (seconds
    on the grabber's clock) and its sequence number."""

    image: np.ndarray
    t: float
    seq: int


class Grabber:
    """Reads one camera in a background thread.

    Args:
        name: camera name (for messages).
        device: ``cv2.VideoCapture`` index, URL or video file path.
        clock: ``() -> seconds``; defaults to ``time.perf_counter``.
        pace: seconds between frames for a video file (None: the file's own fps).
        loop: restart a video file at its end (for demos).
    """

    def __init__(self, name: str, device, clock=time.perf_counter, pace: float | None = None,
                 loop: bool = False) -> None:
        self.name = name
        self.device = device
        self.clock = clock
        self.loop = loop
        self._cap = cv2.VideoCapture(device)
        if not self._cap.isOpened():
            raise OSError(f"camera '{name}': cannot open device {device!r} "
                          f"(check the rig's 'device' field, the cable, or the URL)")
        self.is_file = isinstance(device, str) and Path(device).exists()
        fps = self._cap.get(cv2.CAP_PROP_FPS) or 15.0
        self.pace = pace if pace is not None else (1.0 / fps if self.is_file else 0.0)
        self._lock = threading.Lock()
        self._newest: Grabbed | None = None
        self._stop = threading.Event()
        self.failed = False
        self.ended = False
        self._thread = threading.Thread(target=self._run, name=f"grab-{name}", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        seq, misses = 0, 0
        next_t = self.clock()
        while not self._stop.is_set():
            ok, img = self._cap.read()
            if not ok:
                if self.is_file and self.loop:
                    self._cap.set(cv2.CAP_PROP_POS_FRAMES, 0)
                    continue
                if self.is_file:
                    self.ended = True
                    return
                misses += 1
                if misses > 30:
                    self.failed = True
                    return
                time.sleep(0.01)
                continue
            misses = 0
            if self.pace:
                next_t += self.pace
                delay = next_t - self.clock()
                if delay > 0:
                    time.sleep(delay)
            with self._lock:
                self._newest = Grabbed(img, self.clock(), seq)
            seq += 1

    def newest(self) -> Grabbed | None:
        with self._lock:
            return self._newest

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        self._cap.release()


class CameraSet:
    """The grabbers of a rig's cameras (each camera's ``device`` field).

    Args:
        rig: cameras with ``device`` set.
        stale_after: seconds without a new frame after which a camera is reported
            as stopped (its frames are then None).
    """

    def __init__(self, rig: Rig, clock=time.perf_counter, stale_after: float = 1.0,
                 loop: bool = False) -> None:
        missing = [c.name for c in rig if c.device is None]
        if missing:
            raise InputError(f"rig: cameras {missing} have no 'device' field "
                             f"(a cv2.VideoCapture index, URL or video file)")
        self.rig, self.clock, self.stale_after = rig, clock, stale_after
        self.grabbers = {}
        try:
            for c in rig:
                self.grabbers[c.name] = Grabber(c.name, c.device, clock, loop=loop)
        except OSError:
            self.close()
            raise
        self.skew_ms: list[float] = []
        self._last_seq: dict[str, int] = {}

    def wait_first(self, timeout: float = 5.0) -> None:
        """Block until every camera has delivered a frame (or raise naming the others)."""
        end = time.perf_counter() + timeout
        while time.perf_counter() < end:
            if all(g.newest() is not None for g in self.grabbers.values()):
                return
            time.sleep(0.01)
        silent = [n for n, g in self.grabbers.items() if g.newest() is None]
        raise OSError(f"cameras {silent} delivered no frame within {timeout} s")

    def latest(self) -> tuple[dict[str, np.ndarray | None], list[str]]:
        """Newest frame per camera (None for a stopped one) and the stopped cameras."""
        now = self.clock()
        frames, stopped, times = {}, [], []
        for name, g in self.grabbers.items():
            got = g.newest()
            if got is None or g.failed or now - got.t > self.stale_after:
                frames[name] = None
                stopped.append(name)
                continue
            frames[name] = got.image
            times.append(got.t)
        if len(times) >= 2:
            self.skew_ms.append(1000 * (max(times) - min(times)))
        return frames, stopped

    @property
    def ended(self) -> bool:
        return all(g.ended for g in self.grabbers.values())

    def close(self) -> None:
        for g in self.grabbers.values():
            g.close()


def load_plates(folder: str | Path, rig: Rig) -> dict[str, np.ndarray]:
    """Background plates ``folder/<camera>.png`` for every camera of the rig."""
    out = {}
    for cam in rig:
        path = Path(folder) / f"{cam.name}.png"
        img = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if img is None:
            raise OSError(f"{path}: missing or not an image (the background needs one PNG "
                          f"per camera, named after it)")
        out[cam.name] = img
    return out


def capture_plates(cameras: CameraSet, clock, seconds: float = 2.0, samples: int = 15
                   ) -> dict[str, np.ndarray]:
    """The empty scene: per camera, the per-pixel median of ``samples`` frames taken
    over ``seconds`` (``clock`` has ``now()`` and ``sleep_until(t)``, see app.live.loop)."""
    shots: dict[str, list] = {}
    start = clock.now()
    for k in range(samples):
        clock.sleep_until(start + k * seconds / samples)
        frames, _ = cameras.latest()
        for name, img in frames.items():
            if img is not None:
                shots.setdefault(name, []).append(img)
    missing = [c.name for c in cameras.rig if not shots.get(c.name)]
    if missing:
        raise OSError(f"cameras {missing} delivered no frame for the background")
    return {n: np.median(np.stack(v), axis=0).astype(np.uint8) for n, v in shots.items()}
