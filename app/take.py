"""Take directories (docs/formats.md): write one, and read one back.

::

    TAKE/
      rig.yaml
      body.yaml                    # optional (else configs/body.yaml)
      background/<camera>.png      # optional: the empty scene
      video/<camera>.mp4           # or frames/<camera>/000000.png ...
      truth.jsonl                  # optional: ground-truth Pose recording

:class:`TakeWriter` records frames from any source; :func:`write_take` records a
virtual-studio session. :meth:`Take.open` checks the directory up front and its errors
name the file and the field: a camera without frames, a video or image whose size does
not match the rig's ``size`` for that camera, a truth file at another frame rate.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from mocap.errors import InputError
from mocap.model import Body, Pose, PoseWriter, Recording, Rig

FOURCC = "mp4v"
"""The MPEG-4 codec every opencv-python build can write."""
FRAME_DIGITS = 6


class TakeError(InputError):
    """A take directory that cannot be read as one; the message names the file."""


class TakeWriter:
    """Write a take directory frame by frame.

    Args:
        out_dir: the take directory (created; existing take files are replaced).
        rig: the cameras; ``rig.yaml`` is written and every frame must match it.
        body: written as ``body.yaml`` when given.
        backgrounds: {camera: (H, W, 3) uint8 BGR} written to ``background/``.
        frames_png: lossless ``frames/<camera>/NNNNNN.png`` instead of ``video/*.mp4``.
        truth_header: extra header fields for ``truth.jsonl``; None writes no truth.
    """

    def __init__(
        self,
        out_dir: str | Path,
        rig: Rig,
        body: Body | None = None,
        backgrounds: Mapping[str, np.ndarray] | None = None,
        frames_png: bool = False,
        truth_header: dict | None = None,
    ) -> None:
        self.dir = Path(out_dir)
        self.rig, self.frames_png = rig, frames_png
        self.dir.mkdir(parents=True, exist_ok=True)
        _clear_take(self.dir)
        rig.save(self.dir / "rig.yaml")
        if body is not None:
            body.save(self.dir / "body.yaml")
        if backgrounds is not None:
            (self.dir / "background").mkdir(exist_ok=True)
            for cam in rig:
                self._check(cam.name, backgrounds[cam.name], "background")
                _imwrite(self.dir / "background" / f"{cam.name}.png", backgrounds[cam.name])
        self._videos: dict[str, cv2.VideoWriter] = {}
        if frames_png:
            for cam in rig:
                (self.dir / "frames" / cam.name).mkdir(parents=True, exist_ok=True)
        else:
            (self.dir / "video").mkdir(exist_ok=True)
            for cam in rig:
                path = self.dir / "video" / f"{cam.name}.mp4"
                vw = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*FOURCC), rig.fps, cam.size)
                if not vw.isOpened():
                    raise OSError(f"{path}: OpenCV cannot write {FOURCC} video here")
                self._videos[cam.name] = vw
        self._truth = (
            PoseWriter(self.dir / "truth.jsonl", fps=rig.fps, **truth_header)
            if truth_header is not None
            else None
        )
        self.frames = 0

    def _check(self, name: str, image: np.ndarray, what: str) -> None:
        w, h = self.rig[name].size
        if image.shape != (h, w, 3) or image.dtype != np.uint8:
            raise InputError(
                f"take writer: {what} of camera '{name}' is {image.shape} {image.dtype}; "
                f"rig field 'size' says {w}x{h} (expected ({h}, {w}, 3) uint8 BGR)"
            )

    def write(self, images: Mapping[str, np.ndarray], truth: Pose | None = None) -> None:
        """Append one frame: {camera: (H, W, 3) uint8 BGR} for every camera of the rig,
        and its truth (None: nobody in view, written as a gap)."""
        for cam in self.rig:
            img = images[cam.name]
            self._check(cam.name, img, f"frame {self.frames}")
            if self.frames_png:
                name = f"{self.frames:0{FRAME_DIGITS}d}.png"
                _imwrite(self.dir / "frames" / cam.name / name, img)
            else:
                self._videos[cam.name].write(img)
        if self._truth is not None:
            if truth is None:  # nobody in view: the truth line says so
                self._truth.write_gap(self.frames, self.frames / self.rig.fps, "out of view")
            else:
                self._truth.write(truth)
        self.frames += 1

    def close(self) -> None:
        for vw in self._videos.values():
            vw.release()
        self._videos.clear()
        if self._truth is not None:
            self._truth.close()

    def __enter__(self) -> TakeWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def write_take(
    out_dir: str | Path,
    studio,
    seconds: float,
    frames_png: bool = False,
    progress: bool = True,
) -> Path:
    """Record ``seconds`` of a :class:`~app.studio.Studio` as a take directory.

    Writes rig.yaml, body.yaml, background/, video/ (or frames/ with ``frames_png``)
    and truth.jsonl (header: source, program, seed); returns the directory.
    """
    from tqdm import tqdm

    n = int(round(seconds * studio.rig.fps))
    header = {"source": "kickcap.studio", "program": studio.program_text, "seed": studio.seed}
    with TakeWriter(
        out_dir, studio.rig, studio.body, studio.backgrounds(), frames_png, header
    ) as out:
        for _ in tqdm(range(n), desc="studio", unit="frame", disable=not progress):
            images = studio.next_frames()
            out.write(images, studio.truth)
    return Path(out_dir)


def _clear_take(root: Path) -> None:
    """Remove an earlier take's files from ``root`` (a stale video would shadow new
    frames, stale frames would lengthen the take); other files are left alone."""
    for name in ("rig.yaml", "body.yaml", "truth.jsonl", "scene.yaml", "variety.yaml"):
        (root / name).unlink(missing_ok=True)
    for pattern in ("background/*.png", "video/*.mp4", "frames/*/*.png"):
        for f in root.glob(pattern):
            f.unlink()


def _imwrite(path: Path, image: np.ndarray) -> None:
    if not cv2.imwrite(str(path), image):
        raise OSError(f"{path}: could not write image")


def _imread(path: Path) -> np.ndarray:
    img = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if img is None:
        raise TakeError(f"{path}: not a readable image")
    return img


@dataclass
class Take:
    """A take directory opened for reading.

    Attributes:
        dir: the directory.
        rig: from ``rig.yaml``.
        body: from ``body.yaml``, else the default body.
        has_body: the take has a ``body.yaml`` (else ``kickcap track`` measures the
            person, :func:`app.tracking.choose_body`).
        backgrounds: {camera: (H, W, 3) uint8 BGR} from ``background/``, or None.
        truth: the ``truth.jsonl`` recording, or None.
        sources: {camera: path of its video file or frames folder}.
        frame_count: frames every camera has (the shortest camera's count).
    """

    dir: Path
    rig: Rig
    body: Body
    backgrounds: dict[str, np.ndarray] | None
    truth: Recording | None
    sources: dict[str, Path]
    frame_count: int
    has_body: bool = True

    @classmethod
    def open(cls, path: str | Path) -> Take:
        root = Path(path)
        if not root.is_dir():
            raise TakeError(f"{root}: not a take directory (it does not exist)")
        if not (root / "rig.yaml").exists():
            raise TakeError(f"{root / 'rig.yaml'}: missing (every take needs its rig)")
        rig = Rig.load(root / "rig.yaml")
        body = Body.load(root / "body.yaml") if (root / "body.yaml").exists() else Body.default()
        backgrounds = None
        if (root / "background").is_dir():
            backgrounds = {}
            for cam in rig:
                p = root / "background" / f"{cam.name}.png"
                if not p.exists():
                    raise TakeError(f"{p}: missing (background/ must hold every camera)")
                img = _imread(p)
                _check_size(p, img.shape[1::-1], rig, cam.name)
                backgrounds[cam.name] = img
        sources, counts = {}, []
        for cam in rig:
            src, count, size = _probe(root, cam.name)
            _check_size(src, size, rig, cam.name)
            sources[cam.name] = src
            counts.append(count)
        if len(set(counts)) > 1:
            warnings.warn(
                f"{root}: cameras have different frame counts "
                f"{dict(zip(rig.names, counts, strict=True))}; reading {min(counts)}",
                stacklevel=2,
            )
        truth = None
        if (root / "truth.jsonl").exists():
            truth = Recording.load(root / "truth.jsonl")
            if abs(truth.fps - rig.fps) > 1e-9:
                raise TakeError(
                    f"{root / 'truth.jsonl'}: field 'fps': {truth.fps} does not match "
                    f"rig.yaml field 'fps': {rig.fps}"
                )
        return cls(root, rig, body, backgrounds, truth, sources, min(counts),
                   (root / "body.yaml").exists())

    def frames(self) -> Iterator[dict[str, np.ndarray]]:
        """Yield {camera: (H, W, 3) uint8 BGR} for frame 0, 1, ... ``frame_count - 1``.

        A camera whose video ends early (a cut-short recording) ends the take there,
        with a warning; a frame of the wrong size raises :class:`TakeError`.
        """
        readers = {name: _reader(src) for name, src in self.sources.items()}
        try:
            for i in range(self.frame_count):
                out = {}
                for name, read in readers.items():
                    img = read(i)
                    if img is None:
                        warnings.warn(
                            f"{self.sources[name]}: frame {i} cannot be read (the file "
                            f"promised {self.frame_count}); the take ends here",
                            stacklevel=2,
                        )
                        return
                    _check_size(self.sources[name], img.shape[1::-1], self.rig, name)
                    out[name] = img
                yield out
        finally:
            for read in readers.values():
                getattr(read, "release", lambda: None)()

    def __len__(self) -> int:
        return self.frame_count

    def reader(self, name: str):
        """``read(i) -> image or None`` for one camera's frames, ``i`` increasing (a
        camera node reads only its own); ``read.release()`` where it holds a file."""
        if name not in self.sources:
            raise TakeError(f"{self.dir}: no camera '{name}' (cameras: "
                            f"{', '.join(self.sources)})")
        return _reader(self.sources[name])


def _check_size(path: Path, size, rig: Rig, name: str) -> None:
    w, h = rig[name].size
    if tuple(size) != (w, h):
        raise TakeError(
            f"{path}: frame size {size[0]}x{size[1]} does not match rig.yaml camera "
            f"'{name}' field 'size' [{w}, {h}]"
        )


def _probe(root: Path, name: str) -> tuple[Path, int, tuple[int, int]]:
    """(source path, frame count, (width, height)) of one camera's frames."""
    video = root / "video" / f"{name}.mp4"
    folder = root / "frames" / name
    if video.exists():
        cap = cv2.VideoCapture(str(video))
        try:
            if not cap.isOpened():
                raise TakeError(f"{video}: not a readable video")
            size = (int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)), int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT)))
            count = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
        finally:
            cap.release()
        return video, count, size
    if folder.is_dir():
        files = sorted(folder.glob("*.png"))
        expected = [f"{i:0{FRAME_DIGITS}d}.png" for i in range(len(files))]
        for f, want in zip(files, expected, strict=True):
            if f.name != want:
                raise TakeError(f"{folder}: expected frames numbered 000000.png on; found {f.name}")
        if not files:
            return folder, 0, (0, 0)
        first = _imread(files[0])
        return folder, len(files), first.shape[1::-1]
    raise TakeError(f"{root}: camera '{name}' has neither video/{name}.mp4 nor frames/{name}/")


class _VideoReader:
    """Frame ``i`` of a video, read forward (frames skipped are grabbed, not decoded
    into images; going back is not supported)."""

    def __init__(self, path: Path) -> None:
        self.cap = cv2.VideoCapture(str(path))
        self.next = 0

    def __call__(self, i: int) -> np.ndarray | None:
        while self.next < i and self.cap.grab():
            self.next += 1
        ok, img = self.cap.read()
        self.next += 1
        return img if ok else None

    def release(self) -> None:
        self.cap.release()


def _reader(src: Path):
    if src.suffix == ".mp4":
        return _VideoReader(src)
    return lambda i: _imread(src / f"{i:0{FRAME_DIGITS}d}.png")
