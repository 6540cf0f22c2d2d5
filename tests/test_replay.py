"""``kickcap replay``: deterministic output, and damaged recordings handled in the open."""

import json
import subprocess
import sys

import cv2
import numpy as np
import pytest
from test_physics_synth import kick_pose, poses, write

from app.cli import main
from mocap.model import Body, J, Recording
from physics.replay import replay, resample

KICK = "assets/recordings/kick_synthetic.jsonl"


def cli_json(*args) -> bytes:
    out = subprocess.run([sys.executable, "-m", "app", "replay", *args, "--json"],
                         capture_output=True, check=True)
    return out.stdout


def test_two_replays_give_byte_identical_json():
    a, b = cli_json(KICK), cli_json(KICK)
    assert a == b
    doc = json.loads(a)
    assert set(doc) == {"events", "summary", "warnings"}
    kick = doc["events"][0]
    assert kick["type"] == "kick" and set(kick) >= {"t", "bone", "foot_speed", "ball_velocity"}
    assert len(kick["ball_velocity"]) == 3
    s = doc["summary"]
    assert s["goal"] is True and s["max_ball_speed"] > 15 and len(s["landing"]) == 2
    assert [e["t"] for e in doc["events"]] == sorted(e["t"] for e in doc["events"])


def test_a_nan_foot_is_replayed_without_it_and_reported(tmp_path):
    rec = Recording.load(KICK)
    for p in rec.poses[18:22]:  # the kicking foot lost around the contact (frame 20)
        p.positions[J["r_foot"]] = np.nan
    path = tmp_path / "nan.jsonl"
    rec.save(path)
    res = replay(Recording.load(path))
    assert not res.kicks()  # the foot's bones did not collide
    assert any("r_foot unknown in frames 18-21" in w for w in res.warnings)


def test_a_truncated_last_line_replays_the_rest_with_a_warning(tmp_path, capsys):
    text = open(KICK).read()
    path = tmp_path / "cut.jsonl"
    path.write_text(text[: len(text) - 40])  # the last line cut short, no newline
    assert main(["replay", str(path), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["summary"]["frames"] == 59
    assert any("truncated last line" in w for w in doc["warnings"])
    assert doc["summary"]["goal"] is True


def test_a_wrong_header_fails_with_a_clear_message(tmp_path, capsys):
    lines = open(KICK).read().splitlines()
    lines[0] = lines[0].replace('"fps": 15', '"fps": 0')
    path = tmp_path / "bad.jsonl"
    path.write_text("\n".join(lines) + "\n")
    assert main(["replay", str(path)]) == 1
    err = capsys.readouterr().err
    assert "kickcap replay: error:" in err and "bad.jsonl: line 1: field 'fps'" in err
    path.write_text('{"format": "something else"}\n')
    assert main(["replay", str(path)]) == 1
    assert "not a kickcap pose recording" in capsys.readouterr().err
    path.write_text(lines[0].replace('"fps": 0', '"fps": 15') + "\n")
    assert main(["replay", str(path)]) == 1
    assert "no frames to replay" in capsys.readouterr().err


def test_bad_ball_argument_is_a_clear_error(capsys):
    assert main(["replay", KICK, "--ball", "0.1;0.2"]) == 1
    assert "--ball: expected X,Y" in capsys.readouterr().err


def test_a_30fps_recording_is_resampled_and_still_scores(tmp_path):
    path = write(tmp_path / "k30.jsonl", poses(kick_pose, 4.0, Body.default(), fps=30), fps=30)
    rec = Recording.load(path)
    res = replay(rec)
    assert any("resampled from 30 fps" in w for w in res.warnings)
    assert len(res.kicks()) == 1 and res.summary["goal"]
    ps, changed = resample(rec, 1 / 15)
    assert changed and len(ps) == 60 and ps[3].t == pytest.approx(0.2)


def test_the_15fps_golden_is_used_frame_for_frame():
    rec = Recording.load(KICK)
    ps, changed = resample(rec, 1 / 15)
    assert not changed and len(ps) == len(rec)
    assert np.array_equal(ps[20].positions, rec.poses[20].positions)


def test_video_is_written_frame_by_frame(tmp_path, capsys):
    out = tmp_path / "replay.mp4"
    assert main(["replay", KICK, "--video", str(out), "--video-size", "320x180"]) == 0
    assert "video:" in capsys.readouterr().out
    cap = cv2.VideoCapture(str(out))
    n = 0
    while cap.read()[0]:
        n += 1
    assert n == 60


def test_timing_is_opt_in_and_kept_apart(capsys):
    assert main(["replay", KICK, "--json", "--timing"]) == 0
    doc = json.loads(capsys.readouterr().out)
    t = doc.pop("timing")
    assert set(doc) == {"events", "summary", "warnings"}
    assert t["physics_s"] > 0 and t["duration_s"] == 4.0
    assert t["realtime_factor"] == pytest.approx(4.0 / t["physics_s"], rel=0.01)
    assert t["command_s"] >= t["physics_s"]
    kick = doc["events"][0]
    assert kick["foot_point"] == "instep" and len(kick["bone_point"]) == 3


def test_the_body_in_the_recordings_header_drives_the_avatar(tmp_path):
    """A recording that names its body (kickcap track writes it) is replayed with it;
    --body still overrides; a bad one is an error that names the header field."""
    from mocap.errors import InputError
    from physics.replay import replay_file

    tall = Body.default().scaled(1.9)
    lines = open(KICK).read().splitlines()
    header = json.loads(lines[0])
    path = tmp_path / "named.jsonl"
    path.write_text("\n".join([json.dumps({**header, "body": tall.to_dict()}), *lines[1:]]) + "\n")
    got = replay_file(path).to_json()
    assert got == replay(Recording.load(KICK), body=tall).to_json()
    assert replay_file(path, body=Body.default()).to_json() == replay_file(KICK).to_json()
    path.write_text("\n".join([json.dumps({**header, "body": {"height": "tall"}}),
                               *lines[1:]]) + "\n")
    with pytest.raises(InputError, match="header field 'body'"):
        replay_file(path)
