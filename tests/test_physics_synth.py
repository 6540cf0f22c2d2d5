"""Synthetic, human-plausible pose recordings for the physics tests and golden files.

Until the virtual studio writes ground-truth takes, the golden recordings in
``assets/recordings/`` are made here: a person with the dimensions of
``configs/body.yaml`` (segment lengths are exact in every frame) stands at the origin
facing +Y and

- ``kick``: steps in with the left foot planted beside the ball, winds the right leg
  up and swings it through the ball with the foot pointed (an instep kick);
- ``wave``: shifts their weight and waves both arms (no foot comes near the ball).

Each is sampled at 15 fps, as the engine delivers poses. Regenerate the files with::

    .venv/bin/python tests/test_physics_synth.py assets/recordings

``kick_cycle_pose`` repeats the kick for long runs (the replay-speed figure).
The tests below check that the generator stays human (segment lengths, feet on the
ground) and that the committed files are what it makes.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from mocap.model import JOINTS, Body, Pose, PoseWriter, Recording
from mocap.model import J as JI
from physics.skeleton import ankle_to_toe

ROOT = Path(__file__).resolve().parent.parent
RECORDINGS = ROOT / "assets" / "recordings"
FPS = 15
ANKLE_FROM_HEEL = 0.25  # as configs/physics.yaml avatar.ankle_from_heel


def _dir(angle: float, lateral: float = 0.0) -> np.ndarray:
    """Unit vector `angle` radians from straight down towards +Y (forward), tilted
    `lateral` radians towards +X."""
    c = np.cos(lateral)
    v = np.array([np.sin(lateral), np.sin(angle) * c, -np.cos(angle) * c])
    return v / np.linalg.norm(v)


def _smooth(x: float) -> float:
    x = min(max(x, 0.0), 1.0)
    return x * x * x * (10 - 15 * x + 6 * x * x)  # minimum jerk


def _keys(t: float, times, values) -> np.ndarray:
    """Minimum-jerk blend between keyframes (held before the first, after the last)."""
    values = [np.asarray(v, dtype=np.float64) for v in values]
    if t <= times[0]:
        return values[0]
    for i in range(1, len(times)):
        if t <= times[i]:
            a = _smooth((t - times[i - 1]) / (times[i] - times[i - 1]))
            return values[i - 1] + (values[i] - values[i - 1]) * a
    return values[-1]


def leg_fk(hip, theta, phi, beta, body: Body):
    """Knee and toe tip of a leg swinging in the sagittal plane.

    theta: hip flexion (thigh forward of straight down), phi: knee flexion, beta: foot
    angle forward of the shank's line, all radians. Returns knee, ankle, toe (3,) each.
    """
    knee = hip + body.thigh * _dir(theta)
    ankle = knee + body.lower_leg * _dir(theta - phi)
    toe = ankle + ankle_to_toe(body, ANKLE_FROM_HEEL) * _dir(theta - phi + beta)
    return knee, ankle, toe


def leg_ik(hip, ankle, body: Body) -> np.ndarray:
    """The knee of a leg from hip to a planted ankle, bent forward (+Y)."""
    a, b = body.thigh, body.lower_leg
    d_vec = ankle - hip
    d = min(np.linalg.norm(d_vec), a + b - 1e-6)
    u = d_vec / np.linalg.norm(d_vec)
    x = (a * a - b * b + d * d) / (2 * d)
    h = np.sqrt(max(a * a - x * x, 0.0))
    fwd = np.array([0.0, 1.0, 0.0])
    n = fwd - np.dot(fwd, u) * u
    return hip + x * u + h * n / np.linalg.norm(n)


def planted_toe(ankle, body: Body) -> np.ndarray:
    """Toe tip of a foot flat on the ground, pointing +Y."""
    return ankle + np.array([0.0, body.foot * (1 - ANKLE_FROM_HEEL), -body.ankle_height])


def assemble(body: Body, pelvis, lean, legs, arms) -> np.ndarray:
    """(14, 3) landmarks from a pelvis point (mid-hip), a backward lean (radians) of the
    trunk, per-leg (knee, toe) and per-arm (elbow, hand) points keyed 'l'/'r'."""
    pos = np.full((len(JOINTS), 3), np.nan)
    pelvis = np.asarray(pelvis, dtype=np.float64)
    up = np.array([0.0, -np.sin(lean), np.cos(lean)])
    side = np.array([body.hip_width / 2, 0.0, 0.0])
    pos[JI["l_hip"]], pos[JI["r_hip"]] = pelvis - side, pelvis + side
    mid_sh = pelvis + 2 * body.shoulder_height * up
    pos[JI["torso"]] = 0.5 * (pelvis + mid_sh)
    sh = np.array([body.shoulder_width / 2, 0.0, 0.0])
    pos[JI["l_shoulder"]], pos[JI["r_shoulder"]] = mid_sh - sh, mid_sh + sh
    pos[JI["head"]] = mid_sh + body.head_top_above_shoulders * up
    for s in "lr":
        pos[JI[f"{s}_knee"]], pos[JI[f"{s}_foot"]] = legs[s]
        pos[JI[f"{s}_elbow"]], pos[JI[f"{s}_hand"]] = arms[s]
    return pos


def arm(shoulder, abduct, flex, bend, body: Body, side: str):
    """Elbow and hand tip: upper arm raised `abduct` sideways and `flex` forward (rad),
    forearm bent `bend` further forward."""
    sx = -1.0 if side == "l" else 1.0
    up_dir = _dir(flex, sx * abduct)
    elbow = shoulder + body.upper_arm * up_dir
    fore = _dir(flex + bend, sx * abduct * 0.8)
    return elbow, elbow + body.forearm * fore


def _arms(pos_sh_l, pos_sh_r, keys_l, keys_r, body):
    return {"l": arm(pos_sh_l, *keys_l, body, "l"), "r": arm(pos_sh_r, *keys_r, body, "r")}


SWING_TIME = 0.26  # s, wind-up to follow-through at speed 1
LIFT = np.radians([-18.0, 15.0, 60.0])
SWING = np.radians([[-30.0, 100.0, 30.0], [42.0, 52.0, 22.0], [75.0, 15.0, 28.0]])
"""Kicking leg (hip flexion, knee flexion, foot angle) at wind-up, contact, follow-through."""


def _swing(u: float) -> np.ndarray:
    """Quadratic through the three SWING keys at u = 0, 0.5, 1."""
    k0, k1, k2 = SWING
    return k0 * (1 - u) * (1 - 2 * u) + k1 * 4 * u * (1 - u) + k2 * u * (2 * u - 1)


def kick_pose(t: float, body: Body, ball=(0.12, 0.30), speed: float = 1.0) -> np.ndarray:
    """The instep kick at time t (s), the ball resting at ``ball`` (x, y): the foot meets
    it about 1.33 s in; ``speed`` scales how fast the leg swings (1.0: the toe peaks at
    ~20 m/s)."""
    bx, by = ball
    hw = body.hip_width / 2
    # The left (support) foot is planted beside the ball, the right starts behind.
    l_ankle = np.array([bx - 0.21, by - 0.28, body.ankle_height])
    r_ankle0 = np.array([bx - 0.03, by - 0.62, body.ankle_height])
    t_w = 1.20  # wind-up reached
    t_c = t_w + 0.5 * SWING_TIME / speed  # contact
    t_f = t_w + SWING_TIME / speed  # follow-through
    pelvis = _keys(t, [0.6, t_w, t_c, t_f, 2.4],
                   [[bx - 0.12, by - 0.45, body.hip_height - 0.02],
                    [bx - 0.10, by - 0.40, body.hip_height - 0.05],
                    [bx - 0.09, by - 0.32, body.hip_height - 0.02],
                    [bx - 0.09, by - 0.25, body.hip_height - 0.01],
                    [bx - 0.09, by - 0.15, body.hip_height - 0.02]])
    lean = float(_keys(t, [0.6, t_w, t_c, t_f, 2.6], [0.02, 0.10, 0.18, 0.22, 0.03]))
    r_hip = pelvis + np.array([hw, 0.0, 0.0])
    l_hip = pelvis - np.array([hw, 0.0, 0.0])
    # right leg: planted until lift-off, a swing in the sagittal plane, planted again
    t_lift, t_land = 0.75, 2.4
    if t < t_lift:
        r_knee, r_toe = leg_ik(r_hip, r_ankle0, body), planted_toe(r_ankle0, body)
    elif t < t_f:
        if t < t_w:  # lift-off: from the planted pose into the wind-up
            w = _smooth((t - t_lift) / (t_w - t_lift))
            r_knee, _, r_toe = leg_fk(r_hip, *(SWING[0] * w + LIFT * (1 - w)), body)
            if w < 1:
                k_ik = leg_ik(r_hip, r_ankle0, body)
                g = min(1.0, 3 * w)
                r_knee = (1 - g) * k_ik + g * r_knee
                r_knee = r_hip + body.thigh * (r_knee - r_hip) / np.linalg.norm(r_knee - r_hip)
                r_toe = (1 - g) * planted_toe(r_ankle0, body) + g * r_toe
        else:  # the swing: one minimum-jerk sweep, fastest at contact (its middle)
            r_knee, _, r_toe = leg_fk(r_hip, *_swing(_smooth((t - t_w) / (t_f - t_w))), body)
    else:
        _, _, toe_f = leg_fk(r_hip, *SWING[2], body)
        r_ankle1 = np.array([bx - 0.02, by + 0.45, body.ankle_height])
        w = _smooth((t - t_f) / (t_land - t_f))
        hover = r_ankle1 + np.array([0.0, 0.0, 0.25 * np.sin(np.pi * w)])
        r_toe = (1 - w) * toe_f + w * planted_toe(hover, body)
        r_knee = leg_ik(r_hip, r_toe - (planted_toe(hover, body) - hover), body)
    l_knee, l_toe = leg_ik(l_hip, l_ankle, body), planted_toe(l_ankle, body)
    mid_sh = pelvis + 2 * body.shoulder_height * np.array([0.0, -np.sin(lean), np.cos(lean)])
    shv = np.array([body.shoulder_width / 2, 0, 0])
    ka = [0.6, t_w, t_c, t_f, 2.8]
    arms = _arms(mid_sh - shv, mid_sh + shv,
                 _keys(t, ka, np.radians([[12, 0, 10], [55, 20, 30], [70, 10, 30], [60, 0, 20],
                                          [12, 0, 10]])),
                 _keys(t, ka, np.radians([[12, 0, 10], [20, -30, 20], [25, 40, 40],
                                          [20, 50, 30], [12, 0, 10]])), body)
    return assemble(body, pelvis, lean, {"l": (l_knee, l_toe), "r": (r_knee, r_toe)}, arms)


def wave_pose(t: float, body: Body, ball=(0.12, 0.30)) -> np.ndarray:
    """Standing behind the ball, shifting weight side to side and waving both arms."""
    bx, by = ball
    hw = body.hip_width / 2
    sway = 0.05 * np.sin(2 * np.pi * 0.5 * t)
    pelvis = np.array([bx - 0.12 + sway, by - 0.55, body.hip_height - 0.015])
    ankles = {"l": np.array([bx - 0.12 - hw - 0.06, by - 0.58, body.ankle_height]),
              "r": np.array([bx - 0.12 + hw + 0.06, by - 0.58, body.ankle_height])}
    hips = {"l": pelvis - [hw, 0, 0], "r": pelvis + [hw, 0, 0]}
    legs = {s: (leg_ik(hips[s], ankles[s], body), planted_toe(ankles[s], body)) for s in "lr"}
    lean = 0.03
    mid_sh = pelvis + 2 * body.shoulder_height * np.array([0.0, -np.sin(lean), np.cos(lean)])
    shv = np.array([body.shoulder_width / 2, 0, 0])
    wl = np.radians(100 + 50 * np.sin(2 * np.pi * 0.8 * t))
    wr = np.radians(100 + 50 * np.sin(2 * np.pi * 0.8 * t + np.pi))
    arms = {"l": arm(mid_sh - shv, wl, 0.2, 0.5, body, "l"),
            "r": arm(mid_sh + shv, wr, 0.2, 0.5, body, "r")}
    return assemble(body, pelvis, lean, legs, arms)


CYCLE_S = 6.0


def kick_cycle_pose(t: float, body: Body, ball=(0.12, 0.30)) -> np.ndarray:
    """Kick after kick, every CYCLE_S seconds: the kick (4 s), then the right foot is
    lifted back over the ball (where the reset has put it again) into the start stance."""
    u = t % CYCLE_S
    if u < 4.0:
        return kick_pose(u, body, ball)
    end, start = kick_pose(4.0, body, ball), kick_pose(0.0, body, ball)
    over = 0.5 * (end + start)
    over[JI["r_knee"], 2] += 0.30
    over[JI["r_foot"], 2] += 0.55
    over[JI["r_foot"], 0] += 0.15
    if u < 5.0:
        w = _smooth(u - 4.0)
        return (1 - w) * end + w * over
    w = _smooth(u - 5.0)
    return (1 - w) * over + w * start


def poses(fn, seconds: float, body: Body, fps: float = FPS, **kw) -> list[Pose]:
    n = int(round(seconds * fps))
    return [Pose(fn(f / fps, body, **kw), np.ones(len(JOINTS)), t=f / fps, frame=f)
            for f in range(n)]


def write(path, pose_list: list[Pose], fps: float = FPS, **header) -> Path:
    path = Path(path)
    with PoseWriter(path, fps=fps, **header) as out:
        for p in pose_list:
            out.write(p)
    return path


GOLDEN = {
    "kick_synthetic.jsonl": (kick_pose, 4.0, {}),
    "wave_synthetic.jsonl": (wave_pose, 4.0, {}),
}


def make_golden(folder: Path) -> list[Path]:
    body = Body.default()
    out = []
    for name, (fn, seconds, kw) in GOLDEN.items():
        out.append(write(folder / name, poses(fn, seconds, body, **kw),
                         source=f"synthetic ({fn.__name__}, tests/test_physics_synth.py)"))
    return out


# --- tests of the generator -----------------------------------------------------


def _lengths(p: np.ndarray) -> dict[str, float]:
    def d(a, b):
        return float(np.linalg.norm(p[JI[a]] - p[JI[b]]))
    return {"thigh": d("r_hip", "r_knee"), "upper_arm": d("r_shoulder", "r_elbow"),
            "forearm": d("r_elbow", "r_hand"), "l_thigh": d("l_hip", "l_knee")}


def test_kick_is_human_sized_and_fast():
    body = Body.default()
    ps = poses(kick_pose, 4.0, body, fps=240)
    for p in ps[::10]:
        seg = _lengths(p.positions)
        assert abs(seg["thigh"] - body.thigh) < 1e-6 and abs(seg["l_thigh"] - body.thigh) < 1e-6
        assert abs(seg["upper_arm"] - body.upper_arm) < 1e-6
        assert abs(seg["forearm"] - body.forearm) < 1e-6
        assert p.positions[JI["l_foot"], 2] > -0.01  # the support foot stays on the ground
    toe = np.array([p.positions[JI["r_foot"]] for p in ps])
    speed = np.linalg.norm(np.diff(toe, axis=0), axis=1) * 240
    assert 13.0 < speed.max() < 22.0  # a strong but human instep kick


def test_wave_keeps_feet_away_from_the_ball():
    body = Body.default()
    for p in poses(wave_pose, 4.0, body):
        for f in ("l_foot", "r_foot"):
            assert np.linalg.norm(p.positions[JI[f]][:2] - np.array([0.12, 0.30])) > 0.3


def test_committed_golden_files_are_what_the_generator_makes(tmp_path):
    made = make_golden(tmp_path)
    for path in made:
        committed = RECORDINGS / path.name
        assert committed.exists(), f"{committed} missing: run tests/test_physics_synth.py"
        assert committed.read_bytes() == path.read_bytes(), (
            f"{committed} differs from the generator: regenerate it"
        )
        assert len(Recording.load(committed)) == int(round(4.0 * FPS))


if __name__ == "__main__":
    folder = Path(sys.argv[1] if len(sys.argv) > 1 else RECORDINGS)
    for p in make_golden(folder):
        print(p)
