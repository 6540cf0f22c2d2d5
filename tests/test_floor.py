"""The cross-view shadow test (mocap/views/floor.py) and the silhouettes it judges:
synthetic floor patches on the studio's rig, then real renders of the two failure
classes it is for (clothes of the floor's colour, darker than a shadow may be; a
shadow darker than the single-image rule allows)."""

from pathlib import Path

import cv2
import numpy as np
import pytest

from mocap.model import Body, Rig
from mocap.views.floor import PERSON, SHADOW, STEP, UNKNOWN, FloorTest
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
    """The camera's pixels of a floor patch (``half``: the square's half side, or the
    rectangle's (x, y) half sides), as a filled polygon mask."""
    cx, cy = centre
    hx, hy = (half, half) if np.isscalar(half) else half
    corners = np.array([[cx - hx, cy - hy, 0], [cx + hx, cy - hy, 0],
                        [cx + hx, cy + hy, 0], [cx - hx, cy + hy, 0]], float)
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


def test_a_patch_darkened_in_every_view_is_not_called_the_persons(rig):
    plates = _plates(rig)
    test = FloorTest(rig, plates, shadow_views=2)
    images = {}
    frames = _plates(rig, seed=1)  # the same room, fresh sensor noise
    for cam in rig:
        img = frames[cam.name]
        img[_floor_patch(cam, (0.0, 0.0), 0.5)] //= 2  # the same floor patch, darker
        images[cam.name] = img
    verdicts = test(images)
    side = rig.by_role("side")[0]
    r, c = _centre_block(side, (0.0, 0.0, 0.0))
    # a shadow: no view sees it empty, every view sees it darkened alone, nobody near
    assert verdicts[side.name].blocks[r, c] == SHADOW
    # without SHADOW verdicts (the engine's default): nothing said, the single-image rule
    assert FloorTest(rig, plates)(images)[side.name].blocks[r, c] == UNKNOWN
    # the frame's gain and spread are the background's: nearly 1, and the sensor
    # noise's share of the brightness (2 grey levels of 120)
    assert abs(verdicts[side.name].gain - 1.0) < 0.02
    assert 0.005 < verdicts[side.name].spread < 0.05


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


def _column(cam, centre, radius, height):
    """The camera's pixels of an upright cylinder standing on the floor at ``centre``."""
    a = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    ring = np.stack([centre[0] + radius * np.cos(a), centre[1] + radius * np.sin(a)], 1)
    pts = np.concatenate([np.c_[ring, np.full(len(a), z)] for z in np.linspace(0, height, 12)])
    px = cam.project(pts)
    mask = np.zeros((cam.size[1], cam.size[0]), np.uint8)
    cv2.fillConvexPoly(mask, cv2.convexHull(np.round(px).astype(np.int32)), 255)
    return mask > 0


def _dark_floor(rig, centre, half, column=None):
    """Plates and images of the rig: a floor rectangle (``centre`` (x, y), ``half`` its
    (x, y) half sides) at a quarter of its brightness (darker than the single-image rule
    calls a shadow) and, optionally, a red column ``(xy, radius)`` 1 m tall standing in
    it."""
    plates = _plates(rig)
    images = _plates(rig, seed=1)
    for cam in rig:
        img = images[cam.name]
        img[_floor_patch(cam, centre, half)] //= 4
        if column is not None:
            img[_column(cam, column[0], column[1], 1.0)] = (40, 40, 200)
    return plates, images


def test_a_shadow_darker_than_the_single_image_rule_leaves_the_silhouette(rig):
    plates, images = _dark_floor(rig, (0.3, 0.3), (0.4, 0.4))
    side = rig.by_role("side")[0]
    bg = Background.from_plate(plates[side.name])
    alone = silhouette(images[side.name], bg, SilhouetteParams())
    assert (alone > 0).sum() > 2000  # one view alone: the patch is a person-sized region
    verdicts = FloorTest(rig, plates, shadow_views=2)(images)
    judged = silhouette(images[side.name], bg, SilhouetteParams(), verdict=verdicts[side.name])
    assert (judged > 0).sum() < 0.1 * (alone > 0).sum()
    # the top camera's steep rays too (its PERSON verdicts stay off)
    top = rig.by_role("top")[0]
    r, c = _centre_block(top, (0.3, 0.3, 0.0))
    assert verdicts[top.name].blocks[r, c] == SHADOW
    # with the test off, the single-image rule stands
    off = FloorTest(rig, plates)(images)
    assert not (off[side.name].blocks == SHADOW).any()


def test_a_shadow_beside_the_legs_is_left_to_the_single_image_rule(rig):
    # a long dark shadow cast from an upright column (a person's legs) along the floor:
    # the floor points near the column may be the person's (feet, trousers in their own
    # shadow), those along the shadow beyond not
    plates, images = _dark_floor(rig, (0.6, 0.0), (0.6, 0.1), column=((0.0, 0.0), 0.12))
    verdicts = FloorTest(rig, plates, shadow_views=2)(images)
    near = far = looked = 0
    for cam in rig.by_role("side"):
        for x in (0.2, 0.25, 0.75, 0.85, 0.95, 1.05):
            r, c = _centre_block(cam, (x, 0.0, 0.0))
            if _column(cam, (0.0, 0.0), 0.16, 1.0)[r * STEP, c * STEP]:
                continue  # behind the column in this view
            shadow = verdicts[cam.name].blocks[r, c] == SHADOW
            if x < 0.5:
                assert not shadow, (cam.name, x)
                near += 1
            else:
                far += shadow
                looked += 1
    assert near >= 6
    assert far >= 0.8 * looked  # most views call the far shadow a shadow


def test_a_top_cameras_steep_rays_get_no_verdict(rig):
    plates = _plates(rig)
    verdicts = FloorTest(rig, plates)(plates)
    top = rig.by_role("top")[0]
    r, c = (s // 2 for s in verdicts[top.name].blocks.shape)
    assert verdicts[top.name].blocks[r, c] == 0  # UNKNOWN: the single-image rule


def _render(scene, frame=20, variety=None):
    from app.studio import Studio
    from app.studio.variety import draw

    if variety is not None:
        v = draw(variety)
        rig, body, scene, program = v.rig, v.body, v.scene, "kick"
    else:
        rig, body, program = Rig.load(ROOT / "configs" / "studio.yaml"), Body.default(), "walk"
    with Studio(rig, body, program=program, seed=3, scene=scene) as st:
        plates = st.backgrounds()
        images = st.render(frame)
        masks = st.masks()
    return rig, plates, images, masks


def _judge(rig, plates, images, with_verdicts, shadow_views=0):
    verdicts = FloorTest(rig, plates, shadow_views=shadow_views)(images) if with_verdicts else {}
    return {c.name: silhouette(images[c.name], Background.from_plate(plates[c.name]),
                               SilhouetteParams(), verdict=verdicts.get(c.name)) > 0
            for c in rig}


def _shares(rig, plates, images, masks, share, shadow_views=0):
    """{with the other views' word: share(silhouette, truth mask) pooled over the side
    views}, for False and True; ``share`` returns (count, of)."""
    out = {}
    for flag in (False, True):
        sil = _judge(rig, plates, images, flag, shadow_views)
        got = np.array([share(sil[c.name], masks[c.name]) for c in rig.by_role("side")])
        out[flag] = got[:, 0].sum() / got[:, 1].sum()
    return out


def test_grey_trousers_on_a_grey_floor_are_kept():
    # studio variety 20 (one of those the cross-view test was chosen on): grey-mauve
    # trousers on a grey-green floor, 7 side cameras; to one view the legs are the
    # floor in shade, to the others the person
    rig, plates, images, masks = _render(None, frame=27, variety=20)

    def found(sil, mask):
        truth = cv2.erode(mask, np.ones((5, 5))) > 0
        return int((sil & truth).sum()), int(truth.sum())

    recall = _shares(rig, plates, images, masks, found)
    assert recall[False] < 0.8, recall  # the failure class is there to begin with
    assert recall[True] > recall[False] + 0.1, recall


def test_the_shadow_of_a_dim_room_leaves_with_shadow_verdicts():
    # a dim room: the actor's shadow on the floor is darker than params.dark, which
    # one view alone calls the person; the other views see that floor darkened too,
    # and beyond the feet it is a shadow (a SHADOW verdict), the person kept whole (a
    # high light's short shadow: most of it lies where the feet may be, and stays)
    rig, plates, images, masks = _render({"light": {"ambient": 0.2, "diffuse": 0.9}})

    def outside(sil, mask):
        near = cv2.dilate(mask, np.ones((9, 9))) > 0
        return int((sil & ~near).sum()), int((mask > 0).sum())

    def found(sil, mask):
        truth = cv2.erode(mask, np.ones((5, 5))) > 0
        return int((sil & truth).sum()), int(truth.sum())

    plain = _shares(rig, plates, images, masks, outside)
    assert plain[False] > 0.05, plain  # the shadow joins the silhouette
    assert plain[True] <= plain[False] * 1.05 + 0.01, plain  # PERSON verdicts add nothing
    extra = _shares(rig, plates, images, masks, outside, shadow_views=2)
    assert extra[True] < 0.85 * extra[False], extra  # measured 0.135 -> 0.101
    recall = _shares(rig, plates, images, masks, found, shadow_views=2)
    assert recall[True] >= recall[False] - 0.01, recall


def test_the_engine_asks_for_shadow_verdicts_only_when_told(rig):
    from mocap.engine import Engine, EngineParams

    plates = _plates(rig)
    for on, views in ((False, 0), (True, 2)):
        with Engine(rig, Body.default(), plates, EngineParams(shadow_verdicts=on)) as engine:
            assert engine.views.floor.shadow_views == views
