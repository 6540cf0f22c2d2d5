"""The capsules between two poses, planned: pure numpy, no pybullet (what
:class:`physics.avatar.Avatar` drives its bones along).

:func:`frame_geometry` interpolates F frames' poses hierarchically
(:mod:`physics.skeleton`) to every physics step and places the capsules there, with
each step's feed-forward velocities, how far each bone can travel, and which bones are
tracked; :func:`may_reach` bounds which bones can touch the ball within a frame (the
dormant bones' test); the rest are small vector helpers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mocap.model import Body
from physics import skeleton
from physics.skeleton import cross, dot3, norm3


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
    s = norm3(c)[..., None]
    theta = np.arctan2(s, dot3(a, b)[..., None])
    with np.errstate(invalid="ignore", divide="ignore"):
        rv = np.where(s > 1e-12, c / s * theta, 0.0)
    return rv


def segment_point_distance(centre, axis, half, point) -> np.ndarray:
    """(..., B) distance from ``point`` (3,) to each capsule's axis segment, metres
    (centre, axis (..., B, 3), half (B,))."""
    t = np.minimum(np.maximum(dot3(point - centre, axis), -half), half)
    return norm3(centre + t[..., None] * axis - point)


def clip_norm(v: np.ndarray, limit: np.ndarray | float) -> np.ndarray:
    n = norm3(v)[..., None]
    limit = np.asarray(limit, dtype=np.float64).reshape(-1, 1) if np.ndim(limit) else limit
    scale = np.minimum(1.0, limit / np.maximum(n, 1e-12))
    return v * scale


CHUNK = 64  # frames planned at a time when the poses are announced (Avatar.preplan)


def may_reach(gap: np.ndarray, sweep: np.ndarray, speed: np.ndarray, candidates: np.ndarray,
              ball_speed: float, frame_dt: float, fall: float, margin: float) -> np.ndarray:
    """(B,) bool: which candidate bones may touch the ball within a frame (pure).

    A bone's points stay within ``sweep`` of its capsule at the frame's start, and the
    ball within ``V * frame_dt + fall`` of where it starts, where V bounds its speed: it
    starts at ``ball_speed`` and a bone moving at ``u`` can raise it by at most
    ``(1 + e) u <= 2 u`` (e the restitution; the pitch, posts and net never speed it
    up). V therefore grows with every bone that may touch it, until no more can.

    Args:
        gap: (B,) metres between each capsule's surface and the ball's at the frame's
            start (inf when unknown). sweep: (B,) metres, the most any point of the
            capsule can move in the frame. speed: (B,) m/s, the fastest any point of it
            moves. candidates: (B,) bool, the bones to consider (the colliding ones).
        ball_speed: m/s at the frame's start. frame_dt: seconds. fall: metres the ball
            can fall in the frame. margin: metres added to every reach.
    """
    near = candidates & (gap < sweep + ball_speed * frame_dt + fall + margin)
    while near.any():
        v = ball_speed + 2.0 * float(speed[near].sum())
        more = candidates & (gap < sweep + v * frame_dt + fall + margin)
        if np.array_equal(more, near):
            break
        near = more
    return near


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
    dt: float  # one physics step, seconds
    max_travel: float  # metres a bone may move in one step (avatar.max_bone_speed * dt)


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
        sweep: (F, B) metres, the sum of step_travel over the frame (a bound on how far
            any point of the capsule gets from where the frame starts).
        end_quat: (F, B, 4) xyzw, the capsules' orientation at the frame's end.
        velocity, omega: (F, n, B, 3) m/s and rad/s, each step's feed-forward (the
            centre's move and the turn over one step, dt seconds).
        fast: (F, B) bool, valid but a step's travel is over ``max_travel`` (a
            tracking glitch). follow: (F, B) bool, valid and not fast: the bone is
            tracked over the frame.
    """

    centre: np.ndarray
    axis: np.ndarray
    turn: np.ndarray
    valid: np.ndarray
    step_travel: np.ndarray
    travel: np.ndarray
    sweep: np.ndarray
    end_quat: np.ndarray
    velocity: np.ndarray
    omega: np.ndarray
    fast: np.ndarray
    follow: np.ndarray

    def frame(self, f: int) -> FrameGeometry:
        """Frame ``f`` alone (F = 1)."""
        s = slice(f, f + 1)
        return FrameGeometry(self.centre[s], self.axis[s], self.turn[s], self.valid[s],
                             self.step_travel[s], self.travel[s], self.sweep[s],
                             self.end_quat[s], self.velocity[s], self.omega[s], self.fast[s],
                             self.follow[s])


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
    step = norm3(np.diff(c, axis=1))  # (F, n, B)
    tip = step + norm3(rv) * (shape.half + shape.radius)
    step_travel = np.where(valid[:, None, :], tip, 0.0)
    travel = np.nanmax(step_travel, axis=1)
    with np.errstate(invalid="ignore"):
        end_quat = quat_from_z(d[:, -1])
    fast = valid & (travel > shape.max_travel)
    return FrameGeometry(c, d, rv, valid, step_travel, travel, step_travel.sum(axis=1),
                         end_quat, np.diff(c, axis=1) / shape.dt, rv / shape.dt, fast,
                         valid & ~fast)


class Announced:
    """The poses a replay announces (:meth:`physics.avatar.Avatar.preplan`) and their
    sub-step capsules, computed ``CHUNK`` frames at a time: the same numbers as frame
    by frame, without numpy's per-call cost for each frame.

    Attributes:
        at: ``(chunk, frame in it)`` of the frame last asked for, where it was
            announced (else None); ``chunk`` is ``(first frame, FrameGeometry, start
            poses)``.
    """

    def __init__(self, shape: BodyShape, joints: int) -> None:
        self.shape, self.joints = shape, joints
        self.at: tuple | None = None
        self._ahead: np.ndarray | None = None
        self._next = 0
        self._chunk = None

    def announce(self, positions: np.ndarray) -> None:
        """(F, joints, 3) the poses the next frames will get, in order."""
        self._ahead = np.asarray(positions, dtype=np.float64).reshape(-1, self.joints, 3)
        self._next = 0
        self._chunk = self.at = None

    def geometry(self, p0: np.ndarray, p1: np.ndarray) -> FrameGeometry:
        """The frame p0 -> p1's geometry (F = 1): from the announced chunk when it is the
        next announced frame, else planned alone (and the announcement dropped)."""
        j = self._next
        ahead = self._ahead
        # (bytes: the same numbers, NaN included; anything else is planned alone)
        if ahead is None or j >= len(ahead) or ahead[j].tobytes() != p1.tobytes():
            self._ahead = self._chunk = self.at = None
            return frame_geometry(p0[None], p1[None], self.shape)
        ch = self._chunk
        if ch is None or not (ch[0] <= j < ch[0] + len(ch[1].valid)) or (
                ch[2][j - ch[0]].tobytes() != p0.tobytes()):
            stop = min(j + CHUNK, len(ahead))
            starts = np.concatenate([p0[None], ahead[j:stop - 1]])
            ch = self._chunk = (j, frame_geometry(starts, ahead[j:stop], self.shape), starts)
        self._next = j + 1
        self.at = (ch, j - ch[0])
        return ch[1].frame(j - ch[0])
