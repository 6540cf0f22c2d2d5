"""Seen by the others: the part of the person one view lost and the other views see.

A shirt of the wall's colour, trousers of a dark wall's: in one view part of the person
differs from the background by less than one pixel, or the smoothed test, can tell,
while the other views, before other walls or the floor, see it plainly. That part is
in the visual hull of the *other* views, and this view's blocks in front of it still
differ a little, in colour or upwards in brightness (a shadow does neither).

:class:`HullVotes` holds a coarse lattice of points over the capture volume (above the
floor's shadows) and, per camera, the block of :mod:`mocap.views.floor`'s grid each
point falls in. Per frame set the views' blocks that differ
(:meth:`mocap.views.floor.FloorTest.marks`) vote: a point is in the others' hull of a
view when nearly all the other views that see it see it differ. Those points, drawn
into the view's blocks (each as large as a lattice cell is there), are where the others
see the person; :func:`filled` makes the pixels of the blocks there that differ weakly
(:func:`weak_blocks`) and lie away from the view's own silhouette the person's.
"""

from __future__ import annotations

from collections.abc import Mapping

import cv2
import numpy as np

from mocap.model.rig import Rig
from mocap.views.numeric import median

STEP = 4  # (mocap.views.floor's block size; imported there from here)

STEEP = float(np.sin(np.radians(60.0)))
"""A camera looking down steeper than 60 degrees (a top camera) gets no filling: the
side views' hull is wide seen from above (each of its cross-sections is bounded from
a few directions only), and the floor's shadows right under it differ in colour."""


def _ellipse(size: int) -> np.ndarray:
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size, size))


def weak_blocks(alpha: np.ndarray, chroma2: np.ndarray, gain: float, chroma_k: float,
                bright_k: float) -> np.ndarray:
    """(h, w) uint8, 255 where a block (of :mod:`mocap.views.floor`'s grid) differs from
    its background a little: its colour distortion beyond ``chroma_k`` times the
    blocks' median one, or its brightness ratio beyond the frame's ``gain`` by
    ``bright_k`` of the blocks' robust spread. Never by darkening alone (a shadow; one
    lit by the room's ambient light alone shifts its colour a little, which the gate of
    :data:`LOST` keeps out of a complete silhouette).
    A 3 x 3 median drops the lone blocks the noise marks.

    Args:
        alpha, chroma2: (h, w) float32, the blocks' brightness ratio and squared colour
            distortion against the plate's blocks.
    """
    typical2 = median(chroma2[1::3, 1::3])
    spread = 1.4826 * median(np.abs(alpha[1::3, 1::3] - gain))
    weak = (chroma2 > chroma_k**2 * typical2) | (alpha > gain + bright_k * spread)
    return cv2.medianBlur(weak.astype(np.uint8) * 255, 3)


FLOOR_CELL = 0.05
"""Cell of :meth:`HullVotes.footprint`'s floor raster, metres."""

LEGS = (0.3, 0.7)
"""Heights (metres) of the lattice whose hull points say where the person stands
(:meth:`HullVotes.footprint`): the shins and thighs, above the floor's shadows and
below the hands."""

LOST = 0.1
"""A view is filled only where the pieces it lost add at least this share to its own
silhouette: where it lost little (an arm's edge, a shadow's rim beside the person),
its own silhouette stands."""


def undilated(blocks: np.ndarray) -> np.ndarray:
    """The blocks :meth:`mocap.views.floor.FloorTest.marks` dilated (by a shadow's
    soft edge), shrunk back: the hull is carved by what differs itself."""
    return cv2.erode(blocks, np.ones((5, 5), np.uint8))


def block_index(cam, points: np.ndarray) -> np.ndarray:
    """(N,) int32: the flat index, row-major on the camera's grid of STEP x STEP blocks,
    of the block each of ``points`` (N, 3) metres falls in; -1 outside the image (or
    NaN)."""
    w, h = cam.size
    px = cam.project(points)
    ok = np.all(np.isfinite(px), axis=1)
    ok &= (px[:, 0] >= 0) & (px[:, 0] < w) & (px[:, 1] >= 0) & (px[:, 1] < h)
    col = np.where(ok, px[:, 0] // STEP, 0).astype(np.int64)
    row = np.where(ok, px[:, 1] // STEP, 0).astype(np.int64)
    return np.where(ok, row * -(-w // STEP) + col, -1).astype(np.int32)


def looked_at(cams) -> np.ndarray:
    """(2,) the floor point nearest (least squares) to the cameras' optical axes seen
    from above: where a rig's cameras look; their centre where the axes are parallel."""
    a, b = np.zeros((2, 2)), np.zeros(2)
    for cam in cams:
        d = cam.forward[:2]
        n = np.linalg.norm(d)
        if n < 1e-6:
            continue
        p = np.eye(2) - np.outer(d / n, d / n)  # off the axis
        a += p
        b += p @ cam.center[:2]
    if np.linalg.cond(a) > 1e6:
        return np.mean([c.center[:2] for c in cams], axis=0)
    return np.linalg.solve(a, b)


class HullVotes:
    """The others' visual hull of every view of a rig, on a coarse lattice (see the
    module's docstring).

    Args:
        rig: the cameras.
        names: the cameras whose verdicts are wanted (a camera node: its own).
        cell: lattice spacing, metres.
        z_range: heights of the lattice, metres: from above the floor's shadows to
            above a raised hand.
        reach: half the side of the lattice's square (metres) around the side cameras'
            centre; default half the nearest side camera's distance to it, within
            1-3 m.
        share: of the other views that see a point, the share (rounded down) that may
            see it not differ and it is still in their hull.
        min_votes: the fewest views that must see a point differ.
    """

    def __init__(self, rig: Rig, names, cell: float = 0.1,
                 z_range: tuple[float, float] = (0.3, 2.3), reach: float | None = None,
                 share: float = 0.4, min_votes: int = 3) -> None:
        sides = rig.by_role("side") or list(rig)
        centre = looked_at(sides)
        if reach is None:
            near = min(float(np.linalg.norm(c.center[:2] - centre)) for c in sides)
            reach = float(np.clip(0.5 * near, 1.0, 3.0))
        axis = np.arange(-reach, reach + 1e-9, cell)
        zs = np.arange(z_range[0], z_range[1] + 1e-9, cell)
        gx, gy, gz = np.meshgrid(centre[0] + axis, centre[1] + axis, zs, indexing="ij")
        points = np.stack([gx.ravel(), gy.ravel(), gz.ravel()], axis=1)
        self.share, self.min_votes = share, min_votes
        # the floor under the lattice, in cells of FLOOR_CELL (for :meth:`footprint`)
        self._origin = centre - reach - 1.0
        self._floor_n = int(np.ceil((2 * reach + 2.0) / FLOOR_CELL)) + 1
        legs = (points[:, 2] >= LEGS[0] - 1e-9) & (points[:, 2] <= LEGS[1] + 1e-9)
        self._legs = np.flatnonzero(legs)
        self._legs_cell = self.floor_cells(points[legs, :2])
        self._memo: tuple | None = None  # (differs, radius, footprint)
        self.index: dict[str, np.ndarray] = {}  # camera -> (N,) flat block index, -1: unseen
        self.shape: dict[str, tuple[int, int]] = {}
        for cam in rig:
            w, h = cam.size
            bw, bh = -(-w // STEP), -(-h // STEP)
            self.index[cam.name] = block_index(cam, points)
            self.shape[cam.name] = (bh, bw)
        self.kernel: dict[str, np.ndarray] = {}  # a lattice cell's size in the view's blocks
        self._steep = {cam.name for cam in rig if cam.forward[2] < -STEEP}
        for cam in rig:
            if cam.name not in names:
                continue
            fx = float(cam.K[0, 0])
            dist = float(np.linalg.norm(cam.center - np.array([*centre, 1.0])))
            self.kernel[cam.name] = _ellipse(max(3, int(np.ceil(fx * cell / dist / STEP) + 1) | 1))

    def floor_cells(self, xy: np.ndarray) -> np.ndarray:
        """(N,) int: the cell of :meth:`footprint`'s floor raster that each floor point
        ``xy`` (N, 2) metres falls in, -1 outside it (or NaN)."""
        ij = np.floor((np.asarray(xy, np.float64) - self._origin) / FLOOR_CELL)
        n = self._floor_n
        ok = np.all(np.isfinite(ij), axis=1)
        ij = np.where(ok[:, None], ij, -1).astype(np.int64)
        ok &= np.all((ij >= 0) & (ij < n), axis=1)
        return np.where(ok, ij[:, 1] * n + ij[:, 0], -1)

    def footprint(self, differs: Mapping[str, np.ndarray], radius: tuple[float, float]
                  ) -> np.ndarray:
        """(cells,) bool over the floor raster (:meth:`floor_cells`): where the person
        stands, seen from above: within ``radius[0]`` metres of a lattice point between
        :data:`LEGS` heights that the views' hull (as :meth:`others_hull` counts, over
        every view in ``differs``) of the blocks that differ in colour or brightness
        (255) holds, or within ``radius[1]`` of one that the hull of all the differing
        blocks holds. (A shadow darkens the floor alone, and raises a ghost of a hull of
        such blocks over itself: far from it only a hull of colour counts; dark trousers
        darken alone too, and a hull of colour misses them: near them the other counts.)
        The last answer is kept (the same ``differs``)."""
        memo = self._memo
        if memo is not None and memo[0] is differs and memo[1] == radius:
            return memo[2]
        n = self._floor_n
        out = np.zeros(n * n, bool)
        for level, r in zip((255, 1), radius, strict=True):
            votes, seen = self.counts(differs, level=level, points=self._legs)
            need = np.maximum(self.min_votes, seen - np.floor(self.share * seen + 1e-9))
            held = (votes >= need) & (seen >= self.min_votes) & (self._legs_cell >= 0)
            raster = np.zeros(n * n, np.uint8)
            raster[self._legs_cell[held]] = 255
            k = 2 * int(np.ceil(r / FLOOR_CELL)) + 1
            out |= cv2.dilate(raster.reshape(n, n), _ellipse(k)).reshape(-1) > 0
        self._memo = (differs, radius, out)
        return out

    def fills(self, name: str) -> bool:
        """Whether camera ``name`` gets the others' hull (:meth:`others_hull`): one of
        ``names``, and not steep."""
        return name in self.kernel and name not in self._steep

    def counts(self, differs: Mapping[str, np.ndarray], level: int = 1,
               points: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """((N,) views that see each lattice point differ, (N,) views that see it), over
        the cameras in ``differs`` (camera -> its blocks, 255 = differs); ``level``: the
        least block value that differs; ``points``: only these lattice points."""
        n = len(next(iter(self.index.values()))) if points is None else len(points)
        votes = np.zeros(n, np.int16)
        seen = np.zeros_like(votes)
        for name, blocks in differs.items():
            idx = self.index.get(name)
            if idx is None:
                continue
            if points is not None:
                idx = idx[points]
            ok = idx >= 0
            seen += ok
            votes += ok & (np.take(undilated(blocks).reshape(-1), np.maximum(idx, 0)) >= level)
        return votes, seen

    def others_hull(self, name: str, differs: Mapping[str, np.ndarray],
                    counts: tuple[np.ndarray, np.ndarray] | None = None,
                    steep: bool = False) -> np.ndarray | None:
        """(h, w) bool on ``name``'s block grid: the blocks in front of the other views'
        hull (each point drawn as large as a lattice cell is there); None for a steep
        camera (:data:`STEEP`) unless ``steep`` (where it only rules out shadows).
        ``counts``: this frame set's :meth:`counts`, when already taken."""
        if name not in self.kernel or (name in self._steep and not steep):
            return None
        votes, seen = counts if counts is not None else self.counts(differs)
        idx = self.index[name]
        mine = idx >= 0
        if name in differs:
            own = mine & (np.take(undilated(differs[name]).reshape(-1),
                                  np.maximum(idx, 0)) > 0)
            votes, seen = votes - own, seen - mine
        need = np.maximum(self.min_votes, seen - np.floor(self.share * seen + 1e-9))
        inside = mine & (votes >= need) & (seen >= self.min_votes)
        out = np.zeros(self.shape[name], np.uint8)
        out.reshape(-1)[idx[inside]] = 255
        return cv2.dilate(out, self.kernel[name]) > 0


def filled(fg: np.ndarray, hull: np.ndarray, roi: tuple[int, int, int, int],
           least: float = 0.05, thick: int = 3) -> np.ndarray:
    """``fg`` (the roi's uint8 mask) with the pixels of the ``hull`` blocks (the whole
    view's block grid, bool) made foreground where they make up a large, thick part
    the view lost.

    The blocks are first closed (a striped shirt differs in every other stripe) and
    their outermost ring left out (a silhouette's edge makes the blocks just outside it
    differ a little too). Of them, those less than half covered by ``fg`` are what the
    view lost; an opening by a disc of ``thick`` blocks leaves only its thick parts
    (the gap between an arm and the body, narrow, is inside the others' coarse hull
    too, and its wall in the body's shade differs a little); the pieces of the lost
    blocks whose thick part is at least ``least`` of all the blocks are filled, thin
    parts and all (a lost shirt's shoulders between the arms), where they add at least
    :data:`LOST` to the view's own silhouette."""
    x0, y0, x1, y1 = roi
    by0, bx0 = y0 // STEP, x0 // STEP
    blocks = hull[by0 : -(-y1 // STEP), bx0 : -(-x1 // STEP)].view(np.uint8)
    if not blocks.any():
        return fg
    square = np.ones((3, 3), np.uint8)
    blocks = cv2.erode(cv2.morphologyEx(blocks, cv2.MORPH_CLOSE, square), square)
    h, w = fg.shape
    # fg on the blocks' grid: the roi padded out to whole blocks
    oy, ox = y0 - by0 * STEP, x0 - bx0 * STEP
    bh, bw = blocks.shape
    padded = np.zeros((bh * STEP, bw * STEP), np.uint8)
    padded[oy : oy + h, ox : ox + w] = fg
    cover = cv2.resize(padded, (bw, bh), interpolation=cv2.INTER_AREA)
    lost = blocks & (cover < 128)
    core = cv2.morphologyEx(lost, cv2.MORPH_OPEN, _ellipse(thick))
    if not core.any():
        return fg
    n, labels = cv2.connectedComponents(lost, connectivity=8)
    thick_part = np.bincount(labels[core > 0], minlength=n)
    big = np.flatnonzero(thick_part >= max(1.0, least * cv2.countNonZero(blocks)))
    big = big[big > 0]
    if len(big) == 0:
        return fg
    keep = np.isin(labels, big).view(np.uint8)
    ask = np.repeat(np.repeat(keep, STEP, 0), STEP, 1)[oy : oy + h, ox : ox + w]
    fill = cv2.bitwise_and(ask * np.uint8(255), cv2.bitwise_not(fg))
    added = cv2.countNonZero(fill)
    if added < LOST * (added + cv2.countNonZero(fg)):
        return fg  # the view lost little: its own silhouette stands
    return cv2.bitwise_or(fg, fill)
