"""Per-camera analysis in its own process, talking to fusion over ZeroMQ.

As in the paper's PC cluster (one PC per camera), each camera runs an analysis
worker: it reads its own frames, runs :class:`mocap.views.analyzer.ViewAnalyzer` and PUSHes a
small record (JSON header + silhouette PNG) to the fusion process. Fusion PUBlishes
each new 3D pose back; a worker projects it into its own view as the next frame's
hints. Sockets::

    worker  PUSH --records--> PULL  fusion
    worker  SUB  <--poses---- PUB   fusion

A frame is fused when every expected camera has sent its record for it, or when a
newer frame has arrived from the rest (a camera that lags or died is fused without).

Each worker judges its silhouettes alone: the cross-view shadow test
(:mod:`mocap.views.floor`) needs every view's image in one place, so the cluster gives
the poses of an engine with ``EngineParams(floor_test=False)``.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Iterator

import numpy as np

from mocap.engine import Engine, EngineParams
from mocap.model import Body, Pose, Rig
from mocap.views import Background, ViewAnalyzer, record_from_wire, record_to_wire, view_hints


def _zmq():
    try:
        import zmq
    except ImportError as err:  # pragma: no cover - pyzmq is a dependency
        raise ImportError("distributed analysis needs pyzmq (pip install pyzmq)") from err
    return zmq


def run_worker(
    rig: Rig,
    camera: str,
    background: np.ndarray,
    frames: Iterable[np.ndarray],
    records_addr: str,
    poses_addr: str,
    hint_wait_s: float = 0.0,
) -> int:
    """Analyse one camera's frames and push the records; returns frames sent.

    Args:
        frames: this camera's images in capture order (index = frame number).
        records_addr: the fusion's PULL address, e.g. ``tcp://127.0.0.1:5555``.
        poses_addr: the fusion's PUB address, e.g. ``tcp://127.0.0.1:5556``.
        hint_wait_s: how long to wait for the previous frame's pose before analysing
            the next frame (0: use whatever pose arrived, as a live system would).
    """
    zmq = _zmq()
    cam = rig[camera]
    ctx = zmq.Context.instance()
    push = ctx.socket(zmq.PUSH)
    push.connect(records_addr)
    sub = ctx.socket(zmq.SUB)
    sub.setsockopt(zmq.SUBSCRIBE, b"")
    sub.connect(poses_addr)
    analyzer = ViewAnalyzer(cam.name, cam.role, Background.from_plate(background))
    positions, pose_frame, sent = None, -1, 0
    try:
        for index, image in enumerate(frames):
            if hint_wait_s > 0 and index > 0:
                end = hint_wait_s * 1000
                while pose_frame < index - 1 and sub.poll(end):
                    positions, pose_frame = _read_pose(sub)
            while sub.poll(0):
                positions, pose_frame = _read_pose(sub)
            hints = view_hints(cam, positions) if positions is not None else None
            rec = analyzer.analyze(image, hints)
            head, png = record_to_wire(rec)
            head["frame"] = index
            push.send_multipart([json.dumps(head).encode(), png or b""])
            sent += 1
        push.send_multipart([json.dumps({"camera": camera, "end": True}).encode(), b""])
    finally:
        push.close(linger=2000)
        sub.close(linger=0)
    return sent


def _read_pose(sub) -> tuple[np.ndarray, int]:
    msg = json.loads(sub.recv())
    p = np.array([[np.nan] * 3 if v is None else v for v in msg["p"]], dtype=np.float64)
    return p, int(msg["frame"])


class FusionServer:
    """Receives the workers' records and fuses them into poses.

    Args:
        rig, body: as for :class:`~mocap.engine.engine.Engine`.
        records_addr, poses_addr: addresses to bind (``tcp://127.0.0.1:0`` picks a
            free port; the bound addresses are in ``self.records_addr``/``poses_addr``).
    """

    def __init__(self, rig: Rig, body: Body, records_addr="tcp://127.0.0.1:0",
                 poses_addr="tcp://127.0.0.1:0") -> None:
        zmq = _zmq()
        self.rig = rig
        # the fusion side needs no backgrounds: it never sees images
        blank = {c.name: np.zeros((c.size[1], c.size[0], 3), np.uint8) for c in rig}
        self.engine = Engine(rig, body, blank, EngineParams(floor_test=False))
        ctx = zmq.Context.instance()
        self.pull = ctx.socket(zmq.PULL)
        self.pull.bind(records_addr)
        self.pub = ctx.socket(zmq.PUB)
        self.pub.bind(poses_addr)
        self.records_addr = self.pull.getsockopt_string(zmq.LAST_ENDPOINT)
        self.poses_addr = self.pub.getsockopt_string(zmq.LAST_ENDPOINT)

    def poses(self, timeout_s: float = 10.0) -> Iterator[tuple[Pose, list[str]]]:
        """Yield ``(pose, cameras used)`` per frame until every worker has ended."""
        expected = set(self.rig.names)
        ended: set[str] = set()
        pending: dict[int, dict] = {}
        next_frame = 0
        while ended != expected:
            if not self.pull.poll(int(timeout_s * 1000)):
                raise TimeoutError(
                    f"fusion: no record for {timeout_s} s; silent cameras: "
                    f"{sorted(expected - ended)}"
                )
            head_b, png = self.pull.recv_multipart()
            head = json.loads(head_b)
            if head.get("end"):
                ended.add(head["camera"])
            else:
                pending.setdefault(int(head["frame"]), {})[head["camera"]] = record_from_wire(
                    head, png)
            live = expected - ended
            # fuse every frame that is complete, or that a newer complete-enough frame passed
            while next_frame in pending and (
                live <= set(pending[next_frame])
                or any(f > next_frame and live <= set(r) for f, r in pending.items())
                or ended == expected
            ):
                yield self._fuse(next_frame, pending.pop(next_frame))
                next_frame += 1
        for f in sorted(pending):
            yield self._fuse(f, pending[f])

    def _fuse(self, frame: int, records: dict) -> tuple[Pose, list[str]]:
        pose = self.engine.fuse(records, t=frame / self.rig.fps)
        pose.frame = frame
        # the workers' hints: the engine's tracked pose (unknown landmarks held), as the
        # in-process engine uses
        held = self.engine.previous
        held = pose.positions if held is None else held
        known = np.all(np.isfinite(held), axis=1)
        p = [row.tolist() if ok else None for row, ok in zip(held, known, strict=True)]
        self.pub.send(json.dumps({"frame": frame, "p": p}).encode())
        return pose, sorted(records)

    def close(self) -> None:
        self.pull.close(linger=0)
        self.pub.close(linger=0)
