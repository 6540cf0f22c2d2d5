"""Dormant bones and skipped steps (``solver.dormant_bones``) change no outcome.

Each scenario is run twice: with the default configuration (bones that cannot reach
the ball sleep, steps with nothing to move are skipped) and with ``dormant_bones:
false`` (every bone driven, every step run: the reference). The two must agree to
rounding: the same events, the ball within a millimetre, the bones at every frame's
end within a micrometre.
"""

import dataclasses

import numpy as np
import pytest
from test_physics_kick import FPS, leg_pose

from mocap.model import JOINTS, Pose
from physics.config import PhysicsConfig
from physics.hooks import Hook
from physics.replay import replay_file
from physics.world import World

KICK = "assets/recordings/kick_synthetic.jsonl"
DORMANT = PhysicsConfig.default()
REFERENCE = dataclasses.replace(
    DORMANT, solver=dataclasses.replace(DORMANT.solver, dormant_bones=False))


def test_the_default_config_has_dormant_bones():
    assert DORMANT.solver.dormant_bones and not REFERENCE.solver.dormant_bones


def test_a_replayed_kick_is_the_same_with_dormant_bones():
    a = replay_file(KICK, config=DORMANT)
    b = replay_file(KICK, config=REFERENCE)
    assert [e.type for e in a.events] == [e.type for e in b.events] == ["kick", "goal"]
    ka, kb = a.kicks()[0], b.kicks()[0]
    assert ka.t == kb.t and ka.data["bone"] == kb.data["bone"]
    assert ka.data["foot_point"] == kb.data["foot_point"]
    assert ka.data["foot_speed"] == pytest.approx(kb.data["foot_speed"], abs=1e-6)
    va, vb = np.array(ka.data["ball_velocity"]), np.array(kb.data["ball_velocity"])
    assert np.linalg.norm(va - vb) < 1e-3 * np.linalg.norm(vb)
    sa, sb = a.summary, b.summary
    assert sa["goal"] == sb["goal"] and sa["resets"] == sb["resets"]
    assert np.allclose(sa["landing"], sb["landing"], atol=1e-3)
    assert np.allclose(sa["final_ball"], sb["final_ball"], atol=1e-3)
    assert sa["max_ball_speed"] == pytest.approx(sb["max_ball_speed"], rel=1e-3)


class _Trace(Hook):
    """The ball after every step, the bones at every frame's end; optionally serves the
    ball (teleports it) in the middle of one frame."""

    def __init__(self, serve_frame=None, serve_at=(0.0, 0.0, 0.11)):
        self.ball, self.bones, self.frame = [], [], 0
        self.serve_frame, self.serve_at = serve_frame, serve_at

    def after_substep(self, world, k):
        b = world.ball
        self.ball.append(np.concatenate([b.position, b.velocity]))
        if self.frame == self.serve_frame and k == 6:
            world.place_ball(self.serve_at)

    def after_step(self, world, events):
        st = world.state().bones
        self.bones.append(np.nan_to_num(np.concatenate([st.centre, st.axis], axis=1)))
        self.frame += 1


def _swing(config, ball_rest, speed=12.0, frames=40, **trace):
    trace = _Trace(**trace)
    world = World(config, ball_rest=ball_rest, hooks=[trace])
    events = []
    try:
        for f in range(frames):
            p = leg_pose((f - 20 + 0.3) / FPS, speed)
            events += world.step_frame(Pose(p, np.ones(len(JOINTS)), t=f / FPS, frame=f))
        skipped = world.skipped_steps
    finally:
        world.close()
    return events, np.array(trace.ball), np.array(trace.bones), skipped


def _same(a, b):
    ev_a, ball_a, bones_a, _ = a
    ev_b, ball_b, bones_b, _ = b
    assert [(e.type, e.t, e.data.get("bone")) for e in ev_a] == \
        [(e.type, e.t, e.data.get("bone")) for e in ev_b]
    assert np.abs(ball_a[:, :3] - ball_b[:, :3]).max() < 1e-3  # metres
    speed = np.maximum(np.linalg.norm(ball_b[:, 3:], axis=1), 1.0)
    assert (np.linalg.norm(ball_a[:, 3:] - ball_b[:, 3:], axis=1) / speed).max() < 1e-2
    assert np.abs(bones_a - bones_b).max() < 1e-6  # what a renderer sees at frame ends


def test_a_swing_through_the_ball_is_the_same_and_skips_the_still_steps():
    dormant = _swing(DORMANT, (0.0, 0.0))
    reference = _swing(REFERENCE, (0.0, 0.0))
    assert [e.type for e in dormant[0]][:1] == ["kick"]
    _same(dormant, reference)
    assert dormant[3] > 0 and reference[3] == 0  # the ball at rest before the kick


def test_a_ball_served_mid_frame_wakes_the_bones_in_its_way():
    # The ball rests far away (every bone dormant); it is served under the swinging leg
    # in the middle of the frame before the contact: the leg must be on its pose there.
    for serve in range(17, 21):
        dormant = _swing(DORMANT, (3.0, 0.0), serve_frame=serve)
        reference = _swing(REFERENCE, (3.0, 0.0), serve_frame=serve)
        assert [e.type for e in reference[0]][:1] == ["kick"], serve
        _same(dormant, reference)
