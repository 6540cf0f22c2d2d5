"""Left/right identity: a pair's labels that contradict the body are swapped back
(mocap/fusion/identity.py: labels_contradicted, IdentityCheck)."""

from pathlib import Path

import numpy as np

from mocap.engine import Engine, EngineParams
from mocap.fusion.identity import IdentityCheck, Sightings, labels_contradicted, sides_held
from mocap.model import JOINTS, Body, Rig

LEFT = np.array([0.0, 1.0, 0.0])  # facing +X: the body's left is +Y
SHOULDERS = np.array([[0.0, 0.18, 1.45], [0.0, -0.18, 1.45]])


def test_hands_each_beyond_its_own_shoulders_reach_are_contradicted():
    # arms straight out to the sides, labels swapped: the "left" hand 0.9 m right
    hands = np.array([[0.0, -0.9, 1.45], [0.0, 0.9, 1.45]])
    assert labels_contradicted(hands, SHOULDERS, LEFT, 0.84, 0.15) == "reach"
    assert labels_contradicted(hands[::-1], SHOULDERS, LEFT, 0.84, 0.15) is None


def test_hands_across_the_midline_count_as_sides_and_a_short_crossing_does_not():
    crossed = np.array([[0.35, -0.25, 1.2], [0.35, 0.25, 1.2]])  # arms crossed in front
    assert labels_contradicted(crossed, SHOULDERS, LEFT, 0.84, 0.15) == "sides"
    near_middle = np.array([[0.35, -0.05, 1.2], [0.35, 0.05, 1.2]])
    assert labels_contradicted(near_middle, SHOULDERS, LEFT, 0.84, 0.15) is None
    one_missing = np.array([[0.0, -0.9, 1.45], [np.nan] * 3])
    assert labels_contradicted(one_missing, SHOULDERS, LEFT, 0.84, 0.15) is None


J = {n: i for i, n in enumerate(JOINTS)}


def _swapped_hands_frame(engine):
    """One frame's check of hands labelled the wrong way round (out of reach)."""
    from mocap.engine.records import Diagnostics

    pos = np.zeros((len(JOINTS), 3))
    pos[J["l_hand"]], pos[J["r_hand"]] = [0.0, -0.9, 1.45], [0.0, 0.9, 1.45]
    conf = np.ones(len(JOINTS))
    conf[J["l_hand"]] = 0.5
    diag = Diagnostics()
    diag.views = {"l_hand": ["h0"], "r_hand": ["h1", "h2"]}
    engine._check_identity(pos, conf, diag, "hands", ("l_hand", "r_hand"), SHOULDERS, 0.84,
                           LEFT)
    return pos, conf, diag


def test_the_engine_swaps_a_contradicted_pair_back_after_the_frames_it_allows():
    rig = Rig.load(Path(__file__).resolve().parent.parent / "configs" / "studio.yaml")
    plates = {c.name: np.zeros((c.size[1], c.size[0], 3), np.uint8) for c in rig}
    body = Body.default()
    with Engine(rig, body, plates, EngineParams(identity_frames=3, floor_test=False)) as eng:
        swaps = [_swapped_hands_frame(eng)[2].swapped for _ in range(4)]
        assert swaps == [[], [], ["hands"], []]  # the third frame running, then anew
    # what was swapped: positions, confidences and views went with the labels
    with Engine(rig, body, plates, EngineParams(identity_frames=1, floor_test=False)) as eng:
        pos, conf, diag = _swapped_hands_frame(eng)
        assert np.allclose(pos[J["l_hand"]], [0.0, 0.9, 1.45])
        assert conf[J["r_hand"]] == 0.5 and conf[J["l_hand"]] == 1.0
        assert diag.views == {"l_hand": ["h1", "h2"], "r_hand": ["h0"]}


HIPS = np.array([[0.0, 0.1, 0.95], [0.0, -0.1, 0.95]])


def test_feet_swapped_in_a_dance_are_swapped_back_though_no_run_of_frames_holds():
    """A dance with its feet labels swapped: each crossing step brings one foot
    across the midline and breaks any run of contradicting frames, so the running
    checks never swap them back; the count of frames with both feet clearly on the
    wrong sides, less those with both clearly on their own, does."""
    wide = {"feet": (0.2, 3)}
    apart = np.array([[0.0, -0.3, 0.05], [0.0, 0.3, 0.05]])  # labels swapped, wide apart
    crossing = np.array([[0.0, 0.05, 0.05], [0.0, 0.25, 0.05]])  # one foot across
    steps = [apart, crossing, apart, crossing, apart]
    assert [sides_held(p, HIPS, LEFT, 0.2) for p in steps] == [1, 0, 1, 0, 1]
    running_only = IdentityCheck(4)
    assert not any(running_only.check("feet", p, HIPS, LEFT, 1.1, 0.05) for p in steps)
    counted = IdentityCheck(4, wide)
    got = [counted.check("feet", p, HIPS, LEFT, 1.1, 0.05) for p in steps]
    assert got == [False, False, False, False, True]  # the third frame clearly wrong
    # feet the right way round, wide apart, pay the count back: a crossing step with
    # both feet across now and then, among frames the right way round, never swaps
    right = apart[::-1]
    counted = IdentityCheck(4, wide)
    mixed = [apart, right, apart, right, right, apart, apart, right] * 3
    assert not any(counted.check("feet", p, HIPS, LEFT, 1.1, 0.05) for p in mixed)
    # a pair not named is not counted so
    assert not any(counted.check("hands", p, HIPS, LEFT, 1.1, 0.05) for p in steps * 2)
    one_missing = np.array([[0.0, -0.3, 0.05], [np.nan] * 3])
    assert sides_held(one_missing, HIPS, LEFT, 0.2) == 0


def test_a_lost_landmark_is_sought_where_its_last_step_carries_it():
    seen = Sightings(2)
    assert seen.coast(0, 0.6) is None  # never seen
    swing = np.array([[0.0, 0.00, 0.05], [0.2, 0.0, 0.05]])
    seen.update(swing)
    seen.update(swing + [[0.0, 0.15, 0.0], [0.0, 0.0, 0.0]])  # foot 0 swings 0.15 m a frame
    lost = np.array([[np.nan] * 3, [0.2, 0.0, 0.05]])
    np.testing.assert_allclose(seen.coast(0, 0.6), [0.0, 0.30, 0.05])  # one frame on
    seen.update(lost)
    np.testing.assert_allclose(seen.coast(0, 0.6), [0.0, 0.45, 0.05])  # two frames on
    np.testing.assert_allclose(seen.coast(0, 0.2), [0.0, 0.35, 0.05])  # no further than reach
    np.testing.assert_allclose(seen.coast(1, 0.6), [0.2, 0.0, 0.05])  # standing: where it is
    # found again after the gap: its step is the mean over the frames it was away
    seen.update(np.array([[0.0, 0.39, 0.05], [0.2, 0.0, 0.05]]))
    np.testing.assert_allclose(seen.step[0], [0.0, 0.12, 0.0])
    assert seen.unseen.tolist() == [0, 0]


def test_the_engine_seeks_a_lost_foot_ahead_only_when_told(monkeypatch):
    """A foot lost last frame is sought at its coasted point with ``coast_feet``, and
    with no prior (stale) without it; the engine's own ``find_feet`` call is watched."""
    from app.studio import Studio
    from mocap.engine import engine as engine_mod

    rig, body = Rig.load("configs/studio.yaml"), Body.default()
    asked = []
    real = engine_mod.legs.find_feet

    def watched(*args):
        asked.append((args[8], args[9]))  # priors, stale
        return real(*args)

    monkeypatch.setattr(engine_mod.legs, "find_feet", watched)
    for coast in (False, True):
        with Studio(rig, body, program="kick", seed=3) as st, Engine(
                rig, body, st.backgrounds(), EngineParams(coast_feet=coast)) as eng:
            for _ in range(3):
                eng.process(st.next_frames())
            r = J["r_foot"]
            assert eng.seen.unseen[r] == 0 and np.all(np.isfinite(eng.seen.position[r]))
            eng.seen.step[r] = [0.1, 0.0, 0.0]  # as if it swung 0.1 m a frame ...
            eng.seen.unseen[r] = 1  # ... and was lost last frame
            eng.feet_lost = (False, True)
            ahead = eng.seen.position[r] + [0.2, 0.0, 0.0]
            asked.clear()
            eng.process(st.next_frames())
            priors, stale = asked[0]
            if coast:
                assert stale == (False, False)
                np.testing.assert_allclose(priors[1], ahead)
            else:
                assert stale == (False, True)
