"""The camera cluster on Zenoh: kickcap node x 6 + kickcap fuse as real processes on
loopback, over a studio take; the wire encoding; the keys."""

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from app.cli import main
from mocap.model import Recording

FRAMES = 16
ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def take(tmp_path_factory):
    from app.studio import Studio, write_take
    from mocap.model import Body, Rig

    out = tmp_path_factory.mktemp("cluster_take")
    with Studio(Rig.load("configs/studio.yaml"), Body.default(), program="kick", seed=4) as st:
        write_take(out, st, seconds=FRAMES / 15, progress=False)
    return out


@pytest.fixture(scope="module")
def small_take(tmp_path_factory):
    """The same take at 320x240. Six nodes, the fusion and a node restarting share this
    machine's two cores, where a real cluster gives each node its own computer: at
    full size the fusion's loop has no headroom left here, and what the killed-node test
    asks of the clock would measure the machine, not the fusion."""
    from app.studio import Studio, write_take
    from mocap.model import Body, Rig

    rig = yaml.safe_load((ROOT / "configs" / "studio.yaml").read_text())
    for cam in rig["cameras"]:
        cam["size"] = [cam["size"][0] // 2, cam["size"][1] // 2]
        (fx, _, cx), (_, fy, cy) = cam["K"][0], cam["K"][1]
        cam["K"][0] = [fx / 2, 0.0, (cx + 0.5) / 2 - 0.5]  # pixel centres stay centres
        cam["K"][1] = [0.0, fy / 2, (cy + 0.5) / 2 - 0.5]
    out = tmp_path_factory.mktemp("cluster_small_take")
    with Studio(Rig.from_dict(rig), Body.default(), program="kick", seed=4) as st:
        write_take(out, st, seconds=FRAMES / 15, progress=False)
    return out


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def kickcap(*args) -> subprocess.Popen:
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    return subprocess.Popen([sys.executable, "-m", "app", *map(str, args)], cwd=ROOT, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def cameras(take) -> list[str]:
    return [c["name"] for c in yaml.safe_load((take / "rig.yaml").read_text())["cameras"]]


def finish(procs, timeout=120) -> list[tuple[int, str]]:
    out = []
    for p in procs:
        try:
            text, _ = p.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            p.kill()
            text, _ = p.communicate()
        out.append((p.returncode, text))
    return out


def summary_of(text: str) -> dict:
    return json.loads([ln for ln in text.splitlines() if ln.startswith("{")][-1])


def test_six_nodes_and_the_fusion_give_tracks_poses_bit_for_bit(take, tmp_path):
    port = free_port()
    fused = tmp_path / "fused.jsonl"
    fuse = kickcap("fuse", "--rig", take / "rig.yaml", "--body", take / "body.yaml",
                   "--listen", f"127.0.0.1:{port}", "--out", fused, "--wait-ms", "10000",
                   "--json", "--join-seconds", "60")
    # one node's clock runs 250 ms ahead: records are grouped by capture time on the
    # fusion's clock, so it must not matter
    nodes = [kickcap("node", "--rig", take / "rig.yaml", "--camera", cam, "--take", take,
                     "--fusion", f"127.0.0.1:{port}", "--lockstep", "--json",
                     *(["--clock-offset-ms", "250"] if cam == "h1" else []))
             for cam in cameras(take)]
    results = finish([*nodes, fuse], timeout=240)
    for code, text in results:
        assert code == 0, text
    s = summary_of(results[-1][1])
    assert s["fused"] == FRAMES and s["skipped_groups"] == 0
    assert not any("refused" in m or "stopped" in m for m in s["messages"]), s["messages"]
    assert sorted(e["camera"] for e in s["events"] if e["type"] == "ended") == sorted(
        cameras(take))
    for cam, n in s["nodes"].items():
        assert n["records"] == n["used"] == FRAMES, (cam, n)
    # the offset the fast node measured: the fusion's clock minus its own
    assert abs(s["nodes"]["h1"]["offset_ms"] + 250) < 10, s["nodes"]["h1"]
    assert abs(s["nodes"]["h0"]["offset_ms"]) < 10

    tracked = tmp_path / "tracked.jsonl"
    assert main(["track", str(take), "--out", str(tracked), "--quiet"]) == 0
    a, b = Recording.load(tracked), Recording.load(fused)
    assert a.positions.shape == b.positions.shape == (FRAMES, 14, 3)
    assert np.array_equal(a.positions, b.positions, equal_nan=True)
    assert np.isfinite(b.positions).all(axis=2).mean() > 0.9


def _read_lines(proc, lines: list) -> threading.Thread:
    def run():
        for line in proc.stdout:
            lines.append(line)

    t = threading.Thread(target=run, daemon=True)
    t.start()
    return t


def test_a_killed_node_is_reported_the_clock_goes_on_and_it_rejoins(small_take):
    take = small_take
    port = free_port()
    fuse = kickcap("fuse", "--rig", take / "rig.yaml", "--body", take / "body.yaml",
                   "--listen", f"127.0.0.1:{port}", "--seconds", "10", "--json",
                   "--join-seconds", "60")

    def node(cam):
        return kickcap("node", "--rig", take / "rig.yaml", "--camera", cam, "--take", take,
                       "--loop", "--fusion", f"127.0.0.1:{port}")

    nodes = {cam: node(cam) for cam in cameras(take)}
    lines: list[str] = []
    reader = _read_lines(nodes["h2"], lines)
    end = time.monotonic() + 90
    while not any("joined the fusion" in ln for ln in lines) and time.monotonic() < end:
        time.sleep(0.05)
    assert any("joined the fusion" in ln for ln in lines), "".join(lines)
    time.sleep(2.5)
    nodes["h2"].send_signal(signal.SIGKILL)
    nodes["h2"].wait()
    reader.join(timeout=5)
    time.sleep(1.0)
    again = node("h2")
    killed = nodes.pop("h2")
    results = finish([*nodes.values(), again, fuse], timeout=120)
    s = summary_of(results[-1][1])
    events = [(e["type"], e["camera"]) for e in s["events"]]
    assert ("stopped", "h2") in events and ("rejoined", "h2") in events, s["events"]
    stopped = next(e["t"] for e in s["events"] if e["type"] == "stopped")
    back = [e for e in s["events"] if e["type"] == "used again" and e["camera"] == "h2"]
    assert back and back[0]["after_s"] <= 1.0, s["events"]
    assert stopped < back[0]["t"] < 10
    # the clock went on: the slots of the 10 s, most of them with a new pose (seven
    # processes on two cores: in slow spells of this machine the full suite's run
    # dropped 17 slots, then 30 with 118 fused, the test alone none; what is tested is
    # that the clock and the fusion go on, not how fast this machine is that minute)
    assert s["slots"] == 150 and s["dropped"] <= 45, s
    assert s["fused"] >= 105, s
    assert s["nodes"]["h2"]["joins"] == 2
    for cam in ("h0", "h1", "h3", "h4", "top"):
        assert s["nodes"][cam]["used"] >= 110, (cam, s["nodes"][cam])
    assert killed.returncode == -signal.SIGKILL
    for code, text in results:  # the others, the restarted one and the fusion
        assert code == 0, text


def test_a_node_without_the_rigs_keys_is_not_heard(take, tmp_path):
    assert main(["keys", "--out", str(tmp_path / "k1")]) == 0
    assert main(["keys", "--out", str(tmp_path / "k2")]) == 0
    assert (tmp_path / "k1" / "kickcap.key").stat().st_mode & 0o077 == 0
    assert main(["keys", "--out", str(tmp_path / "k1")]) == 1  # never overwritten
    port = free_port()
    fuse = kickcap("fuse", "--rig", take / "rig.yaml", "--listen", f"127.0.0.1:{port}",
                   "--keys", tmp_path / "k1", "--seconds", "2", "--join-seconds", "4",
                   "--json")

    def node(cam, *keys):
        return kickcap("node", "--rig", take / "rig.yaml", "--camera", cam, "--take", take,
                       "--fusion", f"127.0.0.1:{port}", "--join-seconds", "4", *keys,
                       "--frames", "5")

    wrong = [node("h0", "--keys", tmp_path / "k2"), node("h1")]
    right = node("h2", "--keys", tmp_path / "k1")
    res = finish([*wrong, right, fuse], timeout=120)
    for code, text in res[:2]:
        assert code == 1 and "cannot reach the fusion" in text, text
    assert res[2][0] == 0, res[2][1]
    s = summary_of(res[3][1])
    assert s["nodes"]["h2"]["joins"] == 1 and s["nodes"]["h2"]["records"] == 5
    assert s["nodes"]["h0"]["joins"] == s["nodes"]["h1"]["joins"] == 0
    assert s["nodes"]["h0"]["records"] == s["nodes"]["h1"]["records"] == 0


def test_another_rig_or_wire_version_is_refused_on_both_sides(take, tmp_path):
    import zenoh

    from app.nodes import transport, wire

    other = tmp_path / "other"
    other.mkdir()
    rig = yaml.safe_load((take / "rig.yaml").read_text())
    rig["cameras"][0]["t"][0] += 0.01  # a camera moved: not the same calibration
    (other / "rig.yaml").write_text(yaml.safe_dump(rig))
    port = free_port()
    fuse = kickcap("fuse", "--rig", take / "rig.yaml", "--listen", f"127.0.0.1:{port}",
                   "--seconds", "3", "--join-seconds", "1")
    moved = kickcap("node", "--rig", other / "rig.yaml", "--camera", "h0", "--take", take,
                    "--fusion", f"127.0.0.1:{port}", "--join-seconds", "30")
    # a node of the next wire version: a real node process whose wire module says 2
    newer = subprocess.Popen(
        [sys.executable, "-c", "import sys, app.nodes.wire as w; w.WIRE = 2; "
         "from app.cli import main; sys.exit(main(sys.argv[1:]))", "node", "--rig",
         str(take / "rig.yaml"), "--camera", "h1", "--take", str(take), "--fusion",
         f"127.0.0.1:{port}", "--join-seconds", "30"],
        cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    (code, text), (code2, text2) = finish([moved, newer])
    assert code == 2 and "its rig file is not the fusion's" in text, text
    assert code2 == 2 and "wire version 1, this side speaks 2" in text2, text2

    session = transport.open_session(transport.node_config(f"127.0.0.1:{port}", None), "t")
    try:
        keys = wire.Keys("rig")

        def ask(msg: bytes) -> dict:
            for r in session.get(keys.join, payload=msg, timeout=5.0):
                if r.ok is not None:
                    return json.loads(bytes(r.ok.payload.to_bytes()))
            raise AssertionError("no answer")

        from mocap.model import Rig

        digest = wire.rig_digest(Rig.load(take / "rig.yaml"))
        stranger = ask(wire.dumps({"camera": "h9", "rig": digest}))
        assert not stranger["ok"] and "not in the rig" in stranger["why"]
        # records of another version are refused, and said so once
        session.put(keys.record("h3"), json.dumps({"wire": 7, "camera": "h3"}).encode(),
                    encoding=zenoh.Encoding.APPLICATION_JSON)
        # a record without its fields, and one stamped an hour ahead: said, not fused,
        # and no callback raises
        session.put(keys.record("h4"), wire.dumps({"camera": "h4"}))
        from mocap.views.analyzer import ViewRecord

        ahead, blob = wire.encode_record(ViewRecord("h0", "side"), 0, time.time() + 3600, 0.0,
                                         time.time())
        session.put(keys.record("h0"), ahead, attachment=blob)
        time.sleep(0.3)
    finally:
        session.close()
    code, text = finish([fuse])[0]
    assert code == 0, text
    assert "refused a node: its rig file is not the fusion's" in text
    assert "join: wire version 2, this side speaks 1" in text and "not in the rig" in text
    assert text.count("camera h3: records refused: record: wire version 7") == 1, text
    assert "camera h4: records refused: record from camera 'h4': field 'stamp'" in text
    assert "camera h0: records refused: stamped +3600" in text
    assert "Traceback" not in text and "callback error" not in text, text


def test_beyond_loopback_needs_keys_and_bad_addresses_are_named():
    from app.nodes import transport
    from mocap.errors import InputError

    with pytest.raises(InputError, match="beyond loopback"):
        transport.fusion_config("0.0.0.0:7447", None)
    with pytest.raises(InputError, match="beyond loopback"):
        transport.node_config("192.168.1.20:7447", None)
    with pytest.raises(InputError, match="--fusion: expected HOST:PORT"):
        transport.node_config("fusionbox", None)
    with pytest.raises(InputError, match="missing ca.pem"):
        transport.fusion_config("127.0.0.1:7447", "/nonexistent/keys")


def test_records_and_floor_blocks_cross_the_wire_unchanged(take):
    from app.nodes import wire
    from app.take import Take
    from mocap.engine import Engine, EngineParams

    t = Take.open(take)
    engine = Engine(t.rig, t.body, t.backgrounds, EngineParams(processes=1))
    records = engine.analyze(next(iter(t.frames())))
    for rec in records.values():
        payload, blob = wire.encode_record(rec, 3, 12.5, -0.25, 12.52)
        head, back = wire.decode_record(payload, blob)
        assert head["frame"] == 3 and head["stamp"] == 12.5 and head["offset"] == -0.25
        assert np.array_equal(back.mask, rec.mask)
        for name in ("centroid", "start", "maxima", "contour", "colour_hands"):
            assert np.array_equal(getattr(back, name), getattr(rec, name), equal_nan=True)
        assert back.features.keys() == rec.features.keys()
        assert back.own_top == rec.own_top
        assert len(payload) + len(blob) < 40_000  # a VGA view's record on the wire
        json.loads(payload, parse_constant=lambda c: pytest.fail(f"{c} in a payload"))
    from mocap.views.floor import DARKER

    draw = np.random.default_rng(0).random((120, 160))
    blocks = np.where(draw > 0.6, 255, np.where(draw > 0.3, DARKER, 0)).astype(np.uint8)
    head, back = wire.decode_floor(*wire.encode_floor("h0", 2, 1.0, blocks))
    assert np.array_equal(back, blocks) and head["camera"] == "h0"
    with pytest.raises(wire.WireError, match="attachment of"):
        wire.decode_floor(wire.encode_floor("h0", 2, 1.0, blocks)[0], b"\x00" * 10)
    with pytest.raises(wire.WireError, match="wire version 2"):
        wire.loads(b'{"wire": 2}', "record")
    with pytest.raises(wire.WireError, match="not a JSON object"):
        wire.loads(b"\x00garbage", "pose")
    import dataclasses

    stacked = dataclasses.replace(next(iter(records.values())), own_top=57)
    assert wire.decode_record(*wire.encode_record(stacked, 0, 0.0, 0.0, 0.0))[1].own_top == 57
    payload, blob = wire.encode_record(next(iter(records.values())), 0, 0.0, 0.0, 0.0)
    with pytest.raises(wire.WireError, match="blobs"):
        wire.decode_record(payload, blob[:100])


def test_nodes_on_live_devices_stamp_frames_at_capture(take):
    """Six nodes whose cameras are devices (the take's videos, paced as cameras, each
    started on its own: not synchronised), their plates loaded as play loads them."""
    port = free_port()
    fuse = kickcap("fuse", "--rig", take / "rig.yaml", "--body", take / "body.yaml",
                   "--listen", f"127.0.0.1:{port}", "--seconds", "3", "--json",
                   "--join-seconds", "60")
    nodes = [kickcap("node", "--rig", take / "rig.yaml", "--camera", cam, "--device",
                     take / "video" / f"{cam}.mp4", "--loop", "--background",
                     take / "background", "--fusion", f"127.0.0.1:{port}", "--json")
             for cam in cameras(take)]
    results = finish([*nodes, fuse], timeout=120)
    for code, text in results:
        assert code == 0, text
    s = summary_of(results[-1][1])
    assert s["fused"] >= 20, s
    for cam, n in s["nodes"].items():
        assert n["records"] >= 5 and n["used"] >= 5, (cam, n)
        # capture to arrival, on the fusion's clock: positive, and well under a second
        assert 0 < n["latency_ms"]["median"] < 500, (cam, n)
    sent = [summary_of(text) for _, text in results[:-1]]
    assert all(n["frames"] >= 5 for n in sent), sent


def test_keys_name_the_camera_and_the_digest_ignores_devices(take):
    import dataclasses

    from app.nodes import wire
    from mocap.model import Rig

    assert wire.Keys("camera").camera_of("kickcap/camera/camera/h0/record") == "h0"
    rig = Rig.load(take / "rig.yaml")
    moved = type(rig)(tuple(dataclasses.replace(c, device="/dev/video0") for c in rig),
                      fps=rig.fps)
    assert wire.rig_digest(moved) == wire.rig_digest(rig)
