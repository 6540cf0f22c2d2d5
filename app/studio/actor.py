"""The actor's body surface: a closed, human-like mesh rigged to the skeleton.

Each part is a closed superellipsoid or tapered capsule fixed in one bone's frame
(x forward, y up, z right; ``app/studio/skeleton.py``); neighbouring parts share their
joint spheres (shoulder, elbow, wrist, hip, knee, ankle) so that the union is one
closed surface that bends at the joints without cracks. Sizes follow the body file:
lengths exactly, girths scaled with ``height / 1.70``. The ground-truth end points lie
on the surface: the crown on top of the head, the hand tip at the end of the hand, the
toe tip at the front of the shoe.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.studio.scene import Clothing
from app.studio.shapes import capsule, superellipsoid, vertex_normals
from app.studio.skeleton import CHEST_FRACTION, HEAD_FORWARD, TOE_HEIGHT, B, Skeleton

# Girths (metres) of a 1.70 m adult; scaled with height.
R_SHOULDER, R_ELBOW, R_WRIST = 0.052, 0.041, 0.030
R_HIP, R_KNEE, R_ANKLE = 0.082, 0.056, 0.040
R_NECK = 0.052
HAND_WIDTH, HAND_THICK = 0.088, 0.032
SHOE_WIDTH = 0.092


@dataclass(frozen=True, eq=False)
class ActorMesh:
    """Vertices in their bones' frames.

    Attributes:
        vertices: (N, 10) float32 per vertex: position (3, metres, bone frame), normal
            (3, bone frame), albedo (3, RGB in [0, 1]), bone index (1, as a float).
        triangles: (M, 3) int32, counter-clockwise seen from outside.
    """

    vertices: np.ndarray
    triangles: np.ndarray

    def world(self, W: np.ndarray, P: np.ndarray) -> np.ndarray:
        """(N, 3) float64 vertex positions, metres, world, for bone frames from FK."""
        bone = self.vertices[:, 9].astype(int)
        local = self.vertices[:, :3].astype(np.float64)
        return np.einsum("nij,nj->ni", W[bone], local) + P[bone]


def build_actor(skeleton: Skeleton, clothing: Clothing) -> ActorMesh:
    """The actor mesh for ``skeleton`` wearing ``clothing``."""
    body = skeleton.body
    g = body.height / 1.70
    torso = 2.0 * body.shoulder_height
    chest_y = CHEST_FRACTION * torso
    up = torso - chest_y  # chest joint to shoulder line
    sw, hw = body.shoulder_width / 2.0, body.hip_width / 2.0
    parts: list[tuple[int, tuple, object]] = []  # (bone, colour or fn(normals), mesh)

    def add(bone: str, colour, mesh) -> None:
        parts.append((B[bone], colour, mesh))

    # Trunk: pelvis on the root; abdomen and a chest widening to the shoulders on the
    # chest bone.
    add(
        "root",
        clothing.trousers,
        superellipsoid([0.0, 0.035 * g, 0.0], [0.105 * g, 0.115 * g, hw + 0.075 * g], 0.75, 0.7),
    )
    add(
        "chest",
        clothing.shirt,
        superellipsoid([0.0, -0.03 * g, 0.0], [0.097 * g, 0.14 * g, hw + 0.05 * g], 0.9, 0.75),
    )
    add(
        "chest",
        clothing.shirt,
        superellipsoid(
            [-0.005 * g, 0.42 * up, 0.0],
            [0.108 * g, 0.62 * up, sw - 0.025 * g],
            0.7,
            0.65,
            n=24,
            rings=14,
            taper=0.12,
        ),
    )
    # Neck and head (hair on the crown and the back).
    head = body.head_size
    top = body.head_top_above_shoulders
    add(
        "neck",
        clothing.skin,
        capsule([0, -0.03 * g, 0], [0.01, top - 0.75 * head, 0], R_NECK * g, 0.9 * R_NECK * g),
    )
    hair_dir = np.array([-0.45, 0.89, 0.0])

    def head_colour(normals: np.ndarray) -> np.ndarray:
        hair = (normals @ hair_dir) > 0.1
        return np.where(hair[:, None], clothing.hair, clothing.skin)

    add(
        "neck",
        head_colour,
        superellipsoid(
            [HEAD_FORWARD, top - head / 2, 0.0],
            [0.1 * g, head / 2, 0.078 * g],
            0.9,
            0.9,
            n=18,
            rings=12,
        ),
    )
    wrist = skeleton.wrist
    for side in ("r", "l"):
        # Arms: shirt sleeve over the upper arm, skin forearm and a mitten hand.
        add(
            f"{side}_shoulder",
            clothing.shirt,
            capsule([0, 0, 0], [0, -body.upper_arm, 0], R_SHOULDER * g, R_ELBOW * g),
        )
        add(f"{side}_elbow", clothing.skin, capsule([0, 0, 0], wrist, R_ELBOW * g, R_WRIST * g))
        add(
            f"{side}_elbow",
            clothing.skin,
            superellipsoid(
                [0.0, -body.forearm + body.hand / 2, 0.0],
                [HAND_WIDTH / 2 * g, body.hand / 2, HAND_THICK / 2 * g],
                0.8,
                0.6,
                n=12,
                rings=8,
            ),
        )
        # Legs and shoes.
        add(
            f"{side}_hip",
            clothing.trousers,
            capsule([0, 0, 0], [0, -body.thigh, 0], R_HIP * g, R_KNEE * g, n=16, cap_rings=4),
        )
        add(
            f"{side}_knee",
            clothing.trousers,
            capsule([0, 0, 0], [0, -body.lower_leg, 0], R_KNEE * g, R_ANKLE * g, n=14),
        )
        toe, heel = skeleton.toe_tip, skeleton.heel
        length = toe[0] - heel[0]
        add(
            f"{side}_ankle",
            clothing.shoes,
            superellipsoid(
                [0.5 * (toe[0] + heel[0]), toe[1], 0.0],
                [0.5 * length, TOE_HEIGHT, SHOE_WIDTH / 2 * g],
                0.5,
                0.6,
                n=14,
                rings=8,
            ),
        )
        add(
            f"{side}_ankle",
            clothing.shoes,
            superellipsoid(
                [heel[0] + 0.3 * length, heel[1] + 0.55 * body.ankle_height, 0.0],
                [0.3 * length, 0.55 * body.ankle_height, SHOE_WIDTH / 2 * g * 0.95],
                0.6,
                0.7,
                n=12,
                rings=6,
            ),
        )
    return _assemble(parts)


def _assemble(parts) -> ActorMesh:
    verts, tris, offset = [], [], 0
    for bone, colour, (v, t) in parts:
        n = vertex_normals(v, t)
        albedo = colour(n) if callable(colour) else np.broadcast_to(colour, v.shape)
        verts.append(np.concatenate([v, n, albedo, np.full((len(v), 1), bone)], axis=1))
        tris.append(t + offset)
        offset += len(v)
    return ActorMesh(
        vertices=np.ascontiguousarray(np.concatenate(verts), dtype=np.float32),
        triangles=np.ascontiguousarray(np.concatenate(tris), dtype=np.int32),
    )
