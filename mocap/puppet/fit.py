"""Retargeting as a fit: the joint rotations that best place the skeleton on the landmarks.

The direct retargeting of :func:`mocap.puppet.retarget.retarget_frame` aims each bone at
its landmark in turn; it is exact where the landmarks keep the body's lengths, but it
copies every wobble of the engine's landmarks into the rotations, and a bend plane that
flips between two frames turns a bone half round about itself (a skinned mesh
candy-wraps). Here, per frame, a bounded least-squares problem (scipy's
``least_squares``, trust region reflective, with an analytic Jacobian) is solved over
the skeleton's degrees of freedom, with fixed bone lengths from the body:

- the root position; for the Hips, Chest, upper arms and thighs a rotation step from
  the last frame split into *swing* (about two axes across the bone) and *twist* (about
  the bone itself), each bounded per frame; an upper limb that is bent swings at most
  ``child_twist_step_deg`` about its far segment (which would spin that segment);
- the neck and the collar bones swing only (their twist is not observable), within a
  range, the collars also by a bounded step;
- the elbows and knees are hinges within the joint's range (elbows flex forward, knees
  backward) and a bounded step, the ankles a hinge within the foot's range.

It minimises:

- each landmark's distance to its place on the skeleton, weighted by its confidence
  (a missing landmark weighs nothing: its bones are held by the next terms);
- small penalties on the change from the last frame (swing, more on twist, hinge
  angles), so that what the landmarks do not determine stays as it was, and on the
  collar bones' swing from rest;
- any bone's turn about its own direction, in the world, beyond
  ``world_twist_step_deg`` since the last frame (the sum down the chain of what each
  joint's bounds allow could still spin a hand).

The direct retargeting of the frame (clipped into the bounds) is the first start; where
its fit stays worse than ``good_enough_m``, the last frame's pose is tried as well and
the lower cost kept.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from mocap.model.pose import JOINTS
from mocap.model.pose import J as JI
from mocap.puppet.quality import bone_directions
from mocap.puppet.retarget import (
    BONES,
    LANDMARK_AT,
    PARENT,
    B,
    Skeleton,
    forward,
    landmarks,
)

_X, _Y, _Z = np.eye(3)

FREE = ("Hips", "Chest", "LeftUpperArm", "RightUpperArm", "LeftUpperLeg", "RightUpperLeg")
"""Bones with swing and a bounded twist step, relative to the last frame."""
TRUNK = ("Hips", "Chest")
SWING = ("Neck", "LeftShoulder", "RightShoulder")
"""Bones that swing only (absolute, from rest)."""
HINGES: dict[str, tuple[np.ndarray, str]] = {
    "LeftLowerArm": (-_Z, "elbow"), "RightLowerArm": (_Z, "elbow"),
    "LeftLowerLeg": (_X, "knee"), "RightLowerLeg": (_X, "knee"),
    "LeftFoot": (_X, "ankle"), "RightFoot": (_X, "ankle"),
}  # fmt: skip
"""Hinge bones: the axis in the parent's frame and the joint kind (its range)."""

_DIRECTION = {"Hips": _Z, "Chest": _Z, "LeftUpperArm": -_X, "RightUpperArm": _X,
              "LeftUpperLeg": -_Z, "RightUpperLeg": -_Z}
_PROBE = {"LeftLowerArm": -_X, "RightLowerArm": _X, "LeftLowerLeg": -_Z, "RightLowerLeg": -_Z,
          "LeftFoot": _Y, "RightFoot": _Y}
"""Per hinge, a direction across its axis (the bone's own at rest) to read its angle."""
_CHILD = {"LeftUpperArm": "LeftLowerArm", "RightUpperArm": "RightLowerArm",
          "LeftUpperLeg": "LeftLowerLeg", "RightUpperLeg": "RightLowerLeg"}
_DIRECTION_OF_CHILD = {"LeftLowerArm": -_X, "RightLowerArm": _X, "LeftLowerLeg": -_Z,
                       "RightLowerLeg": -_Z}
_SWING_AXES = {"Neck": (_X, _Y), "LeftShoulder": (_Y, _Z), "RightShoulder": (_Y, _Z)}


@dataclass(frozen=True)
class FitParams:
    """The fit's settings (metres per radian for the penalties: what one radian of
    change costs, compared with a landmark's distance in metres).

    Attributes:
        max_twist_step_deg: the largest twist of a free bone from one frame to the next.
        trunk_swing_step_deg, limb_swing_step_deg: the largest swing step (about each of
            the two axes across the bone) of the Hips and Chest, and of the upper arms
            and thighs. A parent's swing is a twist of a child that lies across it (the
            chest pitching turns the collar bones about themselves), so the trunk's
            steps are bounded tightly: a body does not flip over in 1/15 s.
        child_twist_step_deg, bent_deg: an upper arm or thigh bent more than ``bent_deg``
            swings at most this much per frame about the far segment's direction (which
            would turn the forearm or shin about itself).
        hinge_step_deg: the largest change of a hinge's angle from one frame to the next.
        swing_weight, twist_weight, hinge_weight: penalties on the change from the last
            frame; collar_weight: on the collar bones' swing from rest.
        elbow_deg, knee_deg, ankle_deg: hinge ranges (low, high), degrees; elbows flex
            positive (forward), knees negative (backward), ankles positive lifts the toe.
        collar_deg, neck_deg: the collar bones' and the neck's swing range from rest, about
            each of their two axes, degrees; collar_step_deg: their step per frame.
        world_twist_step_deg, world_twist_weight: a bone turning about its own direction
            (in the world) by more than this from one frame to the next is penalised,
            this many metres per radian beyond it (what candy-wraps a skinned mesh).
        trunk_weight: the head's, shoulders', hips' and torso's weight, as a multiple
            of their confidence (the limbs': 1).
        good_enough_m: a fit from the direct start whose RMS residual is below this
            is kept without trying the last frame's pose as a start.
        max_evaluations: the optimiser's limit per start.
    """

    max_twist_step_deg: float = 60.0
    trunk_swing_step_deg: float = 60.0
    limb_swing_step_deg: float = 100.0
    child_twist_step_deg: float = 90.0
    hinge_step_deg: float = 130.0
    bent_deg: float = 20.0
    swing_weight: float = 0.01
    twist_weight: float = 0.05
    hinge_weight: float = 0.01
    collar_weight: float = 0.05
    elbow_deg: tuple[float, float] = (-5.0, 160.0)
    knee_deg: tuple[float, float] = (-160.0, 5.0)
    ankle_deg: tuple[float, float] = (-70.0, 40.0)
    collar_deg: float = 25.0
    collar_step_deg: float = 25.0
    neck_deg: float = 60.0
    world_twist_step_deg: float = 45.0
    world_twist_weight: float = 3.0
    trunk_weight: float = 3.0
    good_enough_m: float = 0.01
    max_evaluations: int = 20


LIVE = FitParams(max_evaluations=8)
"""The settings for a live stream: fewer optimiser steps a start, so that a frame's fit
stays within a third of the 15 fps budget (measured: 17-28 ms mean, 24-36 ms p95 on
this project's 2-core machine, against 32-47 and 54-94 ms with the default 20)."""


def _perp(d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    a = _X if abs(d[0]) < 0.9 else _Y
    e1 = np.cross(d, a)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(d, e1)


def _skew_series(v: np.ndarray, a_of, b_of, a0: float, b0: float, eps: float) -> np.ndarray:
    """``I + a(t) K + b(t) K @ K`` for rotation vectors ``v`` (..., 3), ``K = [v]x`` and
    ``t = |v|``; the limits ``a0``, ``b0`` below ``eps``."""
    theta = np.linalg.norm(v, axis=-1)[..., None, None]
    K = np.zeros(v.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -v[..., 2], v[..., 1], -v[..., 0]
    K[..., 1, 0], K[..., 2, 0], K[..., 2, 1] = v[..., 2], -v[..., 1], v[..., 0]
    small = theta < eps
    t = np.where(small, 1.0, theta)
    a = np.where(small, a0, a_of(t))
    b = np.where(small, b0, b_of(t))
    return np.eye(3) + a * K + b * (K @ K)


def rodrigues(v: np.ndarray) -> np.ndarray:
    """(..., 3) rotation vectors -> (..., 3, 3) matrices (vectorised; exact at zero)."""
    return _skew_series(v, lambda t: np.sin(t) / t, lambda t: (1.0 - np.cos(t)) / t**2,
                        1.0, 0.5, 1e-8)


def log_rotations(R: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotations -> (..., 3) rotation vectors (vectorised; half turns get
    an axis from the matrix's symmetric part, its sign arbitrary)."""
    v = 0.5 * np.stack([R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0],
                        R[..., 1, 0] - R[..., 0, 1]], axis=-1)
    s = np.linalg.norm(v, axis=-1)
    c = np.clip((np.trace(R, axis1=-2, axis2=-1) - 1.0) / 2.0, -1.0, 1.0)
    theta = np.arctan2(s, c)
    out = np.where((s > 1e-9)[..., None], v * (theta / np.where(s > 1e-9, s, 1.0))[..., None],
                   v)
    half = (s < 1e-6) & (c < 0)
    if np.any(half):  # R = 2 a a^T - I: the axis from the largest diagonal entry
        S = 0.5 * (R[half] + np.eye(3))
        k = np.argmax(np.diagonal(S, axis1=-2, axis2=-1), axis=-1)
        a = S[np.arange(len(S)), :, k]
        a /= np.linalg.norm(a, axis=-1, keepdims=True)
        out[half] = np.pi * a
    return out


def left_jacobian(v: np.ndarray) -> np.ndarray:
    """(..., 3, 3) left Jacobians of SO(3) at rotation vectors ``v`` (..., 3): for
    ``R = exp([v]x)``, ``dR = [J dv]x R``."""
    return _skew_series(v, lambda t: (1.0 - np.cos(t)) / t**2,
                        lambda t: (t - np.sin(t)) / t**3, 0.5, 1.0 / 6.0, 1e-6)


def _penalty_rows(L: Layout, prm: FitParams) -> tuple[np.ndarray, np.ndarray]:
    """The penalties, linear in the parameters: rows ``A`` of ``A @ x - a`` (swing and
    twist steps, collar swings, hinge steps), and which parameters are hinge angles
    (their penalty is on the change from the last frame's: ``a = A @ x_prev`` there)."""
    swing_idx = np.array([[i, i + 1] for i in L.swing.values()]).ravel()
    hinge_idx = np.array(list(L.hinge.values()))
    A = np.zeros((3 * len(L.free) + len(swing_idx) + len(hinge_idx), L.n))
    r = 0
    for i in L.free.values():
        for k, wt in enumerate((prm.swing_weight, prm.swing_weight, prm.twist_weight)):
            A[r, i + k], r = wt, r + 1
    for i in swing_idx:
        A[r, i], r = prm.collar_weight, r + 1
    for i in hinge_idx:
        A[r, i], r = prm.hinge_weight, r + 1
    return A, np.isin(np.arange(L.n), hinge_idx)


def _above() -> np.ndarray:
    """(19, 19) bool: ``[a, b]`` when bone ``a`` is ``b`` or one of its ancestors."""
    out = np.eye(len(BONES), dtype=bool)
    for b in range(len(BONES)):
        q = PARENT[b]
        while q >= 0:
            out[q, b] = True
            q = PARENT[q]
    return out


def _movers() -> np.ndarray:
    """(19, 14) bool: which bones' rotations move which landmark (the torso left out:
    it is the mean of the hips and shoulders)."""
    out = np.zeros((len(BONES), len(JOINTS)), dtype=bool)
    for name, (kind, bone) in LANDMARK_AT.items():
        b = B[bone]
        chain = [b] if kind == "end" else []
        q = PARENT[b]
        while q >= 0:
            chain.append(q)
            q = PARENT[q]
        out[chain, JI[name]] = True
    return out


def _hinge_angle(R: np.ndarray, axis: np.ndarray, probe: np.ndarray) -> float:
    """Signed angle about ``axis`` that turns ``probe`` where ``R`` takes it (projected)."""
    a, b = probe - (probe @ axis) * axis, R @ probe
    b = b - (b @ axis) * axis
    return float(np.arctan2(axis @ np.cross(a, b), a @ b))


class Layout:
    """Where each degree of freedom sits in the parameter vector, and the bounds."""

    def __init__(self, prm: FitParams) -> None:
        self.root = slice(0, 3)
        k = 3
        self.free: dict[str, int] = {}
        for name in FREE:
            self.free[name], k = k, k + 3
        self.swing: dict[str, int] = {}
        for name in SWING:
            self.swing[name], k = k, k + 2
        self.hinge: dict[str, int] = {}
        for name in HINGES:
            self.hinge[name], k = k, k + 1
        self.n = k
        lo, hi = np.full(k, -np.inf), np.full(k, np.inf)
        twist = np.radians(prm.max_twist_step_deg)
        for name, i in self.free.items():
            swing = np.radians(prm.trunk_swing_step_deg if name in TRUNK
                               else prm.limb_swing_step_deg)
            lo[i:i + 3], hi[i:i + 3] = (-swing, -swing, -twist), (swing, swing, twist)
        for name, i in self.swing.items():
            r = np.radians(prm.neck_deg if name == "Neck" else prm.collar_deg)
            lo[i:i + 2], hi[i:i + 2] = -r, r
        ranges = {"elbow": prm.elbow_deg, "knee": prm.knee_deg, "ankle": prm.ankle_deg}
        for name, i in self.hinge.items():
            lo[i], hi[i] = np.radians(ranges[HINGES[name][1]])
        self.lo, self.hi = lo, hi


class Fitter:
    """Per-frame fit with the last frame's result as its state (thin: everything else
    is the pure functions of this module and of :mod:`mocap.puppet.retarget`).

    Args:
        skeleton: the rest skeleton (bone lengths from the body).
        params: the fit's settings.
    """

    def __init__(self, skeleton: Skeleton, params: FitParams | None = None) -> None:
        self.skeleton = skeleton
        self.prm = params or FitParams()
        self.layout = Layout(self.prm)
        self._free_bones = np.array([B[n] for n in FREE])
        self._penalties, self._is_hinge = _penalty_rows(self.layout, self.prm)
        self._movers = _movers()
        self._dirs = bone_directions(skeleton)
        self._above = _above()
        self._trunk4 = [JI[n] for n in ("l_hip", "r_hip", "l_shoulder", "r_shoulder")]
        self._landmark_weight = np.ones(len(JOINTS))
        self._landmark_weight[self._trunk4 + [JI["torso"], JI["head"]]] = self.prm.trunk_weight
        self.prev: np.ndarray | None = None  # (19, 3, 3) last fitted local rotations
        self.prev_root: np.ndarray | None = None
        self.prev_world: np.ndarray | None = None  # (19, 3, 3) its world rotations
        self.landmarks = np.full((len(JOINTS), 3), np.nan)  # (14, 3) at the last fit

    def reset(self) -> None:
        self.prev = self.prev_root = self.prev_world = None

    # --- parameters <-> rotations -----------------------------------------------------

    def _bases(self, ref: np.ndarray) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray]:
        """Per free bone: (3, 3) columns (across, across, along) in the parent's frame,
        and this frame's bounds (lo, hi).

        For an upper arm or thigh whose limb is bent, the first axis across is the one
        along the far segment's own direction: swinging about it turns the forearm
        (shin) about itself, so its step is bounded by ``child_twist_step_deg``."""
        prm, L = self.prm, self.layout
        lo, hi = L.lo.copy(), L.hi.copy()
        out = {}
        for name in FREE:
            b = B[name]
            d = ref[b] @ _DIRECTION[name]
            e1, e2 = _perp(d)
            child = _CHILD.get(name)
            if child is not None:
                c = ref[b] @ ref[B[child]] @ _DIRECTION_OF_CHILD[child]
                across = c - (c @ d) * d
                n = float(np.linalg.norm(across))
                if n > np.sin(np.radians(prm.bent_deg)):
                    e1 = across / n
                    e2 = np.cross(d, e1)
                    cap = np.radians(prm.child_twist_step_deg)
                    i = L.free[name]
                    lo[i], hi[i] = -cap, cap
            out[name] = np.column_stack([e1, e2, d])
        if self.prev is not None:  # collar steps
            step = np.radians(prm.collar_step_deg)
            for name, i in L.swing.items():
                if name == "Neck":
                    continue
                v = log_rotations(ref[B[name]])
                for k, a in enumerate(_SWING_AXES[name]):
                    now = float(v @ a)
                    lo[i + k] = max(L.lo[i + k], min(now - step, L.hi[i + k] - 2 * step))
                    hi[i + k] = min(L.hi[i + k], max(now + step, L.lo[i + k] + 2 * step))
        if self.prev is not None:  # hinge steps
            step = np.radians(prm.hinge_step_deg)
            for name, i in L.hinge.items():
                now = _hinge_angle(ref[B[name]], HINGES[name][0], _PROBE[name])
                lo[i] = max(L.lo[i], min(now - step, L.hi[i] - 2 * step))
                hi[i] = min(L.hi[i], max(now + step, L.lo[i] + 2 * step))
        return out, lo, hi

    def unpack(self, x: np.ndarray, ref: np.ndarray, bases: dict[str, np.ndarray]
               ) -> tuple[np.ndarray, np.ndarray]:
        """(N, n) parameters -> root (N, 3), local (N, 19, 3, 3)."""
        L = self.layout
        V = np.zeros((len(x), len(BONES), 3))
        for name, i in L.free.items():
            V[:, B[name]] = x[:, i:i + 3] @ bases[name].T
        for name, i in L.swing.items():
            a1, a2 = _SWING_AXES[name]
            V[:, B[name]] = x[:, i:i + 1] * a1 + x[:, i + 1:i + 2] * a2
        for name, i in L.hinge.items():
            V[:, B[name]] = x[:, i:i + 1] * HINGES[name][0]
        local = rodrigues(V)
        local[:, self._free_bones] = local[:, self._free_bones] @ ref[self._free_bones]
        self._V = V
        return x[:, L.root], local

    def pack(self, root: np.ndarray, local: np.ndarray, ref: np.ndarray,
             bases: dict[str, np.ndarray]) -> np.ndarray:
        """A pose (root (3,), local (19, 3, 3)) -> parameters (n,), the inverse of
        :meth:`unpack` up to what the layout cannot express (collar twist, hinge swing)."""
        L = self.layout
        x = np.zeros(L.n)
        x[L.root] = root
        for name, i in L.free.items():
            b = B[name]
            v = log_rotations(local[b] @ ref[b].T)
            x[i:i + 3] = bases[name].T @ v
        for name, i in L.swing.items():
            v = log_rotations(local[B[name]])
            a1, a2 = _SWING_AXES[name]
            x[i], x[i + 1] = v @ a1, v @ a2
        for name, i in L.hinge.items():
            x[i] = _hinge_angle(local[B[name]], HINGES[name][0], _PROBE[name])
        return x

    def _columns(self, bases: dict[str, np.ndarray]
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The rotation parameters: their columns (k,), bones (k,) and the axes (k, 3),
        in the bone's parent's frame, that each moves the bone's rotation vector along."""
        L = self.layout
        cols, bones, axes = [], [], []
        for name, i in L.free.items():
            for k in range(3):
                cols.append(i + k), bones.append(B[name]), axes.append(bases[name][:, k])
        for name, i in L.swing.items():
            for k, a in enumerate(_SWING_AXES[name]):
                cols.append(i + k), bones.append(B[name]), axes.append(a)
        for name, i in L.hinge.items():
            cols.append(i), bones.append(B[name]), axes.append(HINGES[name][0])
        return np.array(cols), np.array(bones), np.array(axes)

    # --- the fit ---------------------------------------------------------------------------

    def __call__(self, positions: np.ndarray, confidence: np.ndarray, init_root: np.ndarray,
                 init_local: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Fit one frame.

        Args:
            positions: (14, 3) float64 metres, NaN rows unknown.
            confidence: (14,) float64 in [0, 1].
            init_root, init_local: a start (the direct retargeting of this frame).
        Returns:
            root (3,) and local (19, 3, 3), the fitted pose; also kept as the state.
        """
        prm, L, sk = self.prm, self.layout, self.skeleton
        p = np.asarray(positions, dtype=np.float64)
        known = np.all(np.isfinite(p), axis=1)
        w = np.where(known, np.clip(confidence, 0.0, 1.0), 0.0) * self._landmark_weight
        w = np.sqrt(w)[:, None]
        target = np.where(known[:, None], p, 0.0)
        ref = self.prev if self.prev is not None else init_local
        bases, lo, hi = self._bases(ref)
        span = np.where(np.isfinite(hi - lo), hi - lo, 1.0)

        def clip(x: np.ndarray) -> np.ndarray:
            return np.clip(x, lo + 1e-6 * span, hi - 1e-6 * span)
        x_prev = self.pack(self.prev_root if self.prev_root is not None else init_root,
                           ref, ref, bases)
        starts = [clip(self.pack(init_root, init_local, ref, bases))]
        if self.prev is not None:
            start = x_prev.copy()
            start[L.root] = init_root
            starts.append(clip(start))

        A = self._penalties
        a = A @ np.where(self._is_hinge, x_prev, 0.0)
        wl = w[:, :, None]

        last: list = [None, None]

        def pose(x: np.ndarray):
            """FK at ``x`` (the optimiser asks for residuals then the Jacobian there)."""
            if last[0] is not None and np.array_equal(last[0], x):
                return last[1]
            root, local = self.unpack(x[None], ref, bases)
            W, P = forward(sk, root[0], local[0])
            last[0], last[1] = x.copy(), (W, P, landmarks(sk, W, P), self._V)
            return last[1]

        W_prev = self.prev_world
        tw_max, mu = np.radians(prm.world_twist_step_deg), prm.world_twist_weight

        def world_twist(W: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            """Each bone's twist step (radians about its own direction, world) since the
            last frame, and those directions (19, 3)."""
            d = W @ self._dirs[:, :, None]
            d = d[..., 0]
            if W_prev is None:
                return np.zeros(len(BONES)), d
            r = log_rotations(W @ np.swapaxes(W_prev, -1, -2))
            return np.sum(r * d, axis=1), d

        def over(tau: np.ndarray) -> np.ndarray:
            return np.sign(tau) * np.maximum(np.abs(tau) - tw_max, 0.0)

        def residuals(x: np.ndarray) -> np.ndarray:
            W, _, fk, _ = pose(x)
            tau, _ = world_twist(W)
            return np.concatenate([(w * (fk - target)).ravel(), A @ x - a, mu * over(tau)])

        cols, col_bone, col_axis = self._columns(bases)
        parent = np.array([max(PARENT[b], 0) for b in col_bone])
        col_movers = self._movers[col_bone]  # (k, 14)

        def jac(x: np.ndarray) -> np.ndarray:
            W, P, fk, V = pose(x)
            Wp = np.where((col_bone > 0)[:, None, None], W[parent], np.eye(3))
            Jl = left_jacobian(V[0, col_bone])
            omega = np.einsum("kij,kjl,kl->ki", Wp, Jl, col_axis)  # world axes (k, 3)
            d = fk[None] - P[col_bone][:, None]  # (k, 14, 3): d(point) = omega x d
            moved = np.cross(omega[:, None, :], d) * col_movers[..., None]
            Jm = np.zeros((len(JOINTS), 3, L.n))
            Jm[:, :, L.root] = np.eye(3)
            Jm[:, :, cols] = moved.transpose(1, 2, 0)
            Jm[JI["torso"]] = 0.25 * Jm[self._trunk4].sum(axis=0)
            tau, d = world_twist(W)
            Jt = np.zeros((len(BONES), L.n))
            active = np.abs(tau) > tw_max
            if active.any():  # d tau_b ~ d_b . omega_k for each rotation above bone b
                rows = (d[active] @ omega.T) * self._above[col_bone][:, active].T
                Jt[np.ix_(active, cols)] = mu * rows
            return np.concatenate([(wl * Jm).reshape(-1, L.n), A, Jt])

        best = None
        for x0 in starts:
            sol = least_squares(residuals, x0, jac=jac, bounds=(lo, hi), method="trf",
                                xtol=1e-4, ftol=1e-4, max_nfev=prm.max_evaluations)
            if best is None or sol.cost < best.cost:
                best = sol
            if best.cost <= 0.5 * prm.good_enough_m**2 * len(JOINTS):
                break  # the direct start was good: no second try
        root, local = self.unpack(best.x[None], ref, bases)
        self.prev, self.prev_root = local[0], root[0]
        W, P = forward(sk, root[0], local[0])
        self.prev_world, self.landmarks = W, landmarks(sk, W, P)
        return root[0].copy(), local[0].copy()


def fit_weights(confidence: np.ndarray | None, positions: np.ndarray) -> np.ndarray:
    """(14,) confidences: the given ones, or 1 for every finite landmark."""
    if confidence is not None:
        return np.asarray(confidence, dtype=np.float64).reshape(len(JOINTS))
    return np.all(np.isfinite(positions), axis=1).astype(np.float64)
