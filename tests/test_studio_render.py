"""The studio renders for real (EGL, Mesa llvmpipe headless): geometry, plates, noise."""

import cv2
import numpy as np
import pytest

from app.studio import Studio
from mocap.model import JOINTS, Body, Rig

PROGRAM = "kick,walk,punch,sweep,dance_a"


@pytest.fixture(scope="module")
def rig():
    return Rig.load("configs/studio.yaml")


@pytest.fixture(scope="module")
def studio(rig):
    s = Studio(rig, Body.default(), program=PROGRAM, seed=3)
    yield s
    s.close()


def person_mask(frame: np.ndarray, plate: np.ndarray, threshold: float = 30.0) -> np.ndarray:
    """(H, W) bool: differs from the plate, and not as a shadow does (a darker pixel
    of the same chromaticity)."""
    f = frame.astype(np.float32)
    b = plate.astype(np.float32) + 1.0
    differs = np.abs(f - b).max(axis=2) > threshold
    ratio = f / b
    mean = ratio.mean(axis=2)
    shadow = (mean > 0.3) & (mean < 0.97) & (np.abs(ratio - mean[..., None]).max(axis=2) < 0.07)
    mask = (differs & ~shadow).astype(np.uint8)
    return cv2.morphologyEx(mask, cv2.MORPH_OPEN, np.ones((2, 2), np.uint8)) > 0


def distance_outside(mask: np.ndarray, pixels: np.ndarray) -> np.ndarray:
    """(N,) pixels from each point to the nearest mask pixel (0 inside)."""
    d = cv2.distanceTransform((~mask).astype(np.uint8), cv2.DIST_L2, 5)
    h, w = mask.shape
    ij = np.round(pixels).astype(int)
    assert np.all((ij[:, 0] >= 0) & (ij[:, 0] < w) & (ij[:, 1] >= 0) & (ij[:, 1] < h))
    return d[ij[:, 1], ij[:, 0]]


def test_every_landmark_lies_in_the_person_mask_of_every_view(studio, rig):
    plates = studio.backgrounds()
    rng = np.random.default_rng(5)
    period = studio.program.preroll + studio.program.period
    frames = np.sort(rng.choice(int(period * rig.fps), size=6, replace=False))
    for frame in frames:
        images = studio.render(int(frame))
        exact = studio.masks()
        for cam in rig:
            px = cam.project(studio.truth.positions)
            mask = person_mask(images[cam.name], plates[cam.name])
            far = distance_outside(mask, px)
            bad = {JOINTS[k]: round(float(far[k]), 1) for k in np.nonzero(far > 2.0)[0]}
            assert not bad, f"frame {frame} camera {cam.name}: outside the mask by px {bad}"
            assert distance_outside(exact[cam.name] > 0, px).max() <= 1.0
    assert studio.truth.confidence.min() == 1.0 and studio.truth.frame == frames[-1]


def rasterise(px: np.ndarray, triangles: np.ndarray, shape) -> np.ndarray:
    """(H, W) bool: pixel centres inside any of the 2D triangles (the GL rule)."""
    out = np.zeros(shape, bool)
    for a, b, c in px[triangles]:
        lo = np.floor(np.minimum(np.minimum(a, b), c)).astype(int)
        hi = np.ceil(np.maximum(np.maximum(a, b), c)).astype(int) + 1
        lo, hi = np.maximum(lo, 0), np.minimum(hi, shape[::-1])
        if np.any(hi <= lo):
            continue
        x, y = np.meshgrid(np.arange(lo[0], hi[0]), np.arange(lo[1], hi[1]))
        e = np.stack(
            [
                (q[0] - p[0]) * (y - p[1]) - (q[1] - p[1]) * (x - p[0])
                for p, q in ((a, b), (b, c), (c, a))
            ]
        )
        inside = np.all(e >= 0, axis=0) | np.all(e <= 0, axis=0)
        out[y[inside], x[inside]] = True
    return out


def test_rendered_pixels_are_where_the_rig_projects(studio, rig):
    """Camera.project of the actor's surface rasterised by hand = the rendered silhouette:
    K (off-centre principal point), R, t and the lens distortion all match the rig."""
    studio.render(40)
    masks = studio.masks()
    verts = studio.surface_points()
    for name in ("h0", "top"):
        cam = rig[name]
        mine = rasterise(cam.project(verts), studio.actor.triangles, masks[name].shape)
        rendered = masks[name] > 0
        assert (mine ^ rendered).sum() < 0.02 * rendered.sum()
        ya, xa = np.nonzero(rendered)
        yb, xb = np.nonzero(mine)
        assert abs(xa.mean() - xb.mean()) < 0.5 and abs(ya.mean() - yb.mean()) < 0.5


def test_only_the_touched_box_is_remapped_and_it_changes_nothing(studio):
    studio.render(33)
    bones = studio._bones
    points = np.concatenate([bones[:, :3, 3], studio.truth.positions])
    fast = studio.renderer.render(bones, points)
    whole = studio.renderer.render(bones, points, whole=True)
    for a, b in zip(fast, whole, strict=True):
        np.testing.assert_array_equal(a, b)


def test_same_seed_same_frames_other_seed_other_noise(studio, rig):
    twin = Studio(rig, Body.default(), program=PROGRAM, seed=3)
    other = Studio(rig.subset(["h2"]), Body.default(), program=PROGRAM, seed=4)
    try:
        a, b = studio.render(21), twin.render(21)
        for name in rig.names:
            np.testing.assert_array_equal(a[name], b[name])
        for name, plate in studio.backgrounds().items():
            np.testing.assert_array_equal(plate, twin.backgrounds()[name])
        twin.next_frames()  # drawing frames in another order changes nothing
        assert twin.frame == 22 and twin.t == pytest.approx(22 / rig.fps)
        assert twin.truth.frame == 22 and twin.truth.t == twin.t
        np.testing.assert_array_equal(twin.render(21)["h2"], a["h2"])
        c = other.render(21)["h2"]
        assert np.abs(c.astype(int) - a["h2"]).mean() > 0.5
        np.testing.assert_array_equal(other.truth.positions, studio.truth.positions)
    finally:
        twin.close()
        other.close()


def test_plates_noise_and_gain_are_modest(studio, rig):
    plates = studio.backgrounds()
    clean = studio.renderer.plates
    for i, cam in enumerate(rig):
        w, h = cam.size
        assert plates[cam.name].shape == (h, w, 3) and plates[cam.name].dtype == np.uint8
        noise = plates[cam.name].astype(float) - clean[i]
        assert abs(noise.mean()) < 0.1 and 1.7 < noise.std() < 2.3
    # Per-frame gain within +-2 % of the plate, away from the actor.
    images = studio.render(7)
    masks = studio.masks()
    gains = studio.noise.gains(7)
    for i, cam in enumerate(rig):
        away = cv2.dilate(masks[cam.name], np.ones((41, 41), np.uint8)) == 0
        ratio = images[cam.name][away].mean() / clean[i][away].mean()
        assert abs(ratio - gains[i]) < 0.01 and abs(ratio - 1) < 0.025


def test_the_shadow_is_darker_floor_of_the_same_colour(rig):
    with Studio(rig.subset(["h2", "top"]), Body.default(), program="kick", noise=False) as s:
        images = s.render(10)
        masks = s.masks()
        for i, name in enumerate(("h2", "top")):
            plate = s.renderer.plates[i].astype(float)
            img = images[name].astype(float)
            darker = (img.sum(axis=2) < 0.9 * plate.sum(axis=2)) & (masks[name] == 0)
            darker &= cv2.dilate(masks[name], np.ones((5, 5), np.uint8)) == 0
            assert darker.sum() > 300, name  # a shadow on the floor, in view
            ratio = img[darker] / (plate[darker] + 1e-6)
            assert 0.4 < np.median(ratio) < 0.75
            spread = np.median(ratio.max(axis=1) - ratio.min(axis=1))
            assert spread < 0.03  # the same chromaticity


def test_a_bigger_body_file_gives_a_bigger_silhouette(studio, rig):
    data = Body.default().to_dict()
    tall = Body.from_dict({k: v * 1.15 for k, v in data.items()})
    plates = studio.backgrounds()
    images = studio.render(0)
    heights = {}
    with Studio(rig.subset(["h2", "top"]), tall, program="kick", seed=3) as big:
        big_plates, big_images = big.backgrounds(), big.render(0)
        for name in ("h2", "top"):
            ys0, xs0 = np.nonzero(person_mask(images[name], plates[name]))
            ys1, xs1 = np.nonzero(person_mask(big_images[name], big_plates[name]))
            heights[name] = (np.ptp(ys1) / np.ptp(ys0), np.ptp(xs1) / np.ptp(xs0))
    assert 1.12 < heights["h2"][0] < 1.22  # standing height in the front view
    assert 1.1 < heights["h2"][1] < 1.25  # arm span
    assert 1.1 < heights["top"][1] < 1.3  # arm span seen from above
