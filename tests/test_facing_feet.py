"""The facing from the feet: a rig whose cameras stand mostly behind the person has an
arc that points the wrong way; the shoes in the hull say which way the person faces,
at the start and whenever the track has turned half round (real rendering, real
engine)."""

import math

import numpy as np
import pytest

from mocap.engine import Engine, EngineParams
from mocap.fusion import legs
from mocap.model import Body, Camera, Rig

BEHIND = (-150.0, -115.0, -80.0, -45.0, -10.0, 60.0, 125.0)
"""Side cameras' azimuths (degrees): their mean position lies behind a person facing
+y, the way the studio's actor stands in the initial pose."""


def ring() -> Rig:
    cams = []
    for i, az in enumerate(BEHIND):
        a = math.radians(az)
        cams.append(Camera.look_at(f"h{i}", "side", [3.2 * math.cos(a), 3.2 * math.sin(a), 1.4],
                                   [0.0, 0.0, 0.9], fov_deg=55.0))
    cams.append(Camera.look_at("top", "top", [0.0, 0.0, 4.0], [0.0, 0.0, 0.0],
                               up=(0.0, 1.0, 0.0), fov_deg=60.0))
    return Rig(cameras=tuple(cams), fps=15)


@pytest.fixture(scope="module")
def initial_pose():
    from app.studio import Studio

    rig, body = ring(), Body.default()
    with Studio(rig, body, program="walk", seed=2) as st:
        plates = st.backgrounds()
        frames = [st.next_frames() for _ in range(3)]
        masks, truth = st.masks(), st.truth  # of the third frame
        frames += [st.next_frames() for _ in range(9)]
    return rig, body, plates, frames, masks, truth


def _degrees(v) -> float:
    return math.degrees(math.atan2(v[1], v[0]))


def test_the_arc_of_this_rig_points_behind_the_person():
    sides = ring().by_role("side")
    arc = np.mean([c.center for c in sides], axis=0)
    assert abs(_degrees(arc) - 90.0) > 120.0  # the paper's assumption fails here


def test_the_shoes_in_the_exact_silhouettes_point_forward(initial_pose):
    rig, _, _, _, masks, truth = initial_pose
    hips = 0.5 * (truth.positions[8] + truth.positions[9])
    toes = legs.toe_facing(rig, rig.names, [masks[n] for n in rig.names], hips)
    assert toes is not None
    assert abs(_degrees(toes) - 90.0) < 20.0


@pytest.mark.parametrize("frames_allowed, flip_frames, forward",
                         [(15, 0, True), (0, 0, False), (0, 2, True)])
def test_the_engine_faces_the_way_the_feet_point(initial_pose, frames_allowed, flip_frames,
                                                  forward):
    """From the first frames' shoes; without them the arc's wrong guess stands, unless
    the feet, asked every frame, turn the track round (2 frames running)."""
    rig, body, plates, frames, _, _ = initial_pose
    params = EngineParams(toe_facing_frames=frames_allowed, facing_flip_frames=flip_frames)
    with Engine(rig, body, plates, params) as engine:
        for f in frames[:3]:
            engine.process(f)
        facing = engine.diagnostics.facing_deg
    off = abs((facing - 90.0 + 180.0) % 360.0 - 180.0)
    if forward:
        assert off < 30.0, facing
    else:  # without the feet, the arc's guess: facing the wrong way
        assert off > 90.0, facing


@pytest.mark.parametrize("flip_frames, back, filtered",
                         [(6, True, False), (0, False, False), (6, True, True),
                          (0, False, True)])
def test_a_track_turned_half_round_is_turned_back_by_the_feet(initial_pose, flip_frames,
                                                                back, filtered):
    """The facing's sign comes from continuity: a track handed the wrong one (here set
    by hand after three frames) keeps it, unless the feet, pointing against it for
    ``facing_flip_frames`` frames running, turn it back; with the facing filtered
    (``facing_track``) the same: the walk's shoulder lines keep the wrong sign."""
    rig, body, plates, frames, _, _ = initial_pose
    params = EngineParams(facing_flip_frames=flip_frames, facing_track=filtered)
    with Engine(rig, body, plates, params) as engine:
        for f in frames[:3]:
            engine.process(f)
        assert not engine.facing_assumed
        engine.facing = -engine.facing
        engine.facing_filter.start(engine.facing)
        turned = []
        for f in frames[3:]:
            engine.process(f)
            turned.append("facing" in engine.diagnostics.swapped)
        facing = engine.diagnostics.facing_deg
    off = abs((facing - 90.0 + 180.0) % 360.0 - 180.0)
    if back:
        assert off < 30.0, facing
        assert sum(turned) == 1 and turned.index(True) >= flip_frames - 1, turned
    else:
        assert off > 90.0, facing
        assert not any(turned)


def test_the_feet_are_asked_every_so_many_frames_at_least_one():
    from mocap.errors import InputError

    with pytest.raises(InputError, match="field 'facing_check_every': expected a whole"):
        EngineParams(facing_check_every=0)
