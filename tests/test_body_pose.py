import json
import warnings

import numpy as np
import pytest
import yaml

from mocap.model import JOINTS, Body, BodyError, Pose, PoseFormatError, PoseWriter, Recording


def test_default_body_is_an_adult_of_170():
    b = Body.default()
    assert b.height == pytest.approx(1.70)
    assert 0.8 < b.hip_height < 1.0 and b.torso_height < b.shoulder_z < b.height


def test_body_errors_name_file_and_field(tmp_path):
    data = yaml.safe_load(open("configs/body.yaml"))
    del data["thigh"]
    p = tmp_path / "b.yaml"
    p.write_text(yaml.safe_dump(data))
    with pytest.raises(BodyError, match=r"b\.yaml: field 'thigh': missing"):
        Body.load(p)
    data["thigh"] = "long"
    p.write_text(yaml.safe_dump(data))
    with pytest.raises(BodyError, match="field 'thigh': expected a number"):
        Body.load(p)
    data["thigh"] = 0.42
    data["height"] = 1.2
    p.write_text(yaml.safe_dump(data))
    with pytest.raises(BodyError, match="field 'height'"):
        Body.load(p)
    data["height"] = 1.7
    data["wingspan"] = 1.7
    p.write_text(yaml.safe_dump(data))
    with pytest.raises(BodyError, match="field 'wingspan': unknown"):
        Body.load(p)


def random_pose(rng, frame):
    pos = rng.normal(size=(len(JOINTS), 3))
    pos[rng.random(len(JOINTS)) < 0.2] = np.nan
    conf = np.where(np.isnan(pos[:, 0]), 0.0, rng.random(len(JOINTS)))
    return Pose(pos, conf, t=frame / 15, frame=frame)


def write_some(path, n=10, seed=0):
    rng = np.random.default_rng(seed)
    poses = [random_pose(rng, i) for i in range(n)]
    with PoseWriter(path, fps=15, source="test") as out:
        for p in poses:
            out.write(p)
    return poses


def test_recording_round_trip(tmp_path):
    path = tmp_path / "p.jsonl"
    poses = write_some(path)
    rec = Recording.load(path)
    assert rec.fps == 15 and rec.header["source"] == "test" and len(rec) == 10
    for a, b in zip(poses, rec.poses, strict=True):
        np.testing.assert_allclose(a.positions, b.positions, atol=1e-6)
        np.testing.assert_array_equal(np.isnan(a.positions), np.isnan(b.positions))
        np.testing.assert_allclose(a.confidence, b.confidence, atol=1e-4)
        assert a.frame == b.frame
    assert rec.positions.shape == (10, 14, 3)


def test_writer_flushes_every_frame(tmp_path):
    path = tmp_path / "p.jsonl"
    out = PoseWriter(path, fps=15)
    out.write(Pose.empty(frame=0))
    out.write(Pose.empty(t=1 / 15, frame=1))
    # without close, another reader sees both frames already
    assert len(Recording.load(path)) == 2
    out.close()


def test_truncated_last_line_is_a_warning(tmp_path):
    path = tmp_path / "p.jsonl"
    write_some(path, n=5)
    text = path.read_text()
    path.write_text(text[: len(text) - 25])  # cut into the last frame
    with pytest.warns(UserWarning, match="truncated last line"):
        rec = Recording.load(path)
    assert len(rec) == 4


def test_corrupt_line_names_its_number(tmp_path):
    path = tmp_path / "p.jsonl"
    write_some(path, n=5)
    lines = path.read_text().splitlines()
    lines[3] = lines[3][:-10]
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(PoseFormatError, match=r"p\.jsonl: line 4: not valid JSON"):
        Recording.load(path)
    obj = json.loads(lines[2])
    obj["p"][4] = [1, 2]
    lines[3] = json.dumps(obj)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(PoseFormatError, match=r"line 4: field 'p' \[4\] \(l_elbow\)"):
        Recording.load(path)


def test_wrong_header(tmp_path):
    path = tmp_path / "p.jsonl"
    path.write_text('{"format": "other"}\n')
    with pytest.raises(PoseFormatError, match="line 1: not a kickcap pose recording"):
        Recording.load(path)
    path.write_text(json.dumps({"format": "kickcap.poses", "version": 1, "fps": 15,
                                "units": "m", "joints": ["head"]}) + "\n")
    with pytest.raises(PoseFormatError, match="field 'joints'"):
        Recording.load(path)


def test_clean_file_gives_no_warning(tmp_path):
    path = tmp_path / "p.jsonl"
    write_some(path, n=3)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert len(Recording.load(path)) == 3
