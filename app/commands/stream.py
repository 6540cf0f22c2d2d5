"""``kickcap stream --vmc HOST:PORT --source ...``: drive an avatar live over VMC.

Sources (``--source KIND [ARG]``):

- ``take TAKE_DIR``: replay the take's ``truth.jsonl`` (or ``--poses FILE``, any pose
  recording) at the 15 fps clock; ``--loop`` repeats it.
- ``studio``: the virtual studio (``app.studio.Studio``) seen through the engine
  (``mocap.engine.engine.Engine``), the rig ``configs/studio.yaml``; its footage is
  rendered ahead (``--frames`` of it, else a minute; cached) and played as live
  cameras, or with ``--studio-live`` rendered frame by frame.
- ``rig RIG.yaml``: live cameras (each camera's ``device``) through the engine; the
  empty scene is taken from ``--background DIR`` or captured at start.

Bundles go to ``--vmc`` (default 127.0.0.1:39539, the VMC receivers' port); the
conversion to Unity's axes is in :mod:`app.export.vmc`. One Euro smoothing is on (see
``--no-smooth``, ``--min-cutoff``, ``--beta``). With the engine running, the fit and
the sending run in a process of their own (:class:`app.export.vmc.BackgroundSender`).
"""

from __future__ import annotations

import sys
from pathlib import Path

from app.commands.export import add_smoothing_args, smoothing_params
from mocap.errors import InputError
from mocap.model import Body, Pose, Recording

STUDIO_RIG = Path(__file__).resolve().parents[2] / "configs" / "studio.yaml"
STUDIO_SECONDS = 60.0
"""How much studio footage ``--source studio`` renders ahead without ``--frames``."""
KINDS = ("take", "studio", "rig")


class SourceUnavailable(InputError):
    """A source whose parts (the studio, the engine, cameras) cannot be loaded."""


class ReplaySource:
    """A pose recording replayed on the fixed-rate grid (sample and hold).

    Args:
        recording: the poses.
        fps: the clock's rate; frame ``i`` is the last pose at or before ``i / fps``
            seconds into the recording, re-stamped ``t = i / fps``, ``frame = i``.
        loop: start again after the last pose instead of ending.
    """

    def __init__(self, recording: Recording, fps: float, loop: bool = False) -> None:
        from app.export.bvh import frame_indices

        if len(recording) == 0:
            raise InputError(f"{recording.path}: the recording has no frames to stream")
        self.recording, self.fps, self.loop = recording, fps, loop
        self.indices = frame_indices(recording.times, fps)
        self.ended = False

    def capture(self, index: int) -> Pose | None:
        n = len(self.indices)
        if index >= n and not self.loop:
            self.ended = True
            return None
        src = self.recording.poses[self.indices[index % n]]
        return Pose(src.positions.copy(), src.confidence.copy(), t=index / self.fps,
                    frame=index)

    def estimate(self, pose: Pose, t: float) -> Pose:
        return pose

    def close(self) -> None:
        pass


class EngineSource:
    """Camera images (the studio's or live cameras') through the engine."""

    def __init__(self, engine, capture_fn, close_fn=None, ended_fn=None) -> None:
        self.engine, self._capture, self._close = engine, capture_fn, close_fn
        self._ended = ended_fn

    @property
    def ended(self) -> bool:
        return bool(self._ended and self._ended())

    def capture(self, index: int):
        return self._capture(index)

    def estimate(self, frames, t: float) -> Pose:
        return self.engine.process(frames, t=t)

    def close(self) -> None:
        if self._close is not None:
            self._close()


def _engine_class():
    try:
        from mocap.engine import Engine
    except ImportError as err:
        raise SourceUnavailable(f"the engine (mocap.engine.engine.Engine) cannot be imported: "
                                f"{err}") from None
    return Engine


def studio_source(body: Body, program: str, seed: int, rig_path: str | None,
                  seconds: float | None = None, live: bool = False) -> EngineSource:
    """The virtual studio seen through the engine (both imported only now).

    By default the studio's footage (``seconds`` of it) is rendered ahead, once and
    cached, and played as live cameras (:mod:`app.live.footage`), as ``kickcap demo``
    does: real cameras cost the computer nothing. ``live`` renders each frame as it is
    needed instead, on the engine's core."""
    from mocap.model import Rig

    try:
        from app.studio import Studio
    except ImportError as err:
        raise SourceUnavailable(f"--source studio: the virtual studio (app.studio.Studio) "
                                f"cannot be imported: {err}") from None
    Engine = _engine_class()
    rig = Rig.load(rig_path or STUDIO_RIG)
    if not live:
        from app.live import footage

        player = footage.TakePlayer(footage.prepare(rig, body, program, seed,
                                                    (seconds or STUDIO_SECONDS) + 1 / rig.fps))
        ended = [False]

        def play(index: int):
            try:
                return player(index)
            except EOFError:
                ended[0] = True
                return None

        engine = Engine(rig, body, player.backgrounds())
        return EngineSource(engine, play, player.close, lambda: ended[0])
    studio = Studio(rig, body, program=program, seed=seed)
    engine = Engine(rig, body, studio.backgrounds())

    def capture(index: int):
        render = getattr(studio, "render", None)  # frame n is a function of n: keep time
        return render(index) if render is not None else studio.next_frames()

    return EngineSource(engine, capture, getattr(studio, "close", None))


def rig_source(rig_path: str, body: Body, background: str | None, clock) -> EngineSource:
    """Live cameras (the rig's ``device`` fields) through the engine."""
    from mocap.model import Rig

    try:
        from app.live.capture import CameraSet, capture_plates, load_plates
    except ImportError as err:
        raise SourceUnavailable(f"--source rig: live capture (app.live.capture) cannot be "
                                f"imported: {err}") from None
    Engine = _engine_class()
    rig = Rig.load(rig_path)
    cams = CameraSet(rig)
    try:
        cams.wait_first()
        if not background:
            print("capturing the empty scene for 2 s: keep out of the cameras' view",
                  file=sys.stderr)
        plates = load_plates(background, rig) if background else capture_plates(cams, clock)
        engine = Engine(rig, body, plates)
    except BaseException:
        cams.close()
        raise
    return EngineSource(engine, lambda index: cams.latest()[0], cams.close,
                        lambda: cams.ended)


def register(sub) -> None:
    p = sub.add_parser("stream", help="drive an avatar live over VMC (OSC/UDP)")
    p.add_argument("--vmc", default="127.0.0.1:39539",
                   help="receiver HOST:PORT (default: %(default)s)")
    p.add_argument("--source", nargs="+", metavar=("KIND", "ARG"),
                   help="take TAKE_DIR | studio | rig RIG.yaml (default: take with "
                        "--poses, else studio)")
    p.add_argument("--poses", help="a pose recording to replay (instead of a take's truth)")
    p.add_argument("--loop", action="store_true", help="repeat a replay for ever")
    p.add_argument("--body", help="body.yaml (default: the take's, else configs/body.yaml)")
    p.add_argument("--program", default="kick,walk", help="studio motion program "
                   "(default: %(default)s)")
    p.add_argument("--seed", type=int, default=0, help="studio noise seed")
    p.add_argument("--studio-rig", help="the studio's rig (default: configs/studio.yaml)")
    p.add_argument("--studio-live", action="store_true",
                   help="render the studio frame by frame as it plays (default: its footage "
                        f"is rendered ahead, --frames or {STUDIO_SECONDS:g} s of it, cached "
                        "in ~/.cache/kickcap, and played as live cameras)")
    p.add_argument("--background", help="folder of <camera>.png empty-scene plates (rig)")
    p.add_argument("--fps", type=int, default=15, help="the clock (default: %(default)s)")
    p.add_argument("--frames", type=int, help="stop after this many frames")
    p.add_argument("--bone-positions", action="store_true",
                   help="send kickcap's skeleton's offsets as every bone's position (default: "
                        "rotations and the hips' position only, which any model takes)")
    p.add_argument("--direct", action="store_true",
                   help="the direct retargeting (each bone aimed at its landmark) instead "
                        "of the fit")
    add_smoothing_args(p, default_on=True)
    p.set_defaults(func=run)


def parse_source(args) -> tuple[str, str | None]:
    src = args.source or (["take"] if args.poses else ["studio"])
    kind, rest = src[0], src[1:]
    if kind not in KINDS:
        raise InputError(f"--source {kind!r}: expected one of {KINDS}")
    if len(rest) > 1:
        raise InputError(f"--source {kind}: one argument at most, got {rest}")
    arg = rest[0] if rest else None
    if kind == "rig" and arg is None:
        raise InputError("--source rig: give the rig file (--source rig RIG.yaml)")
    if kind == "take" and arg is None and not args.poses:
        raise InputError("--source take: give the take directory or --poses FILE")
    if kind == "studio" and arg is not None:
        raise InputError("--source studio takes no argument (use --rig for another rig)")
    return kind, arg


def make_source(kind: str, arg: str | None, args, clock):
    """``(source, body)`` for ``--source kind arg``."""
    take = Path(arg) if kind == "take" and arg else None
    if args.body:
        body = Body.load(args.body)
    elif take is not None and (take / "body.yaml").exists():
        body = Body.load(take / "body.yaml")
    else:
        body = Body.default()
    if kind == "take":
        path = Path(args.poses) if args.poses else take / "truth.jsonl"
        if not path.exists():
            raise OSError(f"{path}: no such recording (a take without truth.jsonl needs "
                          f"--poses FILE)")
        return ReplaySource(Recording.load(path), args.fps, loop=args.loop), body
    if kind == "studio":
        seconds = None if args.frames is None else args.frames / args.fps
        return studio_source(body, args.program, args.seed, args.studio_rig, seconds,
                             live=args.studio_live), body
    return rig_source(arg, body, args.background, clock), body


def run(args) -> int:
    from app.export.vmc import BackgroundSender, VmcSender, parse_target, run_stream
    from app.live.loop import RealClock
    from mocap.puppet import Skeleton

    host, port = parse_target(args.vmc)
    kind, arg = parse_source(args)
    clock = RealClock()
    source, body = make_source(kind, arg, args, clock)
    options = dict(smoothing=smoothing_params(args), bone_positions=args.bone_positions,
                   fit=False if args.direct else None)
    skeleton = Skeleton.from_body(body)
    if kind == "take":  # nothing else to run: the fit in this process
        sender = VmcSender.udp(skeleton, host, port, **options)
    else:  # the engine here, the fit and the sending on the other core
        sender = BackgroundSender(skeleton, host, port, **options)
    print(f"streaming VMC to {host}:{port} from {kind}{' ' + arg if arg else ''} at "
          f"{args.fps} fps{' (smoothed)' if args.smooth else ''}; Ctrl-C stops",
          file=sys.stderr)
    stats = None
    try:
        stats = run_stream(source, sender, clock, fps=args.fps, frames=args.frames)
    finally:
        source.close()
        sender.close()
        dropped = f", {stats.dropped} dropped" if stats is not None else ""
        busy = getattr(sender, "skipped", 0)
        skipped = f", {busy} skipped by the busy sender" if busy else ""
        print(f"sent {sender.frames} frames in {sender.bundles} bundles "
              f"({sender.bytes} bytes{dropped}, {sender.failed} refused; "
              f"{sender.untrusted} sent as not tracked{skipped})")
    return 0
