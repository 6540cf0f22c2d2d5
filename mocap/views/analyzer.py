"""Per-camera analysis: image -> a small record of 2D results (the paper's HPM and TPM).

Each camera's analysis is independent of the others, as the paper's modules ran one
PC per camera: it needs its own image, its background and, optionally, *hints* —
where the fusion step expects each feature in this view (the previous 3D pose
projected), which keeps labels consistent across views. Its output,
:class:`ViewRecord`, is small and plain so that it can cross a process boundary.
"""

from __future__ import annotations

import time
import zlib
from dataclasses import dataclass, field

import numpy as np

from mocap.views.colour import SkinParams, blob_ends, skin_blobs, skin_mask
from mocap.views.contour import (
    Contour,
    circular_smooth,
    convex_sign,
    k_cosine,
    local_maxima,
    lv,
    trace_contour,
)
from mocap.views.floor import Verdict
from mocap.views.silhouette import Background, SilhouetteParams, SilhouetteTracker
from mocap.views.top import OPEN_ITERATIONS, principal_axis, remove_arms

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
            and (2,) unit major-axis (shoulder-line) direction in the image;
            elongation: that region's major/minor axis ratio (1 = round: no direction).
        mask: (H, W) uint8 silhouette (kept for the fusion's silhouette tests and
            for pictures; it does not need to travel when fusion runs elsewhere).
        contour: (N, 2) float64 contour points (for pictures).
        colour_hands: (2K, 2) float64 both ends of each skin-coloured blob (hand-tip
            candidates): rows 2k and 2k + 1 are the ends of blob k.
        core: (H, W) uint8 top camera's region without arms (for pictures), or None.
        maxima_index: (M,) the maxima's indices into ``contour``.
        skin_blobs: between :meth:`ViewAnalyzer.segment` and :meth:`ViewAnalyzer.label`
            only: the skin blobs' outlines and long-axis ends (then None).
        box: ``(x0, y0, x1, y1)`` the silhouette's bounding box (x1, y1 exclusive),
            where a person was found.
        own_top: the image row where the person's own region began before regions
            stacked above or below it across a band joined it (the head and shoulders
            over a shirt the wall's colour lost), or None where none did
            (:class:`~mocap.views.silhouette.SilhouetteTracker`).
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
    elongation: float = float("nan")
    mask: np.ndarray | None = None
    contour: np.ndarray | None = None
    core: np.ndarray | None = None
    colour_hands: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    maxima_index: np.ndarray = field(default_factory=lambda: np.zeros(0, np.intp))
    skin_blobs: list | None = None
    box: tuple[int, int, int, int] | None = None
    own_top: int | None = None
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


def view_hints(camera, positions: np.ndarray) -> dict[str, np.ndarray | None]:
    """Where a pose's features fall in one view: the analysis hints.

    Args:
        camera: a :class:`mocap.model.rig.Camera`.
        positions: (14, 3) float64 pose, metres world (NaN rows allowed).
    Returns:
        feature name -> (2,) pixel, or None when unknown or behind the camera.
    """
    from mocap.model.pose import J

    names = TOP_FEATURES if camera.role == "top" else SIDE_FEATURES
    px = camera.project(positions[[J[n] for n in names]])
    return {n: px[i] if np.all(np.isfinite(px[i])) else None for i, n in enumerate(names)}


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
    frame's contour positions (the paper's tracking). The two halves can run apart:
    :meth:`segment` needs only the image (and keeps the silhouette tracker's state),
    :meth:`label` the hints (and keeps the features' contour positions); an analyzer
    built without a background only labels.
    """

    def __init__(
        self,
        camera: str,
        role: str,
        background: Background | None,
        silhouette_params: SilhouetteParams | None = None,
        contour_params: ContourParams | None = None,
    ) -> None:
        self.camera = camera
        self.role = role
        self.silhouettes = (SilhouetteTracker(background, silhouette_params)
                            if background is not None else None)
        self.params = contour_params or ContourParams()
        self.skin = SkinParams()
        self.previous: dict[str, float] = {}  # feature -> contour position in [0, 1)

    def analyze(self, image: np.ndarray, hints: dict[str, np.ndarray] | None = None,
                verdict: Verdict | None = None) -> ViewRecord:
        """The whole analysis of one image: :meth:`label` of :meth:`segment`."""
        return self.label(self.segment(image, verdict), hints)

    def segment(self, image: np.ndarray, verdict: Verdict | None = None,
                features: bool = True) -> ViewRecord:
        """The half of the analysis that needs no hints (so it can run ahead of the
        fusion): silhouette, contour, and (unless ``features`` is False: then
        :meth:`features` finishes it, in whichever process holds the image) its maxima,
        the top view's arm-free region and axis, the skin blobs. A record without
        features yet; :meth:`label` finishes it. ``verdict``: the other views' word on
        the darker pixels (:class:`~mocap.views.floor.FloorTest`), or None for the
        single-image test.
        """
        if self.silhouettes is None:
            raise RuntimeError(f"ViewAnalyzer '{self.camera}': built without a background, "
                               "it can only label records segmented elsewhere")
        t0 = time.perf_counter()
        mask = self.silhouettes(image, verdict)
        rec = ViewRecord(camera=self.camera, role=self.role, mask=mask)
        t1 = time.perf_counter()
        box = self.silhouettes.box
        contour = trace_contour(mask, box) if box is not None else None
        t2 = time.perf_counter()
        rec.timings = {"silhouette": t1 - t0, "contour": t2 - t1}
        if contour is None or len(contour) < 40:
            return rec
        rec.found = True
        rec.centroid, rec.start, rec.area = contour.centroid, contour.start, contour.area
        rec.contour, rec.box = contour.points, box
        rec.own_top = self.silhouettes.own_top
        return self.features(rec, image) if features else rec

    def features(self, rec: ViewRecord, image: np.ndarray) -> ViewRecord:
        """The rest of :meth:`segment` (still no hints) on its record, with the image
        it segmented: the contour's maxima, the top view's arm-free region and axis,
        the skin blobs. A record without a person is returned as it is."""
        if not rec.found:
            return rec
        t0 = time.perf_counter()
        contour = Contour(rec.contour, rec.centroid, rec.start, rec.area)
        mask, box = rec.mask, rec.box
        if self.role == "top":
            x0, y0, x1, y1 = box
            pad = 2 + OPEN_ITERATIONS
            x0, y0 = max(0, x0 - pad), max(0, y0 - pad)
            core = remove_arms(mask[y0 : y1 + pad, x0 : x1 + pad])
            rec.core = np.zeros_like(mask)
            rec.core[y0 : y0 + core.shape[0], x0 : x0 + core.shape[1]] = core
            g, axis, elongation = principal_axis(core)
            if np.all(np.isfinite(g)):
                rec.core_centroid, rec.axis = g + [x0, y0], axis
                rec.elongation = elongation
            idx = curvature_maxima(contour, self.params)
        else:
            idx = lv_maxima(contour, self.params)
        rec.maxima, rec.maxima_index = contour.points[idx], idx
        # skin-coloured blobs: a hand off the contour (in front of the body) shows by its
        # colour; a forearm's blob tells its hand end from its elbow end
        rec.skin_blobs = skin_blobs(skin_mask(image, mask, box, self.skin), self.skin, box)
        rec.timings[self.features_stage] = time.perf_counter() - t0
        return rec

    @property
    def features_stage(self) -> str:
        """The timing :meth:`features` records: ``"top"`` for a top camera, else
        ``"features"``."""
        return "top" if self.role == "top" else "features"

    def label(self, rec: ViewRecord, hints: dict[str, np.ndarray] | None = None) -> ViewRecord:
        """Finish a :meth:`segment` record: label the maxima as features (by the hints,
        else the previous frame's contour positions) and choose the skin blobs' hand
        ends away from the head. Updates the tracked positions; returns ``rec``."""
        if not rec.found:
            self.previous = {}
            return rec
        t0 = time.perf_counter()
        contour = Contour(rec.contour, rec.centroid, rec.start, rec.area)
        names = TOP_FEATURES if self.role == "top" else SIDE_FEATURES
        assigned = self._assign(contour, rec.maxima_index, names, hints or {})
        for name in names:
            if name in assigned:
                rec.features[name] = contour.points[assigned[name]].copy()
            elif (hints or {}).get(name) is not None or name in self.previous:
                rec.hidden.append(name)
        n = len(contour)
        self.previous = {k: v / n for k, v in assigned.items()}
        height = float(np.ptp(contour.points[:, 1]))
        rec.colour_hands = blob_ends(rec.skin_blobs, rec.features.get("head"), height,
                                     self.skin)
        rec.skin_blobs = None
        key = "top" if self.role == "top" else "features"
        rec.timings[key] = rec.timings.get(key, 0.0) + time.perf_counter() - t0
        return rec

    def _assign(self, contour: Contour, idx: np.ndarray, names, hints) -> dict[str, int]:
        """Label maxima: nearest to each hint, else near the previous contour position.

        Greedy on cost, each maximum used once. Cost: pixel distance to the hint
        (normalised by the region's height) plus contour-position distance to the
        previous frame's index (the paper's cue).
        """
        if len(idx) == 0:
            return {}
        if not self.previous and not any(h is not None for h in hints.values()):
            return initial_assignment(contour, idx) if self.role == "side" else {}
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
        # Re-acquisition (the paper re-finds a feature within a few frames of its
        # reappearing): a feature still unassigned takes the nearest free maximum in
        # the part of the region where such a feature can be, however far its hint.
        top, bottom = contour.points[:, 1].min(), contour.points[:, 1].max()
        rel = (pts[:, 1] - top) / max(bottom - top, 1.0)  # 0 = top of region, 1 = bottom
        zone = {"head": rel < 0.2, "l_foot": rel > 0.7, "r_foot": rel > 0.7}
        for name in names:
            hint = hints.get(name)
            if name in out or hint is None or not np.all(np.isfinite(hint)):
                continue
            allowed = zone.get(name, rel < 0.85) if self.role == "side" else np.ones(len(idx), bool)
            free = [j for j in range(len(idx)) if j not in used and allowed[j]]
            if free:
                j = min(free, key=lambda j: np.linalg.norm(pts[j] - hint))
                out[name] = int(idx[j])
                used.add(j)
        return out


def initial_assignment(contour: Contour, idx: np.ndarray) -> dict[str, int]:
    """The paper's frame-0 rule: the person stands in the initial pose (arms spread,
    legs apart) facing the cameras, so the features appear in a known order.

    The head is the maximum nearest the start point S (top of the region); the feet
    the two lowest of the rest, the hands the two others farthest from the centroid
    above the feet. Facing the camera, the subject's left is on the image's right.
    """
    pts = contour.points[idx]
    n = len(contour)
    out: dict[str, int] = {}
    pos = idx / n
    head = int(np.argmin(np.minimum(pos, 1.0 - pos)))
    out["head"] = int(idx[head])
    rest = [j for j in range(len(idx)) if j != head]
    g = contour.centroid
    feet = sorted(rest, key=lambda j: -pts[j, 1])[:2]
    feet = [j for j in feet if pts[j, 1] > g[1]]
    for j in feet:
        out["l_foot" if pts[j, 0] > g[0] else "r_foot"] = int(idx[j])
    others = [j for j in rest if j not in feet and pts[j, 1] < g[1] + 0.5 * (
        contour.points[:, 1].max() - g[1])]
    for j in sorted(others, key=lambda j: -abs(pts[j, 0] - g[0]))[:2]:
        name = "l_hand" if pts[j, 0] > g[0] else "r_hand"
        if name not in out:
            out[name] = int(idx[j])
    return out


_WIRE_ARRAYS = ("centroid", "start", "maxima", "core_centroid", "axis", "contour",
                "colour_hands")


def record_to_wire(rec: ViewRecord) -> tuple[dict, bytes]:
    """A record as a JSON-able header and one binary blob (for a socket).

    The blob holds the silhouette, 8 pixels to a byte (``np.packbits`` of ``mask > 0``:
    the mask is 0 or 255) and zlib-compressed (a VGA mask in about 1 kB), then each
    array of ``_WIRE_ARRAYS`` as little-endian float64; the header's ``blobs`` lists
    each part's name, offset, byte length and shape. (JSON text for a contour of a
    thousand points cost 0.5 ms a view, a PNG of the mask 2.8 ms.) The top camera's
    arm-free region is not sent (pictures only); everything the fusion uses is.
    """
    head = {"camera": rec.camera, "role": rec.role, "found": rec.found, "area": rec.area,
            "elongation": rec.elongation,
            "hidden": list(rec.hidden), "timings": dict(rec.timings),
            "own_top": rec.own_top,
            "features": {k: [float(x) for x in v] for k, v in rec.features.items()}}
    parts, blobs, offset = [], [], 0
    if rec.mask is not None:
        parts.append(zlib.compress(np.packbits(rec.mask > 0).tobytes(), 1))
        blobs.append({"name": "mask", "offset": 0, "length": len(parts[-1]),
                      "shape": list(rec.mask.shape)})
        offset = len(parts[-1])
    for name in _WIRE_ARRAYS:
        v = getattr(rec, name)
        if v is None:
            continue
        arr = np.ascontiguousarray(v, dtype="<f8")
        parts.append(arr.tobytes())
        blobs.append({"name": name, "offset": offset, "length": len(parts[-1]),
                      "shape": list(arr.shape)})
        offset += len(parts[-1])
    head["blobs"] = blobs
    return head, b"".join(parts)


def record_from_wire(head: dict, blob: bytes | None) -> ViewRecord:
    """Inverse of :func:`record_to_wire`; ValueError when the blob does not hold the
    parts the header lists."""
    rec = ViewRecord(camera=head["camera"], role=head["role"], found=bool(head["found"]),
                     area=float(head["area"]), hidden=list(head["hidden"]),
                     elongation=float("nan" if head.get("elongation") is None
                                      else head["elongation"]),
                     timings=dict(head["timings"]),
                     own_top=None if head.get("own_top") is None else int(head["own_top"]),
                     features={k: np.asarray(v, dtype=np.float64)
                               for k, v in head["features"].items()})
    data = memoryview(blob or b"")
    for part in head.get("blobs", []):
        name, shape = part["name"], tuple(int(n) for n in part["shape"])
        lo, hi = int(part["offset"]), int(part["offset"]) + int(part["length"])
        if hi > len(data) or (name != "mask" and name not in _WIRE_ARRAYS):
            raise ValueError(f"'blobs': part {name!r} ({lo}-{hi}) is not in the "
                             f"{len(data)} bytes sent")
        if name == "mask":
            bits = np.unpackbits(np.frombuffer(zlib.decompress(data[lo:hi]), np.uint8),
                                 count=int(np.prod(shape)))
            rec.mask = bits.reshape(shape) * np.uint8(255)
        else:
            setattr(rec, name, np.frombuffer(data[lo:hi], "<f8").astype(np.float64)
                    .reshape(shape))
    return rec
