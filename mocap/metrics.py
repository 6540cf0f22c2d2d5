"""Accuracy figures of estimated poses against ground truth (for ``kickcap eval``)."""

from __future__ import annotations

import numpy as np

from mocap.fusion.limbs import ik_joint, limb_circle
from mocap.model.body import Body
from mocap.model.pose import JOINTS
from mocap.model.pose import J as JI

LIMB_CHAINS = (  # joint, root, tip, l1 field, l2 field
    ("l_elbow", "l_shoulder", "l_hand", "upper_arm", "forearm"),
    ("r_elbow", "r_shoulder", "r_hand", "upper_arm", "forearm"),
    ("l_knee", "l_hip", "l_foot", "thigh", "shank"),
    ("r_knee", "r_hip", "r_foot", "thigh", "shank"),
)


def landmark_errors(est: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """(F, 14, 3) estimates and truth, metres -> (F, 14) errors in millimetres (NaN where
    the estimate is unknown)."""
    return 1000.0 * np.linalg.norm(est - truth, axis=2)


def summarize(errors_mm: np.ndarray, names=JOINTS) -> dict[str, dict[str, float]]:
    """Per landmark: mean, median, p95 (mm, over estimated frames), the share of all
    frames under 50 and 100 mm, and the share of frames estimated at all."""
    out = {}
    n = len(errors_mm)
    for j, name in enumerate(names):
        e = errors_mm[:, j]
        ok = np.isfinite(e)
        ev = e[ok]
        out[name] = {
            "mean_mm": float(ev.mean()) if ok.any() else float("nan"),
            "median_mm": float(np.median(ev)) if ok.any() else float("nan"),
            "p95_mm": float(np.percentile(ev, 95)) if ok.any() else float("nan"),
            "under_50": float(np.sum(ev < 50) / n) if n else float("nan"),
            "under_100": float(np.sum(ev < 100) / n) if n else float("nan"),
            "estimated": float(ok.mean()) if n else float("nan"),
        }
    return out


def facing_from_shoulders(positions: np.ndarray) -> np.ndarray:
    """(14, 3) pose -> (3,) horizontal unit facing from the shoulder line (Z up)."""
    left = positions[JI["l_shoulder"]] - positions[JI["r_shoulder"]]
    f = np.cross(left, [0.0, 0.0, 1.0])
    f[2] = 0.0
    n = np.linalg.norm(f)
    return f / n if n > 1e-9 else np.full(3, np.nan)


def ik_pole(joint: str, facing: np.ndarray) -> np.ndarray:
    """The analytic-IK bending direction: elbows down and a little back and out,
    knees forward."""
    up = np.array([0.0, 0.0, 1.0])
    if "elbow" in joint:
        left = np.cross(up, facing)
        side = 1.0 if joint.startswith("l_") else -1.0
        return -up - 0.5 * facing + 0.3 * side * left
    return facing


def ik_limbs(positions: np.ndarray, body: Body, facing: np.ndarray | None = None) -> np.ndarray:
    """Elbows and knees by analytic IK from a pose's roots and tips: (4, 3), NaN where a
    root or tip is unknown. Rows follow :data:`LIMB_CHAINS`."""
    if facing is None:
        facing = facing_from_shoulders(positions)
    out = np.full((len(LIMB_CHAINS), 3), np.nan)
    if not np.all(np.isfinite(facing)):
        return out
    for k, (joint, root, tip, f1, f2) in enumerate(LIMB_CHAINS):
        r, h = positions[JI[root]], positions[JI[tip]]
        if np.all(np.isfinite(r)) and np.all(np.isfinite(h)):
            c = limb_circle(r, h, getattr(body, f1), getattr(body, f2))
            out[k] = ik_joint(c, ik_pole(joint, facing))
    return out
