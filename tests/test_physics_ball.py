"""The ball against real figures: bounce, roll, air, the goal and its net, the rules."""

import numpy as np
import pytest

from physics.config import PhysicsConfig
from physics.world import World

CFG = PhysicsConfig.default()
R = CFG.ball.radius


def fly(position, velocity, spin=(0, 0, 0), seconds=2.0, world=None):
    """Launch the ball in an empty world; return (positions (N, 3) per physics step,
    velocities (N, 3), events)."""
    w = world or World(CFG)
    w.place_ball(position, velocity, spin)
    pos, vel, events = [], [], []

    class Track:
        def after_substep(self, world, k):
            pos.append(world.ball.position.copy())
            vel.append(world.ball.velocity.copy())

        def before_step(self, *a):
            pass

        before_substep = after_step = on_event = before_step

    w.hooks.append(Track())
    try:
        for _ in range(int(round(seconds * CFG.time.frame_fps))):
            events += w.step_frame(None)
    finally:
        w.close()
    return np.array(pos), np.array(vel), events


def apexes(z):
    return [z[i] for i in range(1, len(z) - 1) if z[i - 1] < z[i] >= z[i + 1]]


def test_drop_from_2m_rebounds_like_a_ball_on_turf():
    pos, _, _ = fly([0, 0, 2.0 + R], [0, 0, 0], seconds=2.5)
    first = apexes(pos[:, 2] - R)[0]
    assert 0.6 < first < 1.0  # FIFA: 0.6-1.0 m for a ball dropped from 2 m onto turf


def test_bounce_does_not_depend_on_the_step_phase():
    cors = []
    for h in (1.9, 1.93, 1.97, 2.0, 2.04):
        _, vel, _ = fly([0, 0, h + R], [0, 0, 0], seconds=1.0)
        i = int(np.argmax(vel[:, 2] > 0))  # the step the ball turned upwards
        cors.append(-vel[i, 2] / vel[i - 1, 2])
    assert max(cors) - min(cors) < 0.01, cors
    assert cors[0] == pytest.approx(CFG.ball.restitution * CFG.pitch.restitution, abs=0.02)


def test_ball_rolls_as_far_as_on_good_turf():
    v = 3.43  # a ball leaving FIFA's 1 m ball-roll ramp
    pos, vel, _ = fly([0, 0, R], [0, v, 0], spin=[-v / R, 0, 0], seconds=6.0)
    speed = np.linalg.norm(vel, axis=1)
    stop = int(np.argmax(speed < 0.02))
    assert stop > 0
    assert 4.0 < pos[stop, 1] < 8.0  # FIFA Quality Pro: 4-8 m
    assert np.all(np.abs(pos[:stop, 2] - R) < 1e-3)  # it rolled, it did not hop


def test_air_drag_slows_a_fast_ball_like_cd_025():
    v0 = 30.0
    pos, vel, _ = fly([0, -20, 30.0], [-v0, 0, 0], seconds=0.5)
    k = 0.5 * CFG.ball.air_density * CFG.ball.drag_coefficient * CFG.ball.area / CFG.ball.mass
    t = len(vel) * CFG.time.dt
    expected = v0 / (1 + k * v0 * t)  # dv/dt = -k v^2, horizontally
    assert -vel[-1, 0] == pytest.approx(expected, rel=0.02)


def test_sidespin_curls_the_ball_and_backspin_holds_it_up():
    base, _, _ = fly([0, 0, R], [0, 22, 4], seconds=0.4)
    curl, _, _ = fly([0, 0, R], [0, 22, 4], spin=[0, 0, -50], seconds=0.4)
    back, _, _ = fly([0, 0, R], [0, 22, 4], spin=[50, 0, 0], seconds=0.4)
    assert 0.3 < curl[-1, 0] - base[-1, 0] < 2.0  # spin -z with +y travel curls to +x
    assert back[-1, 2] > base[-1, 2] + 0.1


def test_a_shot_into_the_goal_is_a_goal_and_the_net_stops_it():
    pos, vel, events = fly([0, 0, R], [1.0, 24.0, 4.0], seconds=1.8)
    goals = [e for e in events if e.type == "goal"]
    assert len(goals) == 1 and not [e for e in events if e.type == "out"]
    g = CFG.goal
    assert pos[:, 1].max() < g.line_y + g.net_depth  # never through the back of the net
    hit = int(np.argmax(pos[:, 1] > g.line_y + g.net_depth - R - 0.01))
    after = np.linalg.norm(vel[hit + 2])
    assert after < 0.3 * np.linalg.norm(vel[hit - 2])  # the net took most of its speed
    assert pos[-1, 1] > g.line_y  # and it stays in the goal


def test_a_shot_at_the_post_comes_back_out():
    g = CFG.goal
    x_post = g.width / 2 + g.post_radius
    t = 0.5
    pos, _, events = fly([x_post - 0.02, 11.0 - 22 * t, R + 1.0], [0, 22.0, 0.0], seconds=1.0)
    assert not [e for e in events if e.type == "goal"]
    assert pos[-1, 1] < g.line_y  # bounced back into the field


def test_balls_out_of_play_name_the_line():
    _, _, ev = fly([33.5, 0, R], [3.0, 0, 0], spin=[0, 3.0 / R, 0], seconds=1.0)
    assert [e.data["line"] for e in ev if e.type == "out"] == ["touchline"]
    _, _, ev = fly([6.0, 9.0, R], [0, 8.0, 0], seconds=1.0)  # wide of the post
    assert [e.data["line"] for e in ev if e.type == "out"] == ["goal_line"]


def test_the_ball_is_reset_after_a_goal_and_after_going_out():
    w = World(CFG, ball_rest=(0.5, 0.4))
    pos, _, events = fly([0, 0, R], [0.0, 24.0, 3.0], seconds=0.9 + CFG.reset.after_goal_s, world=w)
    goal_t = next(e.t for e in events if e.type == "goal")
    assert goal_t < 0.9
    assert np.allclose(pos[-1], [0.5, 0.4, R], atol=1e-3)
    w = World(CFG)
    pos, _, events = fly([33.5, 0, R], [4.0, 0, 0], seconds=0.5 + CFG.reset.after_out_s, world=w)
    assert [e.type for e in events] == ["out"]
    assert np.allclose(pos[-1, :2], CFG.ball.rest, atol=1e-3)
