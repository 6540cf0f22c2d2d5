"""The avatar: 12 capsule bones that follow a Pose and can kick the ball.

Each bone is a heavy dynamic body (``avatar.bone_mass``) driven by velocity: every
physics step it gets the linear and angular velocity that carries it to its pose at
the end of the step (planned once per frame, with the frame's first step also taking
up any drift a contact caused), so the contact solver sees a moving body and a contact
passes on its momentum (a mass-0 body moved by teleporting would have no velocity for the solver,
and a bone teleported into the ball is a bug). Bones collide with the ball only; the
ground, the goal and each other are filtered out.

A bone is *tracked* over a frame when every landmark it needs is known at both ends
of the frame and it need not move faster than ``avatar.max_bone_speed`` (faster is a
tracking glitch). An untracked bone stops where it is, with its collisions off, and is
not moved; a bone that becomes tracked again is placed at its pose while its
collisions are off and gets them back only once it is clear of the ball.

*Dormant* bones (``solver.dormant_bones``): a bone that cannot reach the ball in a
frame - its whole planned sweep stays farther from the ball than the ball can come in
that frame, even if another bone kicks it (:func:`physics.sweep.may_reach`) - is not driven: it
sleeps in pybullet (not integrated, so gravity does not move it), its body parked far
from the pitch, and takes its pose at each frame's end only in the avatar's books
(:meth:`Avatar.end_frame`). So between a frame's steps it is where the frame began
(it cannot touch the ball there either); at every frame's end, what
:meth:`Avatar.states` and a renderer see is the same as when every bone is driven. A
bone that wakes is placed on the previous frame's end pose, its plan's start, so it
is driven from there as if it had been driven all along. Untracked bones and bones
waiting with their collisions off sleep too. With every bone dormant and the ball at
rest :class:`physics.world.World` skips the pybullet step altogether.
"""

from __future__ import annotations

import math

import numpy as np

from mocap.model import JOINTS, Body
from physics import skeleton
from physics.bones import BoneStates, create_bones, park_position
from physics.bullet import pb
from physics.config import PhysicsConfig
from physics.sweep import (
    Announced,
    BodyShape,
    FrameGeometry,
    clip_norm,
    may_reach,
    quat_from_z,
    rotation_vector,
    segment_point_distance,
    z_axis,
)


class Avatar:
    """The bones in one pybullet world; :class:`physics.world.World` drives it.

    Per frame: :meth:`begin_frame` with the new pose, then :meth:`drive` before each of
    the frame's physics steps and :meth:`end_frame` after the last.
    """

    def __init__(self, client: int, config: PhysicsConfig, body: Body, ball_id: int) -> None:
        self.client = client
        self.cfg = config
        self.ball_id = ball_id
        av = config.avatar
        self.names = skeleton.BONE_NAMES
        self.radius = np.array([av.radius[b.kind] for b in skeleton.BONES])
        self.length = skeleton.bone_lengths(body, av.ankle_from_heel)
        self.half = skeleton.capsule_half_lengths(self.length, self.radius)
        self.body = body
        self.needs = skeleton.needs_mask()
        self.substeps = config.time.substeps
        self.dt = config.time.dt
        self.gravity_dt = np.asarray(config.gravity) * self.dt
        self.max_omega = av.max_correction_speed / np.maximum(self.half + self.radius, 0.05)
        self.dormant = config.solver.dormant_bones
        B = len(self.names)
        self.ids = create_bones(client, av, self.radius, self.half, ball_id, self.dormant)
        self.bone_of = {bid: i for i, bid in enumerate(self.ids)}
        self._park_at = [park_position(i) for i in range(B)]  # far from the pitch
        self._parked = np.zeros(B, dtype=bool)  # parked there, its pose held (end_frame)
        self._held_centre = np.zeros((B, 3))  # (B, 3) metres, a parked bone's pose
        self._held_quat = np.tile([0.0, 0.0, 0.0, 1.0], (B, 1))  # (B, 4) xyzw
        self.tracked = np.zeros(B, dtype=bool)
        self.colliding = np.zeros(B, dtype=bool)
        self.posed = np.zeros(B, dtype=bool)
        self.velocity = np.zeros((B, 3))  # commanded this step, m/s
        self.omega = np.zeros((B, 3))  # commanded this step, rad/s
        self.glitches: list[tuple[int, str]] = []  # (frame number, bone) too fast to follow
        self.frames = 0
        self._prev: np.ndarray | None = None
        self._shape = BodyShape(body, config.avatar.ankle_from_heel, self.radius, self.half,
                                self.length, self.needs, self.substeps, self.dt,
                                config.avatar.max_bone_speed * self.dt)
        self._frame_dt = self.substeps * self.dt
        # metres the ball can fall in a frame (see begin_frame)
        self._fall = 0.5 * abs(self.gravity_dt[2]) / self.dt * self._frame_dt**2
        self._ball_key = b""  # the ball position (bytes) the last frame began with
        self._gap_memo = None  # (chunk, ball key, first frame, (F', B) gaps), see _start_gaps
        self._announced = Announced(self._shape, len(JOINTS))  # (preplan)
        self._v = self._w = None
        self._cmd: list = []
        self._geom: FrameGeometry | None = None
        self._ends: tuple[np.ndarray, np.ndarray] | None = None  # this frame's two poses
        self._near = np.zeros(B, dtype=bool)  # colliding bones that may reach the ball
        self.any_near = False
        self._slack: list[float] | None = None  # per step, see _split_bound
        self._ball0 = [0.0, 0.0, 0.0]
        # Driven this frame (all of them unless solver.dormant_bones); the rest sleep.
        self.driven = np.ones(B, dtype=bool) if not self.dormant else np.zeros(B, dtype=bool)
        self.any_driven = not self.dormant
        self._asleep = ~self.driven
        self._drive_ids: list[int] = list(self.ids)
        self._plan_v = self._plan_w = None  # (n, B, 3) every bone's plan, m/s and rad/s
        self._zero = np.zeros((self.substeps, B, 3))  # (read only) no bone commanded

    # --- per frame ----------------------------------------------------------------

    def preplan(self, positions: np.ndarray) -> None:
        """Announce the poses the next :meth:`begin_frame` calls will get, in order
        (a replay knows them all): their sub-step capsules are then computed many frames
        at a time, the same numbers as frame by frame but without numpy's per-call cost
        for each frame. A pose that differs from the announced one is planned alone.

        Args:
            positions: (F, 14, 3) landmarks, metres, world frame, NaN = unknown.
        """
        self._announced.announce(positions)

    def begin_frame(self, positions: np.ndarray, ball_position: np.ndarray,
                    ball_speed: float = 0.0) -> None:
        """Take the pose for the end of this frame; plan every step's bone targets.

        Args:
            positions: (14, 3) landmarks, metres, world frame, NaN = unknown.
            ball_position: (3,) the ball's centre now, metres. ball_speed: its speed,
                m/s (with the bones' planned motion it bounds which bones may reach
                the ball this frame, see :meth:`splits`).
        """
        p1 = np.asarray(positions, dtype=np.float64).reshape(len(JOINTS), 3)
        p0 = p1 if self._prev is None else self._prev
        self._prev = p1
        self._ends = (p0, p1)
        g = self._announced.geometry(p0, p1)
        c, d, rv = g.centre[0], g.axis[0], g.turn[0]
        fast = g.fast[0]
        # (np.count_nonzero(mask): mask.any() at a fifth the cost, on these small masks)
        if np.count_nonzero(fast):
            for i in np.flatnonzero(fast):
                self.glitches.append((self.frames, self.names[i]))
        valid = g.follow[0]
        if valid.tobytes() != self.tracked.tobytes():  # (most frames: the same bones)
            for i in np.flatnonzero(valid & ~self.tracked):  # tracked again: placed, no
                if self.colliding[i]:  # collisions
                    self._set_colliding(i, False)
                pb.resetBasePositionAndOrientation(
                    self.ids[i], c[0, i].tolist(), quat_from_z(d[0, i]).tolist(),
                    physicsClientId=self.client,
                )
                self.posed[i] = True
                self._parked[i] = False
            for i in np.flatnonzero(~valid & self.colliding):
                self._set_colliding(i, False)
        self.tracked = valid
        want = valid & ~self.colliding
        if np.count_nonzero(want):
            clear = self.clear_of(ball_position, c[0], d[0])
            for i in np.flatnonzero(want & clear):
                self._set_colliding(i, True)
        self._geom = g
        # Which colliding bones could reach the ball in this frame: their whole travel,
        # the ball's (and a fall under gravity), with a margin of one contact step.
        frame_dt, fall = self._frame_dt, self._fall
        sweep = g.sweep[0]
        gap = self._start_gaps(ball_position, c[0], d[0])
        margin = self.cfg.solver.contact_travel
        # (may_reach's first test: most frames no bone passes it, and the answer is no)
        near = self.colliding & (gap < sweep + ball_speed * frame_dt + fall + margin)
        if self.dormant:
            if np.count_nonzero(near):
                near = may_reach(gap, sweep, g.travel[0] / self.dt, self.colliding,
                                 ball_speed, frame_dt, fall, margin)
            # ((B,) bool masks: the same bytes is np.array_equal)
            if (self.any_driven or np.count_nonzero(near)) and (
                    near.tobytes() != self.driven.tobytes()):
                self._set_driven(near)
        self._near = near
        self.any_near = bool(np.count_nonzero(self._near))
        self._split_bound(ball_position)
        self._plan(c, d, rv)
        self.frames += 1

    def _start_gaps(self, ball_position: np.ndarray, c0: np.ndarray, d0: np.ndarray
                    ) -> np.ndarray:
        """(B,) :meth:`_gaps` at the frame's start. A ball that begins two frames in a
        row at the same place (at rest: its steps are skipped) most likely stays there,
        so its gaps to the rest of the announced chunk's frames are computed at once
        (the same numbers, element by element)."""
        ball = np.asarray(ball_position, dtype=np.float64)
        key, last = ball.tobytes(), self._ball_key
        self._ball_key = key
        at = self._announced.at
        if at is None:
            return self._gaps(ball, c0, d0)
        ch, f = at
        memo = self._gap_memo
        if memo is not None and memo[0] is ch and memo[1] == key and memo[2] <= f:
            return memo[3][f - memo[2]]
        if key != last:
            return self._gaps(ball, c0, d0)
        geo = ch[1]
        gaps = self._gaps(ball, geo.centre[f:, 0], geo.axis[f:, 0])
        self._gap_memo = (ch, key, f, gaps)
        return gaps[0]

    def _split_bound(self, ball_position: np.ndarray) -> None:
        """For :meth:`splits`: per step, the least of (gap to the ball where it is now
        - the step's travel) over the near bones; a ball that has moved ``m`` since
        cannot be closer than that minus ``m`` (the triangle inequality), so most steps
        need no distances computed."""
        self._ball0 = np.asarray(ball_position, dtype=np.float64).tolist()
        if not self.any_near:
            self._slack = None
            return
        g, near = self._geom, np.flatnonzero(self._near)
        n = self.substeps
        gap = self._gaps(ball_position, g.centre[0][:n, near], g.axis[0][:n, near], near)
        self._slack = (gap - g.step_travel[0][:, near]).min(axis=1).tolist()

    def _set_driven(self, driven: np.ndarray) -> None:
        """Wake the bones driven this frame, put the others to sleep (dormant bones)."""
        cl = self.client
        self._unpark(driven)
        for i in np.flatnonzero(driven & self._asleep):
            pb.changeDynamics(self.ids[i], -1, activationState=pb.ACTIVATION_STATE_DISABLE_SLEEPING,
                              physicsClientId=cl)
        for i in np.flatnonzero(~driven & ~self._asleep):
            pb.resetBaseVelocity(self.ids[i], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0],
                                 physicsClientId=cl)
            pb.changeDynamics(self.ids[i], -1, activationState=pb.ACTIVATION_STATE_SLEEP,
                              physicsClientId=cl)
        self._asleep = ~driven
        self.driven = driven
        self.any_driven = bool(driven.any())
        self._drive_ids = [self.ids[i] for i in np.flatnonzero(driven)]

    def _plan(self, c: np.ndarray, d: np.ndarray, rv: np.ndarray) -> None:
        """Every step's commanded velocities for the frame, from the planned capsules
        c, d (n+1, B, 3) and each step's turn rv (n, B, 3). The bones' drift from their
        plan (only a contact can push such heavy bodies, by well under a millimetre) is
        corrected in the frame's first step. Only the driven bones are read and
        commanded (a dormant bone is placed on its pose instead, :meth:`end_frame`)."""
        cl, dt = self.client, self.dt
        g = self._geom
        self._plan_v, self._plan_w = g.velocity[0], g.omega[0]  # (n, B, 3) feed-forward
        if self.dormant and not self.any_driven:  # nothing to command
            self._v = self._w = self._zero
            self._cmd = []
            self.velocity, self.omega = self._zero[0], self._zero[0]
            return
        v, w = self._plan_v.copy(), self._plan_w.copy()
        if self.dormant:
            idx = np.flatnonzero(self.driven)
        else:
            idx = slice(None)
        if self.any_driven:
            ids = self._drive_ids
            states = [pb.getBasePositionAndOrientation(b, physicsClientId=cl) for b in ids]
            pos = np.array([s[0] for s in states])
            axis = z_axis(np.array([s[1] for s in states]))
            v[0, idx] += clip_norm((c[0, idx] - pos) / dt, self.cfg.avatar.max_correction_speed)
            w[0, idx] += clip_norm(rotation_vector(axis, d[0, idx]) / dt, self.max_omega[idx])
        hold = ~self.driven | ~self.tracked
        v[:, hold] = 0.0
        w[:, hold] = 0.0
        self._command(v, w)

    def _command(self, v: np.ndarray, w: np.ndarray) -> None:
        """Take (n, B, 3) velocities as the frame's commands (the driven bones')."""
        self._v, self._w = v, w
        # Gravity is integrated into the velocity before the solver runs; pre-subtract it
        # so the solver (and the ball) sees exactly the commanded velocity.
        if self.dormant:
            idx = np.flatnonzero(self.driven)
            self._cmd = list(zip((v[:, idx] - self.gravity_dt).tolist(), w[:, idx].tolist(),
                                 strict=True))
        else:
            self._cmd = list(zip((v - self.gravity_dt).tolist(), w.tolist(), strict=True))
        self.velocity, self.omega = v[0], w[0]

    def end_frame(self) -> None:
        """After the frame's last physics step: put every dormant tracked bone on its
        pose at the frame's end (untracked ones stay where they stopped). The pose is
        kept here, and the pybullet body parked far away (its first dormant frame only:
        a body is not moved frame after frame to where nothing touches it); it is
        placed on that pose when it is next driven (:meth:`_set_driven`). Reading the
        bones (:meth:`states`) gives the pose either way."""
        if not self.dormant:
            return
        g = self._geom
        place = self._asleep & self.tracked
        if not np.count_nonzero(place):
            return
        # (copyto with a mask: the same numbers as boolean indexing, at a fifth the cost)
        np.copyto(self._held_centre, g.centre[0, -1], where=place[:, None])
        np.copyto(self._held_quat, g.end_quat[0], where=place[:, None])
        park = np.flatnonzero(place & ~self._parked)
        if len(park):
            cl = self.client
            for i in park.tolist():
                pb.resetBasePositionAndOrientation(self.ids[i], self._park_at[i], [0, 0, 0, 1],
                                                   physicsClientId=cl)
            self._parked[park] = True

    def _unpark(self, bones: np.ndarray) -> None:
        """Place the parked bones among ``bones`` ((B,) bool) on their held pose."""
        cl = self.client
        for i in np.flatnonzero(bones & self._parked).tolist():
            pb.resetBasePositionAndOrientation(self.ids[i], self._held_centre[i].tolist(),
                                               self._held_quat[i].tolist(), physicsClientId=cl)
            self._parked[i] = False

    def wake(self, j: int) -> None:
        """Drive every dormant tracked bone for the rest of the frame from step ``j``
        on (the ball was teleported, :meth:`release`): each is placed on its pose at
        step j first, so it carries on as if it had been driven all along."""
        g = self._geom
        if not self.dormant or g is None or j >= self.substeps:
            return
        wake = self._asleep & self.tracked
        if not wake.any():
            return
        cl = self.client
        for i in np.flatnonzero(wake):
            pb.resetBasePositionAndOrientation(
                self.ids[i], g.centre[0, j, i].tolist(), quat_from_z(g.axis[0, j, i]).tolist(),
                physicsClientId=cl)
        self._parked[wake] = False
        v, w = self._v.copy(), self._w.copy()
        v[:, wake], w[:, wake] = self._plan_v[:, wake], self._plan_w[:, wake]
        self._set_driven(self.driven | wake)
        self._command(v, w)
        self.velocity, self.omega = v[min(j, self.substeps - 1)], w[min(j, self.substeps - 1)]
        vj, wj = self._cmd[j]
        for b, vi, wi in zip(self._drive_ids, vj, wj, strict=True):  # this step's, if set
            pb.resetBaseVelocity(b, vi, wi, physicsClientId=cl)

    def splits(self, k: int, ball_position: np.ndarray, ball_speed: float) -> int:
        """Into how many pybullet steps physics step ``k`` of this frame is split.

        Bullet finds contacts at the end of a step only: a foot at 20 m/s is 8 cm into
        the ball when the contact appears, and a contact solved that deep has the
        normal of the overlap, not of the first touch (an off-centre strike then loses
        up to a quarter of its speed, more the faster the foot). So a step in which a
        colliding bone may reach the ball (its planned travel plus the ball's covers
        the gap between them) is split until neither moves more than
        ``solver.contact_travel`` in one pybullet step. 1 when no bone is near.
        """
        if not self.any_near:
            return 1
        slack = self._slack
        if slack is not None:
            # (floats: the same pow and sums as on numpy's scalars, a third of the cost)
            x, y, z = (ball_position.tolist() if isinstance(ball_position, np.ndarray)
                       else ball_position)
            x0, y0, z0 = self._ball0
            moved = math.sqrt((x - x0) ** 2 + (y - y0) ** 2 + (z - z0) ** 2)
            if slack[k] > moved + ball_speed * self.dt + self.cfg.solver.contact_travel + 1e-9:
                return 1  # no near bone can meet it (the exact test below agrees)
        g = self._geom
        near = np.flatnonzero(self._near)
        gap = self._gaps(ball_position, g.centre[0, k, near], g.axis[0, k, near], near)
        move = g.step_travel[0, k, near] + ball_speed * self.dt
        meet = gap < move + self.cfg.solver.contact_travel
        if not np.count_nonzero(meet):
            return 1
        return max(1, int(np.ceil(float(move[meet].max()) / self.cfg.solver.contact_travel)))

    def drive(self, k: int, split: int = 1) -> None:
        """Before physics step ``k`` of the frame (or each of the ``split`` pybullet
        steps it is split into): set every bone's velocities."""
        self.velocity, self.omega = self._v[k], self._w[k]
        if not self.any_driven:
            return
        if split == 1:
            vk, wk = self._cmd[k]
        else:
            vk = self._v[k] if not self.dormant else self._v[k, self.driven]
            vk, wk = (vk - self.gravity_dt / split).tolist(), self._cmd[k][1]
        cl, reset = self.client, pb.resetBaseVelocity
        for b, vi, wi in zip(self._drive_ids, vk, wk, strict=True):
            reset(b, vi, wi, cl)

    def _gaps(self, ball_position, centre, axis, bones=slice(None)) -> np.ndarray:
        """(B,) or (len(bones),) metres between each capsule's surface and the ball's
        (NaN capsules are infinitely far)."""
        dist = segment_point_distance(centre, axis, self.half[bones], np.asarray(ball_position))
        gap = dist - self.radius[bones] - self.cfg.ball.radius
        gap[np.isnan(gap)] = np.inf
        return gap

    # --- queries ------------------------------------------------------------------

    def bone_point(self, i: int, point: np.ndarray, s: float) -> tuple[str, list[float]]:
        """Where on bone ``i`` a world ``point`` is, ``s`` of the way through this frame
        (0: its start, 1: its end), from the pose (not from pybullet):
        :func:`physics.skeleton.point_on_bone`'s ``(name, [along, right, front])``."""
        p0, p1 = self._ends
        pose = skeleton.interpolate(p0, p1, np.array([s]))[0]  # (14, 3)
        return skeleton.point_on_bone(pose, self.body, self.cfg.avatar.ankle_from_heel,
                                      self.radius, self.half, self.length, i, point)

    def point_velocity(self, i: int, point: np.ndarray) -> np.ndarray:
        """(3,) commanded velocity of bone ``i`` at world ``point``, m/s."""
        if self._parked[i]:
            centre = self._held_centre[i].copy()
        else:
            centre = np.asarray(
                pb.getBasePositionAndOrientation(self.ids[i], physicsClientId=self.client)[0]
            )
        return self.velocity[i] + np.cross(self.omega[i], np.asarray(point) - centre)

    def clear_of(self, ball_position, centre=None, axis=None) -> np.ndarray:
        """(B,) bool: the capsule is at least ``avatar.clearance`` away from the ball."""
        if centre is None:
            st = self.states()
            centre, axis = st.centre, st.axis
        return self._gaps(ball_position, centre, axis) >= self.cfg.avatar.clearance

    def release(self, ball_position, step: int | None = None) -> None:
        """Turn off the collisions of bones the ball has just been placed onto.

        Args:
            ball_position: (3,) metres, where the ball now is.
            step: how many of the frame's physics steps are done, when the ball is
                placed during a frame (its dormant bones are then woken, :meth:`wake`).
        """
        if step is not None:
            self.wake(step)
        for i in np.flatnonzero(self.colliding & ~self.clear_of(ball_position)):
            self._set_colliding(i, False)
        self._near = self.colliding.copy()  # the ball moved: every step is checked
        if self.dormant:
            self._near &= self.driven
        self.any_near = bool(self._near.any())
        self._slack = None

    def states(self) -> BoneStates:
        """The capsules as they are now (parked bones that never had a pose are NaN)."""
        cl = self.client
        states = [pb.getBasePositionAndOrientation(b, physicsClientId=cl) for b in self.ids]
        centre = np.array([s[0] for s in states])
        quat = np.array([s[1] for s in states])
        parked = self._parked
        centre[parked] = self._held_centre[parked]
        quat[parked] = self._held_quat[parked]
        axis = z_axis(quat)
        centre[~self.posed] = np.nan
        axis[~self.posed] = np.nan
        return BoneStates(
            self.names, centre, axis, self.radius.copy(), self.half.copy(),
            self.tracked.copy(), self.colliding.copy(),
        )

    def _set_colliding(self, i: int, on: bool) -> None:
        # A pair filter, not the group mask: Bullet checks masks only when a broadphase
        # pair is created, so changing a mask while the two already overlap does nothing.
        pb.setCollisionFilterPair(self.ids[i], self.ball_id, -1, -1, int(on),
                                  physicsClientId=self.client)
        self.colliding[i] = on
