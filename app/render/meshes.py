"""Geometry of the scene renderer, as numpy arrays (float32 vertices, int32 indices).

Meshes are unit shapes placed by the vertex shaders: a sphere for the ball, a capsule
whose two hemispheres the shader pulls apart along its axis (one mesh for every bone and
post, drawn instanced), and the net as line segments.
"""

from __future__ import annotations

import numpy as np

from physics.pitch import GoalGeometry


def _grid(rows: int, cols: int) -> np.ndarray:
    """Triangle indices of a (rows x cols) vertex grid, columns wrapping around."""
    r, c = np.meshgrid(np.arange(rows - 1), np.arange(cols), indexing="ij")
    a = r * cols + c
    b = r * cols + (c + 1) % cols
    a2, b2 = a + cols, b + cols
    return np.stack([a, b, b2, a, b2, a2], axis=-1).reshape(-1).astype(np.int32)


def sphere(rings: int = 16, segments: int = 24) -> tuple[np.ndarray, np.ndarray]:
    """Unit sphere: (V, 3) positions (= normals) and triangle indices."""
    lat = np.linspace(-np.pi / 2, np.pi / 2, rings + 1)
    lon = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
    la, lo = np.meshgrid(lat, lon, indexing="ij")
    v = np.stack([np.cos(la) * np.cos(lo), np.cos(la) * np.sin(lo), np.sin(la)], axis=-1)
    return v.reshape(-1, 3).astype(np.float32), _grid(rings + 1, segments)


def capsule(rings: int = 6, segments: int = 14) -> tuple[np.ndarray, np.ndarray]:
    """Unit capsule: (V, 4) rows of (unit-sphere position, hemisphere sign) and indices.

    The shader places a vertex at ``centre + radius * frame @ p + axis * half * sign``;
    the band between the two equator rows is the cylinder.
    """
    bottom = np.linspace(-np.pi / 2, 0.0, rings + 1)
    top = np.linspace(0.0, np.pi / 2, rings + 1)
    lat = np.concatenate([bottom, top])
    sign = np.concatenate([-np.ones(rings + 1), np.ones(rings + 1)])
    lon = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
    la, lo = np.meshgrid(lat, lon, indexing="ij")
    v = np.stack([np.cos(la) * np.cos(lo), np.cos(la) * np.sin(lo), np.sin(la)], axis=-1)
    s = np.repeat(sign[:, None], segments, axis=1)[..., None]
    rows = np.concatenate([v, s], axis=-1).reshape(-1, 4).astype(np.float32)
    return rows, _grid(2 * (rings + 1), segments)


def net_lines(goal: GoalGeometry, mesh: float = 0.15) -> np.ndarray:
    """(2N, 6) line vertices of the net: position and the panel's outward normal."""
    x0, y0, z0 = goal.post_x, goal.line_y, goal.bar_z
    y1 = goal.line_y + goal.depth
    out = []

    def panel(origin, du, dv, normal):
        origin, du, dv = (np.asarray(v, dtype=np.float64) for v in (origin, du, dv))
        nu = max(1, int(round(np.linalg.norm(du) / mesh)))
        nv = max(1, int(round(np.linalg.norm(dv) / mesh)))
        for i in range(nu + 1):
            a = origin + du * i / nu
            out.extend([(*a, *normal), (*(a + dv), *normal)])
        for j in range(nv + 1):
            a = origin + dv * j / nv
            out.extend([(*a, *normal), (*(a + du), *normal)])

    panel((-x0, y1, 0.0), (2 * x0, 0, 0), (0, 0, z0), (0, 1, 0))  # back
    panel((-x0, y0, z0), (2 * x0, 0, 0), (0, y1 - y0, 0), (0, 0, 1))  # roof
    panel((-x0, y0, 0.0), (0, y1 - y0, 0), (0, 0, z0), (-1, 0, 0))  # left side
    panel((x0, y0, 0.0), (0, y1 - y0, 0), (0, 0, z0), (1, 0, 0))  # right side
    return np.array(out, dtype=np.float32)


def pitch_lines(goal: GoalGeometry, touchline_x: float, halfway_y: float
                ) -> tuple[np.ndarray, np.ndarray]:
    """The pitch markings in world metres (lines 0.12 m wide are drawn by the shader).

    Returns:
        segments (S, 4) x0, y0, x1, y1 and arcs (A, 6) cx, cy, radius, then a half-plane
        (nx, ny, d) that keeps the part of the circle with ``n . p > d``.
    """
    L, w = goal.line_y, goal.half_width
    seg = [(-touchline_x, L, touchline_x, L)]  # the goal line
    for depth, half in ((5.5, w + 5.5), (16.5, w + 16.5)):  # goal area, penalty area
        seg += [(-half, L, -half, L - depth), (half, L, half, L - depth),
                (-half, L - depth, half, L - depth)]
    seg += [(-touchline_x, L, -touchline_x, halfway_y), (touchline_x, L, touchline_x, halfway_y),
            (-touchline_x, halfway_y, touchline_x, halfway_y)]
    spot = L - 11.0
    arcs = [
        (0.0, spot, 9.15, 0.0, -1.0, -(L - 16.5)),  # the penalty arc, outside the area
        (0.0, halfway_y, 9.15, 0.0, 0.0, -1.0),  # the centre circle (all of it)
        (0.0, spot, 0.05, 0.0, 0.0, -1.0),  # the penalty spot: a ring drawn 0.12 m wide
    ]
    return np.array(seg, dtype=np.float32), np.array(arcs, dtype=np.float32)
