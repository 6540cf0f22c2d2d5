"""BVH export round trip: export, read back with an independent reader, FK, compare.

The reader and FK here are written from the BVH format itself (not from app.export.bvh):
channels in hierarchy order, ``world = parent_world @ R_ch1 @ R_ch2 @ R_ch3``, a
joint at ``parent + parent_world @ (OFFSET + position channels)``, then BVH Y up
back to kickcap Z up: (x, y, z)_bvh -> (x, -z, y).
"""

from __future__ import annotations

import numpy as np
import pytest
from test_retarget_truth import truth_recording

from mocap.model import JOINTS, Body, J, Pose, PoseWriter

FPS = 15

# landmark -> ("joint" | "end", BVH node name); torso = midpoint of mid-hip, mid-shoulder
AT = {
    "head": ("end", "Head"),
    "l_shoulder": ("joint", "LeftUpperArm"), "r_shoulder": ("joint", "RightUpperArm"),
    "l_elbow": ("joint", "LeftLowerArm"), "r_elbow": ("joint", "RightLowerArm"),
    "l_hand": ("end", "LeftHand"), "r_hand": ("end", "RightHand"),
    "l_hip": ("joint", "LeftUpperLeg"), "r_hip": ("joint", "RightUpperLeg"),
    "l_knee": ("joint", "LeftLowerLeg"), "r_knee": ("joint", "RightLowerLeg"),
    "l_foot": ("end", "LeftFoot"), "r_foot": ("end", "RightFoot"),
}  # fmt: skip


@pytest.fixture
def kickcap(monkeypatch):
    """``app.cli.main`` with only export and stream registered, so that another
    command's work in progress cannot break these tests."""
    import app.cli

    monkeypatch.setattr(app.cli, "_command_modules", lambda: ["export", "stream"])
    return app.cli.main


# --- an independent BVH reader ------------------------------------------------------------


def read_bvh(text: str) -> tuple[list[dict], np.ndarray, float]:
    """-> (nodes in file order: name, parent index, offset, channels, end offset or
    None), (F, C) channel values, frame time."""
    tok = text.split()
    pos = 0

    def take(expected: str | None = None) -> str:
        nonlocal pos
        t = tok[pos]
        pos += 1
        if expected is not None and t != expected:
            raise AssertionError(f"BVH: expected {expected!r}, got {t!r} at token {pos}")
        return t

    nodes: list[dict] = []

    def node(parent: int) -> None:
        take()  # ROOT / JOINT
        me = {"name": take(), "parent": parent, "channels": [], "end": None}
        nodes.append(me)
        index = len(nodes) - 1
        take("{")
        while True:
            t = take()
            if t == "OFFSET":
                me["offset"] = np.array([float(take()) for _ in range(3)])
            elif t == "CHANNELS":
                me["channels"] = [take() for _ in range(int(take()))]
            elif t == "JOINT":
                pos_back()
                node(index)
            elif t == "End":
                take("Site")
                take("{")
                take("OFFSET")
                me["end"] = np.array([float(take()) for _ in range(3)])
                take("}")
            elif t == "}":
                return
            else:
                raise AssertionError(f"BVH: unexpected token {t!r}")

    def pos_back() -> None:
        nonlocal pos
        pos -= 1

    take("HIERARCHY")
    assert tok[pos] == "ROOT"
    node(-1)
    take("MOTION")
    take("Frames:")
    frames = int(take())
    take("Frame")
    take("Time:")
    frame_time = float(take())
    n = sum(len(nd["channels"]) for nd in nodes)
    values = np.array([float(v) for v in tok[pos:]]).reshape(frames, n)
    return nodes, values, frame_time


def _axis_rot(axis: str, deg: float) -> np.ndarray:
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    if axis == "X":
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    if axis == "Y":
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def bvh_fk(nodes: list[dict], row: np.ndarray) -> tuple[dict, dict]:
    """One frame -> ({node: joint position}, {node: end site position}), BVH axes."""
    joints, ends, world = {}, {}, {}
    k = 0
    for i, nd in enumerate(nodes):
        R, t = np.eye(3), nd["offset"].copy()
        for ch in nd["channels"]:
            v = row[k]
            k += 1
            if ch.endswith("position"):
                t["XYZ".index(ch[0])] += v
            else:
                R = R @ _axis_rot(ch[0], v)
        if nd["parent"] < 0:
            world[i], joints[nd["name"]] = R, t
        else:
            pw = world[nd["parent"]]
            joints[nd["name"]] = joints[nodes[nd["parent"]]["name"]] + pw @ t
            world[i] = pw @ R
        if nd["end"] is not None:
            ends[nd["name"]] = joints[nd["name"]] + world[i] @ nd["end"]
    return joints, ends


def bvh_landmarks(text: str) -> np.ndarray:
    """(F, 14, 3) kickcap-world landmarks from a BVH file's FK."""
    nodes, values, _ = read_bvh(text)
    out = np.zeros((len(values), len(JOINTS), 3))
    for f, row in enumerate(values):
        joints, ends = bvh_fk(nodes, row)
        for name, (kind, node_name) in AT.items():
            x, y, z = (joints if kind == "joint" else ends)[node_name]
            out[f, J[name]] = (x, -z, y)
        mid_hip = 0.5 * (out[f, J["l_hip"]] + out[f, J["r_hip"]])
        mid_sh = 0.5 * (out[f, J["l_shoulder"]] + out[f, J["r_shoulder"]])
        out[f, J["torso"]] = 0.5 * (mid_hip + mid_sh)
    return out


# --- helpers --------------------------------------------------------------------------------


def write_recording(path, positions: np.ndarray, fps: float = FPS) -> None:
    with PoseWriter(path, fps=fps) as out:
        for f, p in enumerate(positions):
            known = np.all(np.isfinite(p), axis=1)
            out.write(Pose(p, known.astype(float), t=f / fps, frame=f))


def export(kickcap, tmp_path, positions, *extra) -> tuple[str, np.ndarray]:
    """Export in metres facing -Z (the axes :func:`bvh_landmarks` reads back)."""
    rec, bvh = tmp_path / "poses.jsonl", tmp_path / "out.bvh"
    write_recording(rec, positions)
    argv = ["export", str(rec), "--bvh", str(bvh), "--forward=-z", "--units", "m", *extra]
    assert kickcap(argv) == 0
    return bvh.read_text(), np.round(positions, 6)  # the recording keeps 6 decimals


def studio_truth(clip: str, seconds: float) -> np.ndarray:
    """Landmarks of the virtual studio's actor performing ``clip`` (no rendering)."""
    program = pytest.importorskip("app.studio.program")
    scene = pytest.importorskip("app.studio.scene")
    skeleton = pytest.importorskip("app.studio.skeleton")
    sk = skeleton.Skeleton.from_body(Body.default())
    prog = program.Program(clip, sk, scene.Scene.default().motion)
    out = []
    for f in range(int(seconds * FPS)):
        m = prog.sample(f / FPS)
        out.append(sk.landmarks(*sk.forward(m.root, m.rots)))
    return np.array(out)


# --- tests ----------------------------------------------------------------------------------


def test_truth_like_round_trip_within_1cm(kickcap, tmp_path, capsys):
    truth = truth_recording(Body.default(), 150, seed=3)  # independent poses: direct
    text, expected = export(kickcap, tmp_path, truth, "--direct")
    err = np.linalg.norm(bvh_landmarks(text) - expected, axis=-1)
    print(f"truth-like BVH round trip: max {err.max() * 1000:.4f} mm")
    assert err.max() < 0.01
    assert err.max() < 1e-4  # in fact: the file's 6 decimals


def test_studio_clip_round_trip_within_1cm(kickcap, tmp_path):
    truth = studio_truth("kick", 4.0)
    text, expected = export(kickcap, tmp_path, truth)
    err = np.linalg.norm(bvh_landmarks(text) - expected, axis=-1)
    # the studio's crown sits 1.5 cm ahead of the neck axis: 0.4 mm off the modelled length
    assert err.max() < 0.01, err.max()


def test_hierarchy_is_what_blender_reads(kickcap, tmp_path):
    text, _ = export(kickcap, tmp_path, truth_recording(Body.default(), 3, seed=1), "--fps", "30",
                     "--direct")
    nodes, values, frame_time = read_bvh(text)
    root = nodes[0]
    assert root["name"] == "Hips" and root["parent"] == -1
    assert root["channels"] == ["Xposition", "Yposition", "Zposition",
                                "Zrotation", "Xrotation", "Yrotation"]
    assert all(nd["channels"] == ["Zrotation", "Xrotation", "Yrotation"] for nd in nodes[1:])
    assert sorted(nd["name"] for nd in nodes if nd["end"] is not None) == sorted(
        ["Head", "LeftHand", "RightHand", "LeftFoot", "RightFoot"])
    assert frame_time == pytest.approx(1 / 30)
    assert len(values) == 5  # 3 frames at 15 fps onto a 30 fps grid: t = 0 .. 2/15
    body = Body.default()
    by_name = {nd["name"]: nd for nd in nodes}
    assert np.linalg.norm(by_name["LeftLowerArm"]["offset"]) == pytest.approx(body.upper_arm)
    assert np.linalg.norm(by_name["LeftLowerLeg"]["offset"]) == pytest.approx(body.thigh)
    assert by_name["LeftUpperArm"]["offset"][0] == pytest.approx(-body.shoulder_width / 2)


def wobbly(truth: np.ndarray, seed: int = 0) -> np.ndarray:
    """An engine-like recording: every segment's length off by up to +-3 cm (per frame),
    landmarks jittered by 5 mm, some landmarks NaN and a few whole frames NaN."""
    rng = np.random.default_rng(seed)
    out = truth.copy()
    chains = [("l_shoulder", "l_elbow", "l_hand"), ("r_shoulder", "r_elbow", "r_hand"),
              ("l_hip", "l_knee", "l_foot"), ("r_hip", "r_knee", "r_foot")]
    for f in range(len(out)):
        for chain in chains:
            a, b, c = (J[n] for n in chain)
            ab, bc = truth[f, b] - truth[f, a], truth[f, c] - truth[f, b]
            out[f, b] = out[f, a] + ab * (1 + rng.uniform(-0.03, 0.03) / np.linalg.norm(ab))
            out[f, c] = out[f, b] + bc * (1 + rng.uniform(-0.03, 0.03) / np.linalg.norm(bc))
        out[f, J["head"]] += rng.uniform(-0.03, 0.03) * rng.normal(size=3) / np.sqrt(3)
    out += rng.normal(scale=0.005, size=out.shape)
    hide = rng.random(out.shape[:2]) < 0.08
    out[hide] = np.nan
    out[rng.choice(len(out), size=3, replace=False)] = np.nan
    return out


def test_wobbly_engine_like_recording_exports(kickcap, tmp_path, capsys):
    truth = studio_truth("kick", 4.0)
    noisy = wobbly(truth)
    text, expected = export(kickcap, tmp_path, noisy)
    out = capsys.readouterr().out
    assert "FK vs input landmarks" in out and "held bone" in out
    fk = bvh_landmarks(text)
    assert np.all(np.isfinite(fk))
    d = np.linalg.norm(fk - expected, axis=-1)
    d = d[np.isfinite(d)]
    print(f"wobbly recording: FK vs input mean {d.mean() * 100:.2f} cm, "
          f"p95 {np.percentile(d, 95) * 100:.2f} cm, max {d.max() * 100:.2f} cm")
    assert np.median(d) < 0.03 and np.percentile(d, 95) < 0.08


def test_export_errors_name_the_file(kickcap, tmp_path, capsys):
    missing = tmp_path / "nope.jsonl"
    assert kickcap(["export", str(missing), "--bvh", str(tmp_path / "o.bvh")]) == 1
    assert str(missing) in capsys.readouterr().err
    rec = tmp_path / "empty.jsonl"
    write_recording(rec, np.zeros((0, 14, 3)))
    assert kickcap(["export", str(rec), "--bvh", str(tmp_path / "o.bvh")]) == 1
    assert "no frames" in capsys.readouterr().err


def test_another_frame_rate_interpolates_between_frames(kickcap, tmp_path):
    """Blender's default 24 fps: each grid time lies between two recorded frames; the
    file at 24 fps passes between the 15 fps landmarks, not holding them."""
    truth = studio_truth("walk", 2.0)
    text, _ = export(kickcap, tmp_path, truth, "--fps", "24")
    nodes, values, frame_time = read_bvh(text)
    assert frame_time == pytest.approx(1 / 24) and len(values) == 1 + int(29 / 15 * 24)
    fk = bvh_landmarks(text)
    t = np.arange(len(fk)) / 24
    expect = np.stack([np.stack([np.interp(t, np.arange(len(truth)) / 15, truth[:, j, k])
                                 for k in range(3)], axis=-1) for j in range(14)], axis=1)
    d = np.linalg.norm(fk - expect, axis=-1)
    assert np.median(d) < 0.005, np.median(d)


def test_the_recording_rate_keeps_every_frame_as_it_is():
    """On the recording's own rate, with times rounded as recordings keep them, no frame
    is blended with its neighbour (an unknown neighbour would wipe it out)."""
    from app.export.bvh import resample

    t = np.round(np.arange(6) / 15, 6)
    p = np.random.default_rng(0).normal(size=(6, 14, 3))
    p[2, 3] = np.nan
    c = np.where(np.isfinite(p).all(axis=-1), 0.9, 0.0)
    grid, q, cq = resample(t, p, c, 15)
    assert len(grid) == 6
    seen = ~np.isnan(p)
    assert np.array_equal(np.isnan(q), ~seen) and np.allclose(q[seen], p[seen])
    assert np.array_equal(cq, c)


def test_the_body_in_the_recordings_header_is_the_skeletons(kickcap, tmp_path, capsys):
    """A recording that names its body (kickcap track writes the one it tracked with,
    measured or given) is exported on that skeleton, with no --body."""
    tall = Body.default().scaled(1.87)
    truth = truth_recording(tall, 20, seed=2)
    rec, bvh = tmp_path / "poses.jsonl", tmp_path / "out.bvh"
    with PoseWriter(rec, fps=FPS, body=tall.to_dict()) as out:
        for f, p in enumerate(truth):
            out.write(Pose(p, np.ones(len(p)), t=f / FPS, frame=f))
    assert kickcap(["export", str(rec), "--bvh", str(bvh), "--forward=-z", "--units", "m",
                    "--direct"]) == 0
    assert "header" in capsys.readouterr().out
    err = np.linalg.norm(bvh_landmarks(bvh.read_text()) - np.round(truth, 6), axis=-1)
    assert err.max() < 1e-4  # the tall body's lengths, not configs/body.yaml's
