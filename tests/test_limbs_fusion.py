import numpy as np
import pytest

from mocap.fusion.limbs import circle_radius, ik_joint, limb_circle
from mocap.fusion.selection import left_of, select_views
from mocap.model import Rig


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


def test_refine_point_is_where_the_rays_meet():
    rng = np.random.default_rng(3)
    from mocap.fusion.consensus import refine_point

    target = np.array([0.2, -0.1, 1.1])
    origins = rng.normal(size=(4, 3)) * 3.0
    dirs = target - origins
    dirs /= np.linalg.norm(dirs, axis=1)[:, None]
    np.testing.assert_allclose(refine_point(origins, dirs), target, atol=1e-9)
    assert refine_point(origins[:1], dirs[:1]) is None  # one ray
    assert refine_point(origins[:2], -dirs[:2]) is None  # behind both


def test_extreme_pixel_is_the_front_of_a_shoe():
    """A shoe-like blob: the pixel farthest along 'forward' near the given point."""
    import cv2

    from mocap.fusion.legs import extreme_pixel

    m = np.zeros((100, 160), np.uint8)
    cv2.ellipse(m, (80, 50), (30, 10), 0, 0, 360, 255, -1)
    got = extreme_pixel(m, np.array([95.0, 55.0]), np.array([1.0, 0.0]), radius=20)
    assert got[0] == pytest.approx(110, abs=1) and got[1] == pytest.approx(50, abs=3)
    assert extreme_pixel(m, np.array([10.0, 10.0]), np.array([1.0, 0.0]), 5) is None


def test_extreme_pixel_is_the_middle_of_the_front_edge_not_its_corner():
    """A square-fronted shoe seen along a direction tilted a little off its line: the
    single farthest pixel is the front's lower corner; the front edge's middle is
    returned."""
    from mocap.fusion.legs import extreme_pixel

    m = np.zeros((100, 160), np.uint8)
    m[40:61, 50:111] = 255  # front edge: x = 110, y 40-60
    tilt = np.array([1.0, 0.02]) / np.hypot(1.0, 0.02)
    got = extreme_pixel(m, np.array([100.0, 50.0]), tilt, radius=30)
    assert got[0] == pytest.approx(110, abs=1.5)
    assert got[1] == pytest.approx(50, abs=1)  # the farthest pixel alone: y = 60
    corner = extreme_pixel(m, np.array([100.0, 50.0]), tilt, radius=30, edge=0.0)
    assert tuple(corner) == (110, 60)


def _pair_rig():
    return Rig.load("configs/studio.yaml")


def _observe(rig, points):
    """Each side camera sees every point, unlabelled, in a shuffled order."""
    out = {}
    for cam in rig.by_role("side"):
        px = rig.project(np.asarray(points), [cam.name])[0]
        out[cam.name] = px[::-1].copy()
    return out


def test_pair_follows_priors_then_left_right_once_a_prior_is_stale():
    from mocap.fusion.consensus import consensus_pair

    rig = _pair_rig()
    left_foot, right_foot = np.array([0.1, 0.15, 0.05]), np.array([0.1, -0.15, 0.05])
    pools = _observe(rig, [left_foot, right_foot])
    reach = ((np.array([0.0, 0.0, 0.9]), 1.2), (np.array([0.0, 0.0, 0.9]), 1.2))
    side = np.array([0.0, 1.0, 0.0])  # facing +x: the subject's left is +y
    # priors right: each keeps its own
    a, b = consensus_pair(rig, pools, 8.0, (left_foot, right_foot), reach, side=side,
                          side_bonus=0.2)
    np.testing.assert_allclose(a[0], left_foot, atol=0.01)
    np.testing.assert_allclose(b[0], right_foot, atol=0.01)
    # priors swapped: continuity wins over a weak left/right cue (the feet's) ...
    a, b = consensus_pair(rig, pools, 8.0, (right_foot, left_foot), reach, side=side,
                          side_bonus=0.2)
    np.testing.assert_allclose(a[0], right_foot, atol=0.01)
    # ... but with both priors stale (both were lost) left/right decides
    a, b = consensus_pair(rig, pools, 8.0, (None, None), reach, side=side,
                          side_bonus=0.2, stale=(True, True))
    np.testing.assert_allclose(a[0], left_foot, atol=0.01)
    np.testing.assert_allclose(b[0], right_foot, atol=0.01)
    # one foot seen: a stale prior is no bonus, the foot whose prior is fresh takes it
    one = _observe(rig, [left_foot])
    a, b = consensus_pair(rig, one, 8.0, (left_foot + 0.05, np.array([0.7, 0.6, 0.7])),
                          reach, side=side, side_bonus=0.2, stale=(False, True))
    np.testing.assert_allclose(a[0], left_foot, atol=0.01)
    assert b is None


def test_proposals_made_once_serve_every_landmark_of_the_pool():
    """consensus_point on shared proposals (left and right of one pool) gives what it
    gives making them itself; proposals of another threshold are refused."""
    from mocap.fusion.consensus import consensus_point, propose

    rig = _pair_rig()
    left_foot, right_foot = np.array([0.1, 0.15, 0.05]), np.array([0.1, -0.15, 0.05])
    pools = _observe(rig, [left_foot, right_foot])
    shared = propose(rig, pools, 8.0)
    assert shared is not None and len(shared.points) == shared.count.size
    for prior, reach in [(left_foot, None), (right_foot, (np.array([0.1, -0.2, 0.5]), 0.6))]:
        own = consensus_point(rig, pools, 8.0, prior, reach=reach)
        again = consensus_point(rig, pools, 8.0, prior, reach=reach, proposals=shared)
        np.testing.assert_array_equal(own[0], again[0])
        assert own[1:] == again[1:]
        np.testing.assert_allclose(own[0], prior, atol=0.01)
    with pytest.raises(ValueError, match="threshold"):
        consensus_point(rig, pools, 4.0, left_foot, proposals=shared)
    assert propose(rig, {"h0": pools["h0"]}, 8.0) is None  # one view: nothing to pair
    # less a landmark's candidates: what proposing on the smaller pool gives
    used = consensus_point(rig, pools, 8.0, left_foot)[2]
    rest = shared.without(used)
    smaller = propose(rig, {n: np.delete(p, used[n], axis=0) if n in used else p
                            for n, p in pools.items()}, 8.0)
    np.testing.assert_array_equal(rest.points, smaller.points)
    np.testing.assert_array_equal(rest.count, smaller.count)
    np.testing.assert_array_equal(rest.err, smaller.err)
    np.testing.assert_array_equal(rest.mean_err, smaller.mean_err)
    right = consensus_point(rig, pools, 8.0, right_foot, proposals=rest)
    np.testing.assert_allclose(right[0], right_foot, atol=0.01)
    assert all(pools[n][i] is not None and i != used[n] for n, i in right[2].items())


def test_view_candidates_pool_labels_and_untracked_maxima():
    from mocap.fusion import candidates
    from mocap.views import ViewRecord

    rec = ViewRecord("h0", "side", found=True,
                     maxima=np.array([[10.0, 90.0], [50.0, 95.0], [80.0, 20.0], [12.0, 91.0]]),
                     features={"l_foot": np.array([10.0, 90.0]), "r_hand": np.array([80.0, 20.0])},
                     colour_hands=np.array([[60.0, 40.0]]))
    pools, labels = candidates.labelled({"h0": rec}, ("l_foot", "r_foot"), below={"h0": 60.0})
    # the lost right foot: low maxima not already offered (12, 91 is the left foot)
    np.testing.assert_array_equal(pools["h0"], [[10, 90], [50, 95]])
    np.testing.assert_array_equal(labels["h0"], [0, -1])
    skin = candidates.skin({"h0": rec}, ("l_hand", "r_hand"))
    np.testing.assert_array_equal(skin["h0"], [[80, 20], [60, 40]])
    # untracked: everything but the head and feet labels (a "hand" may be a foot)
    free = candidates.untracked_maxima({"h0": rec})
    np.testing.assert_array_equal(free["h0"], [[50, 95], [80, 20]])


def test_skin_blob_ends_are_the_long_axis_ends_away_from_the_head():
    import cv2

    from mocap.views.colour import SkinParams, hand_candidates

    skin = np.zeros((200, 200), np.uint8)
    # a forearm: a bar from (40, 150) to (120, 100), 10 px thick
    cv2.line(skin, (40, 150), (120, 100), 255, 10)
    cv2.circle(skin, (100, 20), 12, 255, -1)  # the face
    cv2.circle(skin, (180, 180), 2, 255, -1)  # a speck under min_area
    ends = hand_candidates(skin, np.array([100.0, 10.0]), 180.0, SkinParams())
    assert ends.shape == (2, 2)
    # one end near each end of the bar (within the bar's half thickness + 1)
    got = sorted(ends.tolist())
    assert np.hypot(*(np.array(got[0]) - [40, 150])) <= 6
    assert np.hypot(*(np.array(got[1]) - [120, 100])) <= 6
    # without the head, the face is a blob too
    assert len(hand_candidates(skin, None, 180.0, SkinParams())) == 4
    # traced only in the box that holds the skin (its edge on the bar's end): the same
    box = (35, 8, 188, 156)
    np.testing.assert_array_equal(
        hand_candidates(skin, np.array([100.0, 10.0]), 180.0, SkinParams(), box), ends)


def test_skin_far_ends_pair_each_blob_end_with_the_other():
    from mocap.fusion.candidates import skin_far_ends

    ends = {"a": np.array([[0.0, 0.0], [50.0, 0.0], [100.0, 100.0], [100.0, 140.0]]),
            "b": np.zeros((0, 2))}
    far = skin_far_ends(ends, {"a": np.array([98.0, 139.0]), "b": np.array([0.0, 0.0])}, 5.0)
    np.testing.assert_array_equal(far["a"], [[100, 100]])
    assert "b" not in far
    assert skin_far_ends(ends, {"a": np.array([25.0, 0.0])}, 5.0) == {}


def test_believable_needs_views_or_the_prior():
    from mocap.fusion.consensus import believable

    r2 = (np.array([0.0, 0.0, 1.0]), 1.0, {"h0": 0, "h1": 0})
    r3 = (np.array([0.0, 0.0, 1.0]), 1.0, {"h0": 0, "h1": 0, "h2": 0})
    assert believable(r3, None, 3, 0.25)
    assert not believable(r2, None, 3, 0.25)
    assert believable(r2, np.array([0.1, 0.0, 1.0]), 3, 0.25)
    assert not believable(r2, np.array([0.5, 0.0, 1.0]), 3, 0.25)
    assert not believable(r2, np.full(3, np.nan), 3, 0.25)
    assert not believable(None, np.zeros(3), 3, 0.25)


def _arm_ends(rig, pairs):
    """Every camera's skin blob ends for blobs running between 3D point pairs."""
    names = [c.name for c in rig]
    out = {n: [] for n in names}
    for a, b in pairs:
        px = rig.project(np.array([a, b]), names)
        for i, n in enumerate(names):
            out[n] += [px[i, 0], px[i, 1]]
    return {n: np.array(v) for n, v in out.items()}


def test_hand_found_at_its_elbow_moves_to_the_forearm_blob_far_end():
    """A chambered fist: the elbow sticks out backwards (the contour's tip), the
    hand is at the hip; the forearm's skin blob runs from one to the other."""
    from mocap.fusion.consensus import consensus_point
    from mocap.fusion.hands import beyond_elbow

    rig = _pair_rig()
    upper = 0.29
    shoulder, other = np.array([0.0, 0.18, 1.4]), np.array([0.0, -0.18, 1.4])
    elbow = shoulder + upper * np.array([-0.6, 0.0, -0.8])  # back and down
    hand = elbow + 0.4 * np.array([0.8, 0.0, -0.6])  # forward and down, to the hip
    reach = (shoulder, 0.84, 0.12)
    ends = _arm_ends(rig, [(elbow, hand)])
    at_elbow = consensus_point(rig, {n: rig.project(elbow[None], [n])[0] for n in ends}, 8.0)
    got = beyond_elbow(rig, at_elbow, ends, 8.0, shoulder, other, reach, upper, 0.05)
    np.testing.assert_allclose(got[0], hand, atol=0.01)
    # a hand tip found at the hand stays: its blob's far end is the elbow
    at_hand = consensus_point(rig, {n: rig.project(hand[None], [n])[0] for n in ends}, 8.0)
    assert beyond_elbow(rig, at_hand, ends, 8.0, shoulder, other, reach, upper,
                        0.05) is at_hand
    # no skin blob (long sleeves): unchanged
    bare = {n: np.zeros((0, 2)) for n in ends}
    assert beyond_elbow(rig, at_elbow, bare, 8.0, shoulder, other, reach, upper,
                        0.05) is at_elbow
    # the far end sits at the other arm's elbow: that blob is the other forearm
    other_elbow = other + upper * np.array([0.0, 0.0, -1.0])
    point = other_elbow + np.array([0.35, 0.15, 0.1])
    point = shoulder + upper * (point - shoulder) / np.linalg.norm(point - shoulder)
    ends = _arm_ends(rig, [(point, other_elbow)])
    at = consensus_point(rig, {n: rig.project(point[None], [n])[0] for n in ends}, 8.0)
    assert beyond_elbow(rig, at, ends, 8.0, shoulder, other, reach, upper, 0.05) is at


def test_skin_blobs_are_believed_in_views_whose_blobs_end_at_the_confirmed_hands():
    """Blobs of a bare forearm end at its hand; a shirt of the skin's colour makes
    blobs on the chest, which no hand explains: that view's blobs stop counting."""
    from mocap.fusion import candidates
    from mocap.fusion.hands import SkinTrust, beyond_elbow, skin_explained
    from mocap.views import ViewRecord

    rig = _pair_rig()
    names = [c.name for c in rig]
    hands = np.array([[-0.7, 0.0, 1.3], [0.7, 0.0, 1.3]])
    elbows = np.array([[-0.45, 0.0, 1.35], [0.45, 0.0, 1.35]])
    chest = (np.array([0.0, 0.1, 1.3]), np.array([0.1, 0.1, 1.1]))
    forearms = _arm_ends(rig, [(elbows[0], hands[0]), (elbows[1], hands[1])])
    shirt = _arm_ends(rig, [chest])
    recs = {names[0]: ViewRecord(names[0], "side", found=True, colour_hands=forearms[names[0]]),
            names[1]: ViewRecord(names[1], "side", found=True,
                                 colour_hands=np.vstack([forearms[names[1]], shirt[names[1]],
                                                         shirt[names[1]]]))}
    counts = skin_explained(rig, recs, hands, 0.1)
    assert counts == {names[0]: (2, 2), names[1]: (4, 2)}
    trust = SkinTrust(0.6, 0.1)
    assert trust.believed(names) == set()  # no evidence yet: no view's blobs
    for _ in range(3):
        trust.update(counts)
    assert trust.believed(recs) == {names[0]}  # 7/8 against 7/14
    assert SkinTrust(0.5, 0.1).believed(names) == set(names)  # 1/2: until evidence
    pool = candidates.skin(recs, ("l_hand", "r_hand"), trust.believed(recs))
    assert set(pool) == {names[0]}
    # the debug picture draws the blobs of a view not believed grey, not magenta
    from app.render.overlay import draw_view
    img = np.zeros((480, 640, 3), np.uint8)
    for believed, colour in ((True, (255, 0, 255)), (False, (150, 150, 150))):
        pic = draw_view(img, ViewRecord(names[1], "side", colour_hands=recs[names[1]].colour_hands),
                        skin_believed=believed)
        q = np.round(recs[names[1]].colour_hands[0]).astype(int)
        box = pic[q[1] - 6:q[1] + 7, q[0] - 6:q[0] + 7].reshape(-1, 3)
        assert (box == colour).all(axis=1).any()
        assert believed or not (box == (255, 0, 255)).all(axis=1).any()
    # and a hand at its elbow has no blobs to follow: unchanged
    r = (elbows[0], 0.0, {n: 0 for n in names})
    assert beyond_elbow(rig, r, {}, 8.0, np.array([-0.2, 0.0, 1.45]),
                        np.array([0.2, 0.0, 1.45]), (np.array([-0.2, 0.0, 1.45]), 0.84),
                        0.29, 0.05) is r


def test_bone_line_search_breaks_ties_towards_previous_then_the_ik_bend():
    """Silhouettes that cover everything (every candidate scores 1): the previous
    joint decides, and the IK anchor, weighted more, outweighs it."""
    from mocap.fusion.limbs import SilhouetteSet, search_bone_lines

    rig = _pair_rig()
    full = [np.full((c.size[1], c.size[0]), 255, np.uint8) for c in rig]
    sils = SilhouetteSet(rig, rig.names, full)
    root, tip = np.array([0.0, 0.0, 1.4]), np.array([0.35, 0.1, 1.05])
    c = limb_circle(root, tip, 0.29, 0.44)
    prev, anchor = c.points(np.array([2.0]))[0], c.points(np.array([-1.0]))[0]
    tol = np.radians(7.5) * c.radius + 1e-9
    j, score = search_bone_lines(c, root, tip, prev, sils, anchor_weight=0.0)
    assert score == pytest.approx(1.0) and np.linalg.norm(j - prev) <= tol
    j, _ = search_bone_lines(c, root, tip, prev, sils, anchor=anchor)
    assert np.linalg.norm(j - anchor) <= tol
    j, _ = search_bone_lines(c, root, tip, None, sils, anchor=anchor)
    assert np.linalg.norm(j - anchor) <= tol


def test_a_hand_found_alone_goes_to_its_own_side_of_the_body():
    """One hand seen (the other hidden): a nearer prior of the wrong hand would take
    it; the body's midline says whose it is."""
    from mocap.fusion.consensus import consensus_pair

    rig = _pair_rig()
    side = np.array([0.0, 1.0, 0.0])  # facing +x: the subject's left is +y
    hand = np.array([0.1, 0.35, 1.0])
    pools = _observe(rig, [hand])
    reach = ((np.array([0.0, 0.18, 1.4]), 0.8), (np.array([0.0, -0.18, 1.4]), 0.8))
    priors = (np.array([0.1, 0.3, 0.5]), np.array([0.1, 0.2, 1.0]))
    a, b = consensus_pair(rig, pools, 8.0, priors, reach, side=side)
    assert a is None and np.linalg.norm(b[0] - hand) < 0.01  # the prior decided
    a, b = consensus_pair(rig, pools, 8.0, priors, reach, side=side,
                          centre=np.array([0.0, 0.0, 1.4]))
    assert b is None and np.linalg.norm(a[0] - hand) < 0.01


def test_a_hand_found_twice_gives_one_place_to_the_top_cameras_point():
    """Both hands found 12 cm apart (one hand twice: the other raised over it, hidden
    from the side), while the top camera's tip shows a body point 45 cm above that
    neither explains: the hand whose prior that point suits takes it; a point at a
    foot, one out of reach, or hands far apart change nothing."""
    from mocap.fusion.hands import one_for_two

    low, raised = np.array([-0.55, 0.4, 0.85]), np.array([-0.55, 0.3, 1.3])
    reaches = ((np.array([-0.2, 0.2, 1.45]), 0.75), (np.array([-0.2, -0.2, 1.45]), 0.75))
    priors = (raised + 0.03, low - 0.02)  # where each was a frame ago

    def fresh():
        return [(low + [0.0, 0.12, 0.0], 1.0, {"h1": 0, "top": 0}), (low, 1.0, {"h2": 0})]

    def above(point):
        return lambda pixel, z_top, z_bottom: point

    hands = fresh()
    one_for_two(hands, [np.zeros(2)], above(raised), reaches, priors, "top")
    np.testing.assert_array_equal(hands[0][0], raised)
    assert hands[0][2] == {"top": 0} and np.array_equal(hands[1][0], low)
    # the left hand's prior was where the right one is: no gain for it, none moves
    hands = fresh()
    one_for_two(hands, [np.zeros(2)], above(raised), reaches, (low, low), "top")
    assert [h[0].tolist() for h in hands] == [h[0].tolist() for h in fresh()]
    for point, avoid in [(raised, (raised[None] + 0.05, np.array([0.15]))),  # a foot
                         (np.array([0.9, 0.3, 1.3]), None)]:  # beyond both arms
        hands = fresh()
        one_for_two(hands, [np.zeros(2)], above(point), reaches, priors, "top", avoid)
        assert [h[0].tolist() for h in hands] == [h[0].tolist() for h in fresh()]
    hands = fresh()
    hands[1] = (low - [0.0, 0.5, 0.0], 1.0, {"h2": 0})  # 62 cm apart: two hands
    one_for_two(hands, [np.zeros(2)], above(raised), reaches, priors, "top")
    assert np.array_equal(hands[0][0], low + [0.0, 0.12, 0.0])


def test_a_hand_alone_far_in_front_of_the_chest_follows_its_prior_not_its_side():
    """A hand 40 cm in front of the chest, 6 cm over the midline (arms swung across):
    without the fade the side decides; with it (the engine's slope) continuity does."""
    from mocap.engine import EngineParams
    from mocap.fusion.consensus import consensus_pair

    rig = _pair_rig()
    side = np.array([0.0, 1.0, 0.0])  # facing +x: the subject's left is +y
    hand = np.array([0.4, -0.06, 1.1])  # the left hand, right of the midline
    pools = _observe(rig, [hand])
    reach = ((np.array([0.0, 0.18, 1.4]), 0.8), (np.array([0.0, -0.18, 1.4]), 0.8))
    priors = (hand + [0.0, 0.05, 0.05], np.array([0.0, -0.5, 0.8]))
    centre = np.array([0.0, 0.0, 1.4])
    a, b = consensus_pair(rig, pools, 8.0, priors, reach, side=side, centre=centre)
    assert a is None and np.linalg.norm(b[0] - hand) < 0.01  # its side won
    a, b = consensus_pair(rig, pools, 8.0, priors, reach, side=side, centre=centre,
                          side_slope=EngineParams().hands_side_slope)
    assert b is None and np.linalg.norm(a[0] - hand) < 0.01  # its prior won


def test_crossed_hands_change_labels_only_far_nearer_their_priors():
    from mocap.fusion.hands import crossed

    reach = ((np.array([0.0, 0.18, 1.4]), 0.8), (np.array([0.0, -0.18, 1.4]), 0.8))
    a, b = np.array([0.3, -0.2, 1.2]), np.array([0.3, -0.1, 0.85])
    hands = [(b, 1.0, {}), (a, 1.0, {})]  # left at b, right at a
    assert crossed(hands, (a + 0.02, b - 0.02), reach, 0.3)  # each where the other was
    assert not crossed(hands, (b, a), reach, 0.3)  # where they were: as they are
    assert not crossed(hands, (a, None), reach, 0.3)  # a prior unknown
    near = (a * 0.5 + b * 0.5 + [0.0, 0.0, 0.01], a * 0.5 + b * 0.5)
    assert not crossed(hands, near, reach, 0.3)  # no clear gain
    far = ((np.array([0.0, 0.18, 1.4]), 0.8), (np.array([0.0, -0.18, 1.4]), 0.1))
    assert not crossed(hands, (a, b), far, 0.3)  # b beyond the right hand's reach


def _leg_silhouettes(rig, segments, width_m=0.12):
    """Each camera's mask of 3D segments drawn as thick lines (a leg's bones)."""
    import cv2

    masks = []
    for cam in rig:
        m = np.zeros((cam.size[1], cam.size[0]), np.uint8)
        for a, b in segments:
            pts = np.linspace(a, b, 40)
            px = rig.project(pts, [cam.name])[0]
            depth = np.linalg.norm(pts - cam.center, axis=1)
            for (x, y), d in zip(px, depth, strict=True):
                if np.isfinite(x) and np.isfinite(y):
                    r = max(2, int(round(cam.K[0, 0] * width_m / 2 / d)))
                    cv2.circle(m, (int(round(x)), int(round(y))), r, 255, -1)
        masks.append(m)
    return masks


def test_a_pointed_toe_still_finds_its_knee():
    """A kick's leg with the toe pointed: the toe tip 0.59 m from the knee, not the
    body's 0.51 (foot flat), and the hip to the toe farther than thigh and shank
    reach, so the flat-foot circle is a straight leg. The knee's circles for the
    ankle's turns find the bent knee; without them it lands on the straight line."""
    from mocap.engine import EngineParams
    from mocap.fusion import legs
    from mocap.fusion.limbs import SilhouetteSet
    from mocap.model import Body
    from mocap.model.pose import J

    rig, body = _pair_rig(), Body.default()
    hip = np.array([0.1, 0.0, 0.92])
    knee = hip + body.thigh * np.array([0.0, np.sin(0.5), -np.cos(0.5)])  # thigh forward
    toe = knee + 0.59 * np.array([0.0, np.sin(0.1), -np.cos(0.1)])
    assert np.linalg.norm(toe - hip) > body.thigh + body.shank
    sils = SilhouetteSet(rig, rig.names, _leg_silhouettes(rig, [(hip, knee), (knee, toe)]))
    pos = np.full((14, 3), np.nan)
    pos[J["r_hip"]], pos[J["r_foot"]] = hip, toe
    k, facing, prm = legs.KNEES[1], np.array([0.0, 1.0, 0.0]), EngineParams()
    found, _, _ = legs.limb_joint(k, body, pos, None, facing, "bones", sils,
                                  (prm.ankle_turns, prm.ankle_cost))
    assert np.linalg.norm(found - knee) < 0.05  # (the circles are 3-5 cm apart)
    straight, _, _ = legs.limb_joint(k, body, pos, None, facing, "bones", sils)
    assert np.linalg.norm(straight - knee) > 0.09


def test_knee_to_toe_lengths_span_the_ankles_turns():
    from mocap.engine import EngineParams
    from mocap.fusion.legs import knee_toe_lengths
    from mocap.model import Body

    body, prm = Body.default(), EngineParams()
    turns = prm.ankle_turns
    got = knee_toe_lengths(body, turns, prm.ankle_cost)
    assert len(got) == len(turns)
    lengths = [g[0] for g in got]
    # pointed (plantar flexion) is longer than the flat foot's shank, flexed up shorter
    assert all(x > body.shank for x, t in zip(lengths, turns, strict=True) if t < 0)
    assert all(x < body.shank for x, t in zip(lengths, turns, strict=True) if t > 0)
    assert max(lengths) < body.lower_leg + body.foot  # no longer than the leg's bones
    assert max(g[1] for g in got) == pytest.approx(prm.ankle_cost)
    assert knee_toe_lengths(body, (), 0.1) == []


def test_an_elbow_one_view_does_not_see_is_found_by_the_others():
    """A bent arm drawn into the studio rig's six silhouettes, then lost from one of
    them (a sleeve the colour of the wall behind it). Scored "inside every silhouette",
    no candidate scores and the elbow goes where the analytic IK would bend it; scored
    then by the views' geometric mean (``EngineParams.elbow_view_floor``), the other
    views find it, whichever view is blind."""
    from mocap.engine import EngineParams
    from mocap.fusion import legs
    from mocap.fusion.limbs import SilhouetteSet
    from mocap.model import Body
    from mocap.model.pose import J

    rig, body = _pair_rig(), Body.default()
    shoulder = np.array([-0.19, 0.0, 1.45])
    out = np.array([-0.45, 0.55, -0.7])  # the elbow out to the side, forward, down
    elbow = shoulder + body.upper_arm * out / np.linalg.norm(out)
    across = np.array([0.9, 0.35, 0.25])  # the hand in front of the chest
    hand = elbow + body.forearm * across / np.linalg.norm(across)
    pos = np.full((14, 3), np.nan)
    pos[J["l_shoulder"]], pos[J["l_hand"]] = shoulder, hand
    facing, prm = np.array([0.0, 1.0, 0.0]), EngineParams()
    assert prm.elbow_view_floor is not None
    for blind in range(len(rig.names)):
        masks = _leg_silhouettes(rig, [(shoulder, elbow), (elbow, hand)], width_m=0.09)
        masks[blind][:] = 0
        sils = SilhouetteSet(rig, rig.names, masks)
        found, _, ik = legs.limb_joint(legs.ELBOWS[0], body, pos, None, facing, "bones", sils,
                                       view_floor=prm.elbow_view_floor,
                                       views_below=prm.elbow_views_below)
        assert np.linalg.norm(found - elbow) < 0.03, rig.names[blind]
        vetoed, _, _ = legs.limb_joint(legs.ELBOWS[0], body, pos, None, facing, "bones", sils)
        assert np.linalg.norm(vetoed - elbow) > 0.2  # (beside the IK's bend)
        assert np.linalg.norm(ik - elbow) > 0.2


def test_ankle_points_lie_a_shin_from_the_knee_and_a_foot_from_the_toe_behind_them():
    from mocap.fusion.limbs import ankle_points

    facing = np.array([0.0, 1.0, 0.0])
    knees = np.array([[0.1, 0.02, 0.5], [0.1, 0.3, 0.55], [0.1, 0.0, 0.9]])
    toe = np.array([0.1, 0.2, 0.02])
    got = ankle_points(knees, toe, 0.42, 0.2, facing)
    reach = np.linalg.norm(toe - knees, axis=1) <= 0.62
    d_knee = np.linalg.norm(got - knees, axis=1)
    np.testing.assert_allclose(d_knee, 0.42, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(got[reach] - toe, axis=1), 0.2, atol=1e-9)
    # behind the knee-toe line, away from the facing: the ankle of a flat foot is
    # behind its toes
    for k, a in zip(knees[reach], got[reach], strict=True):
        u = (toe - k) / np.linalg.norm(toe - k)
        off = (a - k) - ((a - k) @ u) * u
        assert off @ facing < 0
    # a toe out of the two lengths' reach: the ankle on the line, a shin from the knee
    far = ~reach
    assert far.any()
    u = (toe - knees[far]) / np.linalg.norm(toe - knees[far], axis=1, keepdims=True)
    np.testing.assert_allclose(got[far], knees[far] + 0.42 * u, atol=1e-9)


def test_plateau_middle_centres_on_the_run_about_the_best_round_the_circle():
    from mocap.fusion.limbs import plateau_middle

    score = np.array([1.0, 1.0, 0.5, 0.2, 0.2, 0.4, 0.95, 1.0])
    # the run 6, 7, 0, 1 (across the wrap) within 0.1 of index 7's score: its middle
    assert plateau_middle(score, 7, 0.1) in (7, 0)
    assert plateau_middle(score, 1, 0.1) in (7, 0)
    two = np.array([0.2, 0.9, 0.9, 0.2, 0.1, 0.1, 0.1, 0.1])
    assert plateau_middle(two, 2, 0.0) == 1  # a run of two: its first
    assert plateau_middle(np.array([0.1, 0.9, 0.1, 0.1]), 1, 0.05) == 1  # a run of one
    assert plateau_middle(np.ones(8), 5, 0.1) == 5  # the whole circle: as it is


def test_a_standing_knee_is_found_on_its_shin_not_on_the_line_to_the_toe():
    """A thick standing leg, its shoe's toe tip 18 cm in front of the ankle: the
    straight line from a knee candidate to the toe tip leaves the shin's silhouette,
    and the IK knee (bent forward over the hip-toe line) is on the wrong side of the
    circle, 13 cm off; the old way's scores and preferences put the knee 5.7 cm off.
    The line through the ankle, the best run's middle and no IK preference find it."""
    from mocap.engine import EngineParams
    from mocap.fusion import legs
    from mocap.fusion.limbs import SilhouetteSet
    from mocap.model import Body
    from mocap.model.pose import J

    rig, body = _pair_rig(), Body.default()
    hip = np.array([0.1, 0.0, 0.92])
    knee = np.array([0.1, 0.03, 0.50])  # 3 cm in front of the hip
    knee = hip + body.thigh * (knee - hip) / np.linalg.norm(knee - hip)
    down = np.array([0.0, -0.05, -1.0])
    ankle = knee + body.lower_leg * down / np.linalg.norm(down)
    toe = ankle + np.array([0.0, 0.18, -0.06])
    sils = SilhouetteSet(rig, rig.names, _leg_silhouettes(
        rig, [(hip, knee), (knee, ankle), (ankle, toe)], width_m=0.16))
    pos = np.full((14, 3), np.nan)
    pos[J["r_hip"]], pos[J["r_foot"]] = hip, toe
    k, facing, prm = legs.KNEES[1], np.array([0.0, 1.0, 0.0]), EngineParams()
    turns = (prm.ankle_turns, prm.ankle_cost)
    new, _, ik = legs.limb_joint(k, body, pos, None, facing, "bones", sils, turns,
                                 shin=prm.knee_shin, plateau=prm.knee_plateau,
                                 anchor_weight=prm.knee_anchor)
    old, _, _ = legs.limb_joint(k, body, pos, None, facing, "bones", sils, turns)
    assert np.linalg.norm(ik - knee) > 0.1
    assert np.linalg.norm(new - knee) < 0.025
    assert np.linalg.norm(old - knee) > 0.05
