"""``kickcap node --rig RIG --camera NAME (--device DEV | --take TAKE)``: one camera's
capture and per-camera analysis, sending its records to ``kickcap fuse`` over Zenoh
(docs/cluster.md). Without ``--fusion`` the node finds the fusion by scouting.
"""

from __future__ import annotations

import json
import time

import numpy as np

from mocap.errors import InputError


def register(sub) -> None:
    p = sub.add_parser("node", help="one camera's node of the cluster: capture and analysis, "
                       "records to 'kickcap fuse'")
    p.add_argument("--rig", required=True, help="the rig YAML (the same file as the fusion's)")
    p.add_argument("--camera", required=True, help="this node's camera, by its name in the rig")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--device", help="the camera: a cv2.VideoCapture index, URL or file")
    src.add_argument("--take", help="a take directory: play this camera's video from it")
    p.add_argument("--fusion", help="the fusion's HOST:PORT (default: found by scouting)")
    p.add_argument("--keys", help="folder made by 'kickcap keys' (TLS; needed beyond "
                   "loopback)")
    p.add_argument("--background", help="folder of <camera>.png empty-scene plates "
                   "(default: the take's, or captured now with nobody in view)")
    p.add_argument("--background-seconds", type=float, default=2.0)
    p.add_argument("--lockstep", action="store_true",
                   help="with --take: analyse each frame once the last frame's pose is back "
                        "(the engine's own poses, frame for frame, at whatever rate that "
                        "allows)")
    p.add_argument("--loop", action="store_true",
                   help="play the take (or a video file as --device) again from the start "
                        "at its end, until --frames or stopped")
    p.add_argument("--frames", type=int, help="stop after this many frames")
    p.add_argument("--seconds", type=float, help="with --device: stop after this long")
    p.add_argument("--no-floor-test", action="store_true",
                   help="judge this view's shadows alone (no blocks from the other nodes)")
    p.add_argument("--join-seconds", type=float, default=20.0,
                   help="how long to look for the fusion (default %(default)s)")
    p.add_argument("--clock-offset-ms", type=float, default=0.0,
                   help="add this to the node's clock (to try the offset measurement on "
                        "one machine)")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.set_defaults(func=run)


def run(args) -> int:
    from app.nodes import transport, wire
    from app.nodes.node import CameraNode, Refused, play_device, play_take
    from mocap.model import Rig

    if args.frames is not None and args.frames < 1:
        raise InputError(f"--frames: expected a positive count, got {args.frames}")
    if args.lockstep and not args.take:
        raise InputError("--lockstep: only with --take (a live camera does not wait)")
    if args.seconds is not None and (args.take or not args.seconds > 0):
        raise InputError("--seconds: a positive number, with --device (a take plays its "
                         "frames: use --frames)")
    if not args.background_seconds > 0:
        raise InputError(f"--background-seconds: expected a positive number, got "
                         f"{args.background_seconds}")
    rig = Rig.load(args.rig)
    if args.camera not in rig.names:
        raise InputError(f"--camera {args.camera}: not in {args.rig} (cameras: "
                         f"{', '.join(rig.names)})")
    offset = args.clock_offset_ms / 1000.0

    def clock():
        return time.time() + offset

    source, plate = _source(args, rig, clock)
    conf = transport.node_config(args.fusion, args.keys, args.join_seconds)
    session = transport.open_session(
        conf, f"camera {args.camera}: cannot reach the fusion"
        + (f" at {args.fusion}" if args.fusion else ""))
    node = CameraNode(rig, wire.rig_name(args.rig), args.camera, plate, session, clock=clock,
                      floor_test=not args.no_floor_test, lockstep=args.lockstep,
                      say=lambda m: print(m, flush=True))
    try:
        try:
            node.join(args.join_seconds)
        except Refused as err:
            print(f"kickcap node: {err}", flush=True)
            return 2
        if not args.json:
            print(f"camera {args.camera}: joined the fusion (clock offset "
                  f"{node.stats.offset_ms:+.1f} ms, round trip {node.stats.rtt_ms:.1f} ms)",
                  flush=True)
        if args.take:
            play_take(node, lambda: source.reader(args.camera), len(source), args.frames,
                      args.loop)
        else:
            try:
                play_device(node, source, args.frames, args.seconds)
            finally:
                source.close()
    finally:
        node.close()
        session.close()
    st = node.stats
    waits = np.asarray(st.floor_waits_ms) if st.floor_waits_ms else np.zeros(1)
    summary = {"camera": args.camera, "frames": st.frames, "skipped": st.skipped,
               "offset_ms": round(st.offset_ms, 2), "rtt_ms": round(st.rtt_ms, 2),
               "floor_wait_ms": {"median": round(float(np.median(waits)), 2),
                                 "p95": round(float(np.percentile(waits, 95)), 2)},
               "floor_incomplete": st.floor_missing}
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"camera {args.camera}: {st.frames} frames sent, {st.skipped} skipped (late); "
              f"clock offset {st.offset_ms:+.1f} ms (round trip {st.rtt_ms:.1f} ms); "
              f"floor blocks waited {summary['floor_wait_ms']['median']} ms median")
    return 0


def _source(args, rig, clock):
    """(source, plate): the Take for a take, a started Grabber for a device."""
    from app.live.capture import Grabber

    name = args.camera
    if args.take:
        from app.take import Take

        take = Take.open(args.take)
        if args.background:
            plate = _plate_file(args.background, rig, name)
        elif take.backgrounds is not None:
            plate = take.backgrounds[name]
        else:
            raise InputError(f"{args.take}: the take has no background/ plates; give "
                             f"--background DIR")
        _check_plate(plate, rig, name, args.rig)
        return take, plate
    device = int(args.device) if str(args.device).isdigit() else args.device
    grabber = Grabber(name, device, clock=clock, loop=args.loop)
    try:
        return grabber, _device_plate(args, rig, name, grabber)
    except BaseException:
        grabber.close()
        raise


def _device_plate(args, rig, name, grabber):
    """The plate of a live camera: loaded (``--background``), or the median of its
    frames over ``--background-seconds`` with nobody in view."""
    if args.background:
        plate = _plate_file(args.background, rig, name)
    else:
        print(f"camera {name}: step out of view: capturing the empty scene for "
              f"{args.background_seconds} s", flush=True)
        shots, end = [], time.monotonic() + args.background_seconds
        while time.monotonic() < end or not shots:
            got = grabber.newest()
            if got is not None:
                shots.append(got.image)
            time.sleep(args.background_seconds / 15)
            if time.monotonic() > end + 5 and not shots:
                raise OSError(f"camera {name}: no frame from device {args.device!r} in "
                              f"{args.background_seconds + 5:.0f} s")
        plate = np.median(np.stack(shots), axis=0).astype(np.uint8)
    _check_plate(plate, rig, name, args.rig)
    return plate


def _check_plate(plate, rig, name, rig_path) -> None:
    w, h = rig[name].size
    if plate.shape[:2] != (h, w):
        raise InputError(f"background of camera '{name}' is {plate.shape[1]}x"
                         f"{plate.shape[0]}; {rig_path} field 'size' says {w}x{h}")


def _plate_file(folder, rig, name):
    from app.live.capture import load_plates

    return load_plates(folder, rig.subset([name]))[name]
