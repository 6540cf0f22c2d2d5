"""Bundle adjustment of a camera rig over board observations (scipy's least_squares).

Unknowns: per camera its pose and intrinsics, per frame the board's pose. Residuals:
the pixel differences between every detected board corner and its projection. One
camera's pose is held fixed (it defines the frame the result is in, the *reference
frame*); the board's known square size fixes the scale.

Parameter layout, per camera (:data:`CAM_PARAMS` = 15 numbers)::

    rvec (3), t (3)            world(reference) -> camera, Rodrigues vector, metres
    fx, fy, cx, cy             pixels
    k1, k2, p1, p2, k3         OpenCV distortion; p1, p2, k3 are held fixed

and per frame ``rvec (3), t (3)``: board -> world(reference), metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

CAM_PARAMS = 15
_FREE_EXT = slice(0, 6)
_FREE_INTR = slice(6, 12)  # fx fy cx cy k1 k2


@dataclass(frozen=True)
class Observations:
    """Board corners seen by cameras.

    Attributes:
        cam: (N,) int camera index.
        frame: (N,) int board-pose index (not the video frame number).
        obj: (N, 3) float64 corner positions, board frame, metres.
        uv: (N, 2) float64 detected pixels, distorted image.
    """

    cam: np.ndarray
    frame: np.ndarray
    obj: np.ndarray
    uv: np.ndarray

    def __len__(self) -> int:
        return len(self.cam)

    def subset(self, keep: np.ndarray) -> Observations:
        return Observations(self.cam[keep], self.frame[keep], self.obj[keep], self.uv[keep])


def rodrigues(rvec: np.ndarray) -> np.ndarray:
    """Rotation matrices (K, 3, 3) from Rodrigues vectors (K, 3), radians."""
    theta = np.linalg.norm(rvec, axis=1)
    small = theta < 1e-12
    k = rvec / np.where(small, 1.0, theta)[:, None]
    c, s = np.cos(theta)[:, None, None], np.sin(theta)[:, None, None]
    kx = np.zeros((len(rvec), 3, 3))
    kx[:, 0, 1], kx[:, 0, 2], kx[:, 1, 2] = -k[:, 2], k[:, 1], -k[:, 0]
    kx -= np.transpose(kx, (0, 2, 1))
    R = c * np.eye(3) + s * kx + (1 - c) * k[:, :, None] * k[:, None, :]
    # near zero: first order, I + [r]x
    rx = np.zeros((len(rvec), 3, 3))
    rx[:, 0, 1], rx[:, 0, 2], rx[:, 1, 2] = -rvec[:, 2], rvec[:, 1], -rvec[:, 0]
    rx -= np.transpose(rx, (0, 2, 1))
    return np.where(small[:, None, None], np.eye(3) + rx, R)


def project(cams: np.ndarray, frames: np.ndarray, obs: Observations) -> np.ndarray:
    """Project every observed corner.

    Args:
        cams: (C, 15) float64 camera parameters (module docstring).
        frames: (F, 6) float64 board poses, board -> world.
        obs: the observations (only ``cam``, ``frame``, ``obj`` are used).
    Returns:
        (N, 2) float64 pixels, distorted image.
    """
    cp = cams[obs.cam]
    Rf, Rc = rodrigues(frames[:, :3]), rodrigues(cams[:, :3])
    Xw = np.einsum("nij,nj->ni", Rf[obs.frame], obs.obj) + frames[obs.frame, 3:6]
    Xc = np.einsum("nij,nj->ni", Rc[obs.cam], Xw) + cp[:, 3:6]
    z = np.where(np.abs(Xc[:, 2]) < 1e-9, 1e-9, Xc[:, 2])
    x, y = Xc[:, 0] / z, Xc[:, 1] / z
    r2 = x * x + y * y
    k1, k2, p1, p2, k3 = cp[:, 10], cp[:, 11], cp[:, 12], cp[:, 13], cp[:, 14]
    radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
    xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
    yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
    return np.stack([cp[:, 6] * xd + cp[:, 8], cp[:, 7] * yd + cp[:, 9]], axis=1)


def _layout(n_cams: int, fixed: int, intrinsics: bool):
    """Index arrays mapping the free-parameter vector into (C, 15) and (F, 6)."""
    cam_idx = []  # (camera, column) for each free camera parameter
    for c in range(n_cams):
        cols = []
        if c != fixed:
            cols += list(range(_FREE_EXT.start, _FREE_EXT.stop))
        if intrinsics:
            cols += list(range(_FREE_INTR.start, _FREE_INTR.stop))
        cam_idx += [(c, j) for j in cols]
    return np.array(cam_idx, dtype=int).reshape(-1, 2)


def bundle_adjust(
    cams: np.ndarray,
    frames: np.ndarray,
    obs: Observations,
    fixed: int = 0,
    intrinsics: bool = True,
    loss: str = "linear",
    f_scale: float = 1.0,
    max_nfev: int = 200,
    ftol: float = 1e-8,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Minimise the reprojection error over camera and board-pose parameters.

    Args:
        cams: (C, 15) float64 initial camera parameters (module docstring).
        frames: (F, 6) float64 initial board poses, board -> reference frame.
        obs: observations; every camera and frame should have some.
        fixed: index of the camera whose pose is held (defines the reference frame).
        intrinsics: also refine fx, fy, cx, cy, k1, k2 of every camera.
        loss, f_scale: scipy's robust loss and its scale in pixels.
        max_nfev, ftol: scipy's stopping rules.
    Returns:
        cams (C, 15), frames (F, 6) refined; residuals (N, 2) float64 pixels
        (projected - detected).
    """
    from scipy.optimize import least_squares
    from scipy.sparse import coo_matrix

    cams = np.array(cams, dtype=np.float64)
    frames = np.array(frames, dtype=np.float64)
    C, F = len(cams), len(frames)
    ci = _layout(C, fixed, intrinsics)
    n_cam = len(ci)

    def unpack(x):
        c = cams.copy()
        c[ci[:, 0], ci[:, 1]] = x[:n_cam]
        return c, x[n_cam:].reshape(F, 6)

    def fun(x):
        c, f = unpack(x)
        return (project(c, f, obs) - obs.uv).ravel()

    # Sparsity: the two rows of observation k depend on its camera's free parameters
    # and its frame's six.
    N = len(obs)
    r_list, c_list = [], []
    for c in range(C):
        r = np.flatnonzero(obs.cam == c)
        cols = np.flatnonzero(ci[:, 0] == c)
        r_list.append(np.repeat(r, len(cols)))
        c_list.append(np.tile(cols, len(r)))
    r_list.append(np.repeat(np.arange(N), 6))
    c_list.append((n_cam + 6 * obs.frame[:, None] + np.arange(6)).ravel())
    r1, c1 = np.concatenate(r_list), np.concatenate(c_list)
    rr = np.concatenate([2 * r1, 2 * r1 + 1])
    sparsity = coo_matrix((np.ones(len(rr), np.int8), (rr, np.concatenate([c1, c1]))),
                          shape=(2 * N, n_cam + 6 * F)).tocsr()
    x0 = np.concatenate([cams[ci[:, 0], ci[:, 1]], frames.ravel()])
    res = least_squares(fun, x0, jac_sparsity=sparsity, method="trf",
                        x_scale="jac", loss=loss, f_scale=f_scale, max_nfev=max_nfev,
                        ftol=ftol, tr_options={"atol": 1e-12, "btol": 1e-12})
    c, f = unpack(res.x)
    return c, f.copy(), res.fun.reshape(-1, 2)
