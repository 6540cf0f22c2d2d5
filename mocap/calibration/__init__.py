"""A rig from synchronised videos of a ChArUco board (``kickcap calibrate``): the board
and its detection (``board``), the graph of shared views and the first guess of every
camera's pose (``graph``), bundle adjustment (``bundle``), and the pipeline that runs
them (``calibrate``).
"""

from mocap.calibration.board import BoardDetector, BoardError, BoardSpec, diagnose
from mocap.calibration.calibrate import Calibration, CalibrationParams, calibrate
from mocap.calibration.graph import CalibrationError

__all__ = ["BoardDetector", "BoardError", "BoardSpec", "Calibration", "CalibrationError",
           "CalibrationParams", "calibrate", "diagnose"]
