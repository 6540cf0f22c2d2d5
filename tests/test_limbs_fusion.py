import numpy as np
import pytest

from mocap.fusion import left_of, select_views
from mocap.limbs import circle_radius, ik_joint, limb_circle
from mocap.rig import Rig


@pytest.mark.parametrize("seed", range(20))
def test_circle_radius_matches_a_brute_force_triangle(seed):
    rng = np.random.default_rng(seed)
    l1, l2 = rng.uniform(0.2, 0.5, 2)
    a = rng.uniform(abs(l1 - l2) + 0.01, l1 + l2 - 0.01)
    # brute force: place the triangle, find the joint by scanning angles at the root
    th = np.linspace(0, np.pi, 200001)
    joint = np.stack([l1 * np.cos(th), l1 * np.sin(th)], axis=1)
    k = np.argmin(np.abs(np.linalg.norm(joint - [a, 0], axis=1) - l2))
    assert circle_radius(a, l1, l2) == pytest.approx(joint[k, 1], abs=2e-5)


@pytest.mark.parametrize("seed", range(10))
def test_circle_points_have_the_segment_lengths(seed):
    rng = np.random.default_rng(seed)
    root = rng.normal(size=3)
    l1, l2 = 0.3, 0.45
    d = rng.normal(size=3)
    # reachable: |l1 - l2| < a < l1 + l2
    tip = root + d / np.linalg.norm(d) * rng.uniform(0.16, 0.74)
    c = limb_circle(root, tip, l1, l2)
    pts = c.points(np.linspace(-np.pi, np.pi, 17))
    np.testing.assert_allclose(np.linalg.norm(pts - root, axis=1), l1, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(pts - tip, axis=1), l2, atol=1e-9)
    # the local Z axis is world Z projected onto the plane
    assert c.v[2] >= 0 and abs(c.v @ c.axis) < 1e-12
    j = ik_joint(c, np.array([0, 0, -1.0]))
    assert j[2] <= pts[:, 2].min() + 1e-9


def test_straight_limb():
    c = limb_circle(np.zeros(3), np.array([0, 0, -1.0]), 0.4, 0.5)
    assert c.radius == 0 and np.allclose(c.center, [0, 0, -0.4])


def test_left_is_the_subjects_left():
    np.testing.assert_allclose(left_of(np.array([0, 1.0, 0])), [-1, 0, 0], atol=1e-12)


@pytest.mark.parametrize(
    "facing_deg, front, side",
    [
        (80, {"h2", "h1"}, "h4"),  # facing the arc, a little to the right
        (0, {"h0", "h4"}, "h2"),  # facing +X: h2 sees the left side
        (260, {"h2", "h1"}, "h4"),  # facing away: the back views serve as front views
    ],
)
def test_view_selection_for_known_facings(facing_deg, front, side):
    rig = Rig.load("configs/studio.yaml")
    a = np.radians(facing_deg)
    facing = np.array([np.cos(a), np.sin(a), 0.0])
    choice = select_views(rig, np.zeros(3), facing, rig.names)
    assert set(choice.front) == front and choice.side == side
    assert "top" not in choice.dots
    # a camera without the person is never chosen
    choice = select_views(rig, np.zeros(3), facing, [n for n in rig.names if n != "h2"])
    assert "h2" not in choice.front and choice.side != "h2"
