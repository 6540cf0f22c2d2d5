"""The fusion: the camera nodes' records in, poses out (the paper's 3DPM).

:class:`Fusion` answers the nodes' join, leave and clock queries, follows their
liveliness tokens (a node that stops is reported by name; one that comes back is used
again), and groups their records by capture time. Each record's stamp, moved onto the
fusion's clock by the node's own offset estimate, falls in the frame of the session's
grid nearest it (frame ``n`` at epoch + ``n / fps``), so cameras that are not
synchronised still meet in one frame; a take's frames fall on the grid exactly. A
group is ready when every live node has a record in it, or ``wait_s`` after its first
record arrived (a late or missing camera's frame is fused without it). The newest
ready group is fused (:meth:`mocap.engine.engine.Engine.fuse`, the engine's own
fusion); older unfused groups are dropped, as a live loop drops stale frames, and
records that come after their frame was fused are counted late.

Per node it measures: the clock offset (the node's estimate, fusion minus node), the
latency (arrival on the fusion's clock minus the capture stamp on it) and the skew
(the stamp minus the median stamp of the frame it was fused in).
"""

from __future__ import annotations

import dataclasses
import threading
import time
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from app.nodes import wire
from mocap.engine import Engine, EngineParams
from mocap.model import Body, Pose, Rig


@dataclass
class Group:
    frame: int  # the session's frame: stamps nearest epoch + frame / fps
    first: float  # when its first record arrived, fusion clock
    records: dict = field(default_factory=dict)  # camera -> ViewRecord
    stamps: dict = field(default_factory=dict)  # camera -> stamp (fusion clock)


@dataclass
class NodeInfo:
    """What the fusion knows of one camera's node."""

    live: bool = False
    joins: int = 0
    records: int = 0
    used: int = 0
    last_frame: int = -1  # the highest frame counter of its records
    leaving: int | None = None  # it said its frames end with this one, not yet all come
    late: int = 0
    offset_ms: float = float("nan")
    latency_ms: deque = field(default_factory=lambda: deque(maxlen=2000))  # the last ones
    skew_ms: deque = field(default_factory=lambda: deque(maxlen=2000))
    ended: bool = False
    back_at: float | None = None  # when it rejoined, until its camera is used again

    def summary(self) -> dict:
        def stats(v):
            a = np.abs(np.asarray(v, float)) if v else None
            return None if a is None else {"median": round(float(np.median(a)), 1),
                                           "p95": round(float(np.percentile(a, 95)), 1)}

        return {"live": self.live, "joins": self.joins, "records": self.records,
                "used": self.used, "late": self.late,
                "offset_ms": None if not np.isfinite(self.offset_ms)
                else round(self.offset_ms, 2),
                "latency_ms": stats(self.latency_ms), "skew_ms": stats(self.skew_ms)}


class Fusion:
    """The fusion side of the cluster (see the module's docstring).

    A record stamped more than ``STAMP_REACH_S`` from the fusion's clock (a node's
    clock that stepped, a corrupt stamp) is refused: it would otherwise found a frame
    far ahead that every other record then counts as late.

    Args:
        rig, rig_id, body: the cameras, their name in the key expressions, the person.
        session: an open Zenoh session (the fusion is the router).
        wait_s: how long a group waits for its missing cameras after its first record.
        clock: ``() -> seconds`` (``time.time``: the nodes' stamps are wall-clock times).
    """

    STAMP_REACH_S = 5.0

    def __init__(self, rig: Rig, rig_id: str, body: Body, session, wait_s: float = 0.1,
                 params: EngineParams | None = None, clock=time.time) -> None:
        self.rig, self.body, self.session, self.clock = rig, body, session, clock
        self.keys = k = wire.Keys(rig_id)
        self.digest = wire.rig_digest(rig)
        self.wait_s = wait_s
        # the fusion never sees images: its engine needs no backgrounds
        blank = {c.name: np.zeros((c.size[1], c.size[0], 3), np.uint8) for c in rig}
        params = params or EngineParams()
        self.engine = Engine(rig, body, blank,
                             dataclasses.replace(params, floor_test=False, processes=1))
        self.nodes: dict[str, NodeInfo] = {c.name: NodeInfo() for c in rig}
        self.events: list[dict] = []  # joined / stopped / refused, fusion clock
        self.messages: list[str] = []
        self.epoch: float | None = None
        self.groups: dict[int, Group] = {}
        self.fused_frame = -(2**62)
        self.skipped = 0
        self.latency_ms: deque = deque(maxlen=5000)  # capture stamp -> pose sent
        self._cv = threading.Condition()
        self._said: set[str] = set()
        self._token = session.liveliness().declare_token(k.fusion_alive)
        self._ents = [
            session.declare_queryable(k.join, self._guarded(self._on_join, "join")),
            session.declare_queryable(k.clock, self._guarded(self._on_clock,
                                                             "clock")),
            session.declare_queryable(k.leave, self._guarded(self._on_leave,
                                                             "leave")),
            session.declare_subscriber(k.records_all, self._guarded(self._on_record,
                                                                    "records")),
            session.liveliness().declare_subscriber(
                k.alive_all, self._guarded(self._on_alive, "liveliness"),
                history=True),
        ]
        import zenoh

        self._pose_pub = session.declare_publisher(k.pose,
                                                   encoding=zenoh.Encoding.APPLICATION_JSON)

    # --- messages ------------------------------------------------------------------------

    def _t(self) -> float:
        return 0.0 if self.epoch is None else self.clock() - self.epoch

    def _say(self, text: str, once: str | None = None) -> None:
        with self._cv:
            if once is not None:
                if once in self._said:
                    return
                self._said.add(once)
            self.messages.append(text)

    def _event(self, kind: str, camera: str, once: str | None = None, **more) -> None:
        with self._cv:
            if once is not None:
                if once in self._said:
                    return
                self._said.add(once)
            self.events.append({"type": kind, "camera": camera, "t": round(self._t(), 3),
                                **more})

    def _guarded(self, fn, what: str):
        """A callback that never raises into Zenoh: a message it cannot handle is said
        once (per kind), and the fusion goes on."""
        def call(arg):
            try:
                fn(arg)
            except Exception as err:  # noqa: BLE001 - a bad message must not stop anything
                self._say(f"{what}: a message could not be handled ({type(err).__name__}: "
                          f"{err}); it is ignored", once=f"bad {what} {type(err).__name__}")
        return call

    def _on_join(self, query) -> None:
        try:
            ask = wire.loads(query.payload.to_bytes() if query.payload else b"", "join")
            cam = str(ask.get("camera"))
            why, busy = None, False
            if ask.get("rig") != self.digest:
                why = (f"its rig file is not the fusion's (digest {ask.get('rig')}, the "
                       f"fusion's {self.digest}): give every node the same rig file")
            elif cam not in self.nodes:
                why = f"camera '{cam}' is not in the rig (cameras: {', '.join(self.rig.names)})"
            elif self.nodes[cam].live:
                # (a machine that went down keeps its token until its lease ends)
                why = f"camera '{cam}' already has a live node"
                busy = True
        except wire.WireError as err:
            cam, why, busy = "?", str(err), False
        if why is not None:
            self._say(f"refused a node: {why}", once=f"refused {cam} {why}")
            self._event("refused", cam, why=why, once=f"event {cam} {why}")
            query.reply(query.key_expr, wire.dumps({"ok": False, "why": why,
                                                    "retry": busy}))
            return
        query.reply(query.key_expr, wire.dumps({"ok": True, "t": self.clock(),
                                                "epoch": self.epoch, "fps": self.rig.fps}))

    def _on_leave(self, query) -> None:
        try:
            said = wire.loads(query.payload.to_bytes() if query.payload else b"", "leave")
            cam = str(said.get("camera"))
        except wire.WireError:
            return
        if cam in self.nodes:
            with self._cv:
                info = self.nodes[cam]
                last = said.get("last")
                if isinstance(last, int) and last > info.last_frame:
                    info.leaving = last  # ended once that record has come (a query may
                    # overtake the node's last record)
                else:
                    info.ended = True
                self._cv.notify_all()
        query.reply(query.key_expr, wire.dumps({"ok": True}))

    def _on_clock(self, query) -> None:
        query.reply(query.key_expr, wire.dumps({"t": self.clock()}))

    def _on_alive(self, sample) -> None:
        import zenoh

        cam = wire.Keys.camera_of(sample.key_expr)
        if cam not in self.nodes:
            return
        info = self.nodes[cam]
        with self._cv:
            if sample.kind == zenoh.SampleKind.PUT:
                info.live, info.ended, info.leaving = True, False, None
                info.joins += 1
                kind = "joined" if info.joins == 1 else "rejoined"
                if info.joins > 1:
                    info.back_at = self.clock()
            else:
                info.live = False
                if info.leaving is not None:  # it said goodbye; its last record is lost
                    info.ended, info.leaving = True, None
                kind = "ended" if info.ended else "stopped"  # its frames' end, or a fault
            self._cv.notify_all()
        self._event(kind, cam)
        if self.epoch is not None or kind != "joined":
            self._say(f"t {self._t():.1f} s: camera {cam}: its node {kind}")

    def _on_record(self, sample) -> None:
        now = self.clock()
        cam = wire.Keys.camera_of(sample.key_expr)
        try:
            head, rec = wire.decode_record(sample.payload.to_bytes(),
                                           sample.attachment and sample.attachment.to_bytes())
        except wire.WireError as err:
            self._say(f"camera {cam}: records refused: {err}", once=f"wire {cam}")
            return
        if cam not in self.nodes or head.get("camera") != cam:
            self._say(f"records on {sample.key_expr} refused: camera {cam!r} is not in the rig",
                      once=f"rig {cam}")
            return
        info = self.nodes[cam]
        stamp = float(head["stamp"]) + float(head["offset"])
        if not abs(stamp - now) <= self.STAMP_REACH_S:
            self._say(f"camera {cam}: records refused: stamped {stamp - now:+.1f} s from the "
                      f"fusion's clock (more than {self.STAMP_REACH_S:.0f} s; is its clock "
                      f"stepping?)", once=f"stamp {cam}")
            return
        with self._cv:
            info.records += 1
            info.last_frame = max(info.last_frame, int(head["frame"]))
            if info.leaving is not None and info.last_frame >= info.leaving:
                info.ended, info.leaving = True, None
                self._cv.notify_all()
            info.offset_ms = 1000 * float(head["offset"])
            info.latency_ms.append(1000 * (now - stamp))
            if self.epoch is None:
                return  # before the session (a node sends only after it)
            frame = int(round((stamp - self.epoch) * self.rig.fps))
            if frame < 0:
                return  # captured before the session's first frame
            if frame <= self.fused_frame:
                info.late += 1
                return
            group = self.groups.get(frame)
            if group is None:
                group = self.groups[frame] = Group(frame, now)
            mid = self.epoch + frame / self.rig.fps
            if cam not in group.stamps or abs(stamp - mid) < abs(group.stamps[cam] - mid):
                group.records[cam] = rec  # (two of one camera's frames: the nearer)
                group.stamps[cam] = stamp
            self._cv.notify_all()

    # --- the session ---------------------------------------------------------------------

    def wait_for_nodes(self, timeout_s: float) -> list[str]:
        """Wait until every camera of the rig has a live node (or ``timeout_s``);
        returns the cameras still without one."""
        with self._cv:
            self._cv.wait_for(lambda: all(n.live for n in self.nodes.values()), timeout_s)
            return [c for c, n in self.nodes.items() if not n.live]

    def start(self, delay_s: float = 0.3) -> float:
        """Start the session: its epoch is ``delay_s`` from now (fusion clock), sent to
        the nodes now and once a second after (:meth:`announce`)."""
        self.epoch = self.clock() + delay_s
        self.announce()
        return self.epoch

    def announce(self) -> None:
        self.session.put(self.keys.session, wire.dumps({"epoch": self.epoch,
                                                        "fps": self.rig.fps}))

    def _ready(self, now: float) -> Group | None:
        want = {c for c, n in self.nodes.items() if n.live and not n.ended}
        ready = [g for g in self.groups.values()
                 if want <= set(g.records) or now - g.first >= self.wait_s]
        return max(ready, key=lambda g: g.frame) if ready else None

    def next_group(self, timeout_s: float) -> Group | None:
        """The newest ready group (waiting up to ``timeout_s`` for one), removed with
        every older group; None when none became ready."""
        with self._cv:
            end = time.monotonic() + timeout_s
            while True:
                g = self._ready(self.clock())
                if g is not None:
                    break
                left = end - time.monotonic()
                if left <= 0:
                    return None
                # a group waiting for a missing camera becomes ready by the clock
                self._cv.wait(min(left, 0.005) if self.groups else left)
            self.skipped += sum(f < g.frame for f in self.groups)
            self.groups = {f: o for f, o in self.groups.items() if f > g.frame}
            self.fused_frame = g.frame
            return g

    @property
    def ended(self) -> bool:
        """Every node that joined has ended its frames (a take's end) and gone; a node
        that stopped without saying so is a fault, not an end."""
        with self._cv:
            joined = [n for n in self.nodes.values() if n.joins]
            return (bool(joined) and all(n.ended and not n.live for n in joined)
                    and not self.groups)

    def fuse(self, group: Group) -> Pose:
        """Fuse one group (its records in rig order) and send the pose to everyone."""
        records = {c.name: group.records[c.name] for c in self.rig if c.name in group.records}
        frame = group.frame
        pose = self.engine.fuse(records, t=frame / self.rig.fps)
        pose.frame = frame
        med = float(np.median(list(group.stamps.values())))
        again = []
        with self._cv:
            for cam, s in group.stamps.items():
                info = self.nodes[cam]
                info.used += 1
                info.skew_ms.append(1000 * (s - med))
                if info.back_at is not None:
                    again.append((cam, self.clock() - info.back_at))
                    info.back_at = None
        for cam, after in again:
            self._event("used again", cam, after_s=round(after, 3))
        held = self.engine.previous
        held = pose.positions if held is None else held
        lost = self.engine.diagnostics.lost
        self._pose_pub.put(wire.encode_pose(pose, med, held, lost, sorted(records)))
        self.latency_ms.append(1000 * (self.clock() - med))
        return pose

    def node_summary(self) -> dict:
        with self._cv:
            return {c: n.summary() for c, n in self.nodes.items()}

    def close(self) -> None:
        for e in self._ents:
            e.undeclare()
        self._pose_pub.undeclare()
        self._token.undeclare()
        self.engine.close()

