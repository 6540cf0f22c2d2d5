"""Pictures of what the engine saw: each view with its silhouette contour, Lv maxima
and labelled features, the top view with the arm-free region and principal axis (the
paper's figs. 7 and 8)."""

from __future__ import annotations

import cv2
import numpy as np

from mocap.views import ViewRecord

COLOURS = {  # BGR
    "head": (0, 255, 255),
    "l_hand": (255, 80, 0),
    "r_hand": (0, 80, 255),
    "l_foot": (255, 200, 0),
    "r_foot": (0, 200, 255),
}


def draw_view(image: np.ndarray, rec: ViewRecord, title: str = "", scale: float = 1.0,
              resized: bool = False, skin_believed: bool = True) -> np.ndarray:
    """``image`` (H, W, 3) uint8 BGR resized by ``scale``, with the record drawn on it
    (``resized``: the image is already that size; the record's pixels are not). The skin
    blobs' ends are magenta squares, grey where the view's blobs are not believed
    (``skin_believed``, :class:`mocap.fusion.hands.SkinTrust`)."""
    if resized:
        out = image.copy()
    elif scale != 1.0:
        # a linear resize is ten times cheaper than INTER_AREA; at thumbnail sizes it looks
        # the same
        out = cv2.resize(image, None, fx=scale, fy=scale, interpolation=cv2.INTER_LINEAR)
    else:
        out = image.copy()
    s = scale
    if rec.role == "top" and rec.core is not None:
        core = rec.core if s == 1.0 else cv2.resize(rec.core, out.shape[1::-1],
                                                     interpolation=cv2.INTER_NEAREST)
        out[core > 0] = (0.5 * out[core > 0] + (0, 90, 0)).astype(np.uint8)
    if rec.contour is not None:
        cv2.polylines(out, [np.round(rec.contour * s).astype(np.int32)], True, (0, 255, 0), 1)
    for p in rec.maxima:
        cv2.circle(out, _pt(p * s), 4, (255, 255, 255), 1, cv2.LINE_AA)
    if rec.found:
        cv2.drawMarker(out, _pt(rec.centroid * s), (0, 0, 255), cv2.MARKER_CROSS, 12, 2)
        cv2.circle(out, _pt(rec.start * s), 3, (255, 0, 255), -1)
    if rec.axis is not None and rec.core_centroid is not None:
        c = rec.core_centroid * s
        for sgn in (-1, 1):
            cv2.line(out, _pt(c), _pt(c + sgn * 120 * s * rec.axis), (255, 0, 255), 2,
                     cv2.LINE_AA)
        normal = np.array([-rec.axis[1], rec.axis[0]])
        cv2.line(out, _pt(c - 60 * s * normal), _pt(c + 60 * s * normal), (255, 0, 255), 1,
                 cv2.LINE_AA)
    blob_colour = (255, 0, 255) if skin_believed else (150, 150, 150)
    for p in rec.colour_hands:
        q = _pt(p * s)
        cv2.rectangle(out, (q[0] - 5, q[1] - 5), (q[0] + 5, q[1] + 5), blob_colour, 2)
    font = 0.45 if s >= 0.75 else 0.4
    for name, p in rec.features.items():
        col = COLOURS.get(name, (255, 255, 255))
        cv2.circle(out, _pt(p * s), 7, col, 2, cv2.LINE_AA)
        cv2.putText(out, name, _pt(p * s + [8, -8]), cv2.FONT_HERSHEY_SIMPLEX, font, col, 1,
                    cv2.LINE_AA)
    label = title or rec.camera
    if rec.hidden:
        label += "  hidden: " + ",".join(rec.hidden)
    cv2.putText(out, label, (8, 22), cv2.FONT_HERSHEY_SIMPLEX, 0.6 if s >= 0.75 else 0.45,
                (255, 255, 255), 2 if s >= 0.75 else 1, cv2.LINE_AA)
    return out


def mosaic(images: list[np.ndarray], columns: int = 3, width: int = 1280) -> np.ndarray:
    """Tile images into one picture ``width`` pixels wide. Cells are the first image's
    size; an image of another size is scaled to fit its cell, centred (a rig may mix
    resolutions)."""
    h, w = images[0].shape[:2]
    rows = (len(images) + columns - 1) // columns
    canvas = np.zeros((rows * h, columns * w, 3), np.uint8)
    for i, img in enumerate(images):
        r, c = divmod(i, columns)
        if img.shape[:2] != (h, w):
            f = min(w / img.shape[1], h / img.shape[0])
            small = cv2.resize(img, (max(1, int(img.shape[1] * f)), max(1, int(img.shape[0] * f))),
                               interpolation=cv2.INTER_AREA)
            y0, x0 = (h - small.shape[0]) // 2, (w - small.shape[1]) // 2
            cell = np.zeros((h, w, 3), np.uint8)
            cell[y0 : y0 + small.shape[0], x0 : x0 + small.shape[1]] = small
            img = cell
        canvas[r * h : (r + 1) * h, c * w : (c + 1) * w] = img
    scale = width / canvas.shape[1]
    return cv2.resize(canvas, (width, int(round(canvas.shape[0] * scale))),
                      interpolation=cv2.INTER_AREA)


def debug_picture(frames: dict[str, np.ndarray], diag, caption: str = "") -> np.ndarray:
    """All views of one frame with the engine's records drawn, tiled, with a caption."""
    tiles = []
    for name, img in frames.items():
        if img is None:
            continue
        rec = diag.records.get(name)
        role = ""
        if name in diag.front:
            role = " [front]"
        elif name == diag.side:
            role = " [side]"
        if rec is None:
            tiles.append(img)
            continue
        believed = diag.skin_believed is None or name in diag.skin_believed
        tiles.append(draw_view(img, rec, name + role, skin_believed=believed))
    pic = mosaic(tiles)
    text = caption or (
        f"facing {diag.facing_deg:.0f} deg  hands {diag.hand_mode}  "
        f"{'LOST' if diag.lost else ''}"
    )
    cv2.putText(pic, text, (10, pic.shape[0] - 12), cv2.FONT_HERSHEY_SIMPLEX, 0.6,
                (255, 255, 255), 2, cv2.LINE_AA)
    return pic


def _pt(p) -> tuple[int, int]:
    return int(round(float(p[0]))), int(round(float(p[1])))
