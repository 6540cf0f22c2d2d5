"""``kickcap fuse --rig RIG``: the cluster's fusion, physics and picture on the 15 fps
clock, fed by ``kickcap node`` processes over Zenoh (docs/cluster.md).

It listens (``--listen``, loopback by default), waits for every camera's node
(``--join-seconds``), starts the session and then, each slot of the clock, fuses the
newest group of records that is complete or has waited long enough
(:mod:`app.nodes.fusion`), steps the avatar and draws the picture. A slot in which no
new group came holds the last pose. ``--out`` writes one line per fused frame (its
number from the capture stamp; frames never fused are gaps). The summary (and
``--json``) gives each node's clock offset, latency and skew, who stopped and came
back, and the fusion's latency and throughput.
"""

from __future__ import annotations

import json
import time

import numpy as np

from mocap.errors import InputError


def register(sub) -> None:
    p = sub.add_parser("fuse", help="the cluster's fusion: records from 'kickcap node' "
                       "processes -> poses, avatar and ball")
    p.add_argument("--rig", required=True, help="the rig YAML (the same file as the nodes')")
    p.add_argument("--listen", default="127.0.0.1:7447",
                   help="HOST:PORT to listen on (default %(default)s; beyond loopback "
                        "needs --keys)")
    p.add_argument("--keys", help="folder made by 'kickcap keys' (TLS with certificates)")
    p.add_argument("--body", help="body.yaml (default configs/body.yaml)")
    p.add_argument("--out", help="write the pose recording here (JSON Lines)")
    stop = p.add_mutually_exclusive_group()
    stop.add_argument("--frames", type=int, help="stop after this many fused frames")
    stop.add_argument("--seconds", type=float, help="stop after this long on the clock")
    p.add_argument("--join-seconds", type=float, default=10.0,
                   help="how long to wait for every camera's node before starting "
                        "(default %(default)s)")
    p.add_argument("--wait-ms", type=float, default=100.0,
                   help="how long a frame waits for a late camera's record before it is "
                        "fused without it (default %(default)s)")
    p.add_argument("--window", action="store_true", help="show a window")
    p.add_argument("--video", help="write what is shown to this mp4")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.set_defaults(func=run)


def run(args) -> int:
    from app.nodes import transport, wire
    from app.nodes.fusion import Fusion
    from mocap.model import Body, Rig

    if args.frames is not None and args.frames < 1:
        raise InputError(f"--frames: expected a positive count, got {args.frames}")
    if args.seconds is not None and not args.seconds > 0:
        raise InputError(f"--seconds: expected a positive number, got {args.seconds}")
    rig = Rig.load(args.rig)
    body = Body.load(args.body) if args.body else Body.default()
    conf = transport.fusion_config(args.listen, args.keys)
    session = transport.open_session(conf, f"cannot listen on {args.listen}")
    say = (lambda m: None) if args.json else (lambda m: print(m, flush=True))
    try:
        fusion = Fusion(rig, wire.rig_name(args.rig), body, session,
                        wait_s=args.wait_ms / 1000.0)
        say(f"kickcap fuse: listening on {args.listen} for rig '{fusion.keys.rig}' "
            f"({len(rig)} cameras){' with TLS' if args.keys else ''}")
        missing = fusion.wait_for_nodes(args.join_seconds)
        if missing:
            say(f"starting without cameras {', '.join(missing)} (no node after "
                f"{args.join_seconds:.0f} s; they join when they come)")
        fusion.start()
        try:
            summary = _session(args, rig, body, fusion, say)
        finally:
            fusion.close()
    finally:
        session.close()
    _report(args, summary)
    return 0


class _Stages:
    """The fusion as a :class:`app.live.session.Session`'s source and engine: the source
    takes the slot's group of records, the engine fuses it (or holds the last pose)."""

    def __init__(self, fusion, rig, pictures: bool, on_pose) -> None:
        from mocap.engine import Diagnostics
        from mocap.model import Pose

        self.fusion, self.rig, self.pictures, self.on_pose = fusion, rig, pictures, on_pose
        self.group = None
        self.last = Pose(np.full((14, 3), np.nan), np.zeros(14), t=0.0, frame=0)
        self.diagnostics = Diagnostics()
        self.masks: dict = {c.name: None for c in rig}
        self.said = 0

    def source(self, index: int) -> dict:
        # wait for a group up to half a slot: the rest is the fusion's and the physics'
        self.group = self.fusion.next_group(0.5 / self.rig.fps)
        if self.group is not None and self.pictures:
            import cv2

            self.masks = {c.name: (cv2.cvtColor(r.mask, cv2.COLOR_GRAY2BGR)
                                   if (r := self.group.records.get(c.name)) is not None
                                   and r.mask is not None else None) for c in self.rig}
        return self.masks

    def process(self, frames, t=None):
        from mocap.model import Pose

        if self.group is not None:
            self.last = self.fusion.fuse(self.group)
            self.diagnostics = self.fusion.engine.diagnostics
            self.on_pose(self.last)
        p = self.last
        return Pose(p.positions, p.confidence, t=p.t, frame=p.frame)


def _session(args, rig, body, fusion, say) -> dict:
    from app.live.loop import Loop, RealClock
    from app.live.session import Session, VideoSink
    from app.render.scene import SceneRenderer
    from mocap.model import PoseWriter
    from physics.config import PhysicsConfig
    from physics.world import World

    world = World(PhysicsConfig.load(), body)
    pictures = bool(args.video or args.window)
    renderer = SceneRenderer(size=(960, 540)) if pictures else None
    out = (PoseWriter(args.out, fps=rig.fps, source=f"kickcap fuse {args.rig}")
           if args.out else None)
    video = VideoSink(args.video, rig.fps) if args.video else None
    window = None
    if args.window:
        from app.render.window import Window

        window = Window("kickcap fuse")
    state = {"fused": 0, "next": 0}

    def on_pose(pose):
        state["fused"] += 1
        if out is not None and pose.frame >= state["next"]:
            for k in range(state["next"], pose.frame):
                out.write_gap(k, k / rig.fps, "not fused")
            out.write(pose)
            state["next"] = pose.frame + 1

    stages = _Stages(fusion, rig, pictures, on_pose)

    def sink(picture, pose):
        new = fusion.messages[stages.said:]
        stages.said += len(new)
        for line in new:
            say(line)
            session.log.messages.append(line)
        if picture is None:
            return
        _node_lines(picture, fusion.node_summary())
        if video is not None:
            video.write(picture)
        if window is not None:
            window.show(picture)

    # the slots start half a slot after the frames' capture times: a frame's records
    # (some 25-40 ms after capture here) are then there when its slot asks, or within
    # the half slot its capture stage waits
    time.sleep(max(0.0, fusion.epoch + 0.5 / rig.fps - fusion.clock()))
    clock = RealClock()
    session = Session(lambda fps, **st: Loop(fps, clock, **st), stages.source, stages, world,
                      renderer, sinks=[sink], fps=rig.fps, keep_poses=False,
                      status=lambda: {c: "no node" if not n.live else "no record"
                                      for c, n in fusion.nodes.items()})
    said = {"t": -1.0}

    def announce(st):  # the session's epoch once a second (a slot dropped or not)
        if st.t - said["t"] >= 1.0:
            fusion.announce()
            said["t"] = st.t

    session.loop.add_hook("after_frame", announce)
    slots = int(round(args.seconds * rig.fps)) if args.seconds else None

    def stop():
        return ((window is not None and window.closed) or fusion.ended
                or (args.frames is not None and state["fused"] >= args.frames))

    t0 = time.perf_counter()
    try:
        stats = session.run(frames=slots, until=stop)
    finally:
        world.close()
        if out is not None:
            out.close()
        if video is not None:
            video.close()
        if window is not None:
            window.close()
    wall = time.perf_counter() - t0
    s = stats.summary()
    lat = np.asarray(fusion.latency_ms) if fusion.latency_ms else np.zeros(1)
    return {
        "seconds": round(stats.duration_s, 2), "slots": s["frames"] + s["dropped"], **s,
        "fused": state["fused"], "fused_fps": round(state["fused"] / max(wall, 1e-9), 2),
        "skipped_groups": fusion.skipped,
        "latency_ms": {"median": round(float(np.median(lat)), 1),
                       "p95": round(float(np.percentile(lat, 95)), 1)},
        "nodes": fusion.node_summary(), "events": list(fusion.events),
        "messages": list(fusion.messages),
        "kicks": len(session.log.kicks),
        "recording_lines": (out.frames + 1) if out is not None else None,
    }


def _node_lines(picture, nodes: dict) -> None:
    """Each node's state at the top right of the picture, in place."""
    import cv2

    x = picture.shape[1] - 330
    for i, (cam, n) in enumerate(nodes.items()):
        if not n["live"]:
            text, colour = f"{cam}: no node", (0, 0, 255)
        else:
            lat = n["latency_ms"]["median"] if n["latency_ms"] else float("nan")
            skew = n["skew_ms"]["median"] if n["skew_ms"] else float("nan")
            off = n["offset_ms"] if n["offset_ms"] is not None else float("nan")
            text, colour = (f"{cam}: lat {lat:.0f} skew {skew:.0f} off {off:+.0f} ms",
                            (255, 255, 255))
        cv2.putText(picture, text, (x, 22 + 20 * i), cv2.FONT_HERSHEY_SIMPLEX, 0.45, colour,
                    1, cv2.LINE_AA)


def _report(args, s: dict) -> None:
    if args.json:
        print(json.dumps(s))
        return
    print(f"kickcap fuse: {s['slots']} slots in {s['seconds']:.0f} s: {s['frames']} frames, "
          f"{s['dropped']} dropped, {s['fps']:.1f} fps; {s['fused']} fused "
          f"({s['fused_fps']:.1f} a second), {s['skipped_groups']} stale groups skipped; "
          f"capture to pose {s['latency_ms']['median']} ms median, "
          f"{s['latency_ms']['p95']} ms p95; kicks {s['kicks']}")
    for cam, n in s["nodes"].items():
        lat = n["latency_ms"] or {"median": None, "p95": None}
        skew = n["skew_ms"] or {"median": None, "p95": None}
        print(f"  {cam}: {n['records']} records, {n['used']} used, {n['late']} late; "
              f"offset {n['offset_ms']} ms, latency {lat['median']} / {lat['p95']} ms, "
              f"skew {skew['median']} / {skew['p95']} ms (median / p95)"
              + ("" if n["live"] else "; not live at the end"))
    for e in s["events"]:
        if e["type"] not in ("joined", "ended"):
            print(f"  t {e['t']:.1f} s: camera {e['camera']}: {e['type']}"
                  + (f" ({e['why']})" if "why" in e else "")
                  + (f" after {e['after_s']} s" if "after_s" in e else ""))
    if args.out:
        print(f"  wrote {args.out} ({s['recording_lines']} lines)")
