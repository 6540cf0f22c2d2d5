"""The physics configuration (``configs/physics.yaml``), fixed and checked at load.

Every tunable of the world lives in that one YAML file; the comments there say what
each value was tuned against. This module mirrors it as frozen dataclasses, one per
section, and refuses a file that would break the simulation's contract when it is
loaded, not mid-run (STYLE item 4): the 15 fps frame must be an integer number of
physics steps, and no bone may outrun the contact detection.
"""

from __future__ import annotations

import math
import types
import typing
from collections.abc import Mapping
from dataclasses import dataclass, fields, is_dataclass
from pathlib import Path

from mocap.errors import InputError
from mocap.model import read_yaml

DEFAULT_PATH = Path(__file__).resolve().parent.parent / "configs" / "physics.yaml"

BONE_KINDS = ("head", "torso", "upper_arm", "forearm", "thigh", "shank", "foot")
"""The capsule kinds of the avatar; ``avatar.radius`` gives one radius per kind."""


class PhysicsConfigError(InputError):
    """A physics configuration that cannot run; the message names the file and field."""


@dataclass(frozen=True)
class TimeConfig:
    """Fixed time steps. ``physics_hz / frame_fps`` must be an integer."""

    physics_hz: float
    frame_fps: float

    def __post_init__(self) -> None:
        for name in ("physics_hz", "frame_fps"):
            if getattr(self, name) <= 0:
                raise PhysicsConfigError(f"field 'time.{name}': must be positive")
        n = self.physics_hz / self.frame_fps
        if abs(n - round(n)) > 1e-9 or round(n) < 1:
            raise PhysicsConfigError(
                f"field 'time': physics_hz {self.physics_hz:g} / frame_fps "
                f"{self.frame_fps:g} = {n:.4g}: the frame must be an integer number of "
                "physics steps"
            )

    @property
    def dt(self) -> float:
        """One physics step, seconds."""
        return 1.0 / self.physics_hz

    @property
    def substeps(self) -> int:
        """Physics steps per pose frame (16 at 240 Hz and 15 fps)."""
        return round(self.physics_hz / self.frame_fps)

    @property
    def frame_dt(self) -> float:
        """One pose frame, seconds."""
        return self.substeps * self.dt


@dataclass(frozen=True)
class SolverConfig:
    """``solver`` in ``configs/physics.yaml``.

    ``dormant_bones``: a bone that cannot reach the ball in a frame sleeps through it
    and is placed on its pose at the frame's end (:mod:`physics.avatar`), and a step
    with no bone driven and the ball at rest on the ground - slower than
    ``skip_rest_speed`` m/s - is not run (:mod:`physics.world`); false drives every
    bone and runs every step (the reference the dormant world is tested against).
    """

    iterations: int
    contact_breaking_threshold: float
    split_impulse: bool
    contact_travel: float
    dormant_bones: bool
    skip_rest_speed: float

    def __post_init__(self) -> None:
        if not 0.0 < self.contact_travel <= 0.05:
            raise PhysicsConfigError(
                "field 'solver.contact_travel': expected metres in (0, 0.05]")
        if not 0.0 <= self.skip_rest_speed <= 0.05:
            raise PhysicsConfigError(
                "field 'solver.skip_rest_speed': expected m/s in [0, 0.05]")


@dataclass(frozen=True)
class BallConfig:
    radius: float
    mass: float
    shell_inertia: bool
    restitution: float
    friction: float
    rolling_friction: float
    spinning_friction: float
    drag_coefficient: float
    lift_slope: float
    max_lift: float
    air_density: float
    spin_damping: float
    rest: tuple[float, float]
    ccd: bool

    def __post_init__(self) -> None:
        _positive(self, "ball", ("radius", "mass", "air_density"))
        _in_unit(self, "ball", ("restitution", "spin_damping"))

    @property
    def inertia(self) -> float:
        """Moment of inertia about any axis, kg m^2 (thin shell or solid sphere)."""
        k = 2.0 / 3.0 if self.shell_inertia else 2.0 / 5.0
        return k * self.mass * self.radius**2

    @property
    def area(self) -> float:
        """Cross-section, m^2."""
        return math.pi * self.radius**2


@dataclass(frozen=True)
class PitchConfig:
    restitution: float
    friction: float
    touchline_x: float
    halfway_y: float

    def __post_init__(self) -> None:
        _in_unit(self, "pitch", ("restitution",))
        _positive(self, "pitch", ("touchline_x",))


@dataclass(frozen=True)
class GoalConfig:
    line_y: float
    width: float
    height: float
    post_radius: float
    post_restitution: float
    net_depth: float
    net_restitution: float
    net_friction: float
    net_thickness: float

    def __post_init__(self) -> None:
        _positive(self, "goal", ("width", "height", "post_radius", "net_depth", "net_thickness"))
        _in_unit(self, "goal", ("post_restitution", "net_restitution"))


@dataclass(frozen=True)
class AvatarConfig:
    bone_mass: float
    restitution: float
    friction: float
    max_bone_speed: float
    max_correction_speed: float
    clearance: float
    ankle_from_heel: float
    radius: dict[str, float]

    def __post_init__(self) -> None:
        _positive(self, "avatar", ("bone_mass", "max_bone_speed", "max_correction_speed"))
        _in_unit(self, "avatar", ("restitution", "ankle_from_heel"))
        missing = [k for k in BONE_KINDS if k not in self.radius]
        unknown = sorted(set(self.radius) - set(BONE_KINDS))
        if missing or unknown:
            raise PhysicsConfigError(
                f"field 'avatar.radius': expected exactly the bone kinds {list(BONE_KINDS)}"
                + (f"; missing {missing}" if missing else "")
                + (f"; unknown {unknown}" if unknown else "")
            )
        for k, r in self.radius.items():
            if not 0.0 < r < 0.5:
                raise PhysicsConfigError(
                    f"field 'avatar.radius.{k}': expected metres in (0, 0.5), got {r}"
                )


@dataclass(frozen=True)
class EventsConfig:
    kick_min_dv: float
    kick_min_foot_speed: float
    kick_max_contact_s: float
    rest_speed: float
    rest_time_s: float
    airborne_height: float


@dataclass(frozen=True)
class ResetConfig:
    after_goal_s: float
    after_out_s: float
    after_rest_s: float
    reach: float


@dataclass(frozen=True)
class PhysicsConfig:
    """The whole world's configuration; field meanings are in ``configs/physics.yaml``."""

    time: TimeConfig
    gravity: tuple[float, float, float]
    solver: SolverConfig
    ball: BallConfig
    pitch: PitchConfig
    goal: GoalConfig
    avatar: AvatarConfig
    events: EventsConfig
    reset: ResetConfig

    def __post_init__(self) -> None:
        # Discrete contact detection cannot miss a bone that moves less in one step than
        # the thinnest bone's radius plus the ball's (the bones carry no CCD, which
        # would clamp their driven motion and scatter the kick's transfer).
        step = self.avatar.max_bone_speed * self.time.dt
        reach = min(self.avatar.radius.values()) + self.ball.radius
        if step >= reach:
            raise PhysicsConfigError(
                f"field 'avatar.max_bone_speed': {self.avatar.max_bone_speed:g} m/s moves a "
                f"bone {step:.3f} m a step, not less than the thinnest bone plus the ball "
                f"({reach:.3f} m): a bone could pass through the ball"
            )

    @classmethod
    def from_dict(cls, data: Mapping, source: str | None = None) -> PhysicsConfig:
        src = source or "<physics config>"
        try:
            return _build(cls, data, "")
        except PhysicsConfigError as err:
            raise PhysicsConfigError(f"{src}: {err}") from None

    @classmethod
    def load(cls, path: str | Path = DEFAULT_PATH) -> PhysicsConfig:
        data = read_yaml(path, PhysicsConfigError, "physics config")
        return cls.from_dict(data, source=str(path))

    @classmethod
    def default(cls) -> PhysicsConfig:
        return cls.load(DEFAULT_PATH)


# --- loading helpers ----------------------------------------------------------------


def _positive(obj, section: str, names) -> None:
    for n in names:
        if not getattr(obj, n) > 0:
            raise PhysicsConfigError(f"field '{section}.{n}': must be positive")


def _in_unit(obj, section: str, names) -> None:
    for n in names:
        if not 0.0 <= getattr(obj, n) <= 1.0:
            raise PhysicsConfigError(f"field '{section}.{n}': expected a value in [0, 1]")


def _number(value, key: str, kind: type) -> float | int:
    ok = isinstance(value, int | float) and not isinstance(value, bool)
    if kind is int:
        ok = ok and float(value).is_integer()
    if not ok or not math.isfinite(value):
        raise PhysicsConfigError(f"field '{key}': expected a number, got {value!r}")
    return kind(value)


def _convert(tp, value, key: str):
    origin = typing.get_origin(tp)
    if is_dataclass(tp):
        return _build(tp, value, key + ".")
    if tp is bool:
        if not isinstance(value, bool):
            raise PhysicsConfigError(f"field '{key}': expected true or false, got {value!r}")
        return value
    if tp in (int, float):
        return _number(value, key, tp)
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, list | tuple) or len(value) != len(args):
            raise PhysicsConfigError(f"field '{key}': expected a list of {len(args)} numbers")
        return tuple(_number(v, f"{key}[{i}]", float) for i, v in enumerate(value))
    if origin is dict:
        if not isinstance(value, Mapping):
            raise PhysicsConfigError(f"field '{key}': expected a mapping")
        return types.MappingProxyType(
            {str(k): _number(v, f"{key}.{k}", float) for k, v in value.items()}
        )
    raise TypeError(f"unsupported config type {tp!r}")  # a bug in this module, not the file


def _build(cls, data, prefix: str):
    where = prefix.rstrip(".") or "the top level"
    if not isinstance(data, Mapping):
        raise PhysicsConfigError(f"field '{where}': expected a mapping")
    hints = typing.get_type_hints(cls)
    names = [f.name for f in fields(cls)]
    missing = [n for n in names if n not in data]
    if missing:
        raise PhysicsConfigError(f"field '{prefix}{missing[0]}': missing")
    unknown = sorted(set(data) - set(names))
    if unknown:
        raise PhysicsConfigError(
            f"field '{prefix}{unknown[0]}': unknown; the fields of {where} are {names}"
        )
    values = {n: _convert(hints[n], data[n], prefix + n) for n in names}
    return cls(**values)
