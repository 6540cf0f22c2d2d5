"""The real window path under Xvfb (skipped, saying why, where Xvfb is not installed)."""

import os
import shutil
import subprocess
import time

import numpy as np
import pytest


@pytest.fixture
def display():
    xvfb = shutil.which("Xvfb")
    if xvfb is None:
        pytest.skip("Xvfb is not installed (make setup installs it where apt-get can)")
    num = 90 + os.getpid() % 50
    proc = subprocess.Popen([xvfb, f":{num}", "-screen", "0", "1280x800x24", "-nolisten", "tcp"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    old = os.environ.get("DISPLAY")
    os.environ["DISPLAY"] = f":{num}"
    try:
        for _ in range(50):
            if os.path.exists(f"/tmp/.X11-unix/X{num}"):
                break
            time.sleep(0.1)
        yield f":{num}"
    finally:
        proc.terminate()
        proc.wait(timeout=5)
        if old is None:
            os.environ.pop("DISPLAY", None)
        else:
            os.environ["DISPLAY"] = old


def test_window_shows_the_picture(display):
    from app.window import Window

    win = Window("test", size=(320, 240))
    try:
        pic = np.zeros((240, 320, 3), np.uint8)
        pic[:, :160] = (255, 0, 0)  # blue left half (BGR)
        pic[:, 160:] = (0, 0, 255)  # red right half
        win.show(pic)
        got = win.read()
        assert got.shape[:2] == (240, 320)
        assert got[120, 40, 0] > 200 and got[120, 40, 2] < 50
        assert got[120, 280, 2] > 200 and got[120, 280, 0] < 50
        assert not win.closed
    finally:
        win.close()
