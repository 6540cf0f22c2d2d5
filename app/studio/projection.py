"""Camera geometry for the GL renderer: K, R, t as GL matrices, the light's
orthographic matrix, and the undistorted canvas a camera renders before its lens
distortion is applied (``app/studio/render.py``). Pure functions over numpy arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from mocap.errors import InputError
from mocap.model import Camera

NEAR, FAR = 0.05, 40.0
"""Clip planes of every camera, metres."""
LIGHT_DISTANCE = 8.0
"""The shadow camera sits this far back along the light from the actor's centre."""


def gl_projection(K: np.ndarray, size: tuple[int, int], near=NEAR, far=FAR) -> np.ndarray:
    """(4, 4) float64: OpenCV camera frame -> GL clip space for a ``size`` canvas.

    Pixel (u, v) of ``K @ x / z`` (centres at integers, v down) maps to GL window
    (u + 0.5, v + 0.5), so image row v is read back as row v.
    """
    w, h = size
    fx, s, cx = K[0]
    fy, cy = K[1, 1], K[1, 2]
    return np.array(
        [
            [2 * fx / w, 2 * s / w, (2 * cx + 1) / w - 1, 0],
            [0, 2 * fy / h, (2 * cy + 1) / h - 1, 0],
            [0, 0, (far + near) / (far - near), -2 * far * near / (far - near)],
            [0, 0, 1, 0],
        ]
    )


def view_matrix(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(4, 4) float64 world -> camera frame."""
    M = np.eye(4)
    M[:3, :3], M[:3, 3] = R, t
    return M


def light_matrix(direction, centre: np.ndarray, extent: float) -> np.ndarray:
    """(4, 4) float64 world -> light clip space: orthographic along ``direction``,
    covering a ``2 * extent`` square around ``centre`` (world, metres)."""
    d = np.asarray(direction, float)
    d /= np.linalg.norm(d)
    x = np.cross(d, [0.0, 0.0, 1.0])
    x = x / np.linalg.norm(x) if np.linalg.norm(x) > 1e-6 else np.array([1.0, 0, 0])
    y = np.cross(d, x)
    R = np.stack([x, y, d])
    eye = np.asarray(centre, float) - LIGHT_DISTANCE * d
    depth = 2.0 * LIGHT_DISTANCE
    ortho = np.diag([1 / extent, 1 / extent, 2 / depth, 1.0])
    ortho[2, 3] = -1.0
    return ortho @ view_matrix(R, -R @ eye)


@dataclass(frozen=True, eq=False)
class Canvas:
    """The pinhole image a camera renders before distortion.

    Attributes:
        K: (3, 3) float64 intrinsics of the canvas (the camera's, shifted).
        size: (width, height) pixels.
        map1, map2: ``cv2.remap`` maps (fixed point) from the camera's distorted image
            to canvas pixels.
    """

    K: np.ndarray
    size: tuple[int, int]
    map1: np.ndarray
    map2: np.ndarray


def build_canvas(camera: Camera, margin: int) -> Canvas:
    """Size the canvas to cover every pixel of ``camera`` after undistortion."""
    w, h = camera.size
    u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    norm = camera.undistort(np.stack([u.ravel(), v.ravel()], axis=1))
    if not np.all(np.isfinite(norm)):
        raise InputError(f"camera '{camera.name}': field 'dist' cannot be inverted over the image")
    K = camera.K
    mx = K[0, 0] * norm[:, 0] + K[0, 1] * norm[:, 1] + K[0, 2]
    my = K[1, 1] * norm[:, 1] + K[1, 2]
    ox = margin - int(np.floor(mx.min()))
    oy = margin - int(np.floor(my.min()))
    size = (int(np.ceil(mx.max())) + ox + margin + 1, int(np.ceil(my.max())) + oy + margin + 1)
    if size[0] > 3 * w or size[1] > 3 * h:
        raise InputError(
            f"camera '{camera.name}': field 'dist' spreads the image over {size} pixels "
            f"undistorted (more than 3x its size {w}x{h}); is the distortion right?"
        )
    Kc = K.copy()
    Kc[0, 2] += ox
    Kc[1, 2] += oy
    fx = (mx + ox).reshape(h, w).astype(np.float32)
    fy = (my + oy).reshape(h, w).astype(np.float32)
    map1, map2 = cv2.convertMaps(fx, fy, cv2.CV_16SC2)
    return Canvas(K=Kc, size=size, map1=map1, map2=map2)


def shadow_footprint(points: np.ndarray, direction, half_room, pad: float) -> np.ndarray:
    """(4, 3) float64 floor-quad corners (world, metres, z = 0) covering the shadow that
    ``points`` (N, 3) cast along ``direction``, widened by ``pad`` and kept in the room."""
    d = np.asarray(direction, float)
    pts = np.asarray(points, float)
    on_floor = pts[:, :2] - np.outer(pts[:, 2] / d[2], d[:2])
    xy = on_floor
    lo = np.maximum(xy.min(axis=0) - pad, -np.asarray(half_room))
    hi = np.minimum(xy.max(axis=0) + pad, np.asarray(half_room))
    return np.array([[lo[0], lo[1], 0], [hi[0], lo[1], 0], [hi[0], hi[1], 0], [lo[0], hi[1], 0]])


def box_corners(lo: np.ndarray, hi: np.ndarray, n: int = 3) -> np.ndarray:
    """(n^3, 3) points on an axis-aligned box (corners, edge and face midpoints)."""
    axes = [np.linspace(lo[i], hi[i], n) for i in range(3)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)


def image_roi(camera: Camera, points: np.ndarray, pad: int) -> tuple[int, int, int, int] | None:
    """(x0, y0, x1, y1) pixel box (end exclusive) holding ``points`` (N, 3) as
    ``camera`` sees them, widened by ``pad``; None when some point is behind it."""
    px = camera.project(points)
    if not np.all(np.isfinite(px)):
        return None
    w, h = camera.size
    x0, y0 = np.floor(px.min(axis=0)).astype(int) - pad
    x1, y1 = np.ceil(px.max(axis=0)).astype(int) + pad + 1
    x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, w), min(y1, h)
    if x0 >= x1 or y0 >= y1:
        return (0, 0, 0, 0)
    return (int(x0), int(y0), int(x1), int(y1))
