"""Running the engine over a take (shared by ``kickcap track`` and ``kickcap eval``)."""

from __future__ import annotations

import itertools
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from mocap.engine import Diagnostics, Engine, EngineParams
from mocap.engine.measure import (
    HOLD_SECONDS,
    MEASURE,
    MeasureError,
    Measurement,
    hold_tracker,
    measure_body,
)
from mocap.errors import InputError
from mocap.model import Body, Pose
from mocap.views import Background

BODY_HELP = ("body.yaml, or 'measure' (default: the take's body.yaml, else the person "
             "measured from the take's first second in the initial pose)")


def choose_body(take, body_path: str | None, params: EngineParams | None = None,
                warn=None) -> tuple[Body, Measurement | None]:
    """The body to track ``take`` with, and its measurement if it was measured.

    ``--body FILE`` if given; ``--body measure``: measured (an error if it cannot be);
    else the take's own body.yaml; else measured, and where the first second cannot
    give a measurement (no initial pose held), configs/body.yaml with ``warn(text)``.
    """
    if body_path and body_path != MEASURE:
        return Body.load(body_path), None
    if not body_path and take.has_body:
        return take.body, None
    try:
        m = measure_take(take, params)
    except MeasureError as e:
        if body_path == MEASURE:
            raise
        if warn is not None:
            warn(f"{e} -- tracked with configs/body.yaml instead")
        return Body.default(), None
    return m.body, m


def measure_take(take, params: EngineParams | None = None, start: Body | None = None
                 ) -> Measurement:
    """The person of ``take`` measured from its first :data:`HOLD_SECONDS` of frames."""
    n = max(1, int(round(HOLD_SECONDS * take.rig.fps)))
    hold = list(itertools.islice(take.frames(), n))
    if not hold:
        raise MeasureError(f"{take.dir}: the take has no frames to measure the person in")
    backgrounds = take.backgrounds
    if backgrounds is None:
        backgrounds = learn_backgrounds(take)
    return measure_body(hold_tracker(take.rig, backgrounds, hold, params), start,
                        source=str(take.dir))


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
