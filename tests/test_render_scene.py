"""The scene renderer draws for real (headless EGL, Mesa llvmpipe without a GPU)."""

import dataclasses

import numpy as np
import pytest
from test_physics_synth import kick_pose, poses

from app.render import FollowCamera, SceneRenderer
from app.render.scene import SUN
from mocap.model import Body
from physics.world import World

W, H = 320, 180


@pytest.fixture(scope="module")
def renderer():
    r = SceneRenderer((W, H))
    yield r
    r.release()


@pytest.fixture(scope="module")
def states():
    """World states of the synthetic kick, one per frame."""
    out = []
    with World(start_t=-1 / 15) as w:
        for p in poses(kick_pose, 2.2, Body.default()):
            w.step_frame(p)
            out.append(w.state())
    return out


def project(renderer, state, points):
    """Pixels (N, 2) of world points (N, 3) with the camera's matrices for ``state``
    (a fresh camera, so no smoothing history)."""
    cam = FollowCamera()
    view, proj, _ = cam.matrices(state, W / H)
    p = np.c_[points, np.ones(len(points))] @ (proj @ view).T
    ndc = p[:, :2] / p[:, 3:4]
    return np.c_[(ndc[:, 0] + 1) * W / 2, (ndc[:, 1] + 1) * H / 2]  # rows already flipped


def test_an_image_with_sky_grass_and_a_panelled_ball(renderer):
    with World() as w:
        w.place_ball([0.3, 0.0, 0.6])
        s = w.state()
    renderer.camera = FollowCamera()
    img = renderer.render(s)
    assert img.shape == (H, W, 3) and img.dtype == np.uint8
    b, g, r = img[:8].reshape(-1, 3).astype(int).mean(axis=0)
    assert b > r + 20  # sky at the top (BGR order)
    b, g, r = img[-10:].reshape(-1, 3).astype(int).mean(axis=0)
    assert g > r + 30 and g > b + 30  # grass at the bottom
    (u, v), = project(renderer, s, s.ball.position[None]).astype(int)
    patch = img[v - 2:v + 3, u - 2:u + 3].reshape(-1, 3).astype(int).sum(axis=1)
    assert patch.max() > 3 * 150 and patch.min() < 3 * 60  # white hexagons, black pentagons


def test_the_same_state_renders_the_same_image():
    a = SceneRenderer((W, H))
    try:
        with World() as w:
            w.step_frame(None)
            s = w.state()
        first = a.render(s)
        a.camera = FollowCamera()
        assert np.array_equal(first, a.render(s))
    finally:
        a.release()


def test_the_ball_visibly_spins(renderer):
    with World() as w:
        w.place_ball([0.3, 0.0, 0.6])
        s = w.state()
    (u, v), = project(renderer, s, s.ball.position[None]).astype(int)
    half = np.sin(np.radians(20))
    turned = dataclasses.replace(s.ball, orientation=np.array([half, 0, 0, np.cos(np.radians(20))]))
    renderer.camera = FollowCamera()
    a = renderer.render(s).astype(int)
    renderer.camera = FollowCamera()
    b = renderer.render(dataclasses.replace(s, ball=turned)).astype(int)
    box = (slice(v - 4, v + 5), slice(u - 4, u + 5))
    assert np.abs(a[box] - b[box]).mean() > 15  # the panels moved
    outside = np.ones((H, W), dtype=bool)
    outside[v - 8:v + 9, u - 8:u + 9] = False
    assert np.abs(a - b)[outside].mean() < 0.5  # nothing else did


def test_the_ball_casts_a_shadow(renderer):
    with World() as w:
        w.place_ball([0.5, 1.0, 0.8])  # in the air, for one instant
        s = w.state()
    ground = s.ball.position - SUN * (s.ball.position[2] / SUN[2])
    ground[2] = 0.0
    aside = ground + np.array([0.5, 0.0, 0.0])
    renderer.camera = FollowCamera()
    img = renderer.render(s).astype(int).sum(axis=2)
    (u0, v0), (u1, v1) = project(renderer, s, np.array([ground, aside])).astype(int)
    assert img[v0, u0] < 0.75 * img[v1, u1]


def test_the_camera_keeps_avatar_and_ball_in_view(states):
    cam = FollowCamera()
    for s in states[::3]:
        view, proj, _ = cam.matrices(s, W / H)
        b = s.bones
        ok = b.tracked
        pts = np.vstack([b.centre[ok] + b.axis[ok] * b.half_length[ok, None],
                         b.centre[ok] - b.axis[ok] * b.half_length[ok, None],
                         s.ball.position[None]])
        p = np.c_[pts, np.ones(len(pts))] @ (proj @ view).T
        ndc = p[:, :2] / p[:, 3:4]
        assert np.all(p[:, 3] > 0) and np.all(np.abs(ndc) < 1.0), (s.t, np.abs(ndc).max())
