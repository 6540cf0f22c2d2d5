"""The per-camera analysis of some cameras in a child process.

The paper gave each camera its own PC. Here the views are independent too, but in one
Python process the analysis is bound by the interpreter lock (threads did not help:
measured), so :class:`ViewWorker` runs the :class:`~mocap.views.ViewAnalyzer` of some
cameras in a spawned child while the engine analyses the others. Images go in and
silhouettes (and the top view's arm-free region) come back through shared memory; the
small 2D records through a pipe. The
records are the same as the in-process analysis gives, bit for bit.
"""

from __future__ import annotations

import multiprocessing as mp
from collections.abc import Mapping, Sequence
from multiprocessing import shared_memory

import cv2
import numpy as np

from mocap import hull
from mocap.body import Body
from mocap.legs import finish_legs
from mocap.rig import Rig
from mocap.silhouette import Background, SilhouetteParams
from mocap.views import ViewAnalyzer, ViewRecord


def _child(conn, rig_dict, body_dict, cameras, plates, params, in_name, out_name,
           shape) -> None:
    cv2.setNumThreads(1)  # the calling process has the other core: OpenCV's own
    # threads here would only spin beside it (measured: 0.86-1.0 of the time a frame)
    rig, body = Rig.from_dict(rig_dict), Body.from_dict(body_dict)
    index = {c.name: i for i, c in enumerate(rig)}
    shm_in = shared_memory.SharedMemory(name=in_name)
    shm_out = shared_memory.SharedMemory(name=out_name)
    images = np.ndarray((len(cameras), *shape, 3), np.uint8, buffer=shm_in.buf)
    masks = np.ndarray((len(rig) + 1, *shape), np.uint8, buffer=shm_out.buf)  # + a core
    analyzers = [ViewAnalyzer(name, role, Background.from_plate(plate), params)
                 for (name, role), plate in zip(cameras, plates, strict=True)]
    conn.send("ready")
    try:
        while True:
            msg = conn.recv()
            if msg is None:
                break
            if msg == "reset":
                for a in analyzers:
                    a.previous = {}
                continue
            if msg[0] == "legs":
                job = msg[1]
                conn.send(finish_legs(rig, body, {n: masks[index[n]] for n in job["found"]},
                                      job))
                continue
            present, hints, grid = msg
            out, own = {}, {}
            for i, a in enumerate(analyzers):
                if not present[i]:
                    continue
                rec = a.analyze(images[i], hints.get(a.camera))
                if rec.found:
                    own[a.camera] = rec.mask
                if rec.mask is not None:
                    masks[index[a.camera]] = rec.mask
                    rec.mask = None  # travels through shared memory
                if rec.core is not None:  # the top view's arm-free region, likewise
                    masks[len(rig)] = rec.core
                    rec.core = True
                out[a.camera] = rec
            part = None
            if grid is not None:  # these views' share of the trunk's hull
                part = hull.trunk_share(rig, own, grid)
            conn.send((out, part))
    finally:
        del images, masks
        shm_in.close()
        shm_out.close()
        conn.close()


class ViewWorker:
    """ViewAnalyzers of some of ``rig``'s cameras (``names``) in a child process.

    Call :meth:`submit` with a frame set (and the analysis hints), do other work, then
    :meth:`collect` the records; likewise :meth:`submit_legs` / :meth:`collect_legs`
    finish a frame's legs (:func:`mocap.legs.finish_legs`). Close it (or use ``with``).
    """

    def __init__(
        self,
        rig: Rig,
        body: Body,
        names: Sequence[str],
        plates: Mapping[str, np.ndarray],
        params: SilhouetteParams | None = None,
    ) -> None:
        self.cameras = [(rig[n].name, rig[n].role) for n in names]
        self._index = {c.name: i for i, c in enumerate(rig)}
        shapes = {(c.size[1], c.size[0]) for c in rig}
        if len(shapes) != 1:
            raise ValueError(f"ViewWorker: the rig's cameras differ in image size "
                             f"{sorted(shapes)}; run the engine with processes=1")
        self.shape = shapes.pop()
        k, (h, w) = len(self.cameras), self.shape
        self._in = shared_memory.SharedMemory(create=True, size=k * h * w * 3)
        self._out = shared_memory.SharedMemory(create=True, size=(len(rig) + 1) * h * w)
        self._images = np.ndarray((k, h, w, 3), np.uint8, buffer=self._in.buf)
        self._masks = np.ndarray((len(rig) + 1, h, w), np.uint8, buffer=self._out.buf)
        ctx = mp.get_context("spawn")
        self._conn, child = ctx.Pipe()
        self._proc = ctx.Process(
            target=_child, daemon=True,
            args=(child, rig.to_dict(), body.to_dict(), self.cameras,
                  [np.asarray(plates[n]) for n, _ in self.cameras],
                  params, self._in.name, self._out.name, self.shape))
        self._proc.start()
        child.close()
        if self._conn.recv() != "ready":
            raise RuntimeError("ViewWorker: the child process did not start")
        self._pending: list[bool] | None = None
        self._legs_pending = False

    def submit(self, frames: Mapping[str, np.ndarray | None], hints: Mapping[str, dict],
               grid: tuple | None = None) -> None:
        """Hand over one frame set; the images are copied, the caller may reuse them.

        ``grid``: :func:`mocap.hull.trunk_grid`'s arguments, to sample these views'
        silhouettes on it too (:meth:`collect` then returns them).
        """
        if self._legs_pending:  # a frame abandoned half way: drop its answer
            self.collect_legs()
        if self._pending is not None:
            self.collect()
        present = []
        for i, (name, _) in enumerate(self.cameras):
            img = frames.get(name)
            present.append(img is not None)
            if img is not None:
                self._images[i] = img
        self._conn.send((present, {n: hints[n] for n, _ in self.cameras if n in hints}, grid))
        self._pending = present

    def collect(self) -> tuple[dict[str, ViewRecord], tuple | None]:
        """The records of the frame set last submitted (silhouettes copied out), and
        the hull slices asked for: ``(cameras, (len(zs), n, n) bool)`` or None."""
        if self._pending is None:
            raise RuntimeError("ViewWorker.collect: nothing was submitted")
        out, part = self._conn.recv()
        for name, _ in self.cameras:
            if name in out:
                out[name].mask = self._masks[self._index[name]].copy()
                if out[name].core is True:
                    out[name].core = self._masks[-1].copy()
        self._pending = None
        return out, part

    def submit_legs(self, job: dict, masks: Mapping[str, np.ndarray]) -> None:
        """Start :func:`mocap.legs.finish_legs` on ``job``; ``masks``: the silhouettes
        of the cameras this worker does not analyse (its own it has)."""
        for name, m in masks.items():
            self._masks[self._index[name]] = m
        self._conn.send(("legs", job))
        self._legs_pending = True

    def collect_legs(self) -> dict:
        if not self._legs_pending:
            raise RuntimeError("ViewWorker.collect_legs: nothing was submitted")
        self._legs_pending = False
        return self._conn.recv()

    def reset(self) -> None:
        """Forget the tracked feature positions (the engine re-initialises)."""
        self._conn.send("reset")

    def close(self) -> None:
        if self._proc is None:
            return
        try:
            self._conn.send(None)
        except (BrokenPipeError, OSError):
            pass
        self._proc.join(timeout=5)
        if self._proc.is_alive():
            self._proc.terminate()
        self._proc = None
        self._conn.close()
        del self._images, self._masks
        for shm in (self._in, self._out):
            shm.close()
            shm.unlink()

    def __enter__(self) -> ViewWorker:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:
            pass
