"""Seeded draws of the people, clothes, rooms, lights and rigs a real user brings.

``draw(0)`` is the studio's own look (``configs/scene.yaml``, ``configs/body.yaml``,
``configs/studio.yaml``); any other number is one reproducible draw:

- the person: height 1.50-1.95 m, every length a ratio of the height drawn around
  the adult means of the anthropometric tables (Drillis and Contini 1966, as in
  Winter's *Biomechanics and Motor Control of Human Movement*), with their spread
  (a coefficient of variation of 4-8 %); girth from slim to heavy (radii only: it is
  not in the body file, as a tape measure gives lengths);
- clothing from a wardrobe of dark and light trousers and shorts, black, white and
  coloured shoes, plain, striped and checked shirts (some of the skin's own colour),
  sleeves from none to long, hair of any colour and length or none;
- skin tone across the human range, very light to very dark;
- the room: wall and floor colour across hue and brightness (a quarter of the draws
  close to the clothing's), texture, pictures, furniture along the walls, a doorway;
- light: one to three lights, hard to soft shadows, dim to bright ambient; each
  camera's exposure and white balance; sensor noise of 1-6 grey levels;
- the rig: 4-8 side cameras placed irregularly (2.5-5 m away, 0.8-2.4 m high,
  tilted, aimed near the person), with or without the top camera, mixed resolutions
  (640x480, 800x600, 1280x720), lens distortion from none to strong barrel
  (k1 down to -0.3).

A draw is a pure function of its number. Nothing of it reaches the engine but what a
real session gives: the images, the rig file and the body file.
"""

from __future__ import annotations

import colorsys
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from app.studio.scene import DEFAULT_PATH as SCENE_PATH
from app.studio.skeleton import HEEL_FRACTION, TOE_HEIGHT
from mocap.errors import InputError
from mocap.model import Body, Camera, Rig

ROOT = Path(__file__).resolve().parents[2]
STUDIO_RIG = ROOT / "configs" / "studio.yaml"
SIZES = ((640, 480), (800, 600), (1280, 720))
VOLUME_RADIUS, VOLUME_TOP = 1.15, 2.15
"""The capture volume every camera must see whole: metres around and above the origin
(the motions keep the root within 0.7 m; a raised arm or a kick reaches further)."""

# Length / height of the studio's 1.70 m default body (configs/body.yaml, which follows
# the tables), and each ratio's coefficient of variation among adults.
RATIO_CV = {
    "head_size": 0.04, "shoulder_width": 0.05, "hip_width": 0.07, "shoulder_height": 0.04,
    "upper_arm": 0.04, "forearm": 0.04, "hand": 0.05, "thigh": 0.04, "lower_leg": 0.04,
    "foot": 0.04, "ankle_height": 0.08,
}

SKIN_RAMP = ("#f8dfd2", "#eec1a4", "#d9a07c", "#bb7f58", "#8d5a3b", "#5c3a26", "#35221a")
"""Skin albedos from very light to very dark (sRGB), interpolated."""
TROUSERS = ("#15161a", "#1b2233", "#232a3c", "#3b5a80", "#2f3f5c", "#b3a27a", "#6b6e73",
            "#4b5230", "#e3e1d8", "#7a2626", "#5a3d2b", "#1f3a7a")
SHOES = ("#141414", "#1c1c1c", "#e8e8e8", "#f2f2ee", "#77797c", "#4a3220", "#23304d",
         "#b22a2a", "#1e9e5a")
SHIRTS = ("#8a8c90", "#1e1f24", "#ecebe6", "#111214", "#1f2b4a", "#c23b22", "#2f6b3a",
          "#d8b73a", "#6a3d7a", "#3d8fb0")
HAIR = ("#151212", "#2a1c14", "#3a281c", "#6b4a2f", "#c9a86a", "#8c3b1f", "#9a9a9a",
        "#dcdcdc", "#2a4fd0", "#d04f9a")


@dataclass(frozen=True)
class Variety:
    """One draw.

    Attributes:
        number: its number (0: the studio's own look).
        scene: the scene as a YAML mapping (the whole file, every section).
        body: the person's lengths (written to the take's body.yaml).
        rig: the cameras.
        summary: what was drawn, in words and numbers (the take's variety.yaml).
    """

    number: int
    scene: dict
    body: Body
    rig: Rig
    summary: dict


def draw(number: int) -> Variety:
    """The draw ``number`` (an integer >= 0)."""
    if isinstance(number, bool) or not isinstance(number, int) or number < 0:
        raise InputError(f"--variety: expected an integer >= 0, got {number!r}")
    scene = yaml.safe_load(SCENE_PATH.read_text())
    if number == 0:
        return Variety(0, scene, Body.default(), Rig.load(STUDIO_RIG), {"look": "studio"})
    rng = np.random.default_rng([number, 2026])
    body, girth = draw_body(rng)
    actor, clothes = draw_clothing(rng, girth)
    rig, rig_words = draw_rig(rng)
    reach = max(np.linalg.norm(c.center[:2]) for c in rig)
    room, room_words = draw_room(rng, actor, reach)
    light, cams, noise, light_words = draw_light(rng, rig)
    scene.update(actor=actor, room={**scene["room"], **room}, light={**scene["light"], **light},
                 noise=noise, cameras=cams)
    summary = {"number": number, "height": body.height, "girth": round(girth, 3),
               **clothes, **room_words, **light_words, **rig_words}
    return Variety(number, _plain(scene), body, rig, _plain(summary))


def _plain(x):
    """``x`` with numpy scalars as Python numbers (YAML writes those)."""
    if isinstance(x, dict):
        return {k: _plain(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_plain(v) for v in x]
    if isinstance(x, np.generic):
        return x.item()
    return x


def record_draw(out: Path, scene: dict, meta: dict | None) -> None:
    """Record a take's draw beside it: scene.yaml (the whole scene it used) and, for a
    variety, variety.yaml (``meta``: its number, motion, length, seed and what it drew).
    With the take's rig.yaml and body.yaml they render it again (``kickcap studio
    --rig --body --scene``)."""
    (Path(out) / "scene.yaml").write_text(yaml.safe_dump(scene, sort_keys=False))
    if meta is not None:
        (Path(out) / "variety.yaml").write_text(yaml.safe_dump(meta, sort_keys=False))


def _hex(rgb) -> str:
    return "#" + "".join(f"{int(round(255 * min(max(c, 0.0), 1.0))):02x}" for c in rgb)


def _rgb(hexcolour: str) -> np.ndarray:
    return np.array([int(hexcolour[i:i + 2], 16) / 255.0 for i in (1, 3, 5)])


def _hsv(rng, s=(0.0, 0.7), v=(0.15, 0.95)) -> str:
    return _hex(colorsys.hsv_to_rgb(rng.uniform(0, 1), rng.uniform(*s), rng.uniform(*v)))


def _near(rng, hexcolour: str, spread: float = 0.06) -> str:
    return _hex(_rgb(hexcolour) + rng.uniform(-spread, spread, 3))


def draw_body(rng: np.random.Generator) -> tuple[Body, float]:
    """A person's lengths (rounded to the millimetre, as measured) and their girth."""
    base = Body.default()
    for _ in range(100):
        height = rng.uniform(1.50, 1.95)
        values = {"height": height}
        for name, cv in RATIO_CV.items():
            z = float(np.clip(rng.standard_normal(), -2.0, 2.0))
            values[name] = getattr(base, name) / base.height * height * (1.0 + cv * z)
        values["forearm"] = max(values["forearm"], values["hand"] + 0.1)
        # Knee joint centre to the toe tip, foot flat (the studio's foot geometry).
        toe_fwd = (1.0 - HEEL_FRACTION) * values["foot"]
        drop = values["lower_leg"] + values["ankle_height"] - TOE_HEIGHT
        values["shank"] = math.hypot(drop, toe_fwd)
        values = {k: round(v, 3) for k, v in values.items()}
        try:
            body = Body.from_dict({f: values[f] for f in base.to_dict()}, source="<variety>")
        except ValueError:
            continue
        if body.head_top_above_shoulders < 0.8 * body.head_size:
            continue  # no neck: redraw
        return body, float(rng.uniform(0.85, 1.35))
    raise RuntimeError("variety: no valid body in 100 draws")  # pragma: no cover


def skin_tone(t: float) -> str:
    """The skin albedo ``t`` of the way from very light (0) to very dark (1)."""
    x = min(max(t, 0.0), 1.0) * (len(SKIN_RAMP) - 1)
    i = min(int(x), len(SKIN_RAMP) - 2)
    f = x - i
    return _hex((1 - f) * _rgb(SKIN_RAMP[i]) + f * _rgb(SKIN_RAMP[i + 1]))


def draw_clothing(rng: np.random.Generator, girth: float) -> tuple[dict, dict]:
    """The scene's ``actor`` section and a summary of it."""
    skin = skin_tone(rng.uniform(0, 1))
    pick = lambda seq: seq[int(rng.integers(len(seq)))]  # noqa: E731
    u = rng.uniform()
    shirt = skin if u < 0.12 else pick(SHIRTS) if u < 0.7 else _hsv(rng)
    actor = {
        "shirt": _near(rng, shirt, 0.03),
        "trousers": _near(rng, pick(TROUSERS), 0.03),
        "skin": skin,
        "hair": _near(rng, pick(HAIR), 0.03),
        "shoes": _near(rng, pick(SHOES), 0.02),
        "girth": round(girth, 3),
        "sleeves": pick(("long", "long", "elbow", "short", "none")),
        "legs": "shorts" if rng.uniform() < 0.25 else "trousers",
        "hair_style": pick(("none", "short", "short", "long")),
        "pattern": pick(("plain", "plain", "plain", "stripes", "checks")),
        "pattern_colour": _hsv(rng),
    }
    words = {k: actor[k] for k in ("skin", "shirt", "trousers", "shoes", "hair", "sleeves",
                                   "legs", "hair_style", "pattern")}
    return actor, words


def draw_room(rng: np.random.Generator, actor: dict, reach: float) -> tuple[dict, dict]:
    """The room's colours, texture and decor; the walls stand beyond the cameras."""
    if rng.uniform() < 0.25:  # a wall in the clothing's own colour
        wall = _near(rng, actor["trousers" if rng.uniform() < 0.6 else "shirt"], 0.05)
    else:
        wall = _hsv(rng)
    floor = _hsv(rng, s=(0.0, 0.5), v=(0.12, 0.85))
    side = 2.0 * (reach + 1.2) + rng.uniform(0.0, 3.0)
    room = {
        "size": [round(side, 2), round(side * rng.uniform(0.9, 1.1), 2)],
        "floor": floor, "floor_lines": _near(rng, floor, 0.08), "wall": wall,
        "skirting": _near(rng, wall, 0.15), "panel": round(rng.uniform(0.6, 2.0), 2),
        "grain": round(rng.uniform(0.02, 0.15), 3), "texture_seed": int(rng.integers(1 << 30)),
        "pictures": int(rng.integers(0, 6)), "furniture": int(rng.integers(0, 5)),
        "doorway": int(rng.uniform() < 0.5), "decor_seed": int(rng.integers(1 << 30)),
    }
    words = {"wall": wall, "floor": floor, "pictures": room["pictures"],
             "furniture": room["furniture"], "doorway": room["doorway"]}
    return room, words


def _direction(rng, elevation=(35.0, 80.0)) -> list[float]:
    az, el = rng.uniform(0, 2 * math.pi), math.radians(rng.uniform(*elevation))
    return [round(-math.cos(el) * math.cos(az), 4), round(-math.cos(el) * math.sin(az), 4),
            round(-math.sin(el), 4)]


def draw_light(rng: np.random.Generator, rig: Rig):
    """The ``light``, ``cameras`` and ``noise`` sections, and a summary."""
    n = int(rng.integers(1, 4))
    ambient = rng.uniform(0.2, 0.75)
    diffuse = rng.uniform(0.25, 0.7)
    light = {
        "direction": _direction(rng), "ambient": round(ambient, 3), "diffuse": round(diffuse, 3),
        "softness": round(float(np.exp(rng.uniform(np.log(0.5), np.log(5.0)))), 3),
        "extra": [{"direction": _direction(rng, (25.0, 75.0)),
                   "diffuse": round(rng.uniform(0.1, 0.4), 3)} for _ in range(n - 1)],
    }
    cams = {c.name: {"exposure": round(rng.uniform(0.8, 1.2), 3),
                     "white_balance": [round(x, 3) for x in rng.uniform(0.9, 1.1, 3)]}
            for c in rig}
    noise = {"sigma": round(rng.uniform(1.0, 6.0), 2), "gain": round(rng.uniform(0.0, 0.03), 3)}
    words = {"lights": n, "ambient": light["ambient"], "softness": light["softness"],
             "noise_sigma": noise["sigma"]}
    return light, cams, noise, words


def _fits(cam: Camera, points: np.ndarray, margin: float = 0.04) -> bool:
    """Every point in front of the pinhole camera and inside its image, less a margin
    (barrel distortion only pulls points further in)."""
    x = points @ cam.R.T + cam.t
    if np.any(x[:, 2] <= 0.1):
        return False
    px = (x[:, :2] / x[:, 2:]) @ cam.K[:2, :2].T + cam.K[:2, 2]
    w, h = cam.size
    return bool(np.all((px[:, 0] > margin * w) & (px[:, 0] < (1 - margin) * w) &
                       (px[:, 1] > margin * h) & (px[:, 1] < (1 - margin) * h)))


def _volume() -> np.ndarray:
    """(N, 3) points on the capture volume's surface (a cylinder), world, metres."""
    a = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    ring = np.stack([VOLUME_RADIUS * np.cos(a), VOLUME_RADIUS * np.sin(a)], axis=1)
    return np.concatenate([np.column_stack([ring, np.full(len(a), z)])
                           for z in (0.0, 1.0, VOLUME_TOP)])


def _camera(rng, name: str, role: str, eye, target, up, size, k1: float) -> Camera:
    """A camera at ``eye`` aimed at ``target`` with the narrowest field of view (in
    steps of 2 degrees) that holds the whole capture volume."""
    volume = _volume()
    w, h = size
    cx, cy = (w - 1) / 2 + rng.uniform(-0.02, 0.02) * w, (h - 1) / 2 + rng.uniform(-0.02, 0.02) * h
    dist = [k1, 0.3 * abs(k1), 0.0, 0.0, 0.0]
    for fov in range(40, 121, 2):
        f = 0.5 * w / math.tan(math.radians(fov) / 2)
        K = np.array([[f, 0, cx], [0, f * rng.uniform(0.995, 1.005), cy], [0, 0, 1]])
        cam = Camera.look_at(name, role, eye, target, up=up, size=size, K=K, dist=dist)
        if _fits(cam, volume):
            return cam
    return cam


def draw_rig(rng: np.random.Generator) -> tuple[Rig, dict]:
    """4-8 side cameras placed irregularly, with or without a top camera."""
    n = int(rng.integers(4, 9))
    span = math.radians(rng.uniform(150.0, 360.0))
    for _ in range(200):  # azimuths at least 18 degrees apart
        az = np.sort(rng.uniform(-span / 2, span / 2, n)) + math.pi / 2  # around +Y
        gaps = np.diff(np.concatenate([az, az[:1] + 2 * math.pi]))
        if np.all(gaps > math.radians(18.0)):
            break
    mixed = rng.uniform() < 0.6
    one = SIZES[int(rng.integers(len(SIZES)))]
    size = lambda: SIZES[int(rng.integers(len(SIZES)))] if mixed else one  # noqa: E731
    k1_rig = -rng.uniform(0.0, 0.3) if rng.uniform() < 0.8 else 0.0
    cams = []
    for i, a in enumerate(az):
        d, z = rng.uniform(2.5, 5.0), rng.uniform(0.8, 2.4)
        eye = [d * math.cos(a), d * math.sin(a), z]
        target = [rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), rng.uniform(0.7, 1.2)]
        roll = math.radians(rng.uniform(-3.0, 3.0))
        up = [math.sin(roll) * -math.sin(a), math.sin(roll) * math.cos(a), math.cos(roll)]
        k1 = round(k1_rig * rng.uniform(0.8, 1.2), 4)
        cams.append(_camera(rng, f"h{i}", "side", eye, target, up, size(), k1))
    top = rng.uniform() < 0.75
    if top:
        eye = [rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), rng.uniform(3.6, 4.6)]
        cams.append(_camera(rng, "top", "top", eye, [0.0, 0.0, 0.0], [0.0, 1.0, 0.0], size(),
                            round(k1_rig * rng.uniform(0.8, 1.2), 4)))
    rig = Rig(cameras=tuple(cams), fps=15)
    words = {"side_cameras": n, "top_camera": top,
             "sizes": sorted({f"{c.size[0]}x{c.size[1]}" for c in cams}),
             "k1": round(k1_rig, 3)}
    return rig, words
