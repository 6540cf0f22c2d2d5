"""Live avatar puppeteering over the VMC protocol (OSC over UDP, python-osc).

Each frame, the pose is retargeted (:mod:`mocap.puppet.retarget`, optionally after One Euro
smoothing, :mod:`mocap.puppet.smoothing`) and sent as OSC bundles (time tag "immediately")::

    /VMC/Ext/Root/Pos  "root" px py pz qx qy qz qw   the avatar root: origin, identity
    /VMC/Ext/Bone/Pos  name px py pz qx qy qz qw     per bone, Unity HumanBodyBones name,
                                                     local position and rotation
    /VMC/Ext/OK        1 3 0 tracking                loaded, calibrated, normal mode,
                                                     tracking 1 (pose trusted) / 0 (not)
    /VMC/Ext/T         t                             the pose's time, seconds

**Rotations, and the hips' position** (the default): every bone's local rotation; the
Hips' position is the measured mid-hip; every other bone's position fields are zero,
because a receiver that applies bone positions to a model with other proportions
stretches it (set such a receiver to rotations only: EVMC4U's BonePositionSynchronize
off). ``bone_positions=True`` (``kickcap stream --bone-positions``) sends kickcap's own
skeleton's offsets instead, for a receiver whose model has the body's proportions.

**Tracking**: the OK message says 1 only while the pose is trusted
(:func:`trusted`): the four trunk landmarks and at least ``min_known`` of the 14 are
seen, and the fitted skeleton lies within ``max_fit_m`` (median) of them.

A bundle never exceeds ``max_bytes`` (1472 by default: a 1500-byte Ethernet MTU less
the IP and UDP headers, so no datagram fragments); a frame takes as many as needed.

**Coordinate conversion** (Unity is Y up, left-handed; kickcap Z up, right-handed):
a position ``(x, y, z)`` goes to Unity as ``(x, z, y)`` (:data:`UNITY`, a reflection:
kickcap +x = Unity +x = the subject's right at rest, kickcap +y = Unity +z = forward,
kickcap +z = Unity +y = up), and a rotation ``R`` as ``UNITY @ R @ UNITY``; for a
quaternion that is ``(qx, qy, qz, qw) -> (-qx, -qz, -qy, qw)``. The rest pose (all
rotations identity) is the retargeting skeleton's T-pose facing Unity +z, which is how
VRM-normalised humanoids stand, so receivers apply the local rotations as they come.
The Hips' local position is the mid-hip in the studio (metres, Unity axes) relative
to the root; other bones send their rest offsets.
"""

from __future__ import annotations

import numpy as np
from pythonosc import osc_bundle_builder, osc_message_builder, udp_client
from pythonosc.osc_bundle import OscBundle
from pythonosc.osc_message import OscMessage
from scipy.spatial.transform import Rotation

from mocap.errors import InputError
from mocap.model import Pose
from mocap.model.pose import J as JI
from mocap.puppet import BONES, OneEuro, OneEuroParams, Retargeter, Skeleton

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 39539
MAX_BYTES = 1472
BUNDLE_HEADER = 16  # "#bundle\0" + 8-byte time tag

UNITY = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]])
"""kickcap (Z up, right-handed) -> Unity (Y up, left-handed): swaps y and z."""


def parse_target(text: str) -> tuple[str, int]:
    """``"HOST:PORT"`` (or ``":PORT"``, ``"HOST"``) -> (host, port); ValueError otherwise."""
    host, sep, port = text.rpartition(":")
    if not sep:
        host, port = text, str(DEFAULT_PORT)
    host = host.strip("[]") or DEFAULT_HOST
    try:
        number = int(port)
    except ValueError:
        number = -1
    if not 0 < number < 65536:
        raise InputError(f"--vmc {text!r}: expected HOST:PORT with a port in 1..65535")
    return host, number


def unity_position(p: np.ndarray) -> np.ndarray:
    """(3,) kickcap metres -> (3,) Unity metres."""
    return UNITY @ np.asarray(p, dtype=np.float64)


def unity_rotation(R: np.ndarray) -> np.ndarray:
    """(3, 3) kickcap rotation -> (4,) Unity quaternion (qx, qy, qz, qw), qw >= 0."""
    q = Rotation.from_matrix(UNITY @ R @ UNITY).as_quat()
    return -q if q[3] < 0 else q


def _message(address: str, *args) -> OscMessage:
    m = osc_message_builder.OscMessageBuilder(address=address)
    for a in args:
        m.add_arg(a)
    return m.build()


def _pose_args(p: np.ndarray, q: np.ndarray) -> list[float]:
    return [float(v) for v in (*p, *q)]


MIN_KNOWN = 10
MAX_FIT_M = 0.05
_TRUNK = [JI[n] for n in ("l_hip", "r_hip", "l_shoulder", "r_shoulder")]


def trusted(positions: np.ndarray, fitted: np.ndarray, min_known: int = MIN_KNOWN,
            max_fit_m: float = MAX_FIT_M) -> bool:
    """Whether a frame's pose may be shown as tracked: the trunk's four landmarks and at
    least ``min_known`` landmarks known, and the fitted skeleton's landmarks ``fitted``
    (14, 3) within ``max_fit_m`` metres (median) of the known ones."""
    p = np.asarray(positions, dtype=np.float64)
    known = np.all(np.isfinite(p), axis=1)
    if known.sum() < min_known or not known[_TRUNK].all():
        return False
    return bool(np.median(np.linalg.norm(fitted[known] - p[known], axis=1)) <= max_fit_m)


def frame_messages(
    skeleton: Skeleton, root: np.ndarray, local: np.ndarray, t: float, tracking: bool,
    bone_positions: bool = False,
) -> list[OscMessage]:
    """The VMC messages of one frame.

    Args:
        root: (3,) float64, metres, kickcap world: the Hips joint.
        local: (19, 3, 3) local rotations (:func:`mocap.puppet.retarget.retarget_frame`).
        t: the frame's time, seconds.
        tracking: whether the pose is trusted (``/VMC/Ext/OK``'s tracking status).
        bone_positions: send the skeleton's offsets as the bones' positions (else zero,
            but for the Hips).
    """
    msgs = [_message("/VMC/Ext/Root/Pos", "root", *_pose_args(np.zeros(3), [0, 0, 0, 1.0]))]
    for b, name in enumerate(BONES):
        pos = root if b == 0 else skeleton.offsets[b] if bone_positions else np.zeros(3)
        args = _pose_args(unity_position(pos), unity_rotation(local[b]))
        msgs.append(_message("/VMC/Ext/Bone/Pos", name, *args))
    msgs.append(_message("/VMC/Ext/OK", 1, 3, 0, int(bool(tracking))))
    msgs.append(_message("/VMC/Ext/T", float(t)))
    return msgs


def pack(messages: list[OscMessage], max_bytes: int = MAX_BYTES) -> list[OscBundle]:
    """Messages -> bundles in order, each at most ``max_bytes`` long (greedy)."""
    bundles, current, size = [], [], BUNDLE_HEADER
    for m in messages:
        need = 4 + len(m.dgram)
        if BUNDLE_HEADER + need > max_bytes:
            raise ValueError(f"VMC: message {m.address} ({need} bytes) cannot fit a "
                             f"{max_bytes}-byte bundle")
        if size + need > max_bytes:
            bundles.append(current)
            current, size = [], BUNDLE_HEADER
        current.append(m)
        size += need
    if current:
        bundles.append(current)
    out = []
    for group in bundles:
        builder = osc_bundle_builder.OscBundleBuilder(osc_bundle_builder.IMMEDIATELY)
        for m in group:
            builder.add_content(m)
        out.append(builder.build())
    return out


class VmcSender:
    """Retargets poses and sends them as VMC bundles (thin state: the retargeter's
    previous rotations, the smoother's filter state, counters).

    Args:
        skeleton: the rest skeleton (from the person's body).
        bone_positions: send the skeleton's offsets as bone positions (module text).
        fit: the retargeting (:class:`~mocap.puppet.retarget.Retargeter`'s ``fit``;
            default :data:`mocap.puppet.fit.LIVE`, the fit with fewer steps).
        client: anything with ``send(bundle)``: python-osc's ``UDPClient`` (see
            :meth:`udp`), or a recorder in tests.
        smoothing: One Euro settings, or None for none.
        max_bytes: the largest bundle.
    """

    def __init__(self, skeleton: Skeleton, client, smoothing: OneEuroParams | None = None,
                 max_bytes: int = MAX_BYTES, bone_positions: bool = False,
                 fit=None) -> None:
        self.skeleton = skeleton
        self.client = client
        self.bone_positions = bone_positions
        from mocap.puppet.fit import LIVE

        self.retargeter = Retargeter(skeleton, LIVE if fit is None else fit)
        self.smoother = OneEuro(smoothing) if smoothing is not None else None
        self.max_bytes = max_bytes
        self.frames = self.bundles = self.bytes = self.failed = self.held = 0
        self.untrusted = 0

    @classmethod
    def udp(cls, skeleton: Skeleton, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT,
            **kwargs) -> VmcSender:
        """A sender to ``host:port`` over UDP (python-osc's ``UDPClient``)."""
        return cls(skeleton, udp_client.UDPClient(host, port), **kwargs)

    def send(self, pose: Pose) -> list[OscBundle]:
        """Retarget ``pose`` and send its bundles; returns them. A datagram the OS
        refuses (no receiver yet, a full buffer) is counted in ``failed``, not raised."""
        positions = pose.positions
        if self.smoother is not None:
            positions = self.smoother(positions, pose.t)
        root, local, held, _ = self.retargeter(positions, pose.confidence)
        tracking = trusted(positions, self.retargeter.landmarks)
        self.untrusted += int(not tracking)
        bundles = pack(frame_messages(self.skeleton, root, local, pose.t, tracking,
                                      self.bone_positions), self.max_bytes)
        for b in bundles:
            try:
                self.client.send(b)
            except (BlockingIOError, ConnectionRefusedError):
                self.failed += 1
            self.bytes += b.size
        self.frames += 1
        self.bundles += len(bundles)
        self.held += int(held.sum())
        return bundles

    def close(self) -> None:
        sock = getattr(self.client, "_sock", None)  # python-osc keeps it private
        if sock is not None:
            sock.close()


COUNTERS = ("frames", "bundles", "bytes", "failed", "held", "untrusted")


def _sender_process(skeleton, host, port, kwargs, inbox, outbox) -> None:
    """The worker of :class:`BackgroundSender`: retarget and send what arrives."""
    sender = VmcSender.udp(skeleton, host, port, **kwargs)
    outbox.put("ready")
    try:
        while (pose := inbox.get()) is not None:
            sender.send(pose)
    finally:
        sender.close()
        outbox.put({k: getattr(sender, k) for k in COUNTERS})


class BackgroundSender:
    """A :class:`VmcSender` in a process of its own, so that the fit runs on another
    core than the engine: :meth:`send` hands the pose over and returns at once.

    A pose that finds ``queue`` poses still waiting is not sent (counted in
    ``skipped``), so what the receiver gets is late by at most the queue.
    The counters (frames, bundles, bytes, failed, held, untrusted) are the worker's,
    read back by :meth:`close`.
    """

    def __init__(self, skeleton: Skeleton, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT,
                 queue: int = 3, **kwargs) -> None:
        import multiprocessing as mp

        ctx = mp.get_context("spawn")  # no fork of the parent's GL contexts and threads
        self.inbox, self.outbox = ctx.Queue(queue), ctx.Queue()
        self.process = ctx.Process(target=_sender_process, daemon=True, name="kickcap-vmc",
                                   args=(skeleton, host, port, kwargs, self.inbox, self.outbox))
        self.process.start()
        if self.outbox.get(timeout=120) != "ready":
            raise RuntimeError("VMC sender process did not start")
        self.skipped = 0
        for k in COUNTERS:
            setattr(self, k, 0)

    def send(self, pose: Pose) -> None:
        import queue

        try:
            self.inbox.put_nowait(pose)
        except queue.Full:
            self.skipped += 1

    def close(self) -> None:
        if self.process is None:
            return
        self.inbox.put(None)
        try:
            counts = self.outbox.get(timeout=30)
            for k in COUNTERS:
                setattr(self, k, counts[k])
        finally:
            self.process.join(timeout=10)
            if self.process.is_alive():
                self.process.kill()
            self.process = None


def run_stream(source, sender: VmcSender, clock, fps: int = 15, frames: int | None = None,
               realtime: bool = True):
    """Stream ``source`` through ``sender`` on the fixed-rate loop (:mod:`app.live.loop`).

    Args:
        source: ``capture(index) -> frames or None``, ``estimate(frames, t) -> Pose or
            None`` and ``ended`` (bool): a take replay, the studio, live cameras.
        clock: ``now()`` and ``sleep_until(t)`` (``RealClock`` live, ``ManualClock`` in
            tests); nothing here reads the wall clock.
        fps: the clock's rate (15, the original system's).
        frames: stop after this many frame slots (None: until the source ends).
    Returns:
        the loop's :class:`~app.live.loop.LoopStats` (frames, dropped, timings).
    """
    from app.live.loop import Loop

    def capture(state):
        return source.capture(state.index)

    def engine(state):
        state.pose = None if state.frames is None else source.estimate(state.frames, state.t)

    def outputs(state):
        if state.pose is not None:
            sender.send(state.pose)

    loop = Loop(fps, clock, capture, engine=engine, outputs=outputs, realtime=realtime)
    return loop.run(frames=frames, until=lambda: source.ended)
