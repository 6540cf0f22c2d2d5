"""Calibrated cameras and the multi-view contract (docs/formats.md: the rig file).

One :class:`Rig` owns every camera and the multi-view operations, in the manner of
aniposelib's ``CameraGroup``: ``project`` (N,3) -> (C,N,2), ``triangulate``
(C,N,2) -> (N,3), NaN for "not seen", two views at least.

Camera model (OpenCV pinhole): ``x_cam = R @ X_world + t``; pixel = ``K @ (x_cam / z)``
after OpenCV's 5-coefficient distortion ``dist = [k1, k2, p1, p2, k3]``.
World frame: metres, right-handed, Z up.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mocap.errors import InputError
from mocap.model.geometry import closest_point_midpoint, dlt_points, reprojection_rms


class _LazyCv2:
    """OpenCV, imported when a camera first uses it: ``mocap.model`` is also what reads
    a pose recording or a body file (``kickcap replay``), which needs no OpenCV and
    should not wait ~50 ms for it. The first attribute read puts the real module in
    this module's globals, so later calls go straight to it."""

    def __getattr__(self, name: str):
        import cv2 as module

        globals()["cv2"] = module
        return getattr(module, name)


cv2 = _LazyCv2()

ROLES = ("side", "top")
RAY_MEMO = 2_000
"""Rays a camera remembers (by pixel) before it forgets them all: a frame asks for the
same pixels several times; a long session must not grow (20 000 held some 40 MB over
seven cameras). A remembered ray is the one computed afresh, so this changes no pose."""


class RigError(InputError):
    """A rig file or rig definition that does not describe valid cameras."""


def _where(source: str | None, camera: str | None, key: str | None) -> str:
    parts = [source or "<rig>"]
    if camera is not None:
        parts.append(f"camera '{camera}'")
    if key is not None:
        parts.append(f"field '{key}'")
    return ": ".join(parts)


def _matrix(value, shape: tuple[int, ...], source, camera, key) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise RigError(
            f"{_where(source, camera, key)}: expected numbers of shape {shape}, got {value!r}"
        ) from None
    if arr.shape != shape:
        raise RigError(
            f"{_where(source, camera, key)}: expected shape {shape}, got {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise RigError(f"{_where(source, camera, key)}: values must be finite numbers")
    return arr


def _undistort_points(src, K, dist, criteria):
    """cv2.undistortPoints iterated to convergence (OpenCV 4 names it ...Iter)."""
    if hasattr(cv2, "undistortPointsIter"):
        return cv2.undistortPointsIter(src, K, dist, None, None, criteria)
    return cv2.undistortPoints(src, K, dist, None, None, criteria=criteria)


@dataclass(frozen=True, eq=False)
class Camera:
    """One calibrated camera.

    Attributes:
        name: unique within a rig; file names in a take use it.
        role: ``"side"`` (horizontal camera) or ``"top"`` (overhead camera).
        size: ``(width, height)`` in pixels.
        K: (3, 3) float64 intrinsic matrix, pixels.
        dist: (5,) float64 OpenCV distortion ``[k1, k2, p1, p2, k3]``.
        R: (3, 3) float64 rotation world -> camera.
        t: (3,) float64 translation world -> camera, metres.
        device: optional ``cv2.VideoCapture`` index or URL for live use.
    """

    name: str
    role: str
    size: tuple[int, int]
    K: np.ndarray
    dist: np.ndarray
    R: np.ndarray
    t: np.ndarray
    device: int | str | None = None
    _rvec: np.ndarray = field(init=False, repr=False)
    _rays: dict = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self.validate()
        for name in ("K", "dist", "R", "t"):
            getattr(self, name).setflags(write=False)
        object.__setattr__(self, "_rvec", cv2.Rodrigues(self.R)[0])
        # pixel -> ray direction, remembered: the fusion asks for the same features'
        # rays pool after pool, frame after frame (the model is immutable)
        object.__setattr__(self, "_rays", {})

    # --- construction -------------------------------------------------------------

    @classmethod
    def from_dict(cls, data: Mapping, source: str | None = None, index: int = 0) -> Camera:
        """Build a camera from one entry of a rig file's ``cameras`` list.

        Every error names ``source`` (the file), the camera and the field.
        """
        if not isinstance(data, Mapping):
            raise RigError(
                f"{_where(source, f'#{index}', None)}: expected a mapping with fields "
                f"name, role, size, K, dist, R, t; got {type(data).__name__}"
            )
        name = data.get("name")
        label = str(name) if name is not None else f"#{index}"
        for key in ("name", "role", "size", "K", "dist", "R", "t"):
            if key not in data:
                raise RigError(f"{_where(source, label, key)}: missing")
        if not isinstance(name, str) or not name:
            raise RigError(f"{_where(source, label, 'name')}: expected a non-empty string")
        size = data["size"]
        if (
            not isinstance(size, Sequence)
            or len(size) != 2
            or not all(isinstance(v, int) and not isinstance(v, bool) and v > 0 for v in size)
        ):
            raise RigError(
                f"{_where(source, name, 'size')}: expected [width, height] as two positive "
                f"integers, got {size!r}"
            )
        device = data.get("device")
        if device is not None and not isinstance(device, int | str):
            raise RigError(
                f"{_where(source, name, 'device')}: expected a camera index or a URL, "
                f"got {device!r}"
            )
        try:
            return cls(
                name=name,
                role=data["role"],
                size=(int(size[0]), int(size[1])),
                K=_matrix(data["K"], (3, 3), source, name, "K"),
                dist=_matrix(data["dist"], (5,), source, name, "dist"),
                R=_matrix(data["R"], (3, 3), source, name, "R"),
                t=_matrix(data["t"], (3,), source, name, "t"),
                device=device,
            )
        except RigError as err:
            if source is not None and not str(err).startswith(source):
                raise RigError(f"{source}: {err}") from None
            raise

    @classmethod
    def look_at(
        cls,
        name: str,
        role: str,
        eye: Sequence[float],
        target: Sequence[float],
        up: Sequence[float] = (0.0, 0.0, 1.0),
        size: tuple[int, int] = (640, 480),
        fov_deg: float | None = None,
        K: np.ndarray | None = None,
        dist: Sequence[float] | None = None,
    ) -> Camera:
        """A camera at ``eye`` (world, metres) looking at ``target``.

        ``up`` is the world direction that appears upward in the image (for a camera
        looking straight down, pick the direction the image top should face).
        Give either ``fov_deg`` (horizontal field of view; principal point at the
        image centre, square pixels) or ``K``.
        """
        eye = np.asarray(eye, dtype=np.float64)
        forward = np.asarray(target, dtype=np.float64) - eye
        if np.linalg.norm(forward) < 1e-12:
            raise RigError(f"camera '{name}': look_at needs target != eye")
        z = forward / np.linalg.norm(forward)
        x = np.cross(z, np.asarray(up, dtype=np.float64))  # image right; OpenCV y is down
        if np.linalg.norm(x) < 1e-9:
            raise RigError(f"camera '{name}': look_at needs 'up' not parallel to the view")
        x /= np.linalg.norm(x)
        y = np.cross(z, x)
        R = np.stack([x, y, z])
        if (fov_deg is None) == (K is None):
            raise RigError(f"camera '{name}': look_at needs exactly one of fov_deg or K")
        if K is None:
            w, h = size
            f = 0.5 * w / np.tan(np.radians(fov_deg) / 2.0)
            K = np.array([[f, 0.0, (w - 1) / 2.0], [0.0, f, (h - 1) / 2.0], [0.0, 0.0, 1.0]])
        return cls(
            name=name,
            role=role,
            size=tuple(size),
            K=np.array(K, dtype=np.float64),
            dist=np.zeros(5) if dist is None else np.array(dist, dtype=np.float64),
            R=R,
            t=-R @ eye,
        )

    def validate(self, source: str | None = None) -> None:
        """Raise :class:`RigError` naming the field when the camera is not valid."""
        where = lambda key: _where(source, self.name, key)  # noqa: E731
        if self.role not in ROLES:
            raise RigError(f"{where('role')}: expected one of {list(ROLES)}, got {self.role!r}")
        K = self.K
        if K.shape != (3, 3) or abs(K[1, 0]) + abs(K[2, 0]) + abs(K[2, 1]) > 1e-9:
            raise RigError(f"{where('K')}: expected an upper-triangular 3x3 matrix")
        if K[0, 0] <= 0 or K[1, 1] <= 0:
            raise RigError(
                f"{where('K')}: focal lengths K[0][0] and K[1][1] must be positive, "
                f"got {K[0, 0]} and {K[1, 1]}"
            )
        if abs(K[2, 2] - 1.0) > 1e-9:
            raise RigError(f"{where('K')}: expected K[2][2] = 1, got {K[2, 2]}")
        w, h = self.size
        if not (0 <= K[0, 2] <= w and 0 <= K[1, 2] <= h):
            raise RigError(
                f"{where('K')}: principal point ({K[0, 2]}, {K[1, 2]}) lies outside the "
                f"image of size {w}x{h} (field 'size'); size and K do not match"
            )
        R = self.R
        if R.shape != (3, 3):
            raise RigError(f"{where('R')}: expected shape (3, 3), got {R.shape}")
        with np.errstate(over="ignore", invalid="ignore"):  # huge entries: not a rotation
            ortho = np.abs(R @ R.T - np.eye(3)).max()
        if not ortho <= 1e-6 or np.linalg.det(R) < 0:
            raise RigError(
                f"{where('R')}: expected a rotation matrix (R @ R.T = I within 1e-6, "
                f"det = +1); got max |R R^T - I| = {ortho:.3g}, det = {np.linalg.det(R):.4f}"
            )
        if self.dist.shape != (5,):
            raise RigError(f"{where('dist')}: expected 5 coefficients [k1, k2, p1, p2, k3]")
        if self.t.shape != (3,):
            raise RigError(f"{where('t')}: expected 3 numbers [tx, ty, tz]")

    def to_dict(self) -> dict:
        out = {
            "name": self.name,
            "role": self.role,
            "size": [int(self.size[0]), int(self.size[1])],
            "K": self.K.tolist(),
            "dist": self.dist.tolist(),
            "R": self.R.tolist(),
            "t": self.t.tolist(),
        }
        if self.device is not None:
            out["device"] = self.device
        return out

    # --- geometry -----------------------------------------------------------------

    @property
    def center(self) -> np.ndarray:
        """(3,) float64, metres, world frame: the camera's optical centre."""
        return -self.R.T @ self.t

    @property
    def forward(self) -> np.ndarray:
        """(3,) float64 unit vector, world frame: the optical axis."""
        return self.R[2].copy()

    def to_camera(self, points: np.ndarray) -> np.ndarray:
        """World (N, 3) -> camera frame (N, 3), metres."""
        return np.asarray(points, dtype=np.float64) @ self.R.T + self.t

    def project(self, points: np.ndarray) -> np.ndarray:
        """Project world points with distortion.

        Args:
            points: (N, 3) float64, metres, world frame; NaN rows allowed.
        Returns:
            (N, 2) float64 pixels (distorted, as in the image); NaN for NaN input and
            for points not in front of the camera.
        """
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        out = np.full((len(pts), 2), np.nan)
        z = self.to_camera(pts)[:, 2]
        ok = np.isfinite(z) & (z > 1e-9)
        if ok.any():
            px, _ = cv2.projectPoints(pts[ok], self._rvec, self.t, self.K, self.dist)
            out[ok] = px.reshape(-1, 2)
        return out

    def undistort(self, pixels: np.ndarray) -> np.ndarray:
        """Pixels (N, 2) in the distorted image -> normalised image coordinates (N, 2).

        Normalised coordinates are ``(x/z, y/z)`` in the camera frame. NaN stays NaN.
        """
        px = np.asarray(pixels, dtype=np.float64).reshape(-1, 2)
        out = np.full_like(px, np.nan)
        ok = np.all(np.isfinite(px), axis=1)
        if ok.any():
            if np.any(self.dist != 0):
                crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 30, 1e-10)
                und = _undistort_points(px[ok].reshape(-1, 1, 2), self.K, self.dist, crit)
                out[ok] = und.reshape(-1, 2)
            else:
                K = self.K
                y = (px[ok, 1] - K[1, 2]) / K[1, 1]
                x = (px[ok, 0] - K[0, 2] - K[0, 1] * y) / K[0, 0]
                out[ok] = np.stack([x, y], axis=1)
        return out

    def ray(self, pixels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Back-project pixels into world rays.

        Args:
            pixels: (N, 2) float64, distorted image pixels.
        Returns:
            origins (N, 3) float64 metres world (the camera centre), directions (N, 3)
            float64 unit vectors, world frame; NaN rows for NaN pixels.
        """
        px = np.asarray(pixels, dtype=np.float64).reshape(-1, 2)
        keys = list(map(tuple, px.tolist()))
        memo = self._rays
        if len(memo) > RAY_MEMO:  # forget before looking up, never between
            memo.clear()
        new = [i for i, k in enumerate(keys) if k not in memo]
        fresh = {}
        if new:
            for i, row in zip(new, self._directions(px[new]), strict=True):
                fresh[i] = row
                if np.all(np.isfinite(row)):
                    memo[keys[i]] = row
        d = np.array([fresh[i] if i in fresh else memo[k] for i, k in enumerate(keys)]
                     ).reshape(-1, 3)
        origins = np.broadcast_to(self.center, d.shape).copy()
        origins[~np.all(np.isfinite(d), axis=1)] = np.nan
        return origins, d

    def _directions(self, pixels: np.ndarray) -> np.ndarray:
        """(N, 2) pixels -> (N, 3) unit ray directions, world frame (NaN rows: NaN);
        row by row the same whatever rows come with it (no matrix product)."""
        norm = self.undistort(pixels)
        R = self.R
        d = norm[:, 0:1] * R[0] + norm[:, 1:2] * R[1] + R[2]  # R.T @ (x, y, 1)
        return d / np.sqrt(d[:, 0:1] ** 2 + d[:, 1:2] ** 2 + d[:, 2:3] ** 2)

    def visible(self, points: np.ndarray) -> np.ndarray:
        """(N,) bool: in front of the camera and projecting inside the image."""
        px = self.project(points)
        w, h = self.size
        with np.errstate(invalid="ignore"):
            return (
                np.all(np.isfinite(px), axis=1)
                & (px[:, 0] >= 0)
                & (px[:, 0] <= w - 1)
                & (px[:, 1] >= 0)
                & (px[:, 1] <= h - 1)
            )


@dataclass(frozen=True, eq=False)
class Rig:
    """A set of synchronised, calibrated cameras.

    Attributes:
        cameras: the cameras, in file order.
        fps: the capture rate, frames per second.
    """

    cameras: tuple[Camera, ...]
    fps: int = 15
    _stack: dict = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "cameras", tuple(self.cameras))
        object.__setattr__(self, "_stack", {})
        names = [c.name for c in self.cameras]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise RigError(f"<rig>: camera names must be unique; repeated: {dup}")
        if isinstance(self.fps, bool) or not isinstance(self.fps, int) or self.fps <= 0:
            raise RigError(f"<rig>: field 'fps': expected a positive integer, got {self.fps!r}")
        if not self.cameras:
            raise RigError("<rig>: field 'cameras': expected at least one camera")

    # --- files --------------------------------------------------------------------

    @classmethod
    def from_dict(cls, data: Mapping, source: str | None = None) -> Rig:
        src = source or "<rig>"
        if not isinstance(data, Mapping):
            raise RigError(f"{src}: expected a mapping with fields 'fps' and 'cameras'")
        cams = data.get("cameras")
        if not isinstance(cams, list) or not cams:
            raise RigError(f"{src}: field 'cameras': expected a non-empty list of cameras")
        cameras = [Camera.from_dict(c, source=src, index=i) for i, c in enumerate(cams)]
        names = [c.name for c in cameras]
        for i, n in enumerate(names):
            if n in names[:i]:
                raise RigError(f"{src}: camera '{n}': field 'name': duplicate camera name")
        fps = data.get("fps", 15)
        if isinstance(fps, bool) or not isinstance(fps, int) or fps <= 0:
            raise RigError(f"{src}: field 'fps': expected a positive integer, got {fps!r}")
        return cls(cameras=tuple(cameras), fps=fps)

    @classmethod
    def load(cls, path: str | Path) -> Rig:
        """Read a rig YAML file (docs/formats.md); errors name the file, camera, field."""
        from mocap.model.yamlfile import read_yaml

        data = read_yaml(path, RigError, "rig file")
        return cls.from_dict(data, source=str(path))

    def to_dict(self) -> dict:
        return {"fps": self.fps, "cameras": [c.to_dict() for c in self.cameras]}

    def save(self, path: str | Path) -> None:
        """Write the rig YAML; :meth:`load` reads back the same numbers exactly."""
        import yaml

        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(yaml.safe_dump(self.to_dict(), sort_keys=False, default_flow_style=None))

    # --- lookup -------------------------------------------------------------------

    @property
    def names(self) -> list[str]:
        return [c.name for c in self.cameras]

    def __len__(self) -> int:
        return len(self.cameras)

    def __iter__(self):
        return iter(self.cameras)

    def __getitem__(self, key: int | str) -> Camera:
        if isinstance(key, str):
            for c in self.cameras:
                if c.name == key:
                    return c
            raise KeyError(f"no camera named {key!r} in the rig; cameras: {self.names}")
        return self.cameras[key]

    def by_role(self, role: str) -> list[Camera]:
        return [c for c in self.cameras if c.role == role]

    def subset(self, names: Iterable[str]) -> Rig:
        return Rig(cameras=tuple(self[n] for n in names), fps=self.fps)

    # --- multi-view ---------------------------------------------------------------

    def project(self, points: np.ndarray, names: Sequence[str] | None = None) -> np.ndarray:
        """World points (N, 3) metres -> (C, N, 2) float64 distorted pixels, NaN = behind.

        All cameras at once (or those named, in that order), in numpy: OpenCV's
        5-coefficient model written out, equal to ``Camera.project`` (cv2) to 1e-9 px.
        """
        key = tuple(names) if names is not None else None
        params = self._stack.get(key)
        if params is None:
            cams = self.cameras if names is None else [self[n] for n in names]
            K, dist = np.stack([c.K for c in cams]), np.stack([c.dist for c in cams])
            params = (
                np.ascontiguousarray(np.stack([c.R for c in cams]).transpose(0, 2, 1)),
                np.stack([c.t for c in cams])[:, None, :],
                *(dist[:, i : i + 1] for i in range(5)),  # k1, k2, p1, p2, k3: (C, 1)
                K[:, 0:1, 0], K[:, 0:1, 1], K[:, 0:1, 2], K[:, 1:2, 1], K[:, 1:2, 2],
                # which terms are there at all (a zero term changes no pixel: skipped)
                bool(np.any(dist[:, 4])), bool(np.any(dist[:, 2:4])), bool(np.any(K[:, 0, 1])),
            )
            self._stack[key] = params
        RT, t, k1, k2, p1, p2, k3, fx, skew, cx, fy, cy, has_k3, has_tangential, has_skew = \
            params
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        xc = pts @ RT + t  # (C, N, 3); matmul: 10x einsum
        z = xc[..., 2]
        z = np.where(z > 1e-9, z, np.nan)  # behind the camera: NaN (quietly, onwards)
        x, y = xc[..., 0] / z, xc[..., 1] / z
        xx, yy = x * x, y * y
        r2 = xx + yy
        radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3 if has_k3 else k2))
        xd, yd = x * radial, y * radial
        if has_tangential:
            xd += 2 * p1 * x * y + p2 * (r2 + 2 * xx)
            yd += p1 * (r2 + 2 * yy) + 2 * p2 * x * y
        out = np.empty((*x.shape, 2))
        out[..., 0] = fx * xd + skew * yd + cx if has_skew else fx * xd + cx
        out[..., 1] = fy * yd + cy
        return out

    def triangulate(self, pixels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """n-view linear (DLT) triangulation over whatever views saw each point.

        Args:
            pixels: (C, N, 2) float64 distorted pixels, one row per camera of the rig in
                rig order; NaN where that camera did not see the point.
        Returns:
            points (N, 3) float64 metres world, NaN where fewer than two views saw it;
            error (N,) float64 pixels, RMS reprojection error over the views used.
        """
        px = np.asarray(pixels, dtype=np.float64)
        if px.ndim != 3 or px.shape[0] != len(self.cameras) or px.shape[2] != 2:
            raise InputError(
                f"triangulate: expected pixels of shape ({len(self.cameras)}, N, 2), "
                f"got {px.shape}"
            )
        norm = np.stack([c.undistort(px[i]) for i, c in enumerate(self.cameras)])
        P = np.stack([np.hstack([c.R, c.t[:, None]]) for c in self.cameras])  # (C,3,4)
        points = dlt_points(P, norm)
        err = reprojection_rms(self.project(points), px)
        err[np.isnan(points[:, 0])] = np.nan
        return points, err

    def triangulate_pair(
        self, a: str, b: str, pixels_a: np.ndarray, pixels_b: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Two-ray closest-point midpoint, as the paper triangulates.

        Args:
            a, b: camera names.
            pixels_a, pixels_b: (N, 2) float64 distorted pixels in each camera.
        Returns:
            points (N, 3) float64 metres world (NaN where either is NaN or the rays are
            parallel); error (N,) float64 pixels, RMS reprojection error in the two views.
        """
        ca, cb = self[a], self[b]
        oa, da = ca.ray(pixels_a)
        ob, db = cb.ray(pixels_b)
        pts = closest_point_midpoint(oa, da, ob, db)
        observed = np.stack([np.reshape(pixels_a, (-1, 2)), np.reshape(pixels_b, (-1, 2))])
        projected = np.stack([ca.project(pts), cb.project(pts)])
        return pts, reprojection_rms(projected, observed)
