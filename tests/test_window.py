"""The real window path under Xvfb (skipped, saying why, where Xvfb is not installed)."""

import os
import shutil
import subprocess
import sys
import time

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


WINDOW_SCRIPT = """
import numpy as np
from app.render.window import Window

win = Window("test", size=(320, 240))
pic = np.zeros((240, 320, 3), np.uint8)
pic[:, :160] = (255, 0, 0)  # blue left half (BGR)
pic[:, 160:] = (0, 0, 255)  # red right half
win.show(pic)
got = win.read()
print(got.shape[0], got.shape[1], *got[120, 40], *got[120, 280], int(win.closed))
win.close()
"""


def test_window_shows_the_picture(display):
    # its own process: a GLX window and the EGL contexts of the other tests do not
    # share a process well in Mesa (and a real run opens only the one or the other)
    out = subprocess.run([sys.executable, "-c", WINDOW_SCRIPT], capture_output=True,
                         text=True, timeout=60, env={**os.environ, "DISPLAY": display})
    assert out.returncode == 0, out.stderr
    h, w, b1, g1, r1, b2, g2, r2, closed = (int(v) for v in out.stdout.split()[-9:])
    assert (h, w) == (240, 320)
    assert b1 > 200 and r1 < 50 and r2 > 200 and b2 < 50
    assert closed == 0
