"""``kickcap bench [--json]``: engine speed on six VGA views, next to the floor.

Frames come from the virtual studio (or ``--take``), rendered once before timing. Each
frame set goes through the whole engine, twice: as a sequence (``engine_ms``, what
``kickcap track`` gets: :meth:`~mocap.engine.engine.Engine.track` segments the next frame set
in the analysis process while this one is fused) and one frame set at a time
(``process_ms``: the latency, what the live loop gets). Per-stage times come from the
engine's own diagnostics in the sequence (summed over views, wherever they ran;
``floor_test`` is the other views' word on darker pixels, once a frame set). The
floor is the cost of merely reading the six frames: one ``cv2.absdiff`` of each view
against its background, timed in the same loops.
"""

from __future__ import annotations

import json
import time

import numpy as np

from mocap.engine import LIMB_METHODS, Engine, EngineParams
from mocap.model import Body, Rig

STAGES = ("floor_test", "silhouette", "contour", "features", "top", "fusion", "limbs")


def register(sub) -> None:
    p = sub.add_parser("bench", help="time the engine per stage against the absdiff floor")
    p.add_argument("--rig", default="configs/studio.yaml")
    p.add_argument("--take", help="use this take's frames instead of the studio")
    p.add_argument("--motion", default="kick,punch,walk",
                   help="studio program (default: %(default)s)")
    p.add_argument("--frames", type=int, default=60, help="distinct frame sets (default 60)")
    p.add_argument("--repeat", type=int, default=2, help="passes over them (default 2)")
    p.add_argument("--limbs", choices=LIMB_METHODS, default=EngineParams.limb_method)
    p.add_argument("--processes", type=int, default=2, choices=(1, 2),
                   help="2: half the cameras analysed in a child process, using "
                        "both cores (default %(default)s)")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=run)


def _studio_frames(rig, body, motion, n):
    """``n`` frame sets spread over the clip's action (every other frame after the
    initial pose), not the easy standing start."""
    from app.studio import Studio

    with Studio(rig, body, program=motion, seed=0, initial_pose=False) as studio:
        backgrounds = studio.backgrounds()
        frames = [studio.render(2 * i) for i in range(n)]
    return backgrounds, frames


def _take_frames(path, n):
    from app.take import Take
    from app.tracking import learn_backgrounds

    take = Take.open(path)
    frames = []
    for f in take.frames():
        frames.append(f)
        if len(frames) >= n:
            break
    bgs = take.backgrounds if take.backgrounds is not None else learn_backgrounds(take)
    return take.rig, bgs, frames


def _floor(frame_set, backgrounds) -> float:
    """Seconds to merely read one frame set: ``cv2.absdiff`` of each view."""
    import cv2

    t0 = time.perf_counter()
    for name, img in frame_set.items():
        cv2.absdiff(img, backgrounds[name])
    return time.perf_counter() - t0


def _fed(frames, backgrounds, spent: list[float]):
    """The frame sets, each read (:func:`_floor`) as it is taken; ``spent[0]`` sums
    the reading's seconds."""
    for f in frames:
        spent[0] += _floor(f, backgrounds)
        yield f


def measure(rig, body, backgrounds, frames, repeat, limbs, processes=1) -> dict:
    """Per frame set: ``engine_ms`` over a sequence (:meth:`Engine.track`: with two
    processes the next frame set is segmented while this one is fused), and
    ``process_ms`` one frame set at a time (:meth:`Engine.process`, the latency), both
    with the floor read in the same loop and taken out of the sequence's figure."""
    engine_ms, process_ms, floor_ms = [], [], []
    stages = {s: [] for s in STAGES}
    params = EngineParams(limb_method=limbs, processes=processes)
    for _ in range(repeat):
        with Engine(rig, body, backgrounds, params) as engine:
            for f in frames:
                floor_ms.append(1000 * _floor(f, backgrounds))
                t0 = time.perf_counter()
                engine.process(f)
                process_ms.append(1000 * (time.perf_counter() - t0))
        with Engine(rig, body, backgrounds, params) as engine:
            for _ in engine.track(()):  # starts the segmenting process, untimed
                pass
            spent = [0.0]  # seconds spent reading the frames (the floor) as they are fed
            last, last_spent = time.perf_counter(), 0.0
            for _ in engine.track(_fed(frames, backgrounds, spent)):
                now = time.perf_counter()
                engine_ms.append(1000 * (now - last - (spent[0] - last_spent)))
                last, last_spent = now, spent[0]
                for s in STAGES:
                    stages[s].append(1000 * engine.diagnostics.timings.get(s, 0.0))
    med, floor = float(np.median(engine_ms)), float(np.median(floor_ms))
    return {
        "views": len(rig),
        "size": list(rig.cameras[0].size),
        "frames": len(engine_ms),
        "engine_ms": med,
        "engine_p95_ms": float(np.percentile(engine_ms, 95)),
        "engine_fps": 1000.0 / med,
        "process_ms": float(np.median(process_ms)),
        "process_p95_ms": float(np.percentile(process_ms, 95)),
        "floor_ms": floor,
        "ratio_to_floor": med / max(floor, 1e-9),
        "stages_ms": {s: float(np.median(v)) for s, v in stages.items()},
        "limbs": limbs,
        "processes": processes,
    }


def run(args) -> int:
    body = Body.default()
    if args.take:
        rig, backgrounds, frames = _take_frames(args.take, args.frames)
    else:
        rig = Rig.load(args.rig)
        backgrounds, frames = _studio_frames(rig, body, args.motion, args.frames)
    result = measure(rig, body, backgrounds, frames, args.repeat, args.limbs, args.processes)
    if args.json:
        print(json.dumps(result, indent=1))
        return 0
    w, h = result["size"]
    print(f"engine on {result['views']} views of {w}x{h}, {result['frames']} frame sets, "
          f"{result['processes']} process(es):")
    print(f"  engine   {result['engine_ms']:7.2f} ms median ({result['engine_fps']:.0f} fps), "
          f"p95 {result['engine_p95_ms']:.2f} ms  (a sequence, as kickcap track runs it)")
    print(f"  process  {result['process_ms']:7.2f} ms median, p95 {result['process_p95_ms']:.2f}"
          f" ms  (one frame set at a time: the latency)")
    print(f"  floor    {result['floor_ms']:7.2f} ms (cv2.absdiff of each view)  "
          f"ratio {result['ratio_to_floor']:.1f}x")
    for s, v in result["stages_ms"].items():
        print(f"  {s:10s} {v:6.2f} ms")
    return 0
