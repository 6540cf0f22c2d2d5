"""One camera's node: capture, the per-camera analysis, and its records on the wire.

The paper's HPM (a side camera's PC) and TPM (the top camera's). Per frame, a node

1. takes its camera's frame and stamps it with its capture time (its own clock);
2. marks the blocks that differ from its background and sends them to the other nodes
   (``camera/<name>/floor``), then waits a moment for theirs of the same frame: the
   cross-view shadow test (:mod:`mocap.views.floor`) judges this view from the
   others' blocks, as the engine does with every image at hand;
3. analyses the frame (:class:`mocap.views.analyzer.ViewAnalyzer`: silhouette,
   contour, features; the top camera's region and axis), its hints the last fused
   pose projected into this view, and sends the record (``camera/<name>/record``).

Before the first frame it asks the fusion to join (wire version, the rig's digest,
the camera), declares its liveliness token, and keeps an estimate of the fusion's
clock minus its own (the query with the least round trip of the last few, NTP's
rule), which goes with every record.

Frames come from a live device (its newest frame at the rig's rate) or a take's
video of this camera. A take plays on the fusion's clock: frame ``k`` is due at the
session's epoch + ``k / fps`` and is stamped so; a node that falls behind skips to
the frame due now, as a camera would. With ``lockstep`` it analyses frame ``k`` only
once the pose of frame ``k - 1`` has come back (and waits for every live node's
blocks): the cluster then gives the engine's own poses, frame for frame.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from app.nodes import wire
from mocap.engine.records import rig_hints
from mocap.errors import InputError
from mocap.model import Rig
from mocap.views import Background, ViewAnalyzer
from mocap.views.floor import FloorTest


class Refused(RuntimeError):
    """The fusion said no (the reason is the message)."""


@dataclass
class NodeStats:
    frames: int = 0
    skipped: int = 0
    floor_waits_ms: deque = field(default_factory=lambda: deque(maxlen=2000))
    floor_missing: int = 0
    offset_ms: float = float("nan")
    rtt_ms: float = float("nan")


class CameraNode:
    """The node of camera ``camera`` (see the module's docstring).

    Args:
        rig, rig_id: the rig and its name in the key expressions.
        plate: the camera's empty-scene image.
        session: an open Zenoh session (a client of the fusion).
        clock: ``() -> seconds``, the node's wall clock (``time.time``).
        floor_test: take part in the cross-view shadow test (as the engine's default).
        floor_wait_s: how long to wait for the other nodes' blocks of a frame.
    """

    def __init__(self, rig: Rig, rig_id: str, camera: str, plate: np.ndarray, session,
                 clock=time.time, floor_test: bool = True, floor_wait_s: float = 0.03,
                 lockstep: bool = False, say=print) -> None:
        self.rig, self.camera, self.cam = rig, camera, rig[camera]
        self.keys = wire.Keys(rig_id)
        self.session, self.clock, self.say = session, clock, say
        self.lockstep = lockstep
        self.floor_wait_s = floor_wait_s if not lockstep else max(floor_wait_s, 5.0)
        self.analyzer = ViewAnalyzer(camera, self.cam.role, Background.from_plate(plate))
        self.floor = FloorTest(rig, {camera: plate}) if floor_test else None
        self.stats = NodeStats()
        self._cv = threading.Condition()
        self._hint: np.ndarray | None = None
        self._hint_frame = -1
        self._lost_frame = -1
        self._reset_done = -1
        self._last_sent = -1  # the frame counter of the last record sent
        self._epoch: float | None = None  # the session's epoch, fusion clock
        self._fps = float(rig.fps)
        self._offsets: deque = deque(maxlen=8)  # (rtt, offset) of recent clock queries
        self._offset = 0.0  # the estimate: the offset of the least round trip
        self._peers: set[str] = set()
        self._floors: dict[str, dict[float, np.ndarray]] = {}
        self._token = None
        self._floors_token = None
        self._subs = []
        self._stop = threading.Event()
        self._clock_thread = None
        self._heard = time.monotonic()  # the fusion's last word (its session message)

    # --- joining -------------------------------------------------------------------

    def join(self, timeout_s: float = 10.0) -> None:
        """Ask the fusion to join; Refused with its reason, OSError when none answers
        within ``timeout_s``."""
        s, k, g = self.session, self.keys, self._guarded
        self._subs += [
            s.declare_subscriber(k.pose, g(self._on_pose)),
            s.declare_subscriber(k.session, g(self._on_session)),
            s.liveliness().declare_subscriber(k.fusion_alive, g(self._on_fusion),
                                              history=True),
        ]
        if self.floor is not None:
            self._subs += [
                s.declare_subscriber(k.floor_all, g(self._on_floor)),
                # the nodes whose blocks to wait for: those that send them
                s.liveliness().declare_subscriber(k.floors_all, g(self._on_alive),
                                                  history=True)]
        ask = wire.dumps({"camera": self.camera, "rig": wire.rig_digest(self.rig),
                          "t": self.clock()})
        end = time.monotonic() + timeout_s
        while True:
            t0 = self.clock()
            replies = [r.ok for r in s.get(k.join, payload=ask, timeout=2.0) if r.ok is not None]
            t2 = self.clock()
            msg = None
            if replies:
                try:
                    msg = wire.loads(replies[0].payload.to_bytes(), "the fusion's answer to join")
                except wire.WireError as err:
                    raise Refused(f"camera '{self.camera}': {err}") from None
            # no answer yet, or the camera's old node's token has not gone yet: ask again
            if msg is None or (not msg.get("ok") and msg.get("retry")):
                if time.monotonic() < end:
                    time.sleep(0.2)
                    continue
                if msg is None:
                    raise OSError(f"no fusion answered on {k.join} within {timeout_s:.0f} s "
                                  f"(is 'kickcap fuse' running for rig '{k.rig}', "
                                  f"and are the keys the same?)")
            if not msg.get("ok"):
                raise Refused(f"the fusion refused camera '{self.camera}': {msg['why']}")
            self._clock_sample(t0, float(msg["t"]), t2)
            if msg.get("epoch") is not None:
                self._set_epoch(float(msg["epoch"]))
            break
        self._token = s.liveliness().declare_token(k.alive(self.camera))
        if self.floor is not None:
            self._floors_token = s.liveliness().declare_token(k.floors(self.camera))
        self._clock_thread = threading.Thread(target=self._clock_loop, daemon=True,
                                              name="clock")
        self._clock_thread.start()

    def _clock_sample(self, t0: float, t_fusion: float, t2: float) -> None:
        self._offsets.append((t2 - t0, t_fusion - (t0 + t2) / 2))
        rtt, off = min(self._offsets)  # (only the clock's thread appends, after join)
        self._offset = off
        self.stats.offset_ms, self.stats.rtt_ms = 1000 * off, 1000 * rtt

    SILENCE_S = 5.0
    """A fusion not heard for this long (it says the session once a second) is gone,
    even where its liveliness token's end never came (a link lost on the way)."""

    def _clock_loop(self) -> None:
        while not self._stop.wait(1.0):
            if self._epoch is not None and time.monotonic() - self._heard > self.SILENCE_S:
                self.say(f"camera {self.camera}: no word from the fusion in "
                         f"{self.SILENCE_S:.0f} s; this node ends")
                self.stop()
                return
            try:
                t0 = self.clock()
                for r in self.session.get(self.keys.clock, timeout=1.0):
                    if r.ok is not None:
                        msg = wire.loads(r.ok.payload.to_bytes(), "clock")
                        self._clock_sample(t0, float(msg["t"]), self.clock())
            except Exception:  # noqa: BLE001 - a missed clock query is retried
                if self.session.is_closed():
                    return

    @property
    def offset(self) -> float:
        """The fusion's clock minus this node's, seconds (0 before any estimate)."""
        return self._offset

    # --- what comes in ---------------------------------------------------------------

    def _set_epoch(self, epoch: float) -> None:
        with self._cv:
            if self._epoch is None:
                self._epoch = epoch
                self._cv.notify_all()

    def _on_session(self, sample) -> None:
        try:
            msg = wire.loads(sample.payload.to_bytes(), "session")
        except wire.WireError:
            return
        self._heard = time.monotonic()
        self._set_epoch(float(msg["epoch"]))

    def _on_pose(self, sample) -> None:
        try:
            msg = wire.loads(sample.payload.to_bytes(), "pose")
        except wire.WireError:
            return
        hint = wire.decode_positions(msg["hint"])
        with self._cv:
            if int(msg["frame"]) >= self._hint_frame:
                self._hint, self._hint_frame = hint, int(msg["frame"])
                if msg.get("lost"):
                    self._lost_frame = self._hint_frame
            self._cv.notify_all()

    def _on_alive(self, sample) -> None:
        import zenoh

        name = wire.Keys.camera_of(sample.key_expr)
        with self._cv:
            if sample.kind == zenoh.SampleKind.PUT:
                self._peers.add(name)
            else:
                self._peers.discard(name)
            self._cv.notify_all()

    def _on_fusion(self, sample) -> None:
        import zenoh

        if sample.kind == zenoh.SampleKind.DELETE:  # the fusion's session ended
            self.say(f"camera {self.camera}: the fusion stopped; this node ends")
            self.stop()

    def stop(self) -> None:
        """End the node's frames (from any thread)."""
        with self._cv:
            self._stop.set()
            self._cv.notify_all()

    @property
    def stopped(self) -> bool:
        return self._stop.is_set()

    def _on_floor(self, sample) -> None:
        try:
            head, blocks = wire.decode_floor(sample.payload.to_bytes(),
                                             sample.attachment and sample.attachment.to_bytes())
        except wire.WireError:
            return
        name = head["camera"]
        if name == self.camera or name not in self.rig.names:
            return
        with self._cv:
            got = self._floors.setdefault(name, {})
            got[int(head["frame"])] = blocks
            while len(got) > 8:
                got.pop(min(got))
            self._cv.notify_all()

    # --- per frame -----------------------------------------------------------------------

    def _guarded(self, fn):
        """A callback that never raises into Zenoh: a message it cannot read is
        ignored (said once)."""
        said = []

        def call(arg):
            try:
                fn(arg)
            except Exception as err:  # noqa: BLE001 - a bad message must not stop the node
                if not said:
                    said.append(err)
                    self.say(f"camera {self.camera}: a message could not be read "
                             f"({type(err).__name__}: {err}); such messages are ignored")
        return call

    def wait_epoch(self, timeout_s: float | None = None) -> float:
        """The session's epoch on the fusion's clock, once the fusion has started (NaN
        when the node was stopped first); this node's clock reads it ``offset`` less.
        Without ``timeout_s``, as long as the fusion is there (it may wait long for
        the other nodes)."""
        with self._cv:
            if not self._cv.wait_for(lambda: self._epoch is not None or self.stopped,
                                     timeout_s):  # (None: no limit)
                raise OSError(f"the fusion did not start its session within {timeout_s:.0f} s")
            return float("nan") if self._epoch is None else self._epoch

    def wait_pose(self, frame: int, timeout_s: float) -> bool:
        """Wait until the pose of ``frame`` (or a later one) has come back."""
        with self._cv:
            return self._cv.wait_for(lambda: self._hint_frame >= frame or self.stopped,
                                     timeout_s) and not self.stopped

    def _others_floor(self, frame: int) -> dict[str, np.ndarray]:
        """The other live nodes' blocks of the session's frame ``frame``, waiting up to
        ``floor_wait_s`` for them."""
        def found():
            return {name: got[frame] for name, got in self._floors.items() if frame in got}

        t0 = time.perf_counter()
        with self._cv:
            self._cv.wait_for(lambda: (self._peers - {self.camera}) <= set(found())
                              or self.stopped, self.floor_wait_s)
            out = found()
            if not (self._peers - {self.camera}) <= set(out):
                self.stats.floor_missing += 1
        self.stats.floor_waits_ms.append(1000 * (time.perf_counter() - t0))
        return out

    def process(self, image: np.ndarray, frame: int, stamp: float,
                on_fusion_clock: bool = False) -> None:
        """Analyse one frame (stamped ``stamp``, node clock, or the fusion's with
        ``on_fusion_clock``) and send its record."""
        if image.dtype != np.uint8 or image.shape != (*self.cam.size[::-1], 3):
            raise InputError(f"camera '{self.camera}': frame {frame} is {image.dtype} of "
                             f"shape {image.shape}; the rig says {self.cam.size[0]}x"
                             f"{self.cam.size[1]} (a uint8 BGR image of that size)")
        s, k = self.session, self.keys
        offset = self.offset  # one estimate for the whole frame
        fusion_stamp = stamp if on_fusion_clock else stamp + offset
        stamp = fusion_stamp - offset
        verdict = None
        if self.floor is not None:
            # the session's frame this capture falls in, as the fusion will place it
            grid = int(round((fusion_stamp - (self._epoch or 0.0)) * self._fps))
            marks = self.floor.marks(self.camera, image)
            head, bits = wire.encode_floor(self.camera, grid, fusion_stamp, marks[0])
            s.put(k.floor(self.camera), head, attachment=bits)
            differs = self._others_floor(grid)
            differs[self.camera] = marks[0]
            verdict = self.floor.verdict(self.camera, marks, differs)
        with self._cv:
            hint, lost = self._hint, self._lost_frame
        if lost > self._reset_done:  # the fusion lost the person: start afresh, as it does
            self.analyzer.previous = {}
            self._reset_done = lost
        hints = None
        if hint is not None and np.isfinite(hint).any():
            hints = rig_hints(self.rig, hint)[self.camera]
        rec = self.analyzer.analyze(image, hints, verdict)
        payload, png = wire.encode_record(rec, frame, stamp, offset, self.clock())
        s.put(k.record(self.camera), payload, attachment=png)
        self.stats.frames += 1
        self._last_sent = frame

    def end(self) -> None:
        """Tell the fusion this camera's frames have ended (a take's end), and after which
        frame (its last record may come after this query), and wait for its answer: the
        liveliness token goes only after, so the fusion does not take the end for a
        fault."""
        said = {"camera": self.camera, "last": self._last_sent}
        for _ in self.session.get(self.keys.leave, payload=wire.dumps(said), timeout=2.0):
            pass

    def close(self) -> None:
        self._stop.set()
        clock = self._clock_thread
        if clock is not None and clock is not threading.current_thread():
            # (a daemon thread still inside the session's query when the interpreter
            # ends is stopped in native code: the process aborted, "exception not
            # rethrown", once in a test run after its work was done)
            clock.join(timeout=3.0)
        for token in (self._floors_token, self._token):
            if token is not None:
                token.undeclare()
        self._token = self._floors_token = None
        for sub in self._subs:
            sub.undeclare()
        self._subs = []


def play_take(node: CameraNode, reader, count: int, frames: int | None = None,
              loop: bool = False) -> None:
    """Play a take's frames of the node's camera on the session's clock (see the
    module's docstring); ``reader()`` opens the camera's frames (``read(i)`` gives
    frame ``i``, ``i`` increasing). ``loop``: frame ``k`` shows the take's frame
    ``k % count``, until ``frames`` or for ever."""
    fps = node._fps
    epoch = node.wait_epoch()
    if node.stopped:
        return
    last = (count if not loop else 2**62) if frames is None else (
        frames if loop else min(count, frames))
    state = {"read": reader(), "lap": 0}

    def read(k):
        lap = k // count
        if lap != state["lap"]:  # a new lap (or a jump over laps): from the start again
            getattr(state["read"], "release", lambda: None)()
            state["read"], state["lap"] = reader(), lap
        return state["read"](k % count)

    def now():  # the fusion's clock, as this node reads it now
        return node.clock() + node.offset

    with node._cv:
        k = node._hint_frame + 1  # a late start, in lockstep: after the last pose
    if not node.lockstep:
        k = int(np.floor((now() - epoch) * fps + 1e-9))  # a late start: the frame due
    k = max(0, k)
    while k < last and not node.stopped:
        if node.lockstep:
            if k > 0 and not node.wait_pose(k - 1, 10.0):
                if node.stopped:
                    break
                node.say(f"camera {node.camera}: no pose came back for frame {k - 1} in 10 s")
                return
        else:
            wait = epoch + k / fps - now()
            if wait > 0:
                time.sleep(wait)
            behind = int(np.floor((now() - epoch) * fps + 1e-9))
            if behind > k:  # late: the frame due now, as a camera hands over its newest
                node.stats.skipped += behind - k
                k = behind
                if k >= last:
                    break
        image = read(k)
        if image is None:
            break
        # frame k's time is the session's, on the fusion's clock; its stamp on this
        # node's clock is that less the offset sent with it, so the fusion reads it back
        # exactly whatever the estimate is by then
        node.process(image, k, epoch + k / fps, on_fusion_clock=True)
        k += 1
    getattr(state["read"], "release", lambda: None)()
    if not node.stopped:
        node.end()


def play_device(node: CameraNode, grabber, frames: int | None = None,
                seconds: float | None = None) -> None:
    """A live camera's frames, each analysed as soon as it comes (at most the rig's
    rate: a faster camera's frames in between are passed over) and stamped with its
    capture time (``grabber``: an :class:`app.live.capture.Grabber` on the node's
    clock)."""
    epoch = node.wait_epoch()
    if node.stopped:
        return
    least = 0.9 / node._fps
    start = node.clock()
    last_seq, last_t, k = -1, -np.inf, 0
    while not node.stopped:
        if frames is not None and k >= frames:
            break
        if seconds is not None and node.clock() - start >= seconds:
            break
        if grabber.ended:
            break
        got = grabber.newest()
        if got is None or got.seq == last_seq or got.t - last_t < least:
            time.sleep(0.002)
            continue
        if got.t + node.offset < epoch:
            continue  # captured before the session's first frame
        last_seq, last_t = got.seq, got.t
        node.process(got.image, got.seq, got.t)
        k += 1
    if not node.stopped:
        node.end()
