"""From the 14 landmarks to the avatar's capsule bones, and in between frames (pure).

The Pose gives joint centres and three tips (head top, hand tips, toe tips); the
avatar is 12 capsules between them. There is no ankle landmark: the ankle is placed
on the triangle knee - ankle - toe from the body's lower leg and foot lengths, on the
side of the knee-toe line behind the shin (see :func:`ankles`).

Between two 15 fps frames the pose is interpolated *hierarchically*: each landmark
rotates about its parent (the torso point, then hips and shoulders, then knees and
elbows), with its distance from the parent lerped. A swinging foot therefore follows
an arc: a foot at 16 m/s moves 1.07 m in one frame, and the straight chord of that
60-degree arc of a 0.9 m leg passes 12 cm above the arc's lowest point - above a ball.

All arrays are float64, metres, world frame; NaN marks what is unknown.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mocap.model import JOINTS, Body, J

# Extra points derived from the landmarks, appended after the 14 JOINTS rows.
EXTRA = ("mid_hip", "mid_shoulder", "l_ankle", "r_ankle")
POINTS = JOINTS + EXTRA
P = {name: i for i, name in enumerate(POINTS)}

PARENT = {
    "torso": None,
    "head": "torso",
    "l_shoulder": "torso",
    "r_shoulder": "torso",
    "l_hip": "torso",
    "r_hip": "torso",
    "l_elbow": "l_shoulder",
    "r_elbow": "r_shoulder",
    "l_knee": "l_hip",
    "r_knee": "r_hip",
    "l_hand": "l_elbow",
    "r_hand": "r_elbow",
    "l_foot": "l_knee",
    "r_foot": "r_knee",
}
"""The interpolation tree over the landmarks (the torso point is its root)."""

_LEVELS = (
    ("head", "l_shoulder", "r_shoulder", "l_hip", "r_hip"),
    ("l_elbow", "r_elbow", "l_knee", "r_knee"),
    ("l_hand", "r_hand", "l_foot", "r_foot"),
)


@dataclass(frozen=True)
class BoneSpec:
    """One capsule: from point ``a`` to point ``b`` (names in :data:`POINTS`).

    ``anchor`` is ``"joint"`` when both ends are joint centres (the capsule's end
    spheres are centred on them) or ``"tip"`` when ``b`` is a surface tip (the end
    sphere touches it). ``needs`` are the landmarks that must be known.
    """

    name: str
    kind: str
    a: str
    b: str
    anchor: str
    needs: tuple[str, ...]


def _limbs(side: str) -> tuple[BoneSpec, ...]:
    s = side
    return (
        BoneSpec(f"{s}_upper_arm", "upper_arm", f"{s}_shoulder", f"{s}_elbow", "joint",
                 (f"{s}_shoulder", f"{s}_elbow")),
        BoneSpec(f"{s}_forearm", "forearm", f"{s}_elbow", f"{s}_hand", "tip",
                 (f"{s}_elbow", f"{s}_hand")),
        BoneSpec(f"{s}_thigh", "thigh", f"{s}_hip", f"{s}_knee", "joint",
                 (f"{s}_hip", f"{s}_knee")),
        BoneSpec(f"{s}_shank", "shank", f"{s}_knee", f"{s}_ankle", "joint",
                 (f"{s}_knee", f"{s}_foot")),
        BoneSpec(f"{s}_foot", "foot", f"{s}_ankle", f"{s}_foot", "tip", (f"{s}_knee", f"{s}_foot")),
    )


BONES: tuple[BoneSpec, ...] = (
    BoneSpec("head", "head", "mid_shoulder", "head", "tip", ("head", "l_shoulder", "r_shoulder")),
    BoneSpec("torso", "torso", "mid_hip", "mid_shoulder", "joint",
             ("l_hip", "r_hip", "l_shoulder", "r_shoulder")),
    *_limbs("l"),
    *_limbs("r"),
)
BONE_NAMES = tuple(b.name for b in BONES)


def ankle_to_toe(body: Body, ankle_from_heel: float) -> float:
    """Ankle joint centre to toe tip, metres (the ankle above a point of the sole)."""
    return float(np.hypot(body.foot * (1.0 - ankle_from_heel), body.ankle_height))


def bone_lengths(body: Body, ankle_from_heel: float) -> np.ndarray:
    """(B,) the distance from point ``a`` to point ``b`` of each bone, metres."""
    by_kind = {
        "head": body.head_top_above_shoulders,
        "torso": 2.0 * body.shoulder_height,
        "upper_arm": body.upper_arm,
        "forearm": body.forearm,
        "thigh": body.thigh,
        "shank": body.lower_leg,
        "foot": ankle_to_toe(body, ankle_from_heel),
    }
    return np.array([by_kind[b.kind] for b in BONES])


def capsule_half_lengths(lengths: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """(B,) half the cylinder length of each capsule (the pybullet ``height`` / 2).

    A joint-to-joint bone's end spheres sit on both joints; a tip bone's distal sphere
    touches the tip, so its cylinder is one radius shorter.
    """
    tip = np.array([b.anchor == "tip" for b in BONES])
    return np.maximum(np.where(tip, lengths - radii, lengths), 1e-3) / 2.0


def needs_mask() -> np.ndarray:
    """(B, 14) bool: which landmarks each bone needs."""
    m = np.zeros((len(BONES), len(JOINTS)), dtype=bool)
    for i, b in enumerate(BONES):
        m[i, [J[n] for n in b.needs]] = True
    return m


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """np.cross for (..., 3) arrays, without its axis juggling (it runs every step)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def _unit(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        return v / n, n[..., 0]


def ankles(knee: np.ndarray, toe: np.ndarray, right: np.ndarray, hip: np.ndarray,
           lower_leg: float, foot: float) -> np.ndarray:
    """Place the ankle joint centre from the knee, the toe tip and the body's right.

    Args:
        knee, toe: (..., 3) metres, world frame.
        right: (..., 3) unit, the person's left-to-right axis - the knee's hinge axis
            (NaN if unknown). hip: (..., 3) the leg's hip (NaN if unknown).
        lower_leg: knee to ankle, metres. foot: ankle to toe tip, metres.

    Returns:
        (..., 3) the ankle: at ``lower_leg`` from the knee and ``foot`` from the toe
        where the two can meet (else on the knee-toe line, split in proportion), in the
        plane the knee bends in, behind the knee-toe line: the foot bends forward off
        the shin, so the ankle is on the shin's back side whether the leg stands,
        trails or is wound up (``-right x line``). Without a known right: towards the
        hip (right for a bent knee), else world up.
    """
    u, d = _unit(toe - knee)
    d = np.maximum(d, 1e-9)
    x = (lower_leg**2 - foot**2 + d**2) / (2.0 * d)
    h = np.sqrt(np.clip(lower_leg**2 - x**2, 0.0, None))
    straight = d >= lower_leg + foot
    x = np.where(straight, d * lower_leg / (lower_leg + foot), x)
    h = np.where(straight, 0.0, h)
    def perp(v):
        v = np.nan_to_num(np.broadcast_to(v, u.shape))
        return v - np.sum(v * u, axis=-1, keepdims=True) * u

    n = -cross(np.broadcast_to(np.nan_to_num(right), u.shape), u)
    for fallback in (perp(hip - knee), perp(np.array([0.0, 0.0, 1.0])),
                     cross(u, np.broadcast_to(np.array([1.0, 0.0, 0.0]), u.shape))):
        weak = np.linalg.norm(n, axis=-1) < 0.05
        n = np.where(weak[..., None], fallback, n)
    n_unit = _unit(n)[0]
    return knee + x[..., None] * u + h[..., None] * n_unit


def right_axis(points: np.ndarray) -> np.ndarray:
    """(..., 14, 3) landmarks -> (..., 3) the person's left-to-right unit vector, from
    the hips (else the shoulders); NaN when neither pair is known."""
    out = np.full(points.shape[:-2] + (3,), np.nan)
    for left, right in (("l_shoulder", "r_shoulder"), ("l_hip", "r_hip")):
        r, n = _unit(points[..., J[right], :] - points[..., J[left], :])
        out = np.where((np.nan_to_num(n) > 1e-6)[..., None], r, out)
    return out


def extend(points: np.ndarray, body: Body, ankle_from_heel: float) -> np.ndarray:
    """(..., 14, 3) landmarks -> (..., 18, 3) with :data:`EXTRA` points appended."""
    pts = np.asarray(points, dtype=np.float64)
    mid_hip = 0.5 * (pts[..., J["l_hip"], :] + pts[..., J["r_hip"], :])
    mid_sh = 0.5 * (pts[..., J["l_shoulder"], :] + pts[..., J["r_shoulder"], :])
    foot = ankle_to_toe(body, ankle_from_heel)
    right = right_axis(pts)
    la, ra = (
        ankles(pts[..., J[f"{s}_knee"], :], pts[..., J[f"{s}_foot"], :], right,
               pts[..., J[f"{s}_hip"], :], body.lower_leg, foot)
        for s in "lr"
    )
    return np.concatenate([pts, np.stack([mid_hip, mid_sh, la, ra], axis=-2)], axis=-2)


def capsules(ext: np.ndarray, radii: np.ndarray, half: np.ndarray, lengths: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray]:
    """Place every capsule from extended points.

    Args:
        ext: (..., 18, 3) points from :func:`extend`.
        radii, half, lengths: (B,) capsule radius, cylinder half-length, bone length.

    Returns:
        centre (..., B, 3) and unit axis (..., B, 3) from ``a`` towards ``b``; NaN
        where a point is unknown or the two ends coincide.
    """
    ia = [P[b.a] for b in BONES]
    ib = [P[b.b] for b in BONES]
    a, b = ext[..., ia, :], ext[..., ib, :]
    axis, n = _unit(b - a)
    axis = np.where((n > 1e-6)[..., None], axis, np.nan)
    tip = np.array([s.anchor == "tip" for s in BONES])[:, None]
    centre = np.where(tip, b - axis * (radii + half)[:, None], 0.5 * (a + b))
    return centre, axis


def _slerp(v0: np.ndarray, v1: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Rotate-and-stretch from v0 to v1: (N, 3), (N, 3), (S,) -> (S, N, 3).

    Falls back to a straight lerp where the two nearly coincide or nearly oppose
    (the rotation axis is then undefined).
    """
    u0, l0 = _unit(v0)
    u1, l1 = _unit(v1)
    cos = np.clip(np.sum(u0 * u1, axis=-1), -1.0, 1.0)
    theta = np.arccos(cos)  # (N,)
    ok = (theta > 1e-6) & (theta < np.pi - 0.05)
    st = np.where(ok, np.sin(theta), 1.0)
    ss = s[:, None]
    w0 = np.where(ok, np.sin((1.0 - ss) * theta) / st, 1.0 - ss)
    w1 = np.where(ok, np.sin(ss * theta) / st, ss)
    direction = w0[..., None] * u0 + w1[..., None] * u1
    length = (1.0 - ss) * l0 + ss * l1
    slerped = direction * length[..., None]
    lerped = (1.0 - ss[..., None]) * v0 + ss[..., None] * v1
    return np.where(ok[None, :, None], slerped, lerped)


def interpolate(p0: np.ndarray, p1: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Hierarchically interpolate two poses.

    Args:
        p0, p1: (14, 3) landmarks at the previous and this frame (NaN = unknown).
        s: (S,) fractions of the way from p0 (0) to p1 (1).

    Returns:
        (S, 14, 3): each landmark rotated about its parent (see the module note), or
        lerped where a parent is unknown at either end; NaN where the landmark itself
        is unknown at either end.
    """
    p0 = np.asarray(p0, dtype=np.float64)
    p1 = np.asarray(p1, dtype=np.float64)
    s = np.asarray(s, dtype=np.float64)
    ss = s[:, None, None]
    out = (1.0 - ss) * p0 + ss * p1  # the lerp, NaN-propagating
    known = np.all(np.isfinite(p0), axis=1) & np.all(np.isfinite(p1), axis=1)
    for level in _LEVELS:
        idx = np.array([J[n] for n in level])
        par = np.array([J[PARENT[n]] for n in level])
        ok = known[idx] & known[par]
        if not np.any(ok):
            continue
        off = _slerp(p0[idx] - p0[par], p1[idx] - p1[par], s)  # (S, n, 3)
        hier = out[:, par, :] + off
        out[:, idx, :] = np.where(ok[None, :, None], hier, out[:, idx, :])
    return out
