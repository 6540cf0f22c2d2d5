"""A motion program: clips in a row with smooth transitions, repeated for ever.

A program is written ``"kick,walk,punch"`` or ``["kick", "walk:6"]``: clip names, each
with an optional ``:SECONDS`` of play. A looping clip (walk, run, ...) plays whole
cycles for at least ``motion.loop_seconds`` (or the seconds given); a one-shot clip
(kick, punch) plays once, then holds its last key for any seconds given beyond that.
Between two items the pose moves from the end of one to the start of the next with a
smoothstep slerp, lasting ``motion.blend`` or longer when it must turn or move the
actor far (``turn_rate``, ``move_rate``). The take opens with the initial pose held for
``motion.initial_hold`` seconds, unless it is switched off. The whole is a pure function
of time, so any frame of a session of any length can be drawn in any order.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.studio import soccer
from app.studio.motion import (
    Clip,
    MotionError,
    MotionPose,
    blend,
    deepmimic_names,
    load_deepmimic,
    motions_dir,
)
from app.studio.scene import MotionTiming
from app.studio.scripted import initial_clip, sweep_clip
from app.studio.skeleton import Skeleton

SCRIPTED = ("sweep",)

DEFAULT_POWER = {"drive": 0.8, "pass": 0.5}
"""A soccer kick's power when the program does not give one (``drive@0.6``)."""


def clip_names() -> list[str]:
    """Every clip a program may name."""
    return sorted(set(deepmimic_names()) | set(SCRIPTED) | set(soccer.names()))


def load_clip(name: str, skeleton: Skeleton, timing: MotionTiming) -> Clip:
    base, at, power_text = name.partition("@")
    kick = soccer.parse_name(base)
    if kick is not None:
        kind, foot = kick
        power = DEFAULT_POWER[kind]
        if at:
            try:
                power = float(power_text)
            except ValueError:
                power = -1.0
            if not 0.0 <= power <= 1.0:
                raise MotionError(f"program item {name!r}: expected {base}@POWER with POWER "
                                  "from 0 (gentle) to 1 (full)")
        ball = soccer.BALL if foot == "r" else (-soccer.BALL[0], soccer.BALL[1])
        return soccer.kick_clip(skeleton, kind, foot, power, ball=ball, name=name)
    if at:
        raise MotionError(f"program item {name!r}: only the soccer kicks "
                          f"({', '.join(soccer.names())}) take @POWER")
    if name == "sweep":
        return sweep_clip(skeleton)
    path = motions_dir() / f"humanoid3d_{name}.txt"
    if not path.exists():
        raise MotionError(f"program: unknown motion {name!r}; known motions: {clip_names()}")
    return load_deepmimic(path, skeleton, timing.max_radius, name=name)


def parse_program(program: list[str] | str) -> list[tuple[str, float | None]]:
    """``"kick,walk:6"`` -> ``[("kick", None), ("walk", 6.0)]``; errors name the item."""
    items = program.split(",") if isinstance(program, str) else list(program)
    out = []
    for raw in items:
        text = str(raw).strip()
        name, _, secs = text.partition(":")
        if not name:
            raise MotionError(f"program: empty item in {program!r}")
        seconds = None
        if secs:
            try:
                seconds = float(secs)
            except ValueError:
                seconds = -1.0
            if not seconds > 0:
                raise MotionError(f"program item {text!r}: expected NAME or NAME:SECONDS > 0")
        out.append((name.strip(), seconds))
    if not out:
        raise MotionError("program: expected at least one motion name")
    return out


@dataclass(frozen=True, eq=False)
class _Segment:
    """``clip`` played from local time 0 for ``length`` s, or (clip None) a transition
    from ``a`` to ``b`` over ``length`` s."""

    length: float
    clip: Clip | None = None
    a: MotionPose | None = None
    b: MotionPose | None = None


def transition_seconds(a: MotionPose, b: MotionPose, timing: MotionTiming) -> float:
    turn = abs(float(np.angle(np.exp(1j * (b.yaw - a.yaw)))))
    move = float(np.linalg.norm(b.root[:2] - a.root[:2]))
    return max(timing.blend, np.degrees(turn) / timing.turn_rate, move / timing.move_rate)


class Program:
    """The actor's motion as a function of time (seconds from the take's start).

    Attributes:
        clips: the program's clips, in order (one entry per item).
        preroll: seconds before the first clip starts (initial pose and its blend).
        period: seconds of one pass through the items, transitions included.
    """

    def __init__(
        self,
        program: list[str] | str,
        skeleton: Skeleton,
        timing: MotionTiming,
        initial_pose: bool = True,
    ) -> None:
        items = parse_program(program)
        cache: dict[str, Clip] = {}
        self.clips = []
        lengths = []
        for name, secs in items:
            if name not in cache:
                cache[name] = load_clip(name, skeleton, timing)
            clip = cache[name]
            self.clips.append(clip)
            if clip.loop:
                want = secs if secs is not None else timing.loop_seconds
                lengths.append(clip.duration * max(1, int(np.ceil(want / clip.duration - 1e-9))))
            else:
                lengths.append(max(clip.duration, secs or 0.0))
        self._pre: list[_Segment] = []
        if initial_pose:
            start = initial_clip(skeleton).first
            first = self.clips[0].first
            self._pre = [
                _Segment(timing.initial_hold, a=start, b=start),
                _Segment(transition_seconds(start, first, timing), a=start, b=first),
            ]
        self._cycle: list[_Segment] = []
        n = len(self.clips)
        for i, (clip, length) in enumerate(zip(self.clips, lengths, strict=True)):
            self._cycle.append(_Segment(length, clip=clip))
            nxt = self.clips[(i + 1) % n]
            if not (nxt is clip and clip.loop):
                end = clip.sample(length)
                self._cycle.append(
                    _Segment(transition_seconds(end, nxt.first, timing), a=end, b=nxt.first)
                )
        self.preroll = float(sum(s.length for s in self._pre))
        self._starts = np.cumsum([0.0] + [s.length for s in self._cycle])
        self.period = float(self._starts[-1])
        self._pre_starts = np.cumsum([0.0] + [s.length for s in self._pre])

    def sample(self, t: float) -> MotionPose:
        """The pose at ``t`` seconds (t >= 0) from the take's start."""
        t = max(float(t), 0.0)
        if t < self.preroll:
            k = int(np.searchsorted(self._pre_starts, t, side="right") - 1)
            return self._play(self._pre[k], t - self._pre_starts[k])
        u = (t - self.preroll) % self.period
        k = int(np.searchsorted(self._starts, u, side="right") - 1)
        k = min(k, len(self._cycle) - 1)
        return self._play(self._cycle[k], u - self._starts[k])

    def strikes(self, until: float) -> list[tuple[float, soccer.SoccerClip]]:
        """Every soccer kick's strike before ``until`` seconds: (take time of the strike,
        its clip, which says where the ball lies), in time order."""
        out = []
        n = 0
        while self.preroll + n * self.period < until:
            for start, seg in zip(self._starts[:-1], self._cycle, strict=True):
                if isinstance(seg.clip, soccer.SoccerClip):
                    t = self.preroll + n * self.period + float(start) + seg.clip.strike
                    if t < until:
                        out.append((t, seg.clip))
            n += 1
        return out

    @staticmethod
    def _play(seg: _Segment, local: float) -> MotionPose:
        if seg.clip is not None:
            return seg.clip.sample(min(local, seg.length))
        x = min(max(local / seg.length, 0.0), 1.0) if seg.length > 0 else 1.0
        return blend(seg.a, seg.b, x * x * (3.0 - 2.0 * x))
