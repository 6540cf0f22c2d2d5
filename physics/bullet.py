"""The one place pybullet is imported.

pybullet's C extension prints "pybullet build time: ..." on the process's standard
output when it is imported; that would corrupt ``kickcap replay --json``. The import
here sends that line to standard error instead. Use ``from physics.bullet import pb``.
"""

from __future__ import annotations

import os
import sys


def _import_quietly():
    try:
        sys.stdout.flush()
        saved = os.dup(1)
    except (OSError, ValueError):  # no real fd 1 (an embedded interpreter): just import
        import pybullet

        return pybullet
    try:
        os.dup2(2, 1)
        import pybullet

        _flush_c_stdio()  # the line sits in C's stdout buffer: flush it while fd 1 is stderr
    finally:
        os.dup2(saved, 1)
        os.close(saved)
    return pybullet


def _flush_c_stdio() -> None:
    try:
        import ctypes

        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):
        pass


pb = _import_quietly()
