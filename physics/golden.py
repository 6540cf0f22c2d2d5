"""Golden expectations: what the replay of a recording must give
(``assets/recordings/NAME.expect.yaml``; the format is in docs/formats.md).

:func:`load_expectation` reads and checks one: an unknown key, a bound that is not
``[low, high]`` numbers or a recording that does not exist is an
:class:`~mocap.errors.InputError` naming the file and the field.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from mocap.errors import InputError
from mocap.model.yamlfile import read_yaml

TOP = {"recording", "ball", "expect"}
BOUNDS = ("ball_moved_less_than", "ball_moved_more_than", "glitches_at_most")
KEYS = {"kicks", "kick", "goal", "out", *BOUNDS}
KICK_KEYS = {"frame", "bone", "foot_speed", "exit_speed"}


@dataclass(frozen=True)
class Expectation:
    """One golden test: the recording to replay, where the ball rests (None: the
    physics configuration's place) and what must come out (``expect``)."""

    path: Path
    recording: Path
    ball: tuple[float, float] | None
    expect: dict


def _number(v) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def _bounds(v) -> bool:
    return (isinstance(v, list) and len(v) == 2 and all(_number(x) for x in v)
            and v[0] <= v[1])


def load_expectation(path: str | Path) -> Expectation:
    path = Path(path)
    spec = read_yaml(path, InputError, "golden expectation")

    def bad(field: str, expected: str):
        return InputError(f"{path}: field '{field}': expected {expected}")

    if not isinstance(spec, dict):
        raise InputError(f"{path}: expected a mapping with keys {sorted(TOP)}")
    unknown = sorted(str(k) for k in spec if k not in TOP)
    if unknown:
        raise InputError(f"{path}: unknown keys {unknown}; expected {sorted(TOP)}")
    rec = spec.get("recording")
    if not isinstance(rec, str) or not rec:
        raise bad("recording", "the file name of a pose recording beside it")
    recording = path.parent / rec
    if not recording.is_file():
        raise bad("recording", f"an existing file; {recording} is not")
    ball = spec.get("ball")
    if ball is not None:
        if not (isinstance(ball, list) and len(ball) == 2 and all(_number(x) for x in ball)):
            raise bad("ball", "[x, y] in metres")
        ball = (float(ball[0]), float(ball[1]))
    exp = spec.get("expect")
    if not isinstance(exp, dict) or not exp:
        raise bad("expect", f"a mapping of some of {sorted(KEYS)}")
    unknown = sorted(str(k) for k in exp if k not in KEYS)
    if unknown:
        raise bad("expect", f"keys among {sorted(KEYS)}; unknown {unknown}")
    if "kicks" in exp and not (isinstance(exp["kicks"], int) and not isinstance(
            exp["kicks"], bool) and exp["kicks"] >= 0):
        raise bad("expect.kicks", "a count >= 0")
    for key in ("goal",):
        if key in exp and not isinstance(exp[key], bool):
            raise bad(f"expect.{key}", "true or false")
    if "out" in exp and not isinstance(exp["out"], bool | str):
        raise bad("expect.out", "false or the name of the line the ball crosses")
    for key in BOUNDS:
        if key in exp and not _number(exp[key]):
            raise bad(f"expect.{key}", "a number")
    if "kick" in exp:
        kick = exp["kick"]
        if not isinstance(kick, dict):
            raise bad("expect.kick", f"a mapping of some of {sorted(KICK_KEYS)}")
        unknown = sorted(str(k) for k in kick if k not in KICK_KEYS)
        if unknown:
            raise bad("expect.kick", f"keys among {sorted(KICK_KEYS)}; unknown {unknown}")
        for key in ("frame", "foot_speed", "exit_speed"):
            if key in kick and not _bounds(kick[key]):
                raise bad(f"expect.kick.{key}", "[low, high] numbers, low <= high")
        if "bone" in kick and not isinstance(kick["bone"], str):
            raise bad("expect.kick.bone", "a bone name")
    return Expectation(path, recording, ball, exp)
