"""glTF 2.0 export (``.glb``) of a retargeted recording: a skinned humanoid and its animation.

Blender, three.js viewers, Unity and Godot open it as it is. Written with ``pygltflib``.

**Axes and units** (glTF's own): Y up, the asset facing +Z, metres, so the subject's
right is -X: a kickcap vector ``(x, y, z)`` (Z up) is written ``(-x, z, y)``
(:data:`app.export.bvh.AXES_PLUS_Z`, the same as the BVH's default), a rotation ``R``
as ``AXES @ R @ AXES.T``. As in the BVH, kickcap's world comes in turned half round
about the vertical; the avatar faces the viewer's front.

**Scene**: a node per bone (Unity ``HumanBodyBones`` names, :data:`mocap.puppet.BONES`)
in the retargeting skeleton's hierarchy, translation = the bone's offset (the rest pose
is the T-pose, every rotation identity), and an end node under the head, each hand and
each foot (``HeadTop``, ``LeftHandTip``, ... at the end sites). One mesh: a box along
each bone, each vertex bound to its bone with weight 1 (rigid skinning), with the
skin's inverse bind matrices from the rest pose. One animation: per bone a rotation
channel, and the Hips' translation, sampled at the recording's frame times (LINEAR:
glTF interpolates rotations by slerp; consecutive quaternions are kept in the same
hemisphere so that it takes the short way).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pygltflib as g
from scipy.spatial.transform import Rotation

from app.export.bvh import AXES_PLUS_Z as AXES
from mocap.puppet import BONES, PARENT, Motion, Skeleton
from mocap.puppet.retarget import forward

END_NODES = {"Head": "HeadTop", "LeftHand": "LeftHandTip", "RightHand": "RightHandTip",
             "LeftFoot": "LeftToeTip", "RightFoot": "RightToeTip"}
BOX_HALF_WIDTH = 0.035  # metres: the boxes' half thickness across the bone

_FLOAT, _USHORT, _UINT = 5126, 5123, 5125
_ARRAY, _ELEMENTS = 34962, 34963


def quaternions(motion: Motion) -> np.ndarray:
    """(F, 19, 4) float32 (x, y, z, w), glTF axes, each bone's track in one hemisphere."""
    F, nb = motion.local.shape[:2]
    q = Rotation.from_matrix(AXES @ motion.local.reshape(-1, 3, 3) @ AXES.T).as_quat()
    q = q.reshape(F, nb, 4)
    for f in range(1, F):  # the short way between neighbours
        flip = np.sum(q[f] * q[f - 1], axis=-1) < 0
        q[f, flip] *= -1.0
    return q.astype(np.float32)


def rest_positions(skeleton: Skeleton) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Joint positions (19, 3) and end sites (name -> (3,)) at rest, kickcap world."""
    _, P = forward(skeleton, skeleton.rest_hips, np.tile(np.eye(3), (len(BONES), 1, 1)))
    ends = {name: P[BONES.index(name)] + e for name, e in skeleton.ends.items()}
    return P, ends


def _box(a: np.ndarray, b: np.ndarray, half: float) -> tuple[np.ndarray, np.ndarray]:
    """A box from ``a`` to ``b`` (glTF axes): 8 vertices (8, 3), 12 triangles (36,)."""
    d = b - a
    n = np.linalg.norm(d)
    u = d / n if n > 1e-9 else np.array([0.0, 1.0, 0.0])
    ref = np.array([0.0, 1.0, 0.0]) if abs(u[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    e1 = np.cross(u, ref)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(u, e1)
    corners = [end + half * (s1 * e1 + s2 * e2) for end in (a, b)
               for s1, s2 in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    faces = [(0, 2, 1), (0, 3, 2), (4, 5, 6), (4, 6, 7), (0, 1, 5), (0, 5, 4),
             (1, 2, 6), (1, 6, 5), (2, 3, 7), (2, 7, 6), (3, 0, 4), (3, 4, 7)]
    return np.array(corners), np.array(faces).ravel()


def humanoid_mesh(skeleton: Skeleton) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The rest pose's boxes, glTF axes: positions (V, 3) float32, joint index per
    vertex (V,) and triangle indices (T * 3,)."""
    P, ends = rest_positions(skeleton)
    verts, joints, idx = [], [], []
    for b, name in enumerate(BONES):
        tips = [P[c] for c, p in enumerate(PARENT) if p == b]
        if name in ends:
            tips.append(ends[name])
        unique: list[np.ndarray] = []
        for tip in tips:  # the chest's three children meet at mid-shoulder: one box
            if all(np.linalg.norm(tip - u) > 1e-6 for u in unique):
                unique.append(tip)
        for tip in unique:
            v, f = _box(AXES @ P[b], AXES @ tip, BOX_HALF_WIDTH)
            idx.append(f + sum(len(x) for x in verts))
            verts.append(v)
            joints.append(np.full(len(v), b))
    return (np.concatenate(verts).astype(np.float32), np.concatenate(joints),
            np.concatenate(idx).astype(np.uint32))


class _Blob:
    """The binary buffer: appends arrays as buffer views and accessors."""

    def __init__(self, gltf: g.GLTF2) -> None:
        self.gltf, self.data = gltf, bytearray()

    def add(self, array: np.ndarray, kind: str, component: int, target: int | None = None,
            minmax: bool = False) -> int:
        while len(self.data) % 4:
            self.data.append(0)
        raw = np.ascontiguousarray(array).tobytes()
        self.gltf.bufferViews.append(g.BufferView(buffer=0, byteOffset=len(self.data),
                                                  byteLength=len(raw), target=target))
        self.data.extend(raw)
        flat = np.asarray(array).reshape(len(array), -1)
        acc = g.Accessor(bufferView=len(self.gltf.bufferViews) - 1, componentType=component,
                         count=len(array), type=kind)
        if minmax:
            acc.min = [float(v) for v in flat.min(axis=0)]
            acc.max = [float(v) for v in flat.max(axis=0)]
        self.gltf.accessors.append(acc)
        return len(self.gltf.accessors) - 1


def gltf_document(skeleton: Skeleton, motion: Motion) -> g.GLTF2:
    """The whole glTF document (with its binary blob set) for ``motion``."""
    gltf = g.GLTF2(asset=g.Asset(generator="kickcap", version="2.0"))
    blob = _Blob(gltf)
    P_rest, _ = rest_positions(skeleton)
    # nodes: the bones (0..18), then the end nodes, then the mesh node
    for b, name in enumerate(BONES):
        t = skeleton.rest_hips if b == 0 else skeleton.offsets[b]
        gltf.nodes.append(g.Node(name=name, translation=[float(v) for v in AXES @ t]))
    for bone, end_name in END_NODES.items():
        b = BONES.index(bone)
        gltf.nodes.append(g.Node(name=end_name, translation=[
            float(v) for v in AXES @ skeleton.ends[bone]]))
        gltf.nodes[b].children.append(len(gltf.nodes) - 1)
    for b in range(1, len(BONES)):
        gltf.nodes[PARENT[b]].children.append(b)
    for node in gltf.nodes:
        node.children.sort()

    verts, vjoint, tri = humanoid_mesh(skeleton)
    joints4 = np.zeros((len(verts), 4), dtype=np.uint16)
    joints4[:, 0] = vjoint
    weights4 = np.zeros((len(verts), 4), dtype=np.float32)
    weights4[:, 0] = 1.0
    prim = g.Primitive(
        attributes=g.Attributes(
            POSITION=blob.add(verts, "VEC3", _FLOAT, _ARRAY, minmax=True),
            JOINTS_0=blob.add(joints4, "VEC4", _USHORT, _ARRAY),
            WEIGHTS_0=blob.add(weights4, "VEC4", _FLOAT, _ARRAY)),
        indices=blob.add(tri, "SCALAR", _UINT, _ELEMENTS))
    gltf.meshes.append(g.Mesh(name="kickcap_humanoid", primitives=[prim]))
    # inverse bind matrices: the rest pose is a translation of each joint (glTF axes)
    ibm = np.tile(np.eye(4, dtype=np.float32), (len(BONES), 1, 1))
    ibm[:, :3, 3] = -(P_rest @ AXES.T)
    ibm_cols = np.swapaxes(ibm, 1, 2)  # glTF matrices are column-major
    gltf.skins.append(g.Skin(name="kickcap_skeleton", skeleton=0,
                             joints=list(range(len(BONES))),
                             inverseBindMatrices=blob.add(ibm_cols.reshape(-1, 16), "MAT4",
                                                          _FLOAT)))
    gltf.nodes.append(g.Node(name="kickcap_body", mesh=0, skin=0))
    gltf.scenes.append(g.Scene(name="kickcap", nodes=[0, len(gltf.nodes) - 1]))
    gltf.scene = 0

    times = np.asarray(motion.t, dtype=np.float32) - np.float32(motion.t[0])
    t_acc = blob.add(times, "SCALAR", _FLOAT, minmax=True)
    q = quaternions(motion)
    anim = g.Animation(name="kickcap_take")
    for b in range(len(BONES)):
        anim.samplers.append(g.AnimationSampler(
            input=t_acc, output=blob.add(q[:, b], "VEC4", _FLOAT), interpolation="LINEAR"))
        anim.channels.append(g.AnimationChannel(
            sampler=len(anim.samplers) - 1, target=g.AnimationChannelTarget(node=b,
                                                                            path="rotation")))
    root = (motion.root @ AXES.T).astype(np.float32)
    anim.samplers.append(g.AnimationSampler(input=t_acc, output=blob.add(root, "VEC3", _FLOAT),
                                            interpolation="LINEAR"))
    anim.channels.append(g.AnimationChannel(
        sampler=len(anim.samplers) - 1, target=g.AnimationChannelTarget(node=0,
                                                                        path="translation")))
    gltf.animations.append(anim)
    gltf.buffers.append(g.Buffer(byteLength=len(blob.data)))
    gltf.set_binary_blob(bytes(blob.data))
    return gltf


def write_glb(path: str | Path, skeleton: Skeleton, motion: Motion) -> Path:
    """Write the binary glTF (``.glb``) of ``motion`` to ``path``; returns the path."""
    if len(motion.t) == 0:
        raise ValueError("glTF export: no frames")
    if len(motion.t) > 1 and not np.all(np.diff(motion.t) > 0):
        raise ValueError("glTF export: frame times must increase")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    gltf_document(skeleton, motion).save_binary(str(path))
    return path
