"""Run a pose recording through the physics, headless: events and a summary.

``kickcap replay`` is a thin wrapper over :func:`replay_file`. The recording is first
brought to the physics frame rate (``time.frame_fps``): a 15 fps recording is used
frame for frame, any other rate (or a recording with dropped frames) is resampled by
the same hierarchical interpolation the avatar uses between frames; a hole longer than
:data:`MAX_GAP_S` is unknown, not bridged. What could not be simulated faithfully - a
truncated last line, landmarks unknown for some frames (their bones did not collide),
bones that would have had to move implausibly fast - is listed in ``warnings`` rather
than silently replayed as something else.
"""

from __future__ import annotations

import warnings as _warnings
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mocap.errors import InputError
from mocap.model import JOINTS, Body, Pose, Recording
from physics import skeleton
from physics.config import PhysicsConfig
from physics.events import Event, _round
from physics.hooks import Hook
from physics.world import World

MAX_GAP_S = 0.25
"""Seconds: a longer gap between two recorded frames is not interpolated across."""

_SAME_T = 1e-4  # s: a recorded frame this close to a physics frame is used as it is


def resample(recording: Recording, frame_dt: float) -> tuple[list[Pose], bool]:
    """The recording's poses at ``t0 + k * frame_dt`` (t0 = its first frame's time).

    Returns:
        (poses, resampled): resampled is False when every output pose is a recorded
        frame unchanged.
    """
    if len(recording) == 0:
        where = recording.path or "recording"
        raise InputError(f"{where}: no frames to replay (only a header)")
    times = recording.times
    pos = recording.positions
    t0 = times[0]
    n = int(np.floor((times[-1] - t0 + _SAME_T) / frame_dt)) + 1
    tks = t0 + np.arange(n) * frame_dt  # (the same sums as t0 + k * frame_dt)
    below = np.clip(np.searchsorted(times, tks, side="right") - 1, 0, len(times) - 1).tolist()
    known_at = np.all(np.isfinite(pos), axis=2)  # (F, 14) of the recorded frames
    t_rec = times.tolist()
    out: list[Pose] = []
    source: list[int] = []  # the recorded frame each output pose is, -1 if made
    for k, i in enumerate(below):
        tk = tks[k]
        tkf = float(tk)
        if abs(t_rec[i] - tkf) < _SAME_T:
            src = i
        elif i + 1 < len(t_rec) and abs(t_rec[i + 1] - tkf) < _SAME_T:
            src = i + 1
        else:
            src = -1
        if src >= 0:
            p, known = pos[src], known_at[src]
        else:
            if times[i + 1] - times[i] > MAX_GAP_S:
                p = np.full((len(JOINTS), 3), np.nan)
            else:
                gap = times[i + 1] - times[i]
                p = skeleton.interpolate(pos[i], pos[i + 1],
                                         np.array([(tk - times[i]) / gap]))[0]
            known = np.all(np.isfinite(p), axis=1)
        source.append(src)
        out.append(Pose(p.copy(), known.astype(np.float64), t=tk, frame=k))
    changed = source != list(range(len(times)))
    return out, changed


def unknown_runs(poses: Sequence[Pose]) -> list[tuple[str, int, int]]:
    """(landmark, first frame, last frame) for every run of frames it is unknown in."""
    known = np.all(np.isfinite(np.array([p.positions for p in poses])), axis=2)  # (F, 14)
    runs = []
    for j, name in enumerate(JOINTS):
        col = ~known[:, j]
        k = 0
        while k < len(col):
            if col[k]:
                e = k
                while e + 1 < len(col) and col[e + 1]:
                    e += 1
                runs.append((name, k, e))
                k = e + 1
            else:
                k += 1
    return sorted(runs, key=lambda r: (r[1], JOINTS.index(r[0])))


@dataclass
class Shot:
    """What the ball did after one kick (metres, world frame; None = did not happen)."""

    t: float
    bone: str
    exit_speed: float
    landing: list | None = None
    rest: list | None = None
    outcome: str | None = None  # goal, out, rest, kicked (again) or None (still going)

    def to_json(self, digits: int) -> dict:
        return {"t": _round(self.t, digits), "bone": self.bone,
                "exit_speed": _round(self.exit_speed, digits),
                "landing": _round(self.landing, digits), "rest": _round(self.rest, digits),
                "outcome": self.outcome or "moving"}


class TrajectoryRecorder(Hook):
    """Follows the ball: top speed, and per kick where it lands and comes to rest."""

    def __init__(self) -> None:
        self.max_speed = 0.0
        self.shots: list[Shot] = []
        self._open: Shot | None = None
        self._airborne = False
        self._still_since: float | None = None
        self._resets = 0

    def on_event(self, world: World, event: Event) -> None:
        if event.type == "kick":
            if self._open is not None and self._open.outcome is None:
                self._open.outcome = "kicked"
            v = event.data["ball_velocity"]
            self._open = Shot(event.t, event.data["bone"], float(np.linalg.norm(v)))
            self.shots.append(self._open)
            self._airborne = False
            self._still_since = None
        elif self._open is not None and self._open.outcome in (None, "rest"):
            self._open.outcome = event.type

    def after_substep(self, world: World, k: int) -> None:
        b = world.ball
        speed = b.speed
        if speed > self.max_speed:  # (what max(self.max_speed, speed) keeps)
            self.max_speed = speed
        if world.resets != self._resets:  # teleported: the shot is over
            self._resets = world.resets
            self._open = None
        shot = self._open
        if shot is None:
            return
        ev = world.config.events
        r = world.config.ball.radius
        low = b.position[2] <= r + ev.airborne_height
        if not low:
            self._airborne = True
        elif self._airborne and shot.landing is None and world.ball_on_ground():
            shot.landing = b.position[:2].tolist()
        if shot.rest is None and low and b.speed < ev.rest_speed:
            if self._still_since is None:
                self._still_since = world.t
            elif world.t - self._still_since >= ev.rest_time_s - 1e-9:
                shot.rest = b.position[:2].tolist()
                if shot.outcome is None:
                    shot.outcome = "rest"
        else:
            self._still_since = None


@dataclass
class ReplayResult:
    """Events in time order, a summary and warnings; :meth:`to_json` is what
    ``kickcap replay --json`` prints."""

    events: list[Event]
    summary: dict
    warnings: list[str] = field(default_factory=list)
    digits: int = 4
    physics_s: float | None = None  # wall seconds of the simulation, when a clock was given

    def to_json(self) -> dict:
        return {
            "events": [e.to_json(self.digits) for e in self.events],
            "summary": {k: _round(v, self.digits) for k, v in self.summary.items()},
            "warnings": list(self.warnings),
        }

    def kicks(self) -> list[Event]:
        return [e for e in self.events if e.type == "kick"]


def replay(recording: Recording, config: PhysicsConfig | None = None, body: Body | None = None,
           ball: Sequence[float] | None = None, hooks: Iterable[Hook] = (),
           notes: Iterable[str] = (), clock: Callable[[], float] | None = None
           ) -> ReplayResult:
    """Simulate a whole recording.

    Args:
        recording: the poses (any frame rate; see the module note).
        config, body: default ``configs/physics.yaml`` and ``configs/body.yaml``.
        ball: (x, y) metres where the ball rests (default ``ball.rest``).
        hooks: extra hooks (a video writer, say), after the recorder.
        notes: warnings already found (reading the file), put first.
        clock: seconds, e.g. ``time.perf_counter``: the result's ``physics_s`` is then
            the wall time from building the world to its last frame (nothing else
            reads a clock; the simulation is the same with or without one).
    """
    config = config or PhysicsConfig.default()
    frame_dt = config.time.frame_dt
    poses, resampled = resample(recording, frame_dt)
    recorder = TrajectoryRecorder()
    started = clock() if clock else None
    world = World(config, body, hooks=[recorder, *hooks], ball_rest=ball,
                  start_t=poses[0].t - frame_dt)
    events: list[Event] = []
    try:
        world.avatar.preplan(np.array([p.positions for p in poses]))
        for p in poses:
            events.extend(world.step_frame(p))
        final = world.ball.position.tolist()
        resets = world.resets
        glitches = list(world.avatar.glitches)
    finally:
        world.close()
    physics_s = clock() - started if clock else None
    events.sort(key=lambda e: e.t)  # stable: same-time events keep their order
    warns = list(notes)
    if resampled:
        warns.append(f"resampled from {recording.fps:g} fps (or irregular frame times) to "
                     f"{config.time.frame_fps:g} fps")
    warns.extend(_unknown_warnings(poses))
    warns.extend(_glitch_warnings(glitches, poses, config))
    shots = recorder.shots
    summary = {
        "frames": len(poses),
        "duration": len(poses) * frame_dt,
        "kicks": sum(e.type == "kick" for e in events),
        "goals": sum(e.type == "goal" for e in events),
        "outs": sum(e.type == "out" for e in events),
        "goal": any(e.type == "goal" for e in events),
        "max_ball_speed": recorder.max_speed,
        "landing": shots[0].landing if shots else None,
        "rest": shots[0].rest if shots else None,
        "final_ball": final,
        "resets": resets,
        "shots": [s.to_json(4) for s in shots],
    }
    return ReplayResult(events, summary, warns, physics_s=physics_s)


def replay_file(path: str | Path, **kwargs) -> ReplayResult:
    """Load a recording (a truncated last line becomes a warning) and :func:`replay` it;
    with no ``body``, the one its header names (``kickcap track`` writes it), else
    ``configs/body.yaml``."""
    with _warnings.catch_warnings(record=True) as caught:
        _warnings.simplefilter("always")
        recording = Recording.load(path)
    notes = [str(w.message) for w in caught]
    if kwargs.get("body") is None and recording.header.get("body") is not None:
        kwargs["body"] = Body.from_dict(recording.header["body"],
                                        source=f"{path}: header field 'body'")
    return replay(recording, notes=notes, **kwargs)


def _unknown_warnings(poses: Sequence[Pose], limit: int = 12) -> list[str]:
    runs = unknown_runs(poses)
    out = []
    for name, a, b in runs[:limit]:
        frames = f"frame {a}" if a == b else f"frames {a}-{b}"
        out.append(f"{name} unknown in {frames} (t {poses[a].t:.3f}-{poses[b].t:.3f} s): "
                   "the bones it defines did not collide")
    if len(runs) > limit:
        out.append(f"... and {len(runs) - limit} more runs of unknown landmarks")
    return out


def _glitch_warnings(glitches, poses, config) -> list[str]:
    by_bone: dict[str, list[int]] = {}
    for frame, bone in glitches:
        by_bone.setdefault(bone, []).append(frame)
    return [
        f"{bone}: in {len(fr)} frame(s) from t {poses[min(fr[0], len(poses) - 1)].t:.3f} s it "
        f"would have moved faster than {config.avatar.max_bone_speed:g} m/s (a tracking "
        "glitch?): its collisions were off there"
        for bone, fr in by_bone.items()
    ]
