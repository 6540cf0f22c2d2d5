"""The ChArUco calibration board: its spec (YAML), detection and detection diagnosis.

A board spec names a printed board (the file ``kickcap board`` writes beside the PNG,
default in ``configs/board.yaml``)::

    squares: [7, 5]          # columns, rows of chessboard squares
    square: 0.15             # side of one square, metres, as printed (measure it)
    marker: 0.11             # side of one ArUco marker, metres
    dictionary: DICT_4X4_50  # OpenCV's name of the marker dictionary

Board frame (OpenCV's): origin at the outer corner of the first square (the image's
top-left of ``generateImage``), X along the columns, Y along the rows, Z = X x Y
pointing *into* the board, away from a camera that sees its printed side; metres.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from mocap.errors import InputError
from mocap.model.yamlfile import read_yaml

DICTIONARIES = tuple(
    sorted(n for n in dir(cv2.aruco) if n.startswith("DICT_") and n.upper() == n)
)
# Families tried when the spec's dictionary finds nothing (largest of each: a board
# made from DICT_5X5_100 shows markers that DICT_5X5_1000 also knows, same ids).
_PROBE = ("DICT_4X4_1000", "DICT_5X5_1000", "DICT_6X6_1000", "DICT_7X7_1000",
          "DICT_ARUCO_ORIGINAL", "DICT_APRILTAG_36h11")


class BoardError(InputError):
    """A board spec that is not valid, or images that do not show the board it names."""


@dataclass(frozen=True)
class BoardSpec:
    """A printed ChArUco board.

    Attributes:
        squares: ``(columns, rows)`` of chessboard squares.
        square: side of a square, metres.
        marker: side of a marker, metres (< ``square``).
        dictionary: OpenCV dictionary name, e.g. ``"DICT_4X4_50"``.
        legacy: OpenCV's pre-4.6 layout (only differs for an even number of rows).
    """

    squares: tuple[int, int]
    square: float
    marker: float
    dictionary: str
    legacy: bool = False

    def __post_init__(self) -> None:
        self.validate()

    @classmethod
    def from_dict(cls, data: Mapping, source: str | None = None) -> BoardSpec:
        src = source or "<board>"
        if not isinstance(data, Mapping):
            raise BoardError(f"{src}: expected a mapping with fields squares, square, "
                             f"marker, dictionary")
        for key in ("squares", "square", "marker", "dictionary"):
            if key not in data:
                raise BoardError(f"{src}: field '{key}': missing")
        sq = data["squares"]
        if (not isinstance(sq, Sequence) or isinstance(sq, str) or len(sq) != 2
                or not all(isinstance(v, int) and not isinstance(v, bool) for v in sq)):
            raise BoardError(f"{src}: field 'squares': expected [columns, rows] as two "
                             f"integers, got {sq!r}")
        for key in ("square", "marker"):
            v = data[key]
            if isinstance(v, bool) or not isinstance(v, int | float):
                raise BoardError(f"{src}: field '{key}': expected a length in metres, "
                                 f"got {v!r}")
        legacy = data.get("legacy", False)
        if not isinstance(legacy, bool):
            raise BoardError(f"{src}: field 'legacy': expected true or false, got {legacy!r}")
        try:
            return cls(squares=(sq[0], sq[1]), square=float(data["square"]),
                       marker=float(data["marker"]), dictionary=data["dictionary"],
                       legacy=legacy)
        except BoardError as err:
            raise BoardError(f"{src}: {err}") from None

    @classmethod
    def load(cls, path: str | Path) -> BoardSpec:
        path = Path(path)
        data = read_yaml(path, BoardError, "board spec")
        return cls.from_dict(data, source=str(path))

    def to_dict(self) -> dict:
        out = {"squares": [int(self.squares[0]), int(self.squares[1])],
               "square": float(self.square), "marker": float(self.marker),
               "dictionary": self.dictionary}
        if self.legacy:
            out["legacy"] = True
        return out

    def save(self, path: str | Path, comment: str = "") -> None:
        import yaml

        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        head = "".join(f"# {line}\n" for line in comment.splitlines())
        path.write_text(head + yaml.safe_dump(self.to_dict(), sort_keys=False,
                                              default_flow_style=None))

    def validate(self) -> None:
        cols, rows = self.squares
        if cols < 2 or rows < 2:
            raise BoardError(f"field 'squares': need at least 2 x 2 squares, got "
                             f"{[cols, rows]}")
        if not (np.isfinite(self.square) and self.square > 0):
            raise BoardError(f"field 'square': expected a positive length in metres, "
                             f"got {self.square}")
        if not (np.isfinite(self.marker) and 0 < self.marker < self.square):
            raise BoardError(f"field 'marker': expected a length between 0 and 'square' "
                             f"({self.square} m), got {self.marker}")
        if self.dictionary not in DICTIONARIES:
            raise BoardError(f"field 'dictionary': unknown OpenCV dictionary "
                             f"{self.dictionary!r}; e.g. DICT_4X4_50, DICT_5X5_100")
        need = self.n_markers
        have = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, self.dictionary))
        if have.bytesList.shape[0] < need:
            raise BoardError(f"field 'dictionary': {self.dictionary} has "
                             f"{have.bytesList.shape[0]} markers but a {cols}x{rows} board "
                             f"needs {need}")

    # --- derived ------------------------------------------------------------------

    @property
    def n_markers(self) -> int:
        cols, rows = self.squares
        return cols * rows // 2

    @property
    def size_m(self) -> tuple[float, float]:
        """(width, height) of the chessboard area, metres."""
        return self.squares[0] * self.square, self.squares[1] * self.square

    @property
    def corners(self) -> np.ndarray:
        """(M, 3) float64 board-frame positions of the inner corners, metres; row = id."""
        cols, rows = self.squares
        i, j = np.meshgrid(np.arange(1, cols), np.arange(1, rows))
        xy = np.stack([i.ravel(), j.ravel()], axis=1) * self.square
        return np.concatenate([xy, np.zeros((len(xy), 1))], axis=1)

    def board(self) -> cv2.aruco.CharucoBoard:
        d = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, self.dictionary))
        b = cv2.aruco.CharucoBoard(tuple(self.squares), self.square, self.marker, d)
        b.setLegacyPattern(self.legacy)
        return b

    def describe(self) -> str:
        w, h = self.size_m
        return (f"ChArUco {self.squares[0]}x{self.squares[1]} squares of "
                f"{self.square * 1000:.0f} mm, markers {self.marker * 1000:.0f} mm, "
                f"{self.dictionary} ({w * 1000:.0f} x {h * 1000:.0f} mm)")

    def image(self, px_per_square: int, margin_px: int) -> np.ndarray:
        """The board drawn for printing: (H, W) uint8, ``px_per_square`` pixels a square,
        a white margin of ``margin_px`` around the squares."""
        cols, rows = self.squares
        size = (cols * px_per_square + 2 * margin_px, rows * px_per_square + 2 * margin_px)
        return self.board().generateImage(size, marginSize=margin_px, borderBits=1)


@dataclass(frozen=True)
class Detection:
    """The board as one camera saw it in one frame.

    Attributes:
        ids: (M,) int32 corner ids (rows of :attr:`BoardSpec.corners`), ascending.
        corners: (M, 2) float64 pixels in the distorted image.
        marker_ids: (K,) int32 ids of the markers found (before interpolation).
    """

    ids: np.ndarray
    corners: np.ndarray
    marker_ids: np.ndarray

    def __len__(self) -> int:
        return len(self.ids)


class BoardDetector:
    """Finds one board's corners in images (holds OpenCV's detector across frames).

    Args:
        spec: the printed board.
        min_corners: fewer corners than this (or all on one line) is no detection.
    """

    def __init__(self, spec: BoardSpec, min_corners: int = 6) -> None:
        self.spec = spec
        self.min_corners = max(4, int(min_corners))
        self.board = spec.board()
        params = cv2.aruco.DetectorParameters()
        params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
        self._detector = cv2.aruco.CharucoDetector(self.board, detectorParams=params)

    def detect(self, image: np.ndarray) -> Detection | None:
        """Args: image (H, W, 3) uint8 BGR or (H, W) uint8. Returns the detection, or
        None when too few non-collinear corners were found."""
        grey = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        ch_corners, ch_ids, _, marker_ids = self._detector.detectBoard(grey)
        if ch_ids is None or len(ch_ids) < self.min_corners:
            return None
        ids = ch_ids.reshape(-1).astype(np.int32)
        if self.board.checkCharucoCornersCollinear(ids):
            return None
        order = np.argsort(ids)
        corners = refine_corners(grey, ch_corners.reshape(-1, 2).astype(np.float64)[order])
        mids = (np.zeros(0, np.int32) if marker_ids is None
                else marker_ids.reshape(-1).astype(np.int32))
        return Detection(ids=ids[order], corners=corners, marker_ids=mids)


def refine_corners(grey: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """Sub-pixel chessboard-corner refinement with a window scaled to the squares' size
    in the image (OpenCV's ChArUco interpolation uses a fixed small window, which leaves
    ~0.15 px errors on near boards; a window over ~1/5 of a square reaches the markers
    and biases the corner, so the window is 0.12 x the nearest-corner spacing).

    Args: grey (H, W) uint8; corners (M, 2) float64 pixels. Returns (M, 2) float64."""
    if len(corners) < 2:
        return corners
    d = np.linalg.norm(corners[:, None] - corners[None], axis=2)
    d[np.diag_indices(len(d))] = np.inf
    win = int(np.clip(0.12 * np.median(d.min(axis=1)), 2, 8))
    crit = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 40, 1e-3)
    pts = corners.astype(np.float32).reshape(-1, 1, 2)
    out = cv2.cornerSubPix(grey, pts, (win, win), (-1, -1), crit).reshape(-1, 2)
    moved = np.linalg.norm(out - corners, axis=1)
    return np.where((moved < 0.5 * win)[:, None], out.astype(np.float64), corners)


def _markers(grey: np.ndarray, dictionary: str):
    d = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, dictionary))
    corners, ids, _ = cv2.aruco.ArucoDetector(d, cv2.aruco.DetectorParameters()).detectMarkers(
        grey)
    if ids is None:
        return np.zeros((0, 4, 2)), np.zeros(0, np.int32)
    return np.asarray(corners, np.float64).reshape(-1, 4, 2), ids.reshape(-1).astype(np.int32)


def _alternatives(spec: BoardSpec):
    """Specs a user commonly gets wrong for this one: columns and rows swapped, the
    legacy (pre-OpenCV 4.6) layout of boards with an even number of rows."""
    cols, rows = spec.squares
    if cols != rows:
        yield (BoardSpec((rows, cols), spec.square, spec.marker, spec.dictionary, spec.legacy),
               f"'squares: [{rows}, {cols}]' (columns and rows swapped)")
    if rows % 2 == 0:
        yield (BoardSpec(spec.squares, spec.square, spec.marker, spec.dictionary,
                         not spec.legacy), f"'legacy: {str(not spec.legacy).lower()}'")


def diagnose(images: Sequence[np.ndarray], spec: BoardSpec) -> str:
    """Why the board is not found in ``images`` (a few frames of one camera): a hint
    saying what to change. Returns a sentence (no camera name; the caller adds it)."""
    greys = [im if im.ndim == 2 else cv2.cvtColor(im, cv2.COLOR_BGR2GRAY) for im in images]
    seen = [_markers(g, spec.dictionary)[1] for g in greys]
    ids = np.unique(np.concatenate(seen)) if seen else np.zeros(0, np.int32)
    if len(ids):
        extra = ids[ids >= spec.n_markers]
        if len(extra):
            return (f"markers of {spec.dictionary} were found with ids up to {ids.max()}, "
                    f"but a {spec.squares[0]}x{spec.squares[1]} board has only ids 0-"
                    f"{spec.n_markers - 1}: the spec's 'squares' does not match the "
                    f"printed board (count its squares: columns, rows)")
        for other, change in _alternatives(spec):
            det = BoardDetector(other)
            if any(det.detect(g) is not None for g in greys):
                return (f"markers of {spec.dictionary} were found but no board corners with "
                        f"this spec; with {change} the board is found: fix the spec")
        return (f"markers of {spec.dictionary} were found (ids {ids.tolist()[:8]}...) but "
                f"too few chessboard corners between them: check the spec's 'squares' "
                f"and 'marker', or bring the board closer so that it fills more of the "
                f"image")
    for name in _PROBE:
        if name == spec.dictionary:
            continue
        found = [_markers(g, name)[1] for g in greys]
        n = sum(len(f) for f in found)
        if n >= 4:
            top = int(max(f.max() for f in found if len(f)))
            return (f"the images show {name.rsplit('_', 1)[0]}_* markers (ids up to {top}) "
                    f"but the spec says dictionary {spec.dictionary}: set 'dictionary' to "
                    f"the one the board was printed with")
    return (f"no ArUco markers found in {len(images)} frames: is the board in view, in "
            f"focus, lit without glare, and big enough (markers at least ~15 px wide)?")


def marker_ratio(det_image: np.ndarray, spec: BoardSpec, detection: Detection) -> float:
    """Measured marker side / square side of the printed board in one image (NaN when it
    cannot be measured). A value far from ``spec.marker / spec.square`` means the spec's
    'marker' is wrong."""
    grey = det_image if det_image.ndim == 2 else cv2.cvtColor(det_image, cv2.COLOR_BGR2GRAY)
    mc, mid = _markers(grey, spec.dictionary)
    if len(detection) < 6 or not len(mid):
        return float("nan")
    H, _ = cv2.findHomography(detection.corners, spec.corners[detection.ids, :2])
    if H is None:
        return float("nan")
    board = cv2.perspectiveTransform(mc.reshape(-1, 1, 2), H).reshape(-1, 4, 2)
    sides = np.linalg.norm(board - np.roll(board, 1, axis=1), axis=2)
    return float(np.median(sides) / spec.square)
