"""Calibration round trip: a ChArUco board rendered through the studio's six known
cameras at many poses, calibrated with real OpenCV detection, compared to the truth.

Images are synthesised without the studio renderer: the board image is mapped onto
its 3D plane for every pixel of the camera (undistort the pixel, intersect its ray with
the board plane: the inverse of the camera's K, R, t homography and distortion), at 2x
supersampling, over a grey background with seeded sensor noise.

Print the accuracy table: ``.venv/bin/python -m pytest tests/test_calibration.py -s -k recovers``
"""

from __future__ import annotations

import numpy as np
import pytest

from app.cli import main
from mocap.calibration import BoardDetector, BoardSpec
from mocap.calibration.bundle import Observations, project
from mocap.calibration.calibrate import (
    CalibrationError,
    calibrate,
    check_graph,
    find_floor_frame,
    initial_intrinsics,
)
from mocap.model import Rig

SPEC = BoardSpec(squares=(7, 5), square=0.16, marker=0.12, dictionary="DICT_4X4_50")
TEX_PX, TEX_MARGIN = 40, 20  # board texture: pixels per square, white margin in pixels
FLOOR_CENTRE = np.array([0.0, 0.8, 0.0])  # where the floor board lies (frame 0)
N_POSES = 25
SUPERSAMPLE = 2  # sub-pixels per pixel side when rendering


# --- synthetic calibration images -----------------------------------------------------


def floor_pose(spec: BoardSpec, centre) -> tuple[np.ndarray, np.ndarray]:
    """Board lying printed side up: board X = world X, board Y = -world Y (so its Z,
    into the board, is -world Z). Returns (R (3, 3), t (3,)) board -> world."""
    R = np.diag([1.0, -1.0, -1.0])
    return R, np.asarray(centre, float) - R[:, :2] @ np.array(spec.size_m) / 2


def facing_pose(spec, centre, az_deg, el_deg, roll_deg):
    """Board centred at ``centre`` (world, m), its printed side facing azimuth
    ``az_deg``, tilted up by ``el_deg``, rotated ``roll_deg`` in its plane."""
    a, e, r = np.radians([az_deg, el_deg, roll_deg])
    d = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])  # to viewers
    z = -d
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    x, y = np.cos(r) * x + np.sin(r) * y, -np.sin(r) * x + np.cos(r) * y
    R = np.stack([x, y, z], axis=1)
    return R, np.asarray(centre, float) - R[:, :2] @ np.array(spec.size_m) / 2


def calibration_poses(rig: Rig, spec: BoardSpec, rng, n: int):
    """Frame 0 on the floor; then boards aimed at a random place of one side camera's
    image (cycling over them), 2.2-3.4 m from it, facing it and tilted 20-55 degrees up
    so that neighbours and the top camera see them too."""
    poses = [floor_pose(spec, FLOOR_CENTRE)]
    sides = rig.by_role("side")
    for k in range(n):
        cam = sides[k % len(sides)]
        w, h = cam.size
        px = rng.uniform([0.2 * w, 0.25 * h], [0.8 * w, 0.75 * h])
        _, d = cam.ray(px[None])
        centre = cam.center + rng.uniform(2.2, 3.4) * d[0]
        to_cam = cam.center[:2] - centre[:2]
        az = np.degrees(np.arctan2(to_cam[1], to_cam[0])) + rng.uniform(-25, 25)
        poses.append(facing_pose(spec, centre, az, rng.uniform(20, 55), rng.uniform(-30, 30)))
    return poses


_RAYS: dict[tuple, np.ndarray] = {}


def normalised_pixels(cam, ss: int) -> np.ndarray:
    """(H*ss, W*ss, 2) float64: the undistorted normalised coordinates of the centre of
    every ss x ss sub-pixel of ``cam``'s image (cached per camera)."""
    key = (cam.name, cam.size, cam.K.tobytes(), cam.dist.tobytes(), ss)
    if key not in _RAYS:
        w, h = cam.size
        u, v = np.meshgrid((np.arange(w * ss) + 0.5) / ss - 0.5,
                           (np.arange(h * ss) + 0.5) / ss - 0.5)
        _RAYS[key] = cam.undistort(np.stack([u.ravel(), v.ravel()], 1)).reshape(h * ss, w * ss, 2)
    return _RAYS[key]


def render(cam, spec, texture, R_b, t_b, rng, ss: int = SUPERSAMPLE) -> np.ndarray:
    """(H, W, 3) uint8 BGR image of the board (pose R_b, t_b: board -> world) in ``cam``."""
    import cv2

    w, h = cam.size
    img = np.full((h, w), 110.0, np.float32)
    m = TEX_MARGIN / TEX_PX * spec.square
    bw, bh = spec.size_m
    if (cam.center - t_b) @ R_b[:, 2] < 0:  # printed side towards the camera
        outline = np.array([[-m, -m, 0], [bw + m, -m, 0], [bw + m, bh + m, 0], [-m, bh + m, 0]])
        px = cam.project(outline @ R_b.T + t_b)
        x0, y0 = np.clip(np.floor(px.min(axis=0)) - 2, 0, [w, h]).astype(int)
        x1, y1 = np.clip(np.ceil(px.max(axis=0)) + 3, 0, [w, h]).astype(int)
        if x1 > x0 and y1 > y0:
            n = normalised_pixels(cam, ss)[y0 * ss:y1 * ss, x0 * ss:x1 * ss]
            M = cam.R @ R_b
            H = np.stack([M[:, 0], M[:, 1], cam.R @ t_b + cam.t], axis=1)  # board xy1 -> cam
            q = n @ np.linalg.inv(H)[:, :2].T + np.linalg.inv(H)[:, 2]  # board (x, y, 1) * w
            ok = q[..., 2] > 1e-12  # w > 0: the ray meets the plane in front of the camera
            k = TEX_PX / spec.square / np.where(ok, q[..., 2], 1.0)
            mx = np.where(ok, q[..., 0] * k + TEX_MARGIN - 0.5, -1e4).astype(np.float32)
            my = np.where(ok, q[..., 1] * k + TEX_MARGIN - 0.5, -1e4).astype(np.float32)
            tex = cv2.remap(texture, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                            borderValue=0)
            inside = cv2.remap(np.full_like(texture, 255), mx, my, cv2.INTER_LINEAR,
                               borderMode=cv2.BORDER_CONSTANT, borderValue=0)
            a = inside.astype(np.float32) / 255.0  # board coverage, anti-aliased edge
            patch = a * (25.0 + tex.astype(np.float32) * (205.0 / 255.0)) + (1 - a) * 110.0
            if ss > 1:
                patch = cv2.resize(patch, (x1 - x0, y1 - y0), interpolation=cv2.INTER_AREA)
            img[y0:y1, x0:x1] = patch
    img += rng.normal(0.0, 2.0, img.shape).astype(np.float32)
    grey = np.clip(np.round(img), 0, 255).astype(np.uint8)
    return cv2.cvtColor(grey, cv2.COLOR_GRAY2BGR)


@pytest.fixture(scope="module")
def studio_views():
    """The studio rig, and per camera the images of frames 0..N_POSES (frame 0: floor)."""
    rig = Rig.load("configs/studio.yaml")
    rng = np.random.default_rng(20260512)
    texture = SPEC.image(TEX_PX, TEX_MARGIN)
    poses = calibration_poses(rig, SPEC, rng, N_POSES)
    images = {c.name: [render(c, SPEC, texture, R, t, rng) for R, t in poses] for c in rig}
    return rig, images


@pytest.fixture(scope="module")
def studio_detections(studio_views):
    rig, images = studio_views
    det = BoardDetector(SPEC)
    out = {}
    for name, frames in images.items():
        found = {k: det.detect(img) for k, img in enumerate(frames)}
        out[name] = {k: d for k, d in found.items() if d is not None}
    return out


def write_calib_dir(root, images, cameras=None, blank=None):
    """CALIB_DIR/<camera>/NNNNNN.png; ``blank``: camera -> frames to write empty."""
    import cv2

    for name, frames in images.items():
        if cameras is not None and name not in cameras:
            continue
        (root / name).mkdir(parents=True, exist_ok=True)
        for k, img in enumerate(frames):
            if blank and k in blank.get(name, ()):
                img = np.full_like(img, 110)
            cv2.imwrite(str(root / name / f"{k:06d}.png"), img)
    return root


# --- the round trip -------------------------------------------------------------------


@pytest.fixture(scope="module")
def calibrated(studio_views, tmp_path_factory):
    """Run ``kickcap calibrate`` on the rendered frames (no --floor: it finds frame 0)."""
    import contextlib
    import io

    rig, images = studio_views
    root = tmp_path_factory.mktemp("calib")
    write_calib_dir(root / "frames", images)
    SPEC.save(root / "board.yaml")
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        rc = main(["calibrate", str(root / "frames"), "--board", str(root / "board.yaml"),
                   "--out", str(root / "rig.yaml"), "--sheet", str(root / "sheet.png"),
                   "--roles", "top=top", "--quiet"])
    return rc, out.getvalue(), root


def test_cli_writes_rig_report_and_sheet(calibrated):
    import cv2

    rc, text, root = calibrated
    assert rc == 0, text
    rig = Rig.load(root / "rig.yaml")
    assert rig.names == ["h0", "h1", "h2", "h3", "h4", "top"]
    assert [c.role for c in rig] == ["side"] * 5 + ["top"]
    assert "world from frame 0" in text
    for name in rig.names:
        assert f"  {name} " in text  # one report line per camera
    assert "warning" not in text
    sheet = cv2.imread(str(root / "sheet.png"))
    assert sheet is not None and sheet.shape == (960, 1920, 3)


def test_recovers_studio_rig(calibrated, studio_views):
    """Every camera centre within 1 cm, rotation within 0.2 deg, focal length within
    1 %, RMS under 0.5 px. The world's origin is the floor board's origin corner."""
    truth, _ = studio_views
    rc, text, root = calibrated
    assert rc == 0, text
    est = Rig.load(root / "rig.yaml")
    origin = floor_pose(SPEC, FLOOR_CENTRE)[1]
    rms = {}
    for line in text.splitlines():
        parts = line.split()
        if parts and parts[0] in est.names:
            rms[parts[0]] = float(parts[4])
    rows = []
    for c in est:
        t = truth[c.name]
        dc = np.linalg.norm(c.center - (t.center - origin)) * 100
        cos = (np.trace(c.R @ t.R.T) - 1) / 2
        ang = np.degrees(np.arccos(np.clip(cos, -1, 1)))
        df = abs(c.K[0, 0] / t.K[0, 0] - 1) * 100
        dfy = abs(c.K[1, 1] / t.K[1, 1] - 1) * 100
        rows.append((c.name, dc, ang, max(df, dfy), rms[c.name]))
    print("\ncamera  centre cm  rotation deg  focal %  RMS px")
    for r in rows:
        print(f"{r[0]:7s} {r[1]:9.3f} {r[2]:13.3f} {r[3]:8.3f} {r[4]:7.3f}")
    for name, dc, ang, df, r in rows:
        assert dc < 1.0, f"{name}: centre off by {dc:.2f} cm"
        assert ang < 0.2, f"{name}: rotation off by {ang:.3f} deg"
        assert df < 1.0, f"{name}: focal length off by {df:.2f} %"
        assert r < 0.5, f"{name}: RMS {r:.2f} px"


# --- clear errors ---------------------------------------------------------------------


def test_camera_that_never_coobserves_is_named(studio_views, studio_detections, tmp_path,
                                              capsys):
    """h4 sees the board only in frames where no other camera does: the CLI stops with
    a one-line error naming h4 (and only h4) and saying what to record."""
    _, images = studio_views
    alone = set(studio_detections["h4"])
    blank = {n: alone for n in images if n != "h4"}
    blank["h4"] = set(range(len(images["h4"]))) - alone
    write_calib_dir(tmp_path / "frames", images, blank=blank)
    SPEC.save(tmp_path / "board.yaml")
    rc = main(["calibrate", str(tmp_path / "frames"), "--board", str(tmp_path / "board.yaml"),
               "--out", str(tmp_path / "rig.yaml"), "--quiet"])
    err = capsys.readouterr().err
    assert rc == 1
    assert err.startswith("kickcap calibrate: error: camera 'h4' never sees the board in the "
                          "same frame as another camera")
    assert "Record frames where" in err and "Traceback" not in err
    assert all(f"'{n}'" not in err for n in images if n != "h4")
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "rig.yaml").exists()


def test_warnings_name_the_camera_and_the_floor(studio_detections):
    """The top camera keeps 3 views (its own intrinsics fall back to a guess, the
    bundle adjustment still finds them) and --floor names a tilted board: warnings."""
    dets = {n: dict(d) for n, d in studio_detections.items()}
    dets["top"] = {k: dets["top"][k] for k in sorted(dets["top"])[1:4]}
    tilted = sorted(dets["top"])[0]
    K, _, rms = initial_intrinsics(dets["top"], SPEC, (640, 480))
    assert (K[0, 2], K[1, 2]) == (319.5, 239.5) and rms < 0.5  # the fixed-centre fallback
    cal = calibrate(dets, {n: (640, 480) for n in dets}, SPEC, floor=tilted)
    assert any(w.startswith(f"frame {tilted}: the board is") for w in cal.warnings)
    top = {r.name: r for r in cal.reports}["top"]
    assert any("camera 'top': only 3 board views" in w for w in top.warnings)
    assert any("camera 'top': shares only 3 views" in w for w in top.warnings)
    assert abs(cal.rig["top"].K[0, 0] / 457.007362 - 1) < 0.02
    assert not any(r.warnings for r in cal.reports if r.name != "top")


def test_split_graph_names_the_groups(studio_detections):
    dets = {n: dict(studio_detections[n]) for n in ("h0", "h1", "h3", "h4")}
    left = set(dets["h0"]) | set(dets["h1"])
    for n in ("h3", "h4"):
        dets[n] = {k: d for k, d in dets[n].items() if k not in left}
    with pytest.raises(CalibrationError, match=r"2 groups .*\[h0, h1\] and \[h3, h4\]"):
        check_graph(dets)


def test_camera_without_detections_is_named(studio_detections):
    dets = {n: studio_detections[n] for n in ("h1", "h2")} | {"h9": {}}
    with pytest.raises(CalibrationError, match="camera 'h9': the board was not detected"):
        calibrate(dets, {n: (640, 480) for n in dets}, SPEC)


def test_floor_frame_without_detections(studio_detections):
    dets = {n: studio_detections[n] for n in ("h1", "h2")}
    with pytest.raises(CalibrationError, match="--floor 999: no camera detected the board"):
        calibrate(dets, {n: (640, 480) for n in dets}, SPEC, floor=999)


def test_find_floor_frame_picks_the_flat_low_board(studio_views):
    rig, _ = studio_views
    cams = [np.vstack([np.hstack([c.R, c.t[:, None]]), [0, 0, 0, 1]]) for c in rig]
    rng = np.random.default_rng(1)
    boards = {}
    for k, (R, t) in enumerate(calibration_poses(rig, SPEC, rng, 8)):
        boards[k + 10] = np.vstack([np.hstack([R, t[:, None]]), [0, 0, 0, 1]])
    assert find_floor_frame(boards, cams, 25.0) == 10
    del boards[10]
    assert find_floor_frame(boards, cams, 25.0) is None


# --- pieces ---------------------------------------------------------------------------


def test_bundle_projection_matches_opencv():
    import cv2

    rng = np.random.default_rng(3)
    cams = np.zeros((2, 15))
    cams[:, :3] = rng.normal(0, 0.3, (2, 3))
    cams[:, 3:6] = [[0.1, -0.2, 3.0], [0.0, 0.1, 2.5]]
    cams[:, 6:10] = [[600, 610, 320, 240], [500, 500, 300, 250]]
    cams[:, 10:15] = [[-0.1, 0.05, 1e-3, -2e-3, 0.01], [0.02, -0.01, 0, 0, 0]]
    frames = np.concatenate([rng.normal(0, 0.2, (3, 3)), rng.normal(0, 0.1, (3, 3))], axis=1)
    obj = SPEC.corners
    for c in range(2):
        for f in range(3):
            n = len(obj)
            obs = Observations(np.full(n, c), np.full(n, f), obj, np.zeros((n, 2)))
            Rf = cv2.Rodrigues(frames[f, :3])[0]
            Xw = obj @ Rf.T + frames[f, 3:]
            K = np.array([[cams[c, 6], 0, cams[c, 8]], [0, cams[c, 7], cams[c, 9]], [0, 0, 1]])
            ref, _ = cv2.projectPoints(Xw, cams[c, :3], cams[c, 3:6], K, cams[c, 10:15])
            np.testing.assert_allclose(project(cams, frames, obs), ref.reshape(-1, 2),
                                       atol=1e-8)


def test_read_frames_from_video_and_step(tmp_path):
    import cv2

    from app.commands.calibrate import camera_sources, read_frames

    path = tmp_path / "cam_a.mp4"
    vw = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 15, (64, 48))
    assert vw.isOpened()
    for k in range(7):
        vw.write(np.full((48, 64, 3), 30 * k, np.uint8))
    vw.release()
    (tmp_path / "cam_b").mkdir()
    for k in (0, 2, 4):
        cv2.imwrite(str(tmp_path / "cam_b" / f"{k:06d}.png"), np.zeros((48, 64, 3), np.uint8))
    src = camera_sources(tmp_path)
    assert list(src) == ["cam_a", "cam_b"]
    got = [(k, img.shape) for k, img in read_frames(src["cam_a"], step=3)]
    assert got == [(0, (48, 64, 3)), (3, (48, 64, 3)), (6, (48, 64, 3))]
    assert [k for k, _ in read_frames(src["cam_b"], step=2)] == [0, 2, 4]
    assert [k for k, _ in read_frames(src["cam_b"], step=4)] == [0, 4]
