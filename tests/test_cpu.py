"""CpuUse: the CPU time of this process and its children over a stretch of wall time."""

import subprocess
import sys

import pytest

from app.live.cpu import CpuUse

SPIN = """
import sys, time
while time.process_time() < 0.4:
    pass
print("spun", flush=True)
sys.stdin.readline()
"""


def test_a_child_that_spins_is_counted():
    use = CpuUse()
    use.start()
    child = subprocess.Popen([sys.executable, "-c", SPIN], stdin=subprocess.PIPE,
                             stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline().strip() == "spun"  # 0.4 s of its own CPU used
        got = use.stop()
    finally:
        child.communicate("\n", timeout=30)
    assert got["child_processes"] * got["seconds"] >= 0.3  # (figures rounded to 0.01)
    assert got["available"] >= 1
    assert got["cores"] >= got["child_processes"]


def test_stop_before_start_is_an_error():
    with pytest.raises(RuntimeError, match="before start"):
        CpuUse().stop()
