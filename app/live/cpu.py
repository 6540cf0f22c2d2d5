"""How much of the machine a live session used: the CPU time of this process and of
its child processes (the engine's analysis process, the picture process, a studio
process) over a stretch of wall time, in cores.

A loop that holds its clock can still be one that a slower machine cannot run: its
frame time counts only the loop's own critical path, while the cores it uses tell how
much slower a machine may be before the processes no longer fit (``cores`` of
``available``).
"""

from __future__ import annotations

import os
import time

import psutil


class CpuUse:
    """``start()`` before the stretch, ``stop()`` after it (children still running at
    both: a child that starts or ends between counts only from or up to then)."""

    def __init__(self) -> None:
        self._me = psutil.Process()
        self._t0: float | None = None
        self._at0: dict[int, float] = {}

    def _times(self) -> dict[int, float]:
        out = {}
        for p in [self._me, *self._me.children(recursive=True)]:
            try:
                t = p.cpu_times()
            except psutil.Error:  # ended meanwhile
                continue
            out[p.pid] = t.user + t.system
        return out

    def start(self) -> None:
        self._t0, self._at0 = time.perf_counter(), self._times()

    def stop(self) -> dict:
        """``{"seconds", "cores", "loop_process", "child_processes", "available"}``:
        wall seconds, and CPU seconds per wall second: all, this process's, its
        children's; ``available``: the machine's cores."""
        if self._t0 is None:
            raise RuntimeError("CpuUse.stop() before start()")
        wall = max(time.perf_counter() - self._t0, 1e-9)
        now = self._times()
        used = {pid: t - self._at0.get(pid, 0.0) for pid, t in now.items()}
        own = used.pop(self._me.pid, 0.0)
        children = sum(used.values())
        return {
            "seconds": round(wall, 2),
            "cores": round((own + children) / wall, 2),
            "loop_process": round(own / wall, 2),
            "child_processes": round(children / wall, 2),
            "available": os.cpu_count(),
        }
