"""One capture-to-physics session on the 15 fps loop: what ``demo`` and ``play`` run.

The stages (see :mod:`app.live.loop` for the order and hooks):

- capture: a source's frames for the frame slot (the studio renders exactly that
  slot, so a dropped slot is skipped there too; live cameras hand over their newest),
  checked by an optional :class:`~app.live.monitor.CameraMonitor` (a camera's frame
  that is missing, frozen, corrupt or from a camera that moved is left out, a relit
  one scaled back; each fault is said once on the HUD);
- engine: :class:`mocap.engine.engine.Engine` -> Pose (it sees only images and the rig);
- physics: :class:`physics.world.World` steps 16 x 240 Hz with the avatar on the pose;
- render: the pitch picture with a HUD and a strip of the camera views with their
  silhouettes and features drawn;
- outputs: the video, the pose recording, the window.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import cv2
import numpy as np

from app.live.loop import FrameState, Loop
from app.live.picture import GOAL_BANNER_S, compose
from app.render.overlay import draw_view
from mocap.engine import Engine
from mocap.model import Pose


@dataclass
class SessionLog:
    """What a session produced, frame by frame."""

    poses: list[Pose] = field(default_factory=list)
    truths: list[Pose] = field(default_factory=list)
    kicks: list[dict] = field(default_factory=list)
    events: list[dict] = field(default_factory=list)
    lost: int = 0
    stopped_cameras: set = field(default_factory=set)
    messages: list[str] = field(default_factory=list)
    best_picture: np.ndarray | None = None
    last_picture: np.ndarray | None = None


def strip_tiles(frames: dict, records: dict, width: int, columns: int = 3,
                status: dict | None = None) -> list[tuple]:
    """What :func:`camera_strip` draws, made small: per camera ``(name, tile, record,
    why, scale)``, the image resized to its tile by ``scale``, its record without the
    full-size masks (the top view's core resized with it), or ``why`` it has no frame.
    Cheap to hand to another process, which draws them with :func:`draw_strip`."""
    import dataclasses

    tw = width // columns
    out = []
    for name, img in frames.items():
        if img is None:
            out.append((name, None, None, (status or {}).get(name) or "no frame", 1.0))
            continue
        scale = tw / img.shape[1]
        size = (tw, max(1, int(round(img.shape[0] * scale))))
        tile = cv2.resize(img, size, interpolation=cv2.INTER_LINEAR)
        rec = records.get(name)
        if rec is not None:
            core = (None if rec.core is None else
                    cv2.resize(rec.core, size, interpolation=cv2.INTER_NEAREST))
            rec = dataclasses.replace(rec, mask=None, core=core, skin_blobs=None, timings={})
        out.append((name, tile, rec, None, scale))
    return out


def draw_strip(tiles: list[tuple], width: int, columns: int = 3) -> np.ndarray:
    """The camera views of :func:`strip_tiles` in a grid ``width`` pixels wide, each with
    its silhouette contour and features drawn at the tile's scale."""
    tw = width // columns
    drawn = []
    for name, tile, rec, why, scale in tiles:
        if tile is None:
            th = int(round(tw * 3 / 4))
            tile = np.zeros((th, tw, 3), np.uint8)
            cv2.putText(tile, f"{name}: {why}", (6, th // 2), cv2.FONT_HERSHEY_SIMPLEX,
                        0.45, (0, 0, 255), 1)
        elif rec is not None:
            tile = draw_view(tile, rec, scale=scale, resized=True)
        drawn.append(tile)
    th = max(t.shape[0] for t in drawn)
    rows = []
    for r in range(0, len(drawn), columns):
        row = [cv2.resize(t, (tw, th)) if t.shape[:2] != (th, tw) else t
               for t in drawn[r : r + columns]]
        row += [np.zeros((th, tw, 3), np.uint8)] * (columns - len(row))
        rows.append(np.hstack(row))
    grid = np.vstack(rows)
    if grid.shape[1] != width:
        grid = np.hstack([grid, np.zeros((grid.shape[0], width - grid.shape[1], 3), np.uint8)])
    return grid


def camera_strip(frames: dict, records: dict, width: int, columns: int = 3,
                 status: dict | None = None) -> np.ndarray:
    """The camera views in a grid ``width`` pixels wide, each drawn small with its
    silhouette contour and features (drawn at the tile's scale: cheap); a camera
    without a frame says why (``status``: camera -> word, default "no frame")."""
    return draw_strip(strip_tiles(frames, records, width, columns, status), width, columns)


class Session:
    """Wires a frame source, the engine, the physics world and the scene renderer onto a
    :class:`~app.live.loop.Loop`.

    Args:
        source: ``(frame_index) -> {camera: image or None}``.
        engine: the pose engine. world: a ``physics.world.World``.
        renderer: a scene renderer with ``render(state) -> BGR image`` (or None: no
            pictures). truth: optional ``() -> Pose`` of the frame just captured (the
            studio's ground truth, for scoring only; the engine never sees it).
        sinks: called with ``(picture, pose)`` after each rendered frame (the pose's
            ``frame`` is the slot's index).
        monitor: an :class:`~app.live.monitor.CameraMonitor` checking every frame
            before the engine sees it (None: every frame goes to the engine).
        keep_poses: keep every pose (and truth) in ``log`` (a demo scores them at the
            end); a long live session writes them out through a sink instead, so its
            memory does not grow.
        status: ``() -> {camera: word}`` for the tiles of cameras without a frame, where
            there is no monitor to say (the cluster's fusion: "no node").
        picture: a :class:`~app.live.picture.PictureProcess` drawing the pictures in
            its own process, one frame behind (then ``renderer`` is unused and the
            sinks get no picture: the process writes the video).
        ahead: run the engine as :meth:`Engine.track` does, its analysis process
            segmenting slot k's views while this one fuses slot k-1's: more frames a
            second, the same poses, one slot later (the pose of slot k-1 goes through
            the physics and the picture in slot k; the last one after the loop ends).
    """

    def __init__(self, loop_factory: Callable[..., Loop], source, engine: Engine, world,
                 renderer=None, truth=None, sinks=(), fps: int = 15, monitor=None,
                 keep_poses: bool = True, status=None, picture=None,
                 ahead: bool = False) -> None:
        self.source, self.engine, self.world = source, engine, world
        self.picture = picture
        self._ahead = _Ahead(engine) if ahead else None
        self._last_index = -1
        self._slot = 0
        self._last_pose: Pose | None = None
        self.status = status
        self.renderer, self.truth, self.sinks = renderer, truth, list(sinks)
        self.monitor, self.keep_poses = monitor, keep_poses
        self.log = SessionLog()
        self._last_kick_speed = None
        self._best_kick_speed = -1.0
        self._goals = 0
        self._goal_t: float | None = None
        self.loop = loop_factory(fps, capture=self._capture, engine=self._engine,
                                 physics=self._physics, render=self._render,
                                 outputs=self._outputs)

    # --- stages -------------------------------------------------------------------

    def _capture(self, state):
        self._slot = state.index
        frames = self.source(state.index)
        if self.truth is not None and self.keep_poses:
            self.log.truths.append(self.truth())
        if self.monitor is not None:
            frames = self.monitor(frames, state.t)
            self.log.messages.extend(self.monitor.new_messages())
        return frames

    def _engine(self, state) -> None:
        if self._ahead is not None:
            got = self._ahead.step(state)
            if got is None:  # the first slot: its pose comes in the next one
                return
            state.index, state.t, state.frames, pose = got
        else:
            pose = self.engine.process(state.frames, t=state.t)
        self._engine_done(state, pose)

    def _engine_done(self, state, pose: Pose) -> None:
        pose.frame = state.index
        pose.t = state.t
        state.pose = pose
        if self.keep_poses:
            self.log.poses.append(pose)
        lost = self.engine.diagnostics.lost
        self.log.lost += lost
        if self.monitor is not None:
            self.monitor.person(not lost and bool(pose.known.any()), state.t)

    def _physics(self, state) -> None:
        if state.pose is None and self._ahead is not None:
            return
        # Slots the loop dropped still pass in the world (a ball in flight does not stop
        # for them): the avatar moves through them from the last pose to this one.
        events = []
        gap = state.index - self._last_index if self._last_index >= 0 else 1
        for j in range(1, gap):
            events += self.world.step_frame(_between(self._last_pose, state.pose, j / gap))
        events += self.world.step_frame(state.pose)
        self._last_index, self._last_pose = state.index, state.pose
        state.events = events
        for e in events:
            js = e.to_json()
            self.log.events.append(js)
            if e.type == "kick":
                self.log.kicks.append(js)
                speed = float(np.linalg.norm(e.data["ball_velocity"]))
                self._last_kick_speed = speed
            elif e.type == "goal":
                self._goals += 1
                self._goal_t = state.t

    def _render(self, state) -> None:
        if self.renderer is None and self.picture is None:
            return
        if state.pose is None and self._ahead is not None:
            return
        if self.picture is not None and not self.picture.ready():
            self.picture.skip()  # still drawing the one before: the picture gives way
            return
        world = self.world.state()
        status = ({n: self.monitor.status(n) for n in state.frames}
                  if self.monitor is not None else
                  self.status() if self.status is not None else None)
        width = self.picture.size[0] if self.picture is not None else self.renderer.size[0]
        tiles = strip_tiles(state.frames, self.engine.diagnostics.records, width,
                            status=status)
        stats = self.loop.stats
        # frames processed (this one too) over the slots gone by (ahead, the slot now
        # running is one after this pose's)
        fps = min(self.loop.fps * (stats.frames + 1) / (self._slot + 1), self.loop.fps)
        stage = "  ".join(f"{k} {np.mean(v[-15:]):.0f}" for k, v in stats.stage_ms.items() if v)
        ball = world.ball
        lines = [
            f"t {state.t:5.1f} s   fps {fps:4.1f} / {self.loop.fps}   dropped {stats.dropped}",
            f"ms: {stage}",
            f"goals {self._goals} / shots {len(self.log.kicks)}   last shot "
            + (f"{self._last_kick_speed:.1f} m/s" if self._last_kick_speed else "-")
            + f"   ball {np.linalg.norm(ball.velocity):.1f} m/s",
        ]
        goal = (f"GOAL!  {self._goals} / {len(self.log.kicks)}"
                if self._goal_t is not None and state.t - self._goal_t < GOAL_BANNER_S else None)
        speed = float(np.linalg.norm(ball.velocity))
        best = self.log.kicks and speed > self._best_kick_speed and speed > 1.0
        if best:
            self._best_kick_speed = speed
        if self.picture is not None:
            self.picture.submit(world, tiles, lines + self.log.messages[-3:], goal,
                                speed if best else None)
            return
        state.picture = compose(self.renderer, world, draw_strip(tiles, width),
                                lines + self.log.messages[-3:], goal)
        self.log.last_picture = state.picture
        if best:
            self.log.best_picture = state.picture

    def close_picture(self) -> None:
        """Wait for the picture process' last picture; keep its last and best ones."""
        if self.picture is not None:
            _, last, best = self.picture.close()
            self.log.last_picture, self.log.best_picture = last, best

    def _outputs(self, state) -> None:
        if state.pose is None and self._ahead is not None:
            return
        for sink in self.sinks:
            sink(state.picture, state.pose)

    def run(self, frames: int | None = None, until=None):
        stats = self.loop.run(frames=frames, until=until)
        if self._ahead is not None:  # the last slot's pose, after the clock has stopped
            last = self._ahead.finish()
            if last is not None:
                index, t, frames_, pose = last
                state = FrameState(index=index, t=t, frames=frames_)
                self._engine_done(state, pose)
                for stage in (self._physics, self._render, self._outputs):
                    stage(state)
        return stats



class VideoSink:
    """Writes pictures to an mp4 (``mp4v``) on a writer thread, in order, so that an
    encoder stall does not stall the loop; ``close()`` waits for the last frame.

    Args:
        path: the file. fps: frames per second of the video.
    """

    def __init__(self, path, fps: float, depth: int = 8) -> None:
        import queue
        import threading

        self.path, self.fps = str(path), fps
        self._queue: queue.Queue = queue.Queue(maxsize=depth)
        self._writer = None
        self.frames = 0
        self._thread = threading.Thread(target=self._run, name="video", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while True:
            picture = self._queue.get()
            if picture is None:
                break
            if self._writer is None:
                h, w = picture.shape[:2]
                self._writer = cv2.VideoWriter(self.path, cv2.VideoWriter_fourcc(*"mp4v"),
                                               self.fps, (w, h))
            self._writer.write(picture)
            self.frames += 1

    def write(self, picture: np.ndarray) -> None:
        self._queue.put(picture)  # blocks only when the writer is `depth` frames behind

    def close(self) -> None:
        self._queue.put(None)
        self._thread.join()
        if self._writer is not None:
            self._writer.release()


class _Ahead:
    """:meth:`Engine.track` fed one slot at a time: ``step(state)`` hands it the slot's
    frames and returns the previous slot's (index, t, frames, pose), None at first."""

    def __init__(self, engine: Engine) -> None:
        from collections import deque

        self._sets: deque = deque()
        self._slots: deque = deque()
        engine.start_sequence()  # before the clock starts
        self._track = engine.track(self._frames())
        self._started = False

    def _frames(self):
        while self._sets:  # empty only once finish() asks for the last pose
            yield self._sets.popleft()

    def step(self, state):
        self._sets.append(state.frames)
        self._slots.append((state.index, state.t, state.frames))
        if not self._started:
            self._started = True
            return None
        return self._next()

    def _next(self):
        _, pose = next(self._track)
        return (*self._slots.popleft(), pose)

    def finish(self):
        """The last slot's pose (None when no slot ran)."""
        if not self._slots:
            return None
        out = self._next()
        self._track.close()
        return out


def _between(a: Pose | None, b: Pose | None, s: float) -> Pose | None:
    """The pose a fraction ``s`` of the way from ``a`` to ``b`` (physics' hierarchical
    interpolation: limbs swing along arcs); None where either is None."""
    from physics.skeleton import interpolate

    if a is None or b is None:
        return None
    p = interpolate(a.positions, b.positions, np.array([s]))[0]
    return Pose(p, np.minimum(a.confidence, b.confidence), t=a.t + s * (b.t - a.t),
                frame=b.frame)
