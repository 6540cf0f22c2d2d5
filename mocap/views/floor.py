"""Shadow or person? The other views' word on a pixel darker than the background.

A pixel darker than its background with the background's colour is either a shadow
(the scene's own surface, less lit) or the person in clothes of nearly the
background's colour (dark jeans on a dark floor, a grey shirt before a grey wall). One
image cannot tell them apart; the other views can. Most shadows fall on the floor
(``z = 0``, a convention of the rig): if the pixel is a shadow, the floor point its
ray meets is darkened, and every other view that sees that floor point sees it
darkened too. If the pixel is the person, standing above the floor, its ray meets the
floor well behind them, and the views that see that floor point see the empty floor
there: a *contradiction*, and the pixel is the person's.

:class:`FloorTest` holds, per ordered pair of cameras, where the floor point behind
each block of ``STEP`` x ``STEP`` pixels of one view lands in the other (a remap
table, computed once from the rig), and the plates shrunk to that block grid. Per
frame set it shrinks each image, marks each view's blocks that differ from the
background (darker beyond the noise, of another colour, or brighter), and counts for
each block of each view the other views that see its floor point as empty
(contradictions). The result per view, :class:`Verdict`, also carries the frame's gain
(the median brightness ratio: a camera's automatic gain or a dimmed light shifts the
whole image) and the spread of that ratio, from which
:func:`mocap.views.silhouette.judged` sets what "darker" means. Rays that meet the floor
far outside the rig, or not at all (walls, ceiling), and a top camera's steep rays get
no verdict: there the single-image rule stands.

The same blocks also say where the other views see the person in front of a wall:
:mod:`mocap.views.agreement` carves the others' coarse hull from them, and a block of
this view in front of it that differs weakly is a ``HULL`` block (a shirt of the
wall's colour, lost here and plain to the others), filled by
:func:`mocap.views.silhouette.judged`.

The converse -- a pixel darker than any shadow the single-image rule allows, whose
floor point other views see darkened too, is a shadow -- holds only away from the
person: a dark-trousered person's floor points at the feet are what the other views
see hidden or in the person's own shadow, and a pixel of the legs has its floor point
behind them, which the others may see in the person's shadow. So a ``SHADOW`` block
also needs: its own block and ``shadow_views`` other views' blocks at its floor point
darkened alone (:data:`DARKER`), no view seeing that point empty, its floor point
away from where the person stands (:meth:`mocap.views.agreement.HullVotes.footprint`:
``footprint[0]`` from the legs' hull of the blocks that differ in colour or
brightness, ``footprint[1]`` from their hull of all the blocks that differ), and the
block not in front of the other views' hull. A long dark shadow (a
single hard light, little ambient) then leaves the silhouettes beyond the feet, where
the single-image rule kept it and the feet were placed on its far end.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import cv2
import numpy as np

from mocap.model.rig import Camera, Rig
from mocap.views import agreement
from mocap.views.numeric import block_means, median

_ONES = np.ones((1, 3), np.float32)

STEP = agreement.STEP
"""Block size, pixels: the cross-view test works on a grid of STEP x STEP blocks."""

UNKNOWN = 0
HULL = 1
PERSON = 2
SHADOW = 3
"""Block verdicts: nothing said (no floor behind the block, no view to ask, or every
view that sees its floor point sees it differ); a block that differs weakly in front
of the other views' hull (:mod:`mocap.views.agreement`); a floor patch that some other
view sees empty; a floor patch darkened alone, as the other views see it too, away from
where the person stands (a shadow however dark)."""

RAY_HEIGHTS = (0.25, 0.4, 0.55, 0.7, 0.85, 1.0)
"""Heights (metres) at which a ``SHADOW`` candidate's ray is asked whether the other
views see something there (a thin dark limb the hull's coarse lattice misses)."""

DARKER = 127
"""In a view's differing blocks (:meth:`FloorTest.marks`): a block that differs by
darkening alone, none within the dilation differing in colour or brightening (255)."""


@dataclass(frozen=True)
class Verdict:
    """The other views' word on one view's darker pixels, for one frame.

    Attributes:
        blocks: (ceil(H / STEP), ceil(W / STEP)) uint8, UNKNOWN / HULL / PERSON.
        gain: the image's median brightness ratio to its background.
        spread: robust spread of the brightness ratio over the image.
    """

    blocks: np.ndarray
    gain: float
    spread: float


def _grid(cam: Camera) -> np.ndarray:
    """(h, w, 2) pixel centres of the camera's blocks."""
    w, h = cam.size
    gx, gy = np.meshgrid(np.arange(0, w, STEP) + (STEP - 1) / 2,
                         np.arange(0, h, STEP) + (STEP - 1) / 2)
    return np.stack([gx, gy], axis=-1)


def _small(image: np.ndarray) -> np.ndarray:
    """The image shrunk to its block grid (block means), float32 (+1 as the plates)."""
    return block_means(image, STEP).astype(np.float32) + 1.0


def _ratio(image: np.ndarray, plate: np.ndarray, inv_norm2: np.ndarray):
    """Brightness ratio and squared colour distortion of ``image`` against ``plate``
    (float32, the same shape), the test of :mod:`mocap.views.silhouette`."""
    dot = cv2.transform(cv2.multiply(image, plate), _ONES)
    alpha = cv2.multiply(dot, inv_norm2)
    return alpha, cv2.subtract(cv2.transform(cv2.multiply(image, image), _ONES),
                               cv2.multiply(dot, alpha))


class FloorTest:
    """The cross-view shadow test of a rig (see the module's docstring).

    Args:
        rig: the cameras; the floor is their world's ``z = 0``.
        plates: {camera: (H, W, 3) uint8 BGR} the empty scene; a camera node passes
            its own camera's only (it judges that view alone, from the others' blocks).
        margin: the least darkening (a share of the brightness) a block must show to
            differ; the image's own brightness spread raises it.
        chroma_k: a block differs in colour beyond ``chroma_k`` times the image's
            typical colour noise.
        reach: floor points farther than this (metres) from the rig's centre get no
            verdict (default: the farthest camera's distance).
        weak_chroma, weak_bright: a block differs weakly
            (:func:`~mocap.views.agreement.weak_blocks`) beyond these multiples of the
            blocks' median colour distortion and of their brightness ratio's spread;
            ``weak_chroma`` 0: no ``HULL`` verdicts.
        shadow_views: the other views that must see a block's floor point darkened
            alone for a ``SHADOW`` verdict (0, the default: none; the engine's
            ``EngineParams.shadow_verdicts`` asks for 2).
        footprint: metres, how far from the legs' hull of colour and from their hull
            of all differing blocks a floor point is where the person may stand (see
            the module's docstring).
    """

    STEEP = agreement.STEEP
    """Rays steeper than 60 degrees below the horizon (a top camera's) meet the floor
    beneath the person, which the others see hidden or in the person's shadow: no
    verdict there."""

    def __init__(self, rig: Rig, plates: Mapping[str, np.ndarray], margin: float = 0.03,
                 chroma_k: float = 3.0, reach: float | None = None, weak_chroma: float = 2.5,
                 weak_bright: float = 3.0, shadow_views: int = 0,
                 footprint: tuple[float, float] = (0.35, 0.25)) -> None:
        self.rig, self.margin, self.chroma_k = rig, margin, chroma_k
        self.weak = (weak_chroma, weak_bright)
        self.shadow_views, self.footprint = shadow_views, footprint
        self.votes = (agreement.HullVotes(rig, set(plates))
                      if weak_chroma > 0 or shadow_views > 0 else None)
        self.reach = reach if reach is not None else max(
            float(np.linalg.norm(c.center[:2])) for c in rig)
        self._plates, self._inv, self._sub = {}, {}, {}
        own = [cam for cam in rig if cam.name in plates]
        for cam in own:
            plate = np.asarray(plates[cam.name])
            p = _small(plate)
            self._plates[cam.name] = p
            self._inv[cam.name] = (1.0 / (p * p).sum(axis=2)).astype(np.float32)
            # every 7th pixel at full resolution, for the noise (block means hide it)
            q = plate[3::7, 3::7].astype(np.float32) + 1.0
            self._sub[cam.name] = (q, (1.0 / (q * q).sum(axis=2)).astype(np.float32))
        self._maps: dict[str, dict[str, tuple[np.ndarray, np.ndarray]]] = {}
        self._floor: dict[str, np.ndarray] = {}
        self._ground: dict[str, np.ndarray] = {}  # the floor behind a block, steep rays too
        self._cells: dict[str, np.ndarray] = {}  # per block, its floor point's raster cell
        # per view: the others' names and, per RAY_HEIGHTS and other view, the block each
        # of its blocks' rays passes in front of at that height (-1: not in that view)
        self._rays: dict[str, tuple[list[str], np.ndarray]] = {}
        for cam in own:
            grid = _grid(cam)
            d = cam._directions(grid.reshape(-1, 2))
            down = d[:, 2] < -1e-6
            lam = np.where(down, -cam.center[2] / np.where(down, d[:, 2], -1.0), np.nan)
            points = cam.center[None] + lam[:, None] * d
            ground = np.isfinite(lam) & (np.linalg.norm(points[:, :2], axis=1) <= self.reach)
            self._ground[cam.name] = ground.reshape(grid.shape[:2])  # (SHADOW verdicts)
            self._floor[cam.name] = (ground & (d[:, 2] > -self.STEEP)).reshape(grid.shape[:2])
            if self.votes is not None and shadow_views > 0:
                self._cells[cam.name] = self.votes.floor_cells(points[:, :2]).reshape(
                    grid.shape[:2])
                self._rays[cam.name] = self._ray_blocks(cam, d, down)
            self._maps[cam.name] = {}
            for other in rig:
                if other.name == cam.name:
                    continue
                q = (other.project(points) - (STEP - 1) / 2) / STEP  # into its block grid
                q = np.where(np.isfinite(q), q, -1.0).astype(np.float32)
                mx, my = (q[:, k].reshape(grid.shape[:2]).copy() for k in (0, 1))
                # fixed-point tables: remap's fast path (float ones cost ~20x as much)
                self._maps[cam.name][other.name] = cv2.convertMaps(
                    mx, my, cv2.CV_16SC2, nninterpolation=True)

    def _ray_blocks(self, cam: Camera, d: np.ndarray, down: np.ndarray
                    ) -> tuple[list[str], np.ndarray]:
        """For :attr:`_rays`: ``d`` (N, 3) the blocks' ray directions, ``down`` which of
        them point below the horizon."""
        others = [o for o in self.rig if o.name != cam.name]
        out = np.full((len(RAY_HEIGHTS), len(others), len(d)), -1, np.int32)
        for k, z in enumerate(RAY_HEIGHTS):
            lam = np.where(down & (cam.center[2] > z),
                           (z - cam.center[2]) / np.where(down, d[:, 2], -1.0), np.nan)
            points = cam.center[None] + lam[:, None] * d
            for j, other in enumerate(others):
                out[k, j] = agreement.block_index(other, points)
        return [o.name for o in others], out

    def _occupied(self, name: str, cand: np.ndarray, differs: Mapping[str, np.ndarray]
                  ) -> np.ndarray:
        """(K,) bool: whether the rays of ``name``'s blocks ``cand`` (flat indices) pass,
        at one of :data:`RAY_HEIGHTS`, a point that the other views that see it see
        differ (all but a share, as :class:`~mocap.views.agreement.HullVotes` counts;
        two at least)."""
        names, idx = self._rays[name]
        share, least = self.votes.share, 2
        votes = np.zeros((len(RAY_HEIGHTS), len(cand)), np.int16)
        seen = np.zeros_like(votes)
        for j, other in enumerate(names):
            if other not in differs:
                continue
            flat = agreement.undilated(differs[other]).reshape(-1)
            at = idx[:, j][:, cand]
            ok = at >= 0
            seen += ok
            votes += ok & (np.take(flat, np.maximum(at, 0)) > 0)
        need = np.maximum(least, seen - np.floor(share * seen + 1e-9))
        return np.any((votes >= need) & (seen >= least), axis=0)

    def __call__(self, images: Mapping[str, np.ndarray | None]) -> dict[str, Verdict]:
        """{camera: Verdict} for the cameras with an image in ``images``."""
        marks = {name: self.marks(name, image) for name, image in images.items()
                 if image is not None}
        differs = {name: m[0] for name, m in marks.items()}
        counts = self.votes.counts(differs) if self.votes is not None else None
        return {name: self.verdict(name, m, differs, counts) for name, m in marks.items()}

    def marks(self, name: str, image: np.ndarray) -> tuple:
        """One view's own half of the test: its blocks that differ from the background
        (uint8, 255 = differs, dilated by a shadow's soft edge), the frame's gain and
        its spread, and its blocks that differ weakly (uint8, or None where it gets no
        ``HULL`` verdicts). A camera node sends the first to the others (a few kB)."""
        small = _small(image)
        alpha, chroma2 = _ratio(small, self._plates[name], self._inv[name])
        a_sub, c_sub = _ratio(image[3::7, 3::7].astype(np.float32) + 1.0, *self._sub[name])
        gain = median(a_sub)
        spread = 1.4826 * median(np.abs(a_sub - gain))
        noise = median(c_sub)
        # (a block averages its pixels' noise, but not compression's blocky errors:
        # the thresholds of single pixels, the darkening's least margin halved)
        darker = alpha < gain * (1.0 - max(self.margin, 3.0 * spread))
        other = (chroma2 > self.chroma_k**2 * noise) | (alpha > gain * 1.25)
        d = other.astype(np.uint8) * 255
        if self.shadow_views > 0:  # darkened alone: DARKER, below 255 in the dilation
            d[darker & ~other] = DARKER
        else:
            d[darker] = 255
        weak = (agreement.weak_blocks(alpha, chroma2, gain, *self.weak)
                if self.votes is not None and self.weak[0] > 0 and self.votes.fills(name)
                else None)
        # (dilated: a shadow's soft edge)
        return cv2.dilate(d, np.ones((5, 5), np.uint8)), gain, spread, weak

    def verdict(self, name: str, marks: tuple, differs: Mapping[str, np.ndarray],
                counts: tuple | None = None) -> Verdict:
        """One view's verdict from its own :meth:`marks` and the other views' blocks
        (``differs``: camera -> blocks; a view missing there gives no word).
        ``counts``: :meth:`mocap.views.agreement.HullVotes.counts` of ``differs``, when
        already taken."""
        own, gain, spread, weak = marks
        floor = self._floor[name]
        contra = np.zeros(floor.shape, bool)
        darkened = np.zeros(floor.shape, np.uint8)  # other views that see it darkened alone
        for other, (mx, my) in self._maps[name].items():
            if other not in differs:
                continue
            seen = cv2.remap(differs[other], mx, my, cv2.INTER_NEAREST,
                             borderMode=cv2.BORDER_CONSTANT, borderValue=128)
            contra |= seen == 0
            if self.shadow_views > 0:
                darkened += seen == DARKER
        # only where this view itself differs: the rest is background to begin with
        blocks = np.where(floor & contra & (own > 0), np.uint8(PERSON), np.uint8(UNKNOWN))
        if self.votes is not None and (weak is not None or name in self._cells):
            if counts is None:
                counts = self.votes.counts(differs)
        if weak is not None and self.votes is not None:
            hull = self.votes.others_hull(name, differs, counts)
            if hull is not None:
                blocks[hull & (weak > 0) & (blocks == UNKNOWN)] = HULL
        if name in self._cells:
            # (a top camera's steep rays too: beneath the person the others' hull is in
            # front of its blocks, and the floor of the person's own shadow is theirs)
            shadow = (self._ground[name] & ~contra & (own == DARKER)
                      & (darkened >= self.shadow_views))
            hull = self.votes.others_hull(name, differs, counts, steep=True)
            if hull is not None:
                shadow &= ~hull
            if shadow.any():
                legs = self.votes.footprint(differs, self.footprint)
                cells = self._cells[name]
                shadow &= ~((cells >= 0) & np.take(legs, np.maximum(cells, 0)))
                cand = np.flatnonzero(shadow)
                if len(cand):
                    shadow.reshape(-1)[cand[self._occupied(name, cand, differs)]] = False
                blocks[shadow & (blocks == UNKNOWN)] = SHADOW
        return Verdict(blocks, gain, spread)
