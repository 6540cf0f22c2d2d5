"""``kickcap replay poses.jsonl``: run a pose recording through the physics.

Deterministic and headless: the same recording gives byte-identical ``--json`` output.
``--video out.mp4`` also renders every frame (15 fps) with the moderngl scene renderer.
There is no preview window yet (that is ``kickcap play``'s display); ``--headless`` is
accepted so scripts can say so explicitly.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

from mocap.errors import InputError


def _xy(text: str) -> tuple[float, float]:
    try:
        x, y = (float(v) for v in text.split(","))
    except ValueError:
        raise InputError(f"--ball: expected X,Y in metres (e.g. 0.12,0.30), got {text!r}") from None
    return x, y


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise InputError(f"--video-size: expected WIDTHxHEIGHT, got {text!r}") from None
    if not (16 <= w <= 4096 and 16 <= h <= 4096):
        raise InputError(f"--video-size: {w}x{h} is out of range")
    return w, h


def register(sub) -> None:
    p = sub.add_parser("replay", help="run a pose recording through the physics (deterministic)",
                       description=__doc__.split("\n\n")[1])
    p.add_argument("poses", help="pose recording (JSON Lines, docs/formats.md)")
    p.add_argument("--ball", metavar="X,Y", help="where the ball rests, metres "
                   "(default: ball.rest in the physics config)")
    p.add_argument("--headless", action="store_true", help="no window (the only mode for now)")
    p.add_argument("--json", action="store_true", help="print one JSON object: events, summary, "
                   "warnings")
    p.add_argument("--video", metavar="OUT.mp4", help="also render the replay to a video")
    p.add_argument("--video-size", default="640x360", metavar="WxH")
    p.add_argument("--timing", action="store_true", help="also report the physics' wall time "
                   "and real-time factor (a 'timing' key in --json; not deterministic)")
    p.add_argument("--config", default=None, help="physics config (default configs/physics.yaml)")
    p.add_argument("--body", default=None, help="body dimensions (default: the lengths in "
                   "the recording's header, else configs/body.yaml)")
    p.add_argument("--traceback", action="store_true", help=argparse.SUPPRESS)
    p.set_defaults(func=run)


def run(args) -> int:
    started = time.perf_counter()  # (--timing's command_s: the imports below included)
    from physics.config import PhysicsConfig
    from physics.replay import replay_file

    config = PhysicsConfig.load(args.config) if args.config else PhysicsConfig.default()
    if args.body:
        from mocap.model import Body

        body = Body.load(args.body)
    else:
        body = None  # the recording's header's, else configs/body.yaml
    ball = _xy(args.ball) if args.ball else None
    hooks = []
    video = None
    if args.video:
        from app.render.video import VideoHook

        video = VideoHook(args.video, _size(args.video_size), fps=config.time.frame_fps)
        hooks.append(video)
    clock = time.perf_counter if args.timing else None
    try:
        result = replay_file(args.poses, config=config, body=body, ball=ball, hooks=hooks,
                             clock=clock)
    finally:
        if video is not None:
            video.close()
    timing = _timing(result, time.perf_counter() - started) if args.timing else None
    if args.json:
        doc = result.to_json()
        if timing is not None:
            doc["timing"] = timing
        print(json.dumps(doc, indent=2))
    else:
        _print_human(args.poses, result)
        if video is not None:
            print(f"video: {args.video} ({video.frames} frames)")
        if timing is not None:
            print(f"  physics: {timing['physics_s']:.3f} s wall for {timing['duration_s']:.2f} s "
                  f"of recording ({timing['realtime_factor']:.0f}x real time); the command "
                  f"{timing['command_s']:.3f} s")
    return 0


def _timing(result, command_s: float) -> dict:
    """The replay's wall time (``--timing``): physics alone (world built, every frame
    stepped; reading the file and printing excluded) and its real-time factor, and
    ``command_s``: the command's own wall time up to printing (importing the physics,
    reading the file, the replay; not the interpreter's start, ~0.1 s more)."""
    duration = float(result.summary["duration"])
    wall = float(result.physics_s)
    return {"physics_s": round(wall, 4), "duration_s": round(duration, 4),
            "realtime_factor": round(duration / wall, 1) if wall > 0 else None,
            "command_s": round(command_s, 4)}


def _print_human(path, result) -> None:
    s = result.to_json()["summary"]
    print(f"{path}: {s['frames']} frames, {s['duration']:.2f} s")
    for e in result.to_json()["events"]:
        extra = ""
        if e["type"] == "kick":
            extra = (f"  {e['bone']}, foot {e['foot_speed']:.1f} m/s -> ball "
                     f"{sum(v * v for v in e['ball_velocity']) ** 0.5:.1f} m/s")
        elif e["type"] == "out":
            extra = f"  over the {e['line'].replace('_', ' ')}"
        print(f"  {e['t']:7.3f} s  {e['type']}{extra}")
    print(f"  goal: {'yes' if s['goal'] else 'no'}; max ball speed {s['max_ball_speed']:.1f} m/s; "
          f"landing {s['landing']}; rest {s['rest']}")
    for w in result.warnings:
        print(f"kickcap replay: warning: {w}", file=sys.stderr)
