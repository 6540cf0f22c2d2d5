"""Running the engine over a take (shared by ``kickcap track`` and ``kickcap eval``)."""

from __future__ import annotations

import itertools
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from mocap.engine import Diagnostics, Engine, EngineParams
from mocap.errors import InputError
from mocap.model import Body, Pose
from mocap.views import Background


def choose_body(take, body_path: str | None) -> Body:
    """``--body`` if given, else the take's own body.yaml, else configs/body.yaml."""
    if body_path:
        return Body.load(body_path)
    if getattr(take, "body", None) is not None:
        return take.body
    return Body.default()


def learn_backgrounds(take, samples: int = 31) -> dict[str, np.ndarray]:
    """Backgrounds for a take without plates: the per-pixel median of frames sampled
    across the whole take (the person moves, the room does not)."""
    frames = list(take.frames())
    if not frames:
        raise InputError(f"{take.dir}: the take has no frames to learn a background from")
    pick = np.linspace(0, len(frames) - 1, min(samples, len(frames))).round().astype(int)
    out = {}
    for cam in take.rig:
        imgs = [frames[i][cam.name] for i in pick if frames[i].get(cam.name) is not None]
        out[cam.name] = Background.learn(imgs).image.clip(1, 256).astype(np.uint8) - 1
    return out


def engine_for(take, body: Body, params: EngineParams | None = None) -> Engine:
    backgrounds = take.backgrounds
    if backgrounds is None:
        backgrounds = learn_backgrounds(take)
    return Engine(take.rig, body, backgrounds, params)


def run_take(
    take, engine: Engine, progress: bool = False, limit: int | None = None
) -> Iterator[tuple[dict, Pose, Diagnostics]]:
    """Yield ``(frames, pose, diagnostics)`` for each frame of the take."""
    frames_iter = take.frames()
    if progress:
        from tqdm import tqdm

        frames_iter = tqdm(frames_iter, total=take.frame_count, unit="frame",
                           desc=Path(take.dir).name)
    if limit is not None:
        frames_iter = itertools.islice(frames_iter, limit)
    # a sequence: the engine segments the next frame set while it fuses this one
    for i, (frames, pose) in enumerate(engine.track(frames_iter)):
        pose.t = i / take.rig.fps
        yield frames, pose, engine.diagnostics
