"""``kickcap demo``: the main job on the built-in virtual studio.

Until the studio, engine and physics exist, it runs the end-to-end slice that does:
load the studio rig, project a standing person's landmarks into every camera, add
0.5 px noise and triangulate them back, and report the 3D error.
"""

from __future__ import annotations

import numpy as np

from mocap.body import Body
from mocap.rig import Rig

DEFAULT_RIG = "configs/studio.yaml"


def register(sub) -> None:
    p = sub.add_parser("demo", help="run the main job on the built-in virtual studio")
    p.add_argument("--rig", default=DEFAULT_RIG)
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(func=run)


def run(args) -> int:
    rig = Rig.load(args.rig)
    body = Body.default()
    rng = np.random.default_rng(args.seed)
    pts = np.array(
        [
            [0.0, 0.0, body.height],
            [0.0, 0.0, body.torso_height],
            [-body.shoulder_width / 2, 0.0, body.shoulder_z],
            [body.shoulder_width / 2, 0.0, body.shoulder_z],
        ]
    )
    px = rig.project(pts) + rng.normal(0.0, 0.5, size=(len(rig), len(pts), 2))
    est, err = rig.triangulate(px)
    e_mm = 1000 * np.linalg.norm(est - pts, axis=1)
    print(f"kickcap demo (foundation slice): rig {args.rig}, {len(rig)} cameras")
    print(f"  4 landmarks of a standing {body.height:.2f} m person, 0.5 px noise:")
    print(f"  triangulation error {e_mm.mean():.2f} mm mean, reprojection {np.mean(err):.2f} px")
    return 0
