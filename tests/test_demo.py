"""kickcap demo end to end, short and offline (every frame processed): the studio in its
own process, the engine, the physics, the picture, the video and the summary."""

import json

import cv2

from app.cli import main


def test_short_demo_writes_its_outputs(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["demo", "--seconds", "2", "--offline", "--program", "kick",
                 "--out", str(out)]) == 0
    summary = json.loads((out / "demo.json").read_text())
    assert summary["frames"] == 30 and summary["dropped"] == 0
    for key in ("fps", "frame_ms_mean", "frame_ms_p95", "stages_ms", "kicks",
                "engine_error"):
        assert key in summary
    assert set(summary["stages_ms"]) == {"capture", "engine", "physics", "render", "outputs"}
    assert summary["engine_error"]["head"]["median_mm"] < 50
    cpu = summary["cpu"]  # the engine's and the picture's processes are children
    assert cpu["child_processes"] > 0 and cpu["loop_process"] > 0
    assert abs(cpu["cores"] - cpu["loop_process"] - cpu["child_processes"]) <= 0.011
    assert summary["pictures_repeated"] == 0  # offline: every frame drawn
    cap = cv2.VideoCapture(str(out / "demo.mp4"))
    n = 0
    while cap.read()[0]:
        n += 1
    assert n == 30
    assert cv2.imread(str(out / "demo.png")) is not None
    assert "kickcap demo: 30 frames processed" in capsys.readouterr().out


def test_a_soccer_demo_lays_the_ball_and_reports_each_shot(tmp_path):
    """The default kind of program, short: the ball is laid for the strike, and the
    summary says what became of it (the picture made in its own process)."""
    out = tmp_path / "out"
    assert main(["demo", "--seconds", "4", "--offline", "--program", "drive@0.9",
                 "--out", str(out)]) == 0
    summary = json.loads((out / "demo.json").read_text())
    assert summary["frames"] == 60 and summary["balls_laid"] == 1
    assert len(summary["shots"]) == len(summary["kicks"])
    for shot in summary["shots"]:
        assert {"t", "bone", "ball_speed", "foot_speed", "ratio", "goal"} <= set(shot)
        assert shot["ratio"] == round(shot["ball_speed"] / shot["foot_speed"], 3)
    assert summary["goals"] == sum(s["goal"] for s in summary["shots"])
    cap = cv2.VideoCapture(str(out / "demo.mp4"))
    n = 0
    while cap.read()[0]:
        n += 1
    assert n == 60


def test_the_engine_a_slot_ahead_gives_the_same_poses(tmp_path):
    """--ahead (the default: the analysis process segments slot k while this one fuses
    k-1) only delays each pose by a slot; offline the poses equal one-at-a-time's."""
    got = {}
    for flag in ("--ahead", "--no-ahead"):
        out = tmp_path / flag
        assert main(["demo", "--seconds", "1", "--offline", "--program", "kick",
                     "--out", str(out), flag, "--picture-here"]) == 0
        lines = (out / "demo_poses.jsonl").read_text().splitlines()
        got[flag] = [json.loads(x) for x in lines[1:]]
    assert len(got["--ahead"]) == 15
    assert got["--ahead"] == got["--no-ahead"]
