"""``kickcap eval TAKE_DIR [--poses poses.jsonl] [--json]``: accuracy against truth.jsonl.

``kickcap eval --truth R.truth.jsonl --poses R.jsonl``: a recording against a truth
recording, frame for frame (what ``kickcap play --studio --record R.jsonl`` writes);
only the frames where the truth has the person in view count.
"""

from __future__ import annotations

import json
import sys

import numpy as np

from app.tracking import BODY_HELP, MEASURE, choose_body, engine_for, run_take
from mocap.engine import LIMB_METHODS, EngineParams
from mocap.errors import InputError
from mocap.metrics import LIMB_CHAINS, ik_limbs, landmark_errors, summarize
from mocap.model import JOINTS, Recording
from mocap.model import J as JI


def register(sub) -> None:
    p = sub.add_parser("eval", help="compare estimated poses with a take's truth.jsonl")
    p.add_argument("take", nargs="?", help="take directory with truth.jsonl")
    p.add_argument("--truth", help="a truth recording instead of a take (with --poses)")
    p.add_argument("--poses", help="a recording to evaluate (default: run the engine now)")
    p.add_argument("--body", help=BODY_HELP + "; with --truth: configs/body.yaml")
    p.add_argument("--limbs", choices=LIMB_METHODS, default=EngineParams.limb_method)
    p.add_argument("--frames", type=int, help="only the first N frames")
    p.add_argument("--processes", type=int, default=2, choices=(1, 2),
                   help="engine processes when it runs now (default %(default)s)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def evaluate(take, body, poses=None, limbs="paper", frames=None, progress=False,
             processes=1) -> dict:
    """Errors of a recording (or of the engine run now) against the take's truth."""
    truth = take.truth
    if truth is None:
        raise InputError(f"{take.dir}: no truth.jsonl to evaluate against")
    if poses is None:
        engine = engine_for(take, body, EngineParams(limb_method=limbs, processes=processes))
        est, lost = [], 0
        with engine:
            for _, pose, diag in run_take(take, engine, progress=progress, limit=frames):
                est.append(pose.positions)
                lost += diag.lost
        est = np.stack(est)
    else:
        est, lost = poses.positions[:frames], None
    result = {"take": str(take.dir), **score(est, truth.positions, body),
              "lost_frames": lost,
              "limbs": limbs if poses is None else (poses.header.get("limbs") or "recording")}
    return result


def score(est: np.ndarray, gt: np.ndarray, body) -> dict:
    """Per-landmark errors of ``est`` (F, 14, 3) against ``gt``, frame for frame, over
    the frames where the truth has anyone in view; the elbows and knees also against
    analytic IK from the same hands, feet and trunk."""
    gt = gt[: len(est)]
    est = est[: len(gt)]
    in_view = np.isfinite(gt).all(axis=2).any(axis=1)
    est, gt = est[in_view], gt[in_view]
    err = landmark_errors(est, gt)
    ik = np.stack([ik_limbs(p, body) for p in est])
    ik_err = 1000 * np.linalg.norm(ik - gt[:, [JI[c[0]] for c in LIMB_CHAINS]], axis=2)
    return {
        "frames": int(len(est)),
        "frames_out_of_view": int((~in_view).sum()),
        "landmarks": summarize(err),
        "limbs_vs_ik": {
            c[0]: {
                "silhouette_median_mm": _med(err[:, JI[c[0]]]),
                "ik_median_mm": _med(ik_err[:, k]),
            }
            for k, c in enumerate(LIMB_CHAINS)
        },
    }


def _med(e):
    e = e[np.isfinite(e)]
    return float(np.median(e)) if len(e) else float("nan")


def run(args) -> int:
    from app.take import Take
    from mocap.model import Body

    if args.truth:
        if not args.poses:
            raise InputError("--truth: give the recording to score with --poses")
        truth, poses = Recording.load(args.truth), Recording.load(args.poses)
        if args.body == MEASURE:
            raise InputError("--body measure: give a take directory (the person is "
                             "measured from its frames), not --truth and --poses")
        body = Body.load(args.body) if args.body else Body.default()
        est = poses.positions[: args.frames]
        result = {"truth": args.truth, "poses": args.poses,
                  **score(est, truth.positions, body)}
        where = args.truth
    elif args.take:
        take = Take.open(args.take)
        body, _ = choose_body(take, args.body, EngineParams(processes=args.processes),
                              warn=lambda t: print(f"kickcap eval: warning: {t}",
                                                   file=sys.stderr))
        poses = Recording.load(args.poses) if args.poses else None
        result = evaluate(take, body, poses, args.limbs, args.frames, progress=not args.json,
                          processes=args.processes)
        where = args.take
    else:
        raise InputError("eval: give a take directory, or --truth and --poses")
    if args.json:
        print(json.dumps(result, indent=1))
        return 0
    print(f"{where}: {result['frames']} frames in view"
          + (f" ({result['frames_out_of_view']} out of view left out)"
             if result["frames_out_of_view"] else "")
          + (f", limbs: {result['limbs']}" if "limbs" in result else ""))
    print(f"{'landmark':12s} {'mean':>7s} {'median':>7s} {'p95':>7s} {'<50mm':>6s} "
          f"{'<100mm':>6s} {'estim.':>6s}")
    for name in JOINTS:
        s = result["landmarks"][name]
        print(f"{name:12s} {s['mean_mm']:7.1f} {s['median_mm']:7.1f} {s['p95_mm']:7.1f} "
              f"{s['under_50']:6.1%} {s['under_100']:6.1%} {s['estimated']:6.1%}")
    print("elbows and knees, median mm: silhouette method vs analytic IK (the paper's fig. 10)")
    for name, s in result["limbs_vs_ik"].items():
        print(f"  {name:10s} {s['silhouette_median_mm']:7.1f} vs {s['ik_median_mm']:7.1f}")
    return 0
