"""glTF export, read back with independent readers: ``gltflib`` (a glTF library the
project does not write with) for the file, ``bvhio`` for the BVH it is compared with.

The animation is evaluated here from the glTF spec (node TRS, parent @ child; rotations
as quaternions x, y, z, w) at each keyframe, and every joint's world position is
compared with the BVH's, both exported from the golden engine recording.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mocap.puppet import BONES

REPO = Path(__file__).resolve().parents[1]
ENGINE = REPO / "assets" / "recordings" / "studio_kick_engine.jsonl"
_COMPONENTS = {5126: np.float32, 5123: np.uint16, 5125: np.uint32, 5121: np.uint8}
_WIDTH = {"SCALAR": 1, "VEC3": 3, "VEC4": 4, "MAT4": 16}


@pytest.fixture
def kickcap(monkeypatch):
    import app.cli

    monkeypatch.setattr(app.cli, "_command_modules", lambda: ["export"])
    return app.cli.main


def accessor(gltf, index: int) -> np.ndarray:
    """An accessor's data (count, width) from the GLB's binary chunk."""
    model = gltf.model
    acc = model.accessors[index]
    view = model.bufferViews[acc.bufferView]
    blob = gltf.get_glb_resource().data
    dtype = _COMPONENTS[acc.componentType]
    width = _WIDTH[acc.type]
    start = (view.byteOffset or 0) + (acc.byteOffset or 0)
    raw = np.frombuffer(blob, dtype=dtype, count=acc.count * width, offset=start)
    return raw.reshape(acc.count, width)


def world_positions(gltf) -> tuple[list[str], np.ndarray]:
    """Node names and (K, nodes, 3) world positions at each keyframe, glTF axes."""
    model = gltf.model
    anim = model.animations[0]
    times = accessor(gltf, anim.samplers[0].input)[:, 0]
    K = len(times)
    n = len(model.nodes)
    T = np.array([node.translation or [0.0, 0.0, 0.0] for node in model.nodes], float)
    T = np.repeat(T[None], K, axis=0)
    Q = np.array([node.rotation or [0.0, 0.0, 0.0, 1.0] for node in model.nodes], float)
    Q = np.repeat(Q[None], K, axis=0)
    for ch in anim.channels:
        data = accessor(gltf, anim.samplers[ch.sampler].output).astype(float)
        assert len(data) == K
        (T if ch.target.path == "translation" else Q)[:, ch.target.node] = data
    parent = {c: i for i, node in enumerate(model.nodes) for c in (node.children or [])}
    out = np.zeros((K, n, 3))
    R_world = np.zeros((K, n, 3, 3))
    order = []

    def visit(i):
        order.append(i)
        for c in model.nodes[i].children or []:
            visit(c)

    for root in model.scenes[model.scene].nodes:
        visit(root)
    for i in order:
        R = Rotation.from_quat(Q[:, i]).as_matrix()
        if i in parent:
            p = parent[i]
            out[:, i] = out[:, p] + np.einsum("kij,kj->ki", R_world[:, p], T[:, i])
            R_world[:, i] = R_world[:, p] @ R
        else:
            out[:, i], R_world[:, i] = T[:, i], R
    return [node.name for node in model.nodes], out


def test_glb_opens_with_its_skin_and_animation_and_matches_the_bvh(kickcap, tmp_path, capsys):
    gltflib = pytest.importorskip("gltflib")
    bvhio = pytest.importorskip("bvhio")
    glb, bvh = tmp_path / "kick.glb", tmp_path / "kick.bvh"
    # the same conventions in both files: facing +Z, Y up, metres
    assert kickcap(["export", str(ENGINE), "--gltf", str(glb), "--bvh", str(bvh),
                    "--units", "m"]) == 0
    assert "twist steps" in capsys.readouterr().out
    gltf = gltflib.GLTF.load_glb(str(glb))
    model = gltf.model
    # the skin: 19 joints, rest-pose inverse bind matrices, every vertex weighted to one
    skin = model.skins[0]
    names = [model.nodes[j].name for j in skin.joints]
    assert names == list(BONES)
    mesh_node = next(node for node in model.nodes if node.mesh is not None)
    assert mesh_node.skin == 0
    prim = model.meshes[mesh_node.mesh].primitives[0]
    weights = accessor(gltf, prim.attributes.WEIGHTS_0)
    joints = accessor(gltf, prim.attributes.JOINTS_0)
    assert np.allclose(weights.sum(axis=1), 1.0)
    assert set(np.unique(joints[:, 0])) == set(range(len(BONES)))
    ibm = accessor(gltf, skin.inverseBindMatrices).reshape(-1, 4, 4).transpose(0, 2, 1)
    # at rest (no animation: every rotation identity) a joint's global transform is the
    # sum of the translations down its chain, and its inverse bind matrix undoes it
    parent = {c: i for i, node in enumerate(model.nodes) for c in (node.children or [])}
    for j, inv in zip(skin.joints, ibm, strict=True):
        at, i = np.zeros(3), j
        while True:
            at += np.array(model.nodes[i].translation)
            if i not in parent:
                break
            i = parent[i]
        assert np.allclose(inv[:3, :3], np.eye(3)) and np.allclose(inv[3], [0, 0, 0, 1])
        assert np.allclose(inv[:3, 3], -at, atol=1e-6)
    # the animation: every bone's rotation and the Hips' translation, at the take's times
    anim = model.animations[0]
    paths = sorted((model.nodes[c.target.node].name, c.target.path) for c in anim.channels)
    assert paths == sorted([(b, "rotation") for b in BONES] + [("Hips", "translation")])
    node_names, gl = world_positions(gltf)
    times = accessor(gltf, anim.samplers[0].input)[:, 0]
    assert np.allclose(np.diff(times), 1 / 15, atol=1e-5)
    # the BVH read by bvhio: world joint positions per frame
    root = bvhio.readAsHierarchy(str(bvh))
    layout = root.layout()
    bvh_names = [j.Name for j, _, _ in layout]
    assert set(BONES) <= set(bvh_names)
    worst = 0.0
    for k in range(0, len(times), 7):
        root.loadPose(k)
        for j, _, _ in layout:
            if j.Name in BONES:
                p = np.array(j.PositionWorld)
                worst = max(worst, float(np.linalg.norm(gl[k, node_names.index(j.Name)] - p)))
    print(f"glTF vs BVH joint positions: max {worst * 1000:.3f} mm")
    assert worst < 1e-4  # float32 in the glTF, 6 decimals in the BVH


def test_glb_passes_the_node_structure_a_viewer_needs(tmp_path):
    from app.export.gltf import gltf_document
    from mocap.model import Body, Recording
    from mocap.puppet import Skeleton, retarget

    rec = Recording.load(ENGINE)
    sk = Skeleton.from_body(Body.default())
    motion = retarget(rec.positions[:10], rec.times[:10], sk)
    doc = gltf_document(sk, motion)
    assert doc.asset.version == "2.0" and doc.scene == 0
    end_names = {n.name for n in doc.nodes if n.name and n.name.endswith(("Top", "Tip"))}
    assert end_names == {"HeadTop", "LeftHandTip", "RightHandTip", "LeftToeTip",
                         "RightToeTip"}
    times = doc.accessors[doc.animations[0].samplers[0].input]
    assert times.min == [0.0] and times.max[0] == pytest.approx(9 / 15)
