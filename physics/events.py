"""What happens to the ball: kicks, goals, the ball going out of play (hooks).

A *kick* is a contact between a bone and the ball that changes the ball's velocity by
at least ``events.kick_min_dv`` while the bone itself moves at least
``events.kick_min_foot_speed`` at the contact point (a ball bouncing off a still leg
is not a kick). The contact opens on the first physics step with a bone-ball normal
force and closes on the first step without one (or after ``events.kick_max_contact_s``);
the event's ``t`` is the step the contact opened, its ``ball_velocity`` the ball's
velocity when it closed, so a kick can be reported one frame after the frame it began in.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from physics import pitch
from physics.hooks import Hook

if TYPE_CHECKING:
    from physics.world import World

EVENT_TYPES = ("kick", "goal", "out")


def _round(value, digits: int):
    if isinstance(value, float | np.floating):
        v = round(float(value), digits)
        return 0.0 if v == 0 else v  # no "-0.0" in the output
    if isinstance(value, list | tuple | np.ndarray):
        return [_round(v, digits) for v in value]
    return value


@dataclass(frozen=True)
class Event:
    """Something that happened to the ball.

    Attributes:
        type: ``"kick"``, ``"goal"`` or ``"out"``.
        t: seconds, the world's clock (the end of the physics step it happened in).
        data: for a kick ``bone`` (name), ``foot_speed`` (m/s, the bone's speed at the
            contact point), ``ball_velocity`` ((3,) m/s just after the contact),
            ``contact`` ((3,) metres, world frame, on the bone's surface), ``foot_point``
            (where on the foot: ``"toe"``, ``"instep"``, ``"side"``, ``"sole"`` or
            ``"heel"``; for another bone its name) and ``bone_point`` ((3,) metres, the
            contact in the bone's frame: along it from its proximal joint - for a foot
            the distance from the ankle towards the toe -, across it towards the body's
            right - for a foot along its knee's hinge, so the inside of a right foot is
            negative -, and towards its front - a foot's instep;
            :meth:`physics.avatar.Avatar.bone_point`); for a goal ``position`` ((3,)
            metres, the ball's centre as it was wholly over the line) and ``speed``
            (m/s); for an out ``line`` (``touchline``, ``goal_line``, ``halfway_line``)
            and ``position``.
    """

    type: str
    t: float
    data: dict = field(default_factory=dict)

    def to_json(self, digits: int = 4) -> dict:
        """A JSON-ready dict with floats rounded to ``digits`` (stable printing)."""
        out = {"type": self.type, "t": _round(self.t, digits)}
        out.update({k: _round(v, digits) for k, v in self.data.items()})
        return out


@dataclass
class _OpenKick:
    t: float
    bone: int
    force: float
    foot_speed: float
    contact: np.ndarray
    v_before: np.ndarray
    point: tuple[str, list[float]]  # Avatar.bone_point of the contact


class KickDetector(Hook):
    """Finds kicks in the bone-ball contacts after every physics step."""

    def __init__(self) -> None:
        self._open: _OpenKick | None = None

    def after_substep(self, world: World, k: int) -> None:
        av = world.avatar
        bones = av.bone_of
        contacts = world.contacts
        if self._open is None:  # (most steps: no bone touches the ball, nothing to do)
            for c in contacts:
                if c.normal_force > 0.0 and c.body in bones:
                    break
            else:
                return
        touching = [c for c in contacts if c.body in bones and c.normal_force > 0.0]
        cfg = world.config.events
        n = world.config.time.substeps
        if touching:
            best = max(touching, key=lambda c: c.normal_force)
            i = av.bone_of[best.body]
            if self._open is None:
                speed = float(np.linalg.norm(av.point_velocity(i, best.position)))
                self._open = _OpenKick(world.t, i, best.normal_force, speed, best.position,
                                       world.ball_before.velocity,
                                       av.bone_point(i, best.position, (k + best.at) / n))
            elif best.normal_force > self._open.force:
                o = self._open
                o.bone, o.force, o.contact = i, best.normal_force, best.position
                o.point = av.bone_point(i, best.position, (k + best.at) / n)
                speed = float(np.linalg.norm(av.point_velocity(i, best.position)))
                o.foot_speed = max(o.foot_speed, speed)
            if world.t - self._open.t < cfg.kick_max_contact_s:
                return
        if self._open is not None:
            o, self._open = self._open, None
            v = world.ball.velocity
            dv = float(np.linalg.norm(v - o.v_before))
            if dv >= cfg.kick_min_dv and o.foot_speed >= cfg.kick_min_foot_speed:
                world.emit(Event("kick", o.t, {
                    "bone": av.names[o.bone],
                    "foot_speed": o.foot_speed,
                    "ball_velocity": v.tolist(),
                    "contact": np.asarray(o.contact).tolist(),
                    "foot_point": o.point[0],
                    "bone_point": o.point[1],
                }))


class OutcomeDetector(Hook):
    """Goal or out of play, once per ball in play (the ball is dead until it is reset)."""

    def __init__(self) -> None:
        self._checked = None  # the ball state last found in play (a skipped step keeps it)
        self._inside = None  # (x, y_low, y_high): a ball within is neither in goal nor out

    def after_substep(self, world: World, k: int) -> None:
        if not world.ball_in_play:
            return
        b = world.ball
        if b is self._checked:
            return
        if self._inside is None:
            self._inside = _in_play_box(world)
        x, y, _ = b.position.tolist()
        xmax, ylow, yhigh = self._inside
        if abs(x) <= xmax and ylow <= y <= yhigh:  # what the two tests below would find
            self._checked = b
            return
        if pitch.ball_in_goal(b.position, world.goal, world.config.ball.radius):
            world.ball_in_play = False
            world.emit(Event("goal", world.t, {"position": b.position.tolist(), "speed": b.speed}))
            return
        line = pitch.out_of_play(b.position, world.config)
        if line is not None:
            world.ball_in_play = False
            world.emit(Event("out", world.t, {"line": line, "position": b.position.tolist()}))
            return
        self._checked = b


def _in_play_box(world: World) -> tuple[float, float, float]:
    """(|x| at most, y at least, y at most) metres: a ball centre within is not over any
    line, by the same sums as :func:`physics.pitch.ball_in_goal` (which needs ``y``
    beyond the goal line) and :func:`physics.pitch.out_of_play`."""
    cfg, goal = world.config, world.goal
    r = cfg.ball.radius
    goal_front = goal.line_y + goal.post_radius + r
    out_front = cfg.goal.line_y + cfg.goal.post_radius + r
    return cfg.pitch.touchline_x + r, cfg.pitch.halfway_y - r, min(goal_front, out_front)
