"""The facing filtered over a track (:class:`mocap.engine.facing.FacingTrack`): sign-free
shoulder lines followed through a fast turn, no drift without them, and the shoes'
signed word turning a track that is the wrong way round."""

import math

import numpy as np

from mocap.engine.facing import FacingTrack
from mocap.fusion.trunk import blend_facing


def unit(deg: float) -> np.ndarray:
    a = math.radians(deg)
    return np.array([math.cos(a), math.sin(a), 0.0])


def degrees(v) -> float:
    return math.degrees(math.atan2(v[1], v[0]))


def off(a: float, b: float) -> float:
    return abs((a - b + 180.0) % 360.0 - 180.0)


def spin(rate: float, frames: int, start: float = 90.0) -> list[float]:
    return [start + rate * (i + 1) for i in range(frames)]


LAG = (-10.0, 10.0) * 7
"""Errors of the shoulder line frame by frame during a spin (degrees)."""


def test_a_fast_spin_is_followed_where_continuity_turns_round():
    """A spin of 30 degrees a frame, each line 10 degrees off and trusted 0.3 (a trunk
    little flatter than round, as with the arms out):
    blended into the last facing with the nearer sign (the paper's continuity), the
    facing falls more than a right angle behind and turns round; the filter, whose
    directions carry their turning rate, stays with the body."""
    truth = spin(30.0, len(LAG))
    track = FacingTrack()
    track.start(unit(90.0))
    blended = unit(90.0)
    worst_blend, worst_track = 0.0, 0.0
    for t, e in zip(truth, LAG, strict=True):
        line = unit(t + e + (180.0 if e > 0 else 0.0))  # (the sign says nothing)
        f = line if line @ blended >= 0 else -line
        blended = blend_facing(blended, f, 0.3)
        track.predict()
        track.line(line, 0.3)
        worst_blend = max(worst_blend, off(degrees(blended), t))
        worst_track = max(worst_track, off(degrees(track.facing()), t))
    assert worst_blend > 90.0, worst_blend
    assert worst_track < 45.0, worst_track


def test_without_lines_the_facing_stays():
    track = FacingTrack()
    track.start(unit(30.0))
    for _ in range(40):
        track.predict()
    assert off(degrees(track.facing()), 30.0) < 5.0


def test_a_turn_that_stops_is_not_carried_on():
    """A turn at 30 degrees a frame for 6 frames, then lines that say it stopped: the
    facing settles on them, not on where the turn would have gone."""
    track = FacingTrack()
    track.start(unit(0.0))
    for t in spin(30.0, 6, start=0.0):
        track.predict()
        track.line(unit(t), 1.0)
    for _ in range(8):
        track.predict()
        track.line(unit(180.0), 1.0)
    assert off(degrees(track.facing()), 180.0) < 10.0


def test_the_shoes_speak_for_their_side_of_an_uncertain_facing():
    """Lines that say nothing (a round trunk) while the facing spreads: the shoes'
    word, off by 20 degrees, takes the facing their way, not the other."""
    track = FacingTrack()
    track.start(unit(0.0), kappa=1.0)  # nearly unknown
    for _ in range(3):
        track.predict()
        track.signed(unit(160.0))
    assert off(degrees(track.facing()), 160.0) < 30.0


def test_a_line_of_no_trust_says_nothing():
    track = FacingTrack()
    track.start(unit(45.0))
    before = track.belief.copy()
    track.line(unit(0.0), 0.0)
    assert np.array_equal(before, track.belief)
