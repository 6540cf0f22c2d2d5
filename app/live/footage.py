"""The studio's footage prepared ahead and played as live cameras.

In real use the cameras cost the computer nothing; rendering six views live would
take one of two cores from the engine. So ``kickcap play --studio`` first renders the
session's footage as a take directory (docs/formats.md) — the program, with the empty
room rendered wherever the person is meant to be out of every view — cached by
everything that decides its pixels, with a progress bar, and then plays it through
the loop with :class:`TakePlayer`: a reader thread decodes the frame slots ahead (the
decoder releases the interpreter lock), and a slot the loop drops is skipped there
too.
"""

from __future__ import annotations

import hashlib
import json
import os
import queue
import shutil
import threading
from pathlib import Path

import cv2
import numpy as np

FOOTAGE_VERSION = 1


def cache_dir() -> Path:
    """``$KICKCAP_CACHE``, else ``$XDG_CACHE_HOME/kickcap`` (``~/.cache/kickcap``)."""
    if os.environ.get("KICKCAP_CACHE"):
        return Path(os.environ["KICKCAP_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "kickcap"


def _studio_sources() -> str:
    """A digest of the studio's code and default scene: new pixels, new cache."""
    import app.studio

    root = Path(app.studio.__file__).parent
    h = hashlib.sha256()
    for f in sorted(root.glob("*.py")):
        h.update(f.read_bytes())
    from app.studio.scene import DEFAULT_PATH

    h.update(Path(DEFAULT_PATH).read_bytes())
    return h.hexdigest()


def footage_key(rig, body, program: str, seed: int, frames: int, away) -> str:
    spec = {"version": FOOTAGE_VERSION, "rig": rig.to_dict(), "body": body.to_dict(),
            "program": program, "seed": int(seed), "frames": int(frames),
            "away": [[round(a, 4), round(b, 4)] for a, b in away],
            "studio": _studio_sources()}
    return hashlib.sha256(json.dumps(spec, sort_keys=True).encode()).hexdigest()[:20]


def prepare(rig, body, program: str, seed: int, seconds: float, away=(),
            progress: bool = True) -> Path:
    """The take of ``seconds`` of the studio performing ``program`` with nobody in view
    during the ``away`` intervals (seconds, [start, end)); rendered once, then taken
    from the cache. A cut-short rendering never counts (it is moved in when whole)."""
    from tqdm import tqdm

    from app.studio import Studio
    from app.take import TakeWriter

    n = int(round(seconds * rig.fps))
    away = [(float(a), float(b)) for a, b in away]
    root = cache_dir() / "footage"
    final = root / footage_key(rig, body, program, seed, n, away)
    if (final / "complete").exists():
        return final
    work = root / f"{final.name}.part-{os.getpid()}"
    shutil.rmtree(work, ignore_errors=True)
    header = {"source": "kickcap.studio", "program": program, "seed": int(seed),
              "away": away}
    with Studio(rig, body, program=program, seed=seed) as studio, \
            TakeWriter(work, rig, body, studio.backgrounds(), truth_header=header) as out:
        for k in tqdm(range(n), desc="studio footage", unit="frame", disable=not progress):
            t = k / rig.fps
            if any(a <= t < b for a, b in away):
                out.write(studio.render_empty(k), None)
            else:
                out.write(studio.render(k), studio.truth)
    (work / "complete").write_text(json.dumps({"frames": n}))
    shutil.rmtree(final, ignore_errors=True)
    work.rename(final)
    return final


class TakePlayer:
    """A take's frames as live cameras: ``player(index) -> {camera: image}`` for slot
    ``index`` (increasing; skipped slots are decoded and dropped by the reader thread),
    ``player.truth`` the truth Pose of that slot (None where nobody is in view or the
    take has no truth), ``player.backgrounds()`` the take's plates."""

    def __init__(self, take_dir: str | Path, ahead: int = 6) -> None:
        from app.take import Take

        self.take = Take.open(take_dir)
        self.rig = self.take.rig
        self._truth = self.take.truth
        self.truth = None
        self._queue: queue.Queue = queue.Queue(maxsize=ahead)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._read, name="footage", daemon=True)
        self._thread.start()
        self._next: tuple[int, dict] | None = None

    def backgrounds(self) -> dict[str, np.ndarray]:
        return {k: v.copy() for k, v in self.take.backgrounds.items()}

    def __len__(self) -> int:
        return len(self.take)

    def _read(self) -> None:
        caps = {name: cv2.VideoCapture(str(src)) for name, src in self.take.sources.items()}
        try:
            for k in range(len(self.take)):
                frames = {}
                for name, cap in caps.items():
                    ok, img = cap.read()
                    frames[name] = img if ok else None
                while not self._stop.is_set():
                    try:
                        self._queue.put((k, frames), timeout=0.2)
                        break
                    except queue.Full:
                        continue
                if self._stop.is_set():
                    return
            self._queue.put(None)
        finally:
            for cap in caps.values():
                cap.release()

    def __call__(self, index: int) -> dict[str, np.ndarray | None]:
        while True:
            item = self._queue.get()
            if item is None:
                self._queue.put(None)
                raise EOFError(f"{self.take.dir}: the footage ends at frame {len(self.take)}")
            k, frames = item
            if k >= index:
                break
        self.truth = self.truth_of(k)
        return frames

    def truth_of(self, index: int):
        """The truth Pose of slot ``index`` (None: nobody in view, or no truth)."""
        poses = self._truth.poses if self._truth is not None else []
        t = poses[index] if 0 <= index < len(poses) else None
        return t if t is not None and t.known.any() else None

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)

    def __enter__(self) -> TakePlayer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
