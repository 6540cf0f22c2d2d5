"""The per-camera analysis of some cameras in a child process.

The paper gave each camera its own PC. Here the views are independent too, but in one
Python process the analysis is bound by the interpreter lock (threads did not help:
measured), so :class:`ViewWorker` runs the :class:`~mocap.views.analyzer.ViewAnalyzer` of some
cameras in a spawned child while the engine analyses the others. Images go in and
silhouettes (and the top view's arm-free region) come back through shared memory; the
small 2D records through a pipe. The
records are the same as the in-process analysis gives, bit for bit.

:class:`SegmentWorker` is the other way to share the work, for a sequence of frame
sets (:meth:`mocap.engine.engine.Engine.track`): its child runs the images' part of every
camera's analysis (the floor test, silhouettes, contours) on the next frame set while the
calling process finishes, labels and fuses this one. Which process finds each
camera's features (the contour's maxima, the top view's arm-free region, the skin
blobs) follows the two processes' waits (:class:`FeatureShare`): the one that waits
for the other takes more. (The child also sampled the silhouettes on the trunk's
grid while the fusion was the larger half; measured in docs/design.md, section 6.)
"""

from __future__ import annotations

import multiprocessing as mp
import time
from collections.abc import Mapping, Sequence
from multiprocessing import shared_memory
from multiprocessing.connection import wait

import cv2
import numpy as np

from mocap.fusion import hull
from mocap.fusion.legs import finish_legs
from mocap.model.body import Body
from mocap.model.rig import Rig
from mocap.views.analyzer import ViewAnalyzer, ViewRecord
from mocap.views.floor import FloorTest
from mocap.views.silhouette import Background, SilhouetteParams


def _carve(buf, shapes) -> list[np.ndarray]:
    """uint8 arrays of the given shapes, one after the other in ``buf``."""
    out, offset = [], 0
    for shape in shapes:
        out.append(np.ndarray(shape, np.uint8, buffer=buf, offset=offset))
        offset += int(np.prod(shape))
    return out


def _attach(in_name: str, out_name: str, layout):
    """In a child: the blocks of :class:`_ChildWork` and their arrays (``layout``: the
    shapes in, then out): images in; every camera's silhouette and a top view's
    arm-free region out. Cameras may differ in image size."""
    shm_in = shared_memory.SharedMemory(name=in_name)
    shm_out = shared_memory.SharedMemory(name=out_name)
    return (shm_in, shm_out, _carve(shm_in.buf, layout[0]), _carve(shm_out.buf, layout[1]))


def _child(conn, rig_dict, body_dict, cameras, plates, params, in_name, out_name,
           layout) -> None:
    cv2.setNumThreads(1)  # the calling process has the other core: OpenCV's own
    # threads here would only spin beside it (measured: 0.86-1.0 of the time a frame)
    rig, body = Rig.from_dict(rig_dict), Body.from_dict(body_dict)
    index = {c.name: i for i, c in enumerate(rig)}
    shm_in, shm_out, images, masks = _attach(in_name, out_name, layout)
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
            present, hints, grid, verdicts = msg
            out, own = {}, {}
            for i, a in enumerate(analyzers):
                if not present[i]:
                    continue
                rec = a.analyze(images[i], hints.get(a.camera), verdicts.get(a.camera))
                if rec.found:
                    own[a.camera] = rec.mask
                if rec.mask is not None:
                    masks[index[a.camera]][...] = rec.mask
                    rec.mask = None  # travels through shared memory
                if rec.core is not None:  # the top view's arm-free region, likewise
                    masks[len(rig)][...] = rec.core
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


def _segment_child(conn, rig_dict, plates, params, in_name, out_name, layout,
                   floor_test, shadow_views=0) -> None:
    cv2.setNumThreads(1)  # as in _child
    rig = Rig.from_dict(rig_dict)
    shm_in, shm_out, images, masks = _attach(in_name, out_name, layout)
    analyzers = [ViewAnalyzer(c.name, c.role, Background.from_plate(plate), params)
                 for c, plate in zip(rig, plates, strict=True)]
    floor = (FloorTest(rig, dict(zip(rig.names, plates, strict=True)), shadow_views=shadow_views)
             if floor_test else None)
    conn.send("ready")
    idle_from = time.perf_counter()
    try:
        while True:
            msg = conn.recv()
            idle = time.perf_counter() - idle_from  # waiting for this frame set
            if msg is None:
                break
            _, present, finish = msg
            out = {}
            t0 = time.perf_counter()
            verdicts = floor({c.name: images[i] if present[i] else None
                              for i, c in enumerate(rig)}) if floor is not None else {}
            t_floor = time.perf_counter() - t0
            for i, a in enumerate(analyzers):
                if not present[i]:
                    continue
                # the maxima and skin blobs of the views ``finish`` names only: the
                # caller finishes the others (:class:`FeatureShare`)
                rec = a.segment(images[i], verdicts.get(a.camera), features=finish[i])
                if rec.mask is not None:  # travels through shared memory
                    masks[i][...], rec.mask = rec.mask, True
                if rec.core is not None:  # the top view's arm-free region, likewise
                    masks[len(rig)][...], rec.core = rec.core, True
                out[a.camera] = rec
            if floor is not None:
                spread_time(out, "floor_test", t_floor)
            conn.send((out, idle))
            idle_from = time.perf_counter()
    finally:
        del images, masks
        shm_in.close()
        shm_out.close()
        conn.close()


def spread_time(records: Mapping[str, ViewRecord], stage: str, seconds: float) -> None:
    """``seconds`` of a stage that served every record of a frame set (the floor
    test), shared equally into their timings: the diagnostics add them up again."""
    for rec in records.values():
        rec.timings[stage] = seconds / len(records)


class _ChildWork:
    """A spawned child with two shared-memory blocks: ``k`` images in, the rig's
    silhouettes (and a top view's arm-free region) out. Close it (or use ``with``)."""

    def _open(self, rig: Rig, names: Sequence[str]) -> None:
        """Blocks for the images of cameras ``names`` in, and every camera's silhouette
        and the top view's arm-free region out, each at its camera's image size."""
        shape = {c.name: (c.size[1], c.size[0]) for c in rig}
        tops = [c.name for c in rig if c.role == "top"]
        core = shape[tops[0]] if tops else (1, 1)
        self.layout = ([(*shape[n], 3) for n in names], [shape[c.name] for c in rig] + [core])
        size_in, size_out = (max(1, sum(int(np.prod(s)) for s in part)) for part in self.layout)
        self._in = shared_memory.SharedMemory(create=True, size=size_in)
        self._out = shared_memory.SharedMemory(create=True, size=size_out)
        self._images = _carve(self._in.buf, self.layout[0])
        self._masks = _carve(self._out.buf, self.layout[1])
        self._proc = None

    def _start(self, target, args) -> None:
        """The child (:func:`_spawn`); where it does not start, the blocks are freed."""
        try:
            self._conn, self._proc = _spawn(target, args)
        except BaseException:
            self._free()
            raise

    def _free(self) -> None:
        del self._images, self._masks
        for shm in (self._in, self._out):
            shm.close()
            shm.unlink()

    def close(self) -> None:
        if self._proc is None:
            return
        self._proc = _stop(self._conn, self._proc)
        self._free()

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:
            pass


class FeatureShare:
    """How many cameras' features (:meth:`~mocap.views.analyzer.ViewAnalyzer.features`:
    the contour's maxima, the top view's arm-free region, the skin blobs) the
    segmenting process finishes, the first :attr:`count` in the rig's order, so that
    neither process waits long on the other.

    The two work in step, a frame set apart: a frame set takes as long as the busier
    one. Each frame set, the child says how long it waited for the set (``idle``) and
    the caller how long it waited for the child's records (``wait``); only one of the
    two is more than a moment. Over ``settle`` frame sets, where the child waited
    longer than the next camera's features take, it takes them (both then wait less);
    where the caller waited longer than the last camera's features take, they come
    back. A caller that waits for its frames (live cameras at their own clock) leaves
    the child waiting too, and hands it every camera's features: the caller's own
    time a frame set, the engine's latency, is the shorter for it.

    Which process finds a camera's features does not change them (the same code on
    the same record and image).
    """

    def __init__(self, cameras: int, count: int = 0, settle: int = 4) -> None:
        self.cameras, self.count, self.settle = cameras, count, settle
        self._gaps: list[float] = []

    def update(self, idle: float, wait: float, costs: Sequence[float]) -> None:
        """One frame set's ``idle`` and ``wait`` (seconds) and each camera's features
        (seconds, rig order)."""
        self._gaps.append(idle - wait)
        if len(self._gaps) < self.settle:
            return
        gap = float(np.median(self._gaps))
        self._gaps = []
        if self.count < self.cameras and gap > costs[self.count]:
            self.count += 1
        elif self.count > 0 and gap < -costs[self.count - 1]:
            self.count -= 1


class SegmentWorker(_ChildWork):
    """The images' half of :meth:`~mocap.views.analyzer.ViewAnalyzer.segment` of every
    camera of ``rig`` in a child process, one frame set ahead of the caller: the other
    views' word on the darker pixels (``floor_test``), each silhouette and its contour,
    and the features of the cameras the caller asks for. The caller finishes the other
    records (:meth:`~mocap.views.analyzer.ViewAnalyzer.features`), then labels every
    record (``label``) while the child segments the next set.

    :meth:`submit` a frame set, then :meth:`collect` its records (silhouettes copied
    out), in the order submitted; :attr:`idle` is how long the child waited for the
    frame set last collected, :attr:`wait` how long :meth:`collect` waited for it
    (seconds).
    """

    def __init__(self, rig: Rig, plates: Mapping[str, np.ndarray],
                 params: SilhouetteParams | None = None, floor_test: bool = False,
                 shadow_views: int = 0) -> None:
        self.names = rig.names
        self._open(rig, rig.names)
        self._start(_segment_child, (
            rig.to_dict(), [np.asarray(plates[c]) for c in self.names], params,
            self._in.name, self._out.name, self.layout, floor_test, shadow_views))
        self._pending: list[list[str]] = []  # per frame set handed over: its finished views
        self.idle = self.wait = 0.0

    def submit(self, frames: Mapping[str, np.ndarray | None],
               finish: Sequence[str] = ()) -> None:
        """Hand over one frame set (copied: the caller may reuse the images);
        ``finish``: the cameras whose features the child finds too."""
        present = []
        for i, name in enumerate(self.names):
            img = frames.get(name)
            present.append(img is not None)
            if img is not None:
                self._images[i][...] = img
        self._conn.send(("segment", present, [n in finish for n in self.names]))
        self._pending.append(list(finish))

    def collect(self) -> tuple[dict[str, ViewRecord], list[str]]:
        """The segment records of the frame set submitted first (unlabelled; the
        maxima and skin blobs only of the cameras it was to finish), and those
        cameras."""
        if not self._pending:
            raise RuntimeError("SegmentWorker: no frame set was submitted to collect")
        finished = self._pending.pop(0)
        t0 = time.perf_counter()
        out, self.idle = _receive(self._conn, self._proc)
        self.wait = time.perf_counter() - t0
        for name, rec in out.items():
            if rec.mask is True:
                rec.mask = self._masks[self.names.index(name)].copy()
            if rec.core is True:
                rec.core = self._masks[-1].copy()
        return out, finished

    def drain(self) -> None:
        """Drop every unread answer (a sequence abandoned half way)."""
        while self._pending:
            self._pending.pop(0)
            _receive(self._conn, self._proc)

    def close(self) -> None:
        if self._proc is not None and self._proc.is_alive():
            self.drain()  # else the child may wait to send an answer nobody reads
        super().close()


def _spawn(target, args):
    """Start ``target(conn, *args)`` in a spawned daemon child; wait for its "ready".

    The arguments (the background plates: megabytes) go through the pipe once the
    child runs, not with the process: Python writes a process's arguments into a pipe
    the child reads at its start, and a child that fails before reading them leaves
    that write, and this process, blocked for ever."""
    ctx = mp.get_context("spawn")
    conn, child = ctx.Pipe()
    proc = ctx.Process(target=_child_main, daemon=True, args=(child,))
    proc.start()
    child.close()
    try:
        conn.send((target, args))
    except OSError:  # (the child is gone: its end of the pipe closed)
        pass
    if _receive(conn, proc) != "ready":
        raise RuntimeError("the analysis process did not start")
    return conn, proc


def _child_main(conn) -> None:
    """The spawned child: its target and arguments from the pipe, then the target."""
    target, args = conn.recv()
    target(conn, *args)


def _receive(conn, proc):
    """The child's next message; a RuntimeError that says why, not an EOFError or a
    wait for ever, where the child has exited instead (a script that starts the engine
    with ``processes=2`` from its top level, without ``if __name__ == "__main__":``,
    makes every child fail as it starts: Python's spawned children import the script
    again)."""
    while True:
        if conn in wait([conn, proc.sentinel]):
            try:
                return conn.recv()
            except EOFError:
                break
        elif not conn.poll():  # (only the sentinel: the child has exited)
            break
    proc.join(timeout=5)
    raise RuntimeError(
        f"the engine's analysis process exited (exit code {proc.exitcode}) without an "
        f"answer; a script that runs the engine with processes=2 must start it under "
        f"`if __name__ == \"__main__\":` (Python's spawned processes import the script "
        f"again), or use processes=1")


def _stop(conn, proc) -> None:
    try:
        conn.send(None)
    except (BrokenPipeError, OSError):
        pass
    proc.join(timeout=5)
    if proc.is_alive():
        proc.terminate()
    conn.close()


class ViewWorker(_ChildWork):
    """ViewAnalyzers of some of ``rig``'s cameras (``names``) in a child process.

    Call :meth:`submit` with a frame set (and the analysis hints), do other work, then
    :meth:`collect` the records; likewise :meth:`submit_legs` / :meth:`collect_legs`
    finish a frame's legs (:func:`mocap.fusion.legs.finish_legs`). Close it (or use ``with``).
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
        self._open(rig, [n for n, _ in self.cameras])
        self._start(_child, (
            rig.to_dict(), body.to_dict(), self.cameras,
            [np.asarray(plates[n]) for n, _ in self.cameras],
            params, self._in.name, self._out.name, self.layout))
        self._pending: list[bool] | None = None
        self._legs_pending = False

    def submit(self, frames: Mapping[str, np.ndarray | None], hints: Mapping[str, dict],
               grid: tuple | None = None, verdicts: Mapping | None = None) -> None:
        """Hand over one frame set; the images are copied, the caller may reuse them.

        ``grid``: :func:`mocap.fusion.hull.trunk_grid`'s arguments, to sample these views'
        silhouettes on it too (:meth:`collect` then returns them); ``verdicts``: the
        :class:`~mocap.views.floor.FloorTest` verdicts of the frame set (all views').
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
                self._images[i][...] = img
        verdicts = verdicts or {}
        self._conn.send((present, {n: hints[n] for n, _ in self.cameras if n in hints}, grid,
                         {n: verdicts[n] for n, _ in self.cameras if n in verdicts}))
        self._pending = present

    def collect(self) -> tuple[dict[str, ViewRecord], tuple | None]:
        """The records of the frame set last submitted (silhouettes copied out), and
        the hull slices asked for: ``(cameras, (len(zs), n, n) bool)`` or None."""
        if self._pending is None:
            raise RuntimeError("ViewWorker.collect: nothing was submitted")
        out, part = _receive(self._conn, self._proc)
        for name, _ in self.cameras:
            if name in out:
                out[name].mask = self._masks[self._index[name]].copy()
                if out[name].core is True:
                    out[name].core = self._masks[-1].copy()
        self._pending = None
        return out, part

    def submit_legs(self, job: dict, masks: Mapping[str, np.ndarray]) -> None:
        """Start :func:`mocap.fusion.legs.finish_legs` on ``job``; ``masks``: the silhouettes
        of the cameras this worker does not analyse (its own it has)."""
        for name, m in masks.items():
            self._masks[self._index[name]][...] = m
        self._conn.send(("legs", job))
        self._legs_pending = True

    def collect_legs(self) -> dict:
        if not self._legs_pending:
            raise RuntimeError("ViewWorker.collect_legs: nothing was submitted")
        self._legs_pending = False
        return _receive(self._conn, self._proc)

    def reset(self) -> None:
        """Forget the tracked feature positions (the engine re-initialises)."""
        self._conn.send("reset")

