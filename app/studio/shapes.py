"""Closed triangle meshes for the actor: superellipsoids and tapered capsules.

Pure functions returning ``(vertices (N, 3) float64, triangles (M, 3) int32)``, outward
facing, counter-clockwise seen from outside. Both are rings of ``n`` vertices between
two pole vertices, so adjacent parts meet without cracks at their shared spheres.
"""

from __future__ import annotations

import numpy as np


def ring_mesh(rings: np.ndarray, pole_a: np.ndarray, pole_b: np.ndarray):
    """Stitch (R, n, 3) rings, ordered from ``pole_a`` to ``pole_b``, into a closed mesh."""
    R, n, _ = rings.shape
    verts = np.concatenate([pole_a[None], rings.reshape(-1, 3), pole_b[None]])
    idx = np.arange(R * n).reshape(R, n) + 1
    nxt = np.roll(idx, -1, axis=1)
    tris = [np.stack([np.zeros(n, int), nxt[0], idx[0]], axis=1)]
    for r in range(R - 1):
        a, b, c, d = idx[r], nxt[r], idx[r + 1], nxt[r + 1]
        tris += [np.stack([a, b, d], axis=1), np.stack([a, d, c], axis=1)]
    last = len(verts) - 1
    tris.append(np.stack([np.full(n, last), idx[-1], nxt[-1]], axis=1))
    return verts, np.concatenate(tris).astype(np.int32)


def _spow(x: np.ndarray, e: float) -> np.ndarray:
    return np.sign(x) * np.abs(x) ** e


def superellipsoid(
    center,
    half,
    e_lat: float = 1.0,
    e_lon: float = 1.0,
    n: int = 20,
    rings: int = 12,
    taper: float = 0.0,
):
    """A superellipsoid with the y axis as its pole axis.

    Args:
        center: (3,) metres; half: (3,) half-extents along x, y, z, metres.
        e_lat, e_lon: shape exponents (1 = ellipsoid, smaller = boxier).
        n: vertices per ring; rings: rings between the poles.
        taper: the z half-extent grows by this fraction towards +y (shrinks towards -y).
    The extreme points along y lie exactly at ``center +- half[1]``; without taper also
    along x and z.
    """
    c, h = np.asarray(center, float), np.asarray(half, float)
    v = np.linspace(-np.pi / 2, np.pi / 2, rings + 2)[1:-1]
    u = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    cv, sv = _spow(np.cos(v), e_lat)[:, None], _spow(np.sin(v), e_lat)[:, None]
    cu, su = _spow(np.cos(u), e_lon)[None], _spow(np.sin(u), e_lon)[None]
    x = h[0] * cv * cu
    y = np.broadcast_to(h[1] * sv, x.shape)
    z = -h[2] * cv * su * (1.0 + taper * y / h[1])
    ring = np.stack([x, y, z], axis=-1) + c
    return ring_mesh(ring, c - [0, h[1], 0], c + [0, h[1], 0])


def capsule(a, b, ra: float, rb: float, n: int = 12, cap_rings: int = 3, body_rings: int = 2):
    """A tapered capsule: spheres of radius ``ra`` at ``a`` and ``rb`` at ``b`` joined by
    a cone; ``a``, ``b`` (3,) metres."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    axis = b - a
    length = np.linalg.norm(axis)
    e = axis / length
    helper = np.array([1.0, 0, 0]) if abs(e[0]) < 0.9 else np.array([0, 0, 1.0])
    p = np.cross(e, helper)
    p /= np.linalg.norm(p)
    q = np.cross(e, p)
    u = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    circle = np.cos(u)[:, None] * p + np.sin(u)[:, None] * q  # (n, 3)
    rings = []
    for phi in np.linspace(-np.pi / 2, 0.0, cap_rings + 1)[1:]:
        rings.append(a + e * ra * np.sin(phi) + ra * np.cos(phi) * circle)
    for s in np.linspace(0.0, 1.0, body_rings + 1)[1:-1]:
        rings.append(a + e * s * length + ((1 - s) * ra + s * rb) * circle)
    for phi in np.linspace(0.0, np.pi / 2, cap_rings + 1)[:-1]:
        rings.append(b + e * rb * np.sin(phi) + rb * np.cos(phi) * circle)
    return ring_mesh(np.stack(rings), a - e * ra, b + e * rb)


def vertex_normals(verts: np.ndarray, tris: np.ndarray) -> np.ndarray:
    """(N, 3) unit normals: area-weighted mean of the faces around each vertex."""
    v = verts[tris]
    face = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    out = np.zeros_like(verts)
    for k in range(3):
        np.add.at(out, tris[:, k], face)
    return out / np.maximum(np.linalg.norm(out, axis=1, keepdims=True), 1e-12)
