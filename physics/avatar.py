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
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mocap.model import JOINTS, Body
from physics import skeleton
from physics.bullet import pb
from physics.config import PhysicsConfig
from physics.skeleton import cross

GROUP_BALL, GROUP_STATIC, GROUP_AVATAR = 1, 2, 4


@dataclass(frozen=True)
class BoneStates:
    """The avatar's capsules at one instant (what a renderer draws).

    Attributes:
        names: (B,) bone names, :data:`physics.skeleton.BONE_NAMES`.
        centre: (B, 3) float64, metres, world frame.
        axis: (B, 3) float64 unit vectors along each capsule (from parent to child).
        radius: (B,) float64 metres. half_length: (B,) half the cylinder, metres.
        tracked: (B,) bool, following the pose this frame.
        colliding: (B,) bool, collisions with the ball on.
    """

    names: tuple[str, ...]
    centre: np.ndarray
    axis: np.ndarray
    radius: np.ndarray
    half_length: np.ndarray
    tracked: np.ndarray
    colliding: np.ndarray


def quat_from_z(axis: np.ndarray) -> np.ndarray:
    """(..., 3) unit vectors -> (..., 4) xyzw quaternions turning +Z onto them."""
    axis = np.asarray(axis, dtype=np.float64)
    z = np.array([0.0, 0.0, 1.0])
    xyz = cross(np.broadcast_to(z, axis.shape), axis)
    w = 1.0 + axis[..., 2]
    q = np.concatenate([xyz, w[..., None]], axis=-1)
    flip = w < 1e-9  # axis = -Z: half a turn about X
    q = np.where(flip[..., None], np.array([1.0, 0.0, 0.0, 0.0]), q)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def z_axis(q: np.ndarray) -> np.ndarray:
    """(..., 4) xyzw quaternions -> (..., 3) the rotated +Z axis."""
    x, y, z, w = (q[..., i] for i in range(4))
    return np.stack([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)], axis=-1)


def rotation_vector(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(..., 3) unit a, b -> (..., 3) the shortest rotation taking a to b (axis * radians)."""
    c = cross(a, b)
    s = np.linalg.norm(c, axis=-1, keepdims=True)
    theta = np.arctan2(s, np.sum(a * b, axis=-1, keepdims=True))
    with np.errstate(invalid="ignore", divide="ignore"):
        rv = np.where(s > 1e-12, c / s * theta, 0.0)
    return rv


def segment_point_distance(centre, axis, half, point) -> np.ndarray:
    """(B,) distance from ``point`` (3,) to each capsule's axis segment, metres."""
    t = np.clip(np.sum((point - centre) * axis, axis=-1), -half, half)
    return np.linalg.norm(centre + t[:, None] * axis - point, axis=-1)


def _clip_norm(v: np.ndarray, limit: np.ndarray | float) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    limit = np.asarray(limit, dtype=np.float64).reshape(-1, 1) if np.ndim(limit) else limit
    scale = np.minimum(1.0, limit / np.maximum(n, 1e-12))
    return v * scale


class Avatar:
    """The bones in one pybullet world; :class:`physics.world.World` drives it.

    Per frame: :meth:`begin_frame` with the new pose, then :meth:`drive` before each of
    the frame's physics steps.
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
        B = len(self.names)
        self.ids: list[int] = []
        for i in range(B):
            shape = pb.createCollisionShape(
                pb.GEOM_CAPSULE, radius=float(self.radius[i]), height=float(2 * self.half[i]),
                physicsClientId=client,
            )
            bid = pb.createMultiBody(
                baseMass=av.bone_mass, baseCollisionShapeIndex=shape,
                basePosition=[0.0, -50.0 - 2.0 * i, 5.0],  # parked far away until posed
                useMaximalCoordinates=True, physicsClientId=client,
            )
            pb.changeDynamics(
                bid, -1, restitution=av.restitution, lateralFriction=av.friction,
                rollingFriction=0.0, spinningFriction=0.0, linearDamping=0.0,
                angularDamping=0.0, activationState=pb.ACTIVATION_STATE_DISABLE_SLEEPING,
                physicsClientId=client,
            )
            pb.setCollisionFilterGroupMask(bid, -1, GROUP_AVATAR, GROUP_BALL,
                                           physicsClientId=client)
            pb.setCollisionFilterPair(bid, ball_id, -1, -1, 0, physicsClientId=client)
            self.ids.append(bid)
        self.bone_of = {bid: i for i, bid in enumerate(self.ids)}
        self.tracked = np.zeros(B, dtype=bool)
        self.colliding = np.zeros(B, dtype=bool)
        self.posed = np.zeros(B, dtype=bool)
        self.velocity = np.zeros((B, 3))  # commanded this step, m/s
        self.omega = np.zeros((B, 3))  # commanded this step, rad/s
        self.glitches: list[tuple[int, str]] = []  # (frame number, bone) too fast to follow
        self.frames = 0
        self._prev: np.ndarray | None = None
        self._v = self._w = None
        self._cmd: list = []

    # --- per frame ----------------------------------------------------------------

    def begin_frame(self, positions: np.ndarray, ball_position: np.ndarray) -> None:
        """Take the pose for the end of this frame; plan every step's bone targets.

        Args:
            positions: (14, 3) landmarks, metres, world frame, NaN = unknown.
            ball_position: (3,) the ball's centre now, metres.
        """
        p1 = np.asarray(positions, dtype=np.float64).reshape(len(JOINTS), 3)
        p0 = p1 if self._prev is None else self._prev
        self._prev = p1
        n = self.substeps
        pts = skeleton.interpolate(p0, p1, np.arange(n + 1) / n)
        ext = skeleton.extend(pts, self.body, self.cfg.avatar.ankle_from_heel)
        c, d = skeleton.capsules(ext, self.radius, self.half, self.length)
        known0 = np.all(np.isfinite(p0), axis=1)
        known1 = np.all(np.isfinite(p1), axis=1)
        valid = ~np.any(self.needs & ~(known0 & known1), axis=1)
        valid &= np.all(np.isfinite(c), axis=(0, 2)) & np.all(np.isfinite(d), axis=(0, 2))
        if np.any(valid):
            step = np.linalg.norm(np.diff(c, axis=0), axis=-1)  # (n, B)
            turn = np.linalg.norm(rotation_vector(d[:-1], d[1:]), axis=-1)
            tip = step + turn * (self.half + self.radius)
            fast = valid & (np.nanmax(np.where(valid, tip, 0.0), axis=0)
                            > self.cfg.avatar.max_bone_speed * self.dt)
            for i in np.flatnonzero(fast):
                self.glitches.append((self.frames, self.names[i]))
            valid &= ~fast
        for i in range(len(self.ids)):
            if valid[i] and not self.tracked[i]:
                if self.colliding[i]:
                    self._set_colliding(i, False)
                pb.resetBasePositionAndOrientation(
                    self.ids[i], c[0, i].tolist(), quat_from_z(d[0, i]).tolist(),
                    physicsClientId=self.client,
                )
                self.posed[i] = True
            elif not valid[i] and self.colliding[i]:
                self._set_colliding(i, False)
        self.tracked = valid
        want = valid & ~self.colliding
        if np.any(want):
            clear = self.clear_of(ball_position, c[0], d[0])
            for i in np.flatnonzero(want & clear):
                self._set_colliding(i, True)
        self._plan(c, d)
        self.frames += 1

    def _plan(self, c: np.ndarray, d: np.ndarray) -> None:
        """Every step's commanded velocities for the frame, from the planned capsules
        c, d (n+1, B, 3). The bones' drift from their plan (only a contact can push such
        heavy bodies, by well under a millimetre) is corrected in the frame's first step."""
        cl, dt = self.client, self.dt
        states = [pb.getBasePositionAndOrientation(b, physicsClientId=cl) for b in self.ids]
        pos = np.array([s[0] for s in states])
        axis = z_axis(np.array([s[1] for s in states]))
        v = np.diff(c, axis=0) / dt  # (n, B, 3) feed-forward
        w = rotation_vector(d[:-1], d[1:]) / dt
        v[0] += _clip_norm((c[0] - pos) / dt, self.cfg.avatar.max_correction_speed)
        w[0] += _clip_norm(rotation_vector(axis, d[0]) / dt, self.max_omega)
        hold = ~self.tracked
        v[:, hold] = 0.0
        w[:, hold] = 0.0
        self._v, self._w = v, w
        # Gravity is integrated into the velocity before the solver runs; pre-subtract it
        # so the solver (and the ball) sees exactly the commanded velocity.
        self._cmd = list(zip((v - self.gravity_dt).tolist(), w.tolist(), strict=True))
        self.velocity, self.omega = v[0], w[0]

    def drive(self, k: int) -> None:
        """Before physics step ``k`` of the frame: set every bone's velocities."""
        self.velocity, self.omega = self._v[k], self._w[k]
        vk, wk = self._cmd[k]
        cl = self.client
        for b, vi, wi in zip(self.ids, vk, wk, strict=True):
            pb.resetBaseVelocity(b, vi, wi, physicsClientId=cl)

    # --- queries ------------------------------------------------------------------

    def point_velocity(self, i: int, point: np.ndarray) -> np.ndarray:
        """(3,) commanded velocity of bone ``i`` at world ``point``, m/s."""
        centre = np.asarray(
            pb.getBasePositionAndOrientation(self.ids[i], physicsClientId=self.client)[0]
        )
        return self.velocity[i] + np.cross(self.omega[i], np.asarray(point) - centre)

    def clear_of(self, ball_position, centre=None, axis=None) -> np.ndarray:
        """(B,) bool: the capsule is at least ``avatar.clearance`` away from the ball."""
        if centre is None:
            st = self.states()
            centre, axis = st.centre, st.axis
        dist = segment_point_distance(centre, axis, self.half, np.asarray(ball_position))
        gap = dist - self.radius - self.cfg.ball.radius
        return np.nan_to_num(gap, nan=np.inf) >= self.cfg.avatar.clearance

    def release(self, ball_position) -> None:
        """Turn off the collisions of bones the ball has just been placed onto."""
        for i in np.flatnonzero(self.colliding & ~self.clear_of(ball_position)):
            self._set_colliding(i, False)

    def states(self) -> BoneStates:
        """The capsules as they are now (parked bones that never had a pose are NaN)."""
        cl = self.client
        states = [pb.getBasePositionAndOrientation(b, physicsClientId=cl) for b in self.ids]
        centre = np.array([s[0] for s in states])
        axis = z_axis(np.array([s[1] for s in states]))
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
