"""Contact sheet: every camera's view of one instant, tiled into one labelled image."""

from __future__ import annotations

from collections.abc import Mapping

import cv2
import numpy as np


def contact_sheet(
    images: Mapping[str, np.ndarray], title: str = "", columns: int = 3, scale: float = 1.0
) -> np.ndarray:
    """Tile {camera: (H, W, 3) uint8 BGR} images, in the mapping's order.

    Each tile is labelled with its camera name; ``title`` goes in the first tile.
    Tiles take the first image's size times ``scale``; the result is (rows * h,
    columns * w, 3) uint8 BGR.
    """
    names = list(images)
    if not names:
        raise ValueError("contact_sheet: no images")
    h0, w0 = images[names[0]].shape[:2]
    w, h = max(1, int(round(w0 * scale))), max(1, int(round(h0 * scale)))
    columns = max(1, min(columns, len(names)))
    rows = -(-len(names) // columns)
    sheet = np.zeros((rows * h, columns * w, 3), np.uint8)
    for k, name in enumerate(names):
        tile = cv2.resize(images[name], (w, h), interpolation=cv2.INTER_AREA)
        label = f"{name}   {title}" if k == 0 and title else name
        (tw, th), base = cv2.getTextSize(label, cv2.FONT_HERSHEY_SIMPLEX, 0.5, 1)
        tile[4 : 12 + th + base, 4 : 12 + tw] //= 3  # a dark box behind the label
        cv2.putText(
            tile,
            label,
            (8, 8 + th),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.5,
            (255, 255, 255),
            1,
            cv2.LINE_AA,
        )
        r, c = divmod(k, columns)
        sheet[r * h : (r + 1) * h, c * w : (c + 1) * w] = tile
    return sheet
