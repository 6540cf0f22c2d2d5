"""Where each camera's analysis of a frame set runs (thin state around
:class:`~mocap.views.analyzer.ViewAnalyzer`), for :class:`mocap.engine.engine.Engine`.

Three ways, by the engine's settings and how it is called:

- in this process, on ``threads`` threads (``processes=1``);
- one frame set at a time (:meth:`ViewAnalysis.analyze` with ``processes=2``): the top
  camera and every other side camera in a child process (:func:`child_share`,
  :class:`~mocap.engine.workers.ViewWorker`), the others here, each process sampling its own
  silhouettes on the trunk's hull grid;
- a sequence (:meth:`ViewAnalysis.segmented`, from :meth:`ViewAnalysis.start_segmenting`
  on): the child segments every view of the next frame set (the floor test, silhouettes
  and contours: :class:`~mocap.engine.workers.SegmentWorker`), and finds the features of
  as many of them as :class:`~mocap.engine.workers.FeatureShare` gives it, while this
  process finishes the others' records of the current one and labels them all.

The child process starts with the first frame set, in the form that call needs. One
frame set at a time, the hull each process sampled waits in
:attr:`ViewAnalysis.hull_part` for the fusion (:meth:`ViewAnalysis.known_hull`).
"""

from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from mocap.engine.workers import FeatureShare, SegmentWorker, ViewWorker, spread_time
from mocap.errors import InputError
from mocap.fusion import hull
from mocap.model.body import Body
from mocap.model.rig import Rig
from mocap.views.analyzer import ViewAnalyzer, ViewRecord
from mocap.views.floor import FloorTest
from mocap.views.silhouette import Background, SilhouetteParams

TOP_COST = 0.6  # the top view's analysis against a side view's (measured: 1.7 vs 2.7 ms)


def child_share(sides, top) -> list[str]:
    """The cameras the analysis process takes: the top one and every other side camera,
    as many as keep its share of the analysis (by :data:`TOP_COST`) at half or less --
    the calling process has the fusion to do after its own share."""
    mine = ([top] if top is not None else []) + list(sides[0::2])
    cost = {c.name: TOP_COST if c is top else 1.0 for c in [*sides, top] if c is not None}
    half = sum(cost.values()) / 2
    while len(mine) > 1 and sum(cost[c.name] for c in mine) > half:
        mine.pop()
    return [c.name for c in mine]


class ViewAnalysis:
    """The per-camera analysis of one rig's frame sets.

    Args:
        rig, body: the cameras and the person (the child finishes legs too).
        backgrounds: camera name -> (H, W, 3) uint8 BGR plate.
        processes, threads: as :class:`mocap.engine.params.EngineParams`.

    Attributes:
        analyzers: camera -> its :class:`~mocap.views.analyzer.ViewAnalyzer` here (only
            labelling, for the cameras segmented in the child).
        worker: the :class:`~mocap.engine.workers.ViewWorker`, once frame sets go one at a
            time with ``processes=2``; segmenter: the
            :class:`~mocap.engine.workers.SegmentWorker`, once a sequence has started.
        hull_part: ``(start, {camera: mask}, slices)`` the last analysis sampled on
            the trunk's grid, or None;
            hull_time: seconds this process spent sampling it.
    """

    def __init__(self, rig: Rig, body: Body, backgrounds: dict[str, np.ndarray],
                 processes: int = 1, threads: int = 1,
                 silhouette_params: SilhouetteParams | None = None,
                 floor_test: bool = False, shadow_views: int = 0) -> None:
        self.rig, self.body = rig, body
        self.floor = (FloorTest(rig, backgrounds, shadow_views=shadow_views) if floor_test
                      else None)
        self._shadow_views = shadow_views
        tops = rig.by_role("top")
        # the analysis process's cameras are analysed there only
        self._theirs = (child_share(rig.by_role("side"), tops[0] if tops else None)
                        if processes > 1 else [])
        self.analyzers = {
            cam.name: ViewAnalyzer(cam.name, cam.role, Background.from_plate(
                backgrounds[cam.name]), silhouette_params)
            for cam in rig if cam.name not in self._theirs}
        # the views are independent (the paper ran one PC per camera): analyse them on
        # a few threads; OpenCV and numpy release the GIL in the heavy parts
        # (with the analysis process the calling thread does its share alone:
        # threads beside it only crowd the two cores, measured 0.3-0.5 ms a frame slower)
        self._pool = (ThreadPoolExecutor(threads)
                      if threads > 1 and processes == 1 else None)
        self.worker: ViewWorker | None = None
        self.segmenter: SegmentWorker | None = None
        self._plates, self._silhouette_params = backgrounds, silhouette_params
        self.hull_part = None
        self.hull_time = 0.0

    def check_frames(self, frames: dict[str, np.ndarray | None]) -> None:
        """Refuse, naming the camera, a frame that is not an (H, W, 3) uint8 image of
        its camera's size."""
        for cam in self.rig:
            img = frames.get(cam.name)
            if img is not None and (img.dtype != np.uint8 or img.shape != (*cam.size[::-1], 3)):
                raise InputError(f"Engine: frame of camera '{cam.name}': expected a "
                                 f"({cam.size[1]}, {cam.size[0]}, 3) uint8 BGR image, got "
                                 f"{img.dtype} of shape {img.shape}")

    def reset(self) -> None:
        """Forget the tracked feature positions (the engine re-initialises)."""
        for a in self.analyzers.values():
            a.previous = {}
        if self.worker is not None:
            self.worker.reset()

    def close(self) -> None:
        """Stop the child process and threads, if any."""
        for w in (self.worker, self.segmenter):
            if w is not None:
                w.close()
        self.worker = self.segmenter = None
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None

    # --- one frame set at a time ----------------------------------------------------

    def analyze(self, frames: dict[str, np.ndarray | None], hints: dict[str, dict],
                grid: tuple | None) -> dict[str, ViewRecord]:
        """The records of one frame set (already checked), in rig order. ``grid``:
        :func:`mocap.fusion.hull.trunk_grid`'s ``(start, radius)`` to sample the silhouettes on
        with the analysis process (into :attr:`hull_part`), or None."""
        self.hull_part, self.hull_time = None, 0.0
        if self.segmenter is not None:
            self.restart()
            self.submit(frames)
            return self.segmented(None, hints, frames)
        if self._theirs and self.worker is None:
            self.worker = ViewWorker(self.rig, self.body, self._theirs, self._plates,
                                     self._silhouette_params)
        t0 = time.perf_counter()
        verdicts = self.floor(frames) if self.floor is not None else {}
        t_floor = time.perf_counter() - t0
        if self.worker is not None:
            self.worker.submit(frames, hints, grid, verdicts)
        todo = [(c.name, frames.get(c.name)) for c in self.rig
                if c.name in self.analyzers and frames.get(c.name) is not None]

        def one(item):
            name, img = item
            return name, self.analyzers[name].analyze(img, hints.get(name), verdicts.get(name))

        out = dict(map(one, todo)) if self._pool is None else dict(self._pool.map(one, todo))
        if self.worker is not None:
            part = None
            if grid is not None:
                t0 = time.perf_counter()
                part = hull.trunk_share(self.rig,
                                        {n: r.mask for n, r in out.items() if r.found}, grid)
                self.hull_time = time.perf_counter() - t0
            theirs, their_part = self.worker.collect()
            out.update(theirs)
            if part is not None and their_part is not None:
                self.hull_part = (grid[0], {n: out[n].mask for n in part[0] + their_part[0]},
                                  part[1] + their_part[1])
        if self.floor is not None:
            spread_time(out, "floor_test", t_floor)
        return {c.name: out[c.name] for c in self.rig if c.name in out}

    # --- a sequence ---------------------------------------------------------------

    def start_segmenting(self) -> None:
        """From now on the child segments every view, a frame set ahead (it replaces the
        one-at-a-time child; the labelling of the others' views moves here)."""
        if self.segmenter is not None:
            return
        if self.worker is not None:
            self.worker.close()
            self.worker = None
        self.segmenter = SegmentWorker(self.rig, self._plates, self._silhouette_params,
                                       self.floor is not None, self._shadow_views)
        self.share = FeatureShare(len(self.rig))
        self._costs: dict[str, float] = {}  # camera -> its features' seconds, last seen
        for cam in self.rig:
            if cam.name not in self.analyzers:
                self.analyzers[cam.name] = ViewAnalyzer(cam.name, cam.role, None)

    def restart(self) -> None:
        """Before a frame set that starts anew: drop what the segmenting process still
        owes a sequence left half way (a frame set read ahead)."""
        self.segmenter.drain()

    def submit(self, frames: dict[str, np.ndarray | None]) -> None:
        """Hand the segmenting process a frame set, with the features of the cameras
        :attr:`share` gives it."""
        self.segmenter.submit(frames, self.rig.names[: self.share.count])

    def segmented(self, following: dict[str, np.ndarray | None] | None,
                  hints: dict[str, dict], frames: dict[str, np.ndarray | None]
                  ) -> dict[str, ViewRecord]:
        """:meth:`analyze` with the segmenting process: collect the records of the frame
        set it was handed (``frames``, still the caller's), hand it ``following`` (the
        next frame set, if any, to segment while this one is finished, labelled and
        fused), and finish and label the records here. The two processes' waits move
        cameras' features from one to the other (:class:`FeatureShare`)."""
        seg = self.segmenter
        records, finished = seg.collect()
        self.hull_part, self.hull_time = None, 0.0
        if following is not None:
            self.submit(following)
        for name, rec in records.items():
            analyzer = self.analyzers[name]
            if name not in finished:
                analyzer.features(rec, frames[name])
            self._costs[name] = rec.timings.get(analyzer.features_stage,
                                                self._costs.get(name, 0.0))
            analyzer.label(rec, hints.get(name))
        self.share.update(seg.idle, seg.wait, [self._costs.get(n, 0.0) for n in self.rig.names])
        return {c.name: records[c.name] for c in self.rig if c.name in records}

    # --- for the fusion -----------------------------------------------------------

    def known_hull(self, start: np.ndarray, records: dict[str, ViewRecord]):
        """The hull slices the analysis sampled, if they are of these records' masks
        on the grid around ``start``: ``(cameras, slices)`` for :func:`hull.find_trunk`'s
        ``known``, else None."""
        part = self.hull_part
        if part is None or not np.array_equal(part[0], start):
            return None
        if any(n not in records or records[n].mask is not m for n, m in part[1].items()):
            return None
        return list(part[1]), part[2]
