"""Rendering the physics scene (moderngl, off-screen EGL; Mesa llvmpipe without a GPU).

``SceneRenderer(size).render(world.state())`` returns an ``H x W x 3`` uint8 BGR image
of the pitch, goal and net, the spinning ball and the avatar's capsule bones, with sun
shadows and a sky, seen by a :class:`FollowCamera` that keeps the action in view.
``kickcap replay --video`` writes those frames with :class:`app.render.video.VideoHook`.
Modules: ``gl`` (context, matrices), ``meshes``, ``shaders``, ``camera``, ``scene``,
``video``. moderngl is imported only when a renderer is made.
"""

from app.render.camera import FollowCamera
from app.render.scene import SceneRenderer

__all__ = ["FollowCamera", "SceneRenderer"]
