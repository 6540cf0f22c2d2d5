"""The engine that runs a frame set through the steps, frame after frame
(``engine``: :class:`Engine`, the pose state and the fusion's order), its settings
(``params``: :class:`EngineParams`, the one place its defaults live), and where each
camera's analysis runs: this process and its threads, a child process, or a frame set
ahead over a sequence (``analysis``, ``workers``).
"""

from mocap.engine.engine import Engine
from mocap.engine.params import LIMB_METHODS, TRUNK_METHODS, EngineParams
from mocap.engine.records import Diagnostics

__all__ = ["LIMB_METHODS", "TRUNK_METHODS", "Diagnostics", "Engine", "EngineParams"]
