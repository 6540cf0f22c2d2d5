"""kickcap matrix: its scoring on known errors, and one small run end to end (render,
cache, track, score, pictures)."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from app.cli import main
from app.matrix import POOLED, parse_varieties, score, table, worst
from mocap.model import JOINTS


def test_varieties_parse_and_bad_ones_are_refused():
    assert parse_varieties("1000-1003") == [1000, 1001, 1002, 1003]
    assert parse_varieties("1,2,7-8") == [1, 2, 7, 8]
    for bad in ("", "5-2", "a", "-3"):
        with pytest.raises(ValueError, match="--varieties"):
            parse_varieties(bad)


def test_score_on_known_errors():
    truth = np.zeros((20, 14, 3))
    est = truth.copy()
    est[:, :, 0] = 0.010  # every landmark 10 mm off ...
    est[:, JOINTS.index("l_hand"), 0] = 0.100  # ... the left hand 100 mm
    est[5, :, 0] = 0.500  # one bad frame
    est[:10, JOINTS.index("r_foot")] = np.nan  # the right foot lost half the time
    s = score(est, truth)
    assert s["landmarks"]["head"]["median_mm"] == 10.0
    assert s["landmarks"]["l_hand"]["median_mm"] == 100.0
    assert s["landmarks"]["r_foot"]["estimated"] == 0.5
    assert s["pooled_median_mm"] == 10.0 and len(POOLED) == 13 and "head" not in POOLED
    assert s["worst_frame"] == 5
    rows = [{"variety": 1, "motion": "walk", **s},
            {"variety": 2, "motion": "kick", **score(est * 2, truth)}]
    w = worst(rows)
    assert w["l_hand"]["variety"] == 2 and w["l_hand"]["median_mm"] == 200.0
    md = table(rows, "engine")
    assert "| 1 walk | 10 |" in md and "50%" in md  # the foot's share, under 95 %


def test_a_small_matrix_runs_end_to_end(tmp_path, capsys):
    out, cache = tmp_path / "m", tmp_path / "takes"
    args = ["matrix", "--varieties", "1003", "--motions", "walk", "--seconds", "1",
            "--out", str(out), "--cache", str(cache), "--pictures", "1", "--json"]
    assert main(args) == 0
    result = json.loads(capsys.readouterr().out)
    (take,) = result["takes"]
    assert take["variety"] == 1003 and take["motion"] == "walk"
    assert set(take["landmarks"]) == set(JOINTS)
    assert take["pooled_median_mm"] is not None and take["pooled_median_mm"] > 0
    for name in ("matrix.json", "matrix.md", "heatmap.png"):
        assert (out / name).exists(), name
    pic = cv2.imread(result["pictures"][0])
    assert pic is not None and pic.shape[1] == 1280
    rendered = cache / "v1003_walk_1s_seed0"
    assert (rendered / "variety.yaml").exists() and (rendered / "scene.yaml").exists()
    stamp = (rendered / "truth.jsonl").stat().st_mtime_ns
    assert main(args) == 0  # the second run takes the cached take
    assert (rendered / "truth.jsonl").stat().st_mtime_ns == stamp
    assert json.loads(capsys.readouterr().out)["takes"] == result["takes"]
    # the person measured instead of given: each length's error against the truth body
    assert main([*args[:-3], "--pictures", "0", "--body", "measure", "--json"]) == 0
    measured = json.loads(capsys.readouterr().out)
    body = measured["takes"][0]["body"]
    assert body["measured"] and abs(body["error_mm"]["height"]) < 20  # variety 1003: 1.595 m
    errors = measured["body_errors"]
    assert errors["not_measured"] == 0 and errors["height"]["within_20mm"] == 1.0


def test_unknown_motion_is_refused(capsys):
    assert main(["matrix", "--motions", "walk,moonwalk"]) == 1
    assert "--motions: unknown motion 'moonwalk'" in capsys.readouterr().err
