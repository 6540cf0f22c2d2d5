"""VMC streaming over loopback UDP: addresses, bone names, bundle sizes, one rotation."""

from __future__ import annotations

import socket
import sys

import numpy as np
import pytest
from pythonosc import dispatcher, osc_server
from pythonosc.osc_bundle import OscBundle
from test_retarget import t_pose
from test_retarget_truth import truth_recording

from app.commands.stream import ReplaySource
from app.export.vmc import MAX_BYTES, VmcSender, pack, parse_target, run_stream, unity_rotation
from app.live.loop import ManualClock
from mocap.model import Body, J, Pose, PoseWriter, Recording
from mocap.puppet import BONES, Skeleton

# Unity's HumanBodyBones (the body part; fingers, eyes, jaw, toes left out)
HUMAN_BODY_BONES = {
    "Hips", "LeftUpperLeg", "RightUpperLeg", "LeftLowerLeg", "RightLowerLeg", "LeftFoot",
    "RightFoot", "Spine", "Chest", "UpperChest", "Neck", "Head", "LeftShoulder",
    "RightShoulder", "LeftUpperArm", "RightUpperArm", "LeftLowerArm", "RightLowerArm",
    "LeftHand", "RightHand", "LeftToes", "RightToes",
}  # fmt: skip
ADDRESSES = {"/VMC/Ext/Root/Pos", "/VMC/Ext/Bone/Pos", "/VMC/Ext/OK", "/VMC/Ext/T"}
BODY = Body.default()


@pytest.fixture
def kickcap(monkeypatch):
    """``app.cli.main`` with only export and stream registered, so that another
    command's work in progress cannot break these tests."""
    import app.cli

    monkeypatch.setattr(app.cli, "_command_modules", lambda: ["export", "stream"])
    return app.cli.main


@pytest.fixture
def receiver():
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(2.0)
    try:
        yield sock
    finally:
        sock.close()


def drain(sock: socket.socket) -> list[bytes]:
    out = []
    sock.settimeout(0.3)
    try:
        while True:
            out.append(sock.recv(65536))
    except TimeoutError:
        return out


def messages(datagrams: list[bytes]) -> list:
    out = []
    for d in datagrams:
        assert OscBundle.dgram_is_bundle(d)
        out += [m for m in OscBundle(d)]
    return out


def recording(positions: np.ndarray, fps: float = 15) -> Recording:
    poses = [Pose(p, np.isfinite(p).all(axis=1).astype(float), t=f / fps, frame=f)
             for f, p in enumerate(positions)]
    return Recording({"fps": fps}, poses)


def test_stream_over_loopback_at_the_15fps_clock(receiver):
    port = receiver.getsockname()[1]
    # independent random poses, one per frame: the direct retargeting follows them exactly
    sender = VmcSender.udp(Skeleton.from_body(BODY), "127.0.0.1", port, fit=False)
    clock = ManualClock()
    sent_at = []
    send = sender.send
    sender.send = lambda pose: (sent_at.append(clock.now()), send(pose))[1]
    truth = truth_recording(BODY, 6, seed=4)
    truth[3] = np.nan  # a frame with nobody seen
    stats = run_stream(ReplaySource(recording(truth), 15), sender, clock, fps=15)
    sender.close()
    assert stats.frames == 7 and sender.frames == 6  # the 7th slot finds the end
    assert np.allclose(sent_at, np.arange(6) / 15)
    datagrams = drain(receiver)
    assert len(datagrams) == sender.bundles and sender.bundles >= 12
    assert max(len(d) for d in datagrams) <= MAX_BYTES < 1500
    msgs = messages(datagrams)
    assert {m.address for m in msgs} == ADDRESSES
    bones = [m.params[0] for m in msgs if m.address == "/VMC/Ext/Bone/Pos"]
    assert bones == list(BONES) * 6
    assert set(bones) <= HUMAN_BODY_BONES
    times = [m.params[0] for m in msgs if m.address == "/VMC/Ext/T"]
    assert np.allclose(times, np.arange(6) / 15)
    ok = [m.params for m in msgs if m.address == "/VMC/Ext/OK"]
    assert [o[3] for o in ok] == [1, 1, 1, 0, 1, 1]
    for m in msgs:
        if m.address.endswith("/Pos"):
            assert len(m.params) == 8 and isinstance(m.params[0], str)
            q = np.array(m.params[4:])
            assert np.linalg.norm(q) == pytest.approx(1.0, abs=1e-5)


def test_one_rotation_against_a_hand_computed_value():
    """Left forearm bent 90 degrees forward from the T-pose, the body turned to face
    kickcap +X. By hand: kickcap +X, +Y, +Z are Unity +X, +Z, +Y. Facing +Y -> +X is a
    yaw of -90 degrees about kickcap +Z: in Unity +90 degrees about +Y (forward +Z turns
    to +X, left-handed), q = (0, sin 45, 0, cos 45). The forearm's local rotation takes
    -X (rest, pointing left) to forward: kickcap +Y, Unity +Z, again +90 degrees about
    Unity +Y. The Hips sit at the mid-hip, Unity (x, z, y)."""
    p = t_pose(facing_deg=-90.0, at=(0.3, -0.2))  # facing +X; the left side is at +Y
    p[J["l_hand"]] = p[J["l_elbow"]] + [BODY.forearm, 0, 0]  # forearm forward (+X)
    sk = Skeleton.from_body(BODY)
    sent = []
    sender = VmcSender(sk, client=type("C", (), {"send": lambda self, b: sent.append(b)})(),
                       fit=False)
    sender.send(Pose(p, np.ones(14), t=0.0))
    bone = {m.params[0]: m.params[1:] for b in sent for m in b
            if m.address == "/VMC/Ext/Bone/Pos"}
    h = np.sqrt(0.5)
    assert np.allclose(bone["Hips"][3:], [0, h, 0, h], atol=1e-6)
    assert np.allclose(bone["Hips"][:3], [0.3, 1.0, -0.2], atol=1e-6)
    assert np.allclose(bone["LeftLowerArm"][3:], [0, h, 0, h], atol=1e-6)
    assert np.allclose(bone["LeftUpperArm"][3:], [0, 0, 0, 1], atol=1e-6)
    # the same conversion, by the quaternion rule (x, y, z, w) -> (-x, -z, -y, w)
    rz = np.array([[0.0, 1, 0], [-1, 0, 0], [0, 0, 1]])  # -90 degrees about kickcap z
    assert np.allclose(unity_rotation(rz), [0, h, 0, h])


def test_python_osc_server_reads_every_message(receiver):
    got = []
    disp = dispatcher.Dispatcher()
    disp.map("/VMC/Ext/*", lambda address, *args: got.append((address, args)))
    server = osc_server.BlockingOSCUDPServer(("127.0.0.1", 0), disp)
    server.timeout = 1.0
    try:
        sender = VmcSender.udp(Skeleton.from_body(BODY), *server.server_address)
        bundles = sender.send(Pose(t_pose(), np.ones(14), t=0.5))
        for _ in bundles:
            server.handle_request()
        sender.close()
    finally:
        server.server_close()
    assert [a for a, _ in got].count("/VMC/Ext/Bone/Pos") == len(BONES)
    assert ("/VMC/Ext/T", (0.5,)) in got and ("/VMC/Ext/OK", (1, 3, 0, 1)) in got


def test_pack_keeps_order_and_size():
    sk = Skeleton.from_body(BODY)
    from app.export.vmc import frame_messages

    msgs = frame_messages(sk, np.zeros(3), np.tile(np.eye(3), (19, 1, 1)), 0.0, True)
    for limit in (200, 600, MAX_BYTES):
        bundles = pack(msgs, limit)
        assert all(b.size <= limit for b in bundles)
        assert [m.dgram for b in bundles for m in b] == [m.dgram for m in msgs]
    with pytest.raises(ValueError, match="cannot fit"):
        pack(msgs, 60)


def test_parse_target():
    assert parse_target("10.0.0.2:39540") == ("10.0.0.2", 39540)
    assert parse_target(":9000") == ("127.0.0.1", 9000)
    assert parse_target("localhost") == ("localhost", 39539)
    with pytest.raises(ValueError, match="--vmc"):
        parse_target("host:port")


def test_stream_command_replays_a_take(kickcap, tmp_path, receiver):
    take = tmp_path / "take"
    with PoseWriter(take / "truth.jsonl", fps=15) as out:
        for f, p in enumerate(truth_recording(BODY, 3, seed=9)):
            out.write(Pose(p, np.ones(14), t=f / 15, frame=f))
    port = receiver.getsockname()[1]
    argv = ["stream", "--vmc", f"127.0.0.1:{port}", "--source", "take", str(take)]
    assert kickcap(argv) == 0
    msgs = messages(drain(receiver))
    assert [m.params[0] for m in msgs if m.address == "/VMC/Ext/T"] == pytest.approx(
        [0, 1 / 15, 2 / 15])


def test_stream_errors_are_clear(kickcap, tmp_path, capsys, monkeypatch):
    assert kickcap(["stream", "--source", "take", str(tmp_path)]) == 1
    assert "truth.jsonl" in capsys.readouterr().err
    assert kickcap(["stream", "--source", "webcam"]) == 1
    assert "expected one of" in capsys.readouterr().err
    monkeypatch.setitem(sys.modules, "app.studio", None)  # not importable
    assert kickcap(["stream", "--source", "studio"]) == 1
    assert "virtual studio" in capsys.readouterr().err
    monkeypatch.setitem(sys.modules, "app.live.capture", None)
    rig = tmp_path / "rig.yaml"
    rig.write_text("fps: 15\ncameras: []\n")
    assert kickcap(["stream", "--source", "rig", str(rig)]) == 1
    assert "live capture" in capsys.readouterr().err


def _bones(sender, pose) -> dict[str, tuple]:
    return {m.params[0]: m.params[1:] for b in sender.send(pose) for m in b
            if m.address == "/VMC/Ext/Bone/Pos"}


def _ok(sender, pose) -> int:
    return [m.params[3] for b in sender.send(pose) for m in b
            if m.address == "/VMC/Ext/OK"][0]


def test_rotations_and_the_hips_position_by_default_bone_positions_on_request():
    sk = Skeleton.from_body(BODY)
    null = type("C", (), {"send": lambda self, b: None})()
    pose = Pose(t_pose(at=(0.3, -0.2)), np.ones(14), t=0.0)
    plain = _bones(VmcSender(sk, null), pose)
    assert np.allclose(plain["Hips"][:3], [0.3, 1.0, -0.2], atol=1e-3)  # the mid-hip
    assert all(np.allclose(v[:3], 0.0) for name, v in plain.items() if name != "Hips")
    full = _bones(VmcSender(sk, null, bone_positions=True), pose)
    b = BONES.index("LeftLowerArm")
    assert np.allclose(full["LeftLowerArm"][:3], np.array(sk.offsets[b])[[0, 2, 1]])
    assert np.allclose([v[3:] for v in plain.values()], [v[3:] for v in full.values()])


def test_tracking_flag_is_off_while_the_pose_is_not_trusted():
    sk = Skeleton.from_body(BODY)
    null = type("C", (), {"send": lambda self, b: None})()
    sender = VmcSender(sk, null)
    good = t_pose()
    assert _ok(sender, Pose(good, np.ones(14), t=0.0)) == 1
    no_hip = good.copy()
    no_hip[J["l_hip"]] = np.nan  # a trunk landmark missing
    assert _ok(sender, Pose(no_hip, np.ones(14), t=1 / 15)) == 0
    few = good.copy()
    few[[J[n] for n in ("l_hand", "r_hand", "l_foot", "r_foot", "head")]] = np.nan
    assert _ok(sender, Pose(few, np.ones(14), t=2 / 15)) == 0  # 9 of 14 known
    far = good.copy()
    far[[J[n] for n in ("l_elbow", "l_hand", "r_elbow", "r_hand", "l_knee", "l_foot",
                        "r_knee", "r_foot")]] += [0.0, 0.0, 0.6]  # limbs 0.6 m off the body
    assert _ok(sender, Pose(far, np.ones(14), t=3 / 15)) == 0
    assert _ok(sender, Pose(good, np.ones(14), t=4 / 15)) == 1
    assert sender.untrusted == 3


# --- lag and jitter, measured by our own receiver on loopback ------------------------------


def received_landmarks(sk: Skeleton, msgs: list) -> np.ndarray:
    """(F, 14, 3) kickcap-world landmarks rebuilt from received VMC frames: the Hips'
    position and every bone's rotation, Unity -> kickcap, through the skeleton's FK."""
    from mocap.puppet.retarget import forward, landmarks

    U = np.array([[1.0, 0, 0], [0, 0, 1], [0, 1, 0]])
    frames, cur = [], {}
    for m in msgs:
        if m.address == "/VMC/Ext/Bone/Pos":
            cur[m.params[0]] = m.params[1:]
        elif m.address == "/VMC/Ext/T":
            frames.append(cur)
            cur = {}
    out = []
    for fr in frames:
        from scipy.spatial.transform import Rotation

        local = np.stack([U @ Rotation.from_quat(fr[b][3:]).as_matrix() @ U for b in BONES])
        root = U @ np.array(fr["Hips"][:3])
        out.append(landmarks(sk, *forward(sk, root, local)))
    return np.array(out)


def stream_and_receive(sk, positions, sock, **kwargs) -> np.ndarray:
    """Stream ``positions`` to ``sock`` while a thread reads it (so the kernel's
    buffer never overflows), then rebuild the received landmarks."""
    import threading

    got, done = [], threading.Event()

    def read():
        sock.settimeout(0.05)
        while True:
            try:
                got.append(sock.recv(65536))
            except TimeoutError:
                if done.is_set():
                    return

    reader = threading.Thread(target=read)
    reader.start()
    sender = VmcSender.udp(sk, "127.0.0.1", sock.getsockname()[1], **kwargs)
    run_stream(ReplaySource(recording(positions), 15), sender, ManualClock(), fps=15)
    sender.close()
    done.set()
    reader.join()
    return received_landmarks(sk, messages(got))


def test_lag_at_the_feet_during_a_walk_is_under_30mm(receiver):
    """The default smoothing and fit, measured at a receiver: a clean walk (the studio's
    walk clip, on a body 8 % larger than the one the defaults were chosen on)."""
    import dataclasses

    from test_bvh import FPS

    from app.studio.program import Program
    from app.studio.scene import Scene
    from app.studio.skeleton import Skeleton as ActorSkeleton

    big = dataclasses.replace(BODY, **{f.name: 1.08 * getattr(BODY, f.name)
                                       for f in dataclasses.fields(BODY)})
    actor = ActorSkeleton.from_body(big)
    prog = Program("walk", actor, Scene.default().motion)
    walk = []
    for f in range(int(8 * FPS)):
        m = prog.sample(f / FPS)
        walk.append(actor.landmarks(*actor.forward(m.root, m.rots)))
    walk = np.array(walk)
    sk = Skeleton.from_body(big)
    from mocap.puppet import OneEuroParams

    got = stream_and_receive(sk, walk, receiver, smoothing=OneEuroParams())
    raw = stream_and_receive(sk, walk, receiver)
    feet = [J["l_foot"], J["r_foot"]]
    lag = np.linalg.norm(got[:, feet] - walk[:, feet], axis=-1)
    fit_only = np.linalg.norm(raw[:, feet] - walk[:, feet], axis=-1)
    print(f"VMC feet during a walk: median {np.median(lag) * 1000:.1f} mm, p95 "
          f"{np.percentile(lag, 95) * 1000:.1f} mm from the truth (default smoothing); "
          f"unsmoothed {np.median(fit_only) * 1000:.1f} mm")
    assert len(got) == len(walk)
    assert np.median(lag) < 0.03


def test_background_sender_fits_and_sends_from_its_own_process(receiver):
    """The stream's sender beside a live engine: a real second process, real UDP."""
    from app.export.vmc import BackgroundSender

    sk = Skeleton.from_body(BODY)
    sender = BackgroundSender(sk, "127.0.0.1", receiver.getsockname()[1], queue=16)
    assert sender.process.pid != __import__("os").getpid()
    for f in range(5):
        sender.send(Pose(t_pose(), np.ones(14), t=f / 15, frame=f))
    sender.close()
    assert sender.frames == 5 and sender.skipped == 0 and sender.untrusted == 0
    msgs = messages(drain(receiver))
    assert [m.params[0] for m in msgs if m.address == "/VMC/Ext/T"] == pytest.approx(
        [f / 15 for f in range(5)])
    assert len([m for m in msgs if m.address == "/VMC/Ext/Bone/Pos"]) == 5 * len(BONES)


def test_stream_from_the_studio_plays_its_footage_through_the_engine(kickcap, receiver, capsys):
    """``--source studio``: footage rendered ahead (into the test's cache), the engine in
    this process, the fit and the sending in another; real sockets."""
    import threading

    got = []
    stop = threading.Event()

    def read():
        receiver.settimeout(0.1)
        while not stop.is_set():
            try:
                got.append(receiver.recv(65536))
            except TimeoutError:
                continue

    reader = threading.Thread(target=read)
    reader.start()
    try:
        port = receiver.getsockname()[1]
        assert kickcap(["stream", "--vmc", f"127.0.0.1:{port}", "--source", "studio",
                        "--frames", "8", "--program", "walk"]) == 0
    finally:
        stop.set()
        reader.join()
    out = capsys.readouterr().out
    sent = int(out.split("sent ")[1].split(" frames")[0])
    times = [m.params[0] for m in messages(got) if m.address == "/VMC/Ext/T"]
    assert sent >= 1 and len(times) == sent
    assert all(b > a for a, b in zip(times, times[1:], strict=False))
    bones = [m.params[0] for m in messages(got) if m.address == "/VMC/Ext/Bone/Pos"]
    assert bones[:len(BONES)] == list(BONES)
