"""What the engine hands out besides the pose: a frame's :class:`Diagnostics` (what it
saw and decided: the pictures and the recordings' diagnostics read them) and the hints
each view gets (:func:`rig_hints`: the previous pose projected into it, which a camera
node computes for its own camera exactly as the engine does).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mocap.model.pose import J as JI
from mocap.model.rig import Rig
from mocap.views.analyzer import SIDE_FEATURES, TOP_FEATURES, ViewRecord


@dataclass
class Diagnostics:
    """What the engine saw and decided in one frame.

    Attributes:
        records: per-camera 2D results.
        front, side: the cameras chosen for stereo.
        facing_deg: facing direction, degrees from world +X towards +Y.
        hand_mode: per hand, ``"front"``, ``"top+side"``, ``"top (hull)"`` (the top view
            alone, down to the silhouettes' hull) or ``"none"``, with the paper's rule.
        not_visible: landmark names that could not be estimated this frame.
        lost: tracking lost (person absent or features inconsistent); the engine
            re-initialises from the initial-pose assumption.
        ik: (4, 3) float64 elbows and knees by analytic IK (the baseline), world metres.
        views: landmark -> the cameras whose observations were used for it.
        timings: stage -> seconds.
        swapped: the pairs (``"hands"``, ``"feet"``) whose labels were swapped back
            this frame (their labels had contradicted the body for a while), and
            ``"facing"`` where the facing was turned to the feet's and the track
            started again (:attr:`~mocap.engine.params.EngineParams.facing_flip_frames`).
        head_above_hull: the head was found above a hull that lost its top, and the
            trunk went up to it (:func:`mocap.fusion.trunk.head_above_hull`).
        head_widened: the head found was on a section narrower than a head's and was
            replaced by the hull's head-wide top (``EngineParams.head_width``).
        skin_believed: the views whose skin blobs the hands used this frame
            (:class:`mocap.fusion.hands.SkinTrust`); None: every view's.
    """

    records: dict[str, ViewRecord] = field(default_factory=dict)
    front: tuple[str, ...] = ()
    side: str | None = None
    facing_deg: float = float("nan")
    hand_mode: dict[str, str] = field(default_factory=dict)
    not_visible: list[str] = field(default_factory=list)
    lost: bool = False
    swapped: list[str] = field(default_factory=list)
    head_above_hull: bool = False
    head_widened: bool = False
    skin_believed: tuple[str, ...] | None = None
    ik: np.ndarray = field(default_factory=lambda: np.full((4, 3), np.nan))
    views: dict[str, list[str]] = field(default_factory=dict)
    timings: dict[str, float] = field(default_factory=dict)


def rig_hints(rig: Rig, positions: np.ndarray) -> dict[str, dict]:
    """A pose's features projected into every view: {camera: {feature: (2,) pixel or
    None}}, the analysis hints (all views in one projection: what
    :func:`mocap.views.analyzer.view_hints` does camera by camera; a camera node takes
    its own camera's, to analyse exactly as the engine does)."""
    px = rig.project(positions[[JI[n] for n in SIDE_FEATURES]])  # (C, 5, 2)
    out = {}
    for cam, p in zip(rig, px, strict=True):
        names = TOP_FEATURES if cam.role == "top" else SIDE_FEATURES
        out[cam.name] = {n: q if np.all(np.isfinite(q)) else None
                         for n, q in zip(SIDE_FEATURES, p, strict=True) if n in names}
    return out
