"""Visual-hull slices and the trunk found in them, on solids drawn into the studio rig."""

import math

import cv2
import numpy as np
import pytest

from mocap.fusion import hull
from mocap.model import Rig


@pytest.fixture
def rig(studio_rig_path):
    return Rig.load(studio_rig_path)


def ellipsoid_points(centre, axes, radii, n=40):
    """Surface points of an ellipsoid with unit ``axes`` (3, 3) rows and ``radii``."""
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, n), np.linspace(0, np.pi, n // 2))
    local = np.stack([np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v)], -1)
    local = local.reshape(-1, 3) * radii
    return np.asarray(centre) + local @ np.asarray(axes)


def silhouettes(rig, solids):
    """Each camera's exact silhouette of convex solids (lists of surface points)."""
    masks = []
    for cam in rig:
        m = np.zeros((cam.size[1], cam.size[0]), np.uint8)
        for pts in solids:
            px = rig.project(pts, [cam.name])[0]
            hull_px = cv2.convexHull(np.round(px).astype(np.int32))
            cv2.fillConvexPoly(m, hull_px, 255)
        masks.append(m)
    return masks


def tilted_frame(tilt_deg, yaw_deg):
    """Rows: across (shoulder line), depth, up, for a trunk leaning forward by tilt."""
    t, y = np.radians(tilt_deg), np.radians(yaw_deg)
    across = np.array([np.cos(y), np.sin(y), 0.0])
    fwd = np.array([-np.sin(y), np.cos(y), 0.0])
    up = np.cos(t) * np.array([0, 0, 1.0]) + np.sin(t) * fwd
    depth = np.cross(up, across)
    return np.stack([across, depth, up])


def test_slice_maps_match_the_exact_projection(rig):
    grid = hull.SliceGrid((0.3, -0.2), 41, 0.03, (0.7, 1.1, 1.6))
    maps = hull.slice_maps(rig, rig.names, grid)
    ax = grid.axis()
    x, y = np.meshgrid(ax + 0.3, ax - 0.2)
    for k, z in enumerate(grid.zs):
        pts = np.stack([x.ravel(), y.ravel(), np.full(x.size, z)], 1)
        exact = rig.project(pts, rig.names)
        rows = slice(k * grid.n, (k + 1) * grid.n)
        approx = np.stack([maps[:, 0, rows].reshape(len(rig), -1),
                           maps[:, 1, rows].reshape(len(rig), -1)], -1)
        assert np.abs(exact - approx).max() < 1.0


def test_hull_slice_of_a_box_is_the_box(rig):
    c = np.array([0.2, 0.1, 1.0])
    corners = c + np.array([[sx, sy, sz] for sx in (-0.15, 0.15) for sy in (-0.1, 0.1)
                            for sz in (-0.3, 0.3)])
    masks = silhouettes(rig, [corners])
    grid = hull.SliceGrid((0.2, 0.1), 41, 0.02, (1.0, 1.5))
    slab = hull.hull_slices(rig, rig.names, masks, grid)
    xs = np.nonzero(slab[0].any(axis=0))[0]
    ys = np.nonzero(slab[0].any(axis=1))[0]
    # the box spans 30 x 20 cm: 15 x 10 cells, a cell of slack for the pixel edges
    assert 14 <= len(xs) <= 17 and 9 <= len(ys) <= 12
    assert not slab[1].any()  # 20 cm above the box: nothing


@pytest.mark.parametrize("tilt, yaw", [(0, 0), (35, 60), (50, -120)])
def test_find_trunk_recovers_a_leaning_trunk(rig, tilt, yaw):
    frame = tilted_frame(tilt, yaw)
    centre = np.array([0.1, -0.2, 1.15])
    trunk = ellipsoid_points(centre, frame, [0.18, 0.11, 0.27])
    head_centre = centre + frame[2] * 0.45
    head = ellipsoid_points(head_centre, np.eye(3), [0.09, 0.09, 0.11])
    masks = silhouettes(rig, [trunk, head])
    start = centre + np.array([0.08, -0.05, -0.1])  # a frame's motion away
    got = hull.find_trunk(rig, rig.names, masks, start, radius=0.35)
    assert got is not None
    assert np.linalg.norm(got.centre - centre) < 0.02
    assert np.degrees(np.arccos(got.up @ frame[2])) < 4
    assert np.degrees(np.arccos(abs(got.across @ frame[0]))) < 8
    assert got.flatness > 1.3
    assert got.top is not None
    assert np.linalg.norm(got.top - (head_centre + 0.11 * frame[2])) < 0.04


def test_find_trunk_from_slices_sampled_elsewhere(rig):
    """The views' share of the hull sampled in another process (``known``) and the rest
    here: the same trunk as sampling all here."""
    frame = tilted_frame(20, 30)
    centre = np.array([0.1, -0.2, 1.15])
    masks = silhouettes(rig, [ellipsoid_points(centre, frame, [0.18, 0.11, 0.27])])
    start, radius = centre + 0.05, 0.35
    some = rig.names[0::2]
    part = hull.hull_misses(rig, some, [masks[rig.names.index(n)] for n in some],
                            hull.trunk_grid(start, radius))
    whole = hull.find_trunk(rig, rig.names, masks, start, radius)
    split = hull.find_trunk(rig, rig.names, masks, start, radius, known=(some, part))
    assert whole is not None and split is not None
    for a, b in zip(whole.__dict__.values(), split.__dict__.values(), strict=True):
        np.testing.assert_array_equal(a, b)
    # all views sampled elsewhere: nothing left to sample, the same trunk again
    full = hull.hull_misses(rig, rig.names, masks, hull.trunk_grid(start, radius))
    alone = hull.find_trunk(rig, rig.names, masks, start, radius, known=(rig.names, full))
    np.testing.assert_array_equal(alone.centre, whole.centre)
    # a wrong share (every point ruled out by those views) changes it: it is really used
    wrong = hull.find_trunk(rig, rig.names, masks, start, radius,
                            known=(some, np.full_like(part, len(some))))
    assert wrong is None


def test_a_view_that_lost_the_person_is_outvoted(rig):
    """One silhouette empty (the person lost in that view): the strict hull has no
    trunk; letting a share of the views miss a point finds it where it is."""
    frame = tilted_frame(10, 0)
    centre = np.array([0.05, 0.1, 1.1])
    masks = silhouettes(rig, [ellipsoid_points(centre, frame, [0.18, 0.11, 0.27])])
    start, radius = centre + 0.05, 0.35
    whole = hull.find_trunk(rig, rig.names, masks, start, radius)
    masks[1] = np.zeros_like(masks[1])
    assert hull.find_trunk(rig, rig.names, masks, start, radius) is None
    assert hull.misses_allowed(len(rig.names), 0.15) == (1 if len(rig.names) >= 7 else 0)
    share = 1.0 / len(rig.names)
    voted = hull.find_trunk(rig, rig.names, masks, start, radius, miss_share=share)
    assert voted is not None
    assert np.linalg.norm(voted.centre - whole.centre) < 0.03


def test_a_looser_share_is_tried_where_the_stricter_hull_holds_no_trunk(rig):
    """Two of six silhouettes lost the trunk: the hull of all but one view holds none;
    the shares tried in turn find it, and where the first one does, the second is
    not asked (the same trunk as with the first alone)."""
    frame = tilted_frame(0, 0)
    centre = np.array([0.0, 0.05, 1.15])
    masks = silhouettes(rig, [ellipsoid_points(centre, frame, [0.18, 0.11, 0.27])])
    start, radius = centre + 0.04, 0.35
    whole = hull.find_trunk(rig, rig.names, masks, start, radius)
    one = 1.0 / len(rig.names)
    first = hull.find_trunk(rig, rig.names, masks, start, radius, miss_share=one)
    assert hull.find_trunk(rig, rig.names, masks, start, radius,
                           miss_share=(one, 2 * one)).centre.tolist() == first.centre.tolist()
    masks[1] = np.zeros_like(masks[1])
    masks[3] = np.zeros_like(masks[3])
    assert hull.find_trunk(rig, rig.names, masks, start, radius, miss_share=one) is None
    got = hull.find_trunk(rig, rig.names, masks, start, radius, miss_share=(one, 2 * one))
    assert got is not None and np.linalg.norm(got.centre - whole.centre) < 0.03


def test_find_trunk_without_a_person(rig):
    masks = [np.zeros((c.size[1], c.size[0]), np.uint8) for c in rig]
    assert hull.find_trunk(rig, rig.names, masks, np.array([0, 0, 1.0]), 0.35) is None
    assert hull.hull_slices(rig, [], [], hull.SliceGrid((0, 0), 5, 0.1, (1.0,))).shape == (1, 5, 5)


@pytest.mark.parametrize("yaw", [0, 35, 100])
def test_floor_blob_is_the_shoe(rig, yaw):
    """A 26 x 10 x 8 cm box on the floor: the region's axis along it, its ends at the
    box's ends (the top camera bounds it from above)."""
    y = np.radians(yaw)
    ax = np.array([np.cos(y), np.sin(y), 0.0])
    side = np.array([-np.sin(y), np.cos(y), 0.0])
    c = np.array([0.3, -0.1, 0.0])
    corners = np.array([c + a * ax + b * side + [0, 0, z] for a in (-0.13, 0.13)
                        for b in (-0.05, 0.05) for z in (0.0, 0.08)])
    blob = hull.floor_blob(rig, rig.names, silhouettes(rig, [corners]), c[:2])
    assert blob is not None
    assert np.degrees(np.arccos(abs(blob.axis @ ax[:2]))) < 8
    toe = (c + 0.13 * ax)[:2]
    assert min(np.linalg.norm(blob.ends - toe, axis=1)) < 0.03
    assert 0.22 < blob.length < 0.32


def _shoe_and_shank(yaw, length=0.26, width=0.10, heel_at=-0.09, centre=(0.1, 0.0)):
    """A shoe box ``length`` x ``width`` x 8 cm on the floor at ``centre`` (x, y),
    pointing along ``yaw`` degrees, and a shank column rising from ``heel_at`` m along
    it: ([shoe, shank] corner points, the shoe's unit direction (3,), the heel (3,))."""
    y = np.radians(yaw)
    ax = np.array([np.cos(y), np.sin(y), 0.0])
    side = np.array([-np.sin(y), np.cos(y), 0.0])
    c = np.array([*centre, 0.0])
    shoe = np.array([c + a * ax + b * side + [0, 0, z] for a in (-length / 2, length / 2)
                     for b in (-width / 2, width / 2) for z in (0.0, 0.08)])
    heel = c + heel_at * ax
    shank = np.array([heel + a * ax + b * side + [0, 0, z] for a in (-0.04, 0.04)
                      for b in (-0.04, 0.04) for z in (0.08, 0.45)])
    return [shoe, shank], ax, heel


@pytest.mark.parametrize("yaw", [0, 100, 230])
def test_floor_blob_ankle_tells_the_heel_from_the_toe(rig, yaw):
    """A shoe box with a shank column rising from its back end: the ankle section
    lies over the heel end, and the toe is the other end, whatever the facing."""
    from mocap.fusion.legs import heel_end

    c = np.array([-0.2, 0.25, 0.0])
    (shoe, shank), ax, heel = _shoe_and_shank(yaw, centre=c[:2])
    blob = hull.floor_blob(rig, rig.names, silhouettes(rig, [shoe, shank]), c[:2])
    assert blob is not None and blob.ankle is not None
    assert np.linalg.norm(blob.ankle - heel[:2]) < 0.04
    k = heel_end(blob)
    assert k is not None
    assert np.linalg.norm(blob.ends[1 - k] - (c + 0.13 * ax)[:2]) < 0.03
    # a shoe alone (no leg over it): no ankle, no say
    alone = hull.floor_blob(rig, rig.names, silhouettes(rig, [shoe]), c[:2])
    assert alone.ankle is None and heel_end(alone) is None


def test_first_hull_point_is_the_top_of_what_the_top_camera_sees(rig):
    """Two boxes stacked apart on one vertical (a raised hand over a low one): down
    the top camera's ray through them, the first point the side views all hold is
    the upper box's top."""
    from mocap.fusion import limbs
    from mocap.fusion.hands import first_hull_point

    def box(c, h):
        return np.array([c + [a, b, z] for a in (-h, h) for b in (-h, h) for z in (-h, h)])

    high, low = np.array([-0.4, 0.3, 1.3]), np.array([-0.4, 0.3, 0.8])
    masks = silhouettes(rig, [box(high, 0.05), box(low, 0.05)])
    side = [c.name for c in rig.by_role("side")]
    sils = limbs.SilhouetteSet(rig, side, [masks[rig.names.index(n)] for n in side], step=1)
    top = rig.by_role("top")[0]
    px = top.project(high[None])[0]
    got = first_hull_point(top, px, sils.inside, 2.2, 0.1, step=0.01)
    assert got is not None and abs(got[2] - 1.35) < 0.03
    assert np.linalg.norm(got[:2] - high[:2]) < 0.05
    # a ray beside both boxes enters nothing
    assert first_hull_point(top, top.project(np.array([[0.4, -0.5, 1.0]]))[0], sils.inside,
                            2.2, 0.1) is None


def test_the_trunk_slides_to_where_the_head_puts_it():
    """A hull centroid 0.1 m too high (a heavy chest, legs lost): with trunk_from_head
    the torso goes where the body's lengths put it below the head top, at most that far."""
    from mocap.fusion.trunk import hull_trunk
    from mocap.model import Body

    body = Body.default()
    torso = np.array([0.0, 0.0, body.torso_height])
    head = np.array([0.0, 0.0, body.height])
    up, across = np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0])
    fit = hull.Trunk(torso + [0.0, 0.0, 0.1], up, across, 1.5, 500)
    hip, sh, _ = hull_trunk(fit, body, head)  # off: the centroid's height
    assert abs(0.5 * (hip + sh)[2] - torso[2] - 0.1) < 1e-9
    hip, sh, _ = hull_trunk(fit, body, head, from_head=0.2)
    np.testing.assert_allclose(0.5 * (hip + sh), torso, atol=1e-9)
    hip, sh, _ = hull_trunk(fit, body, head, from_head=0.04)  # at most 4 cm
    assert abs(0.5 * (hip + sh)[2] - torso[2] - 0.06) < 1e-9
    hip, sh, _ = hull_trunk(fit, body, np.full(3, np.nan), from_head=0.2)  # no head
    assert abs(0.5 * (hip + sh)[2] - torso[2] - 0.1) < 1e-9


def test_a_head_off_the_axis_is_still_a_neck_from_the_shoulders():
    """A bent neck puts the head top 0.1 m before the trunk's axis, as far from the
    mid-shoulder point as ever: the torso stays where the hull put it (the plain sum of
    the lengths along the axis would slide it 20 mm down), and slides from there as
    before when the hull's centroid is high."""
    from mocap.fusion.trunk import hull_trunk
    from mocap.model import Body

    body = Body.default()
    torso = np.array([0.0, 0.0, body.torso_height])
    neck = body.head_top_above_shoulders
    head = torso + [0.1, 0.0, body.shoulder_height + np.sqrt(neck**2 - 0.1**2)]
    up, across = np.array([0.0, 0.0, 1.0]), np.array([0.0, 1.0, 0.0])
    fit = hull.Trunk(torso, up, across, 1.5, 500)
    hip, _, _ = hull_trunk(fit, body, head, from_head=0.2)
    np.testing.assert_allclose(hip, torso - [0.0, 0.0, body.shoulder_height], atol=1e-9)
    high = hull.Trunk(torso + [0.0, 0.0, 0.05], up, across, 1.5, 500)
    hip, _, _ = hull_trunk(high, body, head, from_head=0.2)
    # (the head is nearer the raised centre's axis point: off the same, along it 5 cm less)
    np.testing.assert_allclose(hip, torso - [0.0, 0.0, body.shoulder_height], atol=1e-9)


@pytest.mark.parametrize("yaw", [20, 200])
def test_toe_facing_points_from_the_ankle_to_the_toes(rig, yaw):
    from mocap.fusion import legs

    solids, ax, _ = _shoe_and_shank(yaw, 0.26, 0.10)
    toes = legs.toe_facing(rig, rig.names, silhouettes(rig, solids), np.zeros(3))
    assert toes is not None and np.degrees(np.arccos(toes @ ax)) < 20


@pytest.mark.parametrize("yaw", [20, 200])
def test_toe_facing_takes_a_wide_shoe_and_not_a_short_one(rig, yaw):
    """A shoe region as wide as a rig that sees it from its sides only carves it
    (24 x 18 cm: its spreads' variances 1.8 apart) still tells the toes from the
    heel; a 14 cm piece with the leg over its front (a heel whose toes the
    silhouettes lost, the toes pointing along the yaw) is no shoe and says nothing,
    where it would have said the feet point backwards."""
    from mocap.fusion import legs

    solids, ax, _ = _shoe_and_shank(yaw, 0.24, 0.18)
    masks = silhouettes(rig, solids)
    toes = legs.toe_facing(rig, rig.names, masks, np.zeros(3))
    assert toes is not None and np.degrees(np.arccos(toes @ ax)) < 20
    assert legs.toe_facing(rig, rig.names, masks, np.zeros(3), min_elongation=2.0) is None
    heel_only, _, _ = _shoe_and_shank(yaw, 0.14, 0.08, heel_at=0.04)
    masks = silhouettes(rig, heel_only)
    assert legs.toe_facing(rig, rig.names, masks, np.zeros(3)) is None
    backwards = legs.toe_facing(rig, rig.names, masks, np.zeros(3), min_shoe=0.0)
    assert backwards is not None and backwards @ ax < -0.5


def test_the_feet_turn_a_track_back_from_the_strict_hull_only(rig):
    """Once the track is under way, a shoe that only a looser hull holds (one
    silhouette lost it) never turns the facing round; the same shoe in every
    silhouette does, after ``facing_flip_frames`` frames running."""
    from mocap.engine import EngineParams
    from mocap.engine.facing import TURNED, FeetFacing
    from mocap.fusion import legs

    solids, ax, _ = _shoe_and_shank(200, 0.26, 0.10)
    whole = silhouettes(rig, solids)
    lost = [m.copy() for m in whole]
    shoe_only = silhouettes(rig, solids[:1])[1]
    lost[1][(shoe_only > 0) & (silhouettes(rig, solids[1:])[1] == 0)] = 0
    hips = np.array([0.1, 0.0, 0.9])
    assert legs.toe_facing(rig, rig.names, lost, hips) is not None
    assert legs.toe_facing(rig, rig.names, lost, hips, miss_share=0.0) is None
    against = -ax
    for masks, turns in ((lost, False), (whole, True)):
        params = EngineParams()
        feet = FeetFacing(params)
        feet.assumed = False
        what = [feet.step(rig, rig.names, masks, hips, against, k)[1]
                for k in range(1, 2 + params.facing_flip_frames)]
        assert (TURNED in what) == turns, what


def test_views_that_lost_the_person_from_a_height_up_are_counted(rig):
    """:func:`mocap.fusion.trunk.lost_below`: a view whose silhouette's top row lies
    below where a point 0.25 m under the head top projects lost the head; the same
    count from the record's box or, for a record sent without one, its mask."""
    from mocap.fusion.trunk import lost_below
    from mocap.views.analyzer import ViewRecord

    head = np.array([0.0, 0.0, 1.7])
    sides = [c.name for c in rig.by_role("side")]
    records, bare = {}, {}
    for i, name in enumerate(sides):
        cam = rig[name]
        w, h = cam.size
        # the first two views keep nothing above 1.0 m, the others reach 1.6 m
        z = 1.0 if i < 2 else 1.6
        top = int(cam.project(np.array([[0.0, 0.0, z]]))[0, 1])
        mask = np.zeros((h, w), np.uint8)
        mask[top:h] = 255
        records[name] = ViewRecord(camera=name, role="side", found=True, mask=mask,
                                   box=(0, top, w, h))
        bare[name] = ViewRecord(camera=name, role="side", found=True, mask=mask)
    assert lost_below(rig, records, sides, head, 0.25) == 2
    assert lost_below(rig, bare, sides, head, 0.25) == 2
    assert lost_below(rig, records, sides, head, 0.8) == 0  # 0.9 m: inside them all


def test_a_trunk_without_a_long_axis_keeps_the_last_frames(rig):
    """A trunk with the arms held out is as wide as it is tall in the hull: its longest
    axis is level. Given the last frame's axis and a floor on the elongation, the trunk
    keeps that axis (and its widest direction square to it); an elongated trunk's own
    axis is kept."""
    centre = np.array([0.1, -0.2, 1.15])
    wide = ellipsoid_points(centre, np.eye(3), [0.32, 0.12, 0.27])
    masks = silhouettes(rig, [wide])
    alone = hull.find_trunk(rig, rig.names, masks, centre, radius=0.35)
    assert alone is not None and not alone.carried
    assert abs(alone.up[2]) < 0.5  # the longest axis lies level
    assert alone.elongation < 1.3
    upright = np.array([0.0, 0.0, 1.0])
    got = hull.find_trunk(rig, rig.names, masks, centre, radius=0.35,
                          prior_up=upright, min_elongation=1.3)
    assert got.carried and np.array_equal(got.up, upright)
    assert abs(got.across[0]) > 0.95  # across: the arms' line, square to the axis
    np.testing.assert_allclose(got.centre, alone.centre)
    # a head at the end of the longest axis: that axis, however short
    head = ellipsoid_points(centre + alone.up * 0.45, np.eye(3), [0.09, 0.09, 0.11])
    headed = silhouettes(rig, [wide, head])
    own = hull.find_trunk(rig, rig.names, headed, centre, radius=0.35,
                          prior_up=upright, min_elongation=1.3)
    assert own.elongation < 1.3 and own.top is not None and not own.carried
    assert np.degrees(np.arccos(abs(own.up @ alone.up))) < 10
    # an elongated trunk leaning 35 degrees: its own axis, whatever the last frame's
    frame = tilted_frame(35, 60)
    lean = silhouettes(rig, [ellipsoid_points(centre, frame, [0.18, 0.11, 0.27])])
    leaning = hull.find_trunk(rig, rig.names, lean, centre, radius=0.35,
                              prior_up=upright, min_elongation=1.3)
    assert leaning.elongation > 1.3 and not leaning.carried
    assert np.degrees(np.arccos(leaning.up @ frame[2])) < 4


def _hull_of_ellipse(yaw_deg: float, cams_deg, a: float = 0.2, b: float = 0.11,
                     cell: float = 0.01):
    """The visual hull (orthographic) of an elliptical trunk whose long axis points
    ``yaw_deg``, seen by cameras 3 m away at ``cams_deg``: the grid points inside every
    camera's strip, on five slices; and the cameras' centres."""
    t = math.radians(yaw_deg)
    u = np.array([math.cos(t), math.sin(t)])
    v = np.array([-u[1], u[0]])
    xs = np.arange(-0.6, 0.6, cell)
    gx, gy = np.meshgrid(xs, xs)
    p = np.column_stack([gx.ravel(), gy.ravel()])
    keep = np.ones(len(p), bool)
    centres = []
    for c in cams_deg:
        d = np.array([math.cos(math.radians(c)), math.sin(math.radians(c))])
        centres.append(np.array([3 * d[0], 3 * d[1], 1.2]))
        n = np.array([-d[1], d[0]])
        keep &= np.abs(p @ n) <= math.hypot(a * (n @ u), b * (n @ v))
    p = p[keep]
    pts = np.concatenate([np.column_stack([p, np.full(len(p), z)])
                          for z in (1.0, 1.05, 1.1, 1.15, 1.2)])
    return pts, centres


def test_the_side_views_widths_give_the_shoulder_line_the_hull_turns():
    """Five cameras over 120 degrees in front of a trunk turned 20 degrees: its hull
    is a kite that the views leave uncut behind, whose covariance turns its long axis;
    the ellipse fitted to the widths each view sees is the trunk's."""
    pts, cams = _hull_of_ellipse(20.0, [-150, -120, -90, -60, -30])
    centred = (pts - pts.mean(axis=0))[:, :2]
    _, vecs = np.linalg.eigh(np.cov(centred.T))
    cov_off = (math.degrees(math.atan2(vecs[1, 1], vecs[0, 1])) - 20.0 + 90.0) % 180.0 - 90.0
    axis = hull.widths_axis(pts, np.array([0.0, 0.0, 1.0]), 0.5, cams, 0.01)
    off = (math.degrees(math.atan2(axis[1], axis[0])) - 20.0 + 90.0) % 180.0 - 90.0
    assert abs(cov_off) > 4.0, cov_off
    assert abs(off) < 2.0, off
    assert axis[2] == 0.0
    assert hull.widths_axis(pts, np.array([0.0, 0.0, 1.0]), 0.5, cams[:2], 0.01) is None


def _swung_arm(shoulder, swing_deg, length=0.3):
    """An upper arm hanging from ``shoulder`` (3,), swung ``swing_deg`` forward (+Y)."""
    s = math.radians(swing_deg)
    d = np.array([0.0, math.sin(s), -math.cos(s)])
    a = np.cross(d, [1.0, 0.0, 0.0])
    a /= np.linalg.norm(a)
    return ellipsoid_points(np.asarray(shoulder) + 0.5 * length * d,
                            np.stack([a, np.cross(d, a), d]), [0.05, 0.05, 0.5 * length + 0.04])


def test_the_chests_widths_turn_less_with_arms_swung_as_in_a_walk(rig):
    """A walk swings one arm forward and the other back: the upper trunk's slices hold
    the upper arms, and its widths' line turns towards the arms' diagonal; the chest's
    slices alone (next to the shoulders, where a swung arm has moved least) turn less.
    The chest's line is taken for an upright trunk whose arms hang below the chest
    only (``chest_clear``: a leaning trunk's horizontal slices are stretched along its
    lean; a raised arm lies in the chest's slices)."""
    from dataclasses import replace

    from mocap.fusion import trunk
    centre = np.array([0.0, 0.0, 1.15])
    torso = ellipsoid_points(centre, np.eye(3), [0.18, 0.11, 0.30])
    arms = [_swung_arm((-0.21, 0.0, 1.42), 30), _swung_arm((0.21, 0.0, 1.42), -30)]
    fit = hull.find_trunk(rig, rig.names, silhouettes(rig, [torso] + arms), centre,
                          radius=0.39, chest=(0.1, 0.35))

    def off(v):  # degrees off the shoulder line (X), sign-free
        return abs((math.degrees(math.atan2(v[1], v[0])) + 90.0) % 180.0 - 90.0)

    assert off(fit.widths_across) > 15.0, off(fit.widths_across)
    assert off(fit.chest_across) < off(fit.widths_across) - 5.0
    line, _ = trunk.hull_line(fit, 1.0, True, chest=True)
    np.testing.assert_allclose(abs(line @ fit.chest_across), 0.0, atol=1e-9)
    line, _ = trunk.hull_line(fit, 1.0, True)
    mean = trunk.mean_axis(fit.across, fit.widths_across)
    np.testing.assert_allclose(abs(line @ mean), 0.0, atol=1e-9)
    # the chest is clear where the trunk stands upright and the arms hang below it
    hanging = np.array([[-0.21, 0.15, 1.16], [0.21, -0.15, 1.16],
                        [-0.22, 0.35, 0.9], [0.22, -0.3, 0.9]])  # elbows, hands
    assert trunk.chest_clear(fit, hanging, 0.1, 0.97)
    guard = hanging.copy()
    guard[2] = [-0.1, 0.25, 1.4]  # a fist at the chin
    assert not trunk.chest_clear(fit, guard, 0.1, 0.97)
    assert not trunk.chest_clear(fit, hanging[[0, 1, 3, 3]] * [1, 1, np.nan], 0.1, 0.97)
    leaning = replace(fit, up=np.array([0.0, np.sin(0.5), np.cos(0.5)]))
    assert not trunk.chest_clear(leaning, hanging, 0.1, 0.97)
    # without the chest's band: no chest line, and the line is the mean as before
    plain = hull.find_trunk(rig, rig.names, silhouettes(rig, [torso] + arms), centre,
                            radius=0.39)
    assert plain.chest_across is None


def test_a_raised_hand_is_narrower_than_a_head_and_the_head_is_found_beside_it(rig):
    """A head (an ellipsoid 16 x 20 cm across, 23 cm tall) on a chest, a forearm
    raised beside it to 25 cm above its top: 10 cm under the hand's tip the hull is
    a wrist's width, under the head's top a head's; the head-wide region's top is the
    head's, found from a trunk that expects it 10 cm off."""
    from mocap.fusion import trunk

    eye = np.eye(3)
    head_c, head_r = np.array([0.0, 0.0, 1.585]), np.array([0.08, 0.10, 0.115])
    chest = ellipsoid_points((0.0, 0.0, 1.25), eye, (0.2, 0.12, 0.25))
    head = ellipsoid_points(head_c, eye, head_r)
    arm = ellipsoid_points((0.28, 0.0, 1.65), eye, (0.04, 0.035, 0.3))
    masks = silhouettes(rig, [chest, head, arm])
    names = rig.names
    head_top = head_c + [0.0, 0.0, head_r[2]]
    hand_tip = np.array([0.28, 0.0, 1.95])
    least = 0.25 * 0.23**2
    assert trunk.head_section(rig, names, masks, head_top) > 2 * least
    assert trunk.head_section(rig, names, masks, hand_tip) < least
    assert trunk.head_section(rig, names, masks, hand_tip + [0.0, 0.0, 0.2]) == 0.0
    top = trunk.wide_head(rig, names, masks, head_top + [0.1, 0.0, 0.05], 0.3, least)
    assert top is not None
    assert np.linalg.norm(top - head_top) < 0.03
    # nothing head-wide near where the trunk expects it: no head
    assert trunk.wide_head(rig, names, masks, np.array([1.5, 1.5, 1.0]), 0.1, least) is None
