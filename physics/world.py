"""The PyBullet world: pitch, goal, ball and avatar, stepped one pose frame at a time.

Use (the 15 fps loop, ``kickcap replay``)::

    world = World(PhysicsConfig.load(), Body.load(...))   # DIRECT, deterministic
    world.reset_ball((x, y))                               # optional: where it rests
    for pose in poses:                                     # one Pose per 15 fps frame
        events = world.step_frame(pose)                    # 16 fixed 240 Hz steps
        frame = renderer.render(world.state())
    world.close()

``step_frame`` moves the avatar from the previous frame's pose to this one over the
frame's physics steps (the first frame holds its pose), so the avatar reaches ``pose``
at the frame's end and ``world.t`` is then the time that pose belongs to when the world
was started at ``start_t = t_first_pose - frame_dt``. The hook order is in
:mod:`physics.hooks`. A physics step in which a bone may meet the ball is run as several
shorter pybullet steps (``solver.contact_travel``, :meth:`Avatar.splits
<physics.avatar.Avatar.splits>`), so a fast foot's contact is solved at its first touch;
the hooks still see one step. Nothing reads the wall clock or a global random
generator: the same poses give the same trajectory, bit for bit, on the same machine.

With ``solver.dormant_bones`` a bone that cannot reach the ball in a frame is not
driven (:mod:`physics.avatar`), and a physics step in which no bone is driven while
the ball is at rest on the ground (slower than ``solver.skip_rest_speed``, touching
the pitch in the last step pybullet ran) is *skipped*: pybullet is not stepped, yet
the clock, the hooks and the events advance as usual; ``world.ball`` is unchanged and
``world.contacts`` are the ball's contacts with the pitch, the goal and the net as
last read. Nothing but a bone or :meth:`World.place_ball` can set a resting ball
moving; a hook that moves the ball must use :meth:`World.place_ball`.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from mocap.errors import InputError
from mocap.model import JOINTS, Body, Pose
from physics.avatar import Avatar
from physics.ball import BallState, air_dv, create_ball, read_ball
from physics.bones import GROUP_AVATAR, GROUP_BALL, GROUP_STATIC, BoneStates
from physics.bullet import pb
from physics.config import PhysicsConfig
from physics.events import Event, KickDetector, OutcomeDetector
from physics.hooks import Hook
from physics.pitch import GoalGeometry, build_static
from physics.rules import ResetRules


class Contact:
    """A contact of the ball with another body after a physics step (not to be changed).

    Attributes:
        body: the other body's pybullet id. normal_force: newtons (0 for a contact
        the solver did not need). position: (3,) metres, on the other body.
        normal: (3,) unit, from the other body towards the ball. at: when, as the
        fraction of the physics step (1: its end; less in a step split near the ball,
        :meth:`physics.avatar.Avatar.splits`).

    (A plain slotted class: the loop makes one or two every step, and most are only
    asked for ``body`` and ``normal_force``; ``position`` and ``normal`` are made into
    arrays when read.)
    """

    __slots__ = ("_normal", "_position", "at", "body", "normal_force")

    def __init__(self, body: int, normal_force: float, position: Sequence[float],
                 normal: Sequence[float], at: float = 1.0) -> None:
        self.body, self.normal_force, self.at = body, normal_force, at
        self._position, self._normal = position, normal

    @property
    def position(self) -> np.ndarray:
        return np.array(self._position, dtype=np.float64)

    @property
    def normal(self) -> np.ndarray:
        return np.array(self._normal, dtype=np.float64)

    def __repr__(self) -> str:
        return (f"Contact(body={self.body}, normal_force={self.normal_force}, "
                f"position={list(self._position)}, normal={list(self._normal)}, at={self.at})")


@dataclass(frozen=True)
class WorldState:
    """Everything a renderer needs about one instant (metres, seconds, world frame).

    Attributes:
        t: seconds. ball: the ball. ball_radius: metres. bones: the avatar's capsules.
        goal: the goal's geometry. touchline_x, halfway_y: pitch lines, metres.
        ball_in_play: False between a goal or out and the reset. resets: resets so far.
    """

    t: float
    ball: BallState
    ball_radius: float
    bones: BoneStates
    goal: GoalGeometry
    touchline_x: float
    halfway_y: float
    ball_in_play: bool
    resets: int


def _overrides(hook, name: str) -> bool:
    """The hook does something in ``name`` (it is not :class:`Hook`'s no-op)."""
    return getattr(type(hook), name, None) is not getattr(Hook, name)


class World:
    """One deterministic physics world (its own pybullet DIRECT client).

    Args:
        config: the physics configuration (default ``configs/physics.yaml``).
        body: the person's dimensions, for bone lengths (default ``configs/body.yaml``).
        hooks: extra hooks, called after the built-in ones (kick, outcome, reset rules).
        ball_rest: (x, y) metres where the ball rests and is reset to (default
            ``ball.rest``).
        start_t: the world clock before the first step, seconds.
    """

    def __init__(self, config: PhysicsConfig | None = None, body: Body | None = None,
                 hooks: Iterable[Hook] = (), ball_rest: Sequence[float] | None = None,
                 start_t: float = 0.0) -> None:
        self.config = cfg = config or PhysicsConfig.default()
        self.body = body or Body.default()
        self.goal = GoalGeometry.from_config(cfg.goal)
        rest = cfg.ball.rest if ball_rest is None else ball_rest
        self.ball_rest = np.asarray(rest, dtype=np.float64)
        if self.ball_rest.shape != (2,) or not np.all(np.isfinite(self.ball_rest)):
            raise InputError(f"ball_rest: expected finite (x, y) metres, got {ball_rest!r}")
        self.client = c = pb.connect(pb.DIRECT)
        pb.setPhysicsEngineParameter(
            fixedTimeStep=cfg.time.dt, numSubSteps=0, numSolverIterations=cfg.solver.iterations,
            deterministicOverlappingPairs=1,
            # (Bullet keeps this one per process: every World sets the same value.)
            contactBreakingThreshold=cfg.solver.contact_breaking_threshold,
            useSplitImpulse=int(cfg.solver.split_impulse),
            # Split impulse for every penetration, shallow ones too: no position error is
            # ever corrected through the velocity (which would add energy to a bounce).
            splitImpulsePenetrationThreshold=10.0,
            physicsClientId=c,
        )
        pb.setGravity(*cfg.gravity, physicsClientId=c)
        self.parts = build_static(c, cfg, GROUP_STATIC, GROUP_BALL)
        r = cfg.ball.radius
        self.ball_id = create_ball(c, cfg.ball, (*self.ball_rest, r), GROUP_BALL,
                                   GROUP_STATIC | GROUP_AVATAR)
        self.avatar = Avatar(c, cfg, self.body, self.ball_id)
        self.hooks: list[Hook] = [KickDetector(), OutcomeDetector(), ResetRules(), *hooks]
        self.start_t = float(start_t)
        self.steps = 0
        self.split_steps = 0  # physics steps split near the ball (Avatar.splits)
        self.skipped_steps = 0  # physics steps not run: nothing could move (module note)
        self._frame_step0: int | None = None  # self.steps when this frame began, in a frame
        self._resting = False  # the ball at rest on the ground (a step may be skipped)
        self.t = self.start_t
        self.ball_in_play = True
        self.resets = 0
        self.ball: BallState = read_ball(c, self.ball_id)
        self.ball_before: BallState = self.ball
        self.contacts: list[Contact] = []
        self._events: list[Event] = []
        self._ground = self.parts["ground"][0]
        self._airborne_z = cfg.ball.radius + cfg.events.airborne_height  # ball centre, m
        self._ball_cfg, self._dt = cfg.ball, cfg.time.dt  # (frozen: read every step)

    # --- the loop -----------------------------------------------------------------

    def step_frame(self, pose: Pose | None) -> list[Event]:
        """Advance one pose frame (``time.substeps`` physics steps).

        Args:
            pose: the pose the avatar reaches at the end of the frame; None (tracking
                lost) is a pose with every landmark unknown.

        Returns:
            the events emitted during the frame, in time order.
        """
        positions = np.full((len(JOINTS), 3), np.nan) if pose is None else pose.positions
        self._events = events = []
        self.avatar.begin_frame(positions, self.ball.position, self.ball.speed)
        for h in self.hooks:
            h.before_step(self, pose)
        # Only the hooks that override a per-step method are called for it (the calls
        # run 16 times a frame); the order among them is the hooks' order.
        before = [h.before_substep for h in self.hooks if _overrides(h, "before_substep")]
        after = [h.after_substep for h in self.hooks if _overrides(h, "after_substep")]
        cl, dt, ball_id = self.client, self.config.time.dt, self.ball_id
        step, contact_points = pb.stepSimulation, pb.getContactPoints
        av, n = self.avatar, self.config.time.substeps
        self._frame_step0 = self.steps
        for k in range(n):
            quiet = self._resting and not av.any_driven  # nothing can move: not stepped
            if not quiet:
                split = av.splits(k, self.ball.position, self.ball.speed) if av.any_near else 1
                if av.any_driven:  # (else every commanded velocity is zero already)
                    av.drive(k, split)
                if not self._resting:
                    self._apply_air()
            if before:
                for f in before:
                    f(self, k)
                if quiet and not (self._resting and not av.any_driven):  # a hook woke it
                    quiet = False
                    split = av.splits(k, self.ball.position, self.ball.speed)
                    av.drive(k, split)
            self.ball_before = self.ball
            if quiet:
                self.skipped_steps += 1
            elif split == 1:
                step(cl)
                self.contacts = [Contact(p[2], p[9], p[6], p[7])
                                 for p in contact_points(ball_id, physicsClientId=cl)]
                self.ball = read_ball(cl, ball_id)
                self._resting = self._at_rest()
            else:  # a bone may meet the ball: finer pybullet steps (Avatar.splits)
                pb.setPhysicsEngineParameter(fixedTimeStep=dt / split, physicsClientId=cl)
                self.contacts = []
                for j in range(split):
                    if j:
                        av.drive(k, split)
                    step(cl)
                    self.contacts += [
                        Contact(p[2], p[9], p[6], p[7], (j + 1) / split)
                        for p in contact_points(ball_id, physicsClientId=cl)]
                pb.setPhysicsEngineParameter(fixedTimeStep=dt, physicsClientId=cl)
                self.split_steps += 1
                self.ball = read_ball(cl, ball_id)
                self._resting = self._at_rest()
            if k == n - 1:
                av.end_frame()
                self._frame_step0 = None
            self.steps += 1
            self.t = self.start_t + self.steps * dt
            for f in after:
                f(self, k)
        for h in self.hooks:
            h.after_step(self, events)
        return events

    def _at_rest(self) -> bool:
        """After a pybullet step: the ball may sleep through the next steps (dormant
        bones only): slow, on the ground, touching no bone. The contacts kept for the
        skipped steps are then the ball's with the static parts."""
        if not self.avatar.dormant or self.ball.speed >= self.config.solver.skip_rest_speed:
            return False
        ground, bones = self._ground, self.avatar.bone_of
        on_ground = False
        for c in self.contacts:
            if c.body in bones:
                return False
            on_ground = on_ground or c.body == ground
        return on_ground

    def emit(self, event: Event) -> None:
        """Record an event of this frame and tell every hook (``on_event``)."""
        self._events.append(event)
        for h in self.hooks:
            h.on_event(self, event)

    def _apply_air(self) -> None:
        b = self.ball
        if b.speed < 1e-6:
            return
        airborne = float(b.position[2]) > self._airborne_z
        v, spin = b.velocity.tolist(), b.spin.tolist()
        dv = air_dv(v, spin, self._ball_cfg, self._dt, lift=airborne)
        pb.resetBaseVelocity(self.ball_id, [v[0] + dv[0], v[1] + dv[1], v[2] + dv[2]],
                             spin, physicsClientId=self.client)

    # --- the ball -----------------------------------------------------------------

    def reset_ball(self, xy: Sequence[float] | None = None) -> None:
        """Put the ball at rest on the ground at ``xy`` (metres; default its resting
        point, which ``xy`` also becomes) and back in play."""
        if xy is not None:
            xy = np.asarray(xy, dtype=np.float64)
            if xy.shape != (2,) or not np.all(np.isfinite(xy)):
                raise InputError(f"reset_ball: expected finite (x, y) metres, got {xy!r}")
            self.ball_rest = xy
        self.place_ball((*self.ball_rest, self.config.ball.radius))
        self.resets += 1

    def place_ball(self, position: Sequence[float], velocity: Sequence[float] = (0, 0, 0),
                   spin: Sequence[float] = (0, 0, 0)) -> None:
        """Teleport the ball (tests, a serve): position (3,) metres, velocity (3,) m/s,
        spin (3,) rad/s, world frame. Bones it lands on lose their collisions until
        they are clear of it; the ball is in play."""
        cl = self.client
        pos = [float(v) for v in position]
        pb.resetBasePositionAndOrientation(self.ball_id, pos, [0, 0, 0, 1], physicsClientId=cl)
        pb.resetBaseVelocity(self.ball_id, [float(v) for v in velocity],
                             [float(v) for v in spin], physicsClientId=cl)
        done = None if self._frame_step0 is None else self.steps - self._frame_step0
        self.avatar.release(np.array(pos), done)
        self.ball = self.ball_before = read_ball(cl, self.ball_id)
        self._resting = False  # the next step is run: it finds the ball's contacts
        self.ball_in_play = True

    def ball_on_ground(self) -> bool:
        """The ball touched the pitch in the last physics step."""
        ground = self._ground
        for c in self.contacts:  # (a loop, not any() over a generator: it runs every step)
            if c.body == ground:
                return True
        return False

    # --- reading ------------------------------------------------------------------

    def state(self) -> WorldState:
        """A snapshot for rendering (see :class:`WorldState`)."""
        return WorldState(
            t=self.t, ball=self.ball, ball_radius=self.config.ball.radius,
            bones=self.avatar.states(), goal=self.goal,
            touchline_x=self.config.pitch.touchline_x, halfway_y=self.config.pitch.halfway_y,
            ball_in_play=self.ball_in_play, resets=self.resets,
        )

    def close(self) -> None:
        if self.client is not None:
            pb.disconnect(physicsClientId=self.client)
            self.client = None

    def __enter__(self) -> World:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # interpreter shutdown: pybullet may be gone already
            pass
