"""``kickcap play --studio --faults``: a live session on the virtual studio's cameras with
faults injected, end to end (real footage, real engine, real physics, the real clock),
and a recording that survives ``kill -9``."""

import json
import os
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import pytest

from app.cli import main
from app.live.faults import FAULT_TYPES
from mocap.model import Recording

ROOT = Path(__file__).resolve().parent.parent
ARGS = ["play", "--studio", "--faults", "all", "--seconds", "30", "--seed", "2"]


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    path = tmp_path_factory.mktemp("cache")
    old = os.environ.get("KICKCAP_CACHE")
    os.environ["KICKCAP_CACHE"] = str(path)
    yield path
    if old is None:
        os.environ.pop("KICKCAP_CACHE")
    else:
        os.environ["KICKCAP_CACHE"] = old


@pytest.fixture(scope="module")
def session(cache, tmp_path_factory):
    out = tmp_path_factory.mktemp("play") / "session.jsonl"
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main([*ARGS, "--record", str(out), "--json"]) == 0
    def strict(name):  # the summary is strict JSON: no NaN, no Infinity
        raise AssertionError(f"the summary holds {name}")

    return json.loads(buf.getvalue().strip().splitlines()[-1], parse_constant=strict), out


def test_every_injected_fault_is_reported_once_and_the_clock_holds(session):
    s, out = session
    for key in ("seconds", "slots", "frames", "dropped", "faults", "reacquire_frames_max",
                "rss_mb_first_minute", "rss_mb_end", "recording_lines"):
        assert key in s
    assert s["slots"] == 450 and s["frames"] + s["dropped"] == 450
    assert {f["type"] for f in s["injected"]} == set(FAULT_TYPES)
    assert s["missed"] == [], s["missed"]
    reported = {(e["type"], e["camera"], round(e["t"], 1)) for e in s["faults"]}
    assert len(reported) == len(s["faults"])  # once each
    assert any(e["type"] == "moved" and "recalibrate" in e["detail"] for e in s["faults"])
    assert s["reacquire_frames_max"] is not None and s["reacquire_frames_max"] <= 5
    assert s["torso_error_mm"]["median"] < 80.0
    assert s["rss_mb_end"] > 0 and s["rss_mb_first_minute"] is None  # a 30 s run


def test_the_recording_has_a_line_per_slot_and_eval_scores_it(session, capsys):
    s, out = session
    rec = Recording.load(out)
    assert [p.frame for p in rec.poses] == list(range(450))
    assert s["recording_lines"] == 451 == len(out.read_text().splitlines())
    gaps = [json.loads(line) for line in out.read_text().splitlines()[1:]]
    assert sum("gap" in g for g in gaps) == s["dropped"]
    truth = Recording.load(out.with_suffix(".truth.jsonl"))
    assert len(truth) == 450
    # no --body: the engine measured the actor (configs/body.yaml's 1.70 m person)
    # from the footage's first second, and the header says what it tracked with
    assert abs(rec.header["body_measured"]["height"] - 1.70) < 0.015
    assert abs(rec.header["body"]["height"] - rec.header["body_measured"]["height"]) < 1e-3
    assert main(["eval", "--truth", str(out.with_suffix(".truth.jsonl")), "--poses", str(out),
                 "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    away = sum(f["seconds"] for f in s["injected"] if f["type"] == "leave")
    assert abs(result["frames_out_of_view"] - away * 15) <= 2
    assert result["frames"] + result["frames_out_of_view"] == 450
    assert result["landmarks"]["torso"]["median_mm"] < 80.0


def test_kill_9_at_any_moment_leaves_a_readable_recording(session, cache, tmp_path):
    out = tmp_path / "killed.jsonl"
    env = {**os.environ, "KICKCAP_CACHE": str(cache), "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, "-m", "app.cli", *ARGS, "--record", str(out)],
                            cwd=ROOT, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            if out.exists() and out.read_text().count("\n") > 40:
                break
            time.sleep(0.05)
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a line cut short mid-write is allowed
        rec = Recording.load(out)
        truth = Recording.load(out.with_suffix(".truth.jsonl"))
    assert len(rec) >= 40
    assert [p.frame for p in rec.poses] == list(range(len(rec)))
    assert abs(len(truth) - len(rec)) <= 1
