"""``kickcap rig RIG.yaml``: validate a rig file and describe its cameras."""

from __future__ import annotations

import numpy as np

from mocap.model import Rig


def register(sub) -> None:
    p = sub.add_parser("rig", help="check a rig file and print its cameras")
    p.add_argument("path", help="rig YAML (docs/formats.md)")
    p.set_defaults(func=run)


def run(args) -> int:
    rig = Rig.load(args.path)
    print(f"{args.path}: {len(rig)} cameras at {rig.fps} fps")
    for c in rig:
        w, h = c.size
        fov = np.degrees(2 * np.arctan(0.5 * w / c.K[0, 0]))
        x, y, z = c.center
        print(
            f"  {c.name:8s} {c.role:4s} {w}x{h}  hfov {fov:5.1f} deg  "
            f"centre ({x:+.3f}, {y:+.3f}, {z:+.3f}) m"
        )
    return 0
