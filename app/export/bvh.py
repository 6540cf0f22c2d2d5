"""BVH export of a retargeted recording (Biovision hierarchy; what Blender imports).

**Axes.** BVH here is Y up, right-handed, metres (Blender's importer default:
forward -Z, up Y, scale 1). A kickcap vector (x, y, z) (world Z up) is written as
``(x, z, -y)`` (:data:`AXES`), and a rotation ``R`` as ``AXES @ R @ AXES.T``. With the
importer's defaults Blender maps that back to its own Z-up world identically, so the
motion lands where kickcap measured it. The rest pose is the retargeting skeleton's
T-pose (:mod:`mocap.puppet.retarget`), facing -Z in the file.

**File.** ``HIERARCHY``: ``ROOT Hips`` with ``OFFSET 0 0 0`` and 6 channels
``Xposition Yposition Zposition Zrotation Xrotation Yrotation`` (the position channels
hold the Hips joint's absolute position), every other bone a ``JOINT`` with 3
rotation channels in the same order, offsets from the body's dimensions, ``End Site``
at the head top, hand tips and toe tips. ``MOTION``: one line per frame, Euler angles
in degrees, intrinsic Z then X then Y (``R = Rz @ Rx @ Ry``), unwrapped over time.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from mocap.puppet import BONES, PARENT, Motion, Skeleton

AXES = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
"""kickcap (Z up) -> BVH (Y up): ``bvh = AXES @ kickcap``; a proper rotation."""
EULER = "ZXY"
ROT_CHANNELS = "Zrotation Xrotation Yrotation"


def _children() -> list[list[int]]:
    kids: list[list[int]] = [[] for _ in BONES]
    for b, p in enumerate(PARENT):
        if p >= 0:
            kids[p].append(b)
    return kids


def _fmt(v: np.ndarray) -> str:
    return " ".join(f"{x:.6f}" for x in np.round(v, 6) + 0.0)  # + 0.0: no "-0.000000"


def hierarchy(skeleton: Skeleton) -> list[str]:
    """The ``HIERARCHY`` section's lines for ``skeleton`` (offsets in metres, BVH axes)."""
    kids = _children()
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
            offset = AXES @ skeleton.offsets[b]
        lines.append(f"{pad}{{")
        lines.append(f"{pad}\tOFFSET {_fmt(offset)}")
        lines.append(f"{pad}\t{chans}")
        for c in kids[b]:
            joint(c, depth + 1)
        if name in skeleton.ends:
            lines.extend([f"{pad}\tEnd Site", f"{pad}\t{{",
                          f"{pad}\t\tOFFSET {_fmt(AXES @ skeleton.ends[name])}", f"{pad}\t}}"])
        lines.append(f"{pad}}}")

    joint(0, 0)
    return lines


def channel_values(motion: Motion) -> np.ndarray:
    """(F, 3 + 3 * 19) float64: per frame the root position (metres, BVH axes) then
    each bone's Z, X, Y Euler angles (degrees), in :data:`~mocap.puppet.retarget.BONES` order."""
    F, nb = motion.local.shape[:2]
    R = AXES @ motion.local.reshape(-1, 3, 3) @ AXES.T
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # gimbal lock: still the same matrix
        eul = Rotation.from_matrix(R).as_euler(EULER).reshape(F, nb, 3)
    eul = np.degrees(np.unwrap(eul, axis=0))
    pos = motion.root @ AXES.T
    return np.concatenate([pos, eul.reshape(F, nb * 3)], axis=1)


def bvh_text(skeleton: Skeleton, motion: Motion, fps: float) -> str:
    """The whole BVH file for ``motion`` played at ``fps`` frames per second."""
    if not fps > 0:
        raise ValueError(f"BVH export: fps must be positive, got {fps!r}")
    values = channel_values(motion)
    if not np.all(np.isfinite(values)):
        raise ValueError("BVH export: non-finite channel values (retargeting bug)")
    lines = hierarchy(skeleton)
    lines += ["MOTION", f"Frames: {len(values)}", f"Frame Time: {1.0 / fps:.8f}"]
    lines += [_fmt(row) for row in values]
    return "\n".join(lines) + "\n"


def write_bvh(path: str | Path, skeleton: Skeleton, motion: Motion, fps: float) -> Path:
    """Write :func:`bvh_text` to ``path`` (its folder is created); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(bvh_text(skeleton, motion, fps), encoding="ascii")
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
