"""The studio's scene settings, read from ``configs/scene.yaml`` (the one place for them).

:class:`Scene` is a frozen tree of dataclasses; :meth:`Scene.load` checks every field
and names the file and field in its errors. ``Scene.resolve(x)`` accepts ``None`` (the
default file), a path, a :class:`Scene`, or a dict of overrides merged onto the default
(``{"noise": {"sigma": 0.0}}``), which is how tests vary one setting.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping
from dataclasses import MISSING, dataclass, field, fields
from pathlib import Path

from mocap.errors import InputError
from mocap.model import read_yaml

DEFAULT_PATH = Path(__file__).resolve().parents[2] / "configs" / "scene.yaml"

RGB = tuple[float, float, float]
"""A colour as (r, g, b) floats in [0, 1], sRGB values used directly as albedo."""


class SceneError(InputError):
    """A scene file or override that does not describe a valid studio."""


@dataclass(frozen=True)
class Room:
    size: tuple[float, float]
    wall_height: float
    floor: RGB
    floor_lines: RGB
    floor_tile: float
    wall: RGB
    skirting: RGB
    panel: float
    grain: float
    texture_seed: int
    sky: RGB
    pictures: int = 0       # framed pictures on the walls
    furniture: int = 0      # boxes (cupboards, tables, crates) along the walls
    doorway: int = 0        # 1: a doorway in one wall, dark beyond
    decor_seed: int = 0     # where the pictures, furniture and doorway go


@dataclass(frozen=True)
class Lamp:
    """A further directional light: its travel direction and its diffuse strength."""

    direction: tuple[float, float, float]
    diffuse: float


@dataclass(frozen=True)
class Light:
    direction: tuple[float, float, float]
    ambient: float
    diffuse: float
    shadow_map: int
    shadow_extent: float
    softness: float = 1.0              # shadow penumbra, in shadow-map texels (x 1.5)
    extra: tuple[Lamp, ...] = ()       # up to two more lights, each casting a shadow


@dataclass(frozen=True)
class Clothing:
    shirt: RGB
    trousers: RGB
    skin: RGB
    hair: RGB
    shoes: RGB
    girth: float = 1.0              # limb and trunk radii, times the 1.70 m actor's
    sleeves: str = "elbow"          # long (to the wrist) | elbow | short | none
    legs: str = "trousers"          # trousers | shorts (bare shins and knees)
    hair_style: str = "short"       # none | short | long
    pattern: str = "plain"          # plain | stripes | checks, on the shirt
    pattern_colour: RGB = (1.0, 1.0, 1.0)


@dataclass(frozen=True)
class Noise:
    sigma: float
    gain: float


@dataclass(frozen=True)
class MotionTiming:
    initial_hold: float
    blend: float
    turn_rate: float
    move_rate: float
    loop_seconds: float
    max_radius: float


@dataclass(frozen=True)
class RenderSettings:
    margin: int


@dataclass(frozen=True)
class Response:
    """One camera's fixed response: exposure (a brightness factor) and white balance
    (per-channel factors, red first)."""

    exposure: float
    white_balance: tuple[float, float, float]


CHOICES = {
    "actor.sleeves": ("long", "elbow", "short", "none"),
    "actor.legs": ("trousers", "shorts"),
    "actor.hair_style": ("none", "short", "long"),
    "actor.pattern": ("plain", "stripes", "checks"),
}
MAX_LAMPS = 2


@dataclass(frozen=True)
class Scene:
    room: Room
    light: Light
    actor: Clothing
    noise: Noise
    motion: MotionTiming
    render: RenderSettings
    cameras: Mapping[str, Response] = field(default_factory=dict)

    @classmethod
    def from_dict(cls, data: Mapping, source: str | None = None) -> Scene:
        src = source or "<scene>"
        if not isinstance(data, Mapping):
            raise SceneError(f"{src}: expected a mapping with sections {_names(cls)}")
        _check_keys(data, cls, src, "")
        parts = {}
        for f in fields(cls):
            if f.name not in data:
                continue
            section = data[f.name]
            if not isinstance(section, Mapping):
                raise SceneError(f"{src}: field '{f.name}': expected a mapping")
            if f.name == "cameras":
                parts[f.name] = {
                    str(name): _section(resp, Response, src, f"cameras.{name}")
                    for name, resp in section.items()
                }
                continue
            parts[f.name] = _section(section, _SECTIONS[f.name], src, f.name)
        scene = cls(**parts)
        scene.validate(src)
        return scene

    @classmethod
    def load(cls, path: str | Path = DEFAULT_PATH) -> Scene:
        data = read_yaml(path, SceneError, "scene file")
        return cls.from_dict(data, source=str(path))

    @classmethod
    def default(cls) -> Scene:
        return cls.load(DEFAULT_PATH)

    @classmethod
    def resolve(cls, scene: Scene | str | Path | Mapping | None) -> Scene:
        """``None`` -> default; path -> loaded; dict -> overrides on the default file."""
        if scene is None:
            return cls.default()
        if isinstance(scene, Scene):
            return scene
        if isinstance(scene, str | Path):
            return cls.load(scene)
        if isinstance(scene, Mapping):
            import yaml

            base = yaml.safe_load(DEFAULT_PATH.read_text())
            return cls.from_dict(_merge(base, scene), source="<scene overrides>")
        raise SceneError(f"scene: expected None, a path, a Scene or a dict, got {type(scene)}")

    def validate(self, src: str) -> None:
        def positive(section: str, name: str) -> None:
            v = getattr(getattr(self, section), name)
            vals = v if isinstance(v, tuple) else (v,)
            if not all(x > 0 for x in vals):
                raise SceneError(f"{src}: field '{section}.{name}': must be > 0, got {v}")

        for name in ("size", "wall_height", "floor_tile", "panel"):
            positive("room", name)
        for name in ("shadow_map", "shadow_extent"):
            positive("light", name)
        for name in ("blend", "turn_rate", "move_rate", "loop_seconds", "max_radius"):
            positive("motion", name)
        d = self.light.direction
        if not d[2] < 0:
            raise SceneError(
                f"{src}: field 'light.direction': the light must travel downwards "
                f"(z < 0), got {list(d)}"
            )
        if self.noise.sigma < 0 or not 0 <= self.noise.gain < 0.5:
            raise SceneError(f"{src}: field 'noise': need sigma >= 0 and 0 <= gain < 0.5")
        if self.motion.initial_hold < 0 or self.render.margin < 0:
            raise SceneError(f"{src}: fields 'motion.initial_hold', 'render.margin': >= 0")
        for name, allowed in CHOICES.items():
            section, key = name.split(".")
            v = getattr(getattr(self, section), key)
            if v not in allowed:
                raise SceneError(f"{src}: field '{name}': expected one of {list(allowed)}, "
                                 f"got {v!r}")
        if not 0.5 <= self.actor.girth <= 2.0 or self.light.softness <= 0:
            raise SceneError(f"{src}: fields 'actor.girth' (0.5-2), 'light.softness' (> 0)")
        if len(self.light.extra) > MAX_LAMPS:
            raise SceneError(f"{src}: field 'light.extra': at most {MAX_LAMPS} more lights")
        for i, lamp in enumerate(self.light.extra):
            if not lamp.direction[2] < 0 or lamp.diffuse < 0:
                raise SceneError(f"{src}: field 'light.extra[{i}]': the light must travel "
                                 f"downwards (z < 0) with diffuse >= 0")
        for name in ("pictures", "furniture", "doorway"):
            if getattr(self.room, name) < 0:
                raise SceneError(f"{src}: field 'room.{name}': must be >= 0")
        for name, r in self.cameras.items():
            if not (r.exposure > 0 and all(w > 0 for w in r.white_balance)):
                raise SceneError(f"{src}: field 'cameras.{name}': exposure and white_balance "
                                 f"must be > 0")


_SECTIONS = {
    "room": Room,
    "light": Light,
    "actor": Clothing,
    "noise": Noise,
    "motion": MotionTiming,
    "render": RenderSettings,
}


def _names(kind) -> list[str]:
    return [f.name for f in fields(kind)]


def _required(f) -> bool:
    return f.default is MISSING and f.default_factory is MISSING


def _section(section, kind, src: str, name: str):
    """A mapping checked and read into dataclass ``kind``; fields with a default may
    be left out."""
    if not isinstance(section, Mapping):
        raise SceneError(f"{src}: field '{name}': expected a mapping")
    _check_keys(section, kind, src, name + ".")
    return kind(**{g.name: _value(section[g.name], g.type, src, f"{name}.{g.name}")
                   for g in fields(kind) if g.name in section})


def _check_keys(data: Mapping, kind, src: str, prefix: str) -> None:
    names = _names(kind)
    for f in fields(kind):
        if _required(f) and f.name not in data:
            raise SceneError(f"{src}: field '{prefix}{f.name}': missing")
    unknown = sorted(set(data) - set(names))
    if unknown:
        raise SceneError(f"{src}: field '{prefix}{unknown[0]}': unknown; expected {names}")


def parse_colour(value, where: str) -> RGB:
    """``"#RRGGBB"`` -> (r, g, b) floats in [0, 1]."""
    if isinstance(value, str) and len(value) == 7 and value[0] == "#":
        try:
            return tuple(int(value[i : i + 2], 16) / 255.0 for i in (1, 3, 5))
        except ValueError:
            pass
    raise SceneError(f'{where}: expected a colour "#RRGGBB", got {value!r}')


def _number(value, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise SceneError(f"{where}: expected a number, got {value!r}")
    return float(value)


def _value(value, typ, src: str, name: str):
    where = f"{src}: field '{name}'"
    if typ == "RGB":
        return parse_colour(value, where)
    if typ == "float":
        return _number(value, where)
    if typ == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise SceneError(f"{where}: expected an integer, got {value!r}")
        return value
    if typ == "str":
        if not isinstance(value, str):
            raise SceneError(f"{where}: expected a word, got {value!r}")
        return value
    if typ == "tuple[Lamp, ...]":
        if not isinstance(value, list | tuple):
            raise SceneError(f"{where}: expected a list of lights {_names(Lamp)}")
        return tuple(_section(v, Lamp, src, f"{name}[{i}]") for i, v in enumerate(value))
    n = 2 if typ == "tuple[float, float]" else 3
    if not isinstance(value, list | tuple) or len(value) != n:
        raise SceneError(f"{where}: expected a list of {n} numbers, got {value!r}")
    return tuple(_number(v, where) for v in value)


def _merge(base: dict, over: Mapping) -> dict:
    out = copy.deepcopy(base)
    for k, v in over.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), dict):
            out[k] = _merge(out[k], v)
        else:
            out[k] = v
    return out
