"""The MediaPipe Pose peer: a generic learned baseline on every view, triangulated.

Per camera and frame, MediaPipe Pose 0.10.14 (the legacy ``mediapipe.solutions.pose``
API, ``model_complexity=1``, video mode with landmark smoothing; one estimator per
camera, so each keeps its own tracking) gives 33 landmarks in normalised image
coordinates with a visibility. The 15 that kickcap needs become pixels (``x * W``,
``y * H``); a view keeps a landmark when its visibility is over 0.5 and it lies inside
the image, and :meth:`mocap.model.Rig.triangulate` undistorts each view's pixels with
the camera's K and dist and runs the n-view DLT over the views kept (NaN with fewer
than two). A landmark's confidence is the mean visibility of the views used.

Left and right, before the DLT (:func:`resolve_left_right`, on by default): on the
studio's faceless actor MediaPipe often reads a front view as a back view and labels
that view's left limbs right (on the 4 s walk take, the three frontal cameras did so
in most frames), and a DLT over views that disagree puts both shoulders near the
spine. Per view, the ears', the arms' and the legs' labels are each swapped where that
makes the views agree best (every labelling triangulated, the one that reprojects best
kept), and the whole body's left is then set by its facing: the nose lies in front of
the ears (on that take 28 mm at the least), and the subject's left is ``up x facing``.
Without it (``resolve=False``, ``kickcap peer --as-labelled``) the per-view labels are
triangulated as MediaPipe gives them.

Onto kickcap's 14 landmarks (docs/design.md section 3; MediaPipe's LEFT_* is the
subject's left, as kickcap's ``l_*``):

=================  =====================================================================
kickcap            MediaPipe
=================  =====================================================================
shoulders, elbows  11/12, 13/14 (LEFT/RIGHT_SHOULDER, _ELBOW)
hands (tips)       19/20 (LEFT/RIGHT_INDEX: the index finger's landmark)
hips, knees        23/24, 25/26
feet (toe tips)    31/32 (LEFT/RIGHT_FOOT_INDEX)
head (the top)     an approximation, MediaPipe has no crown: the ears' (7, 8) midpoint
                   raised by :data:`HEAD_ABOVE_EARS` in world Z; with an ear missing,
                   the mean of the nose (0) and the ear that is there
torso              the midpoint of the mid-hip and mid-shoulder points
=================  =====================================================================

MediaPipe is an optional extra (``pip install -e '.[peers]'``), imported only when an
estimator is made; without it :class:`PeerError` says how to install it.
"""

from __future__ import annotations

import itertools
import os
import time
import warnings
from collections.abc import Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import cv2
import numpy as np

from mocap.errors import InputError
from mocap.model import JOINTS, Pose, PoseWriter, Rig

MEDIAPIPE_VERSION = "0.10.14"
"""The version the ``peers`` extra pins and the peer's figures were measured with."""
MIN_VISIBILITY = 0.5
"""A view's landmark is used when its MediaPipe visibility is over this."""
HEAD_ABOVE_EARS = 0.12
"""Metres from the ears' midpoint straight up (world Z) to the head top: an adult's
ear-to-vertex height, with the head's tilt ignored."""

NOSE, LEFT_EAR, RIGHT_EAR = 0, 7, 8
DIRECT = {
    "l_shoulder": 11, "r_shoulder": 12, "l_elbow": 13, "r_elbow": 14,
    "l_hand": 19, "r_hand": 20, "l_hip": 23, "r_hip": 24,
    "l_knee": 25, "r_knee": 26, "l_foot": 31, "r_foot": 32,
}
"""kickcap landmark -> the MediaPipe landmark taken for it as it is."""
USED: tuple[int, ...] = (NOSE, LEFT_EAR, RIGHT_EAR, *DIRECT.values())
"""The MediaPipe landmarks read, in this order: row ``m`` of every (M, ...) array
below is MediaPipe landmark ``USED[m]``."""
ROW = {mp_index: m for m, mp_index in enumerate(USED)}
GROUPS: tuple[tuple[tuple[int, int], ...], ...] = (
    ((LEFT_EAR, RIGHT_EAR),),
    ((11, 12), (13, 14), (19, 20)),
    ((23, 24), (25, 26), (31, 32)),
)
"""(left, right) MediaPipe landmark pairs whose labels a view swaps together: the ears,
the arms, the legs; each group's first pair (the ears, shoulders, hips) sets its side."""
FLIP_CAP_PX = 40.0
"""Pixels: the most one view's landmark adds to a labelling's reprojection error (a
landmark MediaPipe misplaced in a view counts the same for every labelling)."""

_INSTALL = "the peer needs MediaPipe: pip install -e '.[peers]'"


def source_for(version: str = MEDIAPIPE_VERSION) -> str:
    """The recording header's ``source``: which MediaPipe made it, and how."""
    return f"mediapipe-pose {version} (legacy solutions, complexity 1, per view + DLT)"


class PeerError(InputError):
    """A peer that cannot run here (its optional package is missing)."""


def import_mediapipe():
    """The ``mediapipe`` module, or :class:`PeerError` saying how to install it."""
    try:
        import mediapipe
    except ImportError as err:
        raise PeerError(f"{_INSTALL} ({err})") from err
    # MediaPipe's own call of a deprecated protobuf API warns on every run: not ours to fix
    warnings.filterwarnings("ignore", message=r"SymbolDatabase\.GetPrototype\(\) is deprecated",
                            category=UserWarning)
    return mediapipe


def landmark_pixels(landmarks, size: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """One view's MediaPipe result -> the :data:`USED` landmarks in pixels.

    Args:
        landmarks: a ``NormalizedLandmarkList`` (``results.pose_landmarks``: 33
            landmarks, x and y normalised by the image's width and height), or None
            when MediaPipe found no person.
        size: the image's (width, height) in pixels.
    Returns:
        pixels (M, 2) float64 distorted image pixels (x right, y down), NaN when no
        person; visibility (M,) float64 in [0, 1], 0 when no person.
    """
    m = len(USED)
    if landmarks is None:
        return np.full((m, 2), np.nan), np.zeros(m)
    w, h = size
    lms = landmarks.landmark
    out = np.array([(lms[i].x * w, lms[i].y * h, lms[i].visibility) for i in USED],
                   dtype=np.float64)
    return out[:, :2], np.clip(out[:, 2], 0.0, 1.0)


def usable(pixels: np.ndarray, visibility: np.ndarray, sizes: np.ndarray,
           min_visibility: float = MIN_VISIBILITY) -> np.ndarray:
    """Which views' landmarks to triangulate: visible enough and inside the image.

    Args:
        pixels: (C, M, 2) float64 distorted pixels, NaN = none.
        visibility: (C, M) float64 in [0, 1].
        sizes: (C, 2) the images' (width, height), pixels.
        min_visibility: kept when the visibility is over this.
    Returns:
        (C, M) bool.
    """
    wh = np.asarray(sizes, dtype=np.float64)[:, None, :]
    with np.errstate(invalid="ignore"):
        inside = np.all((pixels >= 0.0) & (pixels <= wh - 1.0), axis=2)
    return inside & (np.asarray(visibility) > min_visibility)


def triangulate_landmarks(rig: Rig, pixels: np.ndarray, visibility: np.ndarray,
                          min_visibility: float = MIN_VISIBILITY
                          ) -> tuple[np.ndarray, np.ndarray]:
    """Per-view 2D landmarks -> 3D points, by DLT over the views kept.

    Args:
        rig: the cameras; rows of ``pixels`` follow its order.
        pixels: (C, N, 2) float64 distorted image pixels, one row per camera.
        visibility: (C, N) float64 in [0, 1].
        min_visibility: a view is used for a point when its visibility is over this
            and the pixel is inside that camera's image.
    Returns:
        points (N, 3) float64 metres, world frame, NaN where fewer than two views were
        kept; confidence (N,) float64, the mean visibility of the views used, 0 for NaN.
    """
    px = np.asarray(pixels, dtype=np.float64)
    vis = np.asarray(visibility, dtype=np.float64)
    keep = usable(px, vis, np.array([c.size for c in rig]), min_visibility)
    points, _ = rig.triangulate(np.where(keep[..., None], px, np.nan))
    n_used = keep.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        conf = np.where(keep, vis, 0.0).sum(axis=0) / n_used
    known = np.all(np.isfinite(points), axis=1)
    return points, np.where(known, conf, 0.0)


def _combinations(c: int) -> np.ndarray:
    """(2**(c-1), c) bool: every set of views to swap, view 0 never (swapping every view
    at once agrees exactly as well: the body's side is set by the facing instead)."""
    k = np.arange(2 ** (c - 1))[:, None]
    return np.hstack([np.zeros((len(k), 1), bool), ((k >> np.arange(c - 1)) & 1) == 1])


def swap_labels(pixels: np.ndarray, visibility: np.ndarray, views: np.ndarray,
                pairs: Sequence[tuple[int, int]]) -> tuple[np.ndarray, np.ndarray]:
    """Copies of ``pixels`` (C, M, 2) and ``visibility`` (C, M) with the left and right
    landmarks of ``pairs`` (MediaPipe indices) exchanged in the views where ``views``
    (C,) bool is set."""
    px, vis = pixels.copy(), visibility.copy()
    for a, b in pairs:
        ra, rb = ROW[a], ROW[b]
        px[views, ra], px[views, rb] = pixels[views, rb], pixels[views, ra]
        vis[views, ra], vis[views, rb] = visibility[views, rb], visibility[views, ra]
    return px, vis


def agreeing_swaps(rig: Rig, pixels: np.ndarray, visibility: np.ndarray,
                   pairs: Sequence[tuple[int, int]], min_visibility: float = MIN_VISIBILITY,
                   cap_px: float = FLIP_CAP_PX) -> np.ndarray:
    """The views whose labels of ``pairs`` to swap so that every view agrees.

    Every set of swaps (view 0 kept) is triangulated by DLT; the set whose points
    reproject nearest what the views saw (each observation's squared error capped at
    ``cap_px`` squared, a point left untriangulated costing the cap) wins. Of it and its
    complement (which agrees as well) the one that swaps fewer views is returned.

    Args:
        rig: the cameras; rows of ``pixels`` follow its order.
        pixels: (C, M, 2) float64 distorted pixels, columns in :data:`USED` order.
        visibility: (C, M) float64 in [0, 1].
        pairs: (left, right) MediaPipe landmark indices swapped together.
    Returns:
        (C,) bool: the views to swap.
    """
    c = len(rig)
    cols = np.array([ROW[i] for pair in pairs for i in pair])
    swapped = np.array([ROW[i] for pair in pairs for i in pair[::-1]])
    combos = _combinations(c)  # (K, C)
    k, g = len(combos), len(cols)
    pick = np.where(combos[:, :, None], swapped, cols)  # (K, C, G) column per view
    view = np.arange(c)[None, :, None]
    px = pixels[view, pick].transpose(1, 0, 2, 3).reshape(c, k * g, 2)
    vis = visibility[view, pick].transpose(1, 0, 2).reshape(c, k * g)
    keep = usable(px, vis, np.array([cam.size for cam in rig]), min_visibility)
    points, _ = rig.triangulate(np.where(keep[..., None], px, np.nan))
    d2 = np.nan_to_num(np.sum((rig.project(points) - px) ** 2, axis=2), nan=cap_px**2)
    cost = np.where(keep, np.minimum(d2, cap_px**2), 0.0).reshape(c, k, g).sum(axis=(0, 2))
    seen = keep[:, :g].any(axis=1)  # views that saw any of the group
    cost += 1e-9 * (combos & seen).sum(axis=1)  # among equals, the fewest swaps
    best = combos[np.argmin(cost)]
    return ~best if (best & seen).sum() > seen.sum() / 2 else best


def facing(points: np.ndarray) -> np.ndarray:
    """(3,) horizontal unit vector, world frame: from the ears' midpoint to the nose;
    NaN when either is unknown or they lie within 1 cm of one another horizontally.

    Args:
        points: (M, 3) float64 metres, world frame, rows in :data:`USED` order.
    """
    f = points[ROW[NOSE]] - 0.5 * (points[ROW[LEFT_EAR]] + points[ROW[RIGHT_EAR]])
    f = np.array([f[0], f[1], 0.0])
    n = np.linalg.norm(f)
    return f / n if np.isfinite(n) and n > 0.01 else np.full(3, np.nan)


def resolve_left_right(rig: Rig, pixels: np.ndarray, visibility: np.ndarray,
                       min_visibility: float = MIN_VISIBILITY
                       ) -> tuple[np.ndarray, np.ndarray]:
    """Per-view left/right labels made to agree, and the body's left set by its facing.

    For each of :data:`GROUPS`, the views' labels are swapped by
    :func:`agreeing_swaps`; then, with the facing known (:func:`facing`), a group whose
    first pair has its left member on the subject's right (``(L - R) . (up x facing)
    < 0``) is swapped in every view. With the facing unknown, the majority of views'
    labelling stands.

    Args:
        rig: the cameras; rows follow its order.
        pixels: (C, M, 2) float64 distorted pixels, columns in :data:`USED` order.
        visibility: (C, M) float64 in [0, 1].
    Returns:
        pixels (C, M, 2) and visibility (C, M), relabelled copies.
    """
    px, vis = np.asarray(pixels, dtype=np.float64), np.asarray(visibility, dtype=np.float64)
    for pairs in GROUPS:
        px, vis = swap_labels(px, vis, agreeing_swaps(rig, px, vis, pairs, min_visibility),
                              pairs)
    points, _ = triangulate_landmarks(rig, px, vis, min_visibility)
    f = facing(points)
    if np.all(np.isfinite(f)):
        left = np.cross([0.0, 0.0, 1.0], f)
        every = np.ones(len(rig), dtype=bool)
        for pairs in GROUPS:
            a, b = pairs[0]
            if float((points[ROW[a]] - points[ROW[b]]) @ left) < 0.0:  # NaN: as it is
                px, vis = swap_labels(px, vis, every, pairs)
    return px, vis


def _mean(points: np.ndarray, conf: np.ndarray, rows: Sequence[int]
          ) -> tuple[np.ndarray, float]:
    """The mean of ``points[rows]`` and of their confidences; NaN, 0 if any is unknown."""
    p = points[list(rows)]
    if not np.all(np.isfinite(p)):
        return np.full(3, np.nan), 0.0
    return p.mean(axis=0), float(np.mean(conf[list(rows)]))


def to_pose(points: np.ndarray, confidence: np.ndarray, frame: int = 0,
            t: float = 0.0) -> Pose:
    """Triangulated MediaPipe landmarks -> kickcap's 14 (the table in the module doc).

    Args:
        points: (M, 3) float64 metres, world frame, rows in :data:`USED` order; NaN =
            not triangulated.
        confidence: (M,) float64 in [0, 1].
        frame, t: the frame's index and time (seconds).
    Returns:
        a :class:`~mocap.model.Pose`; NaN (confidence 0) where its landmarks are missing.
    """
    pos = np.full((len(JOINTS), 3), np.nan)
    conf = np.zeros(len(JOINTS))
    for j, name in enumerate(JOINTS):
        if name in DIRECT:
            pos[j], conf[j] = _mean(points, confidence, [ROW[DIRECT[name]]])
    ears = [ROW[LEFT_EAR], ROW[RIGHT_EAR]]
    centre, c = _mean(points, confidence, ears)
    if not np.all(np.isfinite(centre)):
        seen = [r for r in ears if np.all(np.isfinite(points[r]))]
        if seen:  # one ear: halfway to the nose lies nearer the head's centre
            centre, c = _mean(points, confidence, [*seen, ROW[NOSE]])
    head = JOINTS.index("head")
    pos[head], conf[head] = centre + [0.0, 0.0, HEAD_ABOVE_EARS], c
    trunk = [JOINTS.index(n) for n in ("l_shoulder", "r_shoulder", "l_hip", "r_hip")]
    torso = JOINTS.index("torso")
    pos[torso], conf[torso] = _mean(pos, conf, trunk)
    return Pose(positions=pos, confidence=conf, t=t, frame=frame)


class MediaPipePose:
    """One MediaPipe Pose estimator per camera of a rig, each tracking its own view.

    Use as a context manager (it holds six MediaPipe graphs)::

        with MediaPipePose(take.rig) as peer:
            pose = peer.pose(images, frame=i, t=i / fps)

    Args:
        rig: the cameras.
        min_visibility: see :func:`triangulate_landmarks`.
        resolve: make the views' left/right labels agree (:func:`resolve_left_right`);
            False triangulates them as MediaPipe gives them.
        threads: views run at once (each estimator still sees its frames in order; the
            same landmarks as one at a time); default one a CPU core, at most one a view.
    """

    def __init__(self, rig: Rig, min_visibility: float = MIN_VISIBILITY, resolve: bool = True,
                 threads: int | None = None) -> None:
        mp = import_mediapipe()
        self.rig, self.min_visibility, self.resolve = rig, min_visibility, resolve
        self.source = source_for(mp.__version__)
        self._estimators = {
            cam.name: mp.solutions.pose.Pose(static_image_mode=False, model_complexity=1,
                                             smooth_landmarks=True)
            for cam in rig
        }
        n = threads or min(len(rig), os.cpu_count() or 1)
        self._pool = ThreadPoolExecutor(n, thread_name_prefix="mediapipe") if n > 1 else None

    def _view(self, cam, image: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        rgb = cv2.cvtColor(image, cv2.COLOR_BGR2RGB)
        return landmark_pixels(self._estimators[cam.name].process(rgb).pose_landmarks, cam.size)

    def views(self, images: Mapping[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """Every view through its estimator.

        Args:
            images: {camera: (H, W, 3) uint8 BGR} for every camera of the rig.
        Returns:
            pixels (C, M, 2) float64 distorted pixels and visibility (C, M) in [0, 1],
            rows in rig order, columns in :data:`USED` order (:func:`landmark_pixels`).
        """
        run = self._pool.map if self._pool is not None else map
        out = list(run(lambda cam: self._view(cam, images[cam.name]), self.rig))
        return np.stack([p for p, _ in out]), np.stack([v for _, v in out])

    def pose(self, images: Mapping[str, np.ndarray], frame: int = 0, t: float = 0.0) -> Pose:
        """One frame set -> a kickcap :class:`~mocap.model.Pose`."""
        px, vis = self.views(images)
        if self.resolve:
            px, vis = resolve_left_right(self.rig, px, vis, self.min_visibility)
        points, conf = triangulate_landmarks(self.rig, px, vis, self.min_visibility)
        return to_pose(points, conf, frame, t)

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None
        for est in self._estimators.values():
            est.close()
        self._estimators.clear()

    def __enter__(self) -> MediaPipePose:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def run_peer(take, out: str | Path, limit: int | None = None, progress: bool = False,
             resolve: bool = True) -> dict:
    """Run the peer over a take and write its pose recording.

    Args:
        take: an :class:`app.take.Take`.
        out: the recording to write (JSON Lines, at the take's fps; header ``source``
            from :func:`source_for`, ``take`` the directory).
        limit: stop after this many frames.
        progress: a tqdm progress bar.
        resolve: see :class:`MediaPipePose` (the header's ``left_right`` says which).
    Returns:
        ``frames``; ``estimated``, the share of landmarks estimated over all frames;
        ``seconds``, wall time of the run (MediaPipe's set-up and decoding included);
        ``peer_ms``, the median milliseconds a frame set took in MediaPipe and
        triangulation.
    """
    frames_iter = take.frames()
    if progress:
        from tqdm import tqdm

        frames_iter = tqdm(frames_iter, total=take.frame_count if limit is None
                           else min(limit, take.frame_count), unit="frame", desc="peer")
    if limit is not None:
        frames_iter = itertools.islice(frames_iter, limit)
    start = time.perf_counter()
    known, per_frame = 0, []
    fps = take.rig.fps
    left_right = "views made to agree, side by facing" if resolve else "as labelled"
    with MediaPipePose(take.rig, resolve=resolve) as peer, PoseWriter(
        out, fps=fps, source=peer.source, take=str(take.dir), left_right=left_right
    ) as writer:
        for i, images in enumerate(frames_iter):
            t0 = time.perf_counter()
            pose = peer.pose(images, frame=i, t=i / fps)
            per_frame.append(time.perf_counter() - t0)
            writer.write(pose)
            known += int(pose.known.sum())
    n = len(per_frame)
    return {
        "frames": n,
        "estimated": known / (n * len(JOINTS)) if n else 0.0,
        "seconds": time.perf_counter() - start,
        "peer_ms": 1000.0 * float(np.median(per_frame)) if n else float("nan"),
    }
