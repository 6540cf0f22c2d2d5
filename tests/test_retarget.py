"""Retargeting: rest pose, exact FK on truth-like poses, hinges, NaN holding."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from test_retarget_truth import truth_recording

from mocap.model import JOINTS, Body, J
from mocap.puppet.retarget import (
    BONES,
    B,
    Retargeter,
    RetargetParams,
    Skeleton,
    chest_joint,
    forward,
    landmarks,
    retarget,
)

BODY = Body.default()


def t_pose(facing_deg: float = 0.0, at=(0.3, -0.2)) -> np.ndarray:
    """(14, 3) a T-pose, hand-built: facing +Y turned ``facing_deg`` about +Z, feet flat
    with knee-to-toe = shank (the body's rest ankle)."""
    b = BODY
    s, hw, sw = b.shoulder_height, b.hip_width / 2, b.shoulder_width / 2
    toe_fwd = (1 - RetargetParams().heel_fraction) * b.foot
    toe = np.array([0, toe_fwd, -np.sqrt(b.shank**2 - toe_fwd**2)])
    p = {}
    hip = np.array([0.0, 0.0, 1.0])
    sh = hip + [0, 0, 2 * s]
    p["torso"] = hip + [0, 0, s]
    p["head"] = sh + [0, 0, b.head_top_above_shoulders]
    for tag, sign in (("l", -1), ("r", 1)):
        p[f"{tag}_hip"] = hip + [sign * hw, 0, 0]
        p[f"{tag}_knee"] = p[f"{tag}_hip"] + [0, 0, -b.thigh]
        p[f"{tag}_foot"] = p[f"{tag}_knee"] + toe
        p[f"{tag}_shoulder"] = sh + [sign * sw, 0, 0]
        p[f"{tag}_elbow"] = p[f"{tag}_shoulder"] + [sign * b.upper_arm, 0, 0]
        p[f"{tag}_hand"] = p[f"{tag}_elbow"] + [sign * b.forearm, 0, 0]
    R = Rotation.from_euler("z", facing_deg, degrees=True).as_matrix()
    return np.array([R @ p[n] for n in JOINTS]) + [at[0], at[1], 0.0]


def test_t_pose_is_the_rest_pose():
    rt = Retargeter(Skeleton.from_body(BODY), fit=False)
    root, local, held, root_held = rt(t_pose())
    assert np.allclose(root, [0.3, -0.2, 1.0])
    assert np.allclose(local, np.eye(3), atol=1e-9)
    assert not held.any() and not root_held


def test_turning_the_body_turns_only_the_hips():
    rt = Retargeter(Skeleton.from_body(BODY), fit=False)
    _, local, _, _ = rt(t_pose(facing_deg=-90.0))  # now facing +X
    assert np.allclose(local[B["Hips"]], [[0, 1, 0], [-1, 0, 0], [0, 0, 1]], atol=1e-9)
    assert np.allclose(local[1:], np.eye(3), atol=1e-9)


def test_fk_returns_truth_like_landmarks_exactly():
    sk = Skeleton.from_body(BODY)
    truth = truth_recording(BODY, 200, seed=7)
    m = retarget(truth, np.arange(200) / 15, sk, fit=False)
    fk = landmarks(sk, *forward(sk, m.root, m.local))
    assert np.abs(fk - truth).max() < 1e-9
    assert not m.held.any()
    assert np.allclose(np.linalg.det(m.local), 1.0)


def test_elbows_and_knees_are_hinges():
    """The twist from the bend plane leaves the elbow a pure rotation about the upper
    arm's z (rest: forward flexion), the knee one about the thigh's x, wherever the
    limb is bent past ``bend_full_deg`` (upper segment vs joint-to-tip direction)."""
    sk = Skeleton.from_body(BODY)
    truth = truth_recording(BODY, 200, seed=11)
    m = retarget(truth, np.arange(200) / 15, sk, fit=False)
    full = np.radians(RetargetParams().bend_full_deg) + 0.01
    for bone, axis, chain in (("LeftLowerArm", 2, ("l_shoulder", "l_elbow", "l_hand")),
                              ("RightLowerArm", 2, ("r_shoulder", "r_elbow", "r_hand")),
                              ("LeftLowerLeg", 0, ("l_hip", "l_knee", "l_foot")),
                              ("RightLowerLeg", 0, ("r_hip", "r_knee", "r_foot"))):
        a, b, c = (truth[:, J[n]] for n in chain)
        u, v = b - a, c - b
        cos = np.sum(u * v, axis=1) / np.linalg.norm(u, axis=1) / np.linalg.norm(v, axis=1)
        mask = np.arccos(np.clip(cos, -1, 1)) > full
        assert mask.sum() > 50
        rv = Rotation.from_matrix(m.local[mask, B[bone]]).as_rotvec()
        along = np.abs(rv[:, axis]) / np.linalg.norm(rv, axis=1)
        assert along.min() > 1 - 1e-6, bone


def test_elbow_flexion_forward_keeps_the_upper_arm_untwisted():
    p = t_pose()
    p[J["l_hand"]] = p[J["l_elbow"]] + [0, BODY.forearm, 0]  # forearm forward
    _, local, _, _ = Retargeter(Skeleton.from_body(BODY), fit=False)(p)
    assert np.allclose(local[B["LeftUpperArm"]], np.eye(3), atol=1e-9)
    # -x (the rest forearm) onto +y: 90 degrees about -z
    expect = Rotation.from_rotvec([0, 0, -np.pi / 2]).as_matrix()
    assert np.allclose(local[B["LeftLowerArm"]], expect, atol=1e-9)


def test_nan_landmarks_hold_the_previous_rotation_and_are_flagged():
    sk = Skeleton.from_body(BODY)
    truth = truth_recording(BODY, 2, seed=5)
    rt = Retargeter(sk, fit=False)
    _, first, _, _ = rt(truth[0])
    frame = truth[1].copy()
    frame[J["l_elbow"]] = np.nan
    frame[J["head"]] = np.nan
    _, local, held, root_held = rt(frame)
    assert {BONES[b] for b in np.flatnonzero(held)} == {"LeftUpperArm", "Neck"}
    assert np.allclose(local[B["LeftUpperArm"]], first[B["LeftUpperArm"]])
    assert np.allclose(local[B["Neck"]], first[B["Neck"]])
    assert not root_held
    # the forearm still aims at the hand it sees, from where the held elbow is
    W, P = forward(sk, rt.state.root, local)
    fk_hand = landmarks(sk, W, P)[J["l_hand"]]
    direction = frame[J["l_hand"]] - P[B["LeftLowerArm"]]
    got = fk_hand - P[B["LeftLowerArm"]]
    assert np.allclose(got / np.linalg.norm(got), direction / np.linalg.norm(direction))


def test_all_nan_frames_hold_everything_without_nan():
    sk = Skeleton.from_body(BODY)
    rt = Retargeter(sk, fit=False)
    root, local, held, root_held = rt(np.full((14, 3), np.nan))  # nothing seen yet: rest
    assert np.allclose(root, sk.rest_hips) and np.allclose(local, np.eye(3))
    assert root_held and held[B["Hips"]] and held[B["LeftLowerLeg"]]
    _, seen, _, _ = rt(t_pose(30.0))
    root2, local2, held2, root_held2 = rt(np.full((14, 3), np.nan))
    assert np.allclose(root2, [0.3, -0.2, 1.0]) and np.allclose(local2, seen)
    # every bone with landmarks of its own is flagged; Spine, hands, head stay fixed
    assert root_held2 and {BONES[b] for b in np.flatnonzero(~held2)} == {
        "Spine", "Head", "LeftHand", "RightHand"}


def test_missing_hips_move_the_held_body_with_the_trunk():
    sk = Skeleton.from_body(BODY)
    rt = Retargeter(sk, fit=False)
    rt(t_pose())
    moved = t_pose(at=(0.5, -0.2))  # stepped 20 cm along +x
    moved[J["l_hip"]] = np.nan
    root, _, _, root_held = rt(moved)
    assert root_held
    assert np.allclose(root, [0.5, -0.2, 1.0], atol=1e-9)


def test_wobbly_lengths_do_not_break():
    sk = Skeleton.from_body(BODY)
    rng = np.random.default_rng(0)
    truth = truth_recording(BODY, 50, seed=2) + rng.normal(scale=0.02, size=(50, 14, 3))
    m = retarget(truth, np.arange(50) / 15, sk, fit=False)
    assert np.all(np.isfinite(m.local)) and np.all(np.isfinite(m.root))
    assert not m.held.any()


def test_degenerate_bones_are_held():
    p = t_pose()
    p[J["l_elbow"]] = p[J["l_shoulder"]]  # a zero-length upper arm
    p[J["r_hand"]] = p[J["r_elbow"]]  # a zero-length forearm
    _, local, held, _ = Retargeter(Skeleton.from_body(BODY), fit=False)(p)
    assert np.all(np.isfinite(local))
    assert held[B["LeftUpperArm"]] and held[B["RightLowerArm"]]


def test_torso_stands_in_for_missing_shoulders():
    p = t_pose()
    p[J["l_shoulder"]] = p[J["r_shoulder"]] = np.nan
    _, local, held, _ = Retargeter(Skeleton.from_body(BODY), fit=False)(p)
    assert not held[B["Hips"]] and held[B["Chest"]]
    assert np.allclose(local[B["Hips"]], np.eye(3), atol=1e-9)


@pytest.mark.parametrize("bend_deg", [0.0, 20.0, 45.0])
def test_chest_joint_lies_on_both_spheres(bend_deg):
    hip = np.array([0.1, 0.2, 0.9])
    c1, c2 = 0.25, 0.27
    x = np.array([1.0, 0.0, 0.0])
    chest = hip + [0, 0, c1]
    upper = Rotation.from_euler("x", -bend_deg, degrees=True).apply([0, 0, c2])
    shoulder = chest + upper
    got = chest_joint(hip, shoulder, x, x, c1, c2)
    assert np.linalg.norm(got - hip) == pytest.approx(c1)
    assert np.linalg.norm(shoulder - got) == pytest.approx(c2, abs=1e-9)
    assert np.allclose(got, chest, atol=1e-9)  # the forward bend of the two
