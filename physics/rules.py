"""When the ball goes back to its resting point (a hook; ``reset`` in the config).

- after a goal, ``reset.after_goal_s`` later;
- after it goes out of play, ``reset.after_out_s`` later;
- when it has been at rest more than ``reset.reach`` from its resting point for
  ``reset.after_rest_s`` (the person cannot fetch it from the studio; 0 disables);
- on demand: :meth:`physics.world.World.reset_ball`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from physics.hooks import Hook

if TYPE_CHECKING:
    from physics.events import Event
    from physics.world import World


class ResetRules(Hook):
    def __init__(self) -> None:
        self.due: float | None = None
        self._still_since: float | None = None
        self._away_key = None
        self._away_is = False

    def on_event(self, world: World, event: Event) -> None:
        cfg = world.config.reset
        if event.type == "goal":
            self.due = event.t + cfg.after_goal_s
        elif event.type == "out":
            self.due = event.t + cfg.after_out_s

    def after_substep(self, world: World, k: int) -> None:
        cfg = world.config.reset
        if self.due is not None and world.t >= self.due - 1e-9:
            self.due = None
            self._still_since = None
            world.reset_ball()
            return
        if cfg.after_rest_s <= 0 or self.due is not None:
            return
        b = world.ball
        if b.speed < world.config.events.rest_speed and self._away(world, b):
            if self._still_since is None:
                self._still_since = world.t
            elif world.t - self._still_since >= cfg.after_rest_s - 1e-9:
                self._still_since = None
                world.reset_ball()
        else:
            self._still_since = None

    def _away(self, world: World, ball) -> bool:
        """The ball is more than ``reset.reach`` from its resting point (kept while the
        ball is the same state: a skipped step, :mod:`physics.world`)."""
        last = self._away_key
        if last is None or last[0] is not ball or last[1] is not world.ball_rest:
            self._away_key = (ball, world.ball_rest)
            # (np.hypot of the two differences as floats: the numbers of
            # np.hypot(*(ball.position[:2] - world.ball_rest)), without the arrays)
            x, y, _ = ball.position.tolist()
            rx, ry = world.ball_rest.tolist()
            self._away_is = bool(np.hypot(x - rx, y - ry) > world.config.reset.reach)
        return self._away_is
