"""Pure functions of the per-camera analysis on small synthetic masks."""

import cv2
import numpy as np
import pytest

from mocap.views.analyzer import ContourParams, curvature_maxima, lv_maxima
from mocap.views.contour import k_cosine, local_maxima, lv, trace_contour
from mocap.views.silhouette import Background, SilhouetteTracker, silhouette
from mocap.views.top import principal_axis, remove_arms


def star_mask(tips=5, r_out=150, r_in=55, size=400, rot=0.0):
    ang = np.linspace(0, 2 * np.pi, 2 * tips, endpoint=False) + rot - np.pi / 2
    rad = np.where(np.arange(2 * tips) % 2 == 0, r_out, r_in)
    c = size / 2
    poly = np.stack([c + rad * np.cos(ang), c + rad * np.sin(ang)], axis=1)
    m = np.zeros((size, size), np.uint8)
    cv2.fillPoly(m, [np.round(poly).astype(np.int32)], 255)
    return m, poly[::2]


def test_contour_is_clockwise_from_the_point_above_the_centroid():
    m = np.zeros((100, 100), np.uint8)
    cv2.rectangle(m, (20, 30), (70, 80), 255, -1)
    c = trace_contour(m)
    np.testing.assert_allclose(c.centroid, [45, 55], atol=0.5)
    np.testing.assert_allclose(c.start, [45, 30], atol=1)
    # clockwise as displayed (y down): from the top edge we first move right (+x)
    assert c.points[5, 0] > c.points[0, 0]
    assert trace_contour(np.zeros((10, 10), np.uint8)) is None


def test_lv_maxima_find_the_star_tips():
    m, tips = star_mask(rot=0.2)
    c = trace_contour(m)
    idx = lv_maxima(c, ContourParams())
    found = c.points[idx]
    assert len(found) == 5
    for tip in tips:
        assert np.min(np.linalg.norm(found - tip, axis=1)) < 4.0


def test_lv_is_eq1():
    p = np.array([[3.0, 4.0]])
    assert lv(p, np.zeros(2), np.array([3.0, 0.0]))[0] == pytest.approx(25 + 16)


def test_local_maxima_circular():
    v = np.array([5, 1, 0, 1, 2, 1, 0, 1, 4.0])
    assert list(local_maxima(v, 2)) == [0, 4]
    assert list(local_maxima(v, 2, prominence=3)) == [0]


def test_k_cosine_tip():
    m, tips = star_mask(tips=3, r_out=150, r_in=40)
    c = trace_contour(m)
    idx = curvature_maxima(c, ContourParams(), min_cos=0.3)
    assert len(idx) == 3
    assert np.max(k_cosine(c.points, 10)) > 0.5


@pytest.mark.parametrize("deg", [0, 20, 45, 70, 90, 120, 160])
def test_principal_axis_of_rotated_ellipse(deg):
    m = np.zeros((300, 300), np.uint8)
    cv2.ellipse(m, (150, 140), (100, 40), deg, 0, 360, 255, -1)
    g, axis, elong = principal_axis(m)
    np.testing.assert_allclose(g, [150, 140], atol=0.5)
    want = np.array([np.cos(np.radians(deg)), np.sin(np.radians(deg))])
    assert abs(axis @ want) > np.cos(np.radians(1.0))
    assert elong == pytest.approx(2.5, rel=0.05)


def test_opening_removes_arms_keeps_trunk():
    m = np.zeros((300, 300), np.uint8)
    cv2.ellipse(m, (150, 150), (60, 30), 0, 0, 360, 255, -1)  # shoulders, top view
    cv2.line(m, (150, 150), (150, 280), 255, 9)  # an arm stretched forward
    g, axis, _ = principal_axis(m)
    core = remove_arms(m)
    g2, axis2, _ = principal_axis(core)
    assert core[270, 150] == 0 and core[150, 150] == 255
    assert abs(axis2[0]) > 0.999  # shoulder line horizontal again
    assert abs(g2[1] - 150) < abs(g[1] - 150)


def test_silhouette_ignores_shadow_and_noise():
    rng = np.random.default_rng(0)
    plate = np.full((240, 320, 3), (90, 140, 170), np.uint8)
    img = plate.astype(np.float64)
    img[150:200, 40:300] *= 0.6  # a shadow: darker, same colour
    cv2.rectangle(img, (140, 40), (180, 200), (40, 60, 200), -1)  # the person
    img = np.clip(img + rng.normal(0, 2.5, img.shape), 0, 255).astype(np.uint8)
    bg = Background.from_plate(plate)
    m = silhouette(img, bg)
    assert m[120, 160] == 255 and m[175, 60] == 0 and m[175, 280] == 0
    assert abs(int(m.sum() / 255) - 41 * 161) < 200
    tracker = SilhouetteTracker(bg)
    first, second = tracker(img), tracker(img)  # the second examines only a box
    assert tracker.roi is not None and np.array_equal(first, second)
    empty = silhouette(plate, bg)
    assert empty.max() == 0


def test_foreground_reusing_its_work_arrays_gives_the_same_mask():
    from mocap.views.silhouette import Scratch, SilhouetteParams, foreground

    rng = np.random.default_rng(1)
    plate = rng.integers(0, 256, (120, 160, 3), dtype=np.uint8)
    img = np.clip(plate + rng.normal(0, 20, plate.shape), 0, 255).astype(np.uint8)
    img[30:90, 50:110] = (40, 60, 200)
    bg, p, scratch = Background.from_plate(plate), SilhouetteParams(), Scratch()
    fresh = foreground(img, bg, p)
    assert 0 < fresh.sum() / 255 < fresh.size
    # a large call, then a smaller one in the same (now larger) arrays, then large again
    np.testing.assert_array_equal(foreground(img, bg, p, scratch), fresh)
    sub = Background(bg.image[10:50, 20:70], bg.inv_norm2[10:50, 20:70])
    np.testing.assert_array_equal(foreground(img[10:50, 20:70], sub, p, scratch),
                                  fresh[10:50, 20:70])
    np.testing.assert_array_equal(foreground(img, bg, p, scratch), fresh)


def test_colour_boxes_decide_pixels_as_the_full_test_does():
    """The boxes' shortcut gives the full test's mask, pixel for pixel: on backgrounds
    from black to white and saturated, with shadows, gain changes, noise and colours
    just either side of every threshold, for default and other settings."""
    from mocap.views.silhouette import ColourBoxes, Scratch, SilhouetteParams, foreground

    rng = np.random.default_rng(5)
    plate = rng.integers(0, 256, (90, 120, 3), dtype=np.uint8)
    plate[:20] = 0  # black
    plate[20:30] = 255  # white
    plate[30:40, :, 0] = 0  # saturated
    scale = rng.uniform(0.3, 1.4, (90, 120, 1))  # shadows and gain
    img = plate * scale + rng.normal(0, 12, plate.shape)
    img[60:, :60] = rng.integers(0, 256, (30, 60, 3))  # anything
    img = np.clip(img, 0, 255).astype(np.uint8)
    bg = Background.from_plate(plate)
    for params in (SilhouetteParams(), SilhouetteParams(chroma=6.0, dark=0.8, bright=1.05),
                   SilhouetteParams(chroma=40.0, dark=0.2, bright=2.0)):
        boxes = ColourBoxes.of(bg, params)
        dense = foreground(img, bg, params)
        assert 0 < dense.sum() / 255 < dense.size
        np.testing.assert_array_equal(foreground(img, bg, params, boxes=boxes), dense)
        roi = (13, 7, 101, 77)
        np.testing.assert_array_equal(
            foreground(img, bg, params, Scratch(), roi=roi, boxes=boxes),
            dense[7:77, 13:101])
    # the boxes decide most pixels of an image close to its background
    near = np.clip(plate + rng.normal(0, 2, plate.shape), 0, 255).astype(np.uint8)
    b = ColourBoxes.of(bg, SilhouetteParams())
    inner = np.all((near >= b.inner_low) & (near <= b.inner_high), axis=2)
    assert inner[40:].mean() > 0.9


def test_silhouette_tracker_moves_out_only_the_side_a_region_touched(monkeypatch):
    """A region that jumps right past its box: the second look extends the box to the
    right only, and finds the whole image's mask."""
    import mocap.views.silhouette as sil

    rois = []
    whole = sil.silhouette
    monkeypatch.setattr(sil, "silhouette",
                        lambda *a, **k: rois.append(a[3] if len(a) > 3 else k.get("roi"))
                        or whole(*a, **k))
    plate = np.full((240, 320, 3), (90, 140, 170), np.uint8)
    bg = Background.from_plate(plate)
    tracker = SilhouetteTracker(bg)
    img = plate.copy()
    img[60:180, 40:80] = (30, 200, 60)
    tracker(img), tracker(img)
    img = plate.copy()
    img[60:180, 40:80] = (30, 200, 60)
    img[100:120, 80:120] = (30, 200, 60)  # an arm swung out to the right
    rois.clear()
    mask = tracker(img)
    assert len(rois) == 2 and rois[0] is not None and rois[1] is not None
    (a0, b0, a1, b1), (c0, d0, c1, d1) = rois
    assert (c0, d0, d1) == (a0, b0, b1) and c1 > a1
    np.testing.assert_array_equal(mask, whole(img, bg, fine=tracker.fine))


def test_silhouette_tracker_looks_ahead_of_a_moving_region(monkeypatch):
    """A region moving 30 px a frame: from the third frame the box is examined once, it
    reaches ahead of the motion, and the masks are the whole image's."""
    import mocap.views.silhouette as sil

    calls = []
    whole = sil.silhouette
    monkeypatch.setattr(sil, "silhouette", lambda *a, **k: calls.append(1) or whole(*a, **k))
    plate = np.full((240, 320, 3), (90, 140, 170), np.uint8)
    bg = Background.from_plate(plate)
    tracker = SilhouetteTracker(bg)
    for k in range(6):
        img = plate.copy()
        x = 20 + 30 * k
        cv2.rectangle(img, (x, 60), (x + 50, 200), (40, 60, 200), -1)
        calls.clear()
        mask = tracker(img)
        assert np.array_equal(mask, whole(img, bg, fine=tracker.fine))
        if k >= 2:
            assert len(calls) == 1, k  # no second look
            assert tracker.roi[2] >= x + 51 + 30  # next frame's right edge inside
            assert tracker.roi[0] > x - 30  # and not grown behind as much


def test_silhouette_at_half_resolution_matches_within_a_pixel():
    from mocap.views import SilhouetteParams

    rng = np.random.default_rng(4)
    plate = np.full((240, 320, 3), (90, 140, 170), np.uint8)
    img = plate.astype(np.float64)
    cv2.ellipse(img, (160, 120), (40, 90), 15, 0, 360, (40, 60, 200), -1)
    img = np.clip(img + rng.normal(0, 2.0, img.shape), 0, 255).astype(np.uint8)
    bg = Background.from_plate(plate)
    full = silhouette(img, bg) > 0
    half = silhouette(img, bg, SilhouetteParams(step=2)) > 0
    differ = full ^ half
    # the two agree but along the boundary: every differing pixel within 2 px of it
    inside = cv2.distanceTransform(full.view(np.uint8), cv2.DIST_L2, 3)
    outside = cv2.distanceTransform((~full).view(np.uint8), cv2.DIST_L2, 3)
    assert differ.sum() < 0.03 * full.sum()
    assert np.maximum(inside, outside)[differ].max() < 2.0


def test_largest_component_equals_connected_component_labelling():
    """The contour-drawn region is pixel for pixel the largest labelled component,
    holes and islands in holes included, on random blob images."""
    from mocap.views.silhouette import largest_component

    rng = np.random.default_rng(7)
    for _ in range(40):
        m = np.zeros((120, 160), np.uint8)
        for _ in range(rng.integers(1, 6)):
            c = tuple(int(v) for v in rng.integers(10, 150, 2))
            ax = tuple(int(v) for v in rng.integers(3, 40, 2))
            cv2.ellipse(m, c, ax, float(rng.uniform(0, 180)), 0, 360,
                        int(rng.choice([0, 255], p=[0.3, 0.7])), -1)
        n, labels, stats, _ = cv2.connectedComponentsWithStats(m, connectivity=8)
        got = largest_component(m)
        if n <= 1:
            assert not got.any()
            continue
        k = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
        areas = np.sort(stats[1:, cv2.CC_STAT_AREA])
        if len(areas) > 1 and areas[-1] - areas[-2] < 0.1 * areas[-1]:
            continue  # two regions nearly as large: either may be called the largest
        np.testing.assert_array_equal(got > 0, labels == k)


def test_regions_near_the_largest_are_joined_to_it_and_only_the_gap_is_filled():
    from mocap.views.silhouette import largest_component

    m = np.zeros((200, 200), np.uint8)
    cv2.rectangle(m, (40, 100), (140, 180), 255, -1)  # the legs' region, the largest
    cv2.rectangle(m, (80, 130), (100, 180), 0, -1)  # with a concavity between them
    cv2.rectangle(m, (50, 40), (130, 93), 255, -1)  # 6 px above: the trunk, cut off
    cv2.rectangle(m, (170, 100), (190, 180), 255, -1)  # 29 px to the side: not the person
    cv2.rectangle(m, (60, 184), (62, 186), 255, -1)  # a speck 3 px below: noise
    area = 0.002  # of the image: 80 pixels
    alone = largest_component(m, area) > 0
    assert alone[150, 50] and not alone[60, 60]
    got = largest_component(m, area, join_px=9) > 0
    assert got[60, 60] and got[150, 50]  # trunk and legs
    assert got[96, 90] and got[96, 60]  # the gap between them filled, one region
    assert cv2.connectedComponents(got.view(np.uint8), connectivity=8)[0] == 2
    assert not got[150, 90]  # the legs' concavity stays open
    assert not got[140, 180] and not got[185, 61]  # too far; too small
    assert not got[96, 35] and not got[96, 145]  # nothing beyond both regions' reach
    rows = np.nonzero((got & ~(m > 0)).any(axis=1))[0]
    assert rows.min() > 93 - 9 and rows.max() < 100  # only the band between them added


def test_a_region_stacked_above_across_a_wide_band_joins_and_the_band_is_filled_by_columns():
    """The shirt of the wall's colour cuts the person across a band wider than
    ``join_px``: the head and shoulders above it join the legs, the band between them
    filled column by column where both are (no lens beyond either); a region beside
    the person, or one too small, or one across too wide a band, stays out."""
    from mocap.views.regions import largest_component

    m = np.zeros((300, 240), np.uint8)
    cv2.rectangle(m, (90, 150), (150, 290), 255, -1)  # the legs: the largest, 61 x 141
    cv2.rectangle(m, (80, 40), (160, 110), 255, -1)  # head and shoulders, 39 px above
    cv2.rectangle(m, (200, 60), (230, 200), 255, -1)  # beside them: a door's edge
    cv2.rectangle(m, (110, 20), (114, 24), 255, -1)  # a speck above the head
    area = 0.002
    plain = largest_component(m, area, join_px=9) > 0
    assert plain[200, 120] and not plain[60, 120]  # the legs alone, as before
    got = largest_component(m, area, join_px=9, stack_gap=0.2, stack_min=0.3) > 0
    assert got[60, 120] and got[200, 120]
    assert got[130, 91] and got[130, 149]  # the band, over the columns both hold
    assert not got[130, 85] and not got[130, 155]  # not beyond the legs' columns
    assert not got[100, 215] and not got[22, 112]  # beside; too small
    assert cv2.connectedComponents(got.view(np.uint8), connectivity=8)[0] == 2
    # 39 px of a 271 px tall person is 14 %: a limit of 10 % keeps them apart
    apart = largest_component(m, area, join_px=9, stack_gap=0.1, stack_min=0.3) > 0
    assert not apart[60, 120]
    # a narrower region (a head alone over a shirt lost whole) stays out by default
    head = m.copy()
    head[40:111] = 0
    cv2.rectangle(head, (105, 60), (135, 110), 255, -1)  # 31 px wide over 61
    assert not (largest_component(head, area, stack_gap=0.2, stack_min=0.02) > 0)[80, 120]
    assert (largest_component(head, area, stack_gap=0.2, stack_min=0.02,
                              stack_width=0.4) > 0)[80, 120]
    # a region below joins as well (the shoes under lost shins)
    m2 = m.copy()
    cv2.rectangle(m2, (95, 30), (145, 100), 255, -1)
    m2[150:, :] = 0
    cv2.rectangle(m2, (100, 140), (140, 160), 255, -1)  # 39 px below the trunk
    below = largest_component(m2, area, stack_gap=0.3, stack_min=0.1, stack_width=0.4) > 0
    assert below[150, 120] and below[120, 120] and not below[120, 97]


def test_a_band_of_the_backgrounds_colour_across_the_person_does_not_cut_them_in_two():
    """A shaded hem of the wall's own colour cuts the silhouette at the waist: the
    largest region alone would be the legs; the trunk above the band is kept."""
    from mocap.views import SilhouetteParams

    rng = np.random.default_rng(5)
    plate = np.full((240, 320, 3), (70, 150, 190), np.uint8)
    img = plate.astype(np.float64)
    cv2.rectangle(img, (130, 40), (190, 110), (40, 60, 200), -1)  # the shirt
    cv2.rectangle(img, (135, 119), (185, 220), (120, 40, 30), -1)  # the trousers
    img[111:119, 130:191] = plate[0, 0] * 0.8  # the hem: the wall's colour, in shade
    img = np.clip(img + rng.normal(0, 2.0, img.shape), 0, 255).astype(np.uint8)
    bg = Background.from_plate(plate)
    got = silhouette(img, bg) > 0
    assert got[75, 160] and got[170, 160]
    assert cv2.connectedComponents(got.view(np.uint8), connectivity=8)[0] == 2
    legs_only = silhouette(img, bg, SilhouetteParams(join_px=0, stack_gap=0.0)) > 0
    assert legs_only[170, 160] and not legs_only[75, 160]
