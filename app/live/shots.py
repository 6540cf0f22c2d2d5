"""Shots at goal in the studio: the ball laid where each kick's foot will pass, and the
score kept.

The studio's program knows when each soccer kick strikes and where its ball must lie
(:meth:`app.studio.program.Program.strikes`), as a coach setting the ball down for a
player knows; :class:`ShotStager` puts the ball there (at rest) ``lead`` seconds
before each strike, once the last shot has left it. The avatar that kicks it moves by
the engine's poses only. :func:`shots` pairs the world's kick and goal events into
shots for the summary and the HUD.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from physics.hooks import Hook

LEAD_S = 1.2
"""The ball is laid this long before the strike (the run-up starts about a second
before it)."""


@dataclass(frozen=True)
class Strike:
    """When (seconds of the session's clock) a kick strikes and where its ball lies."""

    t: float
    ball: tuple[float, float]
    name: str


class ShotStager(Hook):
    """A physics hook laying the ball for each strike in ``strikes`` (time order).

    The session's clock is the pose's ``t`` (a dropped frame does not shift it), so
    the ball is laid on time whatever the loop drops.
    """

    def __init__(self, strikes: list[Strike], lead: float = LEAD_S) -> None:
        self.strikes = sorted(strikes, key=lambda s: s.t)
        self.lead = float(lead)
        self._next = 0
        self.laid: list[tuple[float, Strike]] = []

    def before_step(self, world, pose) -> None:
        t = float(pose.t) if pose is not None else float(world.t)
        while self._next < len(self.strikes) and t >= self.strikes[self._next].t - self.lead:
            s = self.strikes[self._next]
            self._next += 1
            world.reset_ball(s.ball)
            self.laid.append((t, s))


def shots(events: list[dict]) -> list[dict]:
    """Each kick event as a shot: time, bone, foot and ball speed, their ratio, where
    on the foot it struck, and whether a goal followed before the next kick."""
    out: list[dict] = []
    for e in events:
        if e["type"] == "kick":
            ball = float(np.linalg.norm(e["ball_velocity"]))
            foot = float(e["foot_speed"])
            out.append({
                "t": e["t"], "bone": e["bone"], "ball_speed": round(ball, 2),
                "foot_speed": round(foot, 2),
                "ratio": round(ball / foot, 3) if foot > 0 else None,
                **({"foot_point": e["foot_point"]} if "foot_point" in e else {}),
                "goal": False,
            })
        elif e["type"] == "goal" and out:
            out[-1]["goal"] = True
    return out
