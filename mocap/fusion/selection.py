"""3D fusion of the per-camera records (the paper's 3DPM): its geometry, as pure
functions.

The body's facing direction from the top view, the paper's view selection (front and
side cameras) and hand rule (distance of the top view's hand tip to the facing line).
The triangulation the engine uses -- a consensus over every view that reported a
feature, the paper's two-view stereo being its smallest case -- is
:mod:`mocap.fusion.consensus`; ``mocap.engine.engine`` says where each landmark comes from.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mocap.model.body import Body
from mocap.model.geometry import cross
from mocap.model.rig import Camera, Rig
from mocap.views.analyzer import ViewRecord

UP = np.array([0.0, 0.0, 1.0])


@dataclass
class ViewChoice:
    """Cameras chosen for stereo: ``front`` (two names), ``side`` (one name) and each side
    camera's dot product of (person -> camera) with the facing direction."""

    front: tuple[str, ...]
    side: str | None
    dots: dict[str, float] = field(default_factory=dict)


def horizontal(v: np.ndarray) -> np.ndarray:
    """(3,) -> unit vector of its horizontal part (NaN when vertical)."""
    h = np.array([v[0], v[1], 0.0])
    n = np.linalg.norm(h)
    return h / n if n > 1e-9 else np.full(3, np.nan)


def left_of(facing: np.ndarray) -> np.ndarray:
    """The subject's left, (3,) unit, for a horizontal facing direction (Z up)."""
    return horizontal(cross(UP, facing))


def select_views(rig: Rig, position: np.ndarray, facing: np.ndarray, available) -> ViewChoice:
    """The paper's view selection, made right for any rig.

    The paper takes the two cameras with the largest dot product of
    (person -> camera) and facing as the front cameras, and the smallest as the side
    camera. With every camera on one arc, a person facing away from the arc makes all
    dot products negative and "largest" picks the most lateral cameras; since a view
    of the back shows the same silhouette features, the front cameras here are the two
    with the largest *absolute* dot product, and the side camera the one nearest to
    perpendicular (smallest absolute dot product).

    Args:
        position: (3,) metres world, the person; facing: (3,) horizontal unit vector.
        available: names of side cameras that found the person this frame.
    """
    dots = {}
    for cam in rig.by_role("side"):
        if cam.name in available:
            dots[cam.name] = float(horizontal(cam.center - position) @ facing)
    order = sorted(dots, key=lambda n: -abs(dots[n]))
    side = min(dots, key=lambda n: abs(dots[n])) if len(dots) >= 3 else None
    front = tuple(n for n in order if n != side)[:2]
    return ViewChoice(front=front, side=side, dots=dots)


def ray_plane_z(cam: Camera, pixel: np.ndarray, z: float) -> np.ndarray:
    """Where the camera's ray through ``pixel`` (2,) meets the plane Z = z; (3,) metres."""
    o, d = cam.ray(np.asarray(pixel, dtype=np.float64)[None])
    o, d = o[0], d[0]
    if abs(d[2]) < 1e-9:
        return np.full(3, np.nan)
    return o + d * (z - o[2]) / d[2]


def facing_from_top(
    cam: Camera, rec: ViewRecord, z: float, previous: np.ndarray
) -> np.ndarray | None:
    """The body's facing direction (3,) horizontal unit, from the top view's principal
    axis: the normal of the shoulder line, with the sign nearest ``previous``
    (temporal continuity resolves the front/back ambiguity)."""
    if rec.axis is None or rec.core_centroid is None:
        return None
    c = rec.core_centroid
    a = ray_plane_z(cam, c, z)
    b = ray_plane_z(cam, c + 20.0 * rec.axis, z)
    shoulder_line = horizontal(b - a)
    if not np.all(np.isfinite(shoulder_line)):
        return None
    f = horizontal(cross(shoulder_line, UP))
    return f if f @ previous >= 0 else -f


def hand_to_facing_line(
    top: ViewRecord, hand_px: np.ndarray, facing_px: np.ndarray
) -> float:
    """Distance (pixels, top image) from a hand tip to the line through the region's
    centroid along the facing direction (the paper's hand rule)."""
    d = hand_px - top.centroid
    n = np.array([-facing_px[1], facing_px[0]])
    return float(abs(d @ n) / max(np.linalg.norm(n), 1e-9))


def shoulder_pixels(top_cam: Camera, body: Body, z: float) -> float:
    """The body's shoulder width in the top image at height ``z`` (pixels)."""
    depth = top_cam.to_camera(np.array([[0.0, 0.0, z]]))[0, 2]
    depth = abs(top_cam.center[2] - z) if depth <= 0 else depth
    return body.shoulder_width * top_cam.K[0, 0] / max(depth, 1e-3)


