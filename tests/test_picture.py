"""The session's picture in its own process: the same pixels as in the loop's process,
the best picture kept, and the video written."""

import os

import cv2
import numpy as np
import psutil

from app.live.picture import PictureProcess, compose
from app.live.session import camera_strip, strip_tiles
from app.render.scene import SceneRenderer
from mocap.model import Body
from physics.world import World


def world_states(frames: int, ball=None) -> list:
    """The world's state after each of ``frames`` frames with no avatar; ``ball``:
    (position, velocity) of a ball placed first."""
    world = World(body=Body.default())
    try:
        if ball is not None:
            world.place_ball(ball[0], velocity=ball[1])
        states = []
        for _ in range(frames):
            world.step_frame(None)
            states.append(world.state())
    finally:
        world.close()
    return states


def test_the_picture_process_draws_what_the_loop_would(tmp_path):
    states = world_states(3, ball=((0.0, 2.0, 0.5), (0.0, 12.0, 3.0)))
    views = {"h0": np.full((480, 640, 3), 90, np.uint8), "h1": None}
    tiles = strip_tiles(views, {}, 320, status={"h1": "unplugged"})
    lines = ["t 0.0 s", "goals 0 / shots 1"]
    here = SceneRenderer(size=(320, 180))
    strip = camera_strip(views, {}, 320, status={"h1": "unplugged"})
    want = [compose(here, s, strip, lines, "GOAL!" if i == 1 else None)
            for i, s in enumerate(states)]
    video = tmp_path / "v.mp4"
    with PictureProcess((320, 180), video=video, fps=15) as pictures:
        for i, s in enumerate(states):
            pictures.submit(s, tiles, lines, "GOAL!" if i == 1 else None,
                            score=[1.0, 5.0, 2.0][i])
    frames, last, best = pictures.result
    assert frames == 3
    assert np.array_equal(last, want[2])
    assert np.array_equal(best, want[1])  # the highest score
    assert last.shape == (180 + strip.shape[0], 320, 3)
    cap = cv2.VideoCapture(str(video))
    n = 0
    while cap.read()[0]:
        n += 1
    assert n == 3


def test_a_picture_that_gives_way_keeps_the_video_in_time(tmp_path):
    """give_way: frames handed over while the child still draws are not drawn; the
    video shows the picture before in their place, so it has one frame a submit."""
    states = world_states(20)
    views = {"h0": np.full((480, 640, 3), 90, np.uint8)}
    tiles = strip_tiles(views, {}, 320)
    video = tmp_path / "v.mp4"
    with PictureProcess((320, 180), video=video, fps=15, give_way=True,
                        niceness=5) as pictures:
        # the child asked for less of the CPU than this process has
        assert psutil.Process(pictures._proc.pid).nice() == min(os.nice(0) + 5, 19)
        for s in states:  # back to back: each takes the child milliseconds to draw
            pictures.submit(s, tiles, ["t"], None)
    frames, last, _ = pictures.result
    assert pictures.repeated >= 1
    assert frames + pictures.repeated == 20
    here = SceneRenderer(size=(320, 180))
    drawn = [compose(here, s, camera_strip(views, {}, 320), ["t"], None) for s in states]
    assert any(np.array_equal(last, d) for d in drawn)
    cap = cv2.VideoCapture(str(video))
    n = 0
    while cap.read()[0]:
        n += 1
    assert n == 20
