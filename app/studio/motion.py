"""Motion clips: the DeepMimic motion-capture clips that ship with pybullet, resampled.

A DeepMimic file (``pybullet_data/data/motions/humanoid3d_*.txt``) is JSON with
``"Loop"`` (``"wrap"`` or ``"none"``) and ``"Frames"``: per frame 44 numbers —
duration to the next frame (s), root position (3, Y up, metres for the humanoid at
``globalScaling=0.25``), root rotation (w, x, y, z), then chest, neck, right hip (4
each), right knee (1 angle, rad), right ankle, right shoulder (4), right elbow (1),
left hip, left knee, left ankle, left shoulder, left elbow in the same layout.

:func:`load_deepmimic` turns one into a :class:`Clip` for a given
:class:`~app.studio.skeleton.Skeleton`: Y up -> Z up, the start turned to face +Y,
the root path scaled to the body's legs, a looping clip's forward drift removed (so a
walk or run loops in place) and its seam closed, the path centred on the origin and kept inside
``max_radius``, and the whole clip stood on the floor.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from app.studio.skeleton import FACING_Y, Skeleton
from mocap.errors import InputError

DM_HIP_HEIGHT = 0.25 * (1.686184 + 1.639480 + 0.09 + 0.11)
"""DeepMimic humanoid standing: hip to knee, knee to ankle, ankle to sole (m)."""

DM_TO_WORLD = FACING_Y
"""DeepMimic's world (x forward, Y up, z right of a character facing +x) -> kickcap's
world (Z up) with that character facing +Y."""

QUAT_SLOTS = (4, 8, 12, 16, 21, 25, 30, 35, 39)
"""Frame columns of the w-first quaternions: root, chest, neck, r_hip, r_ankle,
r_shoulder, l_hip, l_ankle, l_shoulder."""
ANGLE_SLOTS = {4: 20, 7: 29, 9: 34, 12: 43}
"""Bone index -> frame column of the 1-DoF knee and elbow angles (about bone z)."""
QUAT_BONES = (0, 1, 2, 3, 5, 6, 8, 10, 11)


class MotionError(InputError):
    """A motion file or program that cannot be used; the message names it."""


@dataclass(frozen=True, eq=False)
class MotionPose:
    """One instant of a motion.

    Attributes:
        root: (3,) float64, mid-hip position, metres, world frame.
        rots: Rotation of length 13: root bone -> world, then the joints' local
            rotations in ``skeleton.BONES`` order.
    """

    root: np.ndarray
    rots: Rotation

    @property
    def yaw(self) -> float:
        """Heading (rad) of the pelvis' forward axis in the world XY plane; +Y = pi/2."""
        f = self.rots[0].apply([1.0, 0.0, 0.0])
        return float(np.arctan2(f[1], f[0]))


def blend(a: MotionPose, b: MotionPose, w: float) -> MotionPose:
    """``a`` at ``w = 0`` to ``b`` at ``w = 1``: lerp the root, slerp every rotation."""
    ra, rb = a.rots, b.rots
    rots = ra * Rotation.from_rotvec(w * (ra.inv() * rb).as_rotvec())  # slerp, per joint
    return MotionPose(root=(1.0 - w) * a.root + w * b.root, rots=rots)


@dataclass(frozen=True, eq=False)
class Clip:
    """A motion sampled at any time by interpolation (slerp for rotations).

    Attributes:
        name: e.g. ``"kick"``.
        times: (K,) float64 key times, seconds, from 0.
        root: (K, 3) float64 mid-hip positions, metres, world frame.
        quats: (K, 13, 4) float64 rotations as x, y, z, w (scipy order), see MotionPose.
        loop: True when the last key joins the first (time wraps), else time clamps.
    """

    name: str
    times: np.ndarray
    root: np.ndarray
    quats: np.ndarray
    loop: bool

    def __post_init__(self) -> None:
        slerps = [Slerp(self.times, Rotation.from_quat(self.quats[:, j])) for j in range(13)]
        object.__setattr__(self, "_slerps", slerps)

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    def sample(self, t: float) -> MotionPose:
        """The pose at ``t`` seconds into the clip (wrapped or clamped)."""
        T = self.duration
        t = float(t) % T if self.loop and T > 0 else min(max(float(t), 0.0), T)
        root = np.array([np.interp(t, self.times, self.root[:, i]) for i in range(3)])
        quats = np.stack([s([t]).as_quat()[0] for s in self._slerps])
        return MotionPose(root=root, rots=Rotation.from_quat(quats))

    @property
    def first(self) -> MotionPose:
        return MotionPose(self.root[0].copy(), Rotation.from_quat(self.quats[0]))

    @property
    def last(self) -> MotionPose:
        return MotionPose(self.root[-1].copy(), Rotation.from_quat(self.quats[-1]))

    def rotations(self) -> Rotation:
        """All keys' rotations, frame-major, length K * 13."""
        return Rotation.from_quat(self.quats.reshape(-1, 4))


def motions_dir() -> Path:
    import pybullet_data

    return Path(pybullet_data.getDataPath()) / "data" / "motions"


def deepmimic_names() -> list[str]:
    """The clip names shipped with pybullet: ``humanoid3d_<name>.txt``."""
    return sorted(p.stem[len("humanoid3d_") :] for p in motions_dir().glob("humanoid3d_*.txt"))


def read_deepmimic(path: Path) -> tuple[np.ndarray, bool]:
    """(F, 44) float64 frames and the loop flag of a DeepMimic file; errors name it."""
    try:
        data = json.loads(Path(path).read_text())
    except OSError as err:
        raise MotionError(f"{path}: cannot read motion file ({err.strerror})") from None
    except json.JSONDecodeError as err:
        raise MotionError(f"{path}: not a DeepMimic motion (invalid JSON: {err.msg})") from None
    frames = data.get("Frames") if isinstance(data, dict) else None
    try:
        arr = np.asarray(frames, dtype=np.float64)
    except (TypeError, ValueError):
        arr = np.zeros((0,))
    if arr.ndim != 2 or arr.shape[1] != 44 or len(arr) < 2:
        raise MotionError(f"{path}: field 'Frames': expected at least 2 rows of 44 numbers")
    if np.any(arr[:-1, 0] <= 0):
        raise MotionError(f"{path}: field 'Frames': frame durations must be positive")
    return arr, data.get("Loop") == "wrap"


def load_deepmimic(path: Path, skeleton: Skeleton, max_radius: float, name: str = "") -> Clip:
    """A DeepMimic file as a :class:`Clip` for ``skeleton`` (see the module docstring)."""
    frames, loop = read_deepmimic(path)
    times = np.concatenate([[0.0], np.cumsum(frames[:-1, 0])])
    quats = np.empty((len(frames), 13, 4))
    for bone, col in zip(QUAT_BONES, QUAT_SLOTS, strict=True):
        q = frames[:, col : col + 4]
        quats[:, bone] = q[:, [1, 2, 3, 0]] / np.linalg.norm(q, axis=1, keepdims=True)
    for bone, col in ANGLE_SLOTS.items():
        quats[:, bone] = Rotation.from_rotvec(np.outer(frames[:, col], [0, 0, 1])).as_quat()
    scale = skeleton.body.hip_height / DM_HIP_HEIGHT
    root = scale * frames[:, 1:4] @ DM_TO_WORLD.T
    root_rot = Rotation.from_matrix(DM_TO_WORLD) * Rotation.from_quat(quats[:, 0])

    def yaw(r: Rotation) -> np.ndarray:
        f = r.apply([1.0, 0.0, 0.0])
        return np.arctan2(f[..., 1], f[..., 0])

    # Face +Y at the start.
    turn = Rotation.from_rotvec([0.0, 0.0, np.pi / 2 - yaw(root_rot[0])])
    root = turn.apply(root - root[0])
    root_rot = turn * root_rot
    if loop:
        # Loop in place: remove the drift of one cycle, linearly in time, and close
        # the loop (the files' last key is not quite their first): every rotation is
        # turned by the growing fraction s of its seam mismatch.
        s = times / times[-1]
        root[:, :2] -= np.outer(s, root[-1, :2] - root[0, :2])
        quats[:, 0] = root_rot.as_quat()
        quats = close_loop(quats, s)
        root_rot = Rotation.from_quat(quats[:, 0])
    # Centre the path; squeeze a wide one into the capture volume.
    root[:, :2] -= 0.5 * (root[:, :2].min(axis=0) + root[:, :2].max(axis=0))
    reach = float(np.max(np.linalg.norm(root[:, :2], axis=1)))
    if reach > max_radius:
        root[:, :2] *= max_radius / reach
    quats[:, 0] = root_rot.as_quat()
    clip = Clip(name=name or Path(path).stem, times=times, root=root, quats=quats, loop=loop)
    return stand_on_floor(clip, skeleton)


def close_loop(quats: np.ndarray, s: np.ndarray) -> np.ndarray:
    """(K, J, 4) rotations with their seam closed: key k turned by ``s[k]`` (0 -> 1) of
    the rotation from the last key to the first, so the last key equals the first."""
    out = np.empty_like(quats)
    for j in range(quats.shape[1]):
        r = Rotation.from_quat(quats[:, j])
        seam = (r[0] * r[-1].inv()).as_rotvec()
        out[:, j] = (Rotation.from_rotvec(np.outer(s, seam)) * r).as_quat()
    return out


def stand_on_floor(clip: Clip, skeleton: Skeleton) -> Clip:
    """Shift the clip vertically so that its body rests on z = 0.

    The floor level is the 10th percentile over keys of the lowest body point, so that
    a jump still leaves the ground and a stray key does not lift the whole clip.
    """
    W, P = skeleton.forward(clip.root, clip.rotations())
    low = skeleton.lowest(W, P)
    dz = -float(np.percentile(low, 10)) if len(low) > 3 else -float(np.min(low))
    root = clip.root + np.array([0.0, 0.0, dz])
    return Clip(name=clip.name, times=clip.times, root=root, quats=clip.quats, loop=clip.loop)
