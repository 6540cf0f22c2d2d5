"""The studio room: a textured floor and four walls, with procedural textures.

Geometry is in the world frame (metres, Z up, floor z = 0, centred on the origin).
Textures are generated from ``room.texture_seed`` (numpy + OpenCV, no image files):
the floor is a mottled grey mat with faint tape lines every ``floor_tile`` metres,
the walls are panels with faint seams and a darker skirting band.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from app.studio.scene import Room

FLOOR_TEXELS = 1024
WALL_TEXELS = (1024, 512)  # along the wall, up the wall
SKIRTING_HEIGHT = 0.15
LINE_WIDTH = 0.025


@dataclass(frozen=True, eq=False)
class Surface:
    """One textured quad list.

    Attributes:
        vertices: (N, 8) float32: position (3, metres, world), normal (3), uv (2).
        texture: (H, W, 3) uint8 RGB.
    """

    vertices: np.ndarray
    texture: np.ndarray


def _mottle(rng: np.random.Generator, shape: tuple[int, int], amplitude: float) -> np.ndarray:
    """(H, W) float32 multiplicative texture around 1: smooth blotches plus fine grain."""
    h, w = shape
    out = np.ones(shape, np.float32)
    for cells, weight in ((6, 0.5), (24, 0.3), (96, 0.15)):
        small = rng.standard_normal((cells, cells)).astype(np.float32)
        out += amplitude * weight * cv2.resize(small, (w, h), interpolation=cv2.INTER_CUBIC)
    out += amplitude * 0.35 * rng.standard_normal(shape).astype(np.float32)
    return out


def _paint(base, mottle: np.ndarray) -> np.ndarray:
    return np.clip(np.asarray(base, np.float32) * mottle[..., None] * 255.0, 0, 255).astype(
        np.uint8
    )


def floor_surface(room: Room, rng: np.random.Generator) -> Surface:
    sx, sy = room.size
    n = FLOOR_TEXELS
    half = max(sx, sy) / 2
    img = _paint(room.floor, _mottle(rng, (n, n), room.grain))
    # Tape lines every floor_tile metres, through the origin (texel centres in metres).
    coords = (np.arange(n) + 0.5) / n * 2 * half - half
    on = np.abs(coords - room.floor_tile * np.round(coords / room.floor_tile)) < LINE_WIDTH / 2
    lines = on[None, :] | on[:, None]
    img[lines] = _paint(room.floor_lines, _mottle(rng, (n, n), room.grain))[lines]
    hx = hy = half
    quad = [(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)]
    verts = [(x, y, 0.0, 0, 0, 1, (x + hx) / (2 * hx), (y + hy) / (2 * hy)) for x, y in quad]
    return Surface(_quad(verts), img)


def wall_surface(room: Room, rng: np.random.Generator) -> Surface:
    sx, sy = room.size
    h = room.wall_height
    w_tex, h_tex = WALL_TEXELS
    img = _paint(room.wall, _mottle(rng, (h_tex, w_tex), room.grain * 0.6))
    # The texture spans one wall's length (the longer side); v = 0 at the floor.
    length = max(sx, sy)
    px_u, px_v = w_tex / length, h_tex / h
    for m in np.arange(room.panel, length, room.panel):
        c = int(round(m * px_u))
        img[:, max(c - 1, 0) : c + 1] = (img[:, max(c - 1, 0) : c + 1] * 0.86).astype(np.uint8)
    band = int(round(SKIRTING_HEIGHT * px_v))
    img[:band] = _paint(room.skirting, _mottle(rng, (band, w_tex), room.grain))
    img[band : band + 2] = (img[band : band + 2] * 0.8).astype(np.uint8)
    hx, hy = sx / 2, sy / 2
    walls = [  # (corner a, corner b, inward normal), a -> b along the wall
        ((-hx, -hy), (hx, -hy), (0, 1, 0)),
        ((hx, -hy), (hx, hy), (-1, 0, 0)),
        ((hx, hy), (-hx, hy), (0, -1, 0)),
        ((-hx, hy), (-hx, -hy), (1, 0, 0)),
    ]
    quads = []
    for (ax, ay), (bx, by), nrm in walls:
        u1 = np.hypot(bx - ax, by - ay) / length
        quads.append(
            _quad(
                [
                    (ax, ay, 0.0, *nrm, 0.0, 0.0),
                    (bx, by, 0.0, *nrm, u1, 0.0),
                    (bx, by, h, *nrm, u1, 1.0),
                    (ax, ay, h, *nrm, 0.0, 1.0),
                ]
            )
        )
    return Surface(np.concatenate(quads), img)


def _quad(corners) -> np.ndarray:
    """Four (8,) corners in order -> (6, 8) float32, two triangles."""
    c = np.asarray(corners, np.float32)
    return c[[0, 1, 2, 0, 2, 3]]


def build_room(room: Room) -> list[Surface]:
    rng = np.random.default_rng(room.texture_seed)
    return [floor_surface(room, rng), wall_surface(room, rng)]
