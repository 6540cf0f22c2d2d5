"""The engine measured across varieties and motions (``kickcap matrix``).

Each cell is one studio take, ``kickcap studio --variety V --motion M --seconds S``,
rendered once into a cache keyed by those arguments; the engine tracks it as
``kickcap track`` does (it sees the images, the rig and the body file only), and its
poses are scored against the take's truth as ``kickcap eval`` scores them. A peer's
recordings (``kickcap peer``) can be scored on the same takes.

Tuning discipline: the engine's settings are chosen on varieties 1-999; figures are
reported on 1000 and up, which nobody tunes on.
"""

from __future__ import annotations

import json
import warnings
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from mocap.errors import InputError
from mocap.metrics import landmark_errors, summarize
from mocap.model import JOINTS, Body, PoseWriter, Recording

POOLED = tuple(j for j in JOINTS if j != "head")
"""The 13 landmarks of the pooled median (the head top is left out: a learned peer
has no crown)."""


@dataclass(frozen=True)
class Cell:
    variety: int
    motion: str
    seconds: float
    seed: int = 0

    @property
    def key(self) -> str:
        return f"v{self.variety}_{self.motion}_{self.seconds:g}s_seed{self.seed}"


def parse_varieties(text: str) -> list[int]:
    """``"1000-1023"``, ``"1,2,7-9"`` -> the numbers, in order."""
    out: list[int] = []
    for part in text.split(","):
        part = part.strip()
        try:
            if "-" in part:
                a, b = (int(x) for x in part.split("-", 1))
                if b < a:
                    raise ValueError
                out.extend(range(a, b + 1))
            else:
                out.append(int(part))
        except ValueError:
            raise InputError(f"--varieties: expected numbers and ranges like 1000-1023 or "
                             f"1,2,7-9, got {text!r}") from None
    if not out or min(out) < 0:
        raise InputError(f"--varieties: expected numbers >= 0, got {text!r}")
    return out


def render_cell(cell: Cell, cache: Path, progress: bool = False) -> Path:
    """The take of ``cell`` in ``cache`` (rendered now unless it is there, complete)."""
    from app.studio import Studio
    from app.studio.variety import draw, record_draw
    from app.take import write_take

    out = cache / cell.key
    done = out / ".complete"
    if done.exists():
        return out
    v = draw(cell.variety)
    with Studio(v.rig, v.body, program=cell.motion, seed=cell.seed, scene=v.scene) as studio:
        write_take(out, studio, cell.seconds, progress=progress)
    record_draw(out, v.scene, {"variety": cell.variety, "motion": cell.motion,
                               "seconds": cell.seconds, "seed": cell.seed, "drawn": v.summary})
    done.write_text(cell.key + "\n")
    return out


def track_take(take_dir: Path, poses_path: Path, processes: int = 2,
               stop_at: int | None = None, on_frame: Callable | None = None,
               body: Body | None = None) -> np.ndarray:
    """Run the engine over a take as ``kickcap track`` does and write its recording;
    ``(F, 14, 3)`` float64 positions, metres, world (NaN: not estimated).
    ``on_frame(i, frames, pose, diagnostics)`` is called for every frame. ``body``:
    default the take's (:func:`app.tracking.choose_body`)."""
    from app.take import Take
    from app.tracking import choose_body, engine_for, run_take
    from mocap.engine import EngineParams

    take = Take.open(take_dir)
    if body is None:
        body, _ = choose_body(take, None)
    engine = engine_for(take, body, EngineParams(processes=processes))
    out = []
    poses_path.parent.mkdir(parents=True, exist_ok=True)
    with engine, PoseWriter(poses_path, take.rig.fps, source="kickcap matrix") as writer:
        for i, (frames, pose, diag) in enumerate(run_take(take, engine, limit=stop_at)):
            writer.write(pose)
            out.append(pose.positions)
            if on_frame is not None:
                on_frame(i, frames, pose, diag)
    return np.stack(out)


def score(positions: np.ndarray, truth: np.ndarray) -> dict:
    """Per landmark median / p95 mm and share estimated, the pooled median over
    :data:`POOLED`, and the frame of the largest pooled error."""
    n = min(len(positions), len(truth))
    err = landmark_errors(positions[:n], truth[:n])  # (F, 14) mm, NaN: not estimated
    s = summarize(err)
    pooled = err[:, [JOINTS.index(j) for j in POOLED]]
    finite = pooled[np.isfinite(pooled)]
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a frame with nothing estimated
        per_frame = np.nanmedian(pooled, axis=1)
    worst = int(np.nanargmax(per_frame)) if np.any(np.isfinite(per_frame)) else 0
    return {
        "landmarks": {j: {"median_mm": _r(s[j]["median_mm"]), "p95_mm": _r(s[j]["p95_mm"]),
                          "estimated": round(float(s[j]["estimated"]), 4)} for j in JOINTS},
        "pooled_median_mm": _r(float(np.median(finite)) if len(finite) else float("nan")),
        "worst_frame": worst,
    }


def _r(x: float) -> float | None:
    return None if x is None or not np.isfinite(x) else round(float(x), 1)


def worst(takes: list[dict]) -> dict:
    """Per landmark, the take with the largest median: {name: {variety, motion, ...}}."""
    out = {}
    for j in JOINTS:
        rows = [t for t in takes if t["landmarks"][j]["median_mm"] is not None]
        missing = [t for t in takes if t["landmarks"][j]["median_mm"] is None]
        pick = missing[0] if missing else max(rows, key=lambda t: t["landmarks"][j]["median_mm"])
        out[j] = {"variety": pick["variety"], "motion": pick["motion"], **pick["landmarks"][j]}
    return out


def table(takes: list[dict], title: str) -> str:
    """A markdown table: a row a take, median / p95 mm a landmark, the share estimated
    where it is under 95 %."""
    head = "| take | pooled | " + " | ".join(JOINTS) + " |"
    lines = [f"**{title}** (median / p95 mm; share estimated where under 95 %)", "",
             head, "|" + "---|" * (len(JOINTS) + 2)]
    for t in takes:
        cells = []
        for j in JOINTS:
            s = t["landmarks"][j]
            if s["median_mm"] is None:
                cells.append("—")
                continue
            c = f"{s['median_mm']:.0f} / {s['p95_mm']:.0f}"
            if s["estimated"] < 0.95:
                c += f", {s['estimated']:.0%}"
            cells.append(c)
        pooled = t["pooled_median_mm"]
        lines.append(f"| {t['variety']} {t['motion']} | "
                     f"{'—' if pooled is None else f'{pooled:.0f}'} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def heat_map(takes: list[dict], path: Path, title: str) -> None:
    """Take x landmark picture of the median error (green 0 -> red 200 mm and more;
    grey: not estimated), with the numbers written in."""
    cw, ch, left, top = 64, 22, 150, 70
    img = np.full((top + ch * len(takes) + 10, left + cw * (len(JOINTS) + 1) + 10, 3), 255,
                  np.uint8)
    cv2.putText(img, title, (10, 22), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (0, 0, 0), 1, cv2.LINE_AA)
    for k, name in enumerate(("pooled", *JOINTS)):
        x = left + k * cw
        cv2.putText(img, name.replace("_", " ")[:9], (x + 2, top - 8), cv2.FONT_HERSHEY_SIMPLEX,
                    0.38, (0, 0, 0), 1, cv2.LINE_AA)
    for r, t in enumerate(takes):
        y = top + r * ch
        cv2.putText(img, f"{t['variety']} {t['motion']}", (6, y + 16), cv2.FONT_HERSHEY_SIMPLEX,
                    0.42, (0, 0, 0), 1, cv2.LINE_AA)
        values = [t["pooled_median_mm"]] + [t["landmarks"][j]["median_mm"] for j in JOINTS]
        for k, v in enumerate(values):
            x = left + k * cw
            if v is None:
                colour = (160, 160, 160)
            else:
                f = min(v / 200.0, 1.0)
                colour = (40, int(200 * (1 - f) + 40), int(230 * f + 25))  # BGR
            cv2.rectangle(img, (x, y), (x + cw - 2, y + ch - 2), colour, -1)
            cv2.putText(img, "-" if v is None else f"{v:.0f}", (x + 4, y + 15),
                        cv2.FONT_HERSHEY_SIMPLEX, 0.42, (255, 255, 255), 1, cv2.LINE_AA)
    if not cv2.imwrite(str(path), img):
        raise OSError(f"{path}: could not write the heat map")


def worst_frame_picture(take_dir: Path, frame: int, path: Path, caption: str,
                        processes: int = 2, body: Body | None = None) -> None:
    """The engine's debug picture (every view, its records drawn) at ``frame``, from a
    fresh run of the engine up to it (the engine is deterministic)."""
    from app.render.overlay import debug_picture

    shot: dict = {}

    def keep(i, frames, pose, diag):
        if i == frame:
            shot["pic"] = debug_picture(frames, diag, caption)

    track_take(take_dir, path.with_suffix(".jsonl"), processes, stop_at=frame + 1,
               on_frame=keep, body=body)
    path.with_suffix(".jsonl").unlink(missing_ok=True)
    if "pic" in shot and not cv2.imwrite(str(path), shot["pic"]):
        raise OSError(f"{path}: could not write the picture")


def truth_positions(take_dir: Path) -> np.ndarray:
    return Recording.load(Path(take_dir) / "truth.jsonl").positions


def measured_body(take_dir: Path) -> tuple[Body, dict]:
    """The person of a take measured (``--body measure``), and what the matrix row says
    of it: the measured height and each length's error against the take's truth body
    (mm); where it cannot be measured, the default body and why."""
    from app.take import Take
    from app.tracking import measure_take
    from mocap.engine.measure import MeasureError

    take = Take.open(take_dir)
    try:
        m = measure_take(take)
    except MeasureError as e:
        return Body.default(), {"measured": False, "why": str(e)}
    seen = m.header()["body_measured"]
    row = {"measured": True, "height": seen["height"], "passes": seen["passes"]}
    if take.has_body:
        row["error_mm"] = m.errors_mm(take.body)
    return m.body, row


def body_errors(rows: list[dict]) -> dict:
    """Per body length over the measured takes: median and largest |error| mm and the
    share within 20 mm of the truth body; ``not_measured``: the takes refused."""
    errs: dict[str, list[float]] = {}
    for r in rows:
        for k, v in r.get("body", {}).get("error_mm", {}).items():
            errs.setdefault(k, []).append(abs(v))
    out = {k: {"median_mm": round(float(np.median(v)), 1), "max_mm": round(max(v), 1),
               "within_20mm": round(float(np.mean(np.array(v) <= 20.0)), 3)}
           for k, v in errs.items()}
    out["not_measured"] = sum(1 for r in rows if r.get("body", {}).get("measured") is False)
    return out


def run(cells: Iterable[Cell], cache: Path, out: Path, processes: int = 2,
        peer: bool = False, progress: bool = True, worst_pictures: int = 4,
        measure: bool = False) -> dict:
    """Render, track and score every cell; write matrix.json, matrix.md, the heat
    map(s) and the worst takes' pictures into ``out``; the JSON object. ``measure``:
    each take tracked with the person measured from its first second
    (:func:`measured_body`) instead of its truth body.yaml."""
    from tqdm import tqdm

    cells = list(cells)
    out.mkdir(parents=True, exist_ok=True)
    engine_rows, peer_rows = [], []
    bodies: dict[str, Body | None] = {}  # cell -> the body it was tracked with (None: its own)
    bar = tqdm(cells, desc="matrix", unit="take", disable=not progress)
    for cell in bar:
        bar.set_postfix_str(cell.key)
        take = render_cell(cell, cache)
        truth = truth_positions(take)
        body, body_row = measured_body(take) if measure else (None, None)
        bodies[cell.key] = body
        est = track_take(take, out / "poses" / f"{cell.key}.jsonl", processes, body=body)
        engine_rows.append({"variety": cell.variety, "motion": cell.motion,
                            **score(est, truth),
                            **({"body": body_row} if body_row is not None else {})})
        if peer:
            from app.peers.mediapipe_pose import run_peer
            from app.take import Take

            path = cache / cell.key / "peer.jsonl"  # the peer does not change: cached
            if not path.exists():
                run_peer(Take.open(take), path.with_suffix(".part"), progress=False)
                path.with_suffix(".part").rename(path)
            peer_rows.append({"variety": cell.variety, "motion": cell.motion,
                              **score(Recording.load(path).positions, truth)})
    result = {"takes": engine_rows, "worst": worst(engine_rows)}
    if measure:
        result["body_errors"] = body_errors(engine_rows)
    md = [table(engine_rows, "kickcap engine")]
    heat_map(engine_rows, out / "heatmap.png", "kickcap engine: median error, mm")
    if peer:
        result["peer"] = {"takes": peer_rows, "worst": worst(peer_rows)}
        md.append(table(peer_rows, "peer: MediaPipe Pose per view + DLT"))
        result["versus"] = [{"variety": e["variety"], "motion": e["motion"],
                             "engine_mm": e["pooled_median_mm"], "peer_mm": q["pooled_median_mm"]}
                            for e, q in zip(engine_rows, peer_rows, strict=True)]
        heat_map(peer_rows, out / "heatmap_peer.png", "peer (MediaPipe + DLT): median, mm")
    ranked = sorted(engine_rows, key=lambda t: -(t["pooled_median_mm"] or 1e9))
    result["pictures"] = []
    for t in ranked[:worst_pictures]:
        cell = Cell(t["variety"], t["motion"], cells[0].seconds, cells[0].seed)
        pic = out / f"worst_{cell.key}.png"
        worst_frame_picture(cache / cell.key, t["worst_frame"], pic,
                            f"variety {t['variety']} {t['motion']}: frame {t['worst_frame']}, "
                            f"the largest pooled error", processes,
                            bodies[cell.key])
        result["pictures"].append(str(pic))
    (out / "matrix.json").write_text(json.dumps(result, indent=1))
    (out / "matrix.md").write_text("\n\n".join(md) + "\n")
    return result
