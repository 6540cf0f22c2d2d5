"""The graph of shared views and the first guess of every camera's pose (calibration
steps 3 and 4, see :mod:`mocap.calibration.calibrate`).

Two cameras are linked by the frames in which both detected the board. A camera, or a
group of cameras, with no link to the rest cannot be placed: :func:`check_graph` says
which and what to record. :func:`initial_extrinsics` then places the cameras one at a
time, the one sharing most frames with those already placed first.

Transforms are 4x4 float64 matrices ``T_a_b`` mapping b-frame points into frame a, metres.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from mocap.calibration.board import Detection
from mocap.errors import InputError


class CalibrationError(InputError):
    """Calibration input that cannot give a rig; the message names the camera(s)."""


def rigid(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(4, 4) float64 transform from a rotation (3, 3) and a translation (3,), metres."""
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, np.ravel(t)
    return T


def invert(T: np.ndarray) -> np.ndarray:
    """Inverse of a rigid (4, 4) transform: ``T_a_b`` -> ``T_b_a``."""
    R, t = T[:3, :3], T[:3, 3]
    return rigid(R.T, -R.T @ t)


def average_pose(Ts: list[np.ndarray]) -> np.ndarray:
    """Robust mean of rigid transforms (4, 4): the medoid's inliers (within 3 degrees
    and 5 cm + 5 % of its translation), rotations averaged and projected onto SO(3)."""
    Ts = np.asarray(Ts)
    cos = (np.einsum("iab,jab->ij", Ts[:, :3, :3], Ts[:, :3, :3]) - 1.0) / 2.0
    ang = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))  # (n, n) pairwise, degrees
    m = int(np.argmin(ang.sum(axis=1)))
    dt = np.linalg.norm(Ts[:, :3, 3] - Ts[m, :3, 3], axis=1)
    keep = (ang[m] < 3.0) & (dt < 0.05 + 0.05 * np.linalg.norm(Ts[m, :3, 3]))
    u, _, vt = np.linalg.svd(Ts[keep, :3, :3].mean(axis=0))
    R = u @ np.diag([1.0, 1.0, np.linalg.det(u @ vt)]) @ vt
    return rigid(R, Ts[keep, :3, 3].mean(axis=0))


def shared_views(detections: Mapping[str, Mapping[int, Detection]]) -> dict[str, dict[str, int]]:
    """camera -> other camera -> number of frames in which both detected the board."""
    names = list(detections)
    sets = {n: set(detections[n]) for n in names}
    return {a: {b: len(sets[a] & sets[b]) for b in names if b != a} for a in names}


def check_graph(detections: Mapping[str, Mapping[int, Detection]]) -> None:
    """Raise :class:`CalibrationError` naming every camera that cannot be placed: no
    detections, no frame shared with another camera, or a group of cameras that
    shares no frame with the rest."""
    for name, views in detections.items():
        if not views:
            raise CalibrationError(
                f"camera '{name}': the board was not detected in any frame; check that "
                f"it is in view and that the board spec matches the printed board")
    shared = shared_views(detections)
    alone = [n for n in detections if not any(shared[n].values())]
    if alone:
        lines = [f"camera '{n}' never sees the board in the same frame as another camera "
                 f"(it saw it in {len(detections[n])} frames, none shared)" for n in alone]
        raise CalibrationError(
            "; ".join(lines) + ". Record frames where each of these cameras and one of its "
            "neighbours see the board at the same time (hold it where both views overlap).")
    names = list(detections)
    groups, left = [], set(names)
    while left:
        todo, group = [min(left, key=names.index)], set()
        while todo:
            n = todo.pop()
            if n in group:
                continue
            group.add(n)
            todo += [m for m, k in shared[n].items() if k and m not in group]
        groups.append(sorted(group, key=names.index))
        left -= group
    if len(groups) > 1:
        desc = " and ".join("[" + ", ".join(g) + "]" for g in groups)
        raise CalibrationError(
            f"the cameras form {len(groups)} groups that never see the board in the same "
            f"frame: {desc}. Record frames where a camera of one group and a camera of "
            f"another see the board together.")


def initial_extrinsics(
    poses: Mapping[str, Mapping[int, np.ndarray]], shared: Mapping[str, Mapping[str, int]]
) -> tuple[str, dict[str, np.ndarray], dict[int, np.ndarray]]:
    """Place the cameras one at a time through the graph of shared views.

    Args:
        poses: camera -> frame -> ``T_camera_board`` (4, 4).
        shared: :func:`shared_views`.
    Returns:
        the reference camera's name; camera -> ``T_camera_ref`` (4, 4); frame ->
        ``T_ref_board`` (4, 4), all in the reference camera's frame, metres.
    """
    ref = max(poses, key=lambda n: (sum(shared[n].values()), -list(poses).index(n)))
    cams = {ref: np.eye(4)}
    boards = {f: T for f, T in poses[ref].items()}
    while len(cams) < len(poses):
        left = [n for n in poses if n not in cams]
        nxt = max(left, key=lambda n: len(set(poses[n]) & set(boards)))
        common = sorted(set(poses[nxt]) & set(boards))
        common = [common[i] for i in np.linspace(0, len(common) - 1, min(len(common), 60))
                  .astype(int)]  # average_pose is quadratic in its inputs
        cams[nxt] = average_pose([poses[nxt][f] @ invert(boards[f]) for f in common])
        for f, T in poses[nxt].items():
            boards.setdefault(f, invert(cams[nxt]) @ T)
    return ref, cams, boards
