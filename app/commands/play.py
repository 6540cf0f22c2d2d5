"""``kickcap play --rig RIG`` or ``kickcap play --studio``: live cameras -> engine ->
avatar kicking the ball, on the 15 fps clock.

The paper's workflow: step out of view (the empty scene is captured as the
background, or ``--background DIR`` gives the plates), stand in the initial pose
(arms spread, facing the side cameras), then play. Each camera has a grabber thread
keeping its newest frame (``app.live.capture``); the inter-camera skew is measured and
shown. Every frame is checked before the engine sees it (``app.live.monitor``): a
camera that drops frames, stops, freezes, delivers a bad frame or moves is reported
once, by name and time, and the loop goes on with the others; a change of light is
scaled back. ``--record poses.jsonl`` writes one line per slot of the clock as it
goes (a dropped slot is an explicit gap), flushed, so a kill at any moment leaves a
readable recording.

``--studio`` plays the virtual studio's cameras as live ones (the way to try ``play``
without cameras, and to test a long session): the studio renders each slot in its
own process, ``--faults`` injects faults as the frames are delivered
(``app.live.faults``), and the summary says what was injected, what was reported,
how fast the person was found again after leaving, and the process's memory.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

from mocap.engine.measure import HOLD_SECONDS, MEASURE, hold_tracker, measure_body
from mocap.errors import InputError

STUDIO_RIG = "configs/studio.yaml"
STUDIO_PROGRAM = "walk:6,kick,punch,dance_a:6,kick,walk:4,punch"
DETECTED_AS = {"drop": ("drop", "unplug"), "unplug": ("unplug",), "freeze": ("freeze",),
               "corrupt": ("corrupt",), "bump": ("moved",), "leave": ("leave",),
               "light": ("light",)}


def register(sub) -> None:
    p = sub.add_parser("play", help="live capture from the rig's cameras (or the studio's), "
                       "avatar kicks the ball")
    p.add_argument("--rig", help="rig YAML with a 'device' per camera (with --studio: the "
                   f"studio's cameras, default {STUDIO_RIG})")
    p.add_argument("--studio", action="store_true",
                   help="the virtual studio as the rig's cameras, played as live")
    p.add_argument("--faults", help="with --studio: inject faults as frames are delivered: "
                   "'all' or a list of drop,freeze,corrupt,unplug,leave,light,bump")
    p.add_argument("--program", default=STUDIO_PROGRAM,
                   help="with --studio: the actor's clips (default %(default)s)")
    p.add_argument("--seed", type=int, default=0,
                   help="with --studio: seeds the sensor noise and the faults")
    p.add_argument("--body", help="body.yaml, or 'measure' (default: the person measured "
                   "in the initial pose, mocap/engine/measure.py; with --studio the actor "
                   "is configs/body.yaml's person, or this file's)")
    p.add_argument("--background", help="folder of <camera>.png empty-scene plates "
                   "(default: capture them now, with nobody in view)")
    p.add_argument("--background-seconds", type=float, default=2.0)
    p.add_argument("--pose-seconds", type=float, default=2.0,
                   help="time to take the initial pose before tracking starts")
    p.add_argument("--seconds", type=float,
                   help="stop after this long (default: until closed; --studio: 60)")
    p.add_argument("--record", help="write the pose recording here (JSON Lines)")
    p.add_argument("--video", help="write what is shown to this mp4")
    p.add_argument("--window", action="store_true", help="show a window")
    p.add_argument("--loop-files", action="store_true", help="restart video-file devices")
    p.add_argument("--processes", type=int, default=2, choices=(1, 2),
                   help="2: part of the per-camera analysis in a child process, both cores "
                        "for the engine (default %(default)s)")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.set_defaults(func=run)


def run(args) -> int:
    if args.seconds is not None and not args.seconds > 0:
        raise InputError(f"--seconds: expected a positive number, got {args.seconds}")
    if args.studio:
        return _play_studio(args)
    if args.faults:
        raise InputError("--faults: faults are injected into the studio's cameras; add --studio")
    if not args.rig:
        raise InputError("--rig: give the rig of your cameras (or --studio to play the "
                         "virtual studio's)")
    return _play_cameras(args)


def _play_cameras(args) -> int:
    from app.live.capture import CameraSet, capture_plates, load_plates
    from app.live.loop import RealClock
    from mocap.engine import Engine, EngineParams
    from mocap.model import Body, Rig

    rig = Rig.load(args.rig)
    given = args.body and args.body != MEASURE
    body = Body.load(args.body) if given else Body.default()
    measured = None
    cameras = CameraSet(rig, loop=args.loop_files)
    try:
        cameras.wait_first()
        if args.background:
            plates = load_plates(args.background, rig)
        else:
            print(f"step out of view: capturing the empty scene for {args.background_seconds} s")
            plates = capture_plates(cameras, RealClock(), args.background_seconds)
        print(f"stand in the initial pose (arms spread, facing the cameras): "
              f"{args.pose_seconds} s")
        time.sleep(max(0.0, args.pose_seconds - (0.0 if given else HOLD_SECONDS)))
        if not given:  # the pose's last second measures the person (who holds it)
            print("hold still: measuring you")
            hold = _hold_frames(cameras, rig.fps)
            body, measured = _measured(args, lambda: measure_body(
                hold_tracker(rig, plates, hold), source=f"the cameras of {args.rig}"))

        def source(index):
            frames, _ = cameras.latest()
            return frames

        def skew():
            return cameras.skew_ms[-1] if cameras.skew_ms else float("nan")

        with Engine(rig, body, plates, EngineParams(processes=args.processes)) as engine:
            summary = _session(args, rig, body, plates, source, engine,
                               until=lambda: cameras.ended, skew=skew, measured=measured)
    finally:
        cameras.close()
    skews = np.asarray(cameras.skew_ms) if cameras.skew_ms else np.zeros(1)
    summary["camera_skew_ms"] = {"median": round(float(np.median(skews)), 1),
                                 "p95": round(float(np.percentile(skews, 95)), 1)}
    _report(args, summary)
    return 0


def _play_studio(args) -> int:
    from app.live import footage
    from app.live.faults import FaultyCameras, away, parse_faults, plan_faults
    from mocap.engine import Engine, EngineParams
    from mocap.model import Body, Rig

    kinds = parse_faults(args.faults)
    rig = Rig.load(args.rig or STUDIO_RIG)
    given = args.body and args.body != MEASURE
    body = Body.load(args.body) if given else Body.default()  # the actor's
    seconds = args.seconds or 60.0
    faults = plan_faults(kinds, seconds, rig.names, args.seed, rig.fps)
    # cameras cost nothing in real use: the footage is rendered ahead (cached) and the
    # loop has both cores, as it would with real cameras
    take = footage.prepare(rig, body, args.program, args.seed, seconds + 1.0 / rig.fps,
                           away(faults), progress=not args.json)
    with footage.TakePlayer(take) as player:
        source = FaultyCameras(player, rig, faults, args.seed)
        plates = player.backgrounds()  # the empty room, as `play` captures it
        measured = None
        if not given:  # the engine measures the actor from the footage's first second
            from app.take import Take
            from app.tracking import measure_take

            body, measured = _measured(args, lambda: measure_take(Take.open(take)))
        with Engine(rig, body, plates, EngineParams(processes=args.processes)) as engine:
            summary = _session(args, rig, body, plates, source, engine, seconds=seconds,
                               truth_of=source.truth_of, measured=measured)
    summary["footage"] = str(take)
    summary["injected"] = [f.to_json() for f in faults]
    # a fault whose every frame fell in slots the loop dropped never reached anyone
    summary["undelivered"] = [f.to_json() for f in faults if f not in source.delivered]
    summary["missed"] = [f.to_json() for f in faults if f in source.delivered
                         and not _detected(f, summary["faults"], rig.fps)]
    _report(args, summary)
    return 0


def _hold_frames(cameras, fps: float) -> list[dict]:
    """The cameras' frame sets over :data:`HOLD_SECONDS`, one per slot of the clock."""
    out = []
    for _ in range(max(1, int(round(HOLD_SECONDS * fps)))):
        frames, _ = cameras.latest()
        out.append(dict(frames))
        time.sleep(1.0 / fps)
    return out


def _measured(args, measure):
    """``measure()``'s body and :class:`~mocap.engine.measure.Measurement`; where it
    cannot be measured, configs/body.yaml with a warning (an error with --body
    measure)."""
    from mocap.engine.measure import MeasureError
    from mocap.model import Body

    try:
        m = measure()
    except MeasureError as e:
        if args.body == MEASURE:
            raise
        print(f"kickcap play: warning: {e} -- tracking with configs/body.yaml",
              file=sys.stderr)
        return Body.default(), None
    print(f"measured the person: {m.height:.3f} m tall", file=sys.stderr)
    return m.body, m


def _detected(fault, reported: list[dict], fps: float) -> bool:
    """Was an injected fault reported: an episode of its kind, on its camera, begun
    while it lasted (or within 5 s after its start, for what takes checks to see)?"""
    end = fault.t + (fault.length if math.isfinite(fault.length) else 0.0)
    return any(e["type"] in DETECTED_AS[fault.type] and e["camera"] == fault.camera
               and fault.t - 1.0 / fps <= e["t"] <= max(end, fault.t + 5.0)
               for e in reported)


def _session(args, rig, body, plates, source, engine, seconds=None, until=None,
             truth_of=None, skew=None, measured=None) -> dict:
    """Run the session on the real-time clock; returns its summary."""
    import cv2

    from app.live.loop import Loop, RealClock
    from app.live.monitor import CameraMonitor
    from app.live.session import Session, VideoSink
    from app.render.scene import SceneRenderer
    from physics.config import PhysicsConfig
    from physics.world import World

    seconds = seconds if seconds is not None else args.seconds
    world = World(PhysicsConfig.load(), body)
    renderer = SceneRenderer(size=(960, 540)) if (args.video or args.window) else None
    header = measured.header() if measured is not None else {"body": body.to_dict()}
    recorder = (SlotRecorder(args.record, rig.fps, f"kickcap play {args.rig or STUDIO_RIG}",
                             truth_of, header) if args.record else None)
    video = VideoSink(args.video, rig.fps) if args.video else None
    window = None
    if args.window:
        from app.render.window import Window

        window = Window("kickcap play")
    memory = {"first_minute": None}
    slots = int(round(seconds * rig.fps)) if seconds else None
    # the poses, for scoring against the studio's truth at the end (allocated once)
    est = (np.full((slots, 14, 3), np.nan, np.float32)
           if truth_of is not None and slots else None)
    monitor = CameraMonitor(rig, plates)
    log_said = 0

    def sink(picture, pose):
        nonlocal log_said
        if recorder is not None:
            recorder.write(pose)
        if est is not None and pose.frame < len(est):
            est[pose.frame] = pose.positions
        for line in session.log.messages[log_said:]:
            if not args.json:
                print(line)
        log_said = len(session.log.messages)
        if memory["first_minute"] is None and pose.frame >= 60 * rig.fps:
            memory["first_minute"] = rss_mb()
        if picture is None:
            return
        if skew is not None:
            cv2.putText(picture, f"camera skew {skew():.0f} ms", (8, picture.shape[0] - 10),
                        cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1, cv2.LINE_AA)
        if video is not None:
            video.write(picture)
        if window is not None:
            window.show(picture)

    clock = RealClock()
    session = Session(lambda fps, **st: Loop(fps, clock, **st), source, engine, world,
                      renderer, sinks=[sink], fps=rig.fps, monitor=monitor,
                      keep_poses=False)

    def stop():
        return (window is not None and window.closed) or (until is not None and until())

    try:
        stats = session.run(frames=slots, until=stop)
    finally:
        world.close()
        if recorder is not None:
            recorder.close(session.loop.stats.frames + session.loop.stats.dropped)
        if video is not None:
            video.close()
        if window is not None:
            window.close()
    s = stats.summary()
    log = session.log
    summary = {
        "seconds": round(stats.duration_s, 2),
        "slots": s["frames"] + s["dropped"],
        **s,
        "faults": [e.to_json() for e in monitor.all_episodes()],
        "kicks": len(log.kicks),
        "lost_frames": log.lost,
        "rss_mb_first_minute": memory["first_minute"],
        "rss_mb_end": rss_mb(),
        "recording_lines": recorder.lines if recorder is not None else None,
    }
    if est is not None:
        from app.live.faults import score_session

        gt = np.full(est.shape, np.nan)
        for k in range(len(gt)):
            t = truth_of(k)
            if t is not None:
                gt[k] = t.positions
        summary.update(score_session(est.astype(np.float64), gt, rig.fps,
                                     getattr(source, "faults", [])))
    return summary


class SlotRecorder:
    """The pose recording of a live session: one line per slot of the clock, written
    and flushed as it goes; a slot the loop dropped is an explicit gap. With
    ``truth_of`` (slot -> Pose or None), the studio's truth goes slot for slot to
    ``<stem>.truth.jsonl``, dropped slots included (a gap, ``"out of view"``, while
    nobody is in view)."""

    def __init__(self, path, fps: float, source: str, truth_of=None,
                 header: dict | None = None) -> None:
        from mocap.model import PoseWriter

        self.path = Path(path)
        self.fps = fps
        self.out = PoseWriter(self.path, fps=fps, source=source, **(header or {}))
        self.truth = (PoseWriter(self.path.with_suffix(".truth.jsonl"), fps=fps,
                                 source=f"{source} (the studio's truth)")
                      if truth_of is not None else None)
        self.truth_of = truth_of
        self.next = 0

    @property
    def lines(self) -> int:
        return self.out.frames + 1

    def _write_truth(self, k: int) -> None:
        if self.truth is None:
            return
        t = self.truth_of(k)
        if t is None:
            self.truth.write_gap(k, k / self.fps, "out of view")
        else:
            self.truth.write(type(t)(t.positions, t.confidence, t=k / self.fps, frame=k))

    def _gaps(self, upto: int) -> None:
        for k in range(self.next, upto):
            self.out.write_gap(k, k / self.fps)
            self._write_truth(k)
        self.next = max(self.next, upto)

    def write(self, pose) -> None:
        self._gaps(pose.frame)
        self.out.write(pose)
        self._write_truth(pose.frame)
        self.next = pose.frame + 1

    def close(self, slots: int) -> None:
        self._gaps(slots)
        self.out.close()
        if self.truth is not None:
            self.truth.close()


def rss_mb() -> float:
    """Resident memory of this process and its children (the studio, the engine's
    analysis), MiB (Linux: /proc; elsewhere this process's peak)."""
    def one(pid) -> int:
        try:
            with open(f"/proc/{pid}/statm") as f:
                return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
        except (OSError, ValueError, IndexError):
            return 0

    if not os.path.exists("/proc/self/statm"):
        import resource

        return round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1)
    pids = [os.getpid()]
    try:
        for task in os.listdir("/proc/self/task"):
            with open(f"/proc/self/task/{task}/children") as f:
                pids += [int(x) for x in f.read().split()]
    except OSError:
        pass
    return round(sum(one(p) for p in pids) / 2**20, 1)


def _report(args, s: dict) -> None:
    if args.json:
        print(json.dumps(s))
        return
    print(f"kickcap play: {s['slots']} slots in {s['seconds']:.0f} s: {s['frames']} frames, "
          f"{s['dropped']} dropped, {s['fps']:.1f} fps; kicks {s['kicks']}")
    if "camera_skew_ms" in s:
        print(f"  camera skew median {s['camera_skew_ms']['median']:.0f} ms, "
              f"p95 {s['camera_skew_ms']['p95']:.0f} ms")
    print(f"  faults reported: {len(s['faults'])}" + (
        f" (injected {len(s['injected'])}, not reported {len(s['missed'])}, in dropped "
        f"slots only {len(s['undelivered'])})"
        if "injected" in s else ""))
    if "reacquire_frames_max" in s:
        print(f"  person found again after leaving: {s['reacquire_frames_max']} frames at "
              f"most; torso error median {s['torso_error_mm']['median']} mm")
    print(f"  memory {s['rss_mb_first_minute']} MiB after the first minute, "
          f"{s['rss_mb_end']} MiB at the end")
    if args.record:
        print(f"  wrote {args.record} ({s['recording_lines']} lines)")
