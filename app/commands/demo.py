"""``kickcap demo``: the main job on the built-in virtual studio (what ``make demo`` runs).

The studio's actor takes shots at goal in front of the six virtual cameras: instep
drives with either foot at several powers (``app/studio/soccer.py``), each with a
run-up to a ball laid where its foot will pass (``app/live/shots.py``); the engine sees
only the camera images (and the rig); the avatar built from its poses kicks the ball
in the physics world, on the 15 fps clock, and the HUD keeps the score. The studio's
footage is rendered ahead (once, cached; ``--studio-live`` renders it in its own
process as the loop runs) and played as live cameras; the engine runs a slot ahead
(``--no-ahead``: one frame set at a time) and the picture and video are made in a
process of their own (``--picture-here``: in the loop's). Writes
``out/demo.mp4``, ``out/demo.png``, ``out/demo.json`` and ``out/demo_poses.jsonl``,
and prints a summary including the engine's error against the studio's truth (which
only the scoring sees).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from mocap.errors import InputError

DEFAULT_PROGRAM = "drive@0.8,drive_l@0.7,drive@1,drive_l@0.5,drive@0.6"
DEFAULT_SECONDS = 19.0


def register(sub) -> None:
    p = sub.add_parser("demo", help="run the main job on the built-in virtual studio")
    p.add_argument("--rig", default="configs/studio.yaml", help="rig (default: %(default)s)")
    p.add_argument("--program", default=DEFAULT_PROGRAM, help="clips (default: %(default)s)")
    p.add_argument("--seconds", type=float, default=DEFAULT_SECONDS)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default="out", help="output folder (default: %(default)s)")
    p.add_argument("--window", action="store_true", help="show a window as it runs")
    p.add_argument("--offline", action="store_true",
                   help="process every frame, however slow (no real-time clock)")
    p.add_argument("--threads", type=int, default=1,
                   help="engine threads for the per-camera analysis (default 1)")
    p.add_argument("--processes", type=int, default=2, choices=(1, 2),
                   help="2: part of the engine's per-camera analysis in a child process, "
                        "both cores for the engine (default %(default)s; with "
                        "--studio-live, 1)")
    p.add_argument("--studio-live", action="store_true",
                   help="render the studio in its own process while the loop runs (one "
                        "core to the studio) instead of ahead, cached, as live cameras")
    p.add_argument("--size", default="640x360", help="scene picture size (default 640x360)")
    p.add_argument("--ahead", action=argparse.BooleanOptionalAction, default=True,
                   help="segment each slot's views in the analysis process while this one "
                        "fuses the slot before (as kickcap track does): more frames a "
                        "second, each pose one slot later (default on)")
    p.add_argument("--picture-here", action="store_true",
                   help="draw the picture and write the video in the loop's own process "
                        "(default: in a process of their own, one frame behind)")
    p.set_defaults(func=run)


def score(poses, truths) -> dict:
    """Engine error against the studio truth: per landmark group, median and p95 mm."""
    from mocap.metrics import landmark_errors
    from mocap.model import JOINTS

    est = np.stack([p.positions for p in poses])
    gt = np.stack([t.positions for t in truths])[: len(est)]
    err = landmark_errors(est, gt)
    groups = {
        "head": ["head"], "hands": ["l_hand", "r_hand"], "feet": ["l_foot", "r_foot"],
        "elbows": ["l_elbow", "r_elbow"], "knees": ["l_knee", "r_knee"],
        "trunk": ["torso", "l_shoulder", "r_shoulder", "l_hip", "r_hip"],
    }
    out = {}
    for g, names in groups.items():
        e = err[:, [JOINTS.index(n) for n in names]].ravel()
        ok = e[np.isfinite(e)]
        out[g] = {
            "median_mm": round(float(np.median(ok)), 1) if len(ok) else None,
            "p95_mm": round(float(np.percentile(ok, 95)), 1) if len(ok) else None,
            "estimated": round(float(np.isfinite(e).mean()), 3),
        }
    return out


def strikes(program: str, body, seconds: float) -> list:
    """The program's soccer strikes within ``seconds``, as :class:`app.live.shots.Strike`."""
    from app.live.shots import Strike
    from app.studio.program import Program
    from app.studio.scene import Scene
    from app.studio.skeleton import Skeleton

    prog = Program(program, Skeleton.from_body(body), Scene.load().motion)
    return [Strike(t, (float(c.ball[0]), float(c.ball[1])), c.name)
            for t, c in prog.strikes(seconds)]


def run(args) -> int:
    import cv2

    from app.live.cpu import CpuUse
    from app.live.loop import Loop, ManualClock, RealClock
    from app.live.picture import PictureProcess
    from app.live.session import Session, VideoSink
    from app.live.shots import ShotStager, shots
    from app.render.scene import SceneRenderer
    from mocap.engine import Engine, EngineParams
    from mocap.model import Body, PoseWriter, Rig
    from physics.config import PhysicsConfig
    from physics.world import World

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    w, h = (int(v) for v in args.size.lower().split("x"))
    rig = Rig.load(args.rig)
    body = Body.default()
    n_frames = int(round(args.seconds * rig.fps))
    if args.studio_live:
        # the studio renders the next frame in its own process while this one runs the
        # engine, the physics and the picture: a core each
        from app.studio.process import StudioProcess

        studio = StudioProcess(rig, body, program=args.program, seed=args.seed)
        processes = 1
    else:
        # real cameras cost the computer nothing: the footage is rendered ahead (once,
        # cached) and played as live cameras, and the engine has both cores
        from app.live import footage

        take = footage.prepare(rig, body, args.program, args.seed,
                               args.seconds + 1.0 / rig.fps)
        studio = footage.TakePlayer(take)
        processes = args.processes
    engine = Engine(rig, body, studio.backgrounds(),
                    EngineParams(threads=args.threads, processes=processes))
    config = PhysicsConfig.load()
    if config.time.frame_fps != rig.fps:
        raise InputError(f"{args.rig}: fps {rig.fps} differs from configs/physics.yaml's "
                         f"{config.time.frame_fps:g}")
    stager = ShotStager(strikes(args.program, body, n_frames / rig.fps))
    world = World(config, body, hooks=[stager])
    # the picture and the video are made in their own process, one frame behind the
    # loop (a window needs them here); against the clock the picture gives way: a frame
    # the process is still busy for is shown as the one before (pictures_repeated)
    picture = None if args.window or args.picture_here else PictureProcess(
        (w, h), video=out / "demo.mp4", fps=rig.fps, give_way=not args.offline,
        niceness=0 if args.offline else 19)  # live: the engine's cores first
    renderer = SceneRenderer(size=(w, h)) if picture is None else None
    window = None
    poses_out = PoseWriter(out / "demo_poses.jsonl", fps=rig.fps, source="kickcap demo",
                           body=body.to_dict())

    video = VideoSink(out / "demo.mp4", rig.fps) if picture is None else None

    def sink(pic, pose):
        poses_out.write(pose)
        if pic is None:
            return
        video.write(pic)
        if window is not None:
            window.show(pic)

    if args.window:
        from app.render.window import Window

        window = Window("kickcap demo")
    clock = ManualClock() if args.offline else RealClock()

    def loop_factory(fps, **stages):
        return Loop(fps, clock, realtime=not args.offline, **stages)

    if renderer is not None:
        renderer.render(world.state())  # warm up: the first picture compiles the shaders
    session = Session(loop_factory, studio, engine, world, renderer,
                      truth=lambda: studio.truth, sinks=[sink], fps=rig.fps, picture=picture,
                      ahead=args.ahead and processes == 2)
    cpu = CpuUse()
    try:
        cpu.start()
        stats = session.run(frames=n_frames,
                            until=(lambda: window.closed) if window is not None else None)
        cpu_use = cpu.stop()
    finally:
        session.close_picture()
        studio.close()
        engine.close()
        poses_out.close()
        if video is not None:
            video.close()
        if window is not None:
            window.close()
        world.close()
    log = session.log
    pic = log.best_picture if log.best_picture is not None else log.last_picture
    if pic is not None:
        cv2.imwrite(str(out / "demo.png"), pic)
    summary = {
        **stats.summary(),
        "budget_ms": round(1000 / rig.fps, 1),
        "cpu": cpu_use,
        "seconds": args.seconds,
        "program": args.program,
        "kicks": log.kicks,
        "goals": sum(e["type"] == "goal" for e in log.events),
        "shots": shots(log.events),
        "balls_laid": len(stager.laid),
        "events": log.events,
        "ball_speeds": [round(float(np.linalg.norm(k["ball_velocity"])), 2) for k in log.kicks],
        "lost_frames": log.lost,
        "pictures_repeated": picture.repeated if picture is not None else 0,
        "engine_error": score(log.poses, log.truths),
        "outputs": {k: str(out / f) for k, f in (("video", "demo.mp4"), ("picture", "demo.png"),
                                                   ("poses", "demo_poses.jsonl"))},
    }
    (out / "demo.json").write_text(json.dumps(summary, indent=1))
    _print(summary)
    return 0


def _print(s: dict) -> None:
    print(f"kickcap demo: {s['frames']} frames processed, {s['dropped']} dropped, "
          f"{s['fps']:.1f} fps against the 15 fps clock "
          f"(frame {s['frame_ms_mean']:.1f} ms mean, {s['frame_ms_p95']:.1f} ms p95, "
          f"budget {s['budget_ms']} ms)")
    print("  stages (ms, mean / p95): " + ", ".join(
        f"{k} {v:.1f} / {s['stages_ms_p95'][k]:.1f}" for k, v in s["stages_ms"].items()))
    c = s["cpu"]
    print(f"  cpu: {c['cores']:.2f} of {c['available']} cores over the loop's {c['seconds']:.1f} s "
          f"(this process {c['loop_process']:.2f}, its children {c['child_processes']:.2f})")
    if s["pictures_repeated"]:
        print(f"  the picture gave way to the engine: {s['pictures_repeated']} frames "
              "shown as the one before")
    print(f"  kicks: {len(s['kicks'])}   goals: {s['goals']}   (balls laid: {s['balls_laid']})")
    for k in s["shots"]:
        where = f" ({k['foot_point']})" if "foot_point" in k else ""
        print(f"    {k['t']:6.2f} s  {k['bone']}{where}: foot {k['foot_speed']:.1f} m/s -> "
              f"ball {k['ball_speed']:.1f} m/s (x{k['ratio']})"
              + ("  GOAL" if k["goal"] else ""))
    print("  engine error vs studio truth (median / p95 mm, share estimated):")
    for g, e in s["engine_error"].items():
        if e["median_mm"] is None:
            print(f"    {g:7s} not estimated")
        else:
            print(f"    {g:7s} {e['median_mm']:6.1f} / {e['p95_mm']:6.1f}  {e['estimated']:.0%}")
    summary = Path(s["outputs"]["video"]).with_name("demo.json")
    print(f"  wrote {s['outputs']['video']}, {s['outputs']['picture']}, {summary}, "
          f"{s['outputs']['poses']}")
