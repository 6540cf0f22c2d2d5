"""``kickcap export POSES.jsonl [--bvh OUT.bvh] [--gltf OUT.glb]``: a pose recording for
Blender, game engines and viewers.

The recording is fitted onto the body's skeleton (:mod:`mocap.puppet.fit`: fixed bone
lengths, continuous twist; ``--direct`` for the direct retargeting alone) and written as
BVH (:mod:`app.export.bvh`: ``--forward``, ``--units``, ``--rest``) and/or as a skinned
glTF binary (:mod:`app.export.gltf`). Smoothing is off unless ``--smooth`` is given.
The command reports how far the skeleton's landmarks lie from the input's (all, and
where the input keeps the body's lengths) and the largest twist step
(:mod:`mocap.puppet.quality`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mocap.errors import InputError
from mocap.model import Body, Recording
from mocap.puppet import OneEuro, OneEuroParams
from mocap.puppet.retarget import Skeleton, retarget


def register(sub) -> None:
    from app.export.bvh import FORWARDS, RESTS, UNITS, Convention

    d = Convention()
    p = sub.add_parser("export", help="export a pose recording as BVH and/or glTF")
    p.add_argument("poses", help="pose recording (JSON Lines, docs/formats.md)")
    p.add_argument("--bvh", help="BVH file to write")
    p.add_argument("--gltf", help="binary glTF file (.glb) to write: a skinned humanoid "
                                  "with the animation")
    p.add_argument("--forward", choices=list(FORWARDS), default=d.forward,
                   help="BVH: the axis the rest pose faces (default: %(default)s, as CMU and "
                        "Mixamo files; write --forward=-z for the other, kickcap's world "
                        "unturned in Blender)")
    p.add_argument("--units", choices=list(UNITS), default=d.units,
                   help="BVH: length unit (default: %(default)s; Blender: import with "
                        "Scale 0.01)")
    p.add_argument("--rest", choices=list(RESTS), default=d.rest,
                   help="BVH: the rest pose, T or A (arms 45 degrees down); default %(default)s")
    p.add_argument("--direct", action="store_true",
                   help="the direct retargeting (each bone aimed at its landmark) instead "
                        "of the fit")
    p.add_argument("--fps", type=float,
                   help="frame rate of the files (default: the recording's; another rate, "
                        "e.g. Blender's 24, interpolates between the recording's frames)")
    p.add_argument("--body", help="body.yaml (default: the lengths in the recording's "
                                  "header, as kickcap track writes them; else the body.yaml "
                                  "beside the recording, as in a take directory; else "
                                  "configs/body.yaml)")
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


def choose_body(poses: Path, body_path: str | None, header: dict | None = None
                ) -> tuple[Body, str]:
    """``--body``, else the lengths in the recording's header (``kickcap track``
    writes the body it tracked with, measured or given), else a body.yaml beside it,
    else configs/body.yaml; and where they came from."""
    if body_path:
        return Body.load(body_path), body_path
    if header and header.get("body") is not None:
        return Body.from_dict(header["body"], source=f"{poses}: header field 'body'"), \
            f"{poses}'s header"
    beside = poses.parent / "body.yaml"
    if beside.exists():
        return Body.load(beside), str(beside)
    return Body.default(), "configs/body.yaml"


def _cm(d: np.ndarray) -> str:
    return (f"median {100 * np.median(d):.2f} cm, p95 {100 * np.percentile(d, 95):.2f} cm, "
            f"max {100 * d.max():.2f} cm over {len(d)} landmarks")


def run(args) -> int:
    from tqdm import tqdm

    from app.export.bvh import Convention, resample, write_bvh
    from mocap.puppet.quality import consistent_landmarks, fit_distance, twist_excess

    if not (args.bvh or args.gltf):
        raise InputError("export: nothing to write: give --bvh OUT.bvh and/or --gltf OUT.glb")
    conv = Convention(args.forward, args.units, args.rest)
    path = Path(args.poses)
    rec = Recording.load(path)
    if len(rec) == 0:
        raise InputError(f"{path}: the recording has no frames to export")
    body, body_src = choose_body(path, args.body, rec.header)
    fps = args.fps if args.fps is not None else rec.fps
    if not fps > 0:
        raise InputError(f"--fps: expected a positive frame rate, got {fps}")
    confidence = np.stack([p.confidence for p in rec.poses])
    # onto the file's fixed rate: the frames as they are where they fall on it (the
    # recording's own rate), else interpolated between the two around
    times, raw, confidence = resample(rec.times, rec.positions, confidence, fps)
    positions = raw
    params = smoothing_params(args)
    if params is not None:
        smoother = OneEuro(params)
        positions = np.stack([smoother(p, t) for p, t in zip(positions, times, strict=True)])
    skeleton = Skeleton.from_body(body)

    def bar(frames):
        return tqdm(frames, desc="fitting", unit="frame", leave=False,
                    disable=len(frames) < 150 or None)  # None: off when not a terminal

    motion = retarget(positions, times, skeleton, confidence,
                      fit=False if args.direct else None, progress=bar)
    how = "direct retargeting" if args.direct else "fitted"
    extras = ", smoothed" if params else ""
    if args.bvh:
        out = write_bvh(args.bvh, skeleton, motion, fps, conv)
        print(f"{out}: {len(times)} frames at {fps:g} fps from {path} (body {body_src}, {how}"
              f"{extras}; facing {conv.forward.upper()}, {conv.units}, {conv.rest.upper()}-pose "
              f"rest)")
    if args.gltf:
        from app.export.gltf import write_glb

        out = write_glb(args.gltf, skeleton, motion)
        print(f"{out}: {len(times)} frames from {path} (body {body_src}, {how}{extras}; "
              f"glTF: Y up, facing +Z, metres)")
    held_frames = int(np.count_nonzero(motion.held.any(axis=1) | motion.root_held))
    print(f"  frames with a held bone (NaN landmarks): {held_frames}")
    dist = fit_distance(skeleton, motion, raw)  # smoothing's own lag included
    d = dist[np.isfinite(dist)]
    if len(d):
        print(f"  FK vs input landmarks: {_cm(d)}")
        ok = consistent_landmarks(raw, body)
        if ok.any():
            print(f"  where the input keeps the body's lengths (within 2 cm): {_cm(dist[ok])}")
    if len(motion.t) > 1:
        ex = twist_excess(skeleton, motion)
        print(f"  twist steps (rotation step less direction step, per bone and frame): max "
              f"{ex.max():.1f} deg, {int((ex > 60).sum())} over 60 deg")
    return 0
