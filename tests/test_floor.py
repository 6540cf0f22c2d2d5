"""The cross-view shadow test (mocap/views/floor.py) and the silhouettes it judges:
synthetic floor patches on the studio's rig, then real renders of the two failure
classes it is for (clothes of the floor's colour, darker than a shadow may be; a
shadow darker than the single-image rule allows)."""

from pathlib import Path

import cv2
import numpy as np
import pytest

from mocap.model import Body, Rig
from mocap.views.floor import PERSON, SHADOW, STEP, FloorTest
from mocap.views.silhouette import Background, SilhouetteParams, silhouette

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def rig() -> Rig:
    return Rig.load(ROOT / "configs" / "studio.yaml")


def _plates(rig, seed=0):
    rng = np.random.default_rng(seed)
    return {c.name: np.clip(rng.normal(120, 2, (c.size[1], c.size[0], 3)), 0, 255)
            .astype(np.uint8) for c in rig}


def _floor_patch(cam, centre, half):
    """The camera's pixels of a square floor patch, as a filled polygon mask."""
    cx, cy = centre
    corners = np.array([[cx - half, cy - half, 0], [cx + half, cy - half, 0],
                        [cx + half, cy + half, 0], [cx - half, cy + half, 0]], float)
    # the sides sampled finely: the distortion bends them
    t = np.linspace(0, 1, 20)[:, None]
    edge = np.concatenate([a + t * (b - a) for a, b in zip(corners, np.roll(corners, -1, 0),
                                                             strict=True)])
    px = cam.project(edge)
    mask = np.zeros((cam.size[1], cam.size[0]), np.uint8)
    cv2.fillPoly(mask, [np.round(px).astype(np.int32)], 255)
    return mask > 0


def _centre_block(cam, point):
    u, v = cam.project(np.array([point], float))[0]
    return int(v // STEP), int(u // STEP)


def test_a_patch_darkened_in_every_view_is_a_shadow(rig):
    plates = _plates(rig)
    test = FloorTest(rig, plates)
    images = {}
    frames = _plates(rig, seed=1)  # the same room, fresh sensor noise
    for cam in rig:
        img = frames[cam.name]
        img[_floor_patch(cam, (0.0, 0.0), 0.5)] //= 2  # the same floor patch, darker
        images[cam.name] = img
    verdicts = test(images)
    side = rig.by_role("side")[0]
    r, c = _centre_block(side, (0.0, 0.0, 0.0))
    assert verdicts[side.name].blocks[r, c] == SHADOW
    # the frame's gain and noise are the background's: nearly 1, a few grey levels^2
    assert abs(verdicts[side.name].gain - 1.0) < 0.02
    assert 0.0 < verdicts[side.name].noise < 30.0


def test_a_dark_patch_only_one_view_sees_is_the_persons(rig):
    plates = _plates(rig)
    test = FloorTest(rig, plates)
    side = rig.by_role("side")[0]
    images = _plates(rig, seed=1)
    # something dark at knee height above the rig's centre, seen by this view only: its floor
    # point lies far behind, and the other views see the floor there empty
    point = np.array([0.0, 0.0, 0.5])
    u, v = np.round(side.project(point[None])[0]).astype(int)
    images[side.name][v - 12 : v + 12, u - 12 : u + 12] //= 2
    verdicts = test(images)
    r, c = v // STEP, u // STEP
    assert verdicts[side.name].blocks[r, c] == PERSON


def test_a_top_cameras_steep_rays_get_no_verdict(rig):
    plates = _plates(rig)
    verdicts = FloorTest(rig, plates)(plates)
    top = rig.by_role("top")[0]
    r, c = (s // 2 for s in verdicts[top.name].blocks.shape)
    assert verdicts[top.name].blocks[r, c] == 0  # UNKNOWN: the single-image rule


def _render(scene, frame=20):
    from app.studio import Studio

    rig = Rig.load(ROOT / "configs" / "studio.yaml")
    with Studio(rig, Body.default(), program="walk", seed=3, scene=scene) as st:
        plates = st.backgrounds()
        images = st.render(frame)
        masks = st.masks()
    return rig, plates, images, masks


def _judge(rig, plates, images, with_verdicts, **params):
    verdicts = FloorTest(rig, plates)(images) if with_verdicts else {}
    return {c.name: silhouette(images[c.name], Background.from_plate(plates[c.name]),
                               SilhouetteParams(**params), verdict=verdicts.get(c.name)) > 0
            for c in rig}


def test_trousers_of_the_floors_colour_in_shade_are_kept():
    # trousers of the floor's own grey at a third of its brightness: to one view a
    # shadow (the floor's chromaticity, darker), to the others the person
    rig, plates, images, masks = _render({"actor": {"trousers": "#2a2b2a"}})
    recall = {}
    for flag in (False, True, "veto"):
        sil = _judge(rig, plates, images, bool(flag), shadow_veto=flag == "veto")
        got, total = 0, 0
        for cam in rig.by_role("side"):
            truth = masks[cam.name] > 0
            rows = np.nonzero(truth.any(axis=1))[0]
            legs = truth.copy()
            legs[: rows[0] + int(0.55 * (rows[-1] - rows[0]))] = False  # the lower part
            legs = cv2.erode(legs.astype(np.uint8), np.ones((5, 5))) > 0
            got += int((sil[cam.name] & legs).sum())
            total += int(legs.sum())
        recall[flag] = got / total
    assert recall[True] > 0.95, recall
    assert recall[True] >= recall[False] - 0.02, recall
    # the shadow veto (off by default) calls much of them shadow: their floor points
    # lie at the feet, which the other views see hidden or in the person's shadow
    assert recall["veto"] < recall[True] - 0.1, recall


def test_the_shadow_veto_rules_out_a_shadow_darker_than_the_dark_bound():
    # a dim room: the actor's shadow on the floor is darker than params.dark, which
    # one view alone calls the person; with shadow_veto the views that see the floor
    # point darkened too rule it out
    rig, plates, images, masks = _render({"light": {"ambient": 0.2, "diffuse": 0.9}})
    extra = {}
    for flag in (False, True):
        sil = _judge(rig, plates, images, flag, shadow_veto=flag)
        out, area = 0, 0
        for cam in rig.by_role("side"):
            near = cv2.dilate(masks[cam.name], np.ones((9, 9))) > 0
            out += int((sil[cam.name] & ~near).sum())
            area += int((masks[cam.name] > 0).sum())
        extra[flag] = out / area
    assert extra[False] > 0.05, extra  # the failure class is there to begin with
    assert extra[True] < 0.5 * extra[False], extra
