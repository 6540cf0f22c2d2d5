"""Named points in the physics loop, in a documented order (STYLE item 5).

:meth:`physics.world.World.step_frame` calls, for each hook in the world's list, in
list order::

    before_step(world, pose)                       # once, the frame's pose is taken
    substeps x:                                    # 16 at 240 Hz and 15 fps
        before_substep(world, k)                   # bone and air velocities are set
        -- one physics step (split into finer pybullet steps when a bone may meet the
           ball, Avatar.splits; not run when nothing can move, physics.world);
           world.t advances; world.ball and world.contacts (every split's) are read --
        after_substep(world, k)
    after_step(world, events)                      # once, with the frame's events

and ``on_event(world, event)`` whenever any hook emits an event (``world.emit``).
Kick, goal and out detection, the reset rules and trajectory recording are hooks;
the renderer only reads :meth:`World.state`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from mocap.model import Pose
    from physics.events import Event
    from physics.world import World


class Hook:
    """Base class: every method is a no-op; override the ones you need."""

    def before_step(self, world: World, pose: Pose) -> None:
        pass

    def before_substep(self, world: World, k: int) -> None:
        pass

    def after_substep(self, world: World, k: int) -> None:
        pass

    def after_step(self, world: World, events: list[Event]) -> None:
        pass

    def on_event(self, world: World, event: Event) -> None:
        pass
