"""``kickcap studio``: record a virtual-studio take, draw a contact sheet, or time it.

::

    kickcap studio --motion kick --seconds 10 --out TAKE_DIR       # video/<camera>.mp4
    kickcap studio --program kick,walk,punch --seconds 30 --out TAKE_DIR --frames
    kickcap studio --program sweep --sheet sheet.png --at 2.5
    kickcap studio --bench 60                                     # median frame time
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

from mocap.errors import InputError

DEFAULT_RIG = "configs/studio.yaml"


def register(sub) -> None:
    p = sub.add_parser(
        "studio",
        help="render the virtual studio: write a take, a contact sheet, or time it",
        description="A rendered actor performs motion-capture clips in front of the "
        "calibrated virtual cameras of a rig.",
    )
    p.add_argument("--motion", default="kick", help="one clip (default kick); see --list")
    p.add_argument("--program", help="clips in a row, e.g. kick,walk:6,punch (overrides --motion)")
    p.add_argument("--seconds", type=float, default=10.0, help="take length (default 10)")
    p.add_argument("--rig", default=DEFAULT_RIG, help=f"rig YAML (default {DEFAULT_RIG})")
    p.add_argument("--body", help="body YAML (default configs/body.yaml)")
    p.add_argument("--scene", help="scene YAML (default configs/scene.yaml)")
    p.add_argument("--variety", type=int, default=None, metavar="N",
                   help="0: the studio's own look; any other N: one seeded draw of person, "
                        "clothes, room, light and rig (overrides --rig, --body, --scene)")
    p.add_argument("--seed", type=int, default=0, help="sensor-noise seed (default 0)")
    p.add_argument("--no-noise", action="store_true", help="no sensor noise or gain changes")
    p.add_argument("--no-initial-pose", action="store_true", help="start with the first clip")
    p.add_argument("--out", help="write a take directory here")
    p.add_argument("--frames", action="store_true", help="lossless frames/<camera>/*.png")
    p.add_argument("--sheet", help="write a contact sheet of all views (PNG)")
    p.add_argument("--at", type=float, default=None, help="sheet time, seconds (default 2)")
    p.add_argument("--scale", type=float, default=1.0, help="sheet tile scale (default 1)")
    p.add_argument(
        "--bench",
        type=int,
        nargs="?",
        const=60,
        metavar="FRAMES",
        help="time next_frames() over FRAMES frames (default 60)",
    )
    p.add_argument("--list", action="store_true", help="list the motions and exit")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args) -> int:
    from app.studio.program import clip_names

    if args.list:
        print("motions:", ", ".join(clip_names()))
        return 0
    if not (args.out or args.sheet or args.bench):
        print("kickcap studio: nothing to do; give --out, --sheet or --bench", file=sys.stderr)
        return 2
    if args.seconds <= 0:
        raise InputError(f"--seconds: expected a positive number, got {args.seconds}")
    try:
        studio, scene = _studio(args)
    except RuntimeError as err:  # no OpenGL / EGL here
        print(f"kickcap studio: error: {err}", file=sys.stderr)
        return 1
    with studio:
        if args.sheet:
            _sheet(studio, args)
        if args.bench:
            _bench(studio, args.bench)
        if args.out:
            from app.take import write_take

            out = write_take(args.out, studio, args.seconds, args.frames, not args.quiet)
            from app.studio.variety import record_draw

            record_draw(out, scene, getattr(args, "draw", None) and {
                "variety": args.variety, "motion": args.program or args.motion,
                "seconds": args.seconds, "seed": args.seed, "drawn": args.draw})
            n = int(round(args.seconds * studio.rig.fps))
            kind = "frames/" if args.frames else "video/"
            print(
                f"wrote {out}: {n} frames x {len(studio.rig)} cameras ({kind}), "
                f"background/, truth.jsonl"
            )
    return 0


def _studio(args):
    """The studio the arguments ask for, and its scene as a YAML mapping (what the take
    records as scene.yaml)."""
    import yaml

    from app.studio import Studio
    from app.studio.scene import DEFAULT_PATH, Scene
    from app.studio.variety import draw
    from mocap.model import Body, Rig

    if args.variety is not None:
        if args.rig != DEFAULT_RIG or args.body or args.scene:
            raise InputError("--variety draws the rig, body and scene: leave out --rig, "
                             "--body and --scene")
        v = draw(args.variety)
        rig, body, scene = v.rig, v.body, v.scene
        args.draw = v.summary
    else:
        rig = Rig.load(args.rig)
        body = Body.load(args.body) if args.body else Body.default()
        path = args.scene or DEFAULT_PATH
        Scene.load(path)  # errors name the file and field
        scene = yaml.safe_load(Path(path).read_text())
    studio = Studio(
        rig,
        body,
        program=args.program or args.motion,
        seed=args.seed,
        initial_pose=not args.no_initial_pose,
        noise=not args.no_noise,
        scene=scene,
    )
    return studio, scene


def _sheet(studio, args) -> None:
    import cv2

    from app.studio.sheet import contact_sheet

    at = 2.0 if args.at is None else args.at
    if at < 0:
        raise InputError(f"--at: expected seconds >= 0, got {at}")
    frame = int(round(at * studio.rig.fps))
    images = studio.render(frame)
    title = f"{studio.program_text}  t={frame / studio.rig.fps:.2f}s"
    path = Path(args.sheet)
    path.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(path), contact_sheet(images, title, scale=args.scale)):
        raise OSError(f"{path}: could not write the contact sheet")
    print(f"wrote {path}: {len(images)} views at t = {frame / studio.rig.fps:.2f} s")


def _bench(studio, frames: int) -> None:
    """Median wall time of ``next_frames()``, and the CPU time it uses (all threads of
    the process, llvmpipe's included: the cost that other work on the machine does not
    inflate)."""
    studio.backgrounds()
    studio.next_frames()  # warm-up
    wall, cpu = [], []
    for _ in range(max(frames, 1)):
        t0, c0 = time.perf_counter(), time.process_time()
        studio.next_frames()
        wall.append(1000.0 * (time.perf_counter() - t0))
        cpu.append(1000.0 * (time.process_time() - c0))
    wall.sort()
    sizes = {f"{c.size[0]}x{c.size[1]}" for c in studio.rig}
    print(
        f"studio next_frames(): {len(studio.rig)} views ({', '.join(sorted(sizes))}), "
        f"{len(wall)} frames: median {statistics.median(wall):.1f} ms, "
        f"p90 {wall[int(0.9 * (len(wall) - 1))]:.1f} ms wall; "
        f"median {statistics.median(cpu):.1f} ms CPU (all threads)"
    )
