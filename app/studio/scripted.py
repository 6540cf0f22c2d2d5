"""Scripted motions: the paper's initial pose and its ``sweep`` test.

Both are built as :class:`~app.studio.motion.Clip` keys from joint angles, so they
play, blend and stand on the floor exactly like the motion-capture clips. Bone frames:
x forward, y up, z the subject's right (``app/studio/skeleton.py``); a rotation about
bone x by ``-a`` swings the right arm or leg outwards, by ``+a`` the left.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from app.studio.motion import Clip, stand_on_floor
from app.studio.skeleton import FACING_Y, B, Skeleton

ARM_SPREAD_DEG = 55.0
"""Initial pose: each arm raised sideways this far from hanging (35 deg below level)."""
ARM_FORWARD_DEG = 8.0
"""Initial pose: arms brought this far forward of the frontal plane."""
ELBOW_DEG = 10.0
"""Initial pose: a slight bend of the elbows."""
LEG_SPREAD_DEG = 7.0
"""Initial pose: each leg out sideways (feet about 0.4 m apart), soles kept flat."""

SWEEP_SECONDS = 4.0
SWEEP_RAISE_DEG = 72.0
"""During the sweep the left arm rises to this far from hanging."""
SWEEP_ACROSS_DEG = 118.0
"""...and swings this far about the vertical, from the side to across the front."""
SWEEP_ELBOW_DEG = 55.0
"""...with the elbow bending to this, so the hand passes in front of the torso."""


def _rx(deg: float) -> Rotation:
    return Rotation.from_rotvec([np.radians(deg), 0.0, 0.0])


def _ry(deg: float) -> Rotation:
    return Rotation.from_rotvec([0.0, np.radians(deg), 0.0])


def _rz(deg: float) -> Rotation:
    return Rotation.from_rotvec([0.0, 0.0, np.radians(deg)])


def initial_rotations() -> list[Rotation]:
    """The 13 rotations of the initial pose, facing +Y (see module docstring)."""
    rots = [Rotation.identity() for _ in range(13)]
    rots[B["root"]] = Rotation.from_matrix(FACING_Y)
    for side, s in (("r", -1.0), ("l", 1.0)):
        rots[B[f"{side}_hip"]] = _rx(s * LEG_SPREAD_DEG)
        rots[B[f"{side}_ankle"]] = _rx(-s * LEG_SPREAD_DEG)
        # forward flexion (about z, bringing the arm ahead) after the sideways raise
        rots[B[f"{side}_shoulder"]] = _rz(ARM_FORWARD_DEG) * _rx(s * ARM_SPREAD_DEG)
        rots[B[f"{side}_elbow"]] = _rz(ELBOW_DEG)
    return rots


def _clip(name: str, times: np.ndarray, rots: list[list[Rotation]], loop: bool, sk) -> Clip:
    quats = np.stack([Rotation.concatenate(r).as_quat() for r in rots])
    root = np.zeros((len(times), 3))
    return stand_on_floor(Clip(name, times, root, quats, loop), sk)


def initial_clip(skeleton: Skeleton) -> Clip:
    """The paper's initial pose: arms spread, legs a little apart, facing +Y; still."""
    r = initial_rotations()
    return _clip("initial", np.array([0.0, 1.0]), [r, r], False, skeleton)


def sweep_clip(skeleton: Skeleton, fps: float = 30.0) -> Clip:
    """The paper's test: from the initial pose the left hand sweeps in an arc from the
    side across the front of the torso and back, over :data:`SWEEP_SECONDS`; loops."""
    n = int(round(SWEEP_SECONDS * fps))
    times = np.linspace(0.0, SWEEP_SECONDS, n + 1)
    keys = []
    for t in times:
        p = 0.5 - 0.5 * np.cos(2.0 * np.pi * t / SWEEP_SECONDS)  # 0 -> 1 -> 0
        r = initial_rotations()
        raise_deg = ARM_SPREAD_DEG + p * (SWEEP_RAISE_DEG - ARM_SPREAD_DEG)
        fwd = (1.0 - p) * ARM_FORWARD_DEG
        r[B["l_shoulder"]] = _ry(-p * SWEEP_ACROSS_DEG) * _rz(fwd) * _rx(raise_deg)
        r[B["l_elbow"]] = _rz(ELBOW_DEG + p * (SWEEP_ELBOW_DEG - ELBOW_DEG))
        keys.append(r)
    return _clip("sweep", times, keys, True, skeleton)
