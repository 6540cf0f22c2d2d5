"""Truth-like landmark recordings for the retargeting and BVH tests (seeded).

Built directly from the body's dimensions with their own geometry (independent of
``mocap.puppet.retarget``), the way the virtual studio's actor is: a pelvis, a chest joint at
0.49 of the trunk that bends and twists, shoulders and neck at mid-shoulder, arms
and legs at varied angles, an ankle whose angle changes the knee-to-toe distance.
Segment lengths equal the body's: |shoulder - elbow| = upper_arm, |elbow - hand tip| =
forearm, |hip - knee| = thigh, |knee - ankle| = lower_leg, the shoulders and hips
``shoulder_width`` and ``hip_width`` apart, mid-hip to chest to mid-shoulder
``2 * shoulder_height``, the head top ``head_top_above_shoulders`` above mid-shoulder,
and the torso the midpoint of mid-hip and mid-shoulder.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from mocap.model import JOINTS, Body, J

CHEST = 0.49


def _rot(rng, deg: float) -> np.ndarray:
    """A random rotation of at most ``deg`` degrees about a random axis."""
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    return Rotation.from_rotvec(axis * np.radians(rng.uniform(0, deg))).as_matrix()


def _rx(deg):
    return Rotation.from_euler("x", deg, degrees=True).as_matrix()


def _rz(deg):
    return Rotation.from_euler("z", deg, degrees=True).as_matrix()


def truth_pose(body: Body, rng: np.random.Generator) -> np.ndarray:
    """(14, 3) float64 landmarks, metres, world (Z up), one random plausible pose."""
    p = np.zeros((len(JOINTS), 3))
    hip = np.array([rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(0.7, 1.0)])
    pelvis = _rz(rng.uniform(-180, 180)) @ _rot(rng, 25)
    x, z = pelvis[:, 0], pelvis[:, 2]
    hw, sw = body.hip_width / 2, body.shoulder_width / 2
    trunk = 2 * body.shoulder_height
    chest_at = hip + CHEST * trunk * z
    chest = pelvis @ _rot(rng, 40)
    mid_sh = chest_at + (1 - CHEST) * trunk * chest[:, 2]
    neck = chest @ _rot(rng, 35)
    p[J["head"]] = mid_sh + body.head_top_above_shoulders * neck[:, 2]
    p[J["torso"]] = 0.5 * (hip + mid_sh)
    for tag, s in (("l", -1.0), ("r", 1.0)):
        p[J[f"{tag}_hip"]] = hip + s * hw * x
        sh = mid_sh + s * sw * chest[:, 0]
        p[J[f"{tag}_shoulder"]] = sh
        # arm: any direction for the upper arm, elbow flexion 0..150 deg in a random plane
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        b = np.cross(u, rng.normal(size=3))
        b /= np.linalg.norm(b)
        flex = np.radians(rng.uniform(0, 150))
        elbow = sh + body.upper_arm * u
        p[J[f"{tag}_elbow"]] = elbow
        p[J[f"{tag}_hand"]] = elbow + body.forearm * (np.cos(flex) * u + np.sin(flex) * b)
        # leg: leg frame (x right, y forward, z up) from the pelvis; hip flexion,
        # abduction, rotation; knee flexion; ankle angle in the leg's sagittal plane
        leg = (pelvis @ _rz(s * rng.uniform(-15, 35)) @ _rx(rng.uniform(-30, 100))
               @ Rotation.from_euler("y", s * rng.uniform(-10, 25), degrees=True).as_matrix())
        knee = p[J[f"{tag}_hip"]] + body.thigh * (leg @ [0, 0, -1.0])
        shin = leg @ _rx(-rng.uniform(0, 130))
        ankle = knee + body.lower_leg * (shin @ [0, 0, -1.0])
        toe = shin @ _rx(rng.uniform(-35, 25)) @ [0, 0.75 * body.foot, -0.055]
        p[J[f"{tag}_knee"]] = knee
        p[J[f"{tag}_foot"]] = ankle + toe
    return p


def truth_recording(body: Body, frames: int, seed: int = 0) -> np.ndarray:
    """(F, 14, 3) float64: independent random poses, one per frame (seeded).

    No temporal coherence on purpose: every frame must come back on its own.
    """
    rng = np.random.default_rng(seed)
    return np.stack([truth_pose(body, rng) for _ in range(frames)])
