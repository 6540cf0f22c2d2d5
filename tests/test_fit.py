"""Retargeting as a fit (mocap.puppet.fit) on engine recordings: continuous twist, the
skeleton on the landmarks, and the BVH conventions read back by an independent reader
(``bvhio``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from test_bvh import studio_truth

from mocap.model import Body, J, Recording
from mocap.puppet import Skeleton, retarget
from mocap.puppet.fit import FitParams
from mocap.puppet.quality import consistent_landmarks, fit_distance, twist_excess
from mocap.puppet.retarget import BONES, B, forward, landmarks

REPO = Path(__file__).resolve().parents[1]
ENGINE = REPO / "assets" / "recordings" / "studio_kick_engine.jsonl"


@pytest.fixture(scope="module")
def engine():
    rec = Recording.load(ENGINE)
    sk = Skeleton.from_body(Body.default())
    conf = np.stack([p.confidence for p in rec.poses])
    fitted = retarget(rec.positions, rec.times, sk, conf)
    direct = retarget(rec.positions, rec.times, sk, fit=False)
    return rec, sk, fitted, direct


def test_no_bone_spins_about_itself_between_frames(engine):
    rec, sk, fitted, direct = engine
    flips_direct = twist_excess(sk, direct) > 60.0
    ex = twist_excess(sk, fitted)
    print(f"twist excess: fit max {ex.max():.1f} deg; direct {int(flips_direct.sum())} "
          f"(bone, frame) over 60")
    assert flips_direct.sum() > 5  # the engine's landmarks do flip the direct copy
    assert ex.max() <= 60.0


def test_the_skeleton_lies_on_landmarks_that_keep_the_body(engine):
    rec, sk, fitted, _ = engine
    ok = consistent_landmarks(rec.positions, sk.body)
    d = fit_distance(sk, fitted, rec.positions)
    assert ok.mean() > 0.8
    print(f"fit vs consistent landmarks: median {np.median(d[ok]) * 1000:.1f} mm, "
          f"p95 {np.percentile(d[ok], 95) * 1000:.1f} mm")
    assert np.median(d[ok]) < 0.02
    assert np.all(np.isfinite(fitted.local)) and np.allclose(np.linalg.det(fitted.local), 1)


def test_a_clean_clip_is_followed_closely_within_the_joint_ranges():
    truth = studio_truth("kick", 4.0)
    sk = Skeleton.from_body(Body.default())
    m = retarget(truth, np.arange(len(truth)) / 15, sk)
    fk = landmarks(sk, *forward(sk, m.root, m.local))
    d = np.linalg.norm(fk - truth, axis=-1)
    assert np.median(d) < 0.002 and np.percentile(d, 95) < 0.01, (np.median(d), d.max())
    prm = FitParams()
    # the knees bend backwards only: the shin's hinge angle about the thigh's x
    for side in ("Left", "Right"):
        R = m.local[:, B[f"{side}LowerLeg"]]
        angle = np.degrees(np.arctan2(R[:, 2, 1], R[:, 1, 1]))
        assert angle.min() >= prm.knee_deg[0] - 1e-6 and angle.max() <= prm.knee_deg[1] + 1e-6


def test_missing_landmarks_hold_their_bones():
    truth = studio_truth("walk", 2.0)
    sk = Skeleton.from_body(Body.default())
    hidden = truth.copy()
    hidden[10:16, [J["l_elbow"], J["l_hand"]]] = np.nan
    m = retarget(hidden, np.arange(len(truth)) / 15, sk)
    assert np.all(np.isfinite(m.local))
    ua = m.local[9:16, B["LeftLowerArm"]]
    step = [np.degrees(np.arccos(np.clip((np.trace(a.T @ b) - 1) / 2, -1, 1)))
            for a, b in zip(ua[:-1], ua[1:], strict=True)]
    assert max(step) < 1.0  # held, not wandering
    assert m.held[10:16, B["LeftLowerArm"]].all()


@pytest.mark.parametrize("rest", ["t", "a"])
def test_bvh_conventions_read_back_by_bvhio(engine, tmp_path, rest):
    """The default file (facing +Z, centimetres) and the A-pose rest, read by bvhio:
    the same world joints as the fit's, mapped (x, y, z) -> 100 (-x, z, y)."""
    bvhio = pytest.importorskip("bvhio")
    import app.cli

    rec, sk, fitted, _ = engine
    out = tmp_path / f"kick_{rest}.bvh"
    assert app.cli.main(["export", str(ENGINE), "--bvh", str(out), "--rest", rest]) == 0
    text = out.read_text()
    assert "Frame Time: 0.06666667" in text
    root = bvhio.readAsHierarchy(str(out))
    layout = [j for j, _, _ in root.layout()]
    if rest == "a":  # at rest the upper arm points 45 degrees down and out
        root.loadRestPose()
        by = {j.Name: np.array(j.PositionWorld) for j in layout}
        arm = by["LeftLowerArm"] - by["LeftUpperArm"]
        assert np.degrees(np.arctan2(-arm[1], abs(arm[0]))) == pytest.approx(45.0, abs=0.1)
    W, P = forward(sk, fitted.root, fitted.local)
    worst = 0.0
    for k in range(0, len(rec), 5):
        root.loadPose(k)
        for j in layout:
            if j.Name in BONES:
                x, y, z = P[k, BONES.index(j.Name)]
                expect = 100.0 * np.array([-x, z, y])
                worst = max(worst, float(np.linalg.norm(np.array(j.PositionWorld) - expect)))
    assert worst < 1e-3  # centimetres: 10 micrometres (the file's 6 decimals)
