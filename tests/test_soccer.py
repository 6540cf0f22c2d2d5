"""The studio's soccer kicks: the clips' kinematics, the program syntax, where the ball
is laid, and what the physics makes of the actor's exact landmarks (no rendering)."""

import numpy as np
import pytest

from app.live.shots import ShotStager, Strike, shots
from app.studio import soccer
from app.studio.motion import MotionError
from app.studio.program import Program, parse_program
from app.studio.scene import Scene
from app.studio.skeleton import B, Skeleton
from mocap.model import JOINTS, Body, J, Pose
from physics.world import World

SK = Skeleton.from_body(Body.default())


def kinematics(clip):
    W, P = SK.forward(clip.root, clip.rotations())
    return W, P, SK.landmarks(W, P)


def instep(clip, W, P):
    return soccer.contact_point(SK, clip.kind, clip.foot, W, P)


CASES = [("drive", "r", 1.0), ("drive", "r", 0.0), ("drive", "l", 0.6),
         ("pass", "r", 0.5), ("pass", "l", 1.0)]


@pytest.mark.parametrize("kind,foot,power", CASES)
def test_a_kick_strikes_its_ball_at_the_powers_speed(kind, foot, power):
    ball = (0.1 if foot == "r" else -0.1, 0.2)
    clip = soccer.kick_clip(SK, kind, foot, power, ball=ball)
    W, P, L = kinematics(clip)
    k = int(np.argmin(np.abs(clip.times - clip.strike)))
    point = instep(clip, W, P)
    speed = np.linalg.norm(np.gradient(point, clip.times, axis=0)[k])
    # the foot's speed at the strike is the power's, within the 6-20 m/s of real kicks
    assert speed == pytest.approx(soccer.target_speed(kind, power), rel=0.03)
    assert 6.0 <= speed <= 20.5
    # the instep point passes just behind the ball, low, moving up the pitch
    assert np.hypot(*(point[k, :2] - ball + [0, soccer.BALL_RADIUS + soccer.SURFACE[kind]])) < 0.03
    assert 0.08 < point[k, 2] < 0.16
    v = np.gradient(point, clip.times, axis=0)[k]
    assert v[1] > 0.9 * np.linalg.norm(v[:2])
    # the plant foot is set beside the ball (its outside), a little behind it
    other = "l" if foot == "r" else "r"
    plant = P[k, B[f"{other}_ankle"]]
    side = -1.0 if foot == "r" else 1.0
    assert 0.15 < side * (plant[0] - ball[0]) < 0.35
    assert -0.15 < plant[1] - ball[1] < 0.05
    # ... and stays planted through the swing (no sliding), while nothing goes through
    # the floor and the kicking toe clears it
    during = np.abs(clip.times - clip.strike) < 0.1
    assert np.ptp(P[during, B[f"{other}_ankle"]], axis=0).max() < 0.005
    assert SK.lowest(W, P).min() > -0.01
    assert L[during, J[f"{foot}_foot"], 2].min() > 0.0


def test_more_power_is_a_faster_swing_and_the_left_foot_mirrors_the_right():
    speeds = [soccer.kick_clip(SK, "drive", "r", p).foot_speed for p in (0.0, 0.5, 1.0)]
    assert speeds[0] < speeds[1] < speeds[2]
    r = soccer.kick_clip(SK, "drive", "r", 0.7, ball=(0.1, 0.2))
    lft = soccer.kick_clip(SK, "drive", "l", 0.7, ball=(-0.1, 0.2))
    Lr, Ll = kinematics(r)[2], kinematics(lft)[2]
    mirror = [J[n.replace("l_", "#").replace("r_", "l_").replace("#", "r_")] for n in JOINTS]
    flipped = Ll[:, mirror] * np.array([-1.0, 1.0, 1.0])
    assert np.abs(flipped - Lr).max() < 0.02


def test_program_items_take_a_power_and_bad_ones_are_named():
    scene = Scene.load()
    prog = Program("drive@0.3,walk,pass_l", SK, scene.motion)
    strikes = prog.strikes(prog.preroll + 2 * prog.period)
    assert [c.name for _, c in strikes] == ["drive@0.3", "pass_l"] * 2
    assert strikes[1][1].ball[0] < 0 < strikes[0][1].ball[0]  # the left foot's ball
    assert strikes[2][0] - strikes[0][0] == pytest.approx(prog.period)
    assert strikes[0][1].foot_speed == pytest.approx(soccer.target_speed("drive", 0.3), rel=0.03)
    for bad, words in (("drive@2", "POWER"), ("drive@x", "POWER"), ("walk@0.5", "soccer"),
                       ("dribble", "unknown motion")):
        with pytest.raises(MotionError, match=words):
            Program(bad, SK, scene.motion)
    assert parse_program("drive@0.5:4") == [("drive@0.5", 4.0)]


def _truth_poses(clip, fps=15.0):
    times = np.arange(0.0, clip.duration, 1.0 / fps)
    out = []
    for i, t in enumerate(times):
        m = clip.sample(t)
        W, P = SK.forward(m.root, m.rots)
        out.append(Pose(SK.landmarks(W, P), np.ones(len(JOINTS)), t=float(t), frame=i))
    return out


@pytest.mark.parametrize("kind,foot,power,least,where", [
    ("drive", "r", 0.9, 15.0, "instep"), ("drive", "l", 0.7, 12.0, "instep"),
    ("drive", "r", 0.0, 9.0, "instep"), ("pass", "l", 0.7, 8.0, "side")])
def test_the_actors_own_landmarks_score(kind, foot, power, least, where):
    """The clip's exact landmarks at 15 fps, through the physics, with the ball laid by
    the stager: one kick by the kicking foot, fast, into the goal."""
    ball = (0.1 if foot == "r" else -0.1, 0.2)
    clip = soccer.kick_clip(SK, kind, foot, power, ball=ball)
    stager = ShotStager([Strike(clip.strike, ball, clip.name)], lead=1.0)
    world = World(ball_rest=(3.0, -3.0), hooks=[stager])  # laid by the stager, not here
    events = []
    try:
        for pose in _truth_poses(clip):
            events += [e.to_json() for e in world.step_frame(pose)]
        for _ in range(30):  # the flight
            events += [e.to_json() for e in world.step_frame(None)]
    finally:
        world.close()
    assert len(stager.laid) == 1
    got = shots(events)
    assert len(got) == 1, events
    s = got[0]
    assert s["bone"] == f"{foot}_foot"
    assert s["foot_point"] == where
    assert s["ball_speed"] > least
    assert s["goal"], events
