"""The OpenGL context and the matrices of the scene renderer (pure numpy).

Matrices are float64 4 x 4, column vectors (``clip = P @ V @ world``); upload them with
:func:`mat_bytes` (GLSL wants column-major).
"""

from __future__ import annotations

import numpy as np


def create_context():
    """A headless OpenGL 3.3+ context (EGL: Mesa llvmpipe without a GPU, the driver's
    EGL on a machine with one)."""
    try:
        import moderngl
    except ImportError as err:  # pragma: no cover - a dependency of the package
        raise RuntimeError("rendering needs moderngl (pip install moderngl glcontext)") from err
    try:
        return moderngl.create_standalone_context(backend="egl")
    except Exception as err:  # noqa: BLE001 - EGL reports many kinds of failure
        raise RuntimeError(
            f"could not open a headless EGL OpenGL context ({err}); rendering needs libEGL "
            "and an OpenGL 3.3 driver (Mesa llvmpipe will do)"
        ) from err


def mat_bytes(m: np.ndarray) -> bytes:
    """A 4 x 4 matrix as GLSL expects it (column-major float32)."""
    return np.ascontiguousarray(np.asarray(m, dtype=np.float32).T).tobytes()


def look_at(eye, target, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """World -> camera (OpenGL: the camera looks down its -Z, +Y up)."""
    eye, target, up = (np.asarray(v, dtype=np.float64) for v in (eye, target, up))
    f = target - eye
    f /= np.linalg.norm(f)
    s = np.cross(f, up)
    if np.linalg.norm(s) < 1e-9:  # looking straight up or down
        s = np.cross(f, [0.0, 1.0, 0.0])
    s /= np.linalg.norm(s)
    u = np.cross(s, f)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = s, u, -f
    m[:3, 3] = -m[:3, :3] @ eye
    return m


def perspective(fov_y_deg: float, aspect: float, near: float, far: float,
                flip_y: bool = True) -> np.ndarray:
    """Camera -> clip. ``flip_y`` mirrors rows so that a framebuffer read comes out top
    row first, as images are stored (it also turns counter-clockwise faces clockwise)."""
    f = 1.0 / np.tan(np.radians(fov_y_deg) / 2.0)
    m = np.zeros((4, 4))
    m[0, 0] = f / aspect
    m[1, 1] = -f if flip_y else f
    m[2, 2] = (far + near) / (near - far)
    m[2, 3] = 2.0 * far * near / (near - far)
    m[3, 2] = -1.0
    return m


def ortho(left, right, bottom, top, near, far) -> np.ndarray:
    m = np.eye(4)
    m[0, 0] = 2.0 / (right - left)
    m[1, 1] = 2.0 / (top - bottom)
    m[2, 2] = -2.0 / (far - near)
    m[0, 3] = -(right + left) / (right - left)
    m[1, 3] = -(top + bottom) / (top - bottom)
    m[2, 3] = -(far + near) / (far - near)
    return m


def quat_matrix(q) -> np.ndarray:
    """(4,) x, y, z, w quaternion -> 3 x 3 rotation."""
    x, y, z, w = (float(v) for v in q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])
