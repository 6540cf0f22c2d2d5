"""Retargeting: the 14-landmark Pose -> a bone hierarchy with per-frame local rotations.

The skeleton (Unity ``HumanBodyBones`` names, so VMC receivers take them as they are)::

    Hips (root, at mid-hip)
      Spine -> Chest (the trunk's bend) -> Neck -> Head (end: head top)
                                        -> {Left,Right}Shoulder -> UpperArm -> LowerArm
                                                                -> Hand (end: hand tip)
      {Left,Right}UpperLeg -> LowerLeg -> Foot (end: toe tip)

**Rest pose** (every local rotation identity): a T-pose in the *body frame* — x the
subject's right, y forward, z up, metres — facing +y, arms along -x (left) and +x
(right). Every bone's rest frame is the body frame, so a bone's world rotation maps
body-frame axes to world axes (kickcap world: Z up, right-handed).

**Offsets come from the :class:`~mocap.model.body.Body`**: hips ``±hip_width/2``, the trunk
``2 * shoulder_height`` bent at the chest joint, shoulders ``±shoulder_width/2`` at
mid-shoulder, ``upper_arm``, ``forearm`` (wrist at ``forearm - hand``), ``thigh``,
``lower_leg`` to the ankle and a toe tip ``shank`` from the knee with the ankle at rest,
the head top ``head_top_above_shoulders`` above mid-shoulder. Landmarks sit at bone
ends, so forward kinematics (FK) returns them exactly when the input's bone lengths
are the body's.

**Per frame** each bone aims from its FK joint at the observed landmark it ends on
(swing: the smallest rotation from the rest direction); twist comes from the hip line
(Hips), the shoulder line (Chest) and the limb's bend plane (elbow and knee hinges);
a nearly straight limb keeps its previous twist. The ankle is a hinge whose angle
makes knee-to-toe the observed distance. A bone whose landmarks are NaN (or
degenerate) holds its previous local rotation and is flagged in ``held``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mocap.model.body import Body
from mocap.model.pose import JOINTS
from mocap.model.pose import J as JI

BONES: tuple[str, ...] = (
    "Hips", "Spine", "Chest", "Neck", "Head",
    "LeftShoulder", "LeftUpperArm", "LeftLowerArm", "LeftHand",
    "RightShoulder", "RightUpperArm", "RightLowerArm", "RightHand",
    "LeftUpperLeg", "LeftLowerLeg", "LeftFoot",
    "RightUpperLeg", "RightLowerLeg", "RightFoot",
)  # fmt: skip
B = {name: i for i, name in enumerate(BONES)}
"""Bone name -> index."""
PARENT: tuple[int, ...] = (-1, 0, 1, 2, 3, 2, 5, 6, 7, 2, 9, 10, 11, 0, 13, 14, 0, 16, 17)

LANDMARK_AT: dict[str, tuple[str, str]] = {
    "head": ("end", "Head"),
    "l_shoulder": ("joint", "LeftUpperArm"), "r_shoulder": ("joint", "RightUpperArm"),
    "l_elbow": ("joint", "LeftLowerArm"), "r_elbow": ("joint", "RightLowerArm"),
    "l_hand": ("end", "LeftHand"), "r_hand": ("end", "RightHand"),
    "l_hip": ("joint", "LeftUpperLeg"), "r_hip": ("joint", "RightUpperLeg"),
    "l_knee": ("joint", "LeftLowerLeg"), "r_knee": ("joint", "RightLowerLeg"),
    "l_foot": ("end", "LeftFoot"), "r_foot": ("end", "RightFoot"),
}  # fmt: skip
"""Where each landmark lies on the skeleton; ``torso`` is the midpoint of mid-hip and
mid-shoulder, as docs/design.md section 3 defines it."""

_X, _Y, _Z = np.eye(3)
_TRUNK = ("l_hip", "r_hip", "torso", "l_shoulder", "r_shoulder")


@dataclass(frozen=True)
class RetargetParams:
    """Modelling choices that the body file does not give.

    Attributes:
        chest_fraction: chest joint above mid-hip, as a fraction of mid-hip to
            mid-shoulder (the virtual studio's actor uses 0.49).
        heel_fraction: share of the foot's length behind the ankle.
        bend_min_deg, bend_full_deg: a limb bent less than ``bend_min_deg`` (angle
            between its two segments' directions) keeps its previous twist; from
            ``bend_full_deg`` on, the bend plane sets the twist; smooth in between.
    """

    chest_fraction: float = 0.49
    heel_fraction: float = 0.25
    bend_min_deg: float = 4.0
    bend_full_deg: float = 20.0


@dataclass(frozen=True)
class Skeleton:
    """The rest skeleton built from a body.

    Attributes:
        body: the dimensions it was built from.
        offsets: (19, 3) float64, metres, each bone's joint in its parent's rest frame
            (body frame: x right, y forward, z up); the root's is (0, 0, 0).
        ends: bone name -> (3,) float64, metres, the end point in that bone's frame.
        rest_hips: (3,) float64, metres: the Hips joint at rest, feet on the floor.
        params: the modelling choices used.
    """

    body: Body
    offsets: np.ndarray
    ends: dict[str, np.ndarray]
    rest_hips: np.ndarray
    params: RetargetParams

    @classmethod
    def from_body(cls, body: Body, params: RetargetParams | None = None) -> Skeleton:
        prm = params or RetargetParams()
        trunk = 2.0 * body.shoulder_height
        c1 = prm.chest_fraction * trunk
        hta = body.head_top_above_shoulders
        neck = max(hta - body.head_size, 0.1 * hta)
        toe_fwd = (1.0 - prm.heel_fraction) * body.foot
        toe_fwd = min(toe_fwd, 0.9 * body.shank)
        toe_down = np.sqrt(body.shank**2 - toe_fwd**2) - body.lower_leg
        off = np.zeros((len(BONES), 3))
        off[B["Spine"]] = (0, 0, 0.5 * c1)
        off[B["Chest"]] = (0, 0, 0.5 * c1)
        off[B["Neck"]] = (0, 0, trunk - c1)
        off[B["Head"]] = (0, 0, neck)
        for side, s in (("Left", -1.0), ("Right", 1.0)):
            off[B[f"{side}Shoulder"]] = (0, 0, trunk - c1)
            off[B[f"{side}UpperArm"]] = (s * body.shoulder_width / 2, 0, 0)
            off[B[f"{side}LowerArm"]] = (s * body.upper_arm, 0, 0)
            off[B[f"{side}Hand"]] = (s * (body.forearm - body.hand), 0, 0)
            off[B[f"{side}UpperLeg"]] = (s * body.hip_width / 2, 0, 0)
            off[B[f"{side}LowerLeg"]] = (0, 0, -body.thigh)
            off[B[f"{side}Foot"]] = (0, 0, -body.lower_leg)
        ends = {"Head": np.array([0.0, 0.0, hta - neck])}
        for side, s in (("Left", -1.0), ("Right", 1.0)):
            ends[f"{side}Hand"] = np.array([s * body.hand, 0.0, 0.0])
            ends[f"{side}Foot"] = np.array([0.0, toe_fwd, -toe_down])
        rest_hips = np.array([0.0, 0.0, body.lower_leg + body.thigh + toe_down])
        return cls(body, off, ends, rest_hips, prm)


@dataclass
class Motion:
    """Retargeted frames.

    Attributes:
        root: (F, 3) float64, metres, world frame: the Hips joint.
        local: (F, 19, 3, 3) float64: each bone's rotation relative to its parent
            (the Hips': body frame -> world); rest = identity.
        held: (F, 19) bool: the bone kept its previous rotation (its landmarks were
            NaN or degenerate); ``root_held`` (F,) bool the same for the position.
        t: (F,) float64, seconds.
    """

    root: np.ndarray
    local: np.ndarray
    held: np.ndarray
    root_held: np.ndarray
    t: np.ndarray


@dataclass
class RetargetState:
    """What carries over between frames: the last local rotations, root, twists and
    FK landmarks ((14, 3), NaN before the first frame)."""

    local: np.ndarray = field(default_factory=lambda: np.tile(np.eye(3), (len(BONES), 1, 1)))
    root: np.ndarray | None = None
    twist: np.ndarray = field(default_factory=lambda: np.zeros(4))  # LUA, RUA, LUL, RUL
    fk: np.ndarray = field(default_factory=lambda: np.full((len(JOINTS), 3), np.nan))


# --- small rotation helpers (pure) ------------------------------------------------------


def _unit(v: np.ndarray, eps: float = 1e-9) -> np.ndarray | None:
    n = float(np.linalg.norm(v))
    return v / n if np.isfinite(n) and n > eps else None


def axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    """(3, 3) rotation by ``angle`` radians about the unit ``axis`` (Rodrigues)."""
    x, y, z = axis
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k)


def rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(3, 3): the smallest rotation taking unit vector ``a`` onto unit vector ``b``."""
    c = float(np.clip(a @ b, -1.0, 1.0))
    axis = np.cross(a, b)
    s = float(np.linalg.norm(axis))
    if s < 1e-12:
        if c > 0:
            return np.eye(3)
        perp = np.cross(a, _X if abs(a[0]) < 0.9 else _Y)
        return axis_angle(perp / np.linalg.norm(perp), np.pi)
    return axis_angle(axis / s, np.arctan2(s, c))


def frame_from(z: np.ndarray, x_hint: np.ndarray) -> np.ndarray | None:
    """(3, 3) columns (x, y, z): z along ``z``, x along ``x_hint`` made perpendicular."""
    z = _unit(z)
    if z is None:
        return None
    x = _unit(x_hint - (x_hint @ z) * z)
    if x is None:
        return None
    return np.column_stack([x, np.cross(z, x), z])


def signed_angle(a: np.ndarray, b: np.ndarray, axis: np.ndarray) -> float:
    """Angle (radians) about unit ``axis`` from ``a`` to ``b`` (both projected off it)."""
    a = a - (a @ axis) * axis
    b = b - (b @ axis) * axis
    return float(np.arctan2(axis @ np.cross(a, b), a @ b))


def _wrap(a: float) -> float:
    return float((a + np.pi) % (2.0 * np.pi) - np.pi)


def chest_joint(hip: np.ndarray, shoulder: np.ndarray, x_hip: np.ndarray, x_sh: np.ndarray,
                c1: float, c2: float) -> np.ndarray:
    """The chest joint between mid-hip and mid-shoulder (both (3,), metres, world).

    It lies ``c1`` from ``hip`` and ``c2`` from ``shoulder``, with the pelvis' up axis
    (hip -> chest) perpendicular to the hip line ``x_hip``; of the two such points the
    one whose upper trunk is most nearly perpendicular to the shoulder line ``x_sh``
    wins, a forward bend on a tie. Out of reach: on the line, ``c1`` from ``hip``.
    """
    d = shoulder - hip
    D = float(np.linalg.norm(d))
    n = d / D
    a = float(np.clip((c1**2 - c2**2 + D**2) / (2.0 * D), -c1, c1))
    rho = np.sqrt(max(c1**2 - a**2, 0.0))
    e1 = _unit(x_hip - (x_hip @ n) * n)
    if rho < 1e-6 or e1 is None:
        return hip + c1 * n
    e2 = np.cross(n, e1)  # roughly forward
    k = float(x_hip @ e1)
    cos_t = float(np.clip(-a * (n @ x_hip) / (rho * k), -1.0, 1.0))
    sin_t = np.sqrt(1.0 - cos_t**2)
    best, score = None, np.inf
    for s in (-sin_t, sin_t):  # behind the hip-shoulder line first: a forward bend
        c = hip + a * n + rho * (cos_t * e1 + s * e2)
        sc = abs((shoulder - c) @ x_sh) / c2
        if sc < score - 1e-6:
            best, score = c, sc
    return best


def foot_pitch(d: float, lower_leg: float, toe: np.ndarray) -> float:
    """Ankle hinge angle (radians about the shin's x; + lifts the toe) that puts the
    toe tip ``d`` metres from the knee; ``toe`` is the rest toe tip in the ankle frame.
    The solution nearest zero; clipped to the reachable range."""
    r = float(np.hypot(toe[1], toe[2]))
    phi0 = float(np.arctan2(toe[2], toe[1]))
    fz = float(np.clip((lower_leg**2 + r**2 - d**2) / (2.0 * lower_leg * r), -1.0, 1.0))
    s = float(np.arcsin(fz))
    return min((_wrap(s - phi0), _wrap(np.pi - s - phi0)), key=abs)


# --- one frame --------------------------------------------------------------------------


def retarget_frame(
    positions: np.ndarray, skeleton: Skeleton, state: RetargetState
) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool, RetargetState]:
    """Bone rotations for one frame of landmarks.

    Args:
        positions: (14, 3) float64, metres, world frame, rows in ``JOINTS`` order;
            NaN rows = unknown.
        skeleton: the rest skeleton.
        state: the previous frame's result (``RetargetState()`` for the first).
    Returns:
        ``(root, local, held, root_held, new_state)``: root (3,) metres world (the
        Hips joint), local (19, 3, 3), held (19,) bool, root_held bool (the hips
        were not both seen: the held body moved with the trunk landmarks that were).
    """
    p = np.asarray(positions, dtype=np.float64).reshape(len(JOINTS), 3)
    ok = np.all(np.isfinite(p), axis=1)
    prm, body, off, ends = skeleton.params, skeleton.body, skeleton.offsets, skeleton.ends
    local = state.local.copy()
    held = np.zeros(len(BONES), dtype=bool)
    twist = state.twist.copy()
    W = np.empty((len(BONES), 3, 3))
    P = np.empty((len(BONES), 3))

    def lm(*names: str) -> list[np.ndarray] | None:
        return [p[JI[n]] for n in names] if all(ok[JI[n]] for n in names) else None

    hips = lm("l_hip", "r_hip")
    if hips is not None:
        root, root_held = 0.5 * (hips[0] + hips[1]), False
    else:
        root_held = True
        root = state.root if state.root is not None else skeleton.rest_hips.copy()
        # move the held body with whichever trunk landmarks are seen
        seen = [JI[n] for n in _TRUNK if ok[JI[n]] and np.all(np.isfinite(state.fk[JI[n]]))]
        if seen:
            root = root + np.mean(p[seen] - state.fk[seen], axis=0)
    shoulders = lm("l_shoulder", "r_shoulder")
    mid_sh = None if shoulders is None else 0.5 * (shoulders[0] + shoulders[1])
    trunk = 2.0 * body.shoulder_height
    c1 = prm.chest_fraction * trunk

    # Hips: x along the hip line, z towards the chest joint.
    rot = None
    if hips is not None:
        x_hip = _unit(hips[1] - hips[0])
        up = None
        if x_hip is not None and mid_sh is not None and _unit(mid_sh - root) is not None:
            x_sh = _unit(shoulders[1] - shoulders[0])
            chest = chest_joint(root, mid_sh, x_hip, x_sh if x_sh is not None else x_hip,
                                c1, trunk - c1)
            up = chest - root
        elif x_hip is not None and ok[JI["torso"]]:
            up = p[JI["torso"]] - root
        if up is not None:
            rot = frame_from(up, x_hip)
    _set(local, held, B["Hips"], rot)
    W[0], P[0] = local[0], root

    def place(b: int) -> None:
        W[b] = W[PARENT[b]] @ local[b]
        P[b] = P[PARENT[b]] + W[PARENT[b]] @ off[b]

    def swing(b: int, rest_dir: np.ndarray, target: np.ndarray | None) -> np.ndarray | None:
        """Local rotation aiming the bone's ``rest_dir`` from its joint at ``target``."""
        if target is None:
            return None
        u = _unit(target - P[b])
        return None if u is None else rotation_between(rest_dir, W[PARENT[b]].T @ u)

    place(B["Spine"])  # identity: the pelvis and the lower back move together
    place(B["Chest"])
    rot = None
    if mid_sh is not None:
        x_sh = shoulders[1] - shoulders[0]
        world = frame_from(mid_sh - P[B["Chest"]], x_sh)
        rot = None if world is None else W[B["Spine"]].T @ world
    _set(local, held, B["Chest"], rot)
    place(B["Chest"])
    place(B["Neck"])
    head = lm("head")
    _set(local, held, B["Neck"], swing(B["Neck"], _Z, None if head is None else head[0]))
    place(B["Neck"])
    place(B["Head"])

    for k, (side, s, tag) in enumerate((("Left", -1.0, "l"), ("Right", 1.0, "r"))):
        sh, ua, la, hd = (B[f"{side}{n}"] for n in ("Shoulder", "UpperArm", "LowerArm", "Hand"))
        out = s * _X
        place(sh)
        target = lm(f"{tag}_shoulder")
        _set(local, held, sh, swing(sh, out, None if target is None else target[0]))
        place(sh)
        place(ua)
        elbow, hand = lm(f"{tag}_elbow"), lm(f"{tag}_hand")
        rot = None
        if elbow is not None:
            rot, twist[k] = _limb(P[ua], W[sh], out, _Y, elbow[0], None if hand is None
                                  else hand[0], body.upper_arm, twist[k], prm, 2 * np.pi)
        _set(local, held, ua, rot)
        place(ua)
        place(la)
        _set(local, held, la, swing(la, out, None if hand is None else hand[0]))
        place(la)
        place(hd)

    for k, (side, tag) in enumerate((("Left", "l"), ("Right", "r")), start=2):
        ul, ll, ft = (B[f"{side}{n}"] for n in ("UpperLeg", "LowerLeg", "Foot"))
        place(ul)
        knee, toe = lm(f"{tag}_knee"), lm(f"{tag}_foot")
        rot = None
        if knee is not None:
            rot, twist[k] = _limb(P[ul], W[0], -_Z, _Y, knee[0], None if toe is None
                                  else toe[0], body.thigh, twist[k], prm, np.pi)
        _set(local, held, ul, rot)
        place(ul)
        place(ll)
        shin = foot = None
        if toe is not None:
            v = toe[0] - P[ll]
            d = float(np.linalg.norm(v))
            if d > 1e-6:
                foot = axis_angle(_X, foot_pitch(d, body.lower_leg, ends[f"{side}Foot"]))
                c = off[ft] + foot @ ends[f"{side}Foot"]  # knee -> toe in the shin frame
                shin = rotation_between(c / np.linalg.norm(c), W[ul].T @ (v / d))
        _set(local, held, ll, shin)
        _set(local, held, ft, foot)

    root = np.array(root, dtype=np.float64)
    fk = landmarks(skeleton, *forward(skeleton, root, local))
    new = RetargetState(local=local.copy(), root=root.copy(), twist=twist, fk=fk)
    return root, local, held, root_held, new


def _set(local: np.ndarray, held: np.ndarray, b: int, rot: np.ndarray | None) -> None:
    if rot is None:
        held[b] = True
    else:
        local[b] = rot


def _limb(joint, parent_world, rest_dir, bend_dir, mid, end, length, prev_twist, prm,
          period: float) -> tuple[np.ndarray | None, float]:
    """Local rotation of an upper limb bone (upper arm or thigh) and its twist.

    The bone aims from ``joint`` at ``mid`` (elbow or knee). Its twist (radians about
    the bone, relative to the smallest swing from the parent) turns the rest
    ``bend_dir`` towards where the far segment (``mid`` -> ``end``) bends, known
    modulo ``period``: 2 pi for an elbow (it flexes one way), pi for a knee (its toe
    may lie ahead of or behind the thigh: the twist nearest none). Nearly straight,
    or ``end`` unknown: the previous twist.
    """
    u = _unit(mid - joint)
    if u is None:
        return None, prev_twist
    no_twist = rotation_between(parent_world @ rest_dir, u) @ parent_world
    twist = prev_twist
    if end is not None:
        v = _unit(end - (joint + length * u))
        if v is not None:
            perp = v - (v @ u) * u
            sin_b = float(np.linalg.norm(perp))
            lo, hi = np.sin(np.radians([prm.bend_min_deg, prm.bend_full_deg]))
            w = float(np.clip((sin_b - lo) / (hi - lo), 0.0, 1.0))
            w = w * w * (3.0 - 2.0 * w)
            if w > 0:
                observed = signed_angle(no_twist @ bend_dir, perp, u)
                observed = (observed + period / 2) % period - period / 2
                twist = prev_twist + w * _wrap(observed - prev_twist)
    world = axis_angle(u, twist) @ no_twist
    return parent_world.T @ world, _wrap(twist)


class Retargeter:
    """Thin state around the per-frame retargeting: feed poses in time order.

    Args:
        skeleton: the rest skeleton.
        fit: the fit's settings (:class:`mocap.puppet.fit.FitParams`; the default),
            or ``False`` for the direct retargeting of :func:`retarget_frame` alone
            (each bone aimed at its landmark: exact on consistent landmarks, but a
            flipping bend plane flips the bone).
    """

    def __init__(self, skeleton: Skeleton, fit=None) -> None:
        from mocap.puppet.fit import Fitter, fit_weights

        self.skeleton = skeleton
        self.state = RetargetState()
        self.fitter = None if fit is False else Fitter(skeleton, fit)
        self._weights = fit_weights

    def reset(self) -> None:
        self.state = RetargetState()
        if self.fitter is not None:
            self.fitter.reset()

    def __call__(self, positions: np.ndarray, confidence: np.ndarray | None = None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
        """(14, 3) landmarks (and (14,) confidences, default 1 where known) ->
        ``(root, local, held, root_held)``, as :func:`retarget_frame`."""
        root, local, held, root_held, self.state = retarget_frame(
            positions, self.skeleton, self.state
        )
        if self.fitter is not None:
            p = np.asarray(positions, dtype=np.float64).reshape(len(JOINTS), 3)
            root, local = self.fitter(p, self._weights(confidence, p), root, local)
        return root, local, held, root_held

    @property
    def landmarks(self) -> np.ndarray:
        """(14, 3) float64 metres: the skeleton's landmarks in the last frame's pose."""
        return self.fitter.landmarks if self.fitter is not None else self.state.fk


def retarget(positions: np.ndarray, times: np.ndarray, skeleton: Skeleton,
             confidence: np.ndarray | None = None, fit=None, progress=None) -> Motion:
    """Retarget a whole recording: (F, 14, 3) landmarks, (F,) seconds (and (F, 14)
    confidences) -> :class:`Motion`; ``fit`` as :class:`Retargeter`'s; ``progress``
    wraps the frame indices (a progress bar) if given."""
    rt = Retargeter(skeleton, fit)
    F = len(positions)
    root, local = np.zeros((F, 3)), np.zeros((F, len(BONES), 3, 3))
    held, root_held = np.zeros((F, len(BONES)), dtype=bool), np.zeros(F, dtype=bool)
    for f in progress(range(F)) if progress is not None else range(F):
        c = None if confidence is None else confidence[f]
        root[f], local[f], held[f], root_held[f] = rt(positions[f], c)
    return Motion(root, local, held, root_held, np.asarray(times, dtype=np.float64))


# --- forward kinematics -----------------------------------------------------------------


def forward(skeleton: Skeleton, root: np.ndarray, local: np.ndarray
            ) -> tuple[np.ndarray, np.ndarray]:
    """FK: root (..., 3) metres world, local (..., 19, 3, 3) -> world rotations
    (..., 19, 3, 3) (bone frame -> world) and joint positions (..., 19, 3), metres."""
    W = np.empty_like(local)
    P = np.empty(local.shape[:-1])
    if local.ndim == 3:  # one frame: plain 3 x 3 products are quicker than broadcasting
        W[0], P[0] = local[0], root
        for b in range(1, len(BONES)):
            q = PARENT[b]
            W[b] = W[q] @ local[b]
            P[b] = P[q] + W[q] @ skeleton.offsets[b]
        return W, P
    W[..., 0, :, :], P[..., 0, :] = local[..., 0, :, :], root
    for b in range(1, len(BONES)):
        q = PARENT[b]
        W[..., b, :, :] = W[..., q, :, :] @ local[..., b, :, :]
        P[..., b, :] = P[..., q, :] + W[..., q, :, :] @ skeleton.offsets[b]
    return W, P


def landmarks(skeleton: Skeleton, W: np.ndarray, P: np.ndarray) -> np.ndarray:
    """The 14 landmarks from FK (:func:`forward`): (..., 14, 3) float64, metres, world."""
    out = {}
    for name, (kind, bone) in LANDMARK_AT.items():
        b = B[bone]
        out[name] = P[..., b, :] if kind == "joint" else (
            P[..., b, :] + W[..., b, :, :] @ skeleton.ends[bone])
    mid_hip = 0.5 * (out["l_hip"] + out["r_hip"])
    out["torso"] = 0.5 * (mid_hip + 0.5 * (out["l_shoulder"] + out["r_shoulder"]))
    return np.stack([out[n] for n in JOINTS], axis=-2)
