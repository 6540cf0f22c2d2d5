"""Landmarks to capsules, the ankle, and the hierarchical interpolation (pure)."""

import numpy as np
import pytest
from test_physics_synth import SWING, leg_fk, leg_ik, planted_toe

from mocap.model import JOINTS, Body, J
from physics import skeleton

BODY = Body.default()
FOOT = skeleton.ankle_to_toe(BODY, 0.25)
RIGHT = np.array([1.0, 0.0, 0.0])


@pytest.mark.parametrize("pose", ["wind-up", "contact", "follow-through", "standing", "trailing"])
def test_ankle_is_recovered_from_knee_and_toe(pose):
    hip = np.array([0.1, 0.0, 0.9])
    if pose in ("standing", "trailing"):
        ankle = np.array([0.1, 0.0 if pose == "standing" else -0.15, BODY.ankle_height])
        knee, toe = leg_ik(hip, ankle, BODY), planted_toe(ankle, BODY)
    else:
        keys = dict(zip(["wind-up", "contact", "follow-through"], SWING, strict=True))
        knee, ankle, toe = leg_fk(hip, *keys[pose], BODY)
    est = skeleton.ankles(knee, toe, RIGHT, hip, BODY.lower_leg, FOOT)
    assert np.linalg.norm(est - ankle) < 1e-6


def test_hierarchical_interpolation_keeps_a_swinging_foot_on_its_arc():
    hip = np.array([0.0, 0.0, 1.0])
    p0 = np.full((len(JOINTS), 3), np.nan)
    p0[J["torso"]] = hip + [0, 0, 0.26]
    p1 = p0.copy()
    for p, ang in ((p0, -0.6), (p1, 0.6)):
        u = np.array([0.0, np.sin(ang), -np.cos(ang)])
        p[J["r_hip"]] = hip
        p[J["r_knee"]] = hip + 0.42 * u
        p[J["r_foot"]] = hip + 0.9 * u
    mid = skeleton.interpolate(p0, p1, np.array([0.5]))[0]
    assert np.linalg.norm(mid[J["r_foot"]] - hip) == pytest.approx(0.9)
    assert mid[J["r_foot"]][2] == pytest.approx(0.1)  # the lowest point, not the chord
    lerp = 0.5 * (p0 + p1)
    assert lerp[J["r_foot"]][2] > mid[J["r_foot"]][2] + 0.1
    assert np.isnan(mid[J["head"]]).all()  # unknown stays unknown


def test_capsules_sit_on_the_landmarks():
    hip = np.array([0.1, 0.0, 0.9])
    knee, ankle, toe = leg_fk(hip, *SWING[1], BODY)
    pts = np.full((len(JOINTS), 3), np.nan)
    pts[J["r_hip"]], pts[J["r_knee"]], pts[J["r_foot"]] = hip, knee, toe
    pts[J["l_hip"]] = hip - [0.18, 0, 0]
    radius = np.full(len(skeleton.BONES), 0.05)
    length = skeleton.bone_lengths(BODY, 0.25)
    half = skeleton.capsule_half_lengths(length, radius)
    ext = skeleton.extend(pts, BODY, 0.25)
    c, a = skeleton.capsules(ext, radius, half, length)
    i = skeleton.BONE_NAMES.index("r_foot")
    assert np.linalg.norm(c[i] + a[i] * (half[i] + radius[i]) - toe) < 1e-9  # tip at the toe
    assert np.linalg.norm(c[i] - a[i] * half[i] - ankle) < 1e-9  # back sphere at the ankle
    t = skeleton.BONE_NAMES.index("r_thigh")
    assert np.allclose(c[t], 0.5 * (hip + knee))
    assert np.isnan(c[skeleton.BONE_NAMES.index("head")]).all()
