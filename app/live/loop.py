"""The fixed-rate loop: capture -> engine -> physics -> render -> outputs, at 15 fps.

Each tick of the clock is one frame. Stages run in this order, and named hooks run
between them (dm_control's ordering, STYLE.md item 5)::

    before_frame(frame)
    capture   -> frames          (the source: studio, cameras, a take)
    after_capture(frame)
    engine    -> pose
    after_engine(frame)
    physics   -> events          (16 fixed substeps inside the world)
    after_physics(frame)
    render    -> picture
    outputs                      (video, recording, window)
    after_frame(frame)

The clock is injected (STYLE.md item 6): :class:`RealClock` sleeps until each frame's
deadline; :class:`ManualClock` lets tests say how much time every stage takes. When a
frame runs over its budget the loop does not queue up lag: it skips the frames whose
deadlines have already passed, counts them as dropped, and tells the source to skip
them too, so the clock stays on the 15 fps grid.
"""

from __future__ import annotations

import math
import time
from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

HOOKS = ("before_frame", "after_capture", "after_engine", "after_physics", "after_frame")
STAGES = ("capture", "engine", "physics", "render", "outputs")


class RealClock:
    """Wall-clock time (monotonic), seconds since construction."""

    def __init__(self) -> None:
        self._t0 = time.perf_counter()

    def now(self) -> float:
        return time.perf_counter() - self._t0

    def sleep_until(self, t: float) -> None:
        d = t - self.now()
        if d > 0:
            time.sleep(d)


class ManualClock:
    """A clock that only moves when told: ``advance(dt)`` or ``sleep_until``."""

    def __init__(self) -> None:
        self.t = 0.0

    def now(self) -> float:
        return self.t

    def advance(self, dt: float) -> None:
        self.t += dt

    def sleep_until(self, t: float) -> None:
        self.t = max(self.t, t)


@dataclass
class FrameState:
    """What one frame carries through the stages."""

    index: int
    t: float
    frames: dict | None = None
    pose: object = None
    events: list = field(default_factory=list)
    picture: np.ndarray | None = None


@dataclass
class LoopStats:
    """Frame-time statistics of a run (milliseconds)."""

    frames: int = 0
    dropped: int = 0
    frame_ms: list[float] = field(default_factory=list)
    stage_ms: dict[str, list[float]] = field(default_factory=lambda: defaultdict(list))
    duration_s: float = 0.0

    @property
    def fps(self) -> float:
        return self.frames / self.duration_s if self.duration_s > 0 else float("nan")

    def summary(self) -> dict:
        ft = np.asarray(self.frame_ms) if self.frame_ms else np.zeros(1)
        return {
            "frames": self.frames,
            "dropped": self.dropped,
            "fps": round(self.fps, 2),
            "frame_ms_mean": round(float(ft.mean()), 2),
            "frame_ms_p95": round(float(np.percentile(ft, 95)), 2),
            "stages_ms": {
                s: round(float(np.mean(v)), 2) for s, v in self.stage_ms.items() if v
            },
            "stages_ms_p95": {
                s: round(float(np.percentile(v, 95)), 2) for s, v in self.stage_ms.items() if v
            },
        }


class Loop:
    """Runs stage callables at a fixed rate.

    Args:
        fps: frames per second of the clock.
        clock: :class:`RealClock` (live) or :class:`ManualClock` (tests, offline).
        capture: ``(state) -> frames``; gets ``state.index`` (frames skipped when
            dropping are never asked for).
        engine, physics, render, outputs: ``(state) -> None``, filling the state.
        realtime: when False the loop never drops frames (offline: every frame).
    """

    def __init__(
        self,
        fps: int,
        clock,
        capture: Callable,
        engine: Callable | None = None,
        physics: Callable | None = None,
        render: Callable | None = None,
        outputs: Callable | None = None,
        realtime: bool = True,
    ) -> None:
        self.fps = fps
        self.dt = 1.0 / fps
        self.clock = clock
        self.stages = {"capture": capture, "engine": engine, "physics": physics,
                       "render": render, "outputs": outputs}
        self.hooks: dict[str, list[Callable]] = {h: [] for h in HOOKS}
        self.realtime = realtime
        self.stats = LoopStats()

    def add_hook(self, name: str, fn: Callable) -> None:
        if name not in self.hooks:
            raise ValueError(f"Loop: unknown hook {name!r}; hooks are {HOOKS}")
        self.hooks[name].append(fn)

    def _hook(self, name: str, state: FrameState) -> None:
        for fn in self.hooks[name]:
            fn(state)

    def run(self, frames: int | None = None, until: Callable[[], bool] | None = None):
        """Run ``frames`` frame slots (dropped ones count) or until ``until()`` is true."""
        clock, stats = self.clock, self.stats
        start = clock.now()
        index = 0
        while (frames is None or index < frames) and not (until and until()):
            deadline = start + index * self.dt
            clock.sleep_until(deadline)
            state = FrameState(index=index, t=index * self.dt)
            t_frame = clock.now()
            self._hook("before_frame", state)
            for stage in STAGES:
                fn = self.stages[stage]
                t0 = clock.now()
                if fn is not None:
                    result = fn(state)
                    if stage == "capture":
                        state.frames = result
                stats.stage_ms[stage].append(1000 * (clock.now() - t0))
                if stage in ("capture", "engine", "physics"):
                    self._hook(f"after_{stage}", state)
            self._hook("after_frame", state)
            stats.frame_ms.append(1000 * (clock.now() - t_frame))
            stats.frames += 1
            index += 1
            if self.realtime:
                # slots that ended while this frame ran are skipped: keep the grid
                behind = math.floor((clock.now() - start) / self.dt + 1e-9) - index
                if behind > 0:
                    if frames is not None:
                        behind = min(behind, frames - index)
                    stats.dropped += behind
                    index += behind
        stats.duration_s = max(clock.now() - start, self.dt * stats.frames)
        return stats
