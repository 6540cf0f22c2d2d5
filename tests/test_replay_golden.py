"""Golden recordings: every ``assets/recordings/*.expect.yaml`` is a test.

An expectation names a recording (and optionally where the ball rests) and what its
replay must give; ``assets/recordings/README.md`` shows how to add one.
"""

from pathlib import Path

import numpy as np
import pytest

from physics.config import PhysicsConfig
from physics.golden import load_expectation
from physics.replay import replay_file

FOLDER = Path(__file__).resolve().parent.parent / "assets" / "recordings"
EXPECTS = sorted(FOLDER.glob("*.expect.yaml"))


def within(value, bounds, what):
    lo, hi = bounds
    assert lo <= value <= hi, f"{what} {value:.4g} outside [{lo}, {hi}]"


def test_there_are_golden_recordings():
    assert len({load_expectation(p).recording for p in EXPECTS}) >= 2


@pytest.mark.parametrize("path", EXPECTS, ids=[p.name for p in EXPECTS])
def test_golden(path):
    spec = load_expectation(path)  # unknown keys and malformed bounds are errors there
    exp = spec.expect
    res = replay_file(spec.recording, ball=spec.ball)
    s = res.to_json()["summary"]
    kicks = res.kicks()
    if "kicks" in exp:
        assert len(kicks) == exp["kicks"], [e.to_json() for e in res.events]
    if "kick" in exp:
        k, want = kicks[0], exp["kick"]
        if "frame" in want:
            within(k.t * 15.0, want["frame"], "kick frame")
        if "bone" in want:
            assert k.data["bone"] == want["bone"]
        if "foot_speed" in want:
            within(k.data["foot_speed"], want["foot_speed"], "foot speed")
        if "exit_speed" in want:
            within(float(np.linalg.norm(k.data["ball_velocity"])), want["exit_speed"],
                   "exit speed")
    if "goal" in exp:
        assert s["goal"] == exp["goal"]
    if "out" in exp:
        lines = [e.data["line"] for e in res.events if e.type == "out"]
        assert (lines[0] if lines else False) == exp["out"]
    start = np.array(spec.ball or PhysicsConfig.default().ball.rest)
    moved = float(np.linalg.norm(np.array(s["final_ball"][:2]) - start))
    if "ball_moved_less_than" in exp:
        assert moved < exp["ball_moved_less_than"]
        assert s["max_ball_speed"] < 0.05
    if "ball_moved_more_than" in exp:
        assert moved > exp["ball_moved_more_than"]
    # an engine's recording may hold tracking glitches (a landmark jumping faster than a
    # body can move): the physics turns those bones' collisions off; how many is pinned
    glitches = [w for w in res.warnings if "glitch" in w]
    assert len(glitches) <= exp.get("glitches_at_most", 0), res.warnings
