"""Seen by the others (mocap/views/agreement.py): the other views' coarse hull of one
view, the pixels it fills, and a real render of the failure class it is for (clothes
of the wall's colour lost in some views)."""

from pathlib import Path

import cv2
import numpy as np
import pytest

from mocap.model import Rig
from mocap.views import agreement
from mocap.views.agreement import STEP, HullVotes, filled, weak_blocks
from mocap.views.floor import HULL, FloorTest
from mocap.views.silhouette import Background, SilhouetteParams, silhouette

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def rig() -> Rig:
    return Rig.load(ROOT / "configs" / "studio.yaml")


def _column_blocks(cam, z0, z1, centre=(0.0, 0.0), radius=0.2):
    """The camera's block grid with a vertical column of ``radius`` from ``z0`` to
    ``z1`` metres (a person's trunk, say) marked 255."""
    w, h = cam.size
    a = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    ring = np.column_stack([centre[0] + radius * np.cos(a), centre[1] + radius * np.sin(a)])
    pts = np.concatenate([np.column_stack([ring, np.full(len(a), z)]) for z in (z0, z1)])
    px = cam.project(pts) / STEP
    out = np.zeros((-(-h // STEP), -(-w // STEP)), np.uint8)
    cv2.fillConvexPoly(out, cv2.convexHull(np.round(px).astype(np.int32)), 255)
    return out


def _block_of(cam, point):
    u, v = cam.project(np.array([point], float))[0]
    return int(v // STEP), int(u // STEP)


def test_a_view_that_lost_the_upper_body_is_told_where_the_others_see_it(rig):
    votes = HullVotes(rig, set(rig.names))
    side = rig.by_role("side")[0]
    differs = {c.name: _column_blocks(c, 0.0, 1.8) for c in rig}
    differs[side.name] = _column_blocks(side, 0.0, 0.9)  # this view lost the shirt
    hull = votes.others_hull(side.name, differs)
    assert hull[_block_of(side, (0.0, 0.0, 1.4))]  # the chest: the others see it
    assert not hull[_block_of(side, (0.0, 0.0, 2.4))]  # above the head: nobody
    assert not hull[_block_of(side, (1.2, 0.0, 1.4))]  # beside the person: nobody
    counts = votes.counts(differs)
    assert np.array_equal(votes.others_hull(side.name, differs, counts), hull)


def test_what_one_or_two_views_alone_see_is_nobody(rig):
    votes = HullVotes(rig, set(rig.names))
    sides = rig.by_role("side")
    empty = {c.name: np.zeros_like(_column_blocks(c, 0.0, 1.8)) for c in rig}
    for c in sides[:2]:  # a column seen by two views only (a reflection, a shadow)
        empty[c.name] = _column_blocks(c, 0.3, 1.8, centre=(0.6, 0.4))
    for c in sides[2:]:
        assert not votes.others_hull(c.name, empty).any()


def test_a_top_camera_is_told_nothing(rig):
    top = rig.by_role("top")[0]
    votes = HullVotes(rig, set(rig.names))
    differs = {c.name: _column_blocks(c, 0.0, 1.8) for c in rig}
    assert votes.others_hull(top.name, differs) is None


def test_a_large_lost_piece_is_filled_and_a_thin_gap_is_not():
    hull = np.zeros((60, 80), bool)
    hull[10:50, 20:40] = True  # the others' hull, in blocks: 160 x 80 pixels
    fg = np.zeros((240, 320), np.uint8)
    fg[120:200, 80:160] = 255  # the view kept the lower half
    out = filled(fg, hull, (0, 0, 320, 240))
    assert out[60:110, 90:150].all()  # the upper half, less the outer ring of blocks
    assert not out[:36, :].any() and not out[:, :80].any()  # nothing beyond the hull
    # a sliver (an arm's gap to the body) is a small piece of the hull: left alone
    fg2 = np.full((240, 320), 0, np.uint8)
    fg2[40:200, 80:160] = 255
    fg2[100:104, 100:140] = 0
    gap = np.s_[100:104, 100:140]
    assert np.array_equal(filled(fg2, hull, (0, 0, 320, 240))[gap], fg2[gap])
    # an roi off the block grid reads the right blocks
    part = filled(fg[50:230, 70:300].copy(), hull, (70, 50, 300, 230))
    assert np.array_equal(part, out[50:230, 70:300])


def test_weak_blocks_are_colour_or_brightening_never_darkening_alone():
    rng = np.random.default_rng(0)
    alpha = (1.0 + rng.normal(0, 0.01, (60, 80))).astype(np.float32)
    chroma2 = (rng.normal(0, 1.0, (60, 80)) ** 2 + rng.normal(0, 1.0, (60, 80)) ** 2
               ).astype(np.float32)
    alpha[10:20, 10:20] = 0.7  # a shadow: darker, the same colour
    chroma2[30:40, 10:20] = 60.0  # another colour, a little
    alpha[30:40, 40:50] = 1.08  # a little brighter
    weak = weak_blocks(alpha, chroma2, 1.0, 2.5, 3.0) > 0
    assert not weak[11:19, 11:19].any()
    assert weak[31:39, 11:19].all() and weak[31:39, 41:49].all()
    assert weak.mean() < 0.1


def _render(variety, frame):
    from app.studio import Studio
    from app.studio.variety import draw

    v = draw(variety)
    with Studio(v.rig, v.body, program="kick", seed=3, scene=v.scene) as st:
        plates = st.backgrounds()
        images = st.render(frame)
        masks = st.masks()
    return v.rig, plates, images, masks


def test_a_shirt_of_the_walls_colour_is_found_where_the_others_see_it():
    # studio variety 12 (a tuning variety): a yellow shirt before a yellow wall, eight
    # side cameras; several views lose the shirt, the others see it
    rig, plates, images, masks = _render(12, 10)
    got = {}
    for weak in (0.0, 2.5):
        verdicts = FloorTest(rig, plates, weak_chroma=weak)(images)
        found = extra = of = 0
        for c in rig.by_role("side"):
            sil = silhouette(images[c.name], Background.from_plate(plates[c.name]),
                             SilhouetteParams(), verdict=verdicts[c.name]) > 0
            truth = masks[c.name] > 0
            found += int((sil & cv2.erode(truth.view(np.uint8), np.ones((5, 5))) > 0).sum())
            extra += int((sil & ~(cv2.dilate(truth.view(np.uint8), np.ones((9, 9))) > 0)).sum())
            of += int(truth.sum())
        got[weak] = (found / of, extra / of)
        if weak:
            assert any((v.blocks == HULL).any() for v in verdicts.values())
    assert got[0.0][0] < 0.7, got  # the failure class is there to begin with (0.54)
    assert got[2.5][0] > got[0.0][0] + 0.15, got  # (0.78)
    assert got[2.5][1] < got[0.0][1] + 0.02, got


def test_the_lattice_is_where_an_arc_of_cameras_looks(rig):
    # the studio's side cameras stand on an arc in front of the person: the lattice is
    # centred on the point their axes meet, not on the cameras' own centre
    centre = agreement.looked_at(rig.by_role("side"))
    assert np.linalg.norm(centre) < 0.3, centre  # (the studio's actor stands at the origin)
    assert np.linalg.norm(np.mean([c.center[:2] for c in rig.by_role("side")], axis=0)) > 1.0
