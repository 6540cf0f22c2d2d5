"""``kickcap track TAKE_DIR --out poses.jsonl``: a pose recording from a take."""

from __future__ import annotations

import sys

from app.tracking import BODY_HELP, choose_body, engine_for, run_take
from mocap.engine import LIMB_METHODS, EngineParams
from mocap.model import PoseWriter


def register(sub) -> None:
    p = sub.add_parser("track", help="estimate poses from a take directory")
    p.add_argument("take", help="take directory (docs/formats.md)")
    p.add_argument("--out", required=True, help="pose recording to write (JSON Lines)")
    p.add_argument("--body", help=BODY_HELP)
    p.add_argument("--limbs", choices=LIMB_METHODS, default=EngineParams.limb_method,
                   help="elbow/knee method (default: %(default)s)")
    p.add_argument("--processes", type=int, default=2, choices=(1, 2),
                   help="2: part of the per-camera analysis in a child process, the same "
                        "poses faster on two cores (default %(default)s)")
    p.add_argument("--debug-video", help="write the diagnostics pictures as an mp4")
    p.add_argument("--frames", type=int, help="stop after this many frames")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args) -> int:
    from app.take import Take

    take = Take.open(args.take)
    params = EngineParams(limb_method=args.limbs, processes=args.processes)
    body, measured = choose_body(take, args.body, params, warn=_warn)
    if measured is not None:
        print(f"measured the person: {measured.height:.3f} m tall (over {measured.frames} "
              f"of the first {measured.of} frames); the other lengths scaled from "
              "configs/body.yaml", file=sys.stderr)
    engine = engine_for(take, body, params)
    video = None
    lost = 0
    header = measured.header() if measured is not None else {"body": body.to_dict()}
    with engine, PoseWriter(args.out, fps=take.rig.fps, source=str(args.take),
                            limbs=args.limbs, **header) as out:
        for frames, pose, diag in run_take(take, engine, progress=not args.quiet,
                                           limit=args.frames):
            out.write(pose)
            lost += diag.lost
            if args.debug_video:
                from app.live.session import VideoSink
                from app.render.overlay import debug_picture

                pic = debug_picture(frames, diag, f"frame {pose.frame}  facing "
                                    f"{diag.facing_deg:.0f} deg  hands {diag.hand_mode}")
                if video is None:
                    video = VideoSink(args.debug_video, take.rig.fps)
                video.write(pic)
    if video is not None:
        video.close()
    print(f"{args.out}: {out.frames} frames ({lost} with tracking lost)")
    return 0


def _warn(text: str) -> None:
    print(f"kickcap track: warning: {text}", file=sys.stderr)
