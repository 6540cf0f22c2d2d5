"""The session's picture made in its own process, one frame behind the loop.

Drawing the pitch (Mesa's llvmpipe rasterises it on the CPU) and encoding the video
take about as long as the engine's half of a frame, and in one process they would
share one interpreter lock with it (a render thread starves: measured, one picture in
400 ms while the loop ran). :class:`PictureProcess` runs the scene renderer, the HUD,
the video writer and the window in a spawned child: the loop hands it the world's
state, the camera strip and the HUD's text for frame k and goes on to frame k+1 while
the child draws k (the camera strip too: the loop only shrinks the views to tiles).
The loop waits only when the child is still drawing k-1 (a pipe
holds one frame), so a picture that takes too long still shows as frame time, never as
an unbounded queue. The pictures are the ones :class:`app.live.session.Session` draws
in-process, pixel for pixel.

With ``give_way`` the loop never waits for the picture: a frame handed over while the
child still draws the one before is not drawn, and the video shows the picture before
it once more in its place (the video keeps the loop's time). On a machine too slow for
both, the cores go to the engine and the physics, and the picture is what gives.
With ``niceness`` (``kickcap demo``: 19, the least priority) the child asks the
operating system for less of the CPU: it draws in whatever time the loop and the
engine leave, so on a machine with no time to spare it does not take the engine's
share and then give way (measured: docs/design.md, "Where the work runs").
"""

from __future__ import annotations

import multiprocessing as mp

import cv2
import numpy as np

GOAL_BANNER_S = 2.0
"""How long the goal banner stays up, seconds."""


def hud(img: np.ndarray, lines: list[str]) -> None:
    """Text lines at the top left, on a darkened band, in place."""
    font, scale = cv2.FONT_HERSHEY_SIMPLEX, 0.55
    width = max(cv2.getTextSize(t, font, scale, 1)[0][0] for t in lines) + 16
    band = img[: 10 + 22 * len(lines), :width]
    band[:] = (band * 0.4).astype(np.uint8)
    for i, t in enumerate(lines):
        cv2.putText(img, t, (8, 24 + 22 * i), font, scale, (255, 255, 255), 1, cv2.LINE_AA)


def banner(img: np.ndarray, text: str) -> None:
    """Big text in the middle of the picture, on a dark band, in place."""
    font, scale, thick = cv2.FONT_HERSHEY_DUPLEX, 1.6, 3
    (tw, th), _ = cv2.getTextSize(text, font, scale, thick)
    h, w = img.shape[:2]
    x, y = (w - tw) // 2, h // 2 + th // 2
    band = img[max(0, y - th - 14): min(h, y + 16), :]
    band[:] = (band * 0.35).astype(np.uint8)
    cv2.putText(img, text, (x, y), font, scale, (40, 220, 255), thick, cv2.LINE_AA)


def compose(renderer, state, strip: np.ndarray, lines: list[str],
            banner_text: str | None) -> np.ndarray:
    """The session's picture: the pitch with the HUD (and a banner), the strip under it."""
    pic = renderer.render(state)
    hud(pic, lines)
    if banner_text:
        banner(pic, banner_text)
    return np.vstack([pic, strip]) if strip is not None else pic


def _child(conn, size, video, fps, lp_threads, give_way, niceness) -> None:
    import os

    if niceness and hasattr(os, "nice"):  # (Unix; elsewhere the child keeps its share)
        os.nice(niceness)
    if lp_threads is not None:  # Mesa llvmpipe's render threads in this process
        os.environ["LP_NUM_THREADS"] = str(lp_threads)
    import cv2

    from app.live.session import draw_strip
    from app.render.scene import SceneRenderer

    renderer = SceneRenderer(size=size)
    writer = None
    frames, last, best, best_score = 0, None, None, -np.inf
    conn.send("ready")
    try:
        while True:
            msg = conn.recv()
            repeat = msg[-1]  # frames not drawn since the last: the last picture again
            if writer is not None:
                for _ in range(repeat):
                    writer.write(last)
            if msg[0] is None:
                break
            state, tiles, lines, banner_text, score, _ = msg
            strip = draw_strip(tiles, size[0]) if tiles else None
            pic = compose(renderer, state, strip, lines, banner_text)
            if video is not None:
                if writer is None:
                    h, w = pic.shape[:2]
                    writer = cv2.VideoWriter(video, cv2.VideoWriter_fourcc(*"mp4v"), fps, (w, h))
                writer.write(pic)
            frames += 1
            last = pic
            if score is not None and score > best_score:
                best, best_score = pic, score
            if give_way:
                conn.send("drawn")
        conn.send((frames, last, best))
    finally:
        if writer is not None:
            writer.release()
        conn.close()


class PictureProcess:
    """The picture and the video of a session, in a child process (a window stays
    in the loop's process: ``kickcap demo --window`` draws there).

    Args:
        size: (width, height) of the pitch picture. video: an .mp4 path or None.
        fps: the video's frame rate.
        lp_threads: Mesa llvmpipe's threads in the child (0: rasterise on the child's
            own thread, leaving the other core to the loop; None: Mesa's default).
        give_way: never wait for the child: a frame submitted while it still draws
            the one before is not drawn (:attr:`repeated` counts them; the video
            shows the picture before again).
        niceness: how much lower the child's CPU priority is than the loop's (Unix
            nice, 0-19; 0: the same), so that the engine's processes come first.

    ``submit`` one frame at a time; ``close`` waits for the last picture and returns
    (frames drawn, the last picture, the best picture).
    """

    def __init__(self, size=(640, 360), video: str | None = None, fps: float = 15.0,
                 lp_threads: int | None = 0, give_way: bool = False,
                 niceness: int = 0) -> None:
        self.size = (int(size[0]), int(size[1]))
        self.give_way = give_way
        self.repeated = 0  # frames submitted and not drawn (give_way)
        self._drawing = False  # a frame handed over, its "drawn" not yet read
        self._owed = 0  # frames not drawn since the last handed over
        ctx = mp.get_context("spawn")
        self._conn, child = ctx.Pipe()
        self._proc = ctx.Process(target=_child, daemon=True, name="kickcap-picture",
                                 args=(child, self.size, None if video is None else str(video),
                                       float(fps), lp_threads, give_way, int(niceness)))
        self._proc.start()
        child.close()
        if not self._conn.poll(60) or self._conn.recv() != "ready":
            self._proc.terminate()
            raise RuntimeError("the picture process did not start")
        self.result: tuple | None = None

    def submit(self, state, tiles: list, lines: list[str], banner_text: str | None,
               score: float | None = None) -> None:
        """Hand over frame k (returns once the child has taken it: when it is done
        with frame k-1): the world's state, the camera strip's
        :func:`~app.live.session.strip_tiles` (drawn there), the HUD's lines and
        banner. ``score``: the frame with the highest is kept as the best. With
        ``give_way``, returns at once, and the frame is not drawn if the child is
        still drawing the one before."""
        if not self.ready():
            self.skip()
            return
        self._conn.send((state, tiles, lines, banner_text, score, self._owed))
        self._owed, self._drawing = 0, self.give_way

    def ready(self) -> bool:
        """Whether a frame submitted now is drawn (always, without ``give_way``): the
        caller may then skip making a frame that would not be (:meth:`skip`)."""
        if not (self.give_way and self._drawing):
            return True
        if not self._conn.poll():
            return False
        self._conn.recv()  # "drawn"
        self._drawing = False
        return True

    def skip(self) -> None:
        """A frame not drawn: the video shows the one before again in its place."""
        self.repeated += 1
        self._owed += 1

    def close(self) -> tuple[int, np.ndarray | None, np.ndarray | None]:
        if self.result is None:
            try:
                if self._drawing:
                    self._conn.recv()  # "drawn"
                self._conn.send((None, self._owed))
                frames, last, best = self._conn.recv()
            except (EOFError, BrokenPipeError, OSError):
                frames, last, best = 0, None, None
            self._proc.join(timeout=10)
            if self._proc.is_alive():
                self._proc.terminate()
            self._conn.close()
            self.result = (frames, last, best)
        return self.result

    def __enter__(self) -> PictureProcess:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
