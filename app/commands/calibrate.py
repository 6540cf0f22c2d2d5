"""``kickcap calibrate CALIB_DIR --board board.yaml [--floor FRAME] --out rig.yaml``.

Input: ``CALIB_DIR/<camera>.mp4`` (or .avi/.mov/.mkv) or ``CALIB_DIR/<camera>/NNNNNN.png``
(or .jpg), frames synchronised by index (a video's frame k is frame k). Record the
board held at many places and tilts where several cameras see it at once, and one
frame with the board lying flat on the floor, printed side up, where the overhead
camera and some side cameras see it: that frame defines the world. Its origin is the
top-left corner of the printed squares (the caption is along the bottom edge), X runs
along the top edge to the right, Z points up and Y from the bottom edge to the top
edge; lay that corner at the studio centre with the top edge along the world X you
want. The math is in :mod:`mocap.calibration.calibrate`; this module reads frames, reports, and
draws ``--sheet``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from mocap.errors import InputError

VIDEO = (".mp4", ".avi", ".mov", ".mkv")
IMAGES = (".png", ".jpg", ".jpeg")
SAMPLES = 6  # frames kept per camera to explain a failed detection


def register(sub) -> None:
    p = sub.add_parser("calibrate", help="calibrate a camera rig from views of a ChArUco board")
    p.add_argument("calib_dir", help="folder of <camera>.mp4 or <camera>/NNNNNN.png")
    p.add_argument("--board", required=True, help="board spec YAML (kickcap board writes it)")
    p.add_argument("--out", required=True, help="rig YAML to write (docs/formats.md)")
    p.add_argument("--floor", type=int, help="frame with the board flat on the floor, "
                   "printed side up; the world origin is its top-left square corner, X along "
                   "its top edge, Z up (default: the lowest, flattest board found)")
    p.add_argument("--roles", help="override roles, e.g. h5=top,h0=side (default: a camera "
                   "looking mostly down is top)")
    p.add_argument("--sheet", help="PNG: detected corners and their reprojections per camera")
    p.add_argument("--step", type=int, default=1, help="use every STEP-th frame (default 1)")
    p.add_argument("--fps", type=int, default=15, help="frame rate written to the rig")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.set_defaults(func=run)


# --- frames -----------------------------------------------------------------------------


def camera_sources(calib_dir: Path) -> dict[str, Path]:
    """camera name -> its video file or frame folder, sorted by name."""
    if not calib_dir.is_dir():
        raise OSError(f"{calib_dir}: not a folder (expected <camera>.mp4 files or "
                      f"<camera>/NNNNNN.png folders)")
    out = {}
    for p in sorted(calib_dir.iterdir()):
        if p.is_file() and p.suffix.lower() in VIDEO:
            name = p.stem
        elif p.is_dir() and any(f.suffix.lower() in IMAGES for f in p.iterdir()):
            name = p.name
        else:
            continue
        if name in out:
            raise InputError(f"{calib_dir}: camera '{name}' has both {out[name].name} and "
                             f"{p.name}; keep one")
        out[name] = p
    if not out:
        raise InputError(f"{calib_dir}: no cameras found; expected <camera>.mp4 files or "
                         f"<camera>/ folders of frames named 000000.png, 000001.png, ...")
    return out


def read_frames(source: Path, step: int = 1):
    """Yield (frame index, (H, W, 3) uint8 BGR image) from a video or a frame folder."""
    import cv2

    if source.is_file():
        cap = cv2.VideoCapture(str(source))
        if not cap.isOpened():
            raise OSError(f"{source}: cannot open the video (is it a video file OpenCV "
                          f"can decode?)")
        k = 0
        try:
            while True:
                if k % step == 0:
                    ok, img = cap.read()
                    if not ok:
                        return
                    yield k, img
                elif not cap.grab():
                    return
                k += 1
        finally:
            cap.release()
    files = sorted(f for f in source.iterdir() if f.suffix.lower() in IMAGES)
    for f in files:
        if not f.stem.isdigit():
            raise InputError(f"{f}: frame files must be named by their index, e.g. "
                             f"000012{f.suffix}")
        k = int(f.stem)
        if k % step:
            continue
        img = cv2.imread(str(f), cv2.IMREAD_COLOR)
        if img is None:
            raise OSError(f"{f}: cannot read the image")
        yield k, img


def count_frames(source: Path, step: int = 1) -> int | None:
    """Frames :func:`read_frames` will yield (a video's count is its header's guess)."""
    import cv2

    if source.is_file():
        cap = cv2.VideoCapture(str(source))
        n = int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) if cap.isOpened() else 0
        cap.release()
        return -(-n // step) if n > 0 else None
    return sum(1 for f in source.iterdir()
               if f.suffix.lower() in IMAGES and f.stem.isdigit() and int(f.stem) % step == 0)


def detect_all(sources: dict[str, Path], spec, step: int, progress: bool):
    """Detect the board in every frame of every camera.

    Returns: detections camera -> frame -> Detection; sizes camera -> (w, h); best
    camera -> (frame, image) with the most corners (or a sample frame); samples
    camera -> a few images, for diagnosis.
    """
    from mocap.calibration import BoardDetector

    detector = BoardDetector(spec)
    detections, sizes, best, samples = {}, {}, {}, {}
    for name, src in sources.items():
        dets, keep, stride, size = {}, [], 1, None
        frames = read_frames(src, step)
        if progress:
            from tqdm import tqdm

            frames = tqdm(frames, desc=f"detect {name}", unit="frame", leave=False,
                          file=sys.stderr, total=count_frames(src, step))
        n = 0
        for k, img in frames:
            h, w = img.shape[:2]
            if size is None:
                size = (w, h)
            elif size != (w, h):
                raise InputError(f"camera '{name}': frame {k} is {w}x{h} but its earlier "
                                 f"frames are {size[0]}x{size[1]}")
            d = detector.detect(img)
            if d is not None:
                dets[k] = d
                if name not in best or len(d) > len(dets[best[name][0]]):
                    best[name] = (k, img)
            if n % stride == 0:  # an evenly spread sample, whatever the length
                keep.append(img)
                if len(keep) >= 2 * SAMPLES:
                    keep, stride = keep[::2], 2 * stride
            n += 1
        if size is None:
            raise InputError(f"camera '{name}': {src} holds no frames")
        detections[name], sizes[name] = dets, size
        samples[name] = keep
        best.setdefault(name, (None, samples[name][0]))
    return detections, sizes, best, samples


def parse_roles(text: str | None, names: list[str]) -> dict[str, str]:
    from mocap.model import ROLES

    roles = {}
    for item in filter(None, (s.strip() for s in (text or "").split(","))):
        name, _, role = item.partition("=")
        if role not in ROLES:
            raise InputError(f"--roles: expected name=side or name=top, got {item!r}")
        if name not in names:
            raise InputError(f"--roles: no camera named '{name}'; cameras: {names}")
        roles[name] = role
    return roles


# --- the command ---------------------------------------------------------------------------


def run(args) -> int:
    from mocap.calibration import CalibrationError, calibrate
    from mocap.calibration.board import BoardSpec, diagnose, marker_ratio

    spec = BoardSpec.load(args.board)
    if args.step < 1:
        raise InputError(f"--step: expected a positive integer, got {args.step}")
    sources = camera_sources(Path(args.calib_dir))
    roles = parse_roles(args.roles, list(sources))
    detections, sizes, best, samples = detect_all(sources, spec, args.step, not args.quiet)
    blind = [n for n, d in detections.items() if not d]
    if blind:
        also = f" (nor in cameras {blind[1:]})" if len(blind) > 1 else ""
        raise CalibrationError(
            f"camera '{blind[0]}': the board of {args.board} was not detected in any of "
            f"its frames{also}: {diagnose(samples[blind[0]], spec)}")
    ratios = [marker_ratio(img, spec, detections[n][k]) for n, (k, img) in best.items()
              if k is not None]
    ratio = float(np.nanmedian(ratios)) if np.isfinite(ratios).any() else float("nan")
    cal = calibrate(detections, sizes, spec, floor=args.floor, roles=roles, fps=args.fps)
    _save(cal, args, spec)
    print(report(cal, spec, args))
    if abs(ratio / (spec.marker / spec.square) - 1) > 0.08:
        print(f"warning: the printed markers measure {ratio:.2f} of a square but "
              f"{args.board} says marker/square = {spec.marker / spec.square:.2f}: set "
              f"'marker' to {ratio * spec.square:.3f}")
    if args.sheet:
        import cv2

        sheet = draw_sheet(cal, best)
        Path(args.sheet).parent.mkdir(parents=True, exist_ok=True)
        if not cv2.imwrite(str(args.sheet), sheet):
            raise OSError(f"{args.sheet}: cannot write the image")
        print(f"{args.sheet}: detected corners (green) and reprojections (red)")
    return 0


def _save(cal, args, spec) -> None:
    cal.rig.save(args.out)
    rms = ", ".join(f"{r.name} {r.rms_px:.2f}" for r in cal.reports)
    head = (f"# Written by kickcap calibrate from {args.calib_dir} ({spec.describe()}).\n"
            f"# World frame from frame {cal.floor_frame}: the board on the floor, Z up.\n"
            f"# Reprojection RMS, px: {rms}\n")
    out = Path(args.out)
    out.write_text(head + out.read_text())


def report(cal, spec, args) -> str:
    n_frames = len(cal.board_poses)
    lines = [f"{args.out}: {len(cal.rig)} cameras from {n_frames} frames with the board "
             f"({spec.describe()}); world from frame {cal.floor_frame}",
             f"  {'camera':8s} {'role':4s} {'views':>5s} {'corners':>7s} {'RMS px':>7s} "
             f"{'shared':>6s}  {'hfov':>5s}  centre (m)           seen with"]
    for r in cal.reports:
        c = cal.rig[r.name]
        hfov = np.degrees(2 * np.arctan(0.5 * c.size[0] / c.K[0, 0]))
        x, y, z = c.center
        nb = " ".join(f"{m}:{k}" for m, k in r.neighbours.items())
        lines.append(f"  {r.name:8s} {r.role:4s} {r.views:5d} {r.used:7d} {r.rms_px:7.3f} "
                     f"{r.shared:6d}  {hfov:5.1f}  ({x:+.3f}, {y:+.3f}, {z:+.3f})  {nb}")
    lines += [f"note: {n}" for n in cal.notes]
    lines += [f"warning: {w}" for w in cal.warnings]
    lines += [f"warning: {w}" for r in cal.reports for w in r.warnings]
    return "\n".join(lines)


# --- the sheet -------------------------------------------------------------------------------


def draw_sheet(cal, best, columns: int = 3, gain: float = 10.0) -> np.ndarray:
    """One tile per camera: its best frame, every corner the bundle adjustment used
    (green circle), its reprojection (red cross), the error magnified ``gain`` times
    (yellow line), and the world axes at the origin (X red, Y green, Z blue, 0.5 m).

    Returns: (H, W, 3) uint8 BGR image.
    """
    import cv2

    tiles = []
    for r in cal.reports:
        cam = cal.rig[r.name]
        img = best[r.name][1]
        tile = (img.astype(np.float32) * 0.6).astype(np.uint8)
        if tile.ndim == 2:
            tile = cv2.cvtColor(tile, cv2.COLOR_GRAY2BGR)
        det, proj = cal.detected[r.name], cal.projected[r.name]
        for (u, v), (pu, pv) in zip(det, proj, strict=True):
            cv2.circle(tile, (int(round(u)), int(round(v))), 3, (0, 220, 0), 1, cv2.LINE_AA)
            cv2.drawMarker(tile, (int(round(pu)), int(round(pv))), (0, 0, 255),
                           cv2.MARKER_CROSS, 5, 1)
            end = (int(round(u + gain * (pu - u))), int(round(v + gain * (pv - v))))
            cv2.line(tile, (int(round(u)), int(round(v))), end, (0, 230, 230), 1,
                     cv2.LINE_AA)
        axes = cam.project(np.array([[0, 0, 0], [0.5, 0, 0], [0, 0.5, 0], [0, 0, 0.5]]))
        if np.all(np.isfinite(axes)) and np.abs(axes).max() < 1e5:
            o = tuple(int(v) for v in axes[0])
            for k, col in ((1, (0, 0, 255)), (2, (0, 200, 0)), (3, (255, 80, 0))):
                cv2.line(tile, o, tuple(int(v) for v in axes[k]), col, 2, cv2.LINE_AA)
        label = (f"{r.name} ({r.role})  RMS {r.rms_px:.2f} px  {r.views} views  "
                 f"{r.used} corners  errors x{gain:g}")
        cv2.rectangle(tile, (0, 0), (tile.shape[1], 22), (0, 0, 0), -1)
        cv2.putText(tile, label, (6, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.45,
                    (0, 0, 255) if r.warnings else (255, 255, 255), 1, cv2.LINE_AA)
        scale = 640 / tile.shape[1]
        tiles.append(cv2.resize(tile, (640, int(round(tile.shape[0] * scale))),
                                interpolation=cv2.INTER_AREA))
    h = max(t.shape[0] for t in tiles)
    tiles = [cv2.copyMakeBorder(t, 0, h - t.shape[0], 0, 0, cv2.BORDER_CONSTANT) for t in tiles]
    while len(tiles) % columns:
        tiles.append(np.zeros_like(tiles[0]))
    rows = [np.hstack(tiles[i:i + columns]) for i in range(0, len(tiles), columns)]
    return np.vstack(rows)
