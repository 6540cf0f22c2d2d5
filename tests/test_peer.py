"""The MediaPipe Pose peer: its triangulation, left/right and landmark mapping on
synthetic views of the studio rig (no MediaPipe needed), and a run on a short studio
take scored by eval (only where the optional extra is installed)."""

import json

import numpy as np
import pytest

from app.cli import main
from app.peers.mediapipe_pose import (
    GROUPS,
    HEAD_ABOVE_EARS,
    ROW,
    USED,
    resolve_left_right,
    source_for,
    swap_labels,
    to_pose,
    triangulate_landmarks,
)
from mocap.model import JOINTS, J, Recording, Rig

# The USED landmarks of a person at the origin facing +Y (their left is -X), the left
# arm forward and the right one back, the left leg stepping: world metres.
BODY = {
    0: (0.0, 0.10, 1.60), 7: (-0.08, 0.0, 1.58), 8: (0.08, 0.0, 1.58),
    11: (-0.18, 0.0, 1.43), 12: (0.18, 0.0, 1.43),
    13: (-0.25, 0.20, 1.22), 14: (0.30, -0.15, 1.20),
    19: (-0.30, 0.45, 1.10), 20: (0.40, -0.25, 0.95),
    23: (-0.09, 0.0, 0.91), 24: (0.09, 0.0, 0.91),
    25: (-0.12, 0.20, 0.50), 26: (0.12, -0.05, 0.48),
    31: (-0.14, 0.38, 0.05), 32: (0.15, -0.08, 0.05),
}
POINTS = np.array([BODY[i] for i in USED])  # (M, 3)


@pytest.fixture(scope="module")
def rig():
    return Rig.load("configs/studio.yaml")  # lens distortion on every camera


def test_dlt_recovers_points_from_the_visible_views_only(rig):
    rng = np.random.default_rng(3)
    pts = rng.uniform([-0.8, -0.8, 0.0], [0.8, 0.8, 1.9], size=(40, 3))
    px = rig.project(pts)  # (C, N, 2) distorted pixels
    vis = np.where(rng.random(px.shape[:2]) < 0.5, 1.0, 0.2)
    vis[:2, :] = 1.0  # every point seen well by two views at least...
    vis[:, 0] = 0.2
    vis[3, 0] = 1.0  # ...but point 0, which one view alone sees well
    px[4, 1] = px[4, 1] + 100.0  # a wrong pixel, but barely visible: not used
    vis[4, 1] = 0.2
    px[5, 2] = (-30.0, 100.0)  # outside the image: not used, however visible
    vis[5, 2] = 1.0
    points, conf = triangulate_landmarks(rig, px, vis)
    assert np.all(np.isnan(points[0])) and conf[0] == 0.0
    err = np.linalg.norm(points[1:] - pts[1:], axis=1)
    assert err.max() < 1e-3  # metres
    assert np.allclose(conf[1:], 1.0)  # the mean visibility of the views used

    # visibility 0.6 and 0.8 in the only two views used: confidence 0.7
    vis2 = np.zeros_like(vis)
    vis2[0], vis2[1] = 0.6, 0.8
    _, conf2 = triangulate_landmarks(rig, px, vis2)
    assert np.allclose(conf2, 0.7)


@pytest.mark.parametrize("swapped", [
    {1: (1,), 2: (1, 2), 3: (1, 2)},  # the arms in three views, the legs in two
    {0: (0,), 5: (2,)},  # the ears in one view, the legs in another
    {c: (0, 1, 2) for c in range(6)},  # every view mirrored: only the facing tells
    {c: (0, 1, 2) for c in (0, 1, 2, 4)},  # the most views mirrored
])
def test_left_and_right_are_made_to_agree_and_follow_the_facing(rig, swapped):
    px = rig.project(POINTS)  # (C, M, 2), every landmark in every view
    vis = np.ones(px.shape[:2])
    bad_px, bad_vis = px, vis
    for view, groups in swapped.items():
        for g in groups:
            views = np.arange(len(rig)) == view
            bad_px, bad_vis = swap_labels(bad_px, bad_vis, views, GROUPS[g])
    fixed_px, _ = resolve_left_right(rig, bad_px, bad_vis)
    assert np.allclose(fixed_px, px)
    points, _ = triangulate_landmarks(rig, fixed_px, vis)
    assert np.abs(points - POINTS).max() < 1e-3


def test_landmarks_map_onto_kickcaps_fourteen():
    conf = np.linspace(0.5, 1.0, len(USED))
    pose = to_pose(POINTS, conf, frame=3, t=0.2)
    assert pose.frame == 3 and pose.t == 0.2
    ears = 0.5 * (POINTS[ROW[7]] + POINTS[ROW[8]])
    assert np.allclose(pose["head"], ears + [0.0, 0.0, HEAD_ABOVE_EARS])
    trunk = POINTS[[ROW[11], ROW[12], ROW[23], ROW[24]]]
    assert np.allclose(pose["torso"], trunk.mean(axis=0))
    for name, mp_index in (("l_hand", 19), ("r_hand", 20), ("l_foot", 31), ("r_foot", 32),
                           ("l_shoulder", 11), ("r_knee", 26)):
        assert np.allclose(pose[name], POINTS[ROW[mp_index]])
        assert pose.confidence[J[name]] == conf[ROW[mp_index]]
    assert pose.known.all()

    # an ear lost: the head from the other ear and the nose; a hip lost: no torso
    pts = POINTS.copy()
    pts[ROW[8]] = np.nan
    pts[ROW[24]] = np.nan
    pose = to_pose(pts, conf)
    centre = 0.5 * (POINTS[ROW[7]] + POINTS[ROW[0]])
    assert np.allclose(pose["head"], centre + [0.0, 0.0, HEAD_ABOVE_EARS])
    for name in ("torso", "r_hip"):
        assert np.all(np.isnan(pose[name])) and pose.confidence[J[name]] == 0.0


@pytest.fixture(scope="module")
def walk(tmp_path_factory):
    pytest.importorskip("mediapipe")  # an optional extra: pip install -e '.[peers]'
    take = tmp_path_factory.mktemp("peer") / "walk"
    assert main(["studio", "--motion", "walk", "--seconds", "2", "--out", str(take),
                 "--quiet"]) == 0
    out = take.parent / "peer.jsonl"
    assert main(["peer", str(take), "--out", str(out), "--quiet"]) == 0
    return take, out


def test_the_peer_on_a_studio_take(walk, capsys):
    take, out = walk
    rec = Recording.load(out)
    truth = Recording.load(take / "truth.jsonl")
    assert len(rec) == len(truth) == 30 and rec.fps == truth.fps
    assert [p.frame for p in rec.poses] == list(range(30))
    assert rec.header["source"] == source_for("0.10.14")
    err = np.linalg.norm(rec.positions - truth.positions, axis=2)  # (F, 14) metres
    for name in ("l_shoulder", "r_shoulder", "l_hip", "r_hip"):
        # measured 16-32 mm on this take (2-core CPU machine, MediaPipe 0.10.14)
        assert np.median(err[:, J[name]]) < 0.06, name
    conf = np.array([p.confidence for p in rec.poses])
    assert np.all((conf >= 0) & (conf <= 1))
    assert np.all(conf[~np.isfinite(rec.positions[..., 0])] == 0)

    capsys.readouterr()
    assert main(["eval", str(take), "--poses", str(out), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["frames"] == 30 and set(res["landmarks"]) == set(JOINTS)
