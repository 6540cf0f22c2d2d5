"""The actor's skeleton: DeepMimic's joint tree with the bone lengths of a :class:`Body`.

Bone frames follow DeepMimic's humanoid (``pybullet_data/humanoid/humanoid.urdf``): in
each bone's own frame x points forward, y up and z to the subject's right, and at rest
(all joint rotations identity) the person stands straight with arms hanging down. The
13 bones, in DeepMimic's order (a motion frame holds one rotation for each):

    0 root (pelvis, at mid-hip)  1 chest  2 neck (carries the head)
    3 r_hip  4 r_knee  5 r_ankle  6 r_shoulder  7 r_elbow (carries the hand)
    8 l_hip  9 l_knee 10 l_ankle 11 l_shoulder 12 l_elbow

A bone's world frame is ``W_child = W_parent @ R_joint`` placed at
``P_child = P_parent + W_parent @ offset``; the root's rotation maps the bone frame to
the world (Z up), so ``bone_to_world`` facing +Y is :data:`FACING_Y`.

Lengths are the body file's exactly: ``|shoulder - elbow| = upper_arm``, ``|elbow -
hand tip| = forearm`` (the wrist is rigid), ``|hip - knee| = thigh``, ``|knee - ankle|
= lower_leg``, the ankle ``ankle_height`` above the sole, shoulders ``2 *
shoulder_height`` above mid-hip, and the head top at ``height`` when standing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from mocap.model import JOINTS, Body

BONES = (
    "root",
    "chest",
    "neck",
    "r_hip",
    "r_knee",
    "r_ankle",
    "r_shoulder",
    "r_elbow",
    "l_hip",
    "l_knee",
    "l_ankle",
    "l_shoulder",
    "l_elbow",
)
B = {name: i for i, name in enumerate(BONES)}
PARENT = (-1, 0, 1, 0, 3, 4, 1, 6, 0, 8, 9, 1, 11)

FACING_Y = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
"""Bone frame (x forward, y up, z right) -> world for a person facing +Y, Z up."""

CHEST_FRACTION = 0.49
"""Chest joint height above mid-hip as a fraction of mid-hip to mid-shoulder (DeepMimic:
0.2362 of 0.4797 m)."""

HEEL_FRACTION = 0.25
"""The share of the foot's length behind the ankle joint."""

TOE_HEIGHT = 0.025
"""The toe tip (the shoe's front-most point) above the sole, metres."""

HEAD_FORWARD = 0.015
"""The head's centre (and crown) in front of the neck joint, metres."""


@dataclass(frozen=True)
class Skeleton:
    """Bone offsets and end points for one body.

    Attributes:
        body: the dimensions it was built from.
        offsets: (13, 3) float64, metres, each bone's joint in its parent's frame.
        head_top, hand_tip, toe_tip: (3,) float64, metres, in the neck, elbow and
            ankle frames (right side; the left mirrors z).
        heel: (3,) float64, the bottom of the heel in the ankle frame.
    """

    body: Body
    offsets: np.ndarray
    head_top: np.ndarray
    hand_tip: np.ndarray
    toe_tip: np.ndarray
    heel: np.ndarray
    toe_sole: np.ndarray

    @classmethod
    def from_body(cls, body: Body) -> Skeleton:
        torso = 2.0 * body.shoulder_height
        chest = CHEST_FRACTION * torso
        up = torso - chest
        sw, hw = body.shoulder_width / 2.0, body.hip_width / 2.0
        off = np.zeros((13, 3))
        off[B["chest"]] = (0, chest, 0)
        off[B["neck"]] = (0, up, 0)
        for side, s in (("r", 1.0), ("l", -1.0)):
            off[B[f"{side}_hip"]] = (0, 0, s * hw)
            off[B[f"{side}_knee"]] = (0, -body.thigh, 0)
            off[B[f"{side}_ankle"]] = (0, -body.lower_leg, 0)
            off[B[f"{side}_shoulder"]] = (0, up, s * sw)
            off[B[f"{side}_elbow"]] = (0, -body.upper_arm, 0)
        toe_fwd = (1.0 - HEEL_FRACTION) * body.foot
        heel_back = HEEL_FRACTION * body.foot
        return cls(
            body=body,
            offsets=off,
            head_top=np.array([HEAD_FORWARD, body.head_top_above_shoulders, 0.0]),
            hand_tip=np.array([0.0, -body.forearm, 0.0]),
            toe_tip=np.array([toe_fwd, -body.ankle_height + TOE_HEIGHT, 0.0]),
            heel=np.array([-heel_back, -body.ankle_height, 0.0]),
            toe_sole=np.array([toe_fwd, -body.ankle_height, 0.0]),
        )

    @property
    def wrist(self) -> np.ndarray:
        """(3,) the wrist in the elbow frame (where the hand begins)."""
        return np.array([0.0, -(self.body.forearm - self.body.hand), 0.0])

    def forward(self, root: np.ndarray, rots: Rotation) -> tuple[np.ndarray, np.ndarray]:
        """Forward kinematics for one frame or a batch.

        Args:
            root: (3,) or (F, 3) float64, the root (mid-hip) position, metres, world.
            rots: Rotation of length 13 or F * 13 (frame-major): the root's bone ->
                world rotation, then the 12 joints' local rotations in :data:`BONES`
                order.
        Returns:
            W (..., 13, 3, 3) float64 bone -> world rotations and P (..., 13, 3)
            float64 joint positions, metres, world frame; ``...`` is () or (F,).
        """
        root = np.asarray(root, dtype=np.float64)
        single = root.ndim == 1
        root = root.reshape(-1, 3)
        local = rots.as_matrix().reshape(len(root), 13, 3, 3)
        W = np.empty_like(local)
        P = np.empty((len(root), 13, 3))
        W[:, 0], P[:, 0] = local[:, 0], root
        for b in range(1, 13):
            p = PARENT[b]
            W[:, b] = W[:, p] @ local[:, b]
            P[:, b] = P[:, p] + W[:, p] @ self.offsets[b]
        return (W[0], P[0]) if single else (W, P)

    def landmarks(self, W: np.ndarray, P: np.ndarray) -> np.ndarray:
        """The 14 kickcap landmarks (docs/design.md section 3) from bone frames.

        Args:
            W: (..., 13, 3, 3), P: (..., 13, 3) from :meth:`forward`.
        Returns:
            (..., 14, 3) float64, metres, world frame, rows in ``JOINTS`` order.
        """
        mirror = np.array([1.0, 1.0, -1.0])

        def at(bone: str, local: np.ndarray) -> np.ndarray:
            b = B[bone]
            return P[..., b, :] + W[..., b, :, :] @ local

        out = {
            "head": at("neck", self.head_top),
            "l_shoulder": P[..., B["l_shoulder"], :],
            "r_shoulder": P[..., B["r_shoulder"], :],
            "l_elbow": P[..., B["l_elbow"], :],
            "r_elbow": P[..., B["r_elbow"], :],
            "l_hand": at("l_elbow", self.hand_tip * mirror),
            "r_hand": at("r_elbow", self.hand_tip),
            "l_hip": P[..., B["l_hip"], :],
            "r_hip": P[..., B["r_hip"], :],
            "l_knee": P[..., B["l_knee"], :],
            "r_knee": P[..., B["r_knee"], :],
            "l_foot": at("l_ankle", self.toe_tip * mirror),
            "r_foot": at("r_ankle", self.toe_tip),
        }
        mid_hip = 0.5 * (out["l_hip"] + out["r_hip"])
        mid_sh = 0.5 * (out["l_shoulder"] + out["r_shoulder"])
        out["torso"] = 0.5 * (mid_hip + mid_sh)
        return np.stack([out[name] for name in JOINTS], axis=-2)

    def lowest(self, W: np.ndarray, P: np.ndarray) -> np.ndarray:
        """(...,) float64, metres: the lowest point of the body that can touch the floor.

        The soles (heel and toe of each shoe), the knees' and pelvis' surfaces and the
        hand tips; used to stand a motion on the floor.
        """
        mirror = np.array([1.0, 1.0, -1.0])
        z = []
        for side, m in (("r", np.ones(3)), ("l", mirror)):
            a = B[f"{side}_ankle"]
            for local in (self.heel, self.toe_sole):
                z.append((P[..., a, :] + W[..., a, :, :] @ (local * m))[..., 2])
            z.append(P[..., B[f"{side}_knee"], 2] - 0.055)
            e = B[f"{side}_elbow"]
            z.append((P[..., e, :] + W[..., e, :, :] @ (self.hand_tip * m))[..., 2])
        z.append(P[..., 0, 2] - 0.1)
        return np.min(np.stack(z), axis=0)
