"""BVH export of a retargeted recording (Biovision hierarchy; what Blender imports).

**Conventions** (:class:`Convention`; ``kickcap export --forward --units --rest``):

- *forward* ``+z`` (the default, as CMU and Mixamo files): the rest pose faces +Z,
  Y up, the subject's left along +X; a kickcap vector ``(x, y, z)`` (world Z up) is
  written ``(-x, z, y)``. Blender's importer with its defaults (forward -Z, up Y)
  then shows the avatar facing the front view; kickcap's world comes in turned half
  round about the vertical. ``-z``: ``(x, z, -y)``, the rest pose facing -Z, and
  Blender's defaults map it back to kickcap's world identically.
- *units* ``cm`` (the default, as most BVH tools assume) or ``m``: offsets and the
  root position scaled by 100 or 1 (Blender: import with Scale 0.01 for ``cm``).
- *rest* ``t`` (the default) or ``a``: the rest pose (all channels zero) is the
  retargeting skeleton's T-pose (:mod:`mocap.puppet.retarget`), or the A-pose with the
  arms 45 degrees down; the motion is the same either way.

A rotation ``R`` between kickcap frames is written ``AXES @ R @ AXES.T``; with an
A-pose rest, bone ``b``'s local rotation becomes ``C_parent @ R @ C_b.T`` where ``C``
is each bone's rest rotation in the A-pose (the arms' 45 degrees, identity elsewhere),
and each offset ``C_parent @ offset``.

**File.** ``HIERARCHY``: ``ROOT Hips`` with ``OFFSET 0 0 0`` and 6 channels
``Xposition Yposition Zposition Zrotation Xrotation Yrotation`` (the position channels
hold the Hips joint's absolute position), every other bone a ``JOINT`` with 3
rotation channels in the same order, offsets from the body's dimensions, ``End Site``
at the head top, hand tips and toe tips. ``MOTION``: one line per frame, Euler angles
in degrees, intrinsic Z then X then Y (``R = Rz @ Rx @ Ry``), unwrapped over time.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from mocap.errors import InputError
from mocap.puppet import BONES, PARENT, Motion, Skeleton
from mocap.puppet.retarget import B

AXES_MINUS_Z = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
"""kickcap (Z up) -> BVH facing -Z: ``(x, y, z) -> (x, z, -y)``; a proper rotation."""
AXES_PLUS_Z = np.array([[-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]])
"""kickcap (Z up) -> BVH facing +Z: ``(x, y, z) -> (-x, z, y)``; a proper rotation."""
AXES = AXES_MINUS_Z  # the original files' (kept for readers of this module)
EULER = "ZXY"
ROT_CHANNELS = "Zrotation Xrotation Yrotation"
A_POSE_DEG = 45.0
FORWARDS = {"+z": AXES_PLUS_Z, "-z": AXES_MINUS_Z}
UNITS = {"m": 1.0, "cm": 100.0}
RESTS = ("t", "a")


@dataclass(frozen=True)
class Convention:
    """How the file's axes, units and rest pose are laid out (see the module text)."""

    forward: str = "+z"
    units: str = "cm"
    rest: str = "t"

    def __post_init__(self) -> None:
        for name, value, allowed in (("forward", self.forward, FORWARDS),
                                     ("units", self.units, UNITS), ("rest", self.rest, RESTS)):
            if value not in allowed:
                raise InputError(f"BVH export: --{name} {value!r}: expected one of "
                                 f"{', '.join(allowed)}")

    @property
    def axes(self) -> np.ndarray:
        return FORWARDS[self.forward]

    @property
    def scale(self) -> float:
        return UNITS[self.units]

    def rest_rotations(self) -> np.ndarray:
        """(19, 3, 3): each bone's rest rotation (body frame) in this rest pose."""
        C = np.tile(np.eye(3), (len(BONES), 1, 1))
        if self.rest == "a":
            for side, sign in (("Left", -1.0), ("Right", 1.0)):
                R = Rotation.from_euler("y", sign * A_POSE_DEG, degrees=True).as_matrix()
                for part in ("UpperArm", "LowerArm", "Hand"):
                    C[B[f"{side}{part}"]] = R
        return C


def _children() -> list[list[int]]:
    kids: list[list[int]] = [[] for _ in BONES]
    for b, p in enumerate(PARENT):
        if p >= 0:
            kids[p].append(b)
    return kids


def _fmt(v: np.ndarray) -> str:
    return " ".join(f"{x:.6f}" for x in np.round(v, 6) + 0.0)  # + 0.0: no "-0.000000"


def hierarchy(skeleton: Skeleton, conv: Convention | None = None) -> list[str]:
    """The ``HIERARCHY`` section's lines for ``skeleton`` in convention ``conv``."""
    conv = conv or Convention()
    kids = _children()
    C = conv.rest_rotations()
    M = conv.scale * conv.axes
    lines = ["HIERARCHY"]

    def joint(b: int, depth: int) -> None:
        pad = "\t" * depth
        name = BONES[b]
        if b == 0:
            lines.append(f"ROOT {name}")
            chans = f"CHANNELS 6 Xposition Yposition Zposition {ROT_CHANNELS}"
            offset = np.zeros(3)
        else:
            lines.append(f"{pad}JOINT {name}")
            chans = f"CHANNELS 3 {ROT_CHANNELS}"
            offset = M @ C[PARENT[b]] @ skeleton.offsets[b]
        lines.append(f"{pad}{{")
        lines.append(f"{pad}\tOFFSET {_fmt(offset)}")
        lines.append(f"{pad}\t{chans}")
        for c in kids[b]:
            joint(c, depth + 1)
        if name in skeleton.ends:
            end = M @ C[b] @ skeleton.ends[name]
            lines.extend([f"{pad}\tEnd Site", f"{pad}\t{{",
                          f"{pad}\t\tOFFSET {_fmt(end)}", f"{pad}\t}}"])
        lines.append(f"{pad}}}")

    joint(0, 0)
    return lines


def channel_values(motion: Motion, conv: Convention | None = None) -> np.ndarray:
    """(F, 3 + 3 * 19) float64: per frame the root position (the file's units and axes)
    then each bone's Z, X, Y Euler angles (degrees), in
    :data:`~mocap.puppet.retarget.BONES` order."""
    conv = conv or Convention()
    F, nb = motion.local.shape[:2]
    C = conv.rest_rotations()
    Cp = C[[max(p, 0) for p in PARENT]]
    Cp[0] = np.eye(3)
    local = Cp @ motion.local @ np.swapaxes(C, -1, -2)
    R = conv.axes @ local.reshape(-1, 3, 3) @ conv.axes.T
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # gimbal lock: still the same matrix
        eul = Rotation.from_matrix(R).as_euler(EULER).reshape(F, nb, 3)
    eul = np.degrees(np.unwrap(eul, axis=0))
    pos = conv.scale * motion.root @ conv.axes.T
    return np.concatenate([pos, eul.reshape(F, nb * 3)], axis=1)


def bvh_text(skeleton: Skeleton, motion: Motion, fps: float,
             conv: Convention | None = None) -> str:
    """The whole BVH file for ``motion`` played at ``fps`` frames per second."""
    if not fps > 0:
        raise ValueError(f"BVH export: fps must be positive, got {fps!r}")
    values = channel_values(motion, conv)
    if not np.all(np.isfinite(values)):
        raise ValueError("BVH export: non-finite channel values (retargeting bug)")
    lines = hierarchy(skeleton, conv)
    lines += ["MOTION", f"Frames: {len(values)}", f"Frame Time: {1.0 / fps:.8f}"]
    lines += [_fmt(row) for row in values]
    return "\n".join(lines) + "\n"


def write_bvh(path: str | Path, skeleton: Skeleton, motion: Motion, fps: float,
              conv: Convention | None = None) -> Path:
    """Write :func:`bvh_text` to ``path`` (its folder is created); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(bvh_text(skeleton, motion, fps, conv), encoding="ascii")
    return path


def frame_indices(times: np.ndarray, fps: float) -> np.ndarray:
    """Sample-and-hold a recording onto a fixed-rate grid.

    Args:
        times: (F,) float64 seconds, increasing (a recording's frame times).
        fps: the grid's rate; the grid starts at ``times[0]`` and ends at ``times[-1]``.
    Returns:
        (K,) int: for each grid time, the index of the last frame at or before it.
    """
    times = np.asarray(times, dtype=np.float64)
    if len(times) == 0:
        return np.zeros(0, dtype=int)
    tol = 1e-3  # of a frame: recordings keep times to the microsecond
    n = int(np.floor((times[-1] - times[0]) * fps + tol)) + 1
    grid = times[0] + np.arange(n) / fps
    return np.searchsorted(times, grid + tol / fps, side="right") - 1


def resample(times: np.ndarray, positions: np.ndarray, confidence: np.ndarray, fps: float
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A recording onto a fixed-rate grid by linear interpolation between the two frames
    around each grid time (a landmark unknown in either is unknown; its confidence the
    lower of the two). The grid runs from ``times[0]`` to ``times[-1]``.

    Args:
        times: (F,) float64 seconds, increasing.
        positions: (F, 14, 3) float64 metres; confidence: (F, 14).
    Returns:
        grid times (K,), positions (K, 14, 3), confidences (K, 14).
    """
    times = np.asarray(times, dtype=np.float64)
    tol = 1e-3
    n = int(np.floor((times[-1] - times[0]) * fps + tol)) + 1
    grid = times[0] + np.arange(n) / fps
    hi = np.clip(np.searchsorted(times, grid - tol / fps, side="left"), 0, len(times) - 1)
    lo = np.clip(hi - 1, 0, len(times) - 1)
    span = times[hi] - times[lo]
    w = np.where(span > 0, (grid - times[lo]) / np.where(span > 0, span, 1.0), 1.0)
    w = np.clip(w, 0.0, 1.0)
    on = np.abs(times[hi] - grid) <= tol / fps  # on a frame: that frame as it is
    w3 = w[:, None, None]
    between = (1.0 - w3) * positions[lo] + w3 * positions[hi]
    pos = np.where(on[:, None, None], positions[hi], between)
    conf = np.where(on[:, None], confidence[hi], np.minimum(confidence[lo], confidence[hi]))
    conf = np.where(np.all(np.isfinite(pos), axis=-1), conf, 0.0)
    return grid, pos, conf
