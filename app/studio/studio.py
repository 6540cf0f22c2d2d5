"""The live virtual studio: frames from every camera of a rig, one instant at a time.

::

    studio = Studio(rig, body, program="kick,walk", seed=0)
    plates = studio.backgrounds()          # {camera: (H, W, 3) uint8 BGR}, the empty room
    while True:
        images = studio.next_frames()      # {camera: (H, W, 3) uint8 BGR}, advances a frame
        pose = studio.truth                # the landmarks of the frame just returned

Frame ``n`` shows the actor at ``t = n / rig.fps`` seconds; everything it shows is a
pure function of ``(n, seed)``, so ``render(n)`` draws any frame in any order and the
same seed gives identical frames.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import cv2
import numpy as np

from app.studio.actor import ActorMesh, build_actor
from app.studio.noise import SensorNoise
from app.studio.program import Program
from app.studio.render import Renderer, bone_matrices
from app.studio.room import build_room
from app.studio.scene import Response, Scene
from app.studio.skeleton import Skeleton
from mocap.model import JOINTS, Body, Pose, Rig


def response_lut(response: Response | None) -> np.ndarray | None:
    """(1, 256, 3) uint8 per-channel table (BGR) of a camera's exposure and white
    balance, or None for the identity."""
    if response is None:
        return None
    bgr = response.exposure * np.asarray(response.white_balance[::-1], float)
    if np.all(bgr == 1.0):
        return None
    lut = np.clip(np.arange(256)[:, None] * bgr[None] + 0.5, 0, 255).astype(np.uint8)
    return lut[None]


class Studio:
    """A rendered actor performing ``program`` in front of the cameras of ``rig``.

    Args:
        rig: the cameras (their K, distortion, R, t, sizes) and the frame rate.
        body: the actor's dimensions (``configs/body.yaml``).
        program: clip names, ``"kick,walk:6,punch"`` or a list (``app.studio.program``).
        seed: seeds the sensor noise and gains; the motion does not depend on it.
        initial_pose: open with the paper's initial pose held ``motion.initial_hold`` s.
        noise: add sensor noise and per-frame gain (``noise`` in the scene).
        scene: None (``configs/scene.yaml``), a path, a Scene, or a dict of overrides.

    Attributes:
        frame: index of the frame last returned (-1 before the first).
        t: its time, seconds (``frame / rig.fps``; NaN before the first).
        truth: its :class:`~mocap.model.pose.Pose` (confidence 1), or None before the first.
    """

    def __init__(
        self,
        rig: Rig,
        body: Body,
        program: list[str] | str = "kick",
        seed: int = 0,
        initial_pose: bool = True,
        noise: bool = True,
        scene: Scene | str | Path | Mapping | None = None,
    ) -> None:
        self.rig, self.body, self.seed = rig, body, int(seed)
        self.scene = Scene.resolve(scene)
        self.program_text = program if isinstance(program, str) else ",".join(program)
        self.skeleton = Skeleton.from_body(body)
        self.program = Program(program, self.skeleton, self.scene.motion, initial_pose)
        self.actor: ActorMesh = build_actor(self.skeleton, self.scene.actor)
        self.renderer = Renderer(rig, self.scene, self.actor, build_room(self.scene.room))
        sizes = [c.size for c in rig]
        self.noise = SensorNoise(self.scene.noise, self.seed, sizes) if noise else None
        self._response = [response_lut(self.scene.cameras.get(c.name)) for c in rig]
        self.frame = -1
        self.t = float("nan")
        self.truth: Pose | None = None
        self._plates: dict[str, np.ndarray] | None = None
        self._bones: np.ndarray | None = None

    # --- frames -------------------------------------------------------------------

    def backgrounds(self) -> dict[str, np.ndarray]:
        """{camera name: (H, W, 3) uint8 BGR}: the empty room, with the plates' noise.

        Rendered once; each call returns fresh copies.
        """
        if self._plates is None:
            images = [p.copy() for p in self.renderer.plates]
            self._respond(images)
            if self.noise is not None:
                self.noise.apply(images, None)
            self._plates = dict(zip(self.rig.names, images, strict=True))
        return {k: v.copy() for k, v in self._plates.items()}

    def next_frames(self) -> dict[str, np.ndarray]:
        """Advance one frame (1 / rig.fps s) and return {camera name: (H, W, 3) uint8 BGR}."""
        return self.render(self.frame + 1)

    def render(self, frame: int) -> dict[str, np.ndarray]:
        """Draw frame ``frame`` (>= 0) and make it the current one (``truth``, ``t``)."""
        if frame < 0:
            raise ValueError(f"studio: frame must be >= 0, got {frame}")
        t = frame / self.rig.fps
        W, P = self.skeleton.forward(*self._motion(t))
        self._bones = bone_matrices(W, P)
        landmarks = self.skeleton.landmarks(W, P)
        gains = self.noise.gains(frame) if self.noise is not None else None
        images = self.renderer.render(self._bones, np.concatenate([P, landmarks]), gains)
        self._respond(images)
        if self.noise is not None:
            self.noise.apply(images, frame)
        self.frame, self.t = frame, t
        self.truth = Pose(landmarks, np.ones(len(JOINTS)), t=t, frame=frame)
        return dict(zip(self.rig.names, images, strict=True))

    def render_empty(self, frame: int) -> dict[str, np.ndarray]:
        """Frame ``frame`` of the room with nobody in it: the plates with that frame's
        sensor noise (the person stepped out of every view). ``truth`` becomes None."""
        if frame < 0:
            raise ValueError(f"studio: frame must be >= 0, got {frame}")
        images = [p.copy() for p in self.renderer.plates]
        self._respond(images)
        if self.noise is not None:
            self.noise.apply(images, frame)
        self.frame, self.t, self.truth, self._bones = frame, frame / self.rig.fps, None, None
        return dict(zip(self.rig.names, images, strict=True))

    def pose_at(self, t: float) -> Pose:
        """The ground-truth landmarks at ``t`` seconds, without rendering (its frame
        index is ``round(t * fps)``)."""
        W, P = self.skeleton.forward(*self._motion(t))
        frame = int(round(t * self.rig.fps))
        return Pose(self.skeleton.landmarks(W, P), np.ones(len(JOINTS)), t=float(t), frame=frame)

    def masks(self) -> dict[str, np.ndarray]:
        """{camera: (H, W) uint8 0/255}: the pixels the actor covers in the current
        frame (no shadow, no noise): the exact silhouettes, for tests and scoring."""
        if self._bones is None:
            raise RuntimeError("studio.masks(): no frame yet; call next_frames() first")
        return dict(zip(self.rig.names, self.renderer.masks(self._bones), strict=True))

    def surface_points(self) -> np.ndarray:
        """(N, 3) float64, metres, world: the actor mesh's vertices in the current frame."""
        if self._bones is None:
            raise RuntimeError("studio.surface_points(): no frame yet")
        return self.actor.world(self._bones[:, :3, :3], self._bones[:, :3, 3])

    def _respond(self, images: list[np.ndarray]) -> None:
        """Apply each camera's exposure and white balance in place (rig order)."""
        for img, lut in zip(images, self._response, strict=True):
            if lut is not None:
                cv2.LUT(img, lut, dst=img)

    def _motion(self, t: float):
        m = self.program.sample(t)
        return m.root, m.rots

    # --- lifetime -----------------------------------------------------------------

    def close(self) -> None:
        self.renderer.release()

    def __enter__(self) -> Studio:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
