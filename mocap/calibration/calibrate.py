"""Calibration of a camera rig from synchronised views of a ChArUco board.

Pipeline (:func:`calibrate`):

1. per camera, intrinsics from its own board views (OpenCV's ``calibrateCamera``,
   k1, k2 free, p1 = p2 = k3 = 0), with a fallback to a fixed-centre guess when the
   views cannot support a full calibration — the bundle adjustment fixes it later;
2. per camera and frame, the board's pose (planar PnP);
3. the graph of shared views (two cameras are linked by the frames in which both saw
   the board); a camera or group of cameras that is not linked to the rest stops the
   calibration with a message naming it;
4. an initial guess of every camera's pose, adding cameras one at a time through the
   graph (the camera sharing most frames with those placed so far goes next);
5. bundle adjustment (:mod:`mocap.calibration.bundle`) over all camera poses, intrinsics
   (fx, fy, cx, cy, k1, k2) and board poses, robust first, then plain least squares
   once outliers are dropped;
6. the world frame from the frame where the board lies on the floor, printed side up
   (docs/design.md section 3: metres, Z up): origin at the board's origin (the top-left corner
   of the squares in ``kickcap board``'s print, the caption being at the bottom), X
   along the top edge to the right, Z up towards the cameras, Y = Z x X (from the
   print's bottom edge towards its top edge); the board covers x in [0, width],
   y in [-height, 0].

Transforms are 4x4 float64 matrices ``T_a_b`` mapping b-frame points into frame a.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import cv2
import numpy as np

from mocap.calibration.board import BoardSpec, Detection
from mocap.calibration.bundle import CAM_PARAMS, Observations, bundle_adjust, project
from mocap.calibration.graph import (
    CalibrationError,
    check_graph,
    initial_extrinsics,
    invert,
    rigid,
    shared_views,
)
from mocap.model.rig import Camera, Rig, RigError

# Board frame -> world frame when the board lies printed side up on the floor: the
# board's Z points into the floor, so world Z = -board Z, world Y = -board Y.
FLOOR_FROM_BOARD = np.diag([1.0, -1.0, -1.0])


@dataclass(frozen=True)
class CalibrationParams:
    """Defaults of the calibration (one place; the CLI points here).

    Attributes:
        intrinsic_views: at most this many views per camera for the first intrinsics.
        outlier_px: after the robust pass, corners farther than this from their
            projection (pixels) are dropped.
        rms_warn_px: a camera whose final RMS exceeds this (pixels) is warned about.
        min_shared_views: a camera sharing fewer frames with the others is warned about.
        min_views: a camera with fewer board views than this is warned about.
        floor_max_tilt_deg: auto floor frame: board normal within this of "up".
        top_within_deg: a camera whose optical axis is within this of straight down is
            a "top" camera.
    """

    intrinsic_views: int = 40
    outlier_px: float = 3.0
    rms_warn_px: float = 1.0
    min_shared_views: int = 5
    min_views: int = 8
    floor_max_tilt_deg: float = 25.0
    top_within_deg: float = 45.0


@dataclass
class CameraReport:
    """What the calibration of one camera rests on.

    Attributes:
        name, role: the camera.
        views: frames in which the board was detected.
        used: corners used by the bundle adjustment (after outlier removal).
        rms_px: final reprojection RMS over those corners, pixels.
        shared: frames in which this camera and at least one other saw the board.
        neighbours: other camera name -> frames seen together.
        warnings: sentences naming the camera and saying what to do.
    """

    name: str
    role: str
    views: int
    used: int
    rms_px: float
    shared: int
    neighbours: dict[str, int]
    warnings: list[str] = field(default_factory=list)


@dataclass
class Calibration:
    """The result of :func:`calibrate`.

    Attributes:
        rig: the calibrated rig, world frame (Z up, metres).
        reports: one per camera, rig order.
        floor_frame: the frame that defined the world.
        board_poses: frame -> (4, 4) float64 ``T_world_board``.
        detected, projected: camera name -> (N, 2) float64 pixels of the corners the
            bundle adjustment used and their final projections.
        notes: sentences for the user (choices made, outliers dropped).
        warnings: sentences about the whole rig (per-camera ones are in ``reports``).
    """

    rig: Rig
    reports: list[CameraReport]
    floor_frame: int
    board_poses: dict[int, np.ndarray]
    detected: dict[str, np.ndarray]
    projected: dict[str, np.ndarray]
    notes: list[str]
    warnings: list[str] = field(default_factory=list)


# --- small rigid-transform helpers --------------------------------------------------


def _to_vec(T: np.ndarray) -> np.ndarray:
    return np.concatenate([cv2.Rodrigues(T[:3, :3])[0].ravel(), T[:3, 3]])


def _from_vec(v: np.ndarray) -> np.ndarray:
    return rigid(cv2.Rodrigues(np.asarray(v[:3], np.float64))[0], v[3:6])


# --- per camera ---------------------------------------------------------------------


def initial_intrinsics(
    views: Mapping[int, Detection], spec: BoardSpec, size: tuple[int, int], max_views: int = 40
) -> tuple[np.ndarray, np.ndarray, float]:
    """First intrinsics of one camera from its own board views.

    Args:
        views: frame -> detection (distorted pixels).
        size: (width, height) pixels.
    Returns:
        K (3, 3) float64 pixels, dist (5,) float64, RMS pixels (NaN for the guess).
    """
    w, h = size
    frames = sorted(views)
    if len(frames) > max_views:
        frames = [frames[i] for i in np.linspace(0, len(frames) - 1, max_views).astype(int)]
    obj = [spec.corners[views[f].ids].astype(np.float32) for f in frames]
    img = [views[f].corners.astype(np.float32) for f in frames]
    K0 = np.array([[float(w), 0, (w - 1) / 2], [0, float(w), (h - 1) / 2], [0, 0, 1]])
    base = cv2.CALIB_USE_INTRINSIC_GUESS | cv2.CALIB_FIX_K3 | cv2.CALIB_ZERO_TANGENT_DIST
    fallback = (base | cv2.CALIB_FIX_PRINCIPAL_POINT | cv2.CALIB_FIX_ASPECT_RATIO
                | cv2.CALIB_FIX_K1 | cv2.CALIB_FIX_K2)
    for flags in ((base, fallback) if len(frames) >= 4 else (fallback,)):
        try:
            rms, K, dist, _, _ = cv2.calibrateCamera(obj, img, (w, h), K0.copy(),
                                                     np.zeros(5), flags=flags)
        except cv2.error:
            continue
        K, dist = np.asarray(K, np.float64), np.asarray(dist, np.float64).ravel()[:5]
        sane = (0.2 * w < K[0, 0] < 10 * w and 0.2 * w < K[1, 1] < 10 * w
                and 0.2 * w < K[0, 2] < 0.8 * w and 0.2 * h < K[1, 2] < 0.8 * h
                and np.all(np.abs(dist[:2]) < 2.0) and rms < 5.0)
        if sane:
            return K, dist, float(rms)
    return K0, np.zeros(5), float("nan")


def board_pose(det: Detection, spec: BoardSpec, K: np.ndarray, dist: np.ndarray) -> np.ndarray:
    """``T_camera_board`` (4, 4) float64 from one detection (planar PnP, the better of
    IPPE's two solutions, refined by Levenberg-Marquardt)."""
    obj = spec.corners[det.ids]
    _, rvecs, tvecs, errs = cv2.solvePnPGeneric(obj, det.corners, K, dist,
                                                flags=cv2.SOLVEPNP_IPPE)
    k = int(np.argmin(np.ravel(errs)))
    rvec, tvec = cv2.solvePnPRefineLM(obj, det.corners, K, dist, rvecs[k].copy(),
                                      tvecs[k].copy())
    return rigid(cv2.Rodrigues(rvec)[0], tvec)


# --- the whole calibration ----------------------------------------------------------------


def _cam_vector(T: np.ndarray, K: np.ndarray, dist: np.ndarray) -> np.ndarray:
    v = np.zeros(CAM_PARAMS)
    v[:6] = _to_vec(T)
    v[6:10] = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    v[10:12] = dist[:2]
    return v


def _up_estimate(cam_T: list[np.ndarray]) -> np.ndarray:
    """World-up guess in the reference frame: the cameras' image-up directions
    (-R[1]), averaged over the cameras that agree (an overhead camera does not)."""
    ups = np.array([-T[:3, :3][1] for T in cam_T])
    mean = ups.mean(axis=0)
    agree = ups @ (mean / np.linalg.norm(mean)) > np.cos(np.radians(45))
    up = ups[agree].mean(axis=0) if agree.any() else mean
    return up / np.linalg.norm(up)


def find_floor_frame(boards: Mapping[int, np.ndarray], cam_T: list[np.ndarray],
                     max_tilt_deg: float) -> int | None:
    """The frame whose board looks like it lies on the floor: printed side facing
    "up" (:func:`_up_estimate`) within ``max_tilt_deg``, lowest of those. None if none."""
    up = _up_estimate(cam_T)
    best, best_h = None, np.inf
    for f, T in boards.items():
        normal = -T[:3, 2]  # towards the cameras
        if normal @ up > np.cos(np.radians(max_tilt_deg)) and T[:3, 3] @ up < best_h:
            best, best_h = f, T[:3, 3] @ up
    return best


def _observations(detections, spec: BoardSpec, fidx: Mapping[int, int]) -> Observations:
    """Every detected corner, cameras in ``detections`` order, frames by ``fidx``."""
    cam, frm, obj, uv = [], [], [], []
    for c, dets in enumerate(detections.values()):
        for f, d in dets.items():
            cam.append(np.full(len(d), c))
            frm.append(np.full(len(d), fidx[f]))
            obj.append(spec.corners[d.ids])
            uv.append(d.corners)
    return Observations(np.concatenate(cam), np.concatenate(frm), np.concatenate(obj),
                        np.concatenate(uv))


def _refine(cams, frames, obs: Observations, fixed: int, outlier_px: float):
    """Robust bundle adjustment, drop the outliers, then plain least squares.
    Returns cams, frames, residuals (N', 2) px, the kept observations, #dropped."""
    cams, frames, res = bundle_adjust(cams, frames, obs, fixed=fixed, loss="soft_l1",
                                      f_scale=1.0, ftol=1e-6)
    err = np.linalg.norm(res, axis=1)
    keep = err < max(outlier_px, 4.0 * float(np.median(err)))
    obs = obs.subset(keep)
    cams, frames, res = bundle_adjust(cams, frames, obs, fixed=fixed)
    return cams, frames, res, obs, int((~keep).sum())


def camera_report(name: str, role: str, detections: Mapping[str, Mapping[int, Detection]],
                  errors: np.ndarray, params: CalibrationParams) -> CameraReport:
    """The report of one camera. ``errors``: (N,) float64 pixels, its final
    reprojection errors (corners used)."""
    views = set(detections[name])
    neighbours = {m: len(views & set(d)) for m, d in detections.items() if m != name}
    others = set().union(*(set(d) for m, d in detections.items() if m != name))
    rms = float(np.sqrt(np.mean(errors**2))) if len(errors) else float("nan")
    rep = CameraReport(name=name, role=role, views=len(views), used=len(errors), rms_px=rms,
                       shared=len(views & others),
                       neighbours={m: k for m, k in neighbours.items() if k})
    if not rms <= params.rms_warn_px:
        rep.warnings.append(
            f"camera '{name}': reprojection RMS {rms:.2f} px is high (> "
            f"{params.rms_warn_px} px): check focus and motion blur, that the board is "
            f"flat, that the spec's sizes match the print, and that frames are in sync")
    if rep.shared < params.min_shared_views:
        rep.warnings.append(
            f"camera '{name}': shares only {rep.shared} views with the other cameras "
            f"(want {params.min_shared_views}+): record more frames where it and a "
            f"neighbour see the board together")
    if rep.views < params.min_views:
        rep.warnings.append(
            f"camera '{name}': only {rep.views} board views (want {params.min_views}+): "
            f"show it the board at more places and tilts")
    return rep


def calibrate(
    detections: Mapping[str, Mapping[int, Detection]],
    sizes: Mapping[str, tuple[int, int]],
    spec: BoardSpec,
    floor: int | None = None,
    roles: Mapping[str, str] | None = None,
    fps: int = 15,
    params: CalibrationParams | None = None,
) -> Calibration:
    """Calibrate a rig from board detections.

    Args:
        detections: camera name -> frame index -> detection; frames are synchronised
            by index across cameras.
        sizes: camera name -> (width, height) pixels.
        spec: the printed board.
        floor: frame in which the board lies on the floor (None: look for one).
        roles: camera name -> "side"/"top", overriding the role from the optical axis.
        fps: the rig's frame rate.
    Raises:
        CalibrationError naming the camera(s) when the input cannot give a rig.
    """
    params = params or CalibrationParams()
    names = list(detections)
    if len(names) < 2:
        raise CalibrationError(f"calibration needs at least two cameras; got {names}")
    for n in roles or {}:
        if n not in detections:
            raise CalibrationError(f"--roles: no camera named '{n}'; cameras: {names}")
    check_graph(detections)
    shared = shared_views(detections)
    notes: list[str] = []
    intr = {n: initial_intrinsics(detections[n], spec, sizes[n], params.intrinsic_views)
            for n in names}
    for n in names:
        if np.isnan(intr[n][2]):
            notes.append(f"camera '{n}': its own views could not fix its intrinsics; "
                         f"they come from the bundle adjustment alone")
    poses = {n: {f: board_pose(d, spec, intr[n][0], intr[n][1])
                 for f, d in detections[n].items()} for n in names}
    ref, cam_T, boards = initial_extrinsics(poses, shared)
    frames = sorted(boards)
    if floor is not None and floor not in boards:
        raise CalibrationError(
            f"--floor {floor}: no camera detected the board in frame {floor}; frames with "
            f"detections: {frames[:20]}{' ...' if len(frames) > 20 else ''}")
    fidx = {f: i for i, f in enumerate(frames)}
    obs = _observations(detections, spec, fidx)
    cams = np.stack([_cam_vector(cam_T[n], intr[n][0], intr[n][1]) for n in names])
    fr = np.stack([_to_vec(boards[f]) for f in frames])
    cams, fr, res, obs, dropped = _refine(cams, fr, obs, names.index(ref), params.outlier_px)
    if dropped:
        notes.append(f"dropped {dropped} of {dropped + len(obs)} corners farther than "
                     f"{params.outlier_px} px from their projection")
    boards = {f: _from_vec(fr[fidx[f]]) for f in frames}
    cam_T = {n: _from_vec(cams[c]) for c, n in enumerate(names)}

    if floor is None:
        floor = find_floor_frame(boards, list(cam_T.values()), params.floor_max_tilt_deg)
        if floor is None:
            raise CalibrationError(
                "no frame shows the board lying on the floor; record one (board flat on "
                "the floor, printed side up, seen by at least one camera) and pass its "
                "index with --floor FRAME")
        notes.append(f"world frame from frame {floor}, where the board lies flattest and "
                     f"lowest (pass --floor FRAME to choose another)")
    warnings = []
    tilt = np.degrees(np.arccos(np.clip(-boards[floor][:3, 2] @ _up_estimate(
        list(cam_T.values())), -1.0, 1.0)))
    if tilt > params.floor_max_tilt_deg:
        warnings.append(
            f"frame {floor}: the board is {tilt:.0f} degrees from level as the cameras see "
            f"it; the world frame needs a frame where it lies flat on the floor, printed "
            f"side up (check --floor)")
    T_ref_world = boards[floor] @ rigid(FLOOR_FROM_BOARD, np.zeros(3))
    T_world_ref = invert(T_ref_world)

    cameras = []
    for c, n in enumerate(names):
        T = cam_T[n] @ T_ref_world
        K = np.array([[cams[c, 6], 0, cams[c, 8]], [0, cams[c, 7], cams[c, 9]], [0, 0, 1]])
        R = T[:3, :3]
        down = -R[2, 2] > np.cos(np.radians(params.top_within_deg))
        role = (roles or {}).get(n, "top" if down else "side")
        try:
            cameras.append(Camera(name=n, role=role, size=tuple(sizes[n]), K=K,
                                  dist=cams[c, 10:15].copy(), R=R, t=T[:3, 3]))
        except RigError as err:
            raise CalibrationError(
                f"camera '{n}': the bundle adjustment did not reach a valid camera ({err}); "
                f"give it more board views, spread over its whole image") from None
    heights = np.array([c.center[2] for c in cameras])
    if np.median(heights) < 0:
        raise CalibrationError(
            f"frame {floor}: with this board as the floor the cameras come out below it; "
            f"is the board lying printed side up in that frame?")
    rig = Rig(tuple(cameras), fps=fps)

    proj = project(cams, fr, obs)
    detected = {n: obs.uv[obs.cam == c] for c, n in enumerate(names)}
    projected = {n: proj[obs.cam == c] for c, n in enumerate(names)}
    reports = [camera_report(n, rig[n].role, detections, np.linalg.norm(
        res[obs.cam == c], axis=1), params) for c, n in enumerate(names)]
    world_boards = {f: T_world_ref @ T for f, T in boards.items()}
    return Calibration(rig=rig, reports=reports, floor_frame=floor, board_poses=world_boards,
                       detected=detected, projected=projected, notes=notes,
                       warnings=warnings)
