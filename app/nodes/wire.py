"""The camera cluster's key expressions and the encoding of its messages (wire 1).

Every message is a Zenoh sample whose payload is one JSON object (UTF-8) carrying
``"wire": WIRE``; a record or a floor message also carries a binary attachment. The
keys, under ``kickcap/<rig>`` (``<rig>``: the rig file's name without ``.yaml``)::

    camera/<name>/alive    liveliness token: the node of that camera is up
    camera/<name>/record   node -> fusion: one frame's analysis (attachment: the mask
                           and the arrays, binary)
    camera/<name>/floor    node -> nodes: the frame's blocks for the cross-view shadow
                           test (attachment: the blocks, np.packbits)
    camera/<name>/floors   liveliness token: that node sends floor blocks
    fusion/alive           liveliness token: the fusion is up
    fusion/join            queryable: a node asks to join, the reply says yes or why not
    fusion/leave           queryable: a node says its frames have ended (a take's end)
    fusion/clock           queryable: the fusion's clock, for the nodes' offset estimates
    session                fusion -> all: the session's epoch (its clock), once a second
    pose                   fusion -> all: each fused pose (what a robot subscribes to)

docs/cluster.md documents each message field by field; a change of any field's
meaning changes ``WIRE``, and the two sides refuse each other with a message that
says so.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
import zlib
from pathlib import Path

import numpy as np

from mocap.model import Pose, Rig
from mocap.model.pose import JOINTS
from mocap.views.analyzer import ViewRecord, record_from_wire, record_to_wire
from mocap.views.floor import DARKER

WIRE = 1
PREFIX = "kickcap"


def rig_name(path: str | Path) -> str:
    """The rig's name in key expressions: the file's stem, other characters as ``_``."""
    return re.sub(r"[^A-Za-z0-9_-]", "_", Path(path).stem) or "rig"


def rig_digest(rig: Rig) -> str:
    """A short digest of the rig's cameras (names, roles, sizes, calibration): the
    node and the fusion must hold the same rig file (each machine's ``device`` fields
    aside)."""
    d = rig.to_dict()
    d["cameras"] = [{k: v for k, v in c.items() if k != "device"} for c in d["cameras"]]
    text = json.dumps(d, sort_keys=True, default=float)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


class Keys:
    """The key expressions of one rig (see the module's docstring)."""

    def __init__(self, rig: str) -> None:
        self.rig = rig
        self.base = f"{PREFIX}/{rig}"
        self.alive_all = f"{self.base}/camera/*/alive"
        self.records_all = f"{self.base}/camera/*/record"
        self.floor_all = f"{self.base}/camera/*/floor"
        self.floors_all = f"{self.base}/camera/*/floors"
        self.fusion_alive = f"{self.base}/fusion/alive"
        self.join = f"{self.base}/fusion/join"
        self.leave = f"{self.base}/fusion/leave"
        self.clock = f"{self.base}/fusion/clock"
        self.session = f"{self.base}/session"
        self.pose = f"{self.base}/pose"

    def alive(self, camera: str) -> str:
        return f"{self.base}/camera/{camera}/alive"

    def record(self, camera: str) -> str:
        return f"{self.base}/camera/{camera}/record"

    def floor(self, camera: str) -> str:
        return f"{self.base}/camera/{camera}/floor"

    def floors(self, camera: str) -> str:
        """Liveliness token: this camera's node sends floor blocks (the others wait
        for them)."""
        return f"{self.base}/camera/{camera}/floors"

    @staticmethod
    def camera_of(key: str) -> str:
        """The camera name in ``.../camera/<name>/<what>``."""
        return str(key).split("/")[-2]


class WireError(ValueError):
    """A message that is not of this wire version, or not well formed."""


def _finite(v):
    """NaN and infinities as null: the payloads are strict JSON."""
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, dict):
        return {k: _finite(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_finite(x) for x in v]
    return v


def dumps(obj: dict) -> bytes:
    return json.dumps(_finite({"wire": WIRE, **obj}), separators=(",", ":"),
                      allow_nan=False).encode()


def loads(payload: bytes, what: str) -> dict:
    """A message's JSON object; WireError naming ``what`` when it is not wire 1."""
    try:
        msg = json.loads(bytes(payload))
    except (ValueError, UnicodeDecodeError) as err:
        raise WireError(f"{what}: not a JSON object ({err})") from None
    if not isinstance(msg, dict):
        raise WireError(f"{what}: not a JSON object")
    if msg.get("wire") != WIRE:
        raise WireError(f"{what}: wire version {msg.get('wire')!r}, this side speaks {WIRE}")
    return msg


# --- records ---------------------------------------------------------------------------

def encode_record(rec: ViewRecord, frame: int, stamp: float, offset: float,
                  sent: float) -> tuple[bytes, bytes]:
    """A view's record as (payload, attachment): the analysis header with the node's
    frame counter, its capture ``stamp`` and send time (node clock, seconds) and its
    estimate of the fusion's clock minus its own (``offset``, seconds)."""
    head, blob = record_to_wire(rec)
    head.update(frame=int(frame), stamp=float(stamp), offset=float(offset), sent=float(sent))
    return dumps(head), blob


def decode_record(payload: bytes, attachment: bytes | None) -> tuple[dict, ViewRecord]:
    head = loads(payload, "record")
    try:
        float(head["stamp"]), float(head["offset"]), int(head["frame"])
        return head, record_from_wire(head, attachment or None)
    except (KeyError, TypeError, ValueError, AttributeError, zlib.error) as err:
        raise WireError(f"record from camera {head.get('camera')!r}: field {err}") from None


# --- floor blocks -----------------------------------------------------------------------

def encode_floor(camera: str, frame: int, stamp: float, blocks: np.ndarray
                 ) -> tuple[bytes, bytes]:
    """A view's differing blocks (uint8: 0, 255, or :data:`~mocap.views.floor.DARKER`
    where darkened alone) as (payload, attachment): two bit planes, packed 8 to a byte
    (differs; darkened alone)."""
    head = {"camera": camera, "frame": int(frame), "stamp": float(stamp),
            "shape": list(blocks.shape)}
    return dumps(head), np.packbits(blocks > 0).tobytes() + np.packbits(
        blocks == DARKER).tobytes()


def decode_floor(payload: bytes, attachment: bytes | None) -> tuple[dict, np.ndarray]:
    head = loads(payload, "floor")
    try:
        str(head["camera"]), int(head["frame"]), float(head["stamp"])
        h, w = (int(v) for v in head["shape"])
        raw = np.frombuffer(attachment or b"", np.uint8)
        plane = -(-h * w // 8)
        if len(raw) != 2 * plane:
            raise ValueError(f"attachment of {len(raw)} bytes, expected {2 * plane} for "
                             f"{h}x{w} blocks")
        differs = np.unpackbits(raw[:plane], count=h * w).reshape(h, w)
        darker = np.unpackbits(raw[plane:], count=h * w).reshape(h, w)
        return head, np.where(darker > 0, np.uint8(DARKER), differs * np.uint8(255))
    except (KeyError, TypeError, ValueError) as err:
        raise WireError(f"floor from camera {head.get('camera')!r}: {err}") from None


# --- poses ------------------------------------------------------------------------------

def _rows(a: np.ndarray) -> list:
    return [row.tolist() if np.all(np.isfinite(row)) else None for row in a]


def encode_pose(pose: Pose, stamp: float, hint: np.ndarray, lost: bool,
                cameras: list[str]) -> bytes:
    """A fused pose: ``positions`` (14 x [x, y, z] metres, null: not seen) in the order
    of ``joints``, ``confidence``, the capture ``stamp`` (fusion clock), the cameras used,
    and ``hint``: the tracked positions the nodes project as the next frame's hints;
    ``lost``: tracking was lost (the nodes forget their tracked features)."""
    return dumps({"frame": int(pose.frame), "t": float(pose.t), "stamp": float(stamp),
                  "joints": list(JOINTS), "positions": _rows(pose.positions),
                  "confidence": [round(float(c), 4) for c in pose.confidence],
                  "hint": _rows(hint), "lost": bool(lost), "cameras": cameras})


def decode_positions(rows: list) -> np.ndarray:
    """``positions`` or ``hint`` of a pose message as a (14, 3) array, NaN for null;
    WireError when it is not that."""
    try:
        a = np.array([[np.nan] * 3 if v is None else v for v in rows], dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise WireError(f"pose: positions: {err}") from None
    if a.shape != (len(JOINTS), 3):
        raise WireError(f"pose: positions: expected {len(JOINTS)} x 3, got {a.shape}")
    return a
