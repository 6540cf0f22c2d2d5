"""Soccer kicks for the studio's actor, keyframed from published kinematics.

Two kicks, each with either foot and a power from 0 (gentle) to 1 (full):

- ``drive``: the instep drive. A run-up of two steps at about 30 degrees to the line
  of the shot, the plant foot set beside the ball, the kicking leg wound up (hip
  extended, knee flexed to about 100 degrees), swung through with the knee extending
  and the ankle plantar-flexed (the laces meet the ball), a follow-through that lifts
  the leg, and a landing step. Foot speed at contact 10-20 m/s.
- ``pass``: the side-foot pass. A shorter, straight run-up of two steps; the kicking
  leg turned out at the hip and the foot at the ankle so that its inside meets the
  ball; a pendulum swing with less knee flexion. Foot speed at contact 6-12 m/s.

The angle curves follow the instep-kick kinematics reviewed by Lees, Asai, Andersen,
Nunome & Sterzing (2010, J Sports Sci 28:805) and Kellis & Katis (2007, J Sports Sci
Med 6:154): maximum knee flexion of 90-110 degrees at the end of the backswing, the
hip then moving from about 30 degrees of extension to flexion while the knee
extends, the ankle plantar-flexed; the support foot 0.2-0.35 m beside the ball and a
little behind it. The swing's duration is chosen so that the foot's contact point
(see :data:`CONTACT`) moves at the power's speed at contact (foot speed, not joint
angles, is what the literature reports across players). The knee's flexion at
contact is solved so that the contact point passes at :data:`STRIKE_HEIGHT`: about
84 degrees for the drive and 60 for the pass with this pelvis height, more than the
20-50 degrees measured in players (whose trunk leans back and whose pelvis rises on
the kicking side further than these clips').

Legs are placed by inverse kinematics from ankle paths: footholds for the stance
feet (planted, flat: no sliding), arcs between them for the steps, and for the
kicking leg the path that its hip and knee angles give. Everything is built as
:class:`~app.studio.motion.Clip` keys, so the clips play, blend and join programs like
the motion-capture ones. Each clip also carries where the ball must lie
(:attr:`SoccerClip.ball`, on the floor) and when its foot reaches it
(:attr:`SoccerClip.strike`): the demo puts the ball there before each shot.

Frames: world Z up, metres, the shot along +Y (towards the goal); bone frames as in
``app/studio/skeleton.py`` (x forward, y up, z the subject's right).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import PchipInterpolator
from scipy.spatial.transform import Rotation

from app.studio.motion import Clip, MotionError
from app.studio.skeleton import FACING_Y, B, Skeleton

KINDS = ("drive", "pass")
SPEEDS = {"drive": (10.0, 20.0), "pass": (6.0, 12.0)}
"""Foot speed at contact (m/s) at power 0 and 1: instep kicks from a firm pass to a
full shot (16-22 m/s in skilled players), side-foot passes 6-12 m/s."""

BALL = (0.10, 0.20)
"""Where the ball lies (x, y), metres: a little in front of the studio's centre."""
BALL_RADIUS = 0.11

CONTACT = {"drive": (0.6, 0.035, 0.0), "pass": (0.45, 0.04, -0.045)}
"""The point of the foot that meets the ball, in the ankle frame: this fraction of the
way from the ankle to the toe, this far above the sole, and this far to the foot's
outside (metres): the laces for the drive, the inside of the foot for the pass."""

SURFACE = {"drive": 0.045, "pass": 0.0}
"""How far the foot's surface lies in front of that point, metres (half the foot's
thickness over the laces; the inside point is on the surface)."""

STRIKE_HEIGHT = {"drive": 0.13, "pass": 0.11}
"""The contact point's height at the strike, metres: for the drive a little above the
ball's centre, so that the plantar-flexed toe clears the floor; for the pass at it."""

TOE_CLEARANCE = 0.01
"""The kicking toe's least height through the strike, metres."""

KEY_HZ = 120.0
"""Key rate of the generated clips."""


@dataclass(frozen=True, eq=False)
class SoccerClip(Clip):
    """A kick clip: a :class:`Clip` plus where its ball lies and when it is struck.

    Attributes:
        ball: (2,) float64, metres, the ball's resting point (its centre is
            ``BALL_RADIUS`` above it).
        strike: seconds into the clip when the foot's contact point reaches the ball.
        foot: ``"r"`` or ``"l"``, the kicking foot. kind: ``"drive"`` or ``"pass"``.
        foot_speed: m/s, the contact point's speed at the strike.
    """

    ball: np.ndarray = None  # type: ignore[assignment]
    strike: float = 0.0
    foot: str = "r"
    kind: str = "drive"
    foot_speed: float = 0.0


def parse_name(name: str) -> tuple[str, str] | None:
    """``"drive"`` / ``"drive_l"`` / ``"pass"`` / ``"pass_l"`` -> (kind, foot), else None."""
    kind, _, side = name.partition("_")
    if kind not in KINDS or side not in ("", "l", "r"):
        return None
    return kind, side or "r"


def names() -> list[str]:
    return [f"{k}{s}" for k in KINDS for s in ("", "_l")]


def target_speed(kind: str, power: float) -> float:
    lo, hi = SPEEDS[kind]
    return lo + (hi - lo) * float(power)


# --- small geometry -----------------------------------------------------------------


def _rz(deg):
    return Rotation.from_rotvec(np.outer(np.radians(np.atleast_1d(deg)), [0.0, 0.0, 1.0]))


def _rx(deg):
    return Rotation.from_rotvec(np.outer(np.radians(np.atleast_1d(deg)), [1.0, 0.0, 0.0]))


def _ry(deg):
    return Rotation.from_rotvec(np.outer(np.radians(np.atleast_1d(deg)), [0.0, 1.0, 0.0]))


def _unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _frame(y_axis, x_hint):
    """(K, 3, 3) bone -> world: columns x (``x_hint`` made normal to y), y, z = x cross y."""
    y = _unit(y_axis)
    x = _unit(x_hint - np.sum(x_hint * y, axis=-1, keepdims=True) * y)
    z = np.cross(x, y)
    return np.stack([x, y, z], axis=-1)


def _curve(keys: list[tuple[float, float]], t: np.ndarray) -> np.ndarray:
    """A smooth, overshoot-free curve through (time, value) keys, held beyond them."""
    kt = np.array([k[0] for k in keys])
    kv = np.array([k[1] for k in keys], dtype=np.float64)
    return PchipInterpolator(kt, kv, extrapolate=False)(np.clip(t, kt[0], kt[-1]))


def _path(keys, t):
    """(K, D) curves through (time, vector) keys, each coordinate as :func:`_curve`."""
    vec = np.array([k[1] for k in keys], dtype=np.float64)
    return np.stack([_curve([(k[0], v[i]) for k, v in zip(keys, vec, strict=True)], t)
                     for i in range(vec.shape[1])], axis=-1)


def _leg_ik(hip, ankle, knee_dir, thigh, shank):
    """Knee positions (K, 3) for ankle targets (clamped to the leg's reach) and the
    reached ankles: the knee in the plane of hip, ankle and ``knee_dir``, on its side."""
    d_vec = ankle - hip
    u, d = _unit(d_vec), np.linalg.norm(d_vec, axis=-1)
    d = np.minimum(d, (thigh + shank) * 0.9995)
    ankle = hip + u * d[:, None]
    cos_a = np.clip((thigh**2 + d**2 - shank**2) / (2 * thigh * d), -1.0, 1.0)
    n = _unit(knee_dir - np.sum(knee_dir * u, axis=-1, keepdims=True) * u)
    knee = hip + thigh * (cos_a[:, None] * u + np.sqrt(1 - cos_a**2)[:, None] * n)
    return knee, ankle


# --- the kick ----------------------------------------------------------------------


@dataclass(frozen=True)
class _Plan:
    """Times (s, strike at 0) and places of one kick (right-footed; mirrored later)."""

    approach_deg: float  # run-up heading from +Y towards +X (it comes from behind-left)
    stride: float  # metres between the run-up's footholds
    step_s: float  # seconds per run-up step
    plant: tuple[float, float]  # plant foot's foothold from the ball (x, y)
    knee_back: float  # knee flexion at the top of the backswing, degrees
    hip_back: float  # hip extension then, degrees
    knee_hit: float  # knee flexion at contact
    hip_hit: float  # hip flexion at contact
    plantar: float  # ankle plantar flexion through the swing, degrees
    turn_out: float  # hip external rotation of the kicking leg (side foot), degrees
    foot_out: float  # and the foot's turn at the ankle, degrees
    follow_hip: float  # hip flexion at the end of the follow-through


PLANS = {
    "drive": _Plan(approach_deg=30.0, stride=0.45, step_s=0.34, plant=(-0.27, -0.06),
                   knee_back=105.0, hip_back=28.0, knee_hit=32.0, hip_hit=25.0,
                   plantar=45.0, turn_out=0.0, foot_out=0.0, follow_hip=65.0),
    "pass": _Plan(approach_deg=0.0, stride=0.40, step_s=0.38, plant=(-0.26, -0.04),
                  knee_back=55.0, hip_back=25.0, knee_hit=18.0, hip_hit=12.0,
                  plantar=0.0, turn_out=80.0, foot_out=10.0, follow_hip=45.0),
}


def kick_clip(skeleton: Skeleton, kind: str = "drive", foot: str = "r", power: float = 0.8,
              ball: tuple[float, float] = BALL, name: str = "") -> SoccerClip:
    """One kick (see the module docstring); ``power`` in [0, 1] sets the foot's speed."""
    if kind not in KINDS:
        raise MotionError(f"kick: unknown kind {kind!r}; expected one of {KINDS}")
    if foot not in ("r", "l"):
        raise MotionError(f"kick: foot {foot!r}: expected 'r' or 'l'")
    if not 0.0 <= float(power) <= 1.0:
        raise MotionError(f"kick {kind}: power {power!r}: expected 0 to 1")
    want = target_speed(kind, power)
    swing = 0.16 if kind == "drive" else 0.22  # first guess: backswing top -> contact
    knee, back = PLANS[kind].knee_hit, 0.14
    for _ in range(10):
        # fixed-point steps: the foot's speed goes as 1 / the swing's time; the contact
        # point's height at the strike with the knee's flexion (about 5 mm a degree);
        # the plant foot's place beside the ball with the pelvis' place behind it
        fields, height, plant_dy = _build(skeleton, kind, foot, swing, knee, back, ball, name)
        swing *= fields["foot_speed"] / want
        knee += (STRIKE_HEIGHT[kind] - height) / 0.005
        back += PLANS[kind].plant[1] - plant_dy
    # only the last is made a clip (a Clip builds its interpolators)
    return SoccerClip(**_build(skeleton, kind, foot, swing, knee, back, ball, name)[0])


def _build(sk: Skeleton, kind: str, foot: str, swing: float, knee_hit: float, back: float,
           ball, name: str) -> tuple[dict, float, float]:
    """The :class:`SoccerClip`'s fields for a swing of ``swing`` s (backswing top to
    strike), the knee flexed ``knee_hit`` degrees at the strike and the pelvis ``back``
    m behind the plant foot; also the contact point's height at the strike and the
    plant foot's place ahead of the ball (y, m)."""
    plan = PLANS[kind]
    body = sk.body
    bx, by = float(ball[0]), float(ball[1])
    t_plant = -max(0.11, 0.85 * swing)  # the plant lands as the swing starts
    t_top = -swing  # top of the backswing
    t_follow = max(0.1, 1.2 * swing)
    t_land = 0.55
    t_end = 1.25
    step = plan.step_s
    t_start = t_plant - 2 * step - 0.35
    t = np.arange(t_start, t_end + 1e-9, 1.0 / KEY_HZ)
    t = np.union1d(t, [0.0])  # a key exactly at the strike
    K = len(t)

    # footholds (ankle ground points), right-footed frame, ball at (0, 0)
    ang = np.radians(plan.approach_deg)
    run = np.array([np.sin(ang), np.cos(ang)])  # direction of the run-up (towards +Y, +X)
    plant = np.array(plan.plant)
    kick_prev = plant + np.array([0.2, 0.0]) - run * plan.stride  # right foot, step 1
    plant_prev = plant - 2 * run * plan.stride  # left foot at the start
    kick_start = kick_prev - run * plan.stride  # right foot at the start
    kick_land = plant + np.array([0.3, 0.4])  # the kicking foot lands ahead ...
    plant_end = plant + np.array([0.05, 0.45])  # ... and the plant foot steps up beside it
    heading = np.degrees(np.arctan2(run[0], run[1]))  # deg from +Y towards +X

    # times: right step (start -> kick_prev), left step (plant_prev -> plant), swing
    r1 = (t_plant - 2 * step, t_plant - step)  # right foot in the air
    l1 = (t_plant - step, t_plant)  # left foot in the air (plant step)
    # ankle ground tracks per foot: (time, xy) keys with flight arcs between holds
    left_holds = [(t_start, plant_prev), (l1[0], plant_prev), (l1[1], plant),
                  (t_land + 0.05, plant), (t_land + 0.45, plant_end), (t_end, plant_end)]
    ankle_h = body.ankle_height

    def track(holds, lift):
        xy = _path([(tt, p) for tt, p in holds], t)
        z = np.full(K, ankle_h)
        for (ta, pa), (tb, pb) in zip(holds[:-1], holds[1:], strict=True):
            if tb > ta and np.linalg.norm(np.asarray(pb) - pa) > 1e-6:
                s = np.clip((t - ta) / (tb - ta), 0.0, 1.0)
                z += lift * np.sin(np.pi * s) * ((t > ta) & (t < tb))
        return np.column_stack([xy, z])

    toe_off = l1[0] + 0.3 * step  # the kicking foot leaves the ground in the last stride
    left = track(left_holds, 0.10)
    right_run = track([(t_start, kick_start), (r1[0], kick_start), (r1[1], kick_prev),
                       (toe_off, kick_prev), (t_land, kick_land), (t_end, kick_land)], 0.12)

    # the pelvis: between the feet, ahead of the stance foot, lowered in the kick
    hip_h = body.hip_height
    root_keys = [
        (t_start, np.r_[0.5 * (plant_prev + kick_start) + 0.05 * run, hip_h - 0.01]),
        (r1[0] + 0.05, np.r_[0.5 * (plant_prev + kick_start) + 0.15 * run, hip_h - 0.02]),
        (l1[0], np.r_[0.5 * (plant_prev + kick_prev) + 0.2 * run, hip_h - 0.03]),
        (t_plant, np.r_[plant + np.array([0.11, -back - 0.08]), hip_h - 0.08]),
        (0.0, np.r_[plant + np.array([0.16, -back]), hip_h - 0.06]),
        (t_follow, np.r_[plant + np.array([0.2, 0.16 - back]), hip_h - 0.06]),
        (t_land, np.r_[0.5 * (plant + kick_land) + np.array([0.05, 0.05]), hip_h - 0.05]),
        (t_land + 0.5, np.r_[0.5 * (plant_end + kick_land), hip_h - 0.01]),
        (t_end, np.r_[0.5 * (plant_end + kick_land), hip_h - 0.005]),
    ]
    root = _path(root_keys, t)
    yaw = _curve([(t_start, heading), (t_plant, 0.6 * heading), (0.0, -8.0),
                  (t_follow, -12.0), (t_land + 0.3, 0.0), (t_end, 0.0)], t)
    lean = _curve([(t_start, 4.0), (t_plant, -6.0), (0.0, -12.0), (t_follow, -15.0),
                   (t_land + 0.3, 0.0), (t_end, 0.0)], t)  # trunk pitch, + forward
    # the pelvis faces +Y turned by yaw (degrees from +Y towards +X: a turn about -Z)
    W_root = (Rotation.from_rotvec(np.outer(np.radians(-yaw), [0, 0, 1])).as_matrix()
              @ FACING_Y)

    # the kicking leg's sagittal angles (hip flexion +, knee flexion +)
    t_wind = 0.5 * (toe_off + t_top)  # half way through the wind-up
    hip_deg = _curve([(t_start, 0.0), (toe_off, -20.0), (t_wind, -0.8 * plan.hip_back),
                      (t_top, -plan.hip_back), (0.0, plan.hip_hit),
                      (t_follow, plan.follow_hip), (t_land - 0.1, 25.0), (t_land, 10.0),
                      (t_end, 0.0)], t)
    knee_deg = _curve([(t_start, 40.0), (toe_off, 40.0), (t_wind, 0.85 * plan.knee_back),
                       (t_top, plan.knee_back), (0.0, knee_hit),
                       (t_follow, 8.0), (t_land - 0.1, 15.0), (t_land, 5.0),
                       (t_end, 5.0)], t)
    swing_on = _curve([(t_start, 0.0), (toe_off - 0.06, 0.0), (toe_off + 0.06, 1.0),
                       (t_land - 0.12, 1.0), (t_land, 0.0), (t_end, 0.0)], t)

    hips = {s: root + np.einsum("kij,j->ki", W_root, sk.offsets[B[f"{s}_hip"]])
            for s in ("r", "l")}
    fwd = W_root[:, :, 0]  # the pelvis' forward
    up = np.array([0.0, 0.0, 1.0])
    kick_dir = np.array([0.0, 1.0, 0.0])
    # the swing's ankle path: the hip and knee angles in the vertical plane of the shot
    th, tk = np.radians(hip_deg), np.radians(knee_deg)
    swing_ankle = (hips["r"]
                   + body.thigh * (np.sin(th)[:, None] * kick_dir - np.cos(th)[:, None] * up)
                   + body.lower_leg * (np.sin(th - tk)[:, None] * kick_dir
                                       - np.cos(th - tk)[:, None] * up))
    # after the landing the foot is planted at kick_land
    land = np.r_[kick_land, ankle_h]
    w_land = np.clip((t - (t_land - 0.08)) / 0.08, 0.0, 1.0)[:, None]
    swing_ankle = (1 - w_land) * swing_ankle + w_land * land
    right = (1 - swing_on[:, None]) * right_run + swing_on[:, None] * swing_ankle
    # the swing leg's ankle may not sink into the floor
    right[:, 2] = np.maximum(right[:, 2], ankle_h)

    mats = np.zeros((K, 13, 3, 3))
    mats[:, 0] = W_root
    for side in ("r", "l"):
        ankle = right if side == "r" else left
        kicking = side == "r"
        # external rotation: the right knee (and foot) turned towards +X, about -Z
        turn = -plan.turn_out * swing_on if kicking else np.zeros(K)
        knee_dir = Rotation.from_rotvec(np.outer(np.radians(turn), [0, 0, 1])).apply(fwd)
        knee, ankle = _leg_ik(hips[side], ankle, knee_dir, body.thigh, body.lower_leg)
        W_thigh = _frame(hips[side] - knee, knee_dir)
        W_shank = np.stack([np.cross(_unit(knee - ankle), W_thigh[:, :, 2]),
                            _unit(knee - ankle), W_thigh[:, :, 2]], axis=-1)
        # the foot: flat on the ground along the pelvis' heading, or (kicking leg in the
        # swing) plantar-flexed / turned out relative to the shank
        flat = _frame(np.broadcast_to(up, (K, 3)).copy(), fwd)
        if kicking:
            # the foot is set (plantar-flexed, or turned out) through the swing, and
            # flat again before it lands
            set_on = _curve([(t_start, 0.0), (toe_off, 0.0), (t_top, 1.0), (t_follow, 1.0),
                             (t_follow + 0.15, 0.0), (t_end, 0.0)], t)
            plantar = plan.plantar * set_on
            out = plan.foot_out * set_on
            if kind == "pass":
                # the side foot: level, turned out square to the line of the pass
                turned = Rotation.from_rotvec(np.outer(-np.radians(plan.turn_out
                                                                    + plan.foot_out),
                                                        [0, 0, 1])).apply(fwd)
                swung = _frame(np.broadcast_to(up, (K, 3)).copy(), turned)
                swung = (1 - set_on[:, None, None]) * flat + set_on[:, None, None] * swung
            else:
                rel = (_ry(-out) * _rz(-plantar)).as_matrix()  # right foot: -y turns out
                swung = W_shank @ rel
            w = swing_on[:, None, None]
            # blend the two frames by their rotation (slerp-free: re-orthonormalise)
            mix = (1 - w) * flat + w * swung
            u_, _, vt = np.linalg.svd(mix)
            W_foot = u_ @ vt
        else:
            W_foot = flat
        bone = {"hip": B[f"{side}_hip"], "knee": B[f"{side}_knee"], "ankle": B[f"{side}_ankle"]}
        mats[:, bone["hip"]] = np.einsum("kji,kjl->kil", W_root, W_thigh)
        mats[:, bone["knee"]] = np.einsum("kji,kjl->kil", W_thigh, W_shank)
        mats[:, bone["ankle"]] = np.einsum("kji,kjl->kil", W_shank, W_foot)

    # trunk: lean (about the pelvis' right axis: bone z), a twist back before the strike
    twist = _curve([(t_start, 0.0), (t_plant, 12.0), (0.0, -10.0), (t_follow, -18.0),
                    (t_land + 0.3, 0.0), (t_end, 0.0)], t)
    chest = _ry(twist) * _rz(-lean)
    mats[:, B["chest"]] = chest.as_matrix()
    mats[:, B["neck"]] = _rz(0.6 * lean).as_matrix()
    # arms: the run-up's swing, then the arm opposite the kicking leg out and up, the
    # other back across (balance)
    run_phase = np.clip((t - t_start) / (t_plant - t_start), 0.0, 1.0)
    arm_swing = 25.0 * np.sin(2 * np.pi * run_phase) * (run_phase < 1)
    l_out = _curve([(t_start, 15.0), (t_plant - step, 25.0), (t_plant, 60.0), (0.0, 75.0),
                    (t_follow, 70.0), (t_land + 0.3, 20.0), (t_end, 12.0)], t)
    r_out = _curve([(t_start, 15.0), (t_plant, 30.0), (0.0, 35.0), (t_follow, 30.0),
                    (t_land + 0.3, 15.0), (t_end, 12.0)], t)
    r_fwd = _curve([(t_start, 0.0), (t_plant, -20.0), (0.0, 25.0), (t_follow, 40.0),
                    (t_land + 0.3, 5.0), (t_end, 5.0)], t)
    mats[:, B["l_shoulder"]] = (_rz(arm_swing + 10.0) * _rx(l_out)).as_matrix()
    mats[:, B["r_shoulder"]] = (_rz(-arm_swing + r_fwd) * _rx(-r_out)).as_matrix()
    for s in ("l", "r"):
        mats[:, B[f"{s}_elbow"]] = _rz(np.full(K, 30.0)).as_matrix()

    if foot == "l":
        mats, root = _mirror(mats, root)
    root = root + np.array([bx, by, 0.0])
    quats = Rotation.from_matrix(mats.reshape(-1, 3, 3)).as_quat().reshape(K, 13, 4)
    times = t - t[0]
    strike = float(-t[0])
    # where the contact point is at the strike, and how fast it moves
    W, P = sk.forward(root, Rotation.from_quat(quats.reshape(-1, 4)))
    a = B[f"{foot}_ankle"]
    mirror = np.array([1.0, 1.0, -1.0 if foot == "l" else 1.0])
    point = contact_point(sk, kind, foot, W, P)
    # the strike: the instep point's lowest on its way through, near the key at 0
    near = np.flatnonzero(np.abs(times - strike) <= 0.6 * swing)
    k0 = int(near[np.argmin(point[near, 2])])
    strike = float(times[k0])
    toe = P[:, a] + np.einsum("kij,j->ki", W[:, a], sk.toe_tip * mirror)
    toe_low = float(np.min(toe[near, 2]))
    vel = np.gradient(point, times, axis=0)
    speed = float(np.linalg.norm(vel[k0]))
    # the ball sits just in front of the foot's surface there, up the pitch, on the floor
    ball_xy = point[k0, :2] + np.array([0.0, BALL_RADIUS + SURFACE[kind]])
    # shift the whole clip so the ball lies exactly where asked
    shift = np.array([bx, by]) - ball_xy
    root[:, :2] += shift
    label = name or (f"{kind}" + ("_l" if foot == "l" else ""))
    fields = dict(name=label, times=times, root=root, quats=quats, loop=False,
                  ball=np.array([bx, by]), strike=strike, foot=foot, kind=kind,
                  foot_speed=speed)
    plant_at = P[k0, B[f"{'l' if foot == 'r' else 'r'}_ankle"], 1]
    # the height the clip misses: the instep point's from STRIKE_HEIGHT, or more where
    # the toe would scrape the floor
    height = float(point[k0, 2]) + min(0.0, toe_low - TOE_CLEARANCE)
    return fields, height, float(plant_at - ball_xy[1])


def contact_point(sk: Skeleton, kind: str, foot: str, W: np.ndarray, P: np.ndarray
                  ) -> np.ndarray:
    """(..., 3) the foot's :data:`CONTACT` point in the world, from bone frames ``W``
    (..., 13, 3, 3) and joints ``P`` (..., 13, 3) (:meth:`Skeleton.forward`)."""
    frac, above, outside = CONTACT[kind]
    local = np.array([frac * sk.toe_tip[0], -sk.body.ankle_height + above,
                      outside * (1.0 if foot == "r" else -1.0)])
    a = B[f"{foot}_ankle"]
    return P[..., a, :] + np.einsum("...ij,j->...i", W[..., a, :, :], local)


def _mirror(mats: np.ndarray, root: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The same motion with left and right exchanged (mirrored in the world's x)."""
    Mw = np.diag([-1.0, 1.0, 1.0])  # world mirror
    Mb = np.diag([1.0, 1.0, -1.0])  # bone-frame mirror (z is the subject's right)
    out = np.empty_like(mats)
    out[:, 0] = Mw @ mats[:, 0] @ Mb
    swap = {B["r_hip"]: B["l_hip"], B["r_knee"]: B["l_knee"], B["r_ankle"]: B["l_ankle"],
            B["r_shoulder"]: B["l_shoulder"], B["r_elbow"]: B["l_elbow"]}
    swap.update({v: k for k, v in swap.items()})
    for j in range(1, 13):
        out[:, swap.get(j, j)] = Mb @ mats[:, j] @ Mb
    root = root * np.array([-1.0, 1.0, 1.0])
    return out, root
