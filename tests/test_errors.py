"""The command line tells the user's mistakes from kickcap's bugs.

An input error (a file, a field, an argument) is one line naming it, exit status 1,
no traceback; anything else is an internal error: one line saying so and where the
traceback was written, exit status 70.
"""

import cv2
import numpy as np
import yaml

import app.commands.eval as eval_command
from app.cli import main
from app.render.overlay import debug_picture, mosaic
from mocap.errors import InputError
from mocap.model import Rig
from mocap.model.body import BodyError
from mocap.model.pose import PoseFormatError
from mocap.model.rig import RigError


def test_every_loader_error_is_an_input_error():
    for err in (RigError, BodyError, PoseFormatError):
        assert issubclass(err, InputError) and issubclass(err, ValueError)


def test_an_input_error_is_one_line_without_a_traceback(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("KICKCAP_LOG_DIR", str(tmp_path / "logs"))
    rig = tmp_path / "rig.yaml"
    rig.write_text("fps: 15\ncameras: 3\n")
    take = tmp_path / "take"
    (take / "background").mkdir(parents=True)
    (take / "rig.yaml").write_text(rig.read_text())
    assert main(["eval", str(take), "--poses", str(tmp_path / "p.jsonl")]) == 1
    err = capsys.readouterr().err
    assert err.startswith("kickcap eval: error: ") and "rig.yaml" in err
    assert "Traceback" not in err and not (tmp_path / "logs").exists()


def test_a_bug_is_an_internal_error_with_its_traceback_in_a_log(tmp_path, capsys,
                                                                  monkeypatch):
    monkeypatch.setenv("KICKCAP_LOG_DIR", str(tmp_path / "logs"))

    def broken(args):  # a bug deep inside a command: a plain ValueError from numpy
        np.zeros((3, 2))[:] = np.ones((3, 3))

    monkeypatch.setattr(eval_command, "run", broken)
    assert main(["eval", "somewhere", "--poses", "p.jsonl"]) == 70
    err = capsys.readouterr().err
    assert "internal error (a bug in kickcap, not in your input): ValueError" in err
    logs = list((tmp_path / "logs").glob("kickcap-eval-*.log"))
    assert len(logs) == 1 and str(logs[0]) in err
    text = logs[0].read_text()
    assert "Traceback" in text and "in broken" in text and "kickcap eval somewhere" in text


def test_debug_pictures_of_cameras_8_px_apart_in_width(tmp_path, studio_rig_path):
    # the crash the issue reports: 1080- and 1088-wide portrait views in one rig
    frames = {"a": np.full((1920, 1080, 3), 60, np.uint8),
              "b": np.full((1920, 1088, 3), 120, np.uint8),
              "c": np.full((480, 640, 3), 200, np.uint8)}
    for order in (["a", "b", "c"], ["b", "a", "c"], ["c", "b", "a"]):
        pic = mosaic([frames[k] for k in order])
        assert pic.shape[1] == 1280 and pic.dtype == np.uint8

    class Diag:
        records, front, side, facing_deg, hand_mode, lost = {}, [], None, 0.0, "-", False

    pic = debug_picture(frames, Diag(), "caption")
    assert pic.shape[1] == 1280
    # and the whole command, on a studio take whose two views differ by 8 px
    rig = yaml.safe_load(studio_rig_path.read_text())
    for cam, w in zip(rig["cameras"][:2], (270, 278), strict=True):
        cam["size"] = [w, 480]
        cam["K"] = [[300.0, 0, w / 2 - 0.5], [0, 300.0, 239.5], [0, 0, 1]]
    (tmp_path / "rig.yaml").write_text(yaml.safe_dump(rig))
    Rig.load(tmp_path / "rig.yaml")
    assert main(["studio", "--rig", str(tmp_path / "rig.yaml"), "--seconds", "0.5",
                 "--out", str(tmp_path / "take"), "--quiet"]) == 0
    video = tmp_path / "debug.mp4"
    assert main(["track", str(tmp_path / "take"), "--out", str(tmp_path / "p.jsonl"),
                 "--debug-video", str(video), "--quiet"]) == 0
    cap = cv2.VideoCapture(str(video))
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == 8
