"""The studio's motions: clips, skeleton, programs (no rendering)."""

import numpy as np
import pytest

from app.studio.motion import MotionError
from app.studio.program import Program, load_clip, parse_program
from app.studio.scene import Scene, SceneError
from app.studio.skeleton import Skeleton
from mocap.model import Body, J, Rig

CLIPS = ["kick", "walk", "run", "punch", "spinkick", "dance_a", "dance_b", "jump", "sweep"]


@pytest.fixture(scope="module")
def skeleton():
    return Skeleton.from_body(Body.default())


@pytest.fixture(scope="module")
def timing():
    return Scene.default().motion


def landmarks(program, skeleton, times):
    out = []
    for t in times:
        m = program.sample(t)
        out.append(skeleton.landmarks(*skeleton.forward(m.root, m.rots)))
    return np.array(out)


@pytest.mark.parametrize("name", CLIPS)
def test_clip_stays_in_view_on_the_floor_and_moves_smoothly(name, skeleton, timing):
    rig = Rig.load("configs/studio.yaml")
    prog = Program(name, skeleton, timing)
    times = np.arange(0.0, prog.preroll + 2 * prog.period, 1 / 30)
    L = landmarks(prog, skeleton, times)
    assert np.all(np.isfinite(L))
    for cam in rig:  # every landmark of every sampled instant in every camera
        assert all(cam.visible(frame).all() for frame in L), cam.name
    assert np.linalg.norm(L[:, J["torso"], :2], axis=1).max() < 1.0
    assert -0.06 < L[..., 2].min() < 0.06  # stands on the floor
    # No jumps: even the fastest real kick moves a foot < 0.6 m in 1/30 s.
    assert np.linalg.norm(np.diff(L, axis=0), axis=2).max() < 0.6


def test_bone_lengths_are_the_body_files(skeleton, timing):
    body = skeleton.body
    rng = np.random.default_rng(1)
    for name in ("kick", "dance_a", "run"):
        prog = Program(name, skeleton, timing)
        L = landmarks(prog, skeleton, rng.uniform(0, prog.preroll + prog.period, 10))
        for side in "lr":
            for a, b, length in (
                ("shoulder", "elbow", body.upper_arm),
                ("elbow", "hand", body.forearm),
                ("hip", "knee", body.thigh),
            ):
                d = np.linalg.norm(L[:, J[f"{side}_{a}"]] - L[:, J[f"{side}_{b}"]], axis=1)
                np.testing.assert_allclose(d, length, atol=1e-9)
        width = np.linalg.norm(L[:, J["l_shoulder"]] - L[:, J["r_shoulder"]], axis=1)
        np.testing.assert_allclose(width, body.shoulder_width, atol=1e-9)
        mid = {a: 0.5 * (L[:, J[f"l_{a}"]] + L[:, J[f"r_{a}"]]) for a in ("hip", "shoulder")}
        np.testing.assert_allclose(L[:, J["torso"]], 0.5 * (mid["hip"] + mid["shoulder"]))


def test_initial_pose_faces_the_arc_with_arms_spread(skeleton, timing):
    body = skeleton.body
    L = landmarks(Program("kick", skeleton, timing), skeleton, [0.0, 0.5, 0.9])
    np.testing.assert_allclose(L[0], L[2], atol=1e-9)  # held still
    p = L[0]
    assert abs(p[J["head"], 2] - body.height) < 0.02
    # Facing +Y: the subject's left is -X.
    assert p[J["l_shoulder"], 0] < 0 < p[J["r_shoulder"], 0]
    for side, s in (("l", -1), ("r", 1)):
        arm = p[J[f"{side}_hand"]] - p[J[f"{side}_shoulder"]]
        assert s * arm[0] > 0.5  # well clear of the torso
        below = np.degrees(np.arctan2(-arm[2], abs(arm[0])))
        assert 25 < below < 50
    assert p[J["r_foot"], 0] - p[J["l_foot"], 0] > body.hip_width + 0.1
    # Knee to toe tip with the ankle at rest: the body file's shank, as nearly as a toe
    # tip on the shoe's front can be (configs/body.yaml has shank < lower_leg + ankle).
    for side in "lr":
        shank = np.linalg.norm(p[J[f"{side}_knee"]] - p[J[f"{side}_foot"]])
        assert abs(shank - body.shank) < 0.04
    # Without it, the take starts straight in the clip.
    q = landmarks(Program("kick", skeleton, timing, initial_pose=False), skeleton, [0.0])[0]
    first = load_clip("kick", skeleton, timing).first
    np.testing.assert_allclose(q, skeleton.landmarks(*skeleton.forward(first.root, first.rots)))


def test_sweep_crosses_the_front_of_the_torso(skeleton, timing):
    prog = Program("sweep", skeleton, timing)
    t = prog.preroll + np.linspace(0, 4.0, 41)
    L = landmarks(prog, skeleton, t)
    hand, torso = L[:, J["l_hand"]], L[:, J["torso"]]
    assert hand[0, 0] < -0.6  # starts out at the side
    mid = len(t) // 2
    assert hand[mid, 0] > torso[mid, 0] + 0.1  # past the midline, to the right
    assert hand[mid, 1] > torso[mid, 1] + 0.2  # in front of the body
    np.testing.assert_allclose(hand[-1], hand[0], atol=1e-6)  # and back
    assert np.ptp(L[:, J["r_hand"]], axis=0).max() < 1e-9  # the right arm stays


def test_long_program_of_clips_runs_for_ever_in_the_studio(skeleton, timing):
    prog = Program("kick,walk:3,punch,run,dance_b", skeleton, timing)
    t = np.concatenate([np.arange(0, prog.preroll + prog.period + 1, 1 / 15), [600.0, 3600.5]])
    L = landmarks(prog, skeleton, t)
    assert np.linalg.norm(L[:, J["torso"], :2], axis=1).max() < 1.0
    assert np.linalg.norm(np.diff(L[:-2], axis=0), axis=2).max() < 1.0  # 15 fps steps
    # A walk loops in place: ten seconds of it stay near the origin.
    walk = Program("walk", skeleton, timing)
    W = landmarks(walk, skeleton, np.arange(0, 10, 0.1))
    assert np.linalg.norm(W[:, J["torso"], :2], axis=1).max() < 0.5


def test_program_errors_name_the_item(skeleton, timing):
    assert parse_program("kick, walk:6") == [("kick", None), ("walk", 6.0)]
    assert parse_program(["sweep"]) == [("sweep", None)]
    with pytest.raises(MotionError, match="unknown motion 'moonwalk'.*known motions"):
        Program("kick,moonwalk", skeleton, timing)
    with pytest.raises(MotionError, match="'walk:-2'"):
        parse_program("walk:-2")
    with pytest.raises(MotionError, match="empty item"):
        parse_program("kick,,walk")


def test_scene_errors_name_the_field(tmp_path):
    with pytest.raises(SceneError, match="field 'actor.shirt': expected a colour"):
        Scene.resolve({"actor": {"shirt": "red"}})
    with pytest.raises(SceneError, match="field 'noise.sigmaa': unknown"):
        Scene.resolve({"noise": {"sigmaa": 1}})
    with pytest.raises(SceneError, match="field 'light.direction'"):
        Scene.resolve({"light": {"direction": [0, 0, 1]}})
    bad = tmp_path / "scene.yaml"
    bad.write_text("room: {}\n")
    with pytest.raises(SceneError, match=r"scene\.yaml: field 'light': missing"):
        Scene.load(bad)
