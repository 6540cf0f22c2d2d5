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
    floor, walls = floor_surface(room, rng), wall_surface(room, rng)
    if not (room.pictures or room.doorway or room.furniture):
        return [floor, walls]
    decor = np.random.default_rng([room.decor_seed, DECOR_STREAM])
    return [floor, *decorated_walls(room, walls, decor), *furniture(room, decor)]


DECOR_STREAM = 17
PICTURE_Z = (1.1, 2.1)
"""Heights of a picture's centre on the wall, metres."""


def _walls(room: Room):
    """The four walls as (start corner (2,), unit direction along it (2,), length,
    inward normal (3,)), in the order of :func:`wall_surface`."""
    hx, hy = room.size[0] / 2, room.size[1] / 2
    corners = [((-hx, -hy), (hx, -hy), (0, 1, 0)), ((hx, -hy), (hx, hy), (-1, 0, 0)),
               ((hx, hy), (-hx, hy), (0, -1, 0)), ((-hx, hy), (-hx, -hy), (1, 0, 0))]
    out = []
    for a, b, nrm in corners:
        a, b = np.asarray(a, float), np.asarray(b, float)
        length = float(np.linalg.norm(b - a))
        out.append((a, (b - a) / length, length, np.asarray(nrm, float)))
    return out


def _painting(rng: np.random.Generator, h: int, w: int) -> np.ndarray:
    """(h, w, 3) uint8 RGB: a framed picture of soft colour fields."""
    cells = rng.uniform(0.05, 0.95, size=(rng.integers(2, 6), rng.integers(2, 6), 3))
    img = cv2.resize(cells.astype(np.float32), (w, h), interpolation=cv2.INTER_CUBIC)
    img = np.clip(img * 255, 0, 255).astype(np.uint8)
    f = max(2, min(h, w) // 12)
    frame = rng.uniform(0.05, 0.8, 3) * 255
    img[:f], img[-f:], img[:, :f], img[:, -f:] = frame, frame, frame, frame
    return img


def decorated_walls(room: Room, walls: Surface, rng: np.random.Generator) -> list[Surface]:
    """The walls as four surfaces of their own, each a copy of the plain wall texture
    with its share of the pictures and the doorway painted on."""
    tex_w, tex_h = WALL_TEXELS
    length = max(room.size)
    px_u, px_v = tex_w / length, tex_h / room.wall_height
    images = [walls.texture.copy() for _ in range(4)]
    info = _walls(room)
    for k in range(room.doorway + room.pictures):
        w_i = int(rng.integers(4))
        wall_len = info[w_i][2]
        if k < room.doorway:  # a doorway: dark beyond, reaching the floor
            width, height, zc = 0.9, 2.1, 1.05
            patch = _paint(rng.uniform(0.03, 0.12, 3), _mottle(rng, (int(height * px_v),
                                                                 int(width * px_u)), 0.1))
        else:
            width, height = rng.uniform(0.6, 1.8), rng.uniform(0.45, 1.2)
            zc = rng.uniform(*PICTURE_Z)
            patch = _painting(rng, int(height * px_v), int(width * px_u))
        u = rng.uniform(width / 2 + 0.2, wall_len - width / 2 - 0.2)
        c0, r0 = int((u - width / 2) * px_u), int((zc - height / 2) * px_v)
        img = images[w_i]
        ph, pw = patch.shape[:2]
        img[r0:r0 + ph, c0:c0 + pw] = patch[: img.shape[0] - r0, : img.shape[1] - c0]
    quads = walls.vertices.reshape(4, 6, 8)
    return [Surface(quads[i].copy(), images[i]) for i in range(4)]


def furniture(room: Room, rng: np.random.Generator) -> list[Surface]:
    """Boxes standing against the walls, each a surface with a mottled colour of its own."""
    out, walls = [], _walls(room)
    for i in rng.integers(4, size=room.furniture):
        a, d, wall_len, nrm = walls[int(i)]
        w, depth, h = rng.uniform(0.5, 1.8), rng.uniform(0.35, 0.7), rng.uniform(0.45, 2.0)
        u = rng.uniform(w / 2 + 0.1, wall_len - w / 2 - 0.1)
        centre = a + d * u + nrm[:2] * (depth / 2 + 0.02)
        ex, ey = np.abs(d) * w / 2 + np.abs(nrm[:2]) * depth / 2
        colour = rng.uniform(0.1, 0.85, 3)
        tex = _paint(colour, _mottle(rng, (64, 64), 0.08))
        out.append(Surface(_box(centre, ex, ey, h), tex))
    return out


def _box(centre: np.ndarray, ex: float, ey: float, h: float) -> np.ndarray:
    """(30, 8) float32: the top and four sides of a box standing on the floor."""
    x0, x1, y0, y1 = centre[0] - ex, centre[0] + ex, centre[1] - ey, centre[1] + ey
    faces = [
        ([(x0, y0, h), (x1, y0, h), (x1, y1, h), (x0, y1, h)], (0, 0, 1)),
        ([(x0, y0, 0), (x1, y0, 0), (x1, y0, h), (x0, y0, h)], (0, -1, 0)),
        ([(x1, y1, 0), (x0, y1, 0), (x0, y1, h), (x1, y1, h)], (0, 1, 0)),
        ([(x0, y1, 0), (x0, y0, 0), (x0, y0, h), (x0, y1, h)], (-1, 0, 0)),
        ([(x1, y0, 0), (x1, y1, 0), (x1, y1, h), (x1, y0, h)], (1, 0, 0)),
    ]
    uv = [(0, 0), (1, 0), (1, 1), (0, 1)]
    return np.concatenate([_quad([(*p, *n, *t) for p, t in zip(c, uv, strict=True)])
                           for c, n in faces])
