"""The avatar's pybullet bodies: one heavy capsule a bone, created parked far from the
pitch, colliding with the ball only (the collision groups are the world's); and
:class:`BoneStates`, the capsules at one instant as a renderer draws them.
:class:`physics.avatar.Avatar` drives them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from physics.bullet import pb
from physics.config import AvatarConfig

GROUP_BALL, GROUP_STATIC, GROUP_AVATAR = 1, 2, 4


def park_position(i: int) -> list[float]:
    """Where bone ``i`` waits, far from the pitch, while it is not posed or sleeps."""
    return [0.0, -50.0 - 2.0 * i, 5.0]


def create_bones(client: int, av: AvatarConfig, radius: np.ndarray, half: np.ndarray,
                 ball_id: int, asleep: bool) -> list[int]:
    """One capsule body a bone (``radius``, ``half`` cylinder lengths, metres), parked;
    ``asleep``: created sleeping (dormant bones: not driven until they are)."""
    ids = []
    for i in range(len(radius)):
        shape = pb.createCollisionShape(
            pb.GEOM_CAPSULE, radius=float(radius[i]), height=float(2 * half[i]),
            physicsClientId=client,
        )
        bid = pb.createMultiBody(
            baseMass=av.bone_mass, baseCollisionShapeIndex=shape,
            basePosition=park_position(i),  # parked far away until posed
            useMaximalCoordinates=True, physicsClientId=client,
        )
        pb.changeDynamics(
            bid, -1, restitution=av.restitution, lateralFriction=av.friction,
            rollingFriction=0.0, spinningFriction=0.0, linearDamping=0.0,
            angularDamping=0.0, activationState=pb.ACTIVATION_STATE_DISABLE_SLEEPING,
            physicsClientId=client,
        )
        if asleep:  # parked, not driven: asleep until it is (see physics.avatar)
            pb.changeDynamics(bid, -1, activationState=pb.ACTIVATION_STATE_SLEEP,
                              physicsClientId=client)
        pb.setCollisionFilterGroupMask(bid, -1, GROUP_AVATAR, GROUP_BALL,
                                       physicsClientId=client)
        pb.setCollisionFilterPair(bid, ball_id, -1, -1, 0, physicsClientId=client)
        ids.append(bid)
    return ids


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
