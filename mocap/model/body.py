"""The person's dimensions (``configs/body.yaml``).

The same file is read by the virtual studio's actor and by the engine: the engine's
limb search assumes these bone lengths, the actor is built with them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from pathlib import Path

from mocap.errors import InputError
from mocap.model.yamlfile import read_yaml

DEFAULT_PATH = Path(__file__).resolve().parents[2] / "configs" / "body.yaml"


class BodyError(InputError):
    """A body file that does not describe a plausible person."""


@dataclass(frozen=True)
class Body:
    """A person's dimensions, metres. Field comments are in ``configs/body.yaml``.

    ``shank`` (knee to toe tip) and ``forearm`` (elbow to hand tip) are the two
    far segments of the paper's limb circle (l2); ``upper_arm`` and ``thigh`` are l1.
    """

    height: float
    head_size: float
    shoulder_width: float
    hip_width: float
    shoulder_height: float
    upper_arm: float
    forearm: float
    hand: float
    thigh: float
    shank: float
    lower_leg: float
    foot: float
    ankle_height: float

    def __post_init__(self) -> None:
        self.validate()

    def validate(self, source: str | None = None) -> None:
        src = source or "<body>"
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise BodyError(f"{src}: field '{f.name}': expected a number in metres, got {v!r}")
            if not 0.0 < v < 3.0:
                raise BodyError(
                    f"{src}: field '{f.name}': expected a length in metres between 0 and 3, got {v}"
                )
        if self.hand >= self.forearm:
            raise BodyError(f"{src}: field 'hand': must be shorter than 'forearm' (elbow to tip)")
        if self.lower_leg >= self.shank + self.foot:
            raise BodyError(f"{src}: field 'lower_leg': too long for 'shank' and 'foot'")
        if self.head_top_above_shoulders < 0.5 * self.head_size:
            raise BodyError(
                f"{src}: field 'height': {self.height} m leaves only "
                f"{self.head_top_above_shoulders:.3f} m above the shoulders for a head of "
                f"{self.head_size} m (height = ankle_height + lower_leg + thigh + "
                f"2 * shoulder_height + neck and head)"
            )

    # --- derived ------------------------------------------------------------------

    @property
    def hip_height(self) -> float:
        """Hip joint centres above the floor, standing straight."""
        return self.ankle_height + self.lower_leg + self.thigh

    @property
    def torso_height(self) -> float:
        """The torso point (midpoint of mid-hip and mid-shoulder) above the floor."""
        return self.hip_height + self.shoulder_height

    @property
    def shoulder_z(self) -> float:
        """Shoulder joint centres above the floor, standing straight."""
        return self.hip_height + 2.0 * self.shoulder_height

    @property
    def head_top_above_shoulders(self) -> float:
        return self.height - self.shoulder_z

    # --- files --------------------------------------------------------------------

    @classmethod
    def from_dict(cls, data: Mapping, source: str | None = None) -> Body:
        src = source or "<body>"
        if not isinstance(data, Mapping):
            raise BodyError(f"{src}: expected a mapping of body dimensions")
        names = [f.name for f in fields(cls)]
        missing = [n for n in names if n not in data]
        if missing:
            raise BodyError(f"{src}: field '{missing[0]}': missing (all of {names} are needed)")
        unknown = sorted(set(data) - set(names))
        if unknown:
            raise BodyError(f"{src}: field '{unknown[0]}': unknown; the fields are {names}")
        values = {n: data[n] for n in names}
        for n, v in values.items():
            if isinstance(v, bool) or not isinstance(v, int | float):
                raise BodyError(f"{src}: field '{n}': expected a number in metres, got {v!r}")
        obj = cls.__new__(cls)
        for n, v in values.items():
            object.__setattr__(obj, n, float(v))
        obj.validate(src)
        return obj

    @classmethod
    def load(cls, path: str | Path = DEFAULT_PATH) -> Body:
        data = read_yaml(path, BodyError, "body file")
        return cls.from_dict(data, source=str(path))

    @classmethod
    def default(cls) -> Body:
        return cls.load(DEFAULT_PATH)

    def scaled(self, height: float, source: str | None = None) -> Body:
        """This body's proportions at another standing height: every length times
        ``height / self.height``, rounded to the millimetre (anthropometric tables give
        each segment as a share of the stature; a person's own shares differ from the
        table's by a few percent, :mod:`mocap.engine.measure`)."""
        h = float(height)
        if not math.isfinite(h) or not 0.0 < h < 3.0:
            raise BodyError(f"{source or '<body>'}: field 'height': expected a standing "
                            f"height in metres between 0 and 3, got {height!r}")
        s = h / self.height
        return Body.from_dict({k: round(v * s, 3) for k, v in self.to_dict().items()},
                              source=source)

    def to_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def save(self, path: str | Path) -> None:
        import yaml

        Path(path).write_text(yaml.safe_dump(self.to_dict(), sort_keys=False))
