"""The facing over a track: the feet's word (:class:`FeetFacing`, a thin stateful
tracker over :func:`mocap.fusion.legs.toe_facing`) and the facing filtered from frame
to frame (:class:`FacingTrack`).

The facing's sign comes from continuity (the hull's shoulder line and the top view's
axis say nothing of front and back). The shoes in the hull near the floor do: each
reaches further forward of the leg rising from it than behind. They give the facing
for the first frames of a track, where the paper takes the side cameras' arc (which a
rig all around the person does not have), and after that they may turn back a track
that has turned half round; with the filter they also weigh in every frame they speak.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from mocap.engine.params import EngineParams
from mocap.fusion import legs
from mocap.model.rig import Rig

STRICT = 0.0
"""The share of the silhouettes that may have lost a shoe when the feet are asked to
turn a track back (:func:`mocap.fusion.legs.toe_facing`'s ``miss_share``): none. On
the tuning kicks (varieties 1-32) the strict hull's shoes pointed more than 120
degrees off the body in 0 of 2304 answers, and the right way in 131 of their 132
answers in the frames where the track had turned round; the shoes of a hull that lets
one silhouette more rule a point out, in 7.8 % of 218 (white shoes on a light floor
seen by four cameras turned two tracks round). The first frames' facing takes those
too: there the alternative is the arc's guess."""

FROM_FEET, TURNED, SHOES = "from the feet", "turned back", "the shoes' word"
"""What :meth:`FeetFacing.step` may report: the first frames' facing taken from the
feet; a track turned half round turned back by them; with
:attr:`~mocap.engine.params.EngineParams.facing_track`, the strict hull's shoes'
direction, for :meth:`FacingTrack.signed`."""


class FeetFacing:
    """Per engine: whether the facing is still the arc's guess, since when, and for how
    many frames running the feet have pointed against it.

    Attributes:
        assumed: the facing is still the arc's guess (the first
            ``toe_facing_frames`` frames of a track, or of one after nobody was in view).
        since: the frame the guess was made in.
        against: frames running in which the feet pointed more than
            ``facing_flip_angle`` off the facing (each answer counting
            ``facing_check_every`` frames).
    """

    def __init__(self, params: EngineParams) -> None:
        self.params = params
        self.assumed, self.since, self.against = True, 0, 0

    def guess(self, frame: int) -> None:
        """The facing is the arc's guess again from ``frame`` (nobody was in view long
        enough to forget it)."""
        self.assumed, self.since, self.against = True, frame, 0

    def step(self, rig: Rig, names: Sequence[str], masks: Sequence[np.ndarray],
             mid_hip: np.ndarray, facing: np.ndarray, frame: int
             ) -> tuple[np.ndarray, str | None]:
        """The facing after the feet's word this frame, and what happened (None,
        :data:`FROM_FEET` or :data:`TURNED`; with ``facing_track``, :data:`SHOES` and
        the shoes' direction where they spoke and did not turn the track).

        While the facing is the arc's guess it becomes the feet's as soon as a shoe
        shows which way they point. After that, every ``facing_check_every`` frames,
        with the shoes of the strict hull only (:data:`STRICT`): where the feet have
        pointed more than ``facing_flip_angle`` off the facing for
        ``facing_flip_frames`` frames running, the facing becomes theirs (the caller
        starts the track again). Frames where no shoe tells leave the count as it is; a
        frame where the feet agree within a right angle clears it.

        Args:
            names, masks: the cameras that saw the person, and their silhouettes.
            mid_hip: (3,) finite, metres, where the feet are looked for around.
            facing: (3,) unit horizontal, the facing so far.
        """
        prm = self.params
        if self.assumed:
            if frame - self.since >= prm.toe_facing_frames:
                self.assumed = False
                return facing, None
            toes = legs.toe_facing(rig, names, masks, mid_hip)
            if toes is None:
                return facing, None
            self.assumed = False
            return toes, FROM_FEET
        if prm.facing_flip_frames <= 0 or frame % prm.facing_check_every:
            return facing, None
        toes = legs.toe_facing(rig, names, masks, mid_hip, miss_share=STRICT)
        if toes is None:
            return facing, None
        cos = float(toes @ facing)
        if cos > 0.0:
            self.against = 0
        elif cos <= np.cos(np.radians(prm.facing_flip_angle)):
            self.against += prm.facing_check_every
            if self.against >= prm.facing_flip_frames:
                self.against = 0
                return toes, TURNED
        return (toes, SHOES) if prm.facing_track else (facing, None)


@dataclass(frozen=True)
class TrackParams:
    """:class:`FacingTrack`'s model (angles in degrees, per frame at the rig's rate).

    Attributes:
        step: the facing's grid, degrees.
        max_rate, rate_step: the turning rates the track holds, degrees a frame.
        spread: how far the facing wanders in a frame beyond its rate (a normal's
            standard deviation, degrees).
        rate_change: the chance a frame that the rate moves a step up or down.
        rate_stop: the chance a frame that the turn stops.
        rate_damping: the rate kept from one frame to the next (a turn slows unless
            the shoulder line keeps saying it goes on).
        axis_kappa: how sharply a fully trusted shoulder line speaks (the von Mises
            concentration of its doubled angle, times its weight).
        axis_outlier: the floor of its likelihood (a line that is simply wrong).
        toes_kappa, toes_outlier: the same for the shoes' signed direction.
    """

    step: float = 5.0
    max_rate: float = 50.0
    rate_step: float = 10.0
    spread: float = 25.0
    rate_change: float = 0.15
    rate_stop: float = 0.02
    rate_damping: float = 0.85
    axis_kappa: float = 6.0
    axis_outlier: float = 0.01
    toes_kappa: float = 3.0
    toes_outlier: float = 0.3


class FacingTrack:
    """The facing as a distribution over directions and turning rates, filtered
    frame by frame (a discrete Bayes filter).

    The shoulder line (the hull's, or the top view's axis) gives the facing up to its
    sign, the shoes give it signed but seldom; a blend of the line into the last facing
    with the sign nearer it, as the paper's continuity has it, lags a fast turn (a
    dance's spin, 25-45 degrees a frame; a kick's turn), and once it lags past a right
    angle it takes the other sign and the track is turned round. Here each direction
    carries its own turning rate: a turn that the lines have followed goes on between
    them, a line with the wrong sign for a turning body is unlikely, and the shoes'
    word weighs against a track turned round in every frame that they speak.
    """

    def __init__(self, params: TrackParams = TrackParams()) -> None:
        p = self.params = params
        self.angles = np.arange(0.0, 360.0, p.step)
        self.rates = np.arange(-p.max_rate, p.max_rate + 1e-9, p.rate_step)
        self.shifts = np.rint(self.rates / p.step).astype(int)
        # predict's gather: row i of column j is row i - shifts[j] (np.roll's)
        self._rolled = ((np.arange(len(self.angles))[:, None] - self.shifts[None, :])
                        % len(self.angles), np.arange(len(self.rates))[None, :])
        half = int(np.ceil(3 * p.spread / p.step))
        k = np.arange(-half, half + 1) * p.step
        g = np.exp(-0.5 * (k / p.spread) ** 2)
        n = len(self.angles)
        kernel = np.zeros(n)
        for o, w in zip(range(-half, half + 1), g / g.sum(), strict=True):
            kernel[o % n] += w
        self._kernel_f = np.fft.rfft(kernel)
        m = len(self.rates)
        walk = np.eye(m) * (1 - 2 * p.rate_change)
        for j in range(m):
            walk[j, max(j - 1, 0)] += p.rate_change
            walk[j, min(j + 1, m - 1)] += p.rate_change
        zero = int(np.argmin(np.abs(self.rates)))
        walk = (1 - p.rate_stop) * walk
        walk[:, zero] += p.rate_stop
        damp = np.zeros((m, m))
        for j, r in enumerate(self.rates):
            x = (p.rate_damping * r - self.rates[0]) / p.rate_step
            lo = min(int(np.floor(x)), m - 2)
            f = x - lo
            damp[j, lo] += 1 - f
            damp[j, lo + 1] += f
        self._rate_move = walk @ damp
        self._zero = zero
        self.belief: np.ndarray | None = None

    def start(self, facing: np.ndarray, kappa: float = 20.0) -> None:
        """The track starts facing ``facing`` (3,) horizontal unit, not turning."""
        p = np.exp(kappa * (np.cos(np.radians(self.angles - _deg(facing))) - 1))
        self.belief = np.zeros((len(self.angles), len(self.rates)))
        self.belief[:, self._zero] = p / p.sum()

    def predict(self) -> None:
        """One frame on: each direction turns at its rate, spreads, and its rate
        drifts."""
        moved = self.belief[self._rolled]
        spread = np.fft.irfft(np.fft.rfft(moved, axis=0) * self._kernel_f[:, None],
                              n=len(self.angles), axis=0)
        self.belief = _normalised(np.clip(spread, 0.0, None) @ self._rate_move)

    def line(self, facing: np.ndarray, weight: float) -> None:
        """A facing up to its sign, ``facing`` (3,) horizontal, trusted ``weight`` in
        [0, 1] (0: says nothing)."""
        if weight <= 0:
            return
        p = self.params
        like = p.axis_outlier + np.exp(p.axis_kappa * weight * (
            np.cos(np.radians(2 * (self.angles - _deg(facing)))) - 1))
        self.belief = _normalised(self.belief * like[:, None])

    def signed(self, facing: np.ndarray) -> None:
        """A facing with its sign (the shoes'), ``facing`` (3,) horizontal."""
        p = self.params
        like = p.toes_outlier + np.exp(p.toes_kappa * (
            np.cos(np.radians(self.angles - _deg(facing))) - 1))
        self.belief = _normalised(self.belief * like[:, None])

    def facing(self) -> np.ndarray:
        """The most likely facing, (3,) horizontal unit: the circular mean of the
        directions within 30 degrees of the mode."""
        over = self.belief.sum(axis=1)
        i = int(np.argmax(over))
        near = (i + np.arange(-6, 7)) % len(self.angles)
        v = (over[near] * np.exp(1j * np.radians(self.angles[near]))).sum()
        a = np.angle(v)
        return np.array([np.cos(a), np.sin(a), 0.0])


def _deg(v: np.ndarray) -> float:
    return float(np.degrees(np.arctan2(v[1], v[0])))


def _normalised(b: np.ndarray) -> np.ndarray:
    s = b.sum()
    return b / s if s > 0 else np.full_like(b, 1.0 / b.size)
