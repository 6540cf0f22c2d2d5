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
    cap = cv2.VideoCapture(str(out / "demo.mp4"))
    n = 0
    while cap.read()[0]:
        n += 1
    assert n == 30
    assert cv2.imread(str(out / "demo.png")) is not None
    assert "kickcap demo: 30 frames processed" in capsys.readouterr().out
