"""The ChArUco board: spec files, ``kickcap board``, detection and the diagnosis of a
spec that does not match the printed board (real OpenCV detection throughout)."""

from __future__ import annotations

import struct

import cv2
import numpy as np
import pytest

from app.cli import main
from mocap.calibration import BoardDetector, BoardError, BoardSpec, diagnose

SPEC = BoardSpec(squares=(7, 5), square=0.16, marker=0.12, dictionary="DICT_4X4_50")


def flat_view(spec: BoardSpec, px: int = 60, size=(640, 480)) -> np.ndarray:
    """The board drawn fronto-parallel on a grey (H, W, 3) uint8 BGR image."""
    board = spec.image(px, px // 3)
    img = np.full((size[1], size[0]), 128, np.uint8)
    y0, x0 = (size[1] - board.shape[0]) // 2, (size[0] - board.shape[1]) // 2
    img[y0:y0 + board.shape[0], x0:x0 + board.shape[1]] = board
    return cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)


def test_default_spec_loads_and_round_trips(tmp_path):
    spec = BoardSpec.load("configs/board.yaml")
    assert spec == SPEC
    assert spec.size_m == pytest.approx((1.12, 0.80))
    spec.save(tmp_path / "b.yaml", comment="a comment")
    assert BoardSpec.load(tmp_path / "b.yaml") == spec
    assert spec.corners.shape == (24, 3) and spec.corners[0].tolist() == [0.16, 0.16, 0.0]
    # the corner ids OpenCV uses are the rows of spec.corners
    np.testing.assert_allclose(spec.board().getChessboardCorners(), spec.corners, atol=1e-6)


@pytest.mark.parametrize(("change", "field"), [
    ({"marker": 0.2}, "marker"),
    ({"dictionary": "DICT_9X9"}, "dictionary"),
    ({"squares": [7]}, "squares"),
    ({"square": "big"}, "square"),
    ({"squares": [12, 10]}, "dictionary"),  # 60 markers do not fit DICT_4X4_50
])
def test_bad_spec_names_file_and_field(tmp_path, change, field):
    import yaml

    path = tmp_path / "board.yaml"
    path.write_text(yaml.safe_dump(SPEC.to_dict() | change))
    with pytest.raises(BoardError, match=rf"{path}: field '{field}'"):
        BoardSpec.load(path)


def test_missing_field_and_file(tmp_path):
    (tmp_path / "b.yaml").write_text("squares: [7, 5]\nsquare: 0.1\n")
    with pytest.raises(BoardError, match="field 'marker': missing"):
        BoardSpec.load(tmp_path / "b.yaml")
    with pytest.raises(BoardError, match="cannot read board spec"):
        BoardSpec.load(tmp_path / "nope.yaml")


def test_board_command_writes_a_detectable_print(tmp_path, capsys):
    out = tmp_path / "print" / "board.png"
    assert main(["board", "--out", str(out), "--dpi", "50"]) == 0
    text = capsys.readouterr().out
    assert "A0" in text and "160 mm" in text
    spec = BoardSpec.load(out.with_suffix(".yaml"))
    assert spec == SPEC
    raw = out.read_bytes()
    i = raw.index(b"pHYs")
    ppm_x, ppm_y, unit = struct.unpack(">IIB", raw[i + 4:i + 13])
    assert unit == 1 and ppm_x == ppm_y == round(50 / 0.0254)
    img = cv2.imread(str(out), cv2.IMREAD_GRAYSCALE)
    assert img is not None
    # 160 mm squares at 50 dpi: 315 px a square; size = squares + two 15 mm margins
    assert img.shape[1] == 7 * 315 + 2 * 30
    small = cv2.resize(img, None, fx=0.3, fy=0.3, interpolation=cv2.INTER_AREA)
    det = BoardDetector(spec).detect(small)
    assert det is not None and len(det) == 24


def test_board_command_overrides(tmp_path, capsys):
    out = tmp_path / "small.png"
    assert main(["board", "--out", str(out), "--squares", "5x4", "--square", "0.04",
                 "--marker", "0.03", "--dictionary", "DICT_5X5_50", "--dpi", "100"]) == 0
    spec = BoardSpec.load(tmp_path / "small.yaml")
    assert spec.squares == (5, 4) and spec.dictionary == "DICT_5X5_50"
    assert "A4" in capsys.readouterr().out
    assert main(["board", "--out", str(out), "--squares", "five"]) == 1
    assert "--squares: expected COLSxROWS" in capsys.readouterr().err


def test_detection_is_subpixel_on_a_flat_view():
    img = flat_view(SPEC)
    det = BoardDetector(SPEC).detect(img)
    assert det is not None and len(det) == 24 and det.ids.tolist() == list(range(24))
    # truth: corner (i, j) of the drawn board at (x0 + 60 (i + 1) - 0.5, ...)
    board = SPEC.image(60, 20)
    x0, y0 = (640 - board.shape[1]) // 2 + 20, (480 - board.shape[0]) // 2 + 20
    truth = SPEC.corners[:, :2] / SPEC.square * 60 + [x0 - 0.5, y0 - 0.5]
    assert np.abs(det.corners - truth).max() < 0.1


@pytest.mark.parametrize(("spec", "hint"), [
    (BoardSpec((7, 5), 0.16, 0.12, "DICT_5X5_50"), "the images show DICT_4X4_* markers"),
    (BoardSpec((6, 5), 0.16, 0.12, "DICT_4X4_50"), "a 6x5 board has only ids 0-14"),
    (BoardSpec((5, 7), 0.16, 0.12, "DICT_4X4_50"), "'squares: [7, 5]' (columns and rows"),
])
def test_diagnose_a_spec_that_does_not_match_the_print(spec, hint):
    img = flat_view(SPEC)
    assert BoardDetector(spec).detect(img) is None
    assert hint in diagnose([img], spec)


def test_diagnose_no_board():
    grey = np.full((480, 640, 3), 128, np.uint8)
    assert "no ArUco markers found in 1 frames" in diagnose([grey], SPEC)


def test_calibrate_with_wrong_dictionary_names_camera_and_fix(tmp_path, capsys):
    for cam in ("left", "right"):
        (tmp_path / "calib" / cam).mkdir(parents=True)
        for k in range(3):
            cv2.imwrite(str(tmp_path / "calib" / cam / f"{k:06d}.png"), flat_view(SPEC))
    wrong = BoardSpec((7, 5), 0.16, 0.12, "DICT_6X6_50")
    wrong.save(tmp_path / "board.yaml")
    rc = main(["calibrate", str(tmp_path / "calib"), "--board", str(tmp_path / "board.yaml"),
               "--out", str(tmp_path / "rig.yaml"), "--quiet"])
    err = capsys.readouterr().err
    assert rc == 1
    assert "camera 'left': the board of" in err and "(nor in cameras ['right'])" in err
    assert "DICT_4X4_* markers" in err and "set 'dictionary'" in err


def test_calibrate_input_errors(tmp_path, capsys):
    SPEC.save(tmp_path / "board.yaml")
    args = ["--board", str(tmp_path / "board.yaml"), "--out", str(tmp_path / "r.yaml")]
    assert main(["calibrate", str(tmp_path / "missing"), *args]) == 1
    assert "not a folder" in capsys.readouterr().err
    (tmp_path / "empty").mkdir()
    assert main(["calibrate", str(tmp_path / "empty"), *args]) == 1
    assert "no cameras found" in capsys.readouterr().err
    (tmp_path / "c" / "a").mkdir(parents=True)
    cv2.imwrite(str(tmp_path / "c" / "a" / "000000.png"), flat_view(SPEC))
    assert main(["calibrate", str(tmp_path / "c"), *args, "--roles", "a=front"]) == 1
    assert "--roles: expected name=side or name=top" in capsys.readouterr().err
