"""The trunk as pure functions: its facing, its axis and where it puts shoulders and hips.

Two ways to the trunk, both kept: the paper's (silhouette centroids for the pelvis, the
top view's arm-free core for the shoulders, the top view's principal axis for the
facing) and the visual hull's (:func:`mocap.fusion.hull.find_trunk`). Everything here is
metres, world frame, Z up.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import cv2
import numpy as np

from mocap.fusion import consensus, hull, selection
from mocap.fusion.hull import Trunk
from mocap.model.body import Body
from mocap.model.geometry import cross
from mocap.model.rig import Camera, Rig
from mocap.views.analyzer import ViewRecord

TRUNK_LANDMARKS = ("torso", "l_shoulder", "r_shoulder", "l_hip", "r_hip")


def blend_facing(current: np.ndarray, candidate: np.ndarray, weight: float) -> np.ndarray:
    """``current`` (3,) horizontal unit facing moved ``weight`` in [0, 1] of the way to
    ``candidate`` (3,), renormalised; ``current`` when the result is undefined."""
    blended = selection.horizontal(current + weight * (candidate - current))
    return blended if np.all(np.isfinite(blended)) else current


def mean_axis(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The mean of two sign-free horizontal unit axes (3,), by their doubled angles."""
    z = np.exp(2j * np.arctan2(a[1], a[0])) + np.exp(2j * np.arctan2(b[1], b[0]))
    t = 0.5 * np.angle(z)
    return np.array([np.cos(t), np.sin(t), 0.0])


def hull_line(fit: Trunk, flat_below: float, widths: bool = True, chest: bool = False
              ) -> tuple[np.ndarray, float] | None:
    """The facing across the hull's shoulder line, up to its sign ((3,) horizontal
    unit), and how far to trust it: not at all where the trunk is no flatter than
    ``flat_below``, fully from ``flat_below + 0.3``; None where the line is vertical.
    With ``widths``, the line is the mean of the hull's widest direction and
    :attr:`~mocap.fusion.hull.Trunk.widths_across` (where there is one); with
    ``chest`` too (:func:`chest_clear`), the chest's widths alone
    (:attr:`~mocap.fusion.hull.Trunk.chest_across`, where there is one)."""
    across = fit.across
    if widths and chest and fit.chest_across is not None:
        across = fit.chest_across
    elif widths and fit.widths_across is not None:
        across = mean_axis(selection.horizontal(across), fit.widths_across)
    f = selection.horizontal(cross(across, selection.UP))
    if not np.all(np.isfinite(f)):
        return None
    return f, float(np.clip((fit.flatness - flat_below) / 0.3, 0, 1))


def chest_clear(fit: Trunk, arms: np.ndarray | None, low: float, upright: float) -> bool:
    """Whether the chest's slices (from ``low`` metres over the trunk's centre) hold
    the trunk and the upper arms only, so that their widths alone give the shoulder
    line: the trunk's axis within ``upright`` (a cosine) of the vertical (a leaning
    trunk's horizontal slices stretch along its lean), and ``arms`` ((4, 3) both
    elbows and hands, last frame's) all found and below them (a punch's arm, a guard's
    fist or a balancing arm lies in them; arms hanging, as in a walk, do not, and
    there the whole upper trunk's slices, which hold the swinging forearms, turn
    with the arms' swing)."""
    if arms is None or not np.all(np.isfinite(arms)) or fit.up[2] < upright:
        return False
    return bool(np.all(arms[:, 2] < fit.centre[2] + low))


def top_line(top: Camera, rec: ViewRecord, body: Body, round_below: float
             ) -> tuple[np.ndarray, float] | None:
    """The paper's facing from the top view's principal axis, up to its sign, and how
    far to trust it, by the region's elongation (a rounder region, an arm across the
    chest that survives the opening, says less); None without an axis."""
    f = selection.facing_from_top(top, rec, body.shoulder_z, selection.UP)
    if f is None:
        return None
    return f, float(np.clip((rec.elongation - round_below) / 0.4, 0, 1))


def continued(current: np.ndarray, line: tuple[np.ndarray, float] | None) -> np.ndarray:
    """The paper's continuity: a facing known up to its sign, ``line`` ((3,), trust),
    with the sign nearer ``current``, blended into it by its trust; ``current`` where
    ``line`` is None."""
    if line is None:
        return current
    f, weight = line
    return blend_facing(current, f if f @ current >= 0 else -f, weight)


def head_reach(body: Body, mid_hip: np.ndarray, fit: Trunk | None, radius: float) -> tuple:
    """Where the head top may be, as :func:`mocap.fusion.consensus.consensus_point`'s ``reach``:
    within ``radius`` of the hull trunk's axis end (a trunk and a head above the
    torso), or without a hull a trunk and a head from the pelvis (a raised hand is not
    that far)."""
    if fit is not None:
        return fit.centre + fit.up * (body.shoulder_height + body.head_top_above_shoulders), \
            radius
    r = 2 * body.shoulder_height + body.head_top_above_shoulders
    return mid_hip, r + 0.15, max(0.2, r - 0.4)


def hull_trunk(fit: Trunk, body: Body, head: np.ndarray, from_head: float = 0.0,
               slack: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(mid_hip (3,), mid_shoulder (3,), upper trunk's unit direction (3,)) from the
    hull: the pelvis down the hull's axis; the spine bends, so the upper trunk points
    between the axis and the head when the head is known (measured: shoulders 10 mm
    nearer in punches).

    With ``from_head`` > 0 and the head known, the torso slides along the hull's axis
    (by at most ``from_head`` metres) to where the body's lengths put it below the head
    top, less ``slack``: the hull's centroid is where the hull's mass is, which a heavy
    chest, the upper arms beside it, a silhouette that lost the legs or a rig that
    carves the hull unevenly moves (on studio varieties 1-16, with a slack of 5 cm, the
    torso sat 34 mm high, the median over the frames, while the head top was within
    4 mm of its height on 15 of the 16 takes). The head top is
    ``head_top_above_shoulders`` from the mid-shoulder point whichever way the neck
    bends, so a head off the axis by ``off`` is ``sqrt(neck**2 - off**2)`` above it
    along the axis, not ``neck`` (in the studio's high kick, a curved spine puts the
    true head top up to 220 mm off the axis and 140 mm nearer along it than the plain
    sum of the lengths; the square root gives 130 mm there)."""
    centre, up = fit.centre, fit.up
    if np.all(np.isfinite(head)):
        if from_head > 0:
            d = head - centre
            along = float(d @ up)
            off = float(np.linalg.norm(d - along * up))
            neck = body.head_top_above_shoulders
            s = along - body.shoulder_height - np.sqrt(max(neck * neck - off * off, 0.0))
            s = np.sign(s) * max(abs(s) - slack, 0.0)
            centre = centre + up * float(np.clip(s, -from_head, from_head))
        to_head = head - centre
        upper = up + to_head / np.linalg.norm(to_head)
        up = upper / np.linalg.norm(upper)
    return centre - fit.up * body.shoulder_height, centre + up * body.shoulder_height, up


def paper_trunk(top: Camera | None, rec: ViewRecord | None, body: Body,
                mid_hip: np.ndarray, head: np.ndarray) -> tuple[np.ndarray, np.ndarray,
                                                                np.ndarray]:
    """The paper's trunk: (mid_hip, mid_shoulder, up unit vector), each (3,). The
    mid-hip from the silhouette centroids (``mid_hip``); the mid-shoulder on the top
    view's arm-free core ray at the shoulders' height below the head top."""
    up = selection.UP
    mid_sh = None
    if np.all(np.isfinite(head)) and rec is not None and rec.core_centroid is not None:
        mid_sh = selection.ray_plane_z(top, rec.core_centroid,
                                    head[2] - body.head_top_above_shoulders)
    if mid_sh is not None and not (np.all(np.isfinite(mid_sh)) and
                                   np.linalg.norm((mid_sh - head)[:2]) < 0.2):
        mid_sh = None  # the region is not head and shoulders (a leg kicked up)
    if mid_sh is not None:
        d = mid_sh - mid_hip
        if np.linalg.norm(d) > 0.2 and d[2] > 0:
            up = d / np.linalg.norm(d)
        return mid_sh - up * 2 * body.shoulder_height, mid_sh, up
    if np.all(np.isfinite(head)):
        d = head - mid_hip
        if np.linalg.norm(d) > 0.3 and d[2] > 0:
            up = d / np.linalg.norm(d)
    return mid_hip, mid_hip + up * 2 * body.shoulder_height, up


def place_trunk(mid_hip: np.ndarray, mid_sh: np.ndarray, up: np.ndarray,
                facing: np.ndarray, body: Body) -> dict[str, np.ndarray]:
    """The :data:`TRUNK_LANDMARKS` (3,) each: the shoulder and hip lines across the
    facing, square to ``up``, the body's widths apart."""
    left = selection.left_of(facing)
    left = left - (left @ up) * up
    left /= np.linalg.norm(left)
    return {
        "torso": 0.5 * (mid_hip + mid_sh),
        "l_shoulder": mid_sh + left * body.shoulder_width / 2,
        "r_shoulder": mid_sh - left * body.shoulder_width / 2,
        "l_hip": mid_hip + left * body.hip_width / 2,
        "r_hip": mid_hip - left * body.hip_width / 2,
    }


def head_above_hull(rig: Rig, records: Mapping[str, ViewRecord], cams: Sequence[str],
                    fit: Trunk, body: Body, threshold: float, z_range, above: float,
                    gap: float, lost_views: int, drop: float):
    """The head top where the hull lost its top: a head that at least three views agree
    on within ``above`` metres of the hull trunk's axis end (not ``head_radius``), more
    than ``gap`` above the hull's top, with at least ``lost_views`` of the views
    ``cams`` holding no silhouette pixel as high in their image as ``drop`` metres
    below it (:func:`lost_below`). A shirt before a wall of its colour is lost in
    half the views (tuning variety 12: four of eight), and with it the head and the
    arms; the hull's trunk is then the hips, 0.4 m low, and the head within reach of
    it is nothing or a shoulder. Arms raised over the head are in every view's
    silhouette: they are not taken for it. A :func:`find_head` result or None."""
    reach = head_reach(body, fit.centre, fit, above)
    r = find_head(rig, records, cams, None, threshold, reach, z_range)
    if r is None or len(r[2]) < 3:
        return None
    top_z = fit.top[2] if fit.top is not None else reach[0][2]
    if r[0][2] <= top_z + gap or lost_below(rig, records, cams, r[0], drop) < lost_views:
        return None
    return r


def _region_near(cells: np.ndarray, centre: tuple[int, int], within: int = 3):
    """The 8-connected region of ``cells`` (n, n) bool that holds ``centre`` (row,
    column), else the largest one with a cell within ``within`` cells of it: (n, n)
    bool, or None."""
    count, labels = cv2.connectedComponents(cells.view(np.uint8), connectivity=8)
    r, c = centre
    near = labels[max(0, r - within): r + within + 1, max(0, c - within): c + within + 1]
    near = near[near > 0]
    if count <= 1 or len(near) == 0:
        return None
    k = labels[r, c] if labels[r, c] > 0 else np.bincount(near).argmax()
    return labels == k


def head_section(rig: Rig, names: Sequence[str], masks: Sequence[np.ndarray],
                 top: np.ndarray, below: float = 0.1, half: float = 0.2, cell: float = 0.015,
                 misses: int = 0) -> float:
    """Square metres: the hull's cross-section ``below`` metres under a head top
    ``top`` (3,), the region of it under the top (:func:`_region_near`), 0 where there
    is none. A head there is as wide as a head (at 10 cm a section of 230-950 cm^2
    on the tuning varieties' dances, 236 at the least where the head was found within
    6 cm); a raised hand or forearm taken for it is a wrist's width, or the point
    lies above the hull altogether (0-162 cm^2 where the head was 15 cm or more
    off). ``misses``: silhouettes that may rule a point out and it still counts."""
    n = int(np.ceil(2 * half / cell)) | 1
    grid = hull.SliceGrid((float(top[0]), float(top[1])), n, cell, (float(top[2]) - below,))
    inside = hull.hull_misses(rig, names, masks, grid)[0] <= misses
    region = _region_near(inside, ((n - 1) // 2, (n - 1) // 2))
    return 0.0 if region is None else float(region.sum()) * cell * cell


def wide_head(rig: Rig, names: Sequence[str], masks: Sequence[np.ndarray],
              expected: np.ndarray, radius: float, least: float, near: np.ndarray | None = None,
              below: float = 0.1, misses: int = 0, cell: float = 0.02, step: float = 0.03,
              span: tuple[float, float] = (0.35, 0.25)) -> np.ndarray | None:
    """The head top found in the hull around ``expected`` (3,), the head top the
    trunk expects. In the hull's slices from ``span[0]`` below to ``span[1]`` above it,
    each region of at least ``least`` square metres whose centre lies within
    ``radius`` of ``expected`` (x, y) (a head's section; a hand or forearm raised
    beside or over the head is narrower) is followed up through the slices above
    while they hold hull points over it, at most ``below`` and a step; its top is half
    a step over the last such slice, at the centre of its points there. Of those tops,
    the one nearest ``near`` (the engine: the head it rejected; default ``expected``):
    both arms raised together over the head make a wide region too, above the head.
    (3,) or None where no slice holds such a region (the hull lost the head)."""
    n = int(np.ceil(2 * (radius + 0.1) / cell)) | 1
    zs = tuple(float(expected[2]) + np.arange(-span[0], span[1] + 1e-9, step))
    grid = hull.SliceGrid((float(expected[0]), float(expected[1])), n, cell, zs)
    slices = hull.hull_misses(rig, names, masks, grid) <= misses
    off = (n - 1) / 2.0
    grow = np.ones((3, 3), np.uint8)
    tops = []
    for k in range(len(zs)):
        count, labels, stats, centres = cv2.connectedComponentsWithStats(
            slices[k].view(np.uint8), connectivity=8)
        for r in range(1, count):
            if (stats[r, cv2.CC_STAT_AREA] * cell * cell < least
                    or np.hypot(*(centres[r] - off)) * cell > radius):
                continue
            top, last = labels == r, k
            over = cv2.dilate(top.view(np.uint8), grow) > 0
            for j in range(k + 1, min(len(zs), k + 2 + int(round(below / step)))):
                held = slices[j] & over
                if not held.any():
                    break
                top, last = held, j
                over = cv2.dilate(held.view(np.uint8), grow) > 0
            ys, xs = np.nonzero(top)
            xy = grid.to_world(np.stack([xs, ys], axis=1)).mean(axis=0)
            tops.append(np.array([xy[0], xy[1], zs[last] + step / 2]))
    if not tops:
        return None
    ref = np.asarray(expected if near is None or not np.all(np.isfinite(near)) else near)
    return min(tops, key=lambda p: float(np.linalg.norm(p - ref)))


def trunk_to_head(base: np.ndarray, head: np.ndarray, body: Body
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(mid_hip, mid_shoulder, upper trunk's unit direction), each (3,), on the line
    from ``base`` (3,) to the head top ``head`` (3,): the mid-shoulder point
    ``head_top_above_shoulders`` below the head along it, the pelvis two
    ``shoulder_height`` further. For a hull that lost its top
    (:func:`head_above_hull`), whose centre is the hips' and whose axis is theirs
    alone, so says nothing of the upper trunk's lean."""
    u = np.asarray(head, dtype=np.float64) - base
    u = u / np.linalg.norm(u)
    mid_sh = head - u * body.head_top_above_shoulders
    return mid_sh - u * (2 * body.shoulder_height), mid_sh, u


def lost_below(rig: Rig, records: Mapping[str, ViewRecord], cams: Sequence[str],
               point: np.ndarray, drop: float) -> int:
    """How many of the views ``cams`` have their silhouette's top row below where the
    point ``drop`` metres under ``point`` (3,) projects, inside the image: views that
    lost the person from there up. The top row is where the person's own region began
    (``own_top``) where regions stacked above it joined it, else the record's box's, or
    its mask's where the record came without a box (a camera node's,
    :mod:`app.nodes.wire`)."""
    low = np.asarray(point, dtype=np.float64) - np.array([0.0, 0.0, drop])
    rows = rig.project(low[None], list(cams))[:, 0, 1]
    n = 0
    for name, y in zip(cams, rows, strict=True):
        if not 0 <= y < rig[name].size[1]:  # (NaN: behind the camera)
            continue
        rec = records[name]
        if rec.own_top is not None:
            top = rec.own_top
        elif rec.box is not None:
            top = rec.box[1]
        elif rec.mask is not None and rec.mask.any():
            top = int(np.flatnonzero(rec.mask.any(axis=1))[0])
        else:
            continue
        if top > y:
            n += 1
    return n


def find_head(rig: Rig, records: Mapping[str, ViewRecord], cams: Sequence[str],
              prior: np.ndarray | None, threshold: float, reach, z_range):
    """The head top from its labelled feature in the views ``cams``; when fewer than
    three views agree on those labels, from all the views' Lv maxima (label-free)
    where more views agree. A :func:`mocap.fusion.consensus.consensus_point` result or None."""
    obs = {n: records[n].features["head"][None] for n in cams
           if "head" in records[n].features}
    r = consensus.consensus_point(rig, obs, threshold, prior, reach=reach, z_range=z_range)
    if r is None or len(r[2]) < 3:
        pool = {n: records[n].maxima for n in cams if len(records[n].maxima)}
        r2 = consensus.consensus_point(rig, pool, threshold, prior, reach=reach,
                                       z_range=z_range)
        if r2 is not None and (r is None or len(r2[2]) > len(r[2])):
            r = r2
    return r
