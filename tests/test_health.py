"""The per-camera health checks (mocap/views/health.py) and the faults injected into the
studio's footage (app/live/faults.py), on real studio renders."""

import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from app.live.faults import (
    FAULT_TYPES,
    FaultyCameras,
    away,
    light_gain,
    parse_faults,
    plan_faults,
    turn_map,
)
from app.live.monitor import CameraMonitor, message
from app.studio import Studio
from mocap.errors import InputError
from mocap.model import Body, Rig
from mocap.views.health import HealthParams, ViewHealth

STUDIO_RIG = Path(__file__).resolve().parent.parent / "configs" / "studio.yaml"


@pytest.fixture(scope="module")
def studio_frames():
    rig = Rig.load(STUDIO_RIG)
    with Studio(rig, Body.default(), program="walk", seed=5) as st:
        plates = st.backgrounds()
        frames = [st.render(k) for k in range(30, 70)]
        empty = st.render_empty(70)
    return rig, plates, frames, empty


def health(rig, plates, name="h2"):
    return ViewHealth(name, plates[name], float(rig[name].K[0, 0]))


def test_clean_frames_pass_untouched_and_nothing_is_reported(studio_frames):
    rig, plates, frames, empty = studio_frames
    views = {c.name: health(rig, plates, c.name) for c in rig}
    for k, fs in enumerate(frames + [empty]):
        for name, v in views.items():
            assert v.check(fs[name], k / 15) is fs[name]  # no copy, no change
    assert all(not v.episodes for v in views.values())


def test_bad_frames_are_left_out_and_reported_once_each(studio_frames):
    rig, plates, frames, _ = studio_frames
    v = health(rig, plates)
    good = frames[0]["h2"]
    h, w = good.shape[:2]
    rng = np.random.default_rng(0)
    bad = [np.zeros((h // 2, w // 2, 3), np.uint8), np.zeros((h, w, 3), np.uint8),
           rng.integers(0, 256, (h, w, 3), dtype=np.uint8), good[..., 0]]
    t = 0.0
    for img in bad:
        for _ in range(2):  # the same fault twice in a row: reported once
            assert v.check(img, t) is None
            t += 1 / 15
        assert v.check(frames[len(v.episodes)]["h2"], t) is not None
        t += 1 / 15
    details = [e.detail for e in v.episodes]
    assert [e.type for e in v.episodes] == ["corrupt"] * 4
    assert "(240, 320, 3)" in details[0] and "blank" in details[1]
    assert "noise" in details[2] and "(480, 640)" in details[3]
    assert all(e.until is not None for e in v.episodes)


def test_a_frozen_camera_is_left_out_after_three_equal_frames(studio_frames):
    rig, plates, frames, _ = studio_frames
    v = health(rig, plates)
    stuck = frames[5]["h2"].copy()
    got = [v.check(stuck, k / 15) for k in range(6)]
    assert [g is not None for g in got] == [True, True, False, False, False, False]
    assert [e.type for e in v.episodes] == ["freeze"]
    assert v.check(frames[6]["h2"], 0.5) is not None and v.episodes[0].until == 0.5


def test_missing_frames_are_a_drop_when_short_and_an_unplug_when_long(studio_frames):
    rig, plates, frames, _ = studio_frames
    v = health(rig, plates)
    seq = [frames[0]["h2"]] + [None] * 3 + [frames[1]["h2"]] + [None] * 20 + [frames[2]["h2"]]
    for k, img in enumerate(seq):
        v.check(img, k / 15)
    drop, unplug = v.episodes
    assert (drop.type, drop.detail, drop.t) == ("drop", "3 frames missing", 1 / 15)
    assert unplug.type == "unplug" and unplug.t == 5 / 15 and unplug.until == 25 / 15


def test_a_camera_turned_by_two_degrees_is_reported_moved(studio_frames):
    rig, plates, frames, _ = studio_frames
    for name in ("h0", "h3", "top"):
        v, still = health(rig, plates, name), health(rig, plates, name)
        mx, my = turn_map(rig[name], 2.0)
        for k, fs in enumerate(frames):
            v.check(cv2.remap(fs[name], mx, my, cv2.INTER_LINEAR), k / 15)
            still.check(fs[name], k / 15)
        assert v.moved is not None and not still.episodes
        prm = HealthParams()
        assert v.moved.t <= (prm.moved_checks + 1) * prm.check_every / 15
        deg = float(v.moved.detail.split("about ")[1].split(" deg")[0])
        assert 1.5 <= deg <= 2.6 and "recalibrate" in v.moved.detail
        assert v.check(frames[-1][name], 9.0) is None  # its calibration no longer holds


def test_a_change_of_light_is_scaled_back_and_reported(studio_frames):
    rig, plates, frames, _ = studio_frames
    mon = CameraMonitor(rig, plates)
    for gain in (1.0, 1.25, 0.75):
        lut = np.clip(np.arange(256) * gain + 0.5, 0, 255).astype(np.uint8)
        out = mon({n: cv2.LUT(img, lut) for n, img in frames[10].items()}, 1.0)
        for name, img in out.items():
            diff = np.abs(img.astype(float) - plates[name]).mean()
            raw = np.abs(cv2.LUT(frames[10][name], lut).astype(float) - plates[name]).mean()
            assert diff < (raw if gain != 1.0 else raw + 1e-9) or gain == 1.0
            assert diff < 12.0, (gain, name, diff)
        assert abs(mon.gain - gain) < 0.04
    assert [e.type for e in mon.all_episodes()] == ["light"]
    assert "light changed" in message(mon.all_episodes()[0])


def test_the_faults_of_any_run_of_a_minute_or_more_hold_every_type():
    names = ["h0", "h1", "h2", "top"]
    for seconds in (60.0, 61.0, 95.0, 600.0):
        faults = plan_faults(FAULT_TYPES, seconds, names, seed=3)
        assert [f.t for f in faults] == sorted(f.t for f in faults)
        assert all(5.0 <= f.t < seconds for f in faults)
        for m in range(int(seconds // 60)):
            inside = {f.type for f in faults if 60 * m <= f.t < 60 * (m + 1)}
            assert inside >= set(FAULT_TYPES) - {"bump"} and (m > 0 or "bump" in inside)
        assert sum(f.type == "bump" for f in faults) == 1
        kinds = {f.detail for f in faults if f.type == "corrupt"}
        assert kinds == {"size", "black", "noise"}
        peak = max(abs(light_gain(faults, t) - 1.0) for t in np.arange(0, seconds, 0.1))
        assert 0.28 <= peak <= 0.3
    assert plan_faults(FAULT_TYPES, 60.0, names, 3) == plan_faults(FAULT_TYPES, 60.0, names, 3)
    assert plan_faults(FAULT_TYPES, 60.0, names, 3) != plan_faults(FAULT_TYPES, 60.0, names, 4)
    assert parse_faults("all") == FAULT_TYPES and parse_faults(None) == ()
    assert parse_faults("drop, light") == ("drop", "light")
    with pytest.raises(InputError, match="--faults 'drop,fire'"):
        parse_faults("drop,fire")


def test_injected_faults_reach_the_frames_as_planned(studio_frames):
    rig, plates, frames, empty = studio_frames

    class InProcess:  # a source of frames with their truth: the studio, in-process
        def __init__(self, st):
            self.st = st

        def __call__(self, index):
            return self.st.render(index)

        @property
        def truth(self):
            return self.st.truth

    from app.live.faults import Fault

    faults = [Fault("freeze", "h1", 0.0, 0.3), Fault("leave", None, 0.2, 0.2),
              Fault("corrupt", "h3", 0.0, 0.1, "size"), Fault("bump", "h0", 0.0, math.inf,
                                                             amount=2.0),
              Fault("light", None, 0.0, 1.0, "step", 0.2), Fault("drop", "top", 0.05, 0.05)]
    got, truths = [], []
    with Studio(rig, Body.default(), program="walk", seed=5) as st:
        src = FaultyCameras(InProcess(st), rig, faults, seed=1)
        for k in range(6):
            got.append(src(k))
            truths.append(src.truth)
        plain = [st.render(k) for k in range(6)]
    assert got[0]["h1"] is got[4]["h1"] and got[5]["h1"] is not got[0]["h1"]  # frozen 0-4
    assert got[0]["h3"].shape == (240, 320, 3) and got[2]["h3"].shape == (480, 640, 3)
    assert got[1]["top"] is None and got[2]["top"] is not None
    assert away(faults) == [(0.2, 0.4)]  # the footage's business, not the delivery's
    for k in (0, 5):  # the light 20 % up, clipped at white
        ratio = np.mean(got[k]["h2"], dtype=float) / np.mean(plain[k]["h2"], dtype=float)
        assert 1.15 < ratio <= 1.2
    assert np.abs(got[1]["h0"].astype(float) - cv2.LUT(plain[1]["h0"], src._lut(1.2))).mean() > 5


def test_turn_map_is_the_turned_camera_exactly():
    rig = Rig.load(STUDIO_RIG)
    cam = rig["h2"]
    mx, my = turn_map(cam, 2.0)
    # a world point seen at pixel p by the turned camera is seen at (mx, my)[p] unturned
    rot, _ = cv2.Rodrigues(np.array([0.0, math.radians(2.0), 0.0]))
    pts = np.array([[0.3, 0.2, 1.0], [-0.2, 0.1, 1.2], [0.0, -0.3, 0.9]])
    turned, _ = cv2.projectPoints(pts @ rot.T, np.zeros(3), np.zeros(3), cam.K, cam.dist)
    plain, _ = cv2.projectPoints(pts, np.zeros(3), np.zeros(3), cam.K, cam.dist)
    for (u, v), want in zip(turned.reshape(-1, 2), plain.reshape(-1, 2), strict=True):
        iu, iv = int(round(u)), int(round(v))
        src = np.array([mx[iv, iu], my[iv, iu]])
        assert np.linalg.norm(src - want) < 1.5


def test_a_session_is_scored_per_fault_and_by_when_the_person_is_found_again():
    from app.live.faults import Fault, score_session
    from mocap.model import J

    slots = 60
    truth = np.zeros((slots, 14, 3))
    truth[20:30] = np.nan  # out of view from 20 to 29
    est = truth + 0.01
    est[30:33] = np.nan  # not found for three frames after coming back
    est[40, J["torso"]] += 0.5  # one frame off by half a metre, during a freeze
    faults = [Fault("leave", None, 20 / 15, 10 / 15), Fault("freeze", "h1", 39.5 / 15, 2 / 15)]
    s = score_session(est, truth, 15.0, faults)
    assert s["reacquire"] == [{"t": 2.0, "frames": 3}] and s["reacquire_frames_max"] == 3
    assert s["during"]["leave"]["frames"] == 0
    off = [np.linalg.norm([0.51] * 3), np.linalg.norm([0.01] * 3)]
    assert s["during"]["freeze"] == {"frames": 2, "found": 0.5,
                                     "torso_median_mm": round(1000 * float(np.median(off)), 1)}
    assert s["during"]["none"]["frames"] == 48 and s["during"]["none"]["found"] == round(45 / 48, 3)
    assert s["torso_error_mm"]["estimated"] == round(47 / 50, 3)
