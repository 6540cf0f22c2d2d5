"""The fine foreground test: clothing a little off the wall's colour, below what one
noisy pixel can tell, is found on the smoothed pair; a shadow is not, nor the changed
colour of a shadow on a background clipped at white."""

import cv2
import numpy as np
import pytest

from mocap.views.fine import FineTest
from mocap.views.silhouette import Background, SilhouetteParams, SilhouetteTracker, silhouette

H, W = 240, 320
SIGMA = 4.0  # grey levels of sensor noise


def _noisy(img: np.ndarray, rng) -> np.ndarray:
    return np.clip(img + rng.normal(0.0, SIGMA, img.shape), 0, 255).astype(np.uint8)


def _person() -> np.ndarray:
    m = np.zeros((H, W), np.uint8)
    cv2.ellipse(m, (160, 120), (30, 90), 0, 0, 360, 255, -1)
    return m > 0


@pytest.fixture(scope="module")
def scene():
    rng = np.random.default_rng(5)
    wall = np.full((H, W, 3), (120.0, 110.0, 100.0))
    plate = _noisy(wall, rng)
    frame = wall.copy()
    person = _person()
    # the shirt: the wall's brightness, its colour 14 grey levels off (under the
    # single-pixel threshold of 18 with this noise)
    frame[person] = (130.0, 100.0, 100.0)
    shadow = np.zeros((H, W), bool)
    shadow[200:230, 200:300] = True
    frame[shadow] *= 0.7  # a shadow: darker, the wall's own colour
    return plate, _noisy(frame, rng), person, shadow


def test_the_single_pixel_test_loses_the_shirt(scene):
    plate, frame, person, _ = scene
    mask = silhouette(frame, Background.from_plate(plate)) > 0
    assert (mask & person).sum() < 0.5 * person.sum()


def test_the_fine_test_finds_it_and_not_the_shadow(scene):
    plate, frame, person, shadow = scene
    tracker = SilhouetteTracker(Background.from_plate(plate))
    mask = tracker(frame) > 0
    # all but a rim of the fine mask's erosion (at a strong edge the smoothing
    # spreads the person outwards by about that much)
    k = SilhouetteParams().fine_erode
    inner = cv2.erode(person.view(np.uint8), np.ones((k, k), np.uint8)) > 0
    assert (mask & inner).sum() > 0.95 * inner.sum()
    assert (mask & shadow).sum() < 0.01 * shadow.sum()
    near = cv2.dilate(person.view(np.uint8), np.ones((7, 7), np.uint8)) > 0
    assert (mask & ~near).sum() < 0.01 * person.sum()  # no halo beyond a few pixels
    off = SilhouetteTracker(Background.from_plate(plate), SilhouetteParams(fine_k=0.0))
    assert (off(frame) > 0).sum() < 0.5 * person.sum()


def test_a_shadow_on_a_clipped_background_is_not_taken_for_its_colour():
    rng = np.random.default_rng(6)
    lit = np.full((H, W, 3), (190.0, 255.0, 255.0))  # a bright floor, clipped in G, R
    plate = _noisy(lit, rng)
    frame = lit.copy()
    shadow = np.zeros((H, W), bool)
    shadow[60:180, 80:240] = True
    # the true colour was brighter than white: in shadow its chromaticity shows
    frame[shadow] = (150.0, 215.0, 230.0)
    frame = _noisy(frame, rng)
    bg, params = Background.from_plate(plate), SilhouetteParams()
    fine = FineTest.of(bg, params)
    assert fine.clipped[shadow[::2, ::2]].all()  # (on the half-size level)
    mask = fine.measured(frame, params).mask(frame, (0, 0, W, H), 1.0, params) > 0
    assert mask[shadow].mean() < 0.01
    unclipped = FineTest(fine.smooth, fine.inv_norm2, np.zeros_like(fine.clipped))
    mask = unclipped.measured(frame, params).mask(frame, (0, 0, W, H), 1.0, params) > 0
    assert mask[shadow].mean() > 0.5  # without the clip rule it would be foreground
