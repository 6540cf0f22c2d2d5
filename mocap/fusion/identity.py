"""Left/right identity: a pair's labels (hands, feet) checked against the body, frame
after frame, and swapped back once they have contradicted it for a while.

The fusion labels each pair by its priors, sides and reach (:mod:`mocap.fusion.hands`,
:mod:`mocap.fusion.legs`); once it has swapped them (after a kick's arms cross), the
priors keep the swap. :func:`labels_contradicted` says whether one frame's labels
contradict the body; :class:`IdentityCheck` counts the frames running and swaps back.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def labels_contradicted(points: np.ndarray, roots: np.ndarray, left: np.ndarray,
                        reach: float, side_margin: float) -> str | None:
    """Whether a pair's labels (left, right) contradict the body, and how.

    Args:
        points: (2, 3) the pair (left first), metres; roots: (2, 3) their roots (the
            shoulders for the hands, the hips for the feet); left: (3,) unit, the
            body's left across its facing.
        reach: how far from its root a limb's end can be, metres.
        side_margin: how far past the body's midline each must lie, metres, for the
            sides to count.
    Returns:
        ``"reach"`` when each lies beyond its own root's reach and within the other's;
        ``"sides"`` when the left one lies right of the midline and the right one left,
        each by ``side_margin``, and each nearer the other's root; else None (also
        when either is unknown).
    """
    if not (np.all(np.isfinite(points)) and np.all(np.isfinite(roots))):
        return None
    d = np.linalg.norm(points[:, None] - roots[None], axis=2)  # [point, root]
    if d[0, 0] > reach and d[1, 1] > reach and d[0, 1] <= reach and d[1, 0] <= reach:
        return "reach"
    side = (points - roots.mean(axis=0)) @ left  # > 0: on the body's left
    if side[0] < -side_margin and side[1] > side_margin and d[0, 1] < d[0, 0] \
            and d[1, 0] < d[1, 1]:
        return "sides"
    return None


def sides_held(points: np.ndarray, roots: np.ndarray, left: np.ndarray,
               margin: float) -> int:
    """+1 when the pair (left, right) lies each on the other's side of the body's
    midline, by ``margin`` metres or more, -1 when each lies on its own side so, else 0
    (also when either is unknown). Arguments as for :func:`labels_contradicted`."""
    if not (np.all(np.isfinite(points)) and np.all(np.isfinite(roots))):
        return 0
    side = (points - roots.mean(axis=0)) @ left  # > 0: on the body's left
    if side[0] < -margin and side[1] > margin:
        return 1
    if side[0] > margin and side[1] < -margin:
        return -1
    return 0


class IdentityCheck:
    """Frames running each pair has contradicted the body, and the swap back.

    Args:
        frames: contradicted this many frames running out of reach (twice as many
            across the midline), a pair is swapped back; 0: never.
        wide: pair -> ``(margin, frames)``: such a pair whose frames each clearly on the
            other's side (:func:`sides_held` with ``margin``) outnumber, since the last
            swap, those each clearly on its own side by ``frames`` is swapped back too
            -- a dance's crossing steps put one foot across, not both, and break any
            run of frames.
    """

    def __init__(self, frames: int, wide: dict[str, tuple[float, int]] | None = None) -> None:
        self.frames = frames
        self.wide = dict(wide or {})
        self._running: dict[str, dict[str, int]] = {}
        self._held: dict[str, int] = {}

    def reset(self) -> None:
        self._running = {}
        self._held = {}

    def check(self, pair: str, points: np.ndarray, roots: np.ndarray, left: np.ndarray,
              reach: float, side_margin: float) -> bool:
        """Whether to swap ``pair``'s labels this frame (arguments as for
        :func:`labels_contradicted`); a swap starts the counts anew."""
        if self.frames <= 0:
            return False
        how = labels_contradicted(points, roots, left, reach, side_margin)
        running = self._running.get(pair, {})
        running = {k: running.get(k, 0) + 1 for k in ("reach", "sides") if k == how}
        swap = running.get("reach", 0) >= self.frames or \
            running.get("sides", 0) >= 2 * self.frames
        if pair in self.wide:
            margin, frames = self.wide[pair]
            held = max(0, self._held.get(pair, 0) + sides_held(points, roots, left, margin))
            swap = swap or held >= frames
            self._held[pair] = 0 if swap else held
        self._running[pair] = {} if swap else running
        return swap


def swap_labels(pos: np.ndarray, conf: np.ndarray, views: dict, names: Sequence[str],
                index: Sequence[int], also: Sequence[int] = ()) -> None:
    """Swap a pair's rows (``index``, and the pair ``also`` that goes with it) of
    ``pos`` and ``conf`` in place, and its cameras in ``views`` (landmark -> list)."""
    both = list(index) + list(also)
    swap = list(index[::-1]) + list(also[::-1])
    pos[both], conf[both] = pos[swap], conf[swap]
    got = [views.get(n) for n in names]
    for n, v in zip(names, got[::-1], strict=True):
        if v is None:
            views.pop(n, None)
        else:
            views[n] = v


class Sightings:
    """Each landmark's last sighting and the step it was making then, for the prior of
    one that comes back: a swinging foot lost as it passes the other (the two merge in
    the views) is sought where its step carries it, not where it was last seen, so
    that the foot standing still keeps its own label.

    Args:
        joints: how many landmarks.
    """

    def __init__(self, joints: int) -> None:
        self.position = np.full((joints, 3), np.nan)  # the last sighting, metres
        self.step = np.zeros((joints, 3))  # metres per frame at that sighting
        self.unseen = np.zeros(joints, dtype=int)  # frames since it

    def update(self, positions: np.ndarray) -> None:
        """After a frame: (J, 3) its landmarks, NaN where not found."""
        found = np.all(np.isfinite(positions), axis=1)
        known = found & np.all(np.isfinite(self.position), axis=1)
        self.step[known] = ((positions[known] - self.position[known])
                            / (self.unseen[known, None] + 1))
        self.step[found & ~known] = 0.0
        self.position[found] = positions[found]
        self.unseen[found] = 0
        self.unseen[~found] += 1

    def coast(self, j: int, reach: float) -> np.ndarray | None:
        """(3,) where landmark ``j`` would be this frame at its last step, at most
        ``reach`` metres from its last sighting; None when it was never seen."""
        if not np.all(np.isfinite(self.position[j])):
            return None
        move = self.step[j] * (self.unseen[j] + 1)
        n = float(np.linalg.norm(move))
        if n > reach:
            move = move * (reach / n)
        return self.position[j] + move
