"""``kickcap board --out board.png [--spec board.yaml]``: a print-ready ChArUco board.

Draws the board of ``--spec`` (default ``configs/board.yaml``; ``--squares``,
``--square``, ``--marker``, ``--dictionary`` override its fields) at ``--dpi``, with a
white margin and a caption, and saves its spec beside the PNG (``board.png`` ->
``board.yaml``): the file ``kickcap calibrate --board`` needs. The PNG carries its
resolution (a pHYs chunk), so printing at 100 % gives the spec's sizes.
"""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

from mocap.errors import InputError

DEFAULT_SPEC = Path(__file__).resolve().parents[2] / "configs" / "board.yaml"
MARGIN_M = 0.015  # white border around the squares, metres (the caption sits in it)
ISO_A = [(f"A{i}", 1189 / 2 ** (i / 2), 841 / 2 ** (i / 2)) for i in range(6)]  # long, short mm


def register(sub) -> None:
    p = sub.add_parser("board", help="draw a print-ready ChArUco calibration board")
    p.add_argument("--out", required=True, help="PNG to write; its spec goes beside it (.yaml)")
    p.add_argument("--spec", help=f"board spec to draw (default: {DEFAULT_SPEC.name} in "
                   f"configs/)")
    p.add_argument("--squares", help="override: COLSxROWS, e.g. 7x5")
    p.add_argument("--square", type=float, help="override: square side, metres")
    p.add_argument("--marker", type=float, help="override: marker side, metres")
    p.add_argument("--dictionary", help="override: OpenCV dictionary, e.g. DICT_4X4_50")
    p.add_argument("--dpi", type=float, default=150.0, help="print resolution (default 150)")
    p.set_defaults(func=run)


def paper_for(width_mm: float, height_mm: float) -> str:
    """The smallest ISO A sheet that holds a width x height mm image."""
    long, short = max(width_mm, height_mm), min(width_mm, height_mm)
    fits = [name for name, a, b in ISO_A if long <= a + 0.5 and short <= b + 0.5]
    return fits[-1] if fits else "larger than A0 (print in tiles, or use smaller squares)"


def png_with_dpi(png: bytes, dpi: float) -> bytes:
    """Insert a pHYs chunk (pixels per metre) after the IHDR chunk of a PNG."""
    ppm = int(round(dpi / 0.0254))
    body = b"pHYs" + struct.pack(">IIB", ppm, ppm, 1)
    chunk = struct.pack(">I", 9) + body + struct.pack(">I", zlib.crc32(body) & 0xFFFFFFFF)
    end = 8 + 4 + 4 + 13 + 4  # signature, IHDR length, type, data, crc
    return png[:end] + chunk + png[end:]


def _spec(args):
    from mocap.calibration import BoardError, BoardSpec

    spec = BoardSpec.load(args.spec or DEFAULT_SPEC)
    data = spec.to_dict()
    if args.squares:
        try:
            cols, rows = (int(v) for v in args.squares.lower().split("x"))
        except ValueError:
            raise BoardError(f"--squares: expected COLSxROWS such as 7x5, got "
                             f"{args.squares!r}") from None
        data["squares"] = [cols, rows]
    for key in ("square", "marker", "dictionary"):
        if getattr(args, key) is not None:
            data[key] = getattr(args, key)
    return BoardSpec.from_dict(data, source="board options")


def run(args) -> int:
    import cv2
    import numpy as np

    spec = _spec(args)
    if not 30 <= args.dpi <= 1200:
        raise InputError(f"--dpi: expected 30-1200, got {args.dpi}")
    px_per_m = args.dpi / 0.0254
    px_sq = int(round(spec.square * px_per_m))
    margin = int(round(MARGIN_M * px_per_m))
    img = spec.image(px_sq, margin)
    caption = (f"kickcap calibration board: {spec.describe()}. Print at 100 % "
               f"(no fit-to-page); a square must measure {spec.square * 1000:.0f} mm.")
    scale = 0.45 * margin / 22.0  # Hershey simplex is ~22 px tall at scale 1
    (tw, _), _ = cv2.getTextSize(caption, cv2.FONT_HERSHEY_SIMPLEX, scale, 1)
    if tw > img.shape[1] - 2 * margin:
        scale *= (img.shape[1] - 2 * margin) / tw
    cv2.putText(img, caption, (margin, img.shape[0] - int(0.3 * margin)),
                cv2.FONT_HERSHEY_SIMPLEX, scale, 100, max(1, int(scale * 1.5)), cv2.LINE_AA)
    out = Path(args.out)
    if out.suffix.lower() != ".png":
        raise InputError(f"--out {out}: expected a .png file name")
    out.parent.mkdir(parents=True, exist_ok=True)
    ok, buf = cv2.imencode(".png", img)
    if not ok:
        raise OSError(f"{out}: cannot encode the board image")
    out.write_bytes(png_with_dpi(buf.tobytes(), args.dpi))
    yaml_path = out.with_suffix(".yaml")
    w_mm, h_mm = (np.array(img.shape[1::-1]) / px_per_m * 1000).round()
    paper = paper_for(w_mm, h_mm)
    spec.save(yaml_path, comment=(
        f"Spec of {out.name}: {spec.describe()}.\n"
        f"Printed at 100 % it is {w_mm:.0f} x {h_mm:.0f} mm ({paper}). Measure a square "
        f"after printing and\nput the measured length in 'square' (scale 'marker' "
        f"alike): the rig's scale comes from it.\nFields: squares = [columns, rows]; "
        f"square, marker in metres; dictionary = OpenCV's name."))
    print(f"{out}: {spec.describe()}")
    print(f"  {img.shape[1]} x {img.shape[0]} px at {args.dpi:g} dpi = {w_mm:.0f} x "
          f"{h_mm:.0f} mm: print on {paper} at 100 % scale, mount it flat")
    print(f"  measure one square: it must be {spec.square * 1000:.0f} mm (else put the "
          f"measured size in {yaml_path.name})")
    print(f"{yaml_path}: its spec, for kickcap calibrate --board {yaml_path}")
    return 0
