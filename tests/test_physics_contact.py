"""Contact realism: ball / foot speed for toe, instep and side-foot strikes (real PyBullet).

Each kick is a rigid leg swung about the hip's left-right axis at a constant rate,
sampled at 15 fps as the engine gives poses. The leg is posed so that the chosen point
of the foot capsule (the toe tip; the instep 9 cm below the ankle of a pointed foot;
the inside of a foot turned out 80 degrees) touches the ball exactly at the arc's
lowest point. Foot speed is that point's speed computed from the poses (hip distance
times the swing rate; for the toe kick the toe tip's own speed), never the detector's.
"""

import numpy as np
import pytest

from mocap.model import JOINTS, Body, J, Pose
from physics import skeleton
from physics.config import PhysicsConfig
from physics.world import World

FPS = 15
CFG = PhysicsConfig.default()
BODY = Body.default()
RB = CFG.ball.radius
RF = CFG.avatar.radius["foot"]
FOOT = skeleton.ankle_to_toe(BODY, CFG.avatar.ankle_from_heel)
ALONG = 0.09  # m from the ankle: where the instep and the inside of the foot strike
TURN = 80.0  # degrees the side-foot kick's foot is turned out from the swing direction


def leg_at_contact(kind: str, turn: float = TURN):
    """The leg at the lowest point, touching the ball (centred at (0, 0, RB)).

    Returns hip, knee, toe, the contact point on the foot's surface (3,) each, metres,
    and the foot point the event must name.
    """
    up = np.array([0.0, 0.0, 1.0])
    if kind == "toe":  # shank vertical, foot level, pointing along the swing
        ankle = np.array([0.0, 0.0, RB])
        toe = ankle + [0.0, FOOT, 0.0]
        point, normal = toe, np.array([0.0, 1.0, 0.0])
        knee = ankle + BODY.lower_leg * up
    elif kind == "instep":  # foot pointed straight down, shin leaning forward 20 degrees
        ankle = np.array([0.0, 0.0, RB + ALONG])
        toe = ankle - [0.0, 0.0, FOOT]
        normal = np.array([0.0, 1.0, 0.0])
        point = ankle - [0.0, 0.0, ALONG] + RF * normal
        lean = np.radians(20.0)
        knee = ankle + BODY.lower_leg * np.array([0.0, np.sin(lean), np.cos(lean)])
    elif kind == "side":  # straight leg, foot level, turned out: its inside faces the swing
        b = np.radians(turn)
        along = np.array([np.sin(b), np.cos(b), 0.0])
        normal = np.array([-np.cos(b), np.sin(b), 0.0])  # the right foot's inside
        ankle = np.array([0.0, 0.0, RB])
        toe = ankle + FOOT * along
        point = ankle + ALONG * along + RF * normal
        knee = ankle + BODY.lower_leg * up
    else:
        raise ValueError(kind)
    if kind == "side":
        hip = knee + BODY.thigh * up
    else:  # the hip above the contact point, the thigh in the leg's plane
        dy = knee[1] - point[1]
        hip = np.array([knee[0], point[1], knee[2] + np.sqrt(BODY.thigh**2 - dy**2)])
    shift = np.array([0.0, 0.0, RB]) - (point + RB * normal)  # the ball at (0, 0, RB)
    return hip + shift, knee + shift, toe + shift, point + shift, kind


def swing_pose(leg, psi: float) -> np.ndarray:
    """(14, 3): the leg turned by psi radians about the hip's x axis (psi = 0 at the
    contact), both hips known, the rest unknown."""
    hip, knee, toe, _, _ = leg
    c, s = np.cos(psi), np.sin(psi)
    rot = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    pos = np.full((len(JOINTS), 3), np.nan)
    pos[J["r_hip"]] = hip
    pos[J["l_hip"]] = hip - [BODY.hip_width, 0.0, 0.0]
    pos[J["r_knee"]] = hip + rot @ (knee - hip)
    pos[J["r_foot"]] = hip + rot @ (toe - hip)
    return pos


def kick(kind: str, speed: float, phase: float, ball=(0.0, 0.0)):
    """Swing so the contact point moves at ``speed`` m/s; the contact falls ``phase``
    of a frame after a frame. Returns (kick events, the contact point's speed from the
    poses, the toe tip's speed from the poses)."""
    leg = leg_at_contact(kind)
    hip, _, toe, point, _ = leg
    rate = speed / np.linalg.norm((point - hip)[1:])  # rad/s about x
    frames = int(np.ceil(1.4 / (rate / FPS)))
    world = World(CFG, BODY, ball_rest=ball)
    events = []
    try:
        for i, f in enumerate(range(-frames, frames + 1)):
            t = (f + phase) / FPS
            p = swing_pose(leg, rate * t)
            events += world.step_frame(Pose(p, np.ones(len(JOINTS)), t=t, frame=i))
    finally:
        world.close()
    kicks = [e for e in events if e.type == "kick"]
    return kicks, rate * np.linalg.norm((point - hip)[1:]), rate * np.linalg.norm((toe - hip)[1:])


SPEEDS = (5.0, 10.0, 15.0, 20.0)
PHASES = (0.0, 0.37, 0.71)


@pytest.mark.parametrize("kind", ["toe", "instep", "side"])
def test_ball_foot_speed_ratio_is_realistic_and_does_not_fall_with_speed(kind):
    ratios = {}
    for speed in SPEEDS:
        for phase in PHASES:
            kicks, foot, toe_speed = kick(kind, speed, phase)
            assert len(kicks) == 1, (speed, phase, [k.to_json() for k in kicks])
            k = kicks[0]
            assert k.data["bone"] == "r_foot"
            assert k.data["foot_point"] == kind, (speed, phase, k.data)
            ball = float(np.linalg.norm(k.data["ball_velocity"]))
            ratios[speed, phase] = ball / foot
            if kind == "toe":  # the toe tip is the contact point
                assert toe_speed == pytest.approx(foot)
    bad = {key: round(r, 3) for key, r in ratios.items() if not 1.15 <= r <= 1.4}
    assert not bad, bad
    for phase in PHASES:  # 20 m/s is not worse than 5 m/s
        assert ratios[20.0, phase] >= ratios[5.0, phase] - 0.02, ratios


def test_an_off_centre_strike_keeps_its_speed_when_the_foot_is_fast():
    # The ball 5 cm to the side of the toe's path: at 240 Hz alone a 20 m/s toe was
    # 8 cm into the ball before the contact was found and it left 6-12 % slower than
    # at 5 m/s; with the steps split near the ball it leaves as at 5 m/s.
    ratios = {}
    for speed in (5.0, 20.0):
        for phase in PHASES:
            kicks, foot, _ = kick("toe", speed, phase, ball=(0.05, -0.05))
            ratios[speed, phase] = float(np.linalg.norm(kicks[0].data["ball_velocity"])) / foot
    for phase in PHASES:
        assert abs(ratios[20.0, phase] - ratios[5.0, phase]) < 0.02, ratios
    assert all(1.15 <= r <= 1.4 for r in ratios.values()), ratios


def test_bone_point_says_where_on_the_foot():
    for kind, along in (("toe", FOOT), ("instep", ALONG), ("side", ALONG)):
        k = kick(kind, 10.0, 0.37)[0][0]
        a, right, front = k.data["bone_point"]
        assert abs(a - along) < 0.012, (kind, k.data)  # metres from the ankle
        if kind == "instep":  # on the instep's surface, not across
            assert abs(right) < 1e-6 and 0.03 < front <= RF + 1e-6
        if kind == "side":  # the right foot's inside: towards the body's left
            assert -RF - 1e-6 <= right < -0.03 and abs(front) < 0.01


def test_a_turned_out_leg_keeps_its_ankle_and_its_arc():
    # The ankle is placed in the leg's own plane (hip, knee, toe), not the hips' one,
    # and the hierarchical interpolation carries the foot with the thigh's turn.
    hip, knee, toe, _, _ = leg_at_contact("side")
    ankle = knee - [0.0, 0.0, BODY.lower_leg]
    est = skeleton.ankles(knee, toe, np.array([1.0, 0.0, 0.0]), hip, BODY.lower_leg, FOOT)
    assert np.linalg.norm(est - ankle) < 1e-9
    leg = (hip, knee, toe, None, None)
    p0, p1 = swing_pose(leg, -0.7), swing_pose(leg, 0.7)  # a 20 m/s frame
    mid = skeleton.interpolate(p0, p1, np.array([0.25, 0.5, 0.75]))
    for s, pose in zip((0.25, 0.5, 0.75), mid, strict=True):
        truth = swing_pose(leg, -0.7 + 1.4 * s)
        for name in ("r_knee", "r_foot"):
            assert np.linalg.norm(pose[J[name]] - truth[J[name]]) < 1e-9, (s, name)
