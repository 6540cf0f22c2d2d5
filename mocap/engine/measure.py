"""The person measures themself: a body from the first second of a take, in the
initial pose, with no body file and no girth.

What the silhouettes give without knowing the body is the top of the head: the engine
triangulates each side view's highest contour point, and in the initial pose (standing
straight, the paper's first frame) that is the standing height to a few millimetres
(``kickcap matrix --body measure``: within 20 mm for 14 of the 17 varieties measured;
the silhouettes of the other 7 lose the head even with the person's true body).
Every other length is the height's share in the anthropometric tables that
``configs/body.yaml`` follows (:meth:`mocap.model.body.Body.scaled`): a person's own
shares differ from those by a few percent, so a thigh may be 1-3 cm off while the
height is right. The engine's labelling and its limb steps expect the
body's lengths; the height matters most (a 1.89 m person tracked with the 1.70 m
default body had their hands taken for feet).

The engine tracks the hold frames once with a starting body (the default one), the
height is measured from those poses, and the hold is tracked again with the body
scaled to it (the first pass may mislabel what a wrong height misleads); the second
pass's height is the measurement. A head seen on too few of the hold's frames, or a
height no adult has, is refused with an error that says so.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass

import numpy as np

from mocap.errors import InputError
from mocap.model.body import Body
from mocap.model.pose import J, Pose

MEASURE = "measure"
"""What ``--body`` takes to measure the person (even where a body file is at hand)."""

HOLD_SECONDS = 1.0
"""The initial pose is held this long at the start of a take (the studio's
``initial_hold``; the paper's first frame): the frames measured."""

MIN_SHARE = 0.5
"""The head must be estimated on at least this share of the hold's frames."""

HEIGHTS = (1.2, 2.2)
"""Standing heights accepted, metres; outside them the measurement is refused."""

MAX_SPREAD = 0.03
"""Metres: a head top that wanders more than this (median absolute deviation) over
the hold was not a person standing still: refused."""


class MeasureError(InputError):
    """The body could not be measured from the frames given."""


@dataclass(frozen=True)
class Measurement:
    """A measured body.

    Attributes:
        body: the lengths (the starting body's proportions at the measured height).
        height: the measured standing height, metres.
        spread: median absolute deviation of the head top over the hold, metres.
        frames: the hold's frames with the head estimated (of ``of``).
        heights: the height measured by each pass, metres.
    """

    body: Body
    height: float
    spread: float
    frames: int
    of: int
    heights: tuple[float, ...]

    def header(self) -> dict:
        """What a recording's header says of it (``body``, ``body_measured``)."""
        return {"body": self.body.to_dict(),
                "body_measured": {"height": round(self.height, 4),
                                  "spread": round(self.spread, 4), "frames": self.frames,
                                  "of": self.of, "seconds": HOLD_SECONDS,
                                  "passes": [round(h, 4) for h in self.heights]}}

    def errors_mm(self, truth: Body) -> dict[str, float]:
        """Each measured length less ``truth``'s, millimetres (0.1)."""
        return {k: round(1000 * (v - getattr(truth, k)), 1)
                for k, v in self.body.to_dict().items()}


def height_from_poses(poses: Iterable[Pose], source: str = "the take") -> tuple[float, float,
                                                                                int, int]:
    """The standing height from poses of the initial pose: the median head-top height.

    Returns:
        (height m, spread m, frames with a head, frames).
    Raises:
        MeasureError: too few heads, a wandering head or an implausible height.
    """
    z = np.array([p.positions[J["head"], 2] for p in poses], dtype=np.float64)
    n = len(z)
    z = z[np.isfinite(z)]
    if n == 0 or len(z) < MIN_SHARE * n:
        raise MeasureError(
            f"{source}: the head was seen on {len(z)} of the first {n} frames (at least "
            f"{MIN_SHARE:.0%} expected, the person standing in the initial pose): give "
            "the body's lengths with --body body.yaml")
    height = float(np.median(z))
    spread = float(np.median(np.abs(z - height)))
    if spread > MAX_SPREAD:
        raise MeasureError(
            f"{source}: the head top moved {spread * 100:.1f} cm (median deviation) over the "
            f"first {HOLD_SECONDS:g} s; expected the person standing still in the initial "
            f"pose (at most {MAX_SPREAD * 100:.0f} cm): give --body body.yaml")
    if not HEIGHTS[0] <= height <= HEIGHTS[1]:
        raise MeasureError(
            f"{source}: measured a standing height of {height:.2f} m, expected "
            f"{HEIGHTS[0]}-{HEIGHTS[1]} m (is the whole person in the views, standing in "
            "the initial pose?): give --body body.yaml")
    return height, spread, len(z), n


def measure_body(track: Callable[[Body], Iterable[Pose]], start: Body | None = None,
                 passes: int = 2, source: str = "the take") -> Measurement:
    """Measure a body from the hold's frames.

    Args:
        track: ``body -> poses`` of the hold's frames, tracked from scratch with that
            body (e.g. a fresh :class:`~mocap.engine.engine.Engine` over the first
            :data:`HOLD_SECONDS` of frame sets: :func:`hold_tracker`).
        start: the first pass's body (default ``configs/body.yaml``), whose
            proportions the measured body keeps.
        passes: tracking passes; each after the first uses the last pass's height.
    """
    base = start or Body.default()
    body, heights = base, []
    for _ in range(max(1, passes)):
        height, spread, frames, n = height_from_poses(list(track(body)), source)
        heights.append(height)
        body = base.scaled(height, source=f"{source} (measured)")
    return Measurement(body, heights[-1], spread, frames, n, tuple(heights))


def hold_tracker(rig, backgrounds: Mapping[str, np.ndarray],
                 frame_sets: list[Mapping[str, np.ndarray | None]], params=None
                 ) -> Callable[[Body], list[Pose]]:
    """``track`` for :func:`measure_body`: a fresh engine with the given body over
    ``frame_sets`` (the hold's, already read), one frame set at a time in this process
    (``params`` otherwise as given)."""
    from dataclasses import replace

    from mocap.engine.engine import Engine
    from mocap.engine.params import EngineParams

    p = replace(params or EngineParams(), processes=1)

    def track(body: Body) -> list[Pose]:
        engine = Engine(rig, body, dict(backgrounds), p)
        try:
            return [engine.process(dict(f)) for f in frame_sets]
        finally:
            engine.close()

    return track
