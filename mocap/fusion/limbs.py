"""Elbows and knees: the circle of possible joints (eqs. 4 and 5) and the searches on it.

With the root (shoulder or hip) R, the tip (hand tip or toe tip) H and the two segment
lengths l1 (root to joint) and l2 (joint to tip) known, the joint lies on a circle
around the axis A = H - R. Candidates on that circle are projected into every
silhouette; the paper keeps the arc whose candidates fall inside every silhouette and
takes its midpoint. Analytic inverse kinematics (a fixed bending direction) is kept
as the baseline.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from mocap.model.geometry import cross


@dataclass(frozen=True)
class LimbCircle:
    """The circle of possible joint positions.

    Attributes:
        center: (3,) float64 metres world, T_C.
        radius: metres, r (0 when the limb is straight).
        u, v: (3,) float64 unit vectors spanning the circle's plane (the paper's local
            Y and Z axes; v is world Z projected onto the plane).
        axis: (3,) float64 unit vector along A (local X).
    """

    center: np.ndarray
    radius: float
    u: np.ndarray
    v: np.ndarray
    axis: np.ndarray

    def points(self, angles: np.ndarray) -> np.ndarray:
        """(K,) angles in radians (0 = +v, i.e. up) -> (K, 3) world points."""
        a = np.asarray(angles, dtype=np.float64)[:, None]
        return self.center + self.radius * (np.cos(a) * self.v + np.sin(a) * self.u)

    def angle_of(self, point: np.ndarray) -> float:
        d = np.asarray(point) - self.center
        return float(np.arctan2(d @ self.u, d @ self.v))


def circle_radius(a: float, l1: float, l2: float) -> float:
    """The paper's eq. 4: radius of the joint circle for |A| = a, in metres.

    ``r = sqrt(4 a^2 (l1^2 + l2^2) + 4 l1^2 l2^2 - (l1^2 + l2^2 + a^2)^2) / (2 a)``;
    0 where the limb cannot reach (a >= l1 + l2) or folds past itself.
    """
    if a <= 0:
        return float(min(l1, l2))
    q = 4 * a * a * (l1 * l1 + l2 * l2) + 4 * l1 * l1 * l2 * l2 - (l1 * l1 + l2 * l2 + a * a) ** 2
    return float(np.sqrt(max(q, 0.0)) / (2 * a))


def limb_circle(root: np.ndarray, tip: np.ndarray, l1: float, l2: float) -> LimbCircle:
    """The joint circle for a root, a tip and the segment lengths (eqs. 4 and 5).

    ``T_C = root + A t``. The paper writes ``t = sqrt((l1^2 - r^2) / |A|^2)``, which
    loses the sign when the joint angle at the root is obtuse (l2^2 > l1^2 + |A|^2);
    the signed form ``t = (|A|^2 + l1^2 - l2^2) / (2 |A|^2)`` is used, equal otherwise.
    A tip farther than l1 + l2 gives the straight limb (r = 0) pointing at it.
    """
    root = np.asarray(root, dtype=np.float64)
    A = np.asarray(tip, dtype=np.float64) - root
    a = float(np.linalg.norm(A))
    axis = A / a if a > 1e-9 else np.array([0.0, 0.0, -1.0])
    if a >= l1 + l2:
        center, r = root + axis * l1, 0.0
    else:
        a_eff = max(a, abs(l1 - l2) + 1e-6)
        r = circle_radius(a_eff, l1, l2)
        t = (a_eff * a_eff + l1 * l1 - l2 * l2) / (2 * a_eff * a_eff)
        center = root + axis * a_eff * t
    z = np.array([0.0, 0.0, 1.0])
    v = z - (z @ axis) * axis
    if np.linalg.norm(v) < 1e-6:  # limb vertical: use world X instead
        x = np.array([1.0, 0.0, 0.0])
        v = x - (x @ axis) * axis
    v /= np.linalg.norm(v)
    u = cross(v, axis)
    return LimbCircle(center=center, radius=r, u=u, v=v, axis=axis)


def ik_joint(circle: LimbCircle, pole: np.ndarray) -> np.ndarray:
    """Analytic IK: the circle point nearest the pole direction (the bending preference).

    Args:
        pole: (3,) float64, world direction the joint bends towards.
    Returns:
        (3,) float64 joint position, metres world.
    """
    p = np.asarray(pole, dtype=np.float64)
    d = p - (p @ circle.axis) * circle.axis
    if np.linalg.norm(d) < 1e-9:
        d = circle.v
    return circle.center + circle.radius * d / np.linalg.norm(d)


class SilhouetteSet:
    """The silhouettes a frame's joint candidates are tested against.

    Args:
        rig: the rig. names: its cameras that have a silhouette this frame.
        masks: their (H, W) uint8 masks, same order.
        step: masks are examined at every ``step``-th pixel (speed).
    """

    def __init__(self, rig, names: Sequence[str], masks: Sequence[np.ndarray],
                 step: int = 2) -> None:
        self.rig = rig
        self.names = list(names)
        self.cameras = [rig[n] for n in names]
        small = [m[::step, ::step] for m in masks]
        self.step = step
        self._height, self._width = (np.array([[m.shape[k]] for m in small]).reshape(-1, 1)
                                     for k in (0, 1))  # (C, 1) each
        # every mask in one flat array (and a last 255: where a point finds no pixel),
        # looked up with one gather for all the cameras
        self._flat = np.concatenate([m.ravel() for m in small] + [np.full(1, 255, np.uint8)])
        sizes = (self._height * self._width).ravel()
        self._offset = np.concatenate([[0], np.cumsum(sizes)[:-1]]).reshape(-1, 1)

    def inside(self, points: np.ndarray) -> np.ndarray:
        """(K, 3) world points -> (C, K) bool, True where inside that silhouette.

        A point that projects outside an image counts as inside (no evidence against).
        """
        projected = self.rig.project(points, self.names) / self.step  # (C, K, 2)
        with np.errstate(invalid="ignore"):
            q = np.round(projected).astype(np.int64, copy=False)
        # all cameras' bounds at once (a NaN pixel is out: its x is not finite)
        x, y = q[..., 0], q[..., 1]
        ok = np.isfinite(projected[..., 0]) & (x >= 0) & (x < self._width) & (y >= 0) & \
            (y < self._height)
        at = np.where(ok, y * self._width + x + self._offset, len(self._flat) - 1)
        return self._flat[at] > 0


def _arc_midpoint(angles: np.ndarray, good: np.ndarray, around: float) -> float | None:
    """Midpoint angle of the run of consecutive ``good`` candidates nearest ``around``."""
    if not good.any():
        return None
    runs, start = [], None
    for i, g in enumerate(good):
        if g and start is None:
            start = i
        if not g and start is not None:
            runs.append((start, i - 1))
            start = None
    if start is not None:
        runs.append((start, len(good) - 1))

    def dist(run):
        lo, hi = angles[run[0]], angles[run[1]]
        return 0.0 if lo <= around <= hi else min(abs(lo - around), abs(hi - around))

    lo, hi = min(runs, key=dist)
    return 0.5 * (angles[lo] + angles[hi])


def search_arc_paper(
    circle: LimbCircle,
    previous: np.ndarray,
    silhouettes: SilhouetteSet,
    fallback: np.ndarray | None = None,
    half_range: float = np.pi,
    step: float = np.radians(5),
) -> tuple[np.ndarray, bool]:
    """The paper's search: candidates on the arc around the previous joint; keep those
    inside *every* silhouette (arc ab); the joint is that arc's midpoint.

    The paper limits the arc to a range around the previous joint (arc cd); a kick
    swings the knee farther than that in 1/15 s, so the whole circle is searched
    (``half_range = pi``) and the consistent arc *nearest* the previous joint taken.

    Returns:
        joint (3,) float64 metres world, and whether a consistent arc was found (if
        not: ``fallback``, e.g. the IK joint, or the previous joint's angle).
    """
    if circle.radius < 1e-4:
        return circle.center.copy(), True
    a0 = circle.angle_of(previous)
    angles = a0 + np.arange(-half_range, half_range + 1e-9, step)
    good = silhouettes.inside(circle.points(angles)).all(axis=0)
    mid = _arc_midpoint(angles, good, a0)
    if mid is None:
        if fallback is not None:
            return np.asarray(fallback, dtype=np.float64), False
        return circle.points(np.array([a0]))[0], False
    return circle.points(np.array([mid]))[0], True


def ankle_points(joints: np.ndarray, tip: np.ndarray, lower: float, foot: float,
                 facing: np.ndarray) -> np.ndarray:
    """(K, 3) ankles for knees ``joints`` (K, 3) and a toe tip ``tip`` (3,), metres: the
    point ``lower`` from the knee and ``foot`` from the tip, on the side of the knee-tip
    line away from ``facing`` (3,) (a foot points forward, its ankle behind its toes);
    on that line, ``lower`` from the knee, where the two lengths cannot meet."""
    u = tip - joints
    d = np.maximum(np.linalg.norm(u, axis=1, keepdims=True), 1e-9)
    u = u / d
    x = np.clip((d * d + lower * lower - foot * foot) / (2 * d), 0.0, lower)
    rho = np.sqrt(np.maximum(lower * lower - x * x, 0.0))
    f = np.asarray(facing, dtype=np.float64)
    back = -(f - (u @ f)[:, None] * u)
    n = np.linalg.norm(back, axis=1, keepdims=True)
    back = np.where(n > 1e-6, back / np.maximum(n, 1e-9), 0.0)
    return joints + x * u + rho * back


def search_bone_lines(
    circle: LimbCircle,
    root: np.ndarray,
    tip: np.ndarray,
    previous: np.ndarray | None,
    silhouettes: SilhouetteSet,
    step: float = np.radians(7.5),
    samples: int = 6,
    smoothness: float = 0.15,
    anchor: np.ndarray | None = None,
    anchor_weight: float = 0.2,
    others: Sequence[tuple[LimbCircle, float]] = (),
    others_step: float = np.radians(15.0),
    view_floor: float | None = None,
    views_below: float = 1.0,
    ankle: tuple[float, float, np.ndarray] | None = None,
    plateau: float | None = None,
) -> tuple[np.ndarray, float]:
    """The paper's future work: score each candidate over the whole circle by how much
    of its two bone lines (root-joint, joint-tip) lies inside the silhouettes, with a
    small preference for staying near the previous joint and a smaller one for the
    ``anchor`` (the analytic-IK joint: how elbows and knees usually bend), each losing
    its weight per half turn away; of the best, the middle of the plateau.

    ``others``: more circles about the same axis (a far segment of another length: a
    knee whose ankle bends), each with a cost taken off its candidates' totals, searched
    at ``others_step``; the best candidate over all the circles wins.

    A candidate scores the share of its bone samples inside every silhouette at once.
    With ``view_floor`` (a share), where no candidate's score reaches ``views_below``,
    they score instead the geometric mean over the views of each view's share, each
    floored at ``view_floor``: a view that loses the limb (an arm's sleeve the colour of
    the wall behind it) costs a candidate a factor instead of its score. (Always so, it
    puts an elbow held across the chest inside the chest, where every view holds it.)

    ``ankle``: ``(lower, foot, facing)``, a far segment that bends (a leg's: knee to
    toe tip): its bone line runs from the joint to an ankle ``lower`` metres from the
    joint and ``foot`` from the tip, behind the joint-tip line (away from ``facing``),
    then on to the tip (:func:`ankle_points`). The straight line from a knee to the toe
    tip passes centimetres in front of the shin, outside its silhouette.

    ``plateau``: the best candidate (its score less the preferences) is moved to the
    middle of the run of candidates round the circle about it that score within
    ``plateau`` of it (a thick limb's silhouettes hold its bone lines over a wide arc,
    and the preferences alone would take the arc's end nearest the previous or the IK
    joint); None: the best candidate as it is.

    Returns:
        joint (3,) float64 metres world and its score in [0, 1].
    """
    if circle.radius < 1e-4 and not others:
        return circle.center.copy(), 1.0
    circles = [(circle, 0.0, np.arange(-np.pi, np.pi, step))]
    if others:
        coarse = np.arange(-np.pi, np.pi, others_step)
        circles += [(c, cost, coarse) for c, cost in others]
    s = (np.arange(samples) + 0.5) / samples
    joints_of, pts = [], []  # per circle: joints (K, 3), their bone points (K, M, 3)
    for c, _, angles in circles:
        joints = c.points(angles) if c.radius >= 1e-4 else c.center[None].copy()
        upper = root + s[None, :, None] * (joints[:, None, :] - root)
        if ankle is None:
            lower = joints[:, None, :] + s[None, :, None] * (tip - joints[:, None, :])
        else:  # joint to ankle, then the foot's middle
            at = ankle_points(joints, tip, *ankle)
            shank = (np.arange(samples - 1) + 0.5) / (samples - 1)
            lower = np.concatenate([
                joints[:, None, :] + shank[None, :, None] * (at - joints)[:, None, :],
                (0.5 * (at + tip))[:, None, :]], axis=1)
        joints_of.append(joints)
        pts.append(np.concatenate([joints[:, None, :], upper, lower], axis=1))
    pts = np.concatenate(pts)
    m = pts.shape[1]
    held = silhouettes.inside(pts.reshape(-1, 3))  # (C, K * M)
    inside = held.all(axis=0).reshape(-1, m).mean(axis=1)
    if view_floor is not None and inside.max() < views_below:
        share = held.reshape(len(held), -1, m).mean(axis=2)  # (C, K)
        inside = np.exp(np.log(np.maximum(share, view_floor)).mean(axis=0))
    best_total, best = -np.inf, None
    at = 0
    for joints, (c, cost, angles) in zip(joints_of, circles, strict=True):
        score = inside[at : at + len(joints)]
        at += len(joints)
        if len(joints) == 1:  # a straight limb: its one joint
            total = score - cost
            if total[0] > best_total + 1e-9:
                best_total, best = total[0], (joints[0], float(score[0]))
            continue
        score = np.convolve(np.concatenate([score[-1:], score, score[:1]]), [0.25, 0.5, 0.25],
                            "valid")
        total = score - cost
        if previous is not None and np.all(np.isfinite(previous)):
            d = np.abs((angles - c.angle_of(previous) + np.pi) % (2 * np.pi) - np.pi)
            total = total - smoothness * d / np.pi
        if anchor is not None and anchor_weight > 0:
            d = np.abs((angles - c.angle_of(anchor) + np.pi) % (2 * np.pi) - np.pi)
            total = total - anchor_weight * d / np.pi
        if total.max() > best_total + 1e-9:
            top = np.flatnonzero(total >= total.max() - 1e-9)
            # midpoint of the best plateau (circular): take the median angle of the best
            j = top[len(top) // 2]
            if plateau is not None:
                j = plateau_middle(score, j, plateau)
            best_total, best = total.max(), (joints[j], float(score[j]))
    return best


def plateau_middle(score: np.ndarray, j: int, tol: float) -> int:
    """The index in the middle of the circular run of ``score`` (K,) about index ``j``
    whose scores are within ``tol`` of ``score[j]``; ``j`` itself where every score is
    (the whole circle: nothing to centre on)."""
    n = len(score)
    good = score >= score[j] - tol
    if good.all():
        return j
    lo = hi = j
    while good[(lo - 1) % n]:
        lo -= 1
    while good[(hi + 1) % n]:
        hi += 1
    return ((lo + hi) // 2) % n
