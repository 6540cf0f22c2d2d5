"""The virtual studio in its own process, rendering the next frame while the loop works.

Rendering six views and estimating a pose both want the CPU; in one process they also
share one interpreter lock, so a render thread slows the engine as much as it helps.
:class:`StudioProcess` runs a :class:`~app.studio.Studio` in a child process (spawned,
so its EGL context is its own) and hands frames over through shared memory, two slots
in turn: while the loop works on frame k in one slot, the child renders frame k+1 into
the other. Same frames, same truth as the studio in-process.
"""

from __future__ import annotations

import multiprocessing as mp
from multiprocessing import shared_memory

import numpy as np

from mocap.errors import InputError
from mocap.model import Pose


def _child(conn, rig_dict, body_dict, program, seed, shm_name, shape, lp_threads) -> None:
    import os

    if lp_threads is not None:  # Mesa llvmpipe's render threads in this process
        os.environ["LP_NUM_THREADS"] = str(lp_threads)
    from app.studio import Studio
    from mocap.model import Body, Rig

    rig, body = Rig.from_dict(rig_dict), Body.from_dict(body_dict)
    shm = shared_memory.SharedMemory(name=shm_name)
    slots = np.ndarray(shape, dtype=np.uint8, buffer=shm.buf)
    try:
        with Studio(rig, body, program=program, seed=seed) as studio:
            bgs = studio.backgrounds()
            conn.send([bgs[c.name] for c in rig])
            while True:
                msg = conn.recv()
                if msg is None:
                    break
                index, slot = msg
                frames = studio.render(index)
                for i, cam in enumerate(rig):
                    slots[slot, i] = frames[cam.name]
                conn.send((index, studio.truth.positions, studio.truth.t))
    finally:
        del slots
        shm.close()
        conn.close()


class StudioProcess:
    """A studio rendering in a child process; call it with a frame index.

    ``source(index) -> {camera: image}`` (the images stay valid until the next call);
    ``source.truth`` is the ground-truth Pose of the frame last returned;
    ``source.backgrounds()`` the empty-room plates. Close it (or use ``with``).

    ``lp_threads`` sets Mesa llvmpipe's thread count in the child (0: render on the
    child's own thread, so the child takes one core and leaves the other to the loop;
    None: Mesa's default). It changes speed only, never the pixels.
    """

    def __init__(self, rig, body, program: str, seed: int = 0,
                 lp_threads: int | None = 0) -> None:
        self.rig = rig
        w, h = rig.cameras[0].size
        if any(c.size != (w, h) for c in rig):
            raise InputError("StudioProcess: every camera must have the same image size")
        self.shape = (2, len(rig), h, w, 3)
        self._shm = shared_memory.SharedMemory(create=True, size=int(np.prod(self.shape)))
        self._slots = np.ndarray(self.shape, dtype=np.uint8, buffer=self._shm.buf)
        ctx = mp.get_context("spawn")
        self._conn, child = ctx.Pipe()
        self._proc = ctx.Process(
            target=_child, daemon=True,
            args=(child, rig.to_dict(), body.to_dict(), program, seed, self._shm.name,
                  self.shape, lp_threads))
        self._proc.start()
        if not self._conn.poll(60):
            self.close()
            raise RuntimeError("the studio process did not start within 60 s")
        self._plates = dict(zip(rig.names, self._conn.recv(), strict=True))
        self._pending: tuple[int, int] | None = None  # (index, slot) being rendered
        self._next_slot = 0
        self.truth: Pose | None = None
        self.hits = 0
        self._request(0)  # the first frame is the slowest (shaders): start it now

    def backgrounds(self) -> dict[str, np.ndarray]:
        return {k: v.copy() for k, v in self._plates.items()}

    def _request(self, index: int) -> None:
        slot = self._next_slot
        self._next_slot = 1 - slot
        self._conn.send((index, slot))
        self._pending = (index, slot)

    def _collect(self) -> tuple[int, int]:
        index, slot = self._pending
        got, positions, t = self._conn.recv()
        self._pending = None
        self.truth = Pose(positions, np.ones(len(positions)), t=t, frame=got)
        return index, slot

    def __call__(self, index: int) -> dict[str, np.ndarray]:
        if self._pending is not None and self._pending[0] != index:
            self._collect()  # a slot the loop dropped: discard it
        if self._pending is None:
            self._request(index)
        else:
            self.hits += 1
        _, slot = self._collect()
        frames = {c.name: self._slots[slot, i] for i, c in enumerate(self.rig)}
        self._request(index + 1)  # render the next slot while the loop works on this one
        return frames

    def close(self) -> None:
        try:
            if self._pending is not None and self._proc.is_alive():
                self._conn.recv()
            if self._proc.is_alive():
                self._conn.send(None)
            self._proc.join(timeout=10)
        finally:
            if self._proc.is_alive():
                self._proc.terminate()
            del self._slots
            self._shm.close()
            self._shm.unlink()

    def __enter__(self) -> StudioProcess:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
