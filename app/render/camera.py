"""A broadcast-style camera that keeps the action in view.

It looks up the pitch (towards the goal, +Y) from behind the kicker's left and above,
always from the same direction, and frames the avatar and the ball together: it aims at
the middle of their bounding box and stands back just far enough for every bone and the
ball to fit inside the picture with a margin. While a shot is on its way up the pitch
(the ball in play, faster than ``shot_speed`` towards the goal) the goal's mouth is
framed too, so the picture shows the flight and where it ends. Aim and distance follow
with a critically damped spring driven by the world's clock (``WorldState.t``), so a
replay renders the same frames every time; a jump back in time (a new replay) snaps it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.render.gl import look_at, perspective


@dataclass
class FollowCamera:
    """Camera framing.

    Attributes:
        fov_y: vertical field of view, degrees.
        direction: (3,) from the aim point towards the eye (normalised): behind the
            kicker, to their left, up.
        margin: fraction of the half-frame the action may fill.
        min_distance, max_distance: metres from the aim point; when the ball is too far
            from the avatar to frame both, the camera favours the ball.
        smoothing: spring time constant, seconds.
        shot_speed: m/s up the pitch above which a ball in play is a shot and the goal
            is framed with it (``inf``: never).
    """

    fov_y: float = 45.0
    direction: tuple[float, float, float] = (-0.42, -0.85, 0.36)
    margin: float = 0.8
    min_distance: float = 4.5
    max_distance: float = 16.0
    smoothing: float = 0.3
    shot_speed: float = 3.0

    def __post_init__(self) -> None:
        self._aim = None
        self._vel = np.zeros(3)
        self._dist = self.min_distance
        self._t = None
        self.aspect = 16 / 9

    def basis(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(forward, right, up) unit vectors of the camera, world frame."""
        o = np.asarray(self.direction, dtype=np.float64)
        f = -o / np.linalg.norm(o)
        s = np.cross(f, [0.0, 0.0, 1.0])
        s /= np.linalg.norm(s)
        return f, s, np.cross(s, f)

    def fit(self, points: np.ndarray) -> tuple[np.ndarray, float]:
        """Aim point and distance that frame ``points`` (N, 3) metres."""
        lo, hi = points.min(axis=0), points.max(axis=0)
        aim = 0.5 * (lo + hi)
        f, s, u = self.basis()
        rel = points - aim
        ty = np.tan(np.radians(self.fov_y) / 2) * self.margin
        tx = ty * self.aspect
        need = np.maximum(np.abs(rel @ s) / tx, np.abs(rel @ u) / ty) - rel @ f
        return aim, float(need.max())

    def _points(self, state) -> np.ndarray:
        b = state.bones
        ok = b.tracked & np.all(np.isfinite(b.centre), axis=1)
        ext = (b.half_length + b.radius)[ok, None] * b.axis[ok]
        ball = np.asarray(state.ball.position, dtype=np.float64)
        r = state.ball_radius
        pts = [b.centre[ok] + ext, b.centre[ok] - ext, ball + r, ball - r]
        if not np.any(ok):  # nobody tracked: keep the studio centre in view
            pts.append(np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 1.8]]))
        if state.ball_in_play and float(state.ball.velocity[1]) > self.shot_speed:
            g = state.goal
            x, y, z = g.post_x, g.line_y, g.height
            pts.append(np.array([[-x, y, 0.0], [x, y, 0.0], [-x, y, z], [x, y, z]]))
        return np.vstack([np.atleast_2d(p) for p in pts])

    def update(self, state) -> tuple[np.ndarray, np.ndarray]:
        """Advance to ``state.t``; returns (eye (3,), aim point (3,)) in metres."""
        target, dist = self.fit(self._points(state))
        if dist > self.max_distance:  # cannot frame both: follow the ball
            ball = np.asarray(state.ball.position, dtype=np.float64)
            w = min(1.0, (dist - self.max_distance) / self.max_distance + 0.5)
            target = (1 - w) * target + w * ball
        dist = float(np.clip(dist, self.min_distance, self.max_distance))
        t = float(state.t)
        if self._aim is None or self._t is None or t < self._t or t - self._t > 1.0:
            self._aim, self._vel, self._dist = target, np.zeros(3), dist
        else:
            dt = t - self._t
            w = 2.0 / self.smoothing  # a critically damped spring, exact for a step of dt
            x = self._aim - target
            e = np.exp(-w * dt)
            tmp = (self._vel + w * x) * dt
            self._vel = (self._vel - w * tmp) * e
            self._aim = target + (x + tmp) * e
            k = 1.0 - np.exp(-dt / self.smoothing)
            # pull back at once when something would leave the frame, close in slowly
            self._dist = dist if dist > self._dist else self._dist + (dist - self._dist) * k
        self._t = t
        f, _, _ = self.basis()
        eye = self._aim - f * self._dist
        eye[2] = max(eye[2], 0.3)
        return eye, self._aim.copy()

    def matrices(self, state, aspect: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(view, projection, eye) for ``state``; the projection is row-flipped."""
        self.aspect = aspect
        eye, aim = self.update(state)
        return look_at(eye, aim), perspective(self.fov_y, aspect, 0.1, 400.0), eye
