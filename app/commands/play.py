"""``kickcap play --rig RIG``: live cameras -> engine -> avatar kicking the ball.

The paper's workflow: step out of view (the empty scene is captured as the
background, or ``--background DIR`` gives the plates), stand in the initial pose
(arms spread, facing the side cameras), then play. Each camera has a grabber thread
keeping its newest frame (``app.live.capture``); the inter-camera skew is measured and
shown; a camera that stops delivering is reported and the loop goes on with the
others. ``--record poses.jsonl`` writes the poses as they come.
"""

from __future__ import annotations

import time

import numpy as np


def register(sub) -> None:
    p = sub.add_parser("play", help="live capture from the rig's cameras, avatar kicks the ball")
    p.add_argument("--rig", required=True, help="rig YAML with a 'device' per camera")
    p.add_argument("--body", help="body.yaml (default configs/body.yaml)")
    p.add_argument("--background", help="folder of <camera>.png empty-scene plates "
                   "(default: capture them now, with nobody in view)")
    p.add_argument("--background-seconds", type=float, default=2.0)
    p.add_argument("--pose-seconds", type=float, default=2.0,
                   help="time to take the initial pose before tracking starts")
    p.add_argument("--seconds", type=float, help="stop after this long (default: until closed)")
    p.add_argument("--record", help="write the pose recording here (JSON Lines)")
    p.add_argument("--video", help="write what is shown to this mp4")
    p.add_argument("--window", action="store_true", help="show a window")
    p.add_argument("--loop-files", action="store_true", help="restart video-file devices")
    p.set_defaults(func=run)


def run(args) -> int:
    import cv2

    from app.live.capture import CameraSet, capture_plates, load_plates
    from app.live.loop import Loop, RealClock
    from app.live.session import Session
    from app.render.scene import SceneRenderer
    from mocap.engine import Engine
    from mocap.model import Body, PoseWriter, Rig
    from physics.config import PhysicsConfig
    from physics.world import World

    rig = Rig.load(args.rig)
    body = Body.load(args.body) if args.body else Body.default()
    cameras = CameraSet(rig, loop=args.loop_files)
    window = video = writer = None
    try:
        cameras.wait_first()
        if args.background:
            plates = load_plates(args.background, rig)
        else:
            print(f"step out of view: capturing the empty scene for {args.background_seconds} s")
            plates = capture_plates(cameras, RealClock(), args.background_seconds)
        print(f"stand in the initial pose (arms spread, facing the cameras): "
              f"{args.pose_seconds} s")
        time.sleep(args.pose_seconds)
        engine = Engine(rig, body, plates)
        world = World(PhysicsConfig.load(), body)
        renderer = SceneRenderer(size=(960, 540))
        if args.record:
            writer = PoseWriter(args.record, fps=rig.fps, source=f"kickcap play {args.rig}")
        if args.window:
            from app.render.window import Window

            window = Window("kickcap play")
        stopped_seen: set[str] = set()

        def source(index):
            frames, stopped = cameras.latest()
            for name in set(stopped) - stopped_seen:
                print(f"camera '{name}' stopped delivering; going on with the others")
            stopped_seen.update(stopped)
            return frames

        def sink(picture, pose):
            nonlocal video
            if writer is not None:
                writer.write(pose)
            if picture is None:
                return
            skew = cameras.skew_ms[-1] if cameras.skew_ms else float("nan")
            cv2.putText(picture, f"camera skew {skew:.0f} ms", (8, picture.shape[0] - 10),
                        cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1, cv2.LINE_AA)
            if args.video:
                if video is None:
                    video = cv2.VideoWriter(args.video, cv2.VideoWriter_fourcc(*"mp4v"),
                                            rig.fps, (picture.shape[1], picture.shape[0]))
                video.write(picture)
            if window is not None:
                window.show(picture)

        clock = RealClock()
        session = Session(lambda fps, **st: Loop(fps, clock, **st), source, engine, world,
                          renderer, sinks=[sink], fps=rig.fps)
        frames = int(args.seconds * rig.fps) if args.seconds else None

        def until():
            return (window is not None and window.closed) or cameras.ended

        stats = session.run(frames=frames, until=until)
        world.close()
    finally:
        cameras.close()
        if writer is not None:
            writer.close()
        if video is not None:
            video.release()
        if window is not None:
            window.close()
    s = stats.summary()
    skew = np.asarray(cameras.skew_ms) if cameras.skew_ms else np.zeros(1)
    print(f"kickcap play: {s['frames']} frames, {s['dropped']} dropped, {s['fps']:.1f} fps; "
          f"camera skew median {np.median(skew):.0f} ms, p95 {np.percentile(skew, 95):.0f} ms; "
          f"kicks {len(session.log.kicks)}")
    if stopped_seen:
        print(f"  cameras that stopped: {sorted(stopped_seen)}")
    return 0
