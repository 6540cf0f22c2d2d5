"""The feet's word on the facing over a track (a thin stateful tracker over
:func:`mocap.fusion.legs.toe_facing`).

The facing's sign comes from continuity (the hull's shoulder line and the top view's
axis say nothing of front and back). The shoes in the hull near the floor do: each
reaches further forward of the leg rising from it than behind. They give the facing
for the first frames of a track, where the paper takes the side cameras' arc (which a
rig all around the person does not have), and after that they may turn back a track
that has turned half round.
"""

from __future__ import annotations

from collections.abc import Sequence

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

FROM_FEET, TURNED = "from the feet", "turned back"
"""What :meth:`FeetFacing.step` may report: the first frames' facing taken from the
feet; a track turned half round turned back by them."""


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
        :data:`FROM_FEET` or :data:`TURNED`).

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
            return facing, None
        if cos > np.cos(np.radians(prm.facing_flip_angle)):
            return facing, None
        self.against += prm.facing_check_every
        if self.against < prm.facing_flip_frames:
            return facing, None
        self.against = 0
        return toes, TURNED
