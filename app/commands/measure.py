"""``kickcap measure TAKE [--out body.yaml]``: the person's body from the take's first
second, in the initial pose (:mod:`mocap.engine.measure`); with ``--out``, saved as a
body file for ``--body``. Where the take has a body.yaml of its own (a studio take's
is its truth), each length is shown next to it."""

from __future__ import annotations

import json


def register(sub) -> None:
    p = sub.add_parser("measure", help="measure the person's body from a take's first "
                                       "second (the initial pose)")
    p.add_argument("take", help="take directory (docs/formats.md)")
    p.add_argument("--out", help="write the body here (YAML, as configs/body.yaml)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args) -> int:
    from app.take import Take
    from app.tracking import measure_take
    from mocap.engine.measure import HOLD_SECONDS

    take = Take.open(args.take)
    m = measure_take(take)
    own = take.body if take.has_body else None
    if args.out:
        m.body.save(args.out)
    if args.json:
        out = {"take": str(args.take), **m.header()}
        if own is not None:
            out["take_body"] = own.to_dict()
            out["error_mm"] = m.errors_mm(own)
        print(json.dumps(out, indent=1))
        return 0
    print(f"{args.take}: {m.height:.3f} m tall, from the head top over {m.frames} of the "
          f"first {m.of} frames ({HOLD_SECONDS:g} s; it wandered {m.spread * 1000:.0f} mm); "
          "the other lengths are the height's shares in configs/body.yaml")
    head = f"  {'length':16s} {'measured':>9s}"
    if own is not None:
        head += f" {'body.yaml':>10s} {'off mm':>7s}"
    print(head)
    errors = m.errors_mm(own) if own is not None else {}
    for k, v in m.body.to_dict().items():
        row = f"  {k:16s} {v:9.3f}"
        if own is not None:
            row += f" {getattr(own, k):10.3f} {errors[k]:+7.0f}"
        print(row)
    if args.out:
        print(f"wrote {args.out}")
    return 0
