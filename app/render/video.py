"""Write a physics run to a video: a hook that renders every frame (``--video``).

The picture is :class:`app.render.scene.SceneRenderer`'s; on top of it goes a small
caption (the time, and for a moment after each event what it was: the kick's speeds,
GOAL, OUT). Events are what the physics hooks found; nothing is detected here.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from physics.hooks import Hook

CAPTION_S = 1.2  # seconds an event stays on screen


def caption(img: np.ndarray, lines: list[str]) -> None:
    """Draw text lines at the top left of a BGR image, in place, on a dark band."""
    if not lines:
        return
    font, scale = cv2.FONT_HERSHEY_SIMPLEX, 0.5
    width = max(cv2.getTextSize(t, font, scale, 1)[0][0] for t in lines)
    h = 8 + 20 * len(lines)
    band = img[:h, : min(img.shape[1], width + 16)]
    band[:] = (band * 0.45).astype(np.uint8)
    for i, text in enumerate(lines):
        cv2.putText(img, text, (8, 19 + 20 * i), font, scale, (255, 255, 255), 1, cv2.LINE_AA)


def describe(event) -> str:
    d = event.data
    if event.type == "kick":
        speed = float(np.linalg.norm(d["ball_velocity"]))
        return f"KICK {d['bone']}: foot {d['foot_speed']:.1f} m/s, ball {speed:.1f} m/s"
    if event.type == "goal":
        return "GOAL!"
    return f"OUT ({d['line'].replace('_', ' ')})"


class VideoHook(Hook):
    """Renders the world after every frame and appends it to an mp4 (``mp4v``).

    Args:
        path: output file. size: (width, height) pixels. fps: frames per second
            (the physics frame rate). renderer: a SceneRenderer to use (default: one
            made on the first frame).
    """

    def __init__(self, path: str | Path, size=(640, 360), fps: float = 15.0, renderer=None) -> None:
        self.path = Path(path)
        self.size = (int(size[0]), int(size[1]))
        self.fps = fps
        self.renderer = renderer
        self.frames = 0
        self._writer = None
        self._recent: list = []

    def on_event(self, world, event) -> None:
        self._recent.append(event)

    def after_step(self, world, events) -> None:
        if self.renderer is None:
            from app.render.scene import SceneRenderer

            self.renderer = SceneRenderer(self.size)
        if self._writer is None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._writer = cv2.VideoWriter(str(self.path), cv2.VideoWriter_fourcc(*"mp4v"),
                                           self.fps, self.size)
            if not self._writer.isOpened():
                raise OSError(f"{self.path}: cannot write an mp4 video here")
        img = self.renderer.render(world.state())
        self._recent = [e for e in self._recent if world.t - e.t < CAPTION_S]
        caption(img, [f"t {world.t:6.2f} s"] + [describe(e) for e in self._recent])
        self._writer.write(img)
        self.frames += 1
        self.last_frame = img

    def close(self) -> None:
        if self._writer is not None:
            self._writer.release()
            self._writer = None
