"""The avatar kicks the ball: momentum transfer, NaN landmarks, glitches, hooks.

All with real PyBullet worlds; poses are made here (a leg swung about its hip)."""

import numpy as np
import pytest

from mocap.model import JOINTS, J, Pose
from physics.config import PhysicsConfig
from physics.hooks import Hook
from physics.world import World

FPS = 15
LEG = 0.42 + 0.42 + 0.18  # hip to toe of a straight leg, metres


def leg_pose(t: float, speed: float, ball=(0.0, 0.0), known=True) -> np.ndarray:
    """(14, 3): both hips and the right leg, straight, swinging about its hip above the
    ball so the toe passes its lowest point (at ball-centre height) at t = 0 with
    ``speed`` m/s. The rest of the body is unknown."""
    hip = np.array([ball[0], ball[1], 0.11 + LEG])
    psi = np.clip(speed / LEG * t, -1.2, 1.2)
    u = np.array([0.0, np.sin(psi), -np.cos(psi)])
    pos = np.full((len(JOINTS), 3), np.nan)
    pos[J["r_hip"]] = hip
    pos[J["l_hip"]] = hip - np.array([0.18, 0.0, 0.0])
    pos[J["r_knee"]] = hip + 0.42 * u
    if known:
        pos[J["r_foot"]] = hip + LEG * u
    return pos


def run(poses, world=None, **kw):
    world = world or World(ball_rest=(0.0, 0.0), **kw)
    events = []
    try:
        for f, p in enumerate(poses):
            events += world.step_frame(Pose(p, np.ones(len(JOINTS)), t=f / FPS, frame=f))
        return events, world.ball.position.copy()
    finally:
        world.close()


def swing(speed, phase=0.0, frames=28):
    return [leg_pose((f - 14 + phase) / FPS, speed) for f in range(frames)]


@pytest.mark.parametrize("speed", [5.0, 10.0, 15.0])
def test_foot_sweep_exit_speed_ratio(speed):
    ratios = []
    for phase in (0.0, 0.37, 0.71):  # where the contact falls between two frames
        events, _ = run(swing(speed, phase))
        kicks = [e for e in events if e.type == "kick"]
        assert len(kicks) == 1
        k = kicks[0]
        assert k.data["bone"] == "r_foot"
        assert 0.9 * speed < k.data["foot_speed"] < 1.05 * speed
        ratios.append(np.linalg.norm(k.data["ball_velocity"]) / k.data["foot_speed"])
    assert all(1.0 <= r <= 1.6 for r in ratios), ratios
    # tighter: a heavy bone driven through the ball gives 1 + e (ball x foot restitution)
    cfg = PhysicsConfig.default()
    e = cfg.ball.restitution * cfg.avatar.restitution
    assert all(abs(r - (1 + e)) < 0.04 for r in ratios), (ratios, 1 + e)
    assert all(1.2 <= r <= 1.35 for r in ratios), ratios  # measured instep kicks


def test_a_nan_foot_does_not_collide_and_does_not_teleport_into_the_ball():
    poses = swing(10.0)
    for f in range(12, 16):  # the foot is unknown around the contact (frame 14)
        poses[f] = leg_pose((f - 14) / FPS, 10.0, known=False)
    events, ball = run(poses)
    assert not [e for e in events if e.type == "kick"]
    assert np.linalg.norm(ball[:2]) < 1e-3  # the ball never moved


def test_a_bone_reappearing_inside_the_ball_waits_until_clear():
    # The foot is lost, then comes back resting right inside the ball.
    p_in = leg_pose(0.0, 10.0)  # toe at the ball's centre height, at the ball
    p_lost = leg_pose(0.0, 10.0, known=False)
    poses = [leg_pose(-0.5, 10.0)] * 3 + [p_lost] * 3 + [p_in] * 6
    world = World(ball_rest=(0.0, 0.0))
    events, ball = run(poses, world=world)
    assert not [e for e in events if e.type == "kick"]
    assert np.linalg.norm(ball[:2]) < 0.05  # nudged at most, never launched


def test_a_tracking_glitch_does_not_fling_the_ball():
    far = leg_pose(-0.5, 10.0)  # the leg held back
    through = leg_pose(0.0, 10.0)
    beyond = leg_pose(0.4, 10.0)
    # one frame jumps the toe ~5 m through the ball (75 m/s): a glitch
    glitch = far.copy()
    glitch[J["r_foot"]] += np.array([0.0, 5.0, 0.0])
    poses = [far] * 4 + [glitch, far] + [far] * 3
    world = World(ball_rest=(0.0, 0.0))
    events, ball = run(poses, world=world)
    assert not [e for e in events if e.type == "kick"]
    assert np.linalg.norm(ball[:2]) < 1e-3
    assert "r_foot" in {bone for _, bone in world.avatar.glitches}
    del through, beyond


def test_same_poses_same_trajectory_bit_for_bit():
    def trajectory():
        w = World(ball_rest=(0.0, 0.0))
        out = []
        try:
            for f, p in enumerate(swing(12.0, 0.3, frames=40)):
                w.step_frame(Pose(p, np.ones(len(JOINTS)), t=f / FPS, frame=f))
                out.append(np.concatenate([w.ball.position, w.ball.velocity, w.ball.spin]))
        finally:
            w.close()
        return np.array(out)

    a, b = trajectory(), trajectory()
    assert np.array_equal(a, b)
    assert np.linalg.norm(a[-1, :2]) > 5.0  # it was kicked


class _Log(Hook):
    def __init__(self):
        self.calls = []

    def before_step(self, world, pose):
        self.calls.append("before_step")

    def before_substep(self, world, k):
        self.calls.append(f"before_substep {k}")

    def after_substep(self, world, k):
        self.calls.append(f"after_substep {k}")

    def after_step(self, world, events):
        self.calls.append("after_step")


def test_hooks_run_in_the_documented_order():
    log = _Log()
    cfg = PhysicsConfig.default()
    with World(cfg, hooks=[log]) as w:
        w.step_frame(None)
        n = cfg.time.substeps
        expected = ["before_step"]
        for k in range(n):
            expected += [f"before_substep {k}", f"after_substep {k}"]
        assert log.calls == expected + ["after_step"]
        assert w.t == pytest.approx(cfg.time.frame_dt)


def test_world_state_describes_ball_bones_and_goal():
    with World() as w:
        w.step_frame(Pose(leg_pose(-0.3, 10.0), np.ones(len(JOINTS))))
        s = w.state()
        assert s.ball.position.shape == (3,) and s.ball.orientation.shape == (4,)
        names = list(s.bones.names)
        i = names.index("r_foot")
        assert s.bones.tracked[i] and s.bones.colliding[i]
        assert not s.bones.tracked[names.index("head")]  # its landmarks are unknown
        toe = leg_pose(-0.3, 10.0)[J["r_foot"]]
        tip = s.bones.centre[i] + s.bones.axis[i] * (s.bones.half_length[i] + s.bones.radius[i])
        assert np.linalg.norm(tip - toe) < 2e-3  # the foot capsule ends at the toe tip
        assert s.goal.line_y == pytest.approx(11.0)
