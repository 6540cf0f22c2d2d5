"""Per-camera analysis: image -> a small record of 2D results (the paper's HPM and TPM).

Each camera's analysis is independent of the others, as the paper's modules ran one
PC per camera: it needs its own image, its background and, optionally, *hints* —
where the fusion step expects each feature in this view (the previous 3D pose
projected), which keeps labels consistent across views. Its output,
:class:`ViewRecord`, is small and plain so that it can cross a process boundary.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from mocap.contour import (
    Contour,
    circular_smooth,
    convex_sign,
    k_cosine,
    local_maxima,
    lv,
    trace_contour,
)
from mocap.silhouette import Background, SilhouetteParams, SilhouetteTracker
from mocap.top import principal_axis, remove_arms

SIDE_FEATURES = ("head", "l_hand", "r_hand", "l_foot", "r_foot")
TOP_FEATURES = ("l_hand", "r_hand")


@dataclass
class ViewRecord:
    """The 2D results of one camera for one frame. Pixels are distorted image pixels.

    Attributes:
        camera: camera name; role: ``"side"`` or ``"top"``.
        found: whether a person region was found.
        centroid: (2,) float64, region centroid G; start: (2,) float64, start point S.
        area: region area, pixels.
        maxima: (M, 2) float64, contour points at the Lv maxima (side) or curvature
            maxima (top).
        features: feature name -> (2,) float64 pixel, only for features seen.
        hidden: names of features looked for and not found on the contour.
        core_centroid, axis: top camera only: (2,) centroid of the region without arms
            and (2,) unit major-axis (shoulder-line) direction in the image.
        mask: (H, W) uint8 silhouette (kept for the fusion's silhouette tests and
            for pictures; it does not need to travel when fusion runs elsewhere).
        contour: (N, 2) float64 contour points (for pictures).
        core: (H, W) uint8 top camera's region without arms (for pictures), or None.
    """

    camera: str
    role: str
    found: bool = False
    centroid: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    start: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    area: float = 0.0
    maxima: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    features: dict[str, np.ndarray] = field(default_factory=dict)
    hidden: list[str] = field(default_factory=list)
    core_centroid: np.ndarray | None = None
    axis: np.ndarray | None = None
    mask: np.ndarray | None = None
    contour: np.ndarray | None = None
    core: np.ndarray | None = None
    timings: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class ContourParams:
    """Contour feature settings, as fractions of the contour length N.

    Attributes:
        smooth: Lv smoothing half-window.
        window: local-maximum half-window.
        prominence: Lv prominence, fraction of the maximum Lv.
        search: the paper's search range around the previous contour index.
        curvature_k: k of the top camera's k-cosine, fraction of N.
        hint_radius: how far (fraction of the region's height) a maximum may lie
            from a hint and still be that feature.
    """

    smooth: float = 0.004
    window: float = 0.04
    prominence: float = 0.03
    search: float = 0.12
    curvature_k: float = 0.025
    hint_radius: float = 0.22


def lv_maxima(contour: Contour, params: ContourParams) -> np.ndarray:
    """Indices of the Lv local maxima along the contour (the convex points)."""
    n = len(contour)
    values = circular_smooth(
        lv(contour.points, contour.start, contour.centroid), max(1, int(params.smooth * n))
    )
    idx = local_maxima(values, max(2, int(params.window * n)), params.prominence * values.max())
    k = max(2, int(0.01 * n))
    return idx[convex_sign(contour.points, k)[idx] > 0]


def curvature_maxima(contour: Contour, params: ContourParams, min_cos: float = 0.0):
    """Indices of sharp convex contour points (k-cosine maxima above ``min_cos``)."""
    n = len(contour)
    k = max(3, int(params.curvature_k * n))
    c = circular_smooth(k_cosine(contour.points, k), max(1, k // 3))
    idx = local_maxima(c, max(2, int(params.window * n)))
    idx = idx[(c[idx] > min_cos) & (convex_sign(contour.points, k)[idx] > 0)]
    return idx


class ViewAnalyzer:
    """One camera's analysis with its state across frames (background, previous indices).

    ``analyze(image, hints)`` returns a :class:`ViewRecord`. ``hints`` maps feature
    names to expected pixels (or None); without hints, features follow the previous
    frame's contour positions (the paper's tracking).
    """

    def __init__(
        self,
        camera: str,
        role: str,
        background: Background,
        silhouette_params: SilhouetteParams | None = None,
        contour_params: ContourParams | None = None,
    ) -> None:
        self.camera = camera
        self.role = role
        self.silhouettes = SilhouetteTracker(background, silhouette_params)
        self.params = contour_params or ContourParams()
        self.previous: dict[str, float] = {}  # feature -> contour position in [0, 1)

    def analyze(self, image: np.ndarray, hints: dict[str, np.ndarray] | None = None) -> ViewRecord:
        t0 = time.perf_counter()
        mask = self.silhouettes(image)
        rec = ViewRecord(camera=self.camera, role=self.role, mask=mask)
        t1 = time.perf_counter()
        contour = trace_contour(mask)
        t2 = time.perf_counter()
        rec.timings = {"silhouette": t1 - t0, "contour": t2 - t1}
        if contour is None or len(contour) < 40:
            self.previous = {}
            return rec
        rec.found = True
        rec.centroid, rec.start, rec.area = contour.centroid, contour.start, contour.area
        rec.contour = contour.points
        if self.role == "top":
            rec.core = remove_arms(mask)
            g, axis, _ = principal_axis(rec.core)
            if np.all(np.isfinite(g)):
                rec.core_centroid, rec.axis = g, axis
            idx = curvature_maxima(contour, self.params)
            names = TOP_FEATURES
        else:
            idx = lv_maxima(contour, self.params)
            names = SIDE_FEATURES
        rec.maxima = contour.points[idx]
        assigned = self._assign(contour, idx, names, hints or {})
        for name in names:
            if name in assigned:
                rec.features[name] = contour.points[assigned[name]].copy()
            elif (hints or {}).get(name) is not None or name in self.previous:
                rec.hidden.append(name)
        n = len(contour)
        self.previous = {k: v / n for k, v in assigned.items()}
        rec.timings["top" if self.role == "top" else "features"] = time.perf_counter() - t2
        return rec

    def _assign(self, contour: Contour, idx: np.ndarray, names, hints) -> dict[str, int]:
        """Label maxima: nearest to each hint, else near the previous contour position.

        Greedy on cost, each maximum used once. Cost: pixel distance to the hint
        (normalised by the region's height) plus contour-position distance to the
        previous frame's index (the paper's cue).
        """
        if len(idx) == 0:
            return {}
        n = len(contour)
        pts = contour.points[idx]
        height = max(np.ptp(contour.points[:, 1]), np.ptp(contour.points[:, 0]), 1.0)
        pos = idx / n
        pairs = []
        for name in names:
            hint = hints.get(name)
            prev = self.previous.get(name)
            has_hint = hint is not None and np.all(np.isfinite(hint))
            if not has_hint and prev is None:
                continue
            cost = np.zeros(len(idx))
            ok = np.ones(len(idx), bool)
            if has_hint:
                d = np.linalg.norm(pts - hint, axis=1) / height
                cost += d
                ok &= d < self.params.hint_radius
            if prev is not None:
                dpos = np.abs((pos - prev + 0.5) % 1.0 - 0.5)
                cost += 0.5 * dpos
                if not has_hint:
                    ok &= dpos < self.params.search
            for j in np.flatnonzero(ok):
                pairs.append((cost[j], name, int(j)))
        pairs.sort()
        out: dict[str, int] = {}
        used: set[int] = set()
        for _, name, j in pairs:
            if name in out or j in used:
                continue
            out[name] = int(idx[j])
            used.add(j)
        return out
