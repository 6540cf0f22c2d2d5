"""Live capture with video files as devices (cv2.VideoCapture takes paths)."""

import dataclasses
import time

import cv2
import numpy as np

from app.live.capture import CameraSet
from mocap.model import Camera, Rig


def write_video(path, n, value, fps=15, size=(64, 48)):
    w = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, size)
    for i in range(n):
        w.write(np.full((size[1], size[0], 3), (value + 3 * i) % 256, np.uint8))
    w.release()


def test_grabbers_keep_the_newest_frame_and_report_a_stopped_camera(tmp_path):
    write_video(tmp_path / "a.mp4", 60, 10)
    write_video(tmp_path / "b.mp4", 3, 100)  # stops after 0.2 s
    cams = []
    for i, name in enumerate(["a", "b"]):
        c = Camera.look_at(name, "side", [3 * i - 1.5, -3, 1], [0, 0, 1], size=(64, 48),
                           fov_deg=60)
        cams.append(dataclasses.replace(c, device=str(tmp_path / f"{name}.mp4")))
    rig = Rig(tuple(cams))
    cs = CameraSet(rig, stale_after=0.3)
    try:
        cs.wait_first(timeout=5)
        frames, stopped = cs.latest()
        assert frames["a"] is not None and frames["a"].shape == (48, 64, 3)
        time.sleep(0.8)
        frames, stopped = cs.latest()
        assert stopped == ["b"] and frames["b"] is None and frames["a"] is not None
        assert cs.skew_ms and cs.skew_ms[0] < 200
    finally:
        cs.close()


def test_missing_device_field_is_named():
    c = Camera.look_at("h9", "side", [0, -3, 1], [0, 0, 1], fov_deg=60)
    try:
        CameraSet(Rig((c,)))
    except ValueError as err:
        assert "h9" in str(err) and "device" in str(err)
    else:
        raise AssertionError("expected a ValueError")
