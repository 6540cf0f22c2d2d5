"""``kickcap matrix``: the engine across seeded studio varieties and motions."""

from __future__ import annotations

import json
import time
from pathlib import Path

from mocap.errors import InputError


def register(sub) -> None:
    p = sub.add_parser("matrix", help="measure the engine across studio varieties x motions")
    p.add_argument("--varieties", default="1000-1023",
                   help="variety numbers and ranges (default %(default)s; settings are tuned "
                        "on 1-999, figures reported on 1000 and up)")
    p.add_argument("--motions", default="walk,kick,punch,dance_a", help="default %(default)s")
    p.add_argument("--seconds", type=float, default=8.0, help="take length (default 8)")
    p.add_argument("--seed", type=int, default=0, help="sensor-noise seed (default 0)")
    p.add_argument("--out", default="out/matrix", help="results folder (default %(default)s)")
    p.add_argument("--cache", help="rendered takes, kept between runs (default OUT/takes)")
    p.add_argument("--processes", type=int, default=2, choices=(1, 2))
    p.add_argument("--peer", action="store_true",
                   help="also score the MediaPipe peer on the same takes (pip install -e "
                        "'.[peers]')")
    p.add_argument("--pictures", type=int, default=4, help="worst takes to picture (default 4)")
    p.add_argument("--body", choices=("take", "measure"), default="take",
                   help="take: each take's own body.yaml (its truth); measure: the person "
                        "measured from the take's first second (default %(default)s)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args) -> int:
    from app.matrix import Cell, parse_varieties, table
    from app.matrix import run as run_matrix
    from app.studio.program import clip_names

    varieties = parse_varieties(args.varieties)
    motions = [m.strip() for m in args.motions.split(",") if m.strip()]
    unknown = [m for m in motions if m not in clip_names()]
    if unknown or not motions:
        raise InputError(f"--motions: unknown motion {unknown[0] if unknown else '(none)'!r}; "
                         f"the motions are {', '.join(clip_names())}")
    if args.seconds <= 0:
        raise InputError(f"--seconds: expected a positive number, got {args.seconds}")
    out = Path(args.out)
    cache = Path(args.cache) if args.cache else out / "takes"
    cells = [Cell(v, m, args.seconds, args.seed) for v in varieties for m in motions]
    t0 = time.perf_counter()
    result = run_matrix(cells, cache, out, args.processes, args.peer, progress=not args.json,
                        worst_pictures=args.pictures, measure=args.body == "measure")
    result["seconds_taken"] = round(time.perf_counter() - t0, 1)
    if args.json:
        print(json.dumps(result, indent=1))
        return 0
    print(table(result["takes"], "kickcap engine"))
    print()
    if "peer" in result:
        print(table(result["peer"]["takes"], "peer: MediaPipe Pose per view + DLT"))
        print()
    pooled = [t["pooled_median_mm"] for t in result["takes"] if t["pooled_median_mm"]]
    print(f"engine: pooled median over the takes' pooled medians {_median(pooled)} mm")
    if "versus" in result:
        v = result["versus"]
        wins = sum(1 for x in v if x["engine_mm"] is not None and x["peer_mm"] is not None
                   and x["engine_mm"] < x["peer_mm"])
        peer = [x["peer_mm"] for x in v if x["peer_mm"]]
        print(f"peer: {_median(peer)} mm; the engine's pooled median below the peer's on "
              f"{wins} of {len(v)} takes")
    if "body_errors" in result:
        b = result["body_errors"]
        print(f"measured bodies ({b['not_measured']} takes not measured), |error| against "
              "the truth body, mm: median / largest, share within 20 mm")
        for k, e in b.items():
            if k != "not_measured":
                print(f"  {k:16s} {e['median_mm']:5.1f} / {e['max_mm']:5.1f}  "
                      f"{e['within_20mm']:.0%}")
    print("worst take per landmark (engine, median / p95 mm, share estimated):")
    for name, w in result["worst"].items():
        med = "not estimated" if w["median_mm"] is None else \
            f"{w['median_mm']:.0f} / {w['p95_mm']:.0f}"
        print(f"  {name:11s} {w['variety']} {w['motion']:8s} {med}, {w['estimated']:.0%}")
    print(f"wrote {out}/matrix.json, matrix.md, heatmap.png and {len(result['pictures'])} "
          f"worst-take pictures in {result['seconds_taken']:.0f} s")
    return 0


def _median(values: list[float]) -> str:
    import statistics

    return f"{statistics.median(values):.0f}" if values else "-"
