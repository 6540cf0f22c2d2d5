"""How usable a retargeted motion is in a skinned avatar: twist steps and landmark fit.

Landmark checks cannot see a bone that spins about its own axis between two frames
(the skin candy-wraps while every joint stays put), so :func:`twist_excess` measures it
from the rotations: per (bone, frame), the angle of the bone's world rotation step less
the angle its direction moved. :func:`consistent_landmarks` says which landmarks of a
recording keep the body's lengths, where the skeleton can be asked to meet them.
"""

from __future__ import annotations

import numpy as np

from mocap.model.body import Body
from mocap.model.pose import J
from mocap.puppet.retarget import BONES, PARENT, Motion, Skeleton, forward, landmarks


def bone_directions(skeleton: Skeleton) -> np.ndarray:
    """(19, 3) unit vectors, each bone's direction in its own rest frame: towards its
    first child's joint or its end site; the Hips' is up (towards the spine)."""
    out = np.zeros((len(BONES), 3))
    for b, name in enumerate(BONES):
        kids = [c for c, p in enumerate(PARENT) if p == b]
        v = skeleton.offsets[kids[0]] if kids else skeleton.ends[name]
        if b == 0:
            v = np.array([0.0, 0.0, 1.0])
        out[b] = v / np.linalg.norm(v)
    return out


def _angle(cos: np.ndarray) -> np.ndarray:
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def twist_excess(skeleton: Skeleton, motion: Motion) -> np.ndarray:
    """(F - 1, 19) degrees: per frame step and bone, the angle of the world rotation's
    step less the angle the bone's direction moved (0 for a pure swing; a bone that
    spins half a turn about itself while barely moving gives about 180)."""
    W, _ = forward(skeleton, motion.root, motion.local)
    rel = np.einsum("fbji,fbjk->fbik", W[:-1], W[1:])  # W_prev^T @ W_next
    rot = _angle((np.trace(rel, axis1=-2, axis2=-1) - 1.0) / 2.0)
    d = np.einsum("fbij,bj->fbi", W, bone_directions(skeleton))
    move = _angle(np.sum(d[:-1] * d[1:], axis=-1))
    return rot - move


_CHAINS = (("l_shoulder", "l_elbow", "upper_arm"), ("l_elbow", "l_hand", "forearm"),
           ("r_shoulder", "r_elbow", "upper_arm"), ("r_elbow", "r_hand", "forearm"),
           ("l_hip", "l_knee", "thigh"), ("l_knee", "l_foot", "shank"),
           ("r_hip", "r_knee", "thigh"), ("r_knee", "r_foot", "shank"))


def consistent_landmarks(positions: np.ndarray, body: Body, tol: float = 0.02) -> np.ndarray:
    """(F, 14) bool: the landmarks whose chain from the trunk keeps the body's lengths
    within ``tol`` metres (shoulder and hip widths, mid-shoulder to head top, and each
    limb segment); NaN landmarks are never consistent.

    Args:
        positions: (F, 14, 3) float64, metres.
    """
    p = np.asarray(positions, dtype=np.float64)

    def keeps(a, b, length) -> np.ndarray:
        d = np.linalg.norm(p[:, J[a]] - p[:, J[b]], axis=-1)
        return np.abs(d - length) <= tol  # NaN compares False

    ok = np.zeros(p.shape[:2], dtype=bool)
    sh, hp = keeps("l_shoulder", "r_shoulder", body.shoulder_width), keeps(
        "l_hip", "r_hip", body.hip_width)
    trunk = sh & hp & np.all(np.isfinite(p[:, J["torso"]]), axis=-1)
    for n in ("l_shoulder", "r_shoulder", "l_hip", "r_hip", "torso"):
        ok[:, J[n]] = trunk
    mid_sh = 0.5 * (p[:, J["l_shoulder"]] + p[:, J["r_shoulder"]])
    head = np.linalg.norm(p[:, J["head"]] - mid_sh, axis=-1)
    ok[:, J["head"]] = sh & (np.abs(head - body.head_top_above_shoulders) <= tol)
    for a, b, attr in _CHAINS:
        ok[:, J[b]] = ok[:, J[a]] & keeps(a, b, getattr(body, attr))
    return ok


def fit_distance(skeleton: Skeleton, motion: Motion, positions: np.ndarray) -> np.ndarray:
    """(F, 14) float64 metres: |FK landmark - input landmark| (NaN where the input is)."""
    W, P = forward(skeleton, motion.root, motion.local)
    return np.linalg.norm(landmarks(skeleton, W, P) - positions, axis=-1)
