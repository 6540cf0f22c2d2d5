"""track / eval / bench / play, on a short studio take."""

import dataclasses
import json

import cv2
import numpy as np
import pytest

from app.cli import main
from mocap.model import Recording

FRAMES = 20


@pytest.fixture(scope="module")
def take(tmp_path_factory):
    from app.studio import Studio, write_take
    from mocap.model import Body, Rig

    out = tmp_path_factory.mktemp("take")
    with Studio(Rig.load("configs/studio.yaml"), Body.default(), program="kick", seed=2) as st:
        write_take(out, st, seconds=FRAMES / 15, progress=False)
    return out


@pytest.fixture(scope="module")
def tracked(take, tmp_path_factory):
    out = tmp_path_factory.mktemp("track") / "poses.jsonl"
    video = out.with_suffix(".mp4")
    assert main(["track", str(take), "--out", str(out), "--quiet",
                 "--debug-video", str(video)]) == 0
    return out, video


def test_track_writes_a_recording_and_a_debug_video(tracked):
    out, video = tracked
    rec = Recording.load(out)
    assert len(rec) == FRAMES and rec.fps == 15
    assert np.isfinite(rec.positions[:, 0]).all()  # the head every frame
    cap = cv2.VideoCapture(str(video))
    n = 0
    while cap.read()[0]:
        n += 1
    assert n == FRAMES


def test_eval_reports_every_landmark_and_the_ik_comparison(take, tracked, capsys):
    assert main(["eval", str(take), "--poses", str(tracked[0]), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["frames"] == FRAMES and len(res["landmarks"]) == 14
    head = res["landmarks"]["head"]
    assert head["median_mm"] < 50 and head["estimated"] == 1.0
    assert 0 <= head["under_50"] <= head["under_100"] <= 1
    assert set(res["limbs_vs_ik"]) == {"l_elbow", "r_elbow", "l_knee", "r_knee"}


def test_eval_without_truth_is_a_clear_error(take, tmp_path, capsys):
    import shutil

    bare = tmp_path / "bare"
    shutil.copytree(take, bare)
    (bare / "truth.jsonl").unlink()
    assert main(["eval", str(bare), "--json"]) == 1
    assert "no truth.jsonl" in capsys.readouterr().err


def test_bench_json_has_the_promised_fields(take, capsys):
    assert main(["bench", "--take", str(take), "--frames", "6", "--repeat", "1", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    for key in ("engine_ms", "engine_fps", "floor_ms", "stages_ms"):
        assert key in res
    assert res["engine_ms"] > res["floor_ms"] > 0
    assert set(res["stages_ms"]) >= {"silhouette", "contour", "features", "top", "fusion",
                                     "limbs"}


def test_play_with_video_files_as_cameras(take, tmp_path):
    from app.take import Take

    t = Take.open(take)
    cams = [dataclasses.replace(c, device=str(t.sources[c.name])) for c in t.rig]
    rig = type(t.rig)(tuple(cams), fps=t.rig.fps)
    rig.save(tmp_path / "rig.yaml")
    out = tmp_path / "live.jsonl"
    # no --body: the pose's second measures the person (the take's first second is
    # the initial pose); the files loop, as the session starts after it
    assert main(["play", "--rig", str(tmp_path / "rig.yaml"), "--background",
                 str(take / "background"), "--pose-seconds", "1", "--seconds", "1",
                 "--loop-files", "--record", str(out)]) == 0
    rec = Recording.load(out)
    assert 3 <= len(rec) <= 16
    assert np.isfinite(rec.positions[:, 0]).any()
    assert abs(rec.header["body_measured"]["height"] - t.body.height) < 0.02
