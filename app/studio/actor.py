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
SLEEVE = {"none": 0.0, "short": 0.45, "elbow": 1.0, "long": 2.0}
"""How far down the upper arm a sleeve reaches (over 1: on down the forearm)."""
SHORTS = 0.55
"""How far down the thigh shorts reach."""
HAIR_BELOW = {"none": 2.0, "short": 0.1, "long": -0.25}
"""Hair covers the head where the normal's cosine to the back-and-up axis exceeds this."""
STRIPE, CHECK = 0.055, 0.07
"""Pattern sizes on the shirt, metres."""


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


def _pattern(clothing: Clothing):
    """The shirt's albedo: plain, or a function of the vertices (bone frame, metres)."""
    base, other = np.asarray(clothing.shirt), np.asarray(clothing.pattern_colour)
    if clothing.pattern == "plain":
        return clothing.shirt
    if clothing.pattern == "stripes":
        def colour(normals, verts):
            on = np.floor(verts[:, 1] / STRIPE) % 2 == 1
            return np.where(on[:, None], other, base)
    else:
        def colour(normals, verts):
            cells = np.floor(verts / CHECK).sum(axis=1) % 2 == 1
            return np.where(cells[:, None], other, base)
    return colour


def build_actor(skeleton: Skeleton, clothing: Clothing) -> ActorMesh:
    """The actor mesh for ``skeleton`` wearing ``clothing``."""
    body = skeleton.body
    g = body.height / 1.70
    r = g * clothing.girth  # girths (radii, trunk depth and flesh); lengths keep g
    shirt = _pattern(clothing)
    fine = 3 if clothing.pattern != "plain" else 1  # rings enough to carry a pattern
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
        superellipsoid([0.0, 0.035 * g, 0.0], [0.105 * r, 0.115 * g, hw + 0.075 * r], 0.75, 0.7),
    )
    add(
        "chest",
        shirt,
        superellipsoid([0.0, -0.03 * g, 0.0], [0.097 * r, 0.14 * g, hw + 0.05 * r], 0.9, 0.75,
                       rings=12 * fine),
    )
    add(
        "chest",
        shirt,
        superellipsoid(
            [-0.005 * g, 0.42 * up, 0.0],
            [0.108 * r, 0.62 * up, sw - 0.025 * g],
            0.7,
            0.65,
            n=24 * fine,
            rings=14 * fine,
            taper=0.12,
        ),
    )
    # Neck and head (hair on the crown and the back).
    head = body.head_size
    top = body.head_top_above_shoulders
    add(
        "neck",
        clothing.skin,
        capsule([0, -0.03 * g, 0], [0.01, top - 0.75 * head, 0], R_NECK * r, 0.9 * R_NECK * r),
    )
    hair_dir = np.array([-0.45, 0.89, 0.0])
    hair_below = HAIR_BELOW[clothing.hair_style]

    def head_colour(normals: np.ndarray, verts: np.ndarray) -> np.ndarray:
        hair = (normals @ hair_dir) > hair_below
        return np.where(hair[:, None], clothing.hair, clothing.skin)

    if clothing.hair_style == "long":  # hair down the back of the neck to the shoulders
        add(
            "neck",
            clothing.hair,
            superellipsoid([HEAD_FORWARD - 0.06 * g, top - head, 0.0],
                           [0.05 * g, 0.45 * head, 0.07 * g], 0.8, 0.8, n=14, rings=8),
        )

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
        # Arms: a sleeve over the upper arm (to the elbow, shorter, none, or on down
        # the forearm), skin below it and a mitten hand.
        sleeve = SLEEVE[clothing.sleeves]
        arm_colour = clothing.skin if sleeve == 0.0 else shirt
        for colour, (a, b) in _split(0.0, body.upper_arm, min(sleeve, 1.0), arm_colour,
                                     clothing.skin):
            ra, rb = (_radius(R_SHOULDER * r, R_ELBOW * r, x / body.upper_arm) for x in (a, b))
            add(f"{side}_shoulder", colour, capsule([0, 0 - a, 0], [0, -b, 0], ra, rb))
        add(f"{side}_elbow", shirt if sleeve > 1.0 else clothing.skin,
            capsule([0, 0, 0], wrist, R_ELBOW * r, R_WRIST * r))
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
        # Legs (trousers, or shorts over bare knees and shins) and shoes.
        leg = 1.0 if clothing.legs == "trousers" else SHORTS
        for colour, (a, b) in _split(0.0, body.thigh, leg, clothing.trousers, clothing.skin):
            ra, rb = (_radius(R_HIP * r, R_KNEE * r, x / body.thigh) for x in (a, b))
            add(f"{side}_hip", colour,
                capsule([0, 0 - a, 0], [0, -b, 0], ra, rb, n=16, cap_rings=4))
        add(
            f"{side}_knee",
            clothing.trousers if leg == 1.0 else clothing.skin,
            capsule([0, 0, 0], [0, -body.lower_leg, 0], R_KNEE * r, R_ANKLE * r, n=14),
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


def _radius(r0: float, r1: float, f: float) -> float:
    """The radius a share ``f`` along a taper from ``r0`` to ``r1`` (exactly the ends at
    0 and 1)."""
    return r0 if f == 0.0 else r1 if f == 1.0 else r0 + f * (r1 - r0)


def _split(a: float, b: float, share: float, upper, lower):
    """A segment from ``a`` to ``b`` (metres down the bone) in ``upper``'s colour for
    its first ``share`` and ``lower``'s for the rest: [(colour, (start, end))]."""
    if share >= 1.0:
        return [(upper, (a, b))]
    if share <= 0.0:
        return [(lower, (a, b))]
    m = a + share * (b - a)
    return [(upper, (a, m)), (lower, (m, b))]


def _assemble(parts) -> ActorMesh:
    verts, tris, offset = [], [], 0
    for bone, colour, (v, t) in parts:
        n = vertex_normals(v, t)
        albedo = colour(n, v) if callable(colour) else np.broadcast_to(colour, v.shape)
        verts.append(np.concatenate([v, n, albedo, np.full((len(v), 1), bone)], axis=1))
        tris.append(t + offset)
        offset += len(v)
    return ActorMesh(
        vertices=np.ascontiguousarray(np.concatenate(verts), dtype=np.float32),
        triangles=np.ascontiguousarray(np.concatenate(tris), dtype=np.int32),
    )
