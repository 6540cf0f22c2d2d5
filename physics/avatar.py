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

from mocap.model import JOINTS, Body, J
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


_CHUNK = 64  # frames planned at a time when the poses are announced (Avatar.preplan)


@dataclass(frozen=True)
class BodyShape:
    """What planning the capsules needs of the body (fixed for a world)."""

    body: Body
    ankle_from_heel: float
    radius: np.ndarray  # (B,) metres
    half: np.ndarray  # (B,) cylinder half-lengths, metres
    length: np.ndarray  # (B,) bone lengths, metres
    needs: np.ndarray  # (B, 14) bool
    substeps: int


@dataclass(frozen=True)
class FrameGeometry:
    """The capsules of F frames at every physics step (n = substeps).

    Attributes:
        centre, axis: (F, n+1, B, 3) float64, metres / unit, world frame: from the
            previous frame's pose (0) to this frame's (n).
        turn: (F, n, B, 3) float64 each step's rotation of the axis, axis * radians.
        valid: (F, B) bool, every landmark the bone needs known at both ends and its
            capsules finite. step_travel: (F, n, B) metres, a bound on how far any
            point of the capsule moves in each step (its centre's move plus the turn
            times its far end's distance; 0 where not valid). travel: (F, B) the most
            of that over the frame's steps.
    """

    centre: np.ndarray
    axis: np.ndarray
    turn: np.ndarray
    valid: np.ndarray
    step_travel: np.ndarray
    travel: np.ndarray

    def frame(self, f: int) -> FrameGeometry:
        """Frame ``f`` alone (F = 1)."""
        s = slice(f, f + 1)
        return FrameGeometry(self.centre[s], self.axis[s], self.turn[s], self.valid[s],
                             self.step_travel[s], self.travel[s])


def frame_geometry(p0: np.ndarray, p1: np.ndarray, shape: BodyShape) -> FrameGeometry:
    """Plan F frames' capsules: (F, 14, 3) poses at each frame's start and end -> the
    :class:`FrameGeometry` (pure; hierarchical interpolation, :mod:`physics.skeleton`)."""
    n = shape.substeps
    pts = skeleton.interpolate(p0, p1, np.arange(n + 1) / n)  # (F, n+1, 14, 3)
    ext = skeleton.extend(pts, shape.body, shape.ankle_from_heel)
    c, d = skeleton.capsules(ext, shape.radius, shape.half, shape.length)
    known = np.all(np.isfinite(p0), axis=-1) & np.all(np.isfinite(p1), axis=-1)  # (F, 14)
    valid = ~np.any(shape.needs & ~known[:, None, :], axis=-1)
    valid &= np.all(np.isfinite(c), axis=(1, 3)) & np.all(np.isfinite(d), axis=(1, 3))
    rv = rotation_vector(d[:, :-1], d[:, 1:])  # (F, n, B, 3)
    step = np.linalg.norm(np.diff(c, axis=1), axis=-1)  # (F, n, B)
    tip = step + np.linalg.norm(rv, axis=-1) * (shape.half + shape.radius)
    step_travel = np.where(valid[:, None, :], tip, 0.0)
    travel = np.nanmax(step_travel, axis=1)
    return FrameGeometry(c, d, rv, valid, step_travel, travel)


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
        self._shape = BodyShape(body, config.avatar.ankle_from_heel, self.radius, self.half,
                                self.length, self.needs, self.substeps)
        self._ahead: np.ndarray | None = None  # announced poses (preplan)
        self._ahead_next = 0
        self._chunk = None  # (first frame, FrameGeometry, start poses)
        self._v = self._w = None
        self._cmd: list = []
        self._geom: FrameGeometry | None = None
        self._ends: tuple[np.ndarray, np.ndarray] | None = None  # this frame's two poses
        self._near = np.zeros(B, dtype=bool)  # colliding bones that may reach the ball
        self._any_near = False

    # --- per frame ----------------------------------------------------------------

    def preplan(self, positions: np.ndarray) -> None:
        """Announce the poses the next :meth:`begin_frame` calls will get, in order
        (a replay knows them all): their sub-step capsules are then computed many frames
        at a time, the same numbers as frame by frame but without numpy's per-call cost
        for each frame. A pose that differs from the announced one is planned alone.

        Args:
            positions: (F, 14, 3) landmarks, metres, world frame, NaN = unknown.
        """
        self._ahead = np.asarray(positions, dtype=np.float64).reshape(-1, len(JOINTS), 3)
        self._ahead_next = 0
        self._chunk = None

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
        g = self._geometry(p0, p1)
        c, d, rv = g.centre[0], g.axis[0], g.turn[0]
        valid = g.valid[0].copy()
        fast = valid & (g.travel[0] > self.cfg.avatar.max_bone_speed * self.dt)
        for i in np.flatnonzero(fast):
            self.glitches.append((self.frames, self.names[i]))
        valid &= ~fast
        for i in np.flatnonzero(valid & ~self.tracked):  # tracked again: placed, no collisions
            if self.colliding[i]:
                self._set_colliding(i, False)
            pb.resetBasePositionAndOrientation(
                self.ids[i], c[0, i].tolist(), quat_from_z(d[0, i]).tolist(),
                physicsClientId=self.client,
            )
            self.posed[i] = True
        for i in np.flatnonzero(~valid & self.colliding):
            self._set_colliding(i, False)
        self.tracked = valid
        want = valid & ~self.colliding
        if np.any(want):
            clear = self.clear_of(ball_position, c[0], d[0])
            for i in np.flatnonzero(want & clear):
                self._set_colliding(i, True)
        self._plan(c, d, rv)
        self._geom = g
        # Which colliding bones could reach the ball in this frame: their whole travel,
        # the ball's (and a fall under gravity), with a margin of one contact step.
        frame_dt = self.substeps * self.dt
        reach = (g.step_travel[0].sum(axis=0) + ball_speed * frame_dt
                 + 0.5 * abs(self.gravity_dt[2]) / self.dt * frame_dt**2
                 + self.cfg.solver.contact_travel)
        gap = self._gaps(ball_position, c[0], d[0])
        self._near = self.colliding & (gap < reach)
        self._any_near = bool(self._near.any())
        self.frames += 1

    def _geometry(self, p0: np.ndarray, p1: np.ndarray) -> FrameGeometry:
        """This frame's geometry (F = 1), from the announced chunk when p0 -> p1 is the
        next announced frame."""
        j = self._ahead_next
        ahead = self._ahead
        if ahead is None or j >= len(ahead) or not np.array_equal(ahead[j], p1, equal_nan=True):
            self._ahead = self._chunk = None
            return frame_geometry(p0[None], p1[None], self._shape)
        ch = self._chunk
        if ch is None or not (ch[0] <= j < ch[0] + len(ch[1].valid)) or not np.array_equal(
                ch[2][j - ch[0]], p0, equal_nan=True):
            stop = min(j + _CHUNK, len(ahead))
            starts = np.concatenate([p0[None], ahead[j:stop - 1]])
            ch = self._chunk = (j, frame_geometry(starts, ahead[j:stop], self._shape), starts)
        self._ahead_next = j + 1
        return ch[1].frame(j - ch[0])

    def _plan(self, c: np.ndarray, d: np.ndarray, rv: np.ndarray) -> None:
        """Every step's commanded velocities for the frame, from the planned capsules
        c, d (n+1, B, 3) and each step's turn rv (n, B, 3). The bones' drift from their
        plan (only a contact can push such heavy bodies, by well under a millimetre) is
        corrected in the frame's first step."""
        cl, dt = self.client, self.dt
        states = [pb.getBasePositionAndOrientation(b, physicsClientId=cl) for b in self.ids]
        pos = np.array([s[0] for s in states])
        axis = z_axis(np.array([s[1] for s in states]))
        v = np.diff(c, axis=0) / dt  # (n, B, 3) feed-forward
        w = rv / dt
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
        if not self._any_near:
            return 1
        g = self._geom
        near = np.flatnonzero(self._near)
        gap = self._gaps(ball_position, g.centre[0, k, near], g.axis[0, k, near], near)
        move = g.step_travel[0, k, near] + ball_speed * self.dt
        meet = gap < move + self.cfg.solver.contact_travel
        if not meet.any():
            return 1
        return max(1, int(np.ceil(float(move[meet].max()) / self.cfg.solver.contact_travel)))

    def drive(self, k: int, split: int = 1) -> None:
        """Before physics step ``k`` of the frame (or each of the ``split`` pybullet
        steps it is split into): set every bone's velocities."""
        self.velocity, self.omega = self._v[k], self._w[k]
        if split == 1:
            vk, wk = self._cmd[k]
        else:
            vk, wk = (self._v[k] - self.gravity_dt / split).tolist(), self._cmd[k][1]
        cl, reset = self.client, pb.resetBaseVelocity
        for b, vi, wi in zip(self.ids, vk, wk, strict=True):
            reset(b, vi, wi, cl)

    def _gaps(self, ball_position, centre, axis, bones=slice(None)) -> np.ndarray:
        """(B,) or (len(bones),) metres between each capsule's surface and the ball's
        (NaN capsules are infinitely far)."""
        dist = segment_point_distance(centre, axis, self.half[bones], np.asarray(ball_position))
        gap = dist - self.radius[bones] - self.cfg.ball.radius
        return np.nan_to_num(gap, nan=np.inf)

    # --- queries ------------------------------------------------------------------

    def bone_point(self, i: int, point: np.ndarray, s: float) -> tuple[str, list[float]]:
        """Where on bone ``i`` a world ``point`` is, ``s`` of the way through this frame
        (0: its start, 1: its end), from the pose (not from pybullet).

        Returns:
            (name, [along, right, front]) metres. ``along``: from the bone's proximal
            joint (a foot's ankle, a shank's knee) towards its tip; ``right``: across it
            towards the body's right - for a foot along its knee's hinge axis, which
            turns with a turned-out leg, so a side-foot contact of the right foot (its
            inside) is negative and of the left foot positive; ``front``: the third
            axis, ``right x along`` (a foot's instep, a shin's front). ``name`` is, for
            a foot, ``"toe"`` (on the capsule's tip sphere), ``"heel"`` (behind the
            ankle), else by the side of the foot it faces: ``"instep"`` (within 45
            degrees of ``front``), ``"sole"`` (of the back), ``"side"``; for any other
            bone its name.
        """
        p0, p1 = self._ends
        pose = skeleton.interpolate(p0, p1, np.array([s]))[0]  # (14, 3)
        ext = skeleton.extend(pose, self.body, self.cfg.avatar.ankle_from_heel)
        centre, axis = skeleton.capsules(ext, self.radius, self.half, self.length)
        c, a = centre[i], axis[i]
        spec = skeleton.BONES[i]
        right = skeleton.right_axis(pose)
        if spec.kind == "foot":
            side = spec.name[0]
            right = skeleton.knee_hinges(pose[J[f"{side}_hip"]], pose[J[f"{side}_knee"]],
                                         pose[J[f"{side}_foot"]], right)
        across = right - np.dot(right, a) * a
        norm = float(np.linalg.norm(across))
        across = across / norm if norm > 1e-6 else np.zeros(3)
        front = cross(across, a)
        rel = np.asarray(point, dtype=np.float64) - (c - a * self.half[i])
        along, r, f = float(rel @ a), float(rel @ across), float(rel @ front)
        if spec.kind != "foot":
            return spec.name, [along, r, f]
        if along > 2.0 * self.half[i]:
            name = "toe"
        elif along < 0.0:
            name = "heel"
        else:
            angle = np.degrees(np.arctan2(abs(r), f))
            name = "instep" if angle <= 45.0 else "sole" if angle >= 135.0 else "side"
        return name, [along, r, f]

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
        return self._gaps(ball_position, centre, axis) >= self.cfg.avatar.clearance

    def release(self, ball_position) -> None:
        """Turn off the collisions of bones the ball has just been placed onto."""
        for i in np.flatnonzero(self.colliding & ~self.clear_of(ball_position)):
            self._set_colliding(i, False)
        self._near = self.colliding.copy()  # the ball moved: every step is checked
        self._any_near = bool(self._near.any())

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
