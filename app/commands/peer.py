"""``kickcap peer TAKE_DIR --out poses.jsonl``: the MediaPipe Pose baseline on a take.

A generic learned peer (:mod:`app.peers.mediapipe_pose`: MediaPipe Pose on every view,
triangulated by DLT) writes an ordinary pose recording, which ``kickcap eval TAKE
--poses poses.jsonl`` scores as it scores the engine. Needs ``pip install -e
'.[peers]'``.
"""

from __future__ import annotations


def register(sub) -> None:
    p = sub.add_parser("peer", help="run the MediaPipe Pose baseline on a take directory")
    p.add_argument("take", help="take directory (docs/formats.md)")
    p.add_argument("--out", required=True, help="pose recording to write (JSON Lines)")
    p.add_argument("--frames", type=int, help="stop after this many frames")
    p.add_argument("--as-labelled", action="store_true",
                   help="triangulate each view's left/right labels as MediaPipe gives them "
                        "(default: swapped per view where the views then agree, the "
                        "body's left set by its facing)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args) -> int:
    from app.peers.mediapipe_pose import import_mediapipe, run_peer
    from app.take import Take

    import_mediapipe()  # before anything is read or written: say how to install it
    take = Take.open(args.take)
    s = run_peer(take, args.out, limit=args.frames, progress=not args.quiet,
                 resolve=not args.as_labelled)
    print(f"{args.out}: {s['frames']} frames, {s['estimated']:.1%} of landmarks estimated, "
          f"{s['seconds']:.1f} s ({s['peer_ms']:.0f} ms a frame set, median)")
    return 0
