"""Horizontal slices of the visual hull: where the body is at a few heights.

Beyond the paper. A point of the body lies inside every camera's silhouette; the
points of a horizontal plane that do, on a grid, are the body's cross-section at that
height as far as the cameras can tell (the *visual hull*, Laurentini 1994, cut by the
plane). The top camera bounds the section from above and the side cameras from their
own directions, so a section through the chest is the chest's outline, long along the
shoulders, and its centre is on the spine -- which a silhouette's centroid is not when
a leg or an arm is out.

Each camera's mask is sampled at the grid's points by :func:`cv2.remap`; the points'
pixels come from projecting a coarse lattice exactly (lens distortion included) and
interpolating it bilinearly, which is exact to a small fraction of a pixel for cells of
a few centimetres.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass, replace

import cv2
import numpy as np

from mocap.model.rig import Rig


@dataclass(frozen=True)
class SliceGrid:
    """A square grid of ``n`` x ``n`` cells of ``cell`` metres centred on ``centre``
    (x, y), repeated at each height of ``zs``."""

    centre: tuple[float, float]
    n: int
    cell: float
    zs: tuple[float, ...]

    def axis(self) -> np.ndarray:
        """(n,) cell-centre coordinates along x (or y) relative to the centre, metres."""
        return (np.arange(self.n) - (self.n - 1) / 2.0) * self.cell

    def to_world(self, ij: np.ndarray) -> np.ndarray:
        """(N, 2) (column, row) cell coordinates -> (N, 2) world x, y."""
        ij = np.asarray(ij, np.float64)
        off = (self.n - 1) / 2.0
        return np.asarray(self.centre) + (ij - off) * self.cell


_LATTICE = 5  # coarse lattice nodes per side, projected exactly (0.3 m apart: the
# perspective and lens curvature between nodes stay under a tenth of a pixel)


@functools.lru_cache(maxsize=16)
def _interp_matrix(n: int, m: int) -> np.ndarray:
    """(n, m) weights interpolating m evenly spaced nodes onto n evenly spaced points
    spanning the same interval (both ends exact)."""
    s = np.linspace(0.0, m - 1.0, n)
    k = np.minimum(s.astype(int), m - 2)
    f = s - k
    a = np.zeros((n, m))
    a[np.arange(n), k] = 1.0 - f
    a[np.arange(n), k + 1] = f
    a = a.astype(np.float32)
    a.setflags(write=False)  # shared by the cache
    return a


def slice_maps(rig: Rig, names: Sequence[str], grid: SliceGrid) -> np.ndarray:
    """The pixel of every grid point in each named camera: (C, 2, len(zs) * n, n)
    float32, x then y maps for :func:`cv2.remap` (row ``k * n + r`` is height
    ``zs[k]``, grid row ``r``; points behind a camera map far outside its image)."""
    m = _LATTICE
    a = _interp_matrix(grid.n, m)
    lat = np.linspace(grid.axis()[0], grid.axis()[-1], m)
    gx, gy = np.meshgrid(lat + grid.centre[0], lat + grid.centre[1])
    zs = np.repeat(np.asarray(grid.zs, np.float64), m * m)
    pts = np.stack([np.tile(gx.ravel(), len(grid.zs)), np.tile(gy.ravel(), len(grid.zs)), zs],
                   axis=1)
    px = rig.project(pts, names).reshape(len(names), len(grid.zs), m, m, 2)
    px = np.where(np.isfinite(px), px, -1e6)
    lattice = np.ascontiguousarray(px.transpose(0, 4, 1, 2, 3), dtype=np.float32)
    fine = a @ lattice @ a.T  # (C, 2, k, y, x), contiguous
    return fine.reshape(len(names), 2, len(grid.zs) * grid.n, grid.n)


def hull_misses(
    rig: Rig, names: Sequence[str], masks: Sequence[np.ndarray], grid: SliceGrid
) -> np.ndarray:
    """(len(zs), n, n) uint8: at each grid point, how many of the named cameras' silhouettes
    rule it out. A point outside a camera's image is not ruled out by that camera."""
    miss = np.zeros(len(grid.zs) * grid.n * grid.n, np.uint8)
    if names:
        maps = slice_maps(rig, names, grid)
        for (mx, my), mask in zip(maps, masks, strict=True):
            s = cv2.remap(mask, mx, my, cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT,
                          borderValue=255)
            miss += (s.ravel() == 0)
    return miss.reshape(len(grid.zs), grid.n, grid.n)


def hull_slices(
    rig: Rig, names: Sequence[str], masks: Sequence[np.ndarray], grid: SliceGrid
) -> np.ndarray:
    """(len(zs), n, n) bool: the grid points inside the silhouette of every named camera.

    A point outside a camera's image is not ruled out by that camera.
    """
    return hull_misses(rig, names, masks, grid) == 0


def misses_allowed(views: int, share: float) -> int:
    """How many of ``views`` silhouettes may rule a point out and it still counts as in
    the hull: ``share`` of them, rounded down (0: the strict visual hull). A silhouette
    that lost part of the person (dark clothing on a background of its colour) then
    does not cut that part out of the hull."""
    return int(np.floor(share * views + 1e-9))


def trunk_share(rig: Rig, masks: dict[str, np.ndarray], grid: tuple
                ) -> tuple[list[str], np.ndarray]:
    """Some views' share of the trunk's hull, for :func:`find_trunk`'s ``known``:
    ``(cameras, misses)`` of those silhouettes (camera -> mask) on
    :func:`trunk_grid` ``(*grid)`` (:func:`hull_misses`; shares add up)."""
    names = list(masks)
    return names, hull_misses(rig, names, list(masks.values()), trunk_grid(*grid))


@dataclass(frozen=True)
class Trunk:
    """The trunk found in the hull.

    Attributes:
        centre: (3,) the centroid of the hull inside the sphere, metres (the torso).
        up: (3,) unit, the trunk's long axis, pointing up (pelvis to shoulders).
        across: (3,) unit, the widest direction across the trunk (the shoulder line,
            sign-free).
        flatness: the spread along ``across`` over the spread along the third axis
            (1: a round trunk, says nothing about ``across``).
        points: how many grid points were inside the sphere.
        top: (3,) the hull point farthest along ``up`` within ``top_radius`` of the
            axis (the head's top, when the trunk is upright enough to hold one in the
            grid), or None.
        elongation: the spread along the hull's longest axis over the spread along the
            next (near 1: no long axis, and the trunk's is ill-defined).
        carried: True where ``up`` is the ``prior_up`` :func:`find_trunk` was given,
            not the hull's longest axis.
        widths_across: (3,) horizontal unit, the shoulder line (sign-free) of the
            ellipse whose widths seen from the side cameras match the hull's over the
            upper trunk (:func:`widths_axis`), or None.
        chest_across: the same from the chest's slices alone (the ``chest`` band of
            :func:`find_trunk`), or None.
    """

    centre: np.ndarray
    up: np.ndarray
    across: np.ndarray
    flatness: float
    points: int
    top: np.ndarray | None = None
    elongation: float = 0.0
    carried: bool = False
    widths_across: np.ndarray | None = None
    chest_across: np.ndarray | None = None


def trunk_grid(start: np.ndarray, radius: float, cell: float = 0.03,
               cell_z: float = 0.05) -> SliceGrid:
    """The grid :func:`find_trunk` samples around ``start`` (3,) metres: the sphere of
    ``radius`` and 0.25 m around it, 0.15 m more above (the head's top)."""
    half = radius + 0.25
    n = int(np.ceil(2 * half / cell)) | 1
    zs = tuple(float(start[2]) + np.arange(-half, half + 0.15 + 1e-9, cell_z))
    return SliceGrid((float(start[0]), float(start[1])), n, cell, zs)


def find_trunk(
    rig: Rig, names: Sequence[str], masks: Sequence[np.ndarray], start: np.ndarray,
    radius: float, cell: float = 0.03, cell_z: float = 0.05, iterations: int = 4,
    min_points: int = 30, top_beyond: float = 0.35, top_radius: float = 0.1,
    known: tuple[Sequence[str], np.ndarray] | None = None,
    miss_share: float | Sequence[float] = 0.0,
    prior_up: np.ndarray | None = None, min_elongation: float = 0.0,
    widths: bool = True, chest: tuple[float, float] | None = None,
    chest_upright: float = -1.0,
) -> Trunk | None:
    """The trunk as the mean-shift mode of the hull near ``start`` (3,) metres.

    A sphere of ``radius`` around the trunk's centre holds the trunk and little of the
    limbs (upper arms hang beside it, the thighs leave it after a few centimetres), so
    the hull inside it has its centroid at the torso and its principal axes along the
    spine and the shoulders. Each iteration moves the sphere to the centroid of what
    it holds. None when the sphere holds fewer than ``min_points`` grid points.
    The head's top is looked for beyond ``top_beyond`` metres along the axis.

    Args:
        names, masks: the cameras with a silhouette, and those silhouettes.
        known: ``(cameras, misses)``: :func:`hull_misses` of some of ``names`` on
            :func:`trunk_grid` ``(start, radius, cell, cell_z)``, already sampled (by the
            process that analysed those views); only the other cameras are sampled here.
        miss_share: the share of the views that may rule a hull point out
            (:func:`misses_allowed`); a sequence: each tried in turn where the sphere
            held too few points with the one before (several silhouettes that lost the
            shirt at once leave no trunk in the stricter hull, and a search that then
            starts from the silhouettes' centroids slides down the legs).
        prior_up, min_elongation: where the hull inside the sphere is less elongated
            than ``min_elongation`` (the spread along its longest axis over the next's),
            no head top lies at that axis' end (``top`` None) and ``prior_up`` (3,) unit
            is given (the last frame's trunk), the trunk's axis is ``prior_up``, its
            ``top`` looked for along it and ``across`` the widest direction square to
            it. A rig of a few cameras carves a hull whose chest and arms are as wide
            as the sphere is tall, and its longest axis is then any direction (held-out
            variety 1016's walk, four side cameras in a dark room: within 20 degrees of
            level in frame after frame of a person walking upright, the head's top
            nowhere along it). A trunk that tilts fast (a high kick's, 20 degrees a
            frame) is no more elongated, but its axis ends at the head.
        widths: set the trunk's :attr:`Trunk.widths_across` (:func:`widths_axis`).
        chest, chest_upright: with ``widths``, ``(low, high)`` metres over the
            sphere's centre: the slices of :attr:`Trunk.chest_across`, set for a trunk
            whose axis is within ``chest_upright`` (a cosine) of the vertical only
            (:func:`mocap.fusion.trunk.chest_clear` asks no other).
    """
    grid = trunk_grid(start, radius, cell, cell_z)
    zs = grid.zs
    done = set(known[0]) if known is not None else set()
    rest = [i for i, n in enumerate(names) if n not in done]
    misses = hull_misses(rig, [names[i] for i in rest], [masks[i] for i in rest], grid) \
        if rest or known is None else None
    if known is not None:
        misses = known[1] if misses is None else misses + known[1]
    shares = (miss_share,) if np.isscalar(miss_share) else tuple(miss_share)
    tried: set[int] = set()
    for share in shares:
        allowed = misses_allowed(len(names), share)
        if allowed in tried:  # (few views: the looser share rounds to the same hull)
            continue
        tried.add(allowed)
        inside = misses <= allowed
        k, r, c = np.nonzero(inside)
        if len(k) < min_points:
            continue
        xy = grid.to_world(np.stack([c, r], axis=1))
        pts = np.column_stack([xy, np.asarray(zs)[k]])
        fit = _trunk_mode(pts, start, radius, iterations, min_points, top_beyond,
                          top_radius, cell_z, prior_up, min_elongation)
        if fit is not None and widths:
            sides = [rig[n].center for n in names if rig[n].role == "side"]
            fit = replace(fit, widths_across=widths_axis(pts, fit.centre, radius, sides,
                                                         cell))
            if chest is not None and fit.up[2] >= chest_upright:
                fit = replace(fit, chest_across=widths_axis(pts, fit.centre, radius, sides,
                                                            cell, *chest))
        if fit is not None:
            return fit
    return None


def widths_axis(pts: np.ndarray, centre: np.ndarray, radius: float,
                cameras: Sequence[np.ndarray], cell: float, below: float = 0.0,
                above: float = 0.5, min_slice: int = 8) -> np.ndarray | None:
    """The shoulder line (3,) horizontal unit, sign-free, from the hull's widths as
    the side cameras see them: per horizontal slice of ``pts`` (N, 3) within
    ``radius`` of ``centre`` and ``below`` to ``above`` metres over it, its extent across
    each camera's line of sight (``cameras``: their centres); an ellipse's squared
    half-width across a unit direction ``n`` is ``n^T A n``, and the least-squares
    ``A`` over every slice and camera has its long axis along the shoulders. None with
    fewer than three cameras or slices to fit.

    Each silhouette bounds the hull exactly across its own line of sight (the body
    touches both sides of its strip), while a cross-section's other extents are only
    what the views leave uncut; the hull's covariance weighs those too, and a raised
    leg or a punching arm in the sphere turns its long axis (on tuning takes' frames,
    74 of 1680 more than 45 degrees off the truth's shoulder line, 49 this way)."""
    if len(cameras) < 3:
        return None
    d = pts - centre
    keep = (np.einsum("ij,ij->i", d, d) < radius * radius) & (d[:, 2] >= below) & \
        (d[:, 2] <= above)
    p = pts[keep]
    if len(p) < 3 * min_slice:
        return None
    sight = np.asarray(centre)[None, :2] - np.asarray(cameras)[:, :2]
    sight /= np.linalg.norm(sight, axis=1, keepdims=True)
    normals = np.column_stack([-sight[:, 1], sight[:, 0]])  # (C, 2)
    pad = cell * np.abs(normals).sum(axis=1)  # a cell's own extent across each
    rows, rhs = [], []
    for z in np.unique(p[:, 2]):
        s = p[p[:, 2] == z, :2]
        if len(s) < min_slice:
            continue
        proj = s @ normals.T
        half = 0.5 * (proj.max(axis=0) - proj.min(axis=0) + pad)
        rows.append(normals)
        rhs.append(half * half)
    if len(rows) < 3:
        return None
    n = np.concatenate(rows)
    m = np.column_stack([n[:, 0] ** 2, 2 * n[:, 0] * n[:, 1], n[:, 1] ** 2])
    a, b, c = np.linalg.lstsq(m, np.concatenate(rhs), rcond=None)[0]
    _, v = np.linalg.eigh(np.array([[a, b], [b, c]]))
    return np.array([v[0, 1], v[1, 1], 0.0])


def _trunk_mode(pts: np.ndarray, start: np.ndarray, radius: float, iterations: int,
                min_points: int, top_beyond: float, top_radius: float, cell_z: float,
                prior_up: np.ndarray | None = None, min_elongation: float = 0.0
                ) -> Trunk | None:
    """:func:`find_trunk`'s mean shift over the hull points ``pts`` (N, 3)."""
    centre = np.asarray(start, np.float64)
    r2 = radius * radius
    for _ in range(iterations):
        d = pts - centre
        inside = pts[np.einsum("ij,ij->i", d, d) < r2]
        if len(inside) < min_points:
            return None
        centre = inside.mean(axis=0)
    cov = np.cov((inside - centre).T)
    w, v = np.linalg.eigh(cov)
    elongation = float(np.sqrt(w[2] / max(w[1], 1e-12)))
    up = v[:, 2] * (1.0 if v[2, 2] >= 0 else -1.0)
    across, flat = v[:, 1], float(np.sqrt(w[1] / max(w[0], 1e-12)))
    top = _axis_top(pts, centre, up, top_beyond, top_radius, cell_z)
    carried = prior_up is not None and elongation < min_elongation and top is None
    if carried:
        up = np.asarray(prior_up, dtype=np.float64)
        square = np.eye(3) - np.outer(up, up)
        w, v = np.linalg.eigh(square @ cov @ square)  # (the first: ~0, along ``up``)
        across, flat = v[:, 2], float(np.sqrt(w[2] / max(w[1], 1e-12)))
        top = _axis_top(pts, centre, up, top_beyond, top_radius, cell_z)
    return Trunk(centre, up, across, flat, len(inside), top, elongation, carried)


def _axis_top(pts: np.ndarray, centre: np.ndarray, up: np.ndarray, beyond: float,
              radius: float, cell_z: float) -> np.ndarray | None:
    """:attr:`Trunk.top`: the point of ``pts`` (N, 3) farthest along ``up`` from
    ``centre``, more than ``beyond`` along it and within ``radius`` of the axis, at
    its slab's far side; or None."""
    d = pts - centre
    along = d @ up
    off = np.linalg.norm(d - along[:, None] * up, axis=1)
    cand = (along > beyond) & (off < radius)
    if not cand.any():
        return None
    i = int(np.argmax(np.where(cand, along, -np.inf)))
    return centre + (along[i] + cell_z / 2) * up


@dataclass(frozen=True)
class FloorBlob:
    """The hull's region near the floor around a foot: a shoe, seen mostly by the top
    camera.

    Attributes:
        axis: (2,) unit, its long axis (sign-free).
        ends: (2, 2) world x, y of its two ends: the extreme cells' reach along the
            axis, on the axis through the centroid (a toe tip is mid-shoe).
        length: metres between them.
        width: metres across the axis.
        ankle: (2,) world x, y of the hull's cross-section just above the shoe, over
            its outline (the leg rises from the heel end), or None where too little
            of it is there.
        centre: (2,) world x, y of the region's centroid.
    """

    axis: np.ndarray
    ends: np.ndarray
    length: float
    width: float
    ankle: np.ndarray | None = None
    centre: np.ndarray | None = None


def floor_blob(
    rig: Rig, names: Sequence[str], masks: Sequence[np.ndarray], near: np.ndarray,
    half: float = 0.2, cell: float = 0.01, zs: Sequence[float] = (0.03, 0.06),
    min_cells: int = 30, ankle_z: float = 0.13, min_ankle_cells: int = 5, misses: int = 0,
    min_elongation: float = 2.0,
) -> FloorBlob | None:
    """The hull's connected region near the floor that holds ``near`` (x, y) (its
    slices at ``zs``), with the leg's cross-section over it at ``ankle_z``; None when
    it is too small or too round to have a direction (the variance along its long
    axis under ``min_elongation`` times that across). ``misses``: silhouettes that may
    rule a point out and it still counts as in the hull (0: the strict hull)."""
    n = int(np.ceil(2 * half / cell)) | 1
    grid = SliceGrid((float(near[0]), float(near[1])), n, cell, (*zs, ankle_z))
    slices = hull_misses(rig, names, masks, grid) <= misses
    cells = slices[:-1].any(axis=0).view(np.uint8)
    count, labels = cv2.connectedComponents(cells, connectivity=8)
    if count <= 1:
        return None
    centre = (n - 1) // 2
    lab = int(labels[centre, centre])
    if lab == 0:
        return None
    ys, xs = np.nonzero(labels == lab)
    if len(xs) < min_cells:
        return None
    pts = grid.to_world(np.stack([xs, ys], axis=1))
    mean = pts.mean(axis=0)
    w, v = np.linalg.eigh(np.cov((pts - mean).T))
    if w[1] < min_elongation * max(w[0], 1e-12):
        return None
    along = (pts - mean) @ v[:, 1]
    across = (pts - mean) @ v[:, 0]
    ends = mean + np.outer([along.max(), along.min()], v[:, 1])  # on the centre line
    ay, ax = np.nonzero(slices[-1] & (labels == lab))
    ankle = (grid.to_world(np.stack([ax, ay], axis=1)).mean(axis=0)
             if len(ax) >= min_ankle_cells else None)
    return FloorBlob(v[:, 1], ends, float(along.max() - along.min()),
                     float(across.max() - across.min() + cell), ankle, mean)
