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
_CHILD = np.array([J[n] for level in _LEVELS for n in level])
_PARENT_OF = np.array([J[PARENT[n]] for level in _LEVELS for n in level])
_LEVEL_ROWS = (slice(0, 5), slice(5, 9), slice(9, 13))  # each level's rows of _CHILD
_CARRY = np.array([list(_CHILD).index(p) if p in _CHILD else len(_CHILD) for p in _PARENT_OF])
"""For each row of _CHILD, the row of its parent's own offset, whose turn carries it
(len(_CHILD): a row of no turn, for the root's children)."""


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


def dot3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(..., 3), (..., 3) -> (...) dot products: ``np.sum(a * b, axis=-1)``'s numbers
    (numpy adds three terms left to right), without a reduction's cost over so short
    an axis (some ten times the three products and two sums, on the planner's arrays)."""
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def norm3(v: np.ndarray) -> np.ndarray:
    """(..., 3) -> (...) lengths: ``np.linalg.norm(v, axis=-1)``'s numbers (see
    :func:`dot3`)."""
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    return np.sqrt(x * x + y * y + z * z)


def _unit(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    n = norm3(v)[..., None]
    with np.errstate(invalid="ignore", divide="ignore"):
        return v / n, n[..., 0]


def knee_hinges(hip: np.ndarray, knee: np.ndarray, toe: np.ndarray, right: np.ndarray
                ) -> np.ndarray:
    """The knee's flexion axis of each leg: (..., 3) hip, knee, toe, right -> (..., 3).

    A leg bends in one plane (hip, knee, ankle and toe lie in it), so the hinge is
    the normal of the hip-knee-toe plane, turned to agree with the body's ``right``
    (the hips' axis): a leg turned out for a side-foot kick bends in its own plane,
    not in the body's. Where the three points are nearly in line (a straight leg
    with the foot pointed, under 3 degrees) the plane is undefined and the hinge is
    ``right``, blended in up to 9 degrees. Unit vectors; zero where ``right`` is
    unknown (NaN), for :func:`ankles` to fall back on.
    """
    r = np.nan_to_num(np.broadcast_to(right, knee.shape))
    thigh = _unit(knee - hip)[0]
    line = _unit(toe - knee)[0]
    c = np.nan_to_num(cross(thigh, line))  # |c| = sine of the knee-toe line's angle off the thigh
    sine = norm3(c)[..., None]
    sign = np.where(dot3(c, r)[..., None] < 0.0, -1.0, 1.0)
    w = np.clip((sine - 0.05) / 0.1, 0.0, 1.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        plane = np.where(sine > 1e-12, sign * c / sine, 0.0)
    h = w * plane + (1.0 - w) * r
    n = norm3(h)[..., None]
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where((n > 1e-9) & (norm3(r)[..., None] > 0.5),
                        h / n, 0.0)


def ankles(knee: np.ndarray, toe: np.ndarray, right: np.ndarray, hip: np.ndarray,
           lower_leg: float, foot: float) -> np.ndarray:
    """Place the ankle joint centre from the knee, the toe tip and the body's right.

    Args:
        knee, toe: (..., 3) metres, world frame.
        right: (..., 3) unit, the person's left-to-right axis (NaN if unknown).
            hip: (..., 3) the leg's hip (NaN if unknown).
        lower_leg: knee to ankle, metres. foot: ankle to toe tip, metres.

    Returns:
        (..., 3) the ankle: at ``lower_leg`` from the knee and ``foot`` from the toe
        where the two can meet (else on the knee-toe line, split in proportion), in the
        plane the knee bends in (:func:`knee_hinges`), behind the knee-toe line: the
        foot bends forward off the shin, so the ankle is on the shin's back side
        whether the leg stands, trails, is wound up or is turned out (``-hinge x
        line``). Without a known right: towards the hip (right for a bent knee), else
        world up.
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
        return v - dot3(v, u)[..., None] * u

    n = -cross(knee_hinges(hip, knee, toe, right), u)
    fallbacks = (lambda: perp(hip - knee), lambda: perp(np.array([0.0, 0.0, 1.0])),
                 lambda: cross(u, np.broadcast_to(np.array([1.0, 0.0, 0.0]), u.shape)))
    for fallback in fallbacks:
        weak = norm3(n) < 0.05
        if np.any(weak):  # (made only when needed: this runs for every sub-step pose)
            n = np.where(weak[..., None], fallback(), n)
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


_KNEES = [J["l_knee"], J["r_knee"]]
_FEET = [J["l_foot"], J["r_foot"]]
_HIPS = [J["l_hip"], J["r_hip"]]


def extend(points: np.ndarray, body: Body, ankle_from_heel: float) -> np.ndarray:
    """(..., 14, 3) landmarks -> (..., 18, 3) with :data:`EXTRA` points appended."""
    pts = np.asarray(points, dtype=np.float64)
    mid_hip = 0.5 * (pts[..., J["l_hip"], :] + pts[..., J["r_hip"], :])
    mid_sh = 0.5 * (pts[..., J["l_shoulder"], :] + pts[..., J["r_shoulder"], :])
    foot = ankle_to_toe(body, ankle_from_heel)
    right = right_axis(pts)
    # both legs in one call: rows (left, right)
    both = ankles(pts[..., _KNEES, :], pts[..., _FEET, :], right[..., None, :],
                  pts[..., _HIPS, :], body.lower_leg, foot)
    return np.concatenate([pts, mid_hip[..., None, :], mid_sh[..., None, :], both], axis=-2)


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
    """Rotate-and-stretch from v0 to v1: (..., N, 3), (..., N, 3), (S,) -> (..., S, N, 3).

    Falls back to a straight lerp where the two nearly coincide or nearly oppose
    (the rotation axis is then undefined).
    """
    u0, l0 = _unit(v0)
    u1, l1 = _unit(v1)
    cos = np.clip(dot3(u0, u1), -1.0, 1.0)
    theta = np.arccos(cos)[..., None, :]  # (..., 1, N)
    ok = (theta > 1e-6) & (theta < np.pi - 0.05)
    st = np.where(ok, np.sin(theta), 1.0)
    ss = s[:, None]  # (S, 1)
    w0 = np.sin((1.0 - ss) * theta) / st  # (..., S, N); where not ok, replaced below
    w1 = np.sin(ss * theta) / st
    direction = w0[..., None] * u0[..., None, :, :] + w1[..., None] * u1[..., None, :, :]
    length = (1.0 - ss) * l0[..., None, :] + ss * l1[..., None, :]
    out = direction * length[..., None]
    bad = np.nonzero(~ok[..., 0, :])  # the lerp there, computed for those pairs alone
    if len(bad[0]):
        a, b = v0[bad][:, None, :], v1[bad][:, None, :]  # (K, 1, 3)
        lerp = (1.0 - ss[None]) * a + ss[None] * b  # (K, S, 3)
        if len(bad) == 1:  # no leading axes: out[:, bad] is (S, K, 3)
            out[:, bad[0]] = lerp.swapaxes(0, 1)
        else:  # (the leading axes' indices and N's are split by S's slice: (K, S, 3))
            out[(*bad[:-1], slice(None), bad[-1])] = lerp
    return out


def _shortest_rotation(v0: np.ndarray, v1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(..., N, 3) pairs -> unit axis (..., N, 3) and angle (..., N) radians of the
    shortest rotation from v0's direction to v1's; angle 0 where it is undefined (the
    two nearly coincide, nearly oppose, or one is unknown), as in :func:`_slerp`."""
    u0, u1 = _unit(v0)[0], _unit(v1)[0]
    theta = np.arccos(np.clip(dot3(u0, u1), -1.0, 1.0))
    k, n = _unit(cross(u0, u1))
    ok = (theta > 1e-6) & (theta < np.pi - 0.05) & (n > 1e-12)
    return np.where(ok[..., None], k, 0.0), np.where(ok, theta, 0.0)


def _rotate(v: np.ndarray, k: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rodrigues: (..., 3) vectors turned about unit axes k (..., 3) by angle (...)."""
    c, s = np.cos(angle)[..., None], np.sin(angle)[..., None]
    return v * c + cross(k, v) * s + k * (dot3(k, v)[..., None] * (1.0 - c))


def interpolate(p0: np.ndarray, p1: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Hierarchically interpolate two poses (or many pairs at once).

    Args:
        p0, p1: (..., 14, 3) landmarks at the previous and this frame (NaN = unknown).
        s: (S,) fractions of the way from p0 (0) to p1 (1).

    Returns:
        (..., S, 14, 3): each landmark rotated about its parent (see the module note),
        or lerped where a parent is unknown at either end; NaN where the landmark itself
        is unknown at either end.
    """
    p0 = np.asarray(p0, dtype=np.float64)[..., None, :, :]  # (..., 1, 14, 3)
    p1 = np.asarray(p1, dtype=np.float64)[..., None, :, :]
    s = np.asarray(s, dtype=np.float64)
    ss = s[:, None, None]
    out = (1.0 - ss) * p0 + ss * p1  # the lerp, NaN-propagating
    known = np.all(np.isfinite(p0), axis=-1) & np.all(np.isfinite(p1), axis=-1)  # (..., 1, 14)
    ok = known[..., _CHILD] & known[..., _PARENT_OF]
    if not np.any(ok):
        return out
    # Every offset from its parent at once (they do not depend on each other), then
    # the positions level by level, each on its parent's interpolated position.
    v0 = p0[..., 0, _CHILD, :] - p0[..., 0, _PARENT_OF, :]  # (..., 13, 3)
    v1 = p1[..., 0, _CHILD, :] - p1[..., 0, _PARENT_OF, :]
    # A child turns with its parent, then by its own residual turn: the parent's own
    # rotation (the shortest one taking its offset from v0 to v1) carries the child's
    # offset, so a rigid limb swinging about its root keeps every point on its arc
    # even when the child is off the plane of the swing (a foot turned out).
    axis, angle = _shortest_rotation(v0, v1)
    axis = np.concatenate([axis, np.zeros_like(axis[..., :1, :])], axis=-2)  # + the root row
    angle = np.concatenate([angle, np.zeros_like(angle[..., :1])], axis=-1)
    k, a = axis[..., _CARRY, :], angle[..., _CARRY]  # each row's parent's turn
    off = _slerp(v0, _rotate(v1, k, -a), s)  # (..., S, 13, 3) the residual
    off = _rotate(off, k[..., None, :, :], s[:, None] * a[..., None, :])
    every = bool(ok.all())  # (usually: nothing to keep of the lerp below the torso)
    for rows in _LEVEL_ROWS:
        idx, par = _CHILD[rows], _PARENT_OF[rows]
        hier = out[..., par, :] + off[..., rows, :]
        out[..., idx, :] = hier if every else np.where(ok[..., rows, None], hier,
                                                       out[..., idx, :])
    return out


def point_on_bone(pose: np.ndarray, body: Body, ankle_from_heel: float, radii: np.ndarray,
                  half: np.ndarray, lengths: np.ndarray, i: int, point: np.ndarray
                  ) -> tuple[str, list[float]]:
    """Where on bone ``i`` of ``pose`` (14, 3) a world ``point`` is (the capsules of
    :func:`capsules`).

    Returns:
        (name, [along, right, front]) metres. ``along``: from the bone's proximal
        joint (a foot's ankle, a shank's knee) towards its tip; ``right``: across it
        towards the body's right - for a foot along its knee's hinge axis, which
        turns with a turned-out leg, so a side-foot contact of the right foot (its
        inside) is negative and of the left foot positive; ``front``: the third
        axis, ``right x along`` (a foot's instep, a shin's front). ``name`` is, for
        a foot, ``"toe"`` (on the capsule's tip sphere), ``"heel"`` (behind the
        ankle), else by the side of the foot it faces: ``"instep"`` (within 45
        degrees of ``front``), ``"sole"`` (of the back), ``"side"``; for any other
        bone its name.
    """
    ext = extend(pose, body, ankle_from_heel)
    centre, axis = capsules(ext, radii, half, lengths)
    c, a = centre[i], axis[i]
    spec = BONES[i]
    right = right_axis(pose)
    if spec.kind == "foot":
        side = spec.name[0]
        right = knee_hinges(pose[J[f"{side}_hip"]], pose[J[f"{side}_knee"]],
                            pose[J[f"{side}_foot"]], right)
    across = right - np.dot(right, a) * a
    norm = float(np.linalg.norm(across))
    across = across / norm if norm > 1e-6 else np.zeros(3)
    front = cross(across, a)
    rel = np.asarray(point, dtype=np.float64) - (c - a * half[i])
    along, r, f = float(rel @ a), float(rel @ across), float(rel @ front)
    if spec.kind != "foot":
        return spec.name, [along, r, f]
    if along > 2.0 * half[i]:
        name = "toe"
    elif along < 0.0:
        name = "heel"
    else:
        angle = np.degrees(np.arctan2(abs(r), f))
        name = "instep" if angle <= 45.0 else "sole" if angle >= 135.0 else "side"
    return name, [along, r, f]
