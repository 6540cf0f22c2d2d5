"""The 14-landmark Pose and its JSON Lines recording (docs/formats.md).

Recording format: line 1 is a header, every later line one frame::

    {"format": "kickcap.poses", "version": 1, "fps": 15, "units": "m", "joints": [...]}
    {"frame": 0, "t": 0.0, "p": [[x, y, z] or null, ...], "c": [0.93, ...]}

The writer flushes every frame, so a crash loses at most the frame being written;
the reader accepts a truncated last line with a warning and loses nothing before it.
"""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Iterator
from dataclasses import dataclass, field
from itertools import chain
from pathlib import Path

import numpy as np

from mocap.errors import InputError

JOINTS: tuple[str, ...] = (
    "head",
    "torso",
    "l_shoulder",
    "r_shoulder",
    "l_elbow",
    "r_elbow",
    "l_hand",
    "r_hand",
    "l_hip",
    "r_hip",
    "l_knee",
    "r_knee",
    "l_foot",
    "r_foot",
)
J = {name: i for i, name in enumerate(JOINTS)}
"""Landmark name -> row index in ``Pose.positions``."""

FORMAT = "kickcap.poses"
VERSION = 1


class PoseFormatError(InputError):
    """A pose recording that cannot be read; the message names the file and line."""


@dataclass
class Pose:
    """One frame's landmarks.

    Attributes:
        positions: (14, 3) float64, metres, world frame, rows in :data:`JOINTS` order;
            NaN rows for landmarks that could not be estimated.
        confidence: (14,) float64 in [0, 1]; 0 where the position is NaN.
        t: time of the frame, seconds.
        frame: frame index.
    """

    positions: np.ndarray = field(default_factory=lambda: np.full((len(JOINTS), 3), np.nan))
    confidence: np.ndarray = field(default_factory=lambda: np.zeros(len(JOINTS)))
    t: float = 0.0
    frame: int = 0

    def __post_init__(self) -> None:
        self.positions = np.asarray(self.positions, dtype=np.float64).reshape(len(JOINTS), 3)
        self.confidence = np.asarray(self.confidence, dtype=np.float64).reshape(len(JOINTS))

    @classmethod
    def empty(cls, t: float = 0.0, frame: int = 0) -> Pose:
        """A pose with every landmark unknown."""
        return cls(t=t, frame=frame)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.positions[J[name]]

    @property
    def known(self) -> np.ndarray:
        """(14,) bool: landmarks with a finite position."""
        return np.all(np.isfinite(self.positions), axis=1)

    def to_json(self) -> dict:
        p = [
            [round(float(v), 6) for v in row] if ok else None
            for row, ok in zip(self.positions, self.known, strict=True)
        ]
        c = [round(float(v), 4) for v in np.where(self.known, self.confidence, 0.0)]
        return {"frame": int(self.frame), "t": round(float(self.t), 6), "p": p, "c": c}

    @classmethod
    def from_json(cls, obj: dict, where: str = "<pose>") -> Pose:
        if not isinstance(obj, dict):
            raise PoseFormatError(f"{where}: expected a JSON object for a frame")
        for key in ("frame", "t", "p"):
            if key not in obj:
                raise PoseFormatError(f"{where}: field '{key}': missing")
        p, c = obj["p"], obj.get("c")
        n = len(JOINTS)
        if not isinstance(p, list) or len(p) != n:
            raise PoseFormatError(f"{where}: field 'p': expected a list of {n} points or null")
        fast = _fast_frame(obj, p, c, n)
        if fast is not None:  # a well-formed frame (anything else is checked below)
            return fast
        pos = np.full((n, 3), np.nan)
        for i, row in enumerate(p):
            if row is None:
                continue
            if (
                not isinstance(row, list)
                or len(row) != 3
                or not all(isinstance(v, int | float) and math.isfinite(v) for v in row)
            ):
                raise PoseFormatError(
                    f"{where}: field 'p' [{i}] ({JOINTS[i]}): expected [x, y, z] numbers or "
                    f"null, got {row!r}"
                )
            pos[i] = row
        if c is None:
            conf = np.where(np.all(np.isfinite(pos), axis=1), 1.0, 0.0)
        else:
            if not isinstance(c, list) or len(c) != n or not all(
                isinstance(v, int | float) and 0.0 <= v <= 1.0 for v in c
            ):
                raise PoseFormatError(f"{where}: field 'c': expected {n} numbers in [0, 1]")
            conf = np.asarray(c, dtype=np.float64)
        if not isinstance(obj["frame"], int) or not isinstance(obj["t"], int | float):
            raise PoseFormatError(f"{where}: fields 'frame' (integer) and 't' (seconds) expected")
        return cls(positions=pos, confidence=conf, t=float(obj["t"]), frame=int(obj["frame"]))


_NUMBER_TYPES = frozenset((float, int))
_NAN_ROW = [math.nan] * 3


def _fast_frame(obj: dict, p: list, c, n: int) -> Pose | None:
    """:meth:`Pose.from_json` for a frame whose every point is null or three finite
    floats or ints and whose ``c`` is absent or n of them in [0, 1] (what writers
    write), checked with few Python calls; None for anything else, which
    ``from_json`` then checks value by value (and names what is wrong)."""
    frame, t = obj["frame"], obj["t"]
    if type(frame) is not int or type(t) not in _NUMBER_TYPES:
        return None
    given = [row for row in p if row is not None]
    if not all(type(row) is list and len(row) == 3 for row in given):
        return None
    values = list(chain.from_iterable(given))
    if not set(map(type, values)) <= _NUMBER_TYPES:
        return None
    try:
        if not all(map(math.isfinite, values)):
            return None
    except OverflowError:  # an integer too large for a float
        return None
    pos = np.array([_NAN_ROW if row is None else row for row in p], dtype=np.float64)
    if c is None:
        conf = np.array([0.0 if row is None else 1.0 for row in p])
    else:
        if type(c) is not list or len(c) != n or not set(map(type, c)) <= _NUMBER_TYPES:
            return None
        try:
            if not all(0.0 <= v <= 1.0 for v in c):
                return None
        except OverflowError:
            return None
        conf = np.array(c, dtype=np.float64)
    return Pose(positions=pos, confidence=conf, t=float(t), frame=frame)


def make_header(fps: float, **extra) -> dict:
    return {
        "format": FORMAT,
        "version": VERSION,
        "fps": fps,
        "units": "m",
        "joints": list(JOINTS),
        **extra,
    }


class PoseWriter:
    """Append frames to a JSON Lines recording, flushing after every frame.

    Use as a context manager::

        with PoseWriter(path, fps=15) as out:
            out.write(pose)
    """

    def __init__(self, path: str | Path, fps: float, **header_extra) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._f = self.path.open("w", encoding="utf-8")
        self._f.write(json.dumps(make_header(fps, **header_extra)) + "\n")
        self._f.flush()
        self.frames = 0

    def write(self, pose: Pose) -> None:
        self._f.write(json.dumps(pose.to_json(), separators=(",", ":")) + "\n")
        self._f.flush()
        self.frames += 1

    def write_gap(self, frame: int, t: float, why: str = "dropped") -> None:
        """An explicit gap: frame ``frame`` has no pose (every landmark null) and says
        why in its ``gap`` field (``"dropped"``: the loop had no time for that slot)."""
        obj = {**Pose.empty(t, frame).to_json(), "gap": why}
        self._f.write(json.dumps(obj, separators=(",", ":")) + "\n")
        self._f.flush()
        self.frames += 1

    def close(self) -> None:
        if not self._f.closed:
            self._f.close()

    def __enter__(self) -> PoseWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


@dataclass
class Recording:
    """A whole pose recording held in memory.

    Attributes:
        header: the header object (``fps``, ``joints``, ...).
        poses: the frames, in file order.
        path: where it was read from, if anywhere.
    """

    header: dict
    poses: list[Pose]
    path: Path | None = None

    @property
    def fps(self) -> float:
        return float(self.header["fps"])

    @property
    def positions(self) -> np.ndarray:
        """(F, 14, 3) float64, metres, world frame; NaN = unknown."""
        if not self.poses:
            return np.zeros((0, len(JOINTS), 3))
        return np.stack([p.positions for p in self.poses])

    @property
    def times(self) -> np.ndarray:
        """(F,) float64 seconds."""
        return np.array([p.t for p in self.poses], dtype=np.float64)

    def __len__(self) -> int:
        return len(self.poses)

    @classmethod
    def load(cls, path: str | Path) -> Recording:
        path = Path(path)
        header = None
        poses = []
        for item in iter_recording(path):
            if isinstance(item, dict):
                header = item
            else:
                poses.append(item)
        return cls(header=header, poses=poses, path=path)

    def save(self, path: str | Path) -> None:
        extra = {k: v for k, v in self.header.items() if k not in make_header(0)}
        with PoseWriter(path, fps=self.header["fps"], **extra) as out:
            for p in self.poses:
                out.write(p)


def check_header(obj, where: str) -> dict:
    if not isinstance(obj, dict) or obj.get("format") != FORMAT:
        raise PoseFormatError(
            f"{where}: not a kickcap pose recording (expected a header object with "
            f'"format": "{FORMAT}")'
        )
    if obj.get("version") != VERSION:
        raise PoseFormatError(
            f"{where}: field 'version': expected {VERSION}, got {obj.get('version')!r}"
        )
    fps = obj.get("fps")
    if isinstance(fps, bool) or not isinstance(fps, int | float) or fps <= 0:
        raise PoseFormatError(f"{where}: field 'fps': expected a positive number, got {fps!r}")
    if obj.get("units", "m") != "m":
        raise PoseFormatError(f"{where}: field 'units': expected \"m\", got {obj['units']!r}")
    if obj.get("joints") != list(JOINTS):
        raise PoseFormatError(
            f"{where}: field 'joints': expected the 14 kickcap landmarks in order {list(JOINTS)}"
        )
    return obj


def iter_recording(path: str | Path) -> Iterator[dict | Pose]:
    """Yield the header (a dict) then each :class:`Pose`, validating as it goes.

    A corrupt line raises :class:`PoseFormatError` naming the file and line number;
    an unreadable *last* line without its newline (a crash mid-write) is skipped with
    a warning.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as err:
        raise PoseFormatError(f"{path}: cannot read pose recording ({err.strerror})") from None
    except UnicodeDecodeError:
        raise PoseFormatError(f"{path}: not a text file (expected JSON Lines)") from None
    lines = text.split("\n")
    truncated_tail = not text.endswith("\n")
    if lines and lines[-1] == "":
        lines.pop()
    if not lines:
        raise PoseFormatError(f"{path}: empty file (expected a header line)")
    last_frame = None
    for number, line in enumerate(lines, start=1):
        where = f"{path}: line {number}"
        is_last = number == len(lines)
        try:
            obj = json.loads(line)
        except json.JSONDecodeError as err:
            if is_last and truncated_tail and number > 1:
                warnings.warn(
                    f"{where}: truncated last line (a write cut short) ignored; "
                    f"{number - 2} frames read",
                    stacklevel=2,
                )
                return
            raise PoseFormatError(f"{where}: not valid JSON ({err.msg})") from None
        if number == 1:
            yield check_header(obj, where)
            continue
        pose = Pose.from_json(obj, where)
        if last_frame is not None and pose.frame <= last_frame:
            raise PoseFormatError(
                f"{where}: field 'frame': {pose.frame} does not follow frame {last_frame}"
            )
        last_frame = pose.frame
        yield pose
