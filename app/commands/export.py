"""``kickcap export POSES.jsonl --bvh OUT.bvh``: a pose recording as a BVH file.

The recording is retargeted onto the body's skeleton (:mod:`mocap.puppet.retarget`) and
written as BVH (:mod:`app.export.bvh`: Y up, metres, ZXY Euler channels), which Blender's
importer reads with its defaults. Smoothing is off unless ``--smooth`` is given.
The command reports how far the skeleton's forward kinematics lie from the input's
landmarks (zero for a recording whose bone lengths are the body file's).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mocap.errors import InputError
from mocap.model import Body, Recording
from mocap.puppet import OneEuro, OneEuroParams
from mocap.puppet.retarget import Skeleton, forward, landmarks, retarget


def register(sub) -> None:
    p = sub.add_parser("export", help="export a pose recording as BVH (for Blender)")
    p.add_argument("poses", help="pose recording (JSON Lines, docs/formats.md)")
    p.add_argument("--bvh", required=True, help="BVH file to write")
    p.add_argument("--fps", type=float,
                   help="frame rate of the BVH (default: the recording's; another rate "
                        "samples and holds the recording's frames)")
    p.add_argument("--body", help="body.yaml (default: the one beside the recording, as "
                                  "in a take directory, else configs/body.yaml)")
    add_smoothing_args(p, default_on=False)
    p.set_defaults(func=run)


def add_smoothing_args(p, default_on: bool) -> None:
    """The One Euro flags shared by ``export`` (off by default) and ``stream`` (on)."""
    d = OneEuroParams()
    if default_on:
        p.add_argument("--no-smooth", dest="smooth", action="store_false",
                       help="send the poses unsmoothed")
    else:
        p.add_argument("--smooth", action="store_true",
                       help="One Euro smoothing of the landmarks before retargeting")
    p.set_defaults(smooth=default_on)
    p.add_argument("--min-cutoff", type=float, default=d.min_cutoff,
                   help="One Euro cutoff at rest, Hz (default: %(default)s)")
    p.add_argument("--beta", type=float, default=d.beta,
                   help="One Euro cutoff slope, Hz per m/s (default: %(default)s)")


def smoothing_params(args) -> OneEuroParams | None:
    if not args.smooth:
        return None
    return OneEuroParams(min_cutoff=args.min_cutoff, beta=args.beta)


def choose_body(poses: Path, body_path: str | None) -> tuple[Body, str]:
    if body_path:
        return Body.load(body_path), body_path
    beside = poses.parent / "body.yaml"
    if beside.exists():
        return Body.load(beside), str(beside)
    return Body.default(), "configs/body.yaml"


def fk_distance(skeleton: Skeleton, motion, positions: np.ndarray) -> np.ndarray:
    """(K,) float64 metres: |FK landmark - input landmark| over every known landmark."""
    W, P = forward(skeleton, motion.root, motion.local)
    d = np.linalg.norm(landmarks(skeleton, W, P) - positions, axis=-1)
    return d[np.isfinite(d)]


def run(args) -> int:
    from app.export.bvh import frame_indices, write_bvh

    path = Path(args.poses)
    rec = Recording.load(path)
    if len(rec) == 0:
        raise InputError(f"{path}: the recording has no frames to export")
    body, body_src = choose_body(path, args.body)
    fps = args.fps if args.fps is not None else rec.fps
    if not fps > 0:
        raise InputError(f"--fps: expected a positive frame rate, got {fps}")
    pick = frame_indices(rec.times, fps)
    raw = positions = rec.positions[pick]
    times = rec.times[0] + np.arange(len(pick)) / fps
    params = smoothing_params(args)
    if params is not None:
        smoother = OneEuro(params)
        positions = np.stack([smoother(p, t) for p, t in zip(positions, times, strict=True)])
    skeleton = Skeleton.from_body(body)
    motion = retarget(positions, times, skeleton)
    out = write_bvh(args.bvh, skeleton, motion, fps)
    d = fk_distance(skeleton, motion, raw)  # smoothing's own lag included
    held_frames = int(np.count_nonzero(motion.held.any(axis=1) | motion.root_held))
    print(f"{out}: {len(pick)} frames at {fps:g} fps from {path} (body {body_src}"
          f"{', smoothed' if params else ''})")
    print(f"  frames with a held bone (NaN landmarks): {held_frames}")
    if len(d):
        print(f"  FK vs input landmarks: mean {100 * d.mean():.2f} cm, p95 "
              f"{100 * np.percentile(d, 95):.2f} cm, max {100 * d.max():.2f} cm "
              f"over {len(d)} landmarks")
    return 0
