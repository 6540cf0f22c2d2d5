import copy
import dataclasses

import numpy as np
import pytest
import yaml

from mocap.model import Camera, Rig, RigError
from mocap.model.geometry import closest_point_midpoint


def random_rig(rng: np.random.Generator, n: int = 5, distort: bool = True) -> Rig:
    cams = []
    for i in range(n):
        az = rng.uniform(0, 2 * np.pi)
        r = rng.uniform(2.5, 5.0)
        eye = [r * np.cos(az), r * np.sin(az), rng.uniform(0.5, 3.0)]
        target = rng.uniform(-0.3, 0.3, 3) + [0, 0, 1.0]
        f = rng.uniform(400, 900)
        K = np.array([[f, 0, rng.uniform(300, 340)], [0, f * rng.uniform(0.98, 1.02),
                      rng.uniform(220, 260)], [0, 0, 1]])
        dist = [rng.uniform(-0.1, 0.05), rng.uniform(-0.02, 0.05), rng.uniform(-1e-3, 1e-3),
                rng.uniform(-1e-3, 1e-3), 0.0] if distort else None
        cams.append(Camera.look_at(f"c{i}", "side", eye, target, size=(640, 480), K=K, dist=dist))
    return Rig(tuple(cams), fps=15)


def points_in_view(rig: Rig, rng, n=200):
    pts = rng.uniform([-0.8, -0.8, 0.1], [0.8, 0.8, 1.9], size=(n, 3))
    return pts[np.all([c.visible(pts) for c in rig], axis=0)]


def test_save_load_round_trip(tmp_path, studio_rig_path):
    rig = Rig.load(studio_rig_path)
    assert [c.role for c in rig].count("side") == 5 and len(rig.by_role("top")) == 1
    rig.save(tmp_path / "r.yaml")
    back = Rig.load(tmp_path / "r.yaml")
    assert back.names == rig.names and back.fps == rig.fps
    for a, b in zip(rig, back, strict=True):
        for f in ("K", "dist", "R", "t"):
            np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
        assert a.size == b.size and a.role == b.role


def test_studio_rig_matches_the_paper(studio_rig_path):
    rig = Rig.load(studio_rig_path)
    sides = rig.by_role("side")
    az = sorted(np.degrees(np.arctan2(c.center[1], c.center[0])) for c in sides)
    np.testing.assert_allclose(np.diff(az), 30.0, atol=1.0)
    for c in sides:
        assert 3.0 < np.linalg.norm(c.center[:2]) < 4.0 and 1.1 < c.center[2] < 1.5
        hfov = np.degrees(2 * np.arctan(320 / c.K[0, 0]))
        assert 55 < hfov < 65
    top = rig.by_role("top")[0]
    assert top.center[2] == pytest.approx(4.0, abs=0.3)
    np.testing.assert_allclose(top.forward, [0, 0, -1], atol=1e-6)


@pytest.mark.parametrize("seed", range(5))
def test_project_then_triangulate_exact(seed):
    rng = np.random.default_rng(seed)
    rig = random_rig(rng)
    pts = points_in_view(rig, rng)
    assert len(pts) > 20
    px = rig.project(pts)
    est, err = rig.triangulate(px)
    assert np.abs(est - pts).max() < 1e-6
    assert np.nanmax(err) < 1e-4
    # any subset of two views
    sub = px.copy()
    sub[2:] = np.nan
    est2, _ = rig.triangulate(sub)
    assert np.abs(est2 - pts).max() < 1e-6
    mid, err2 = rig.triangulate_pair("c0", "c1", px[0], px[1])
    assert np.abs(mid - pts).max() < 1e-6 and np.nanmax(err2) < 1e-4


def test_triangulate_with_noise_bound():
    """0.5 px noise (sigma) on 5 views ~3.5 m away: 3D error stays under 5 mm RMS, 15 mm max."""
    rng = np.random.default_rng(7)
    rig = Rig.load("configs/studio.yaml")
    pts = points_in_view(rig, rng, 400)
    px = rig.project(pts) + rng.normal(0, 0.5, size=(len(rig), len(pts), 2))
    est, err = rig.triangulate(px)
    e = np.linalg.norm(est - pts, axis=1)
    assert np.sqrt(np.mean(e**2)) < 0.005 and e.max() < 0.015
    assert 0.2 < np.median(err) < 0.8  # reprojection residual is of the noise's size


def test_not_seen_is_nan():
    rng = np.random.default_rng(1)
    rig = random_rig(rng, n=3)
    pts = points_in_view(rig, rng, 50)[:4]
    px = rig.project(pts)
    px[:, 0] = np.nan            # point 0 seen nowhere
    px[1:, 1] = np.nan           # point 1 seen by one view
    est, err = rig.triangulate(px)
    assert np.isnan(est[0]).all() and np.isnan(est[1]).all() and np.isnan(err[:2]).all()
    assert np.isfinite(est[2:]).all()


def test_distortion_round_trip():
    rng = np.random.default_rng(3)
    rig = random_rig(rng, n=4, distort=True)
    for cam in rig:
        px = rng.uniform([0, 0], [639, 479], size=(300, 2))
        o, d = cam.ray(px)
        np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0)
        back = cam.project(o + 2.5 * d)
        assert np.abs(back - px).max() < 1e-6


def test_ray_passes_through_point_and_visibility():
    rig = Rig.load("configs/studio.yaml")
    p = np.array([[0.2, -0.1, 1.2]])
    for cam in rig:
        o, d = cam.ray(cam.project(p))
        # distance from p to the ray
        v = p - o
        assert np.linalg.norm(v - (v @ d[0]) * d) < 1e-7
        assert cam.visible(p)[0]
        assert not cam.visible(2 * cam.center[None] - p)[0]  # behind the camera


def test_rays_remembered_are_the_rays_computed():
    """A pixel's ray is the same bits alone, in any batch, and again from memory; NaN
    pixels give NaN rays and are not remembered."""
    rng = np.random.default_rng(5)
    cam = random_rig(rng, n=1, distort=True).cameras[0]
    px = rng.uniform([0, 0], [639, 479], size=(40, 2))
    px[7] = np.nan
    o, d = cam.ray(px)  # computed
    assert np.isnan(d[7]).all() and np.isnan(o[7]).all() and np.isfinite(np.delete(d, 7, 0)).all()
    assert len(cam._rays) == 39
    for batch in (px[::-1], px[3:9], px[[5, 5, 30]]):
        np.testing.assert_array_equal(cam.ray(batch)[1],
                                      np.stack([cam._directions(p[None])[0] for p in batch]))
    np.testing.assert_array_equal(cam.ray(px)[1], d)  # from memory
    back = cam.project(o[:7] + 3.0 * d[:7])
    assert np.abs(back - px[:7]).max() < 1e-6


def test_a_full_memory_of_rays_is_forgotten_between_calls_never_within_one():
    # a ten-minute live session crashed with a KeyError when the memory was cleared
    # between looking up a batch's pixels and reading them back
    from mocap.model.rig import RAY_MEMO

    rng = np.random.default_rng(6)
    cam = random_rig(rng, n=1, distort=True).cameras[0]
    seen = rng.uniform([0, 0], [639, 479], size=(RAY_MEMO + 5, 2))
    cam.ray(seen)  # the memory is now over full
    mixed = np.concatenate([seen[:10], rng.uniform([0, 0], [639, 479], size=(10, 2))])
    d = cam.ray(mixed)[1]
    np.testing.assert_array_equal(d, np.stack([cam._directions(p[None])[0] for p in mixed]))
    assert len(cam._rays) == 20


def test_midpoint_of_skew_lines():
    o1, d1 = np.array([[0, 0, 0.0]]), np.array([[1, 0, 0.0]])
    o2, d2 = np.array([[0, 0, 1.0]]), np.array([[0, 1, 0.0]])
    np.testing.assert_allclose(closest_point_midpoint(o1, d1, o2, d2), [[0, 0, 0.5]])
    assert np.isnan(closest_point_midpoint(o1, d1, o2, d1)).all()  # parallel


def _bad(tmp_path, mutate):
    data = yaml.safe_load(open("configs/studio.yaml"))
    mutate(data)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(RigError) as info:
        Rig.load(path)
    msg = str(info.value)
    assert str(path) in msg
    return msg


def _set(cam, key, value):
    def f(d):
        d["cameras"][cam][key] = value
    return f


def _del(cam, key):
    def f(d):
        del d["cameras"][cam][key]
    return f


@pytest.mark.parametrize(
    "mutate, words",
    [
        (_del(1, "K"), ["camera 'h1'", "field 'K'", "missing"]),
        (_set(2, "t", [1, 2]), ["camera 'h2'", "field 't'", "shape"]),
        (_set(0, "R", [[1, 0, 0], [0, 2, 0], [0, 0, 1]]), ["camera 'h0'", "field 'R'", "rotation"]),
        (_set(0, "R", [[-1, 0, 0], [0, 1, 0], [0, 0, 1]]), ["field 'R'", "det"]),
        (_set(3, "K", [[500, 0, 320], [3, 500, 240], [0, 0, 1]]), ["camera 'h3'", "triangular"]),
        (_set(3, "K", [[-500, 0, 320], [0, 500, 240], [0, 0, 1]]), ["field 'K'", "positive"]),
        (_set(1, "name", "h0"), ["camera 'h0'", "duplicate"]),
        (_set(4, "role", "front"), ["camera 'h4'", "field 'role'", "side"]),
        (_set(5, "size", [100, 80]), ["camera 'top'", "outside the image", "size"]),
        (_set(5, "size", [640]), ["camera 'top'", "field 'size'"]),
        (_set(0, "dist", [0, 0, 0]), ["camera 'h0'", "field 'dist'"]),
        (_set(0, "K", "eye"), ["camera 'h0'", "field 'K'"]),
        (lambda d: d.pop("cameras"), ["field 'cameras'"]),
        (lambda d: d.update(fps=0), ["field 'fps'"]),
    ],
)
def test_bad_rig_errors(tmp_path, mutate, words):
    msg = _bad(tmp_path, lambda d: mutate(d))
    for w in words:
        assert w in msg, msg


def test_unreadable_rig_file(tmp_path):
    with pytest.raises(RigError, match="cannot read"):
        Rig.load(tmp_path / "nope.yaml")
    (tmp_path / "x.yaml").write_text("cameras: [unclosed")
    with pytest.raises(RigError, match="not valid YAML"):
        Rig.load(tmp_path / "x.yaml")


def test_look_at_geometry():
    cam = Camera.look_at("a", "side", [0, -3, 1], [0, 0, 1], fov_deg=60)
    np.testing.assert_allclose(cam.center, [0, -3, 1], atol=1e-12)
    px = cam.project(np.array([[0, 0, 1.0], [0, 0, 2.0], [1, 0, 1.0]]))
    np.testing.assert_allclose(px[0], [319.5, 239.5])
    assert px[1, 1] < 239.5  # up is up in the image (smaller y)
    assert px[2, 0] > 319.5  # +X is to the right when looking along +Y
    with pytest.raises(RigError):
        Camera.look_at("b", "side", [0, 0, 3], [0, 0, 0], up=[0, 0, 1], fov_deg=60)
    assert copy.deepcopy(cam).name == "a"


def test_vectorised_projection_equals_opencv():
    rng = np.random.default_rng(11)
    rig = random_rig(rng, n=5, distort=True)
    pts = rng.uniform([-1, -1, 0], [1, 1, 2], size=(100, 3))
    fast = rig.project(pts)
    ref = np.stack([c.project(pts) for c in rig])
    np.testing.assert_array_equal(np.isnan(fast), np.isnan(ref))
    ok = np.isfinite(ref)
    assert np.abs(fast[ok] - ref[ok]).max() < 1e-6
    sub = rig.project(pts, ["c3", "c1"])
    np.testing.assert_allclose(sub, fast[[3, 1]], equal_nan=True)
    # the terms a rig lacks are skipped: radial only (the studio's), every term (one
    # camera with tangential and k3 among undistorted ones), none
    for dist in ([-0.06, 0.02, 0, 0, 0], [-0.06, 0.02, 1e-3, -1e-3, 0.01], [0.0] * 5):
        cams = list(random_rig(rng, n=3, distort=False))
        cams[1] = dataclasses.replace(cams[1], dist=np.array(dist, float))
        some = Rig(cameras=tuple(cams), fps=15)
        ref = np.stack([c.project(pts) for c in some])
        assert np.abs(some.project(pts) - ref).max() < 1e-6, dist
