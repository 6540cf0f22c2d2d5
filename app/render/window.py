"""A real window showing the loop's pictures (GLFW + moderngl).

``Window(title).show(bgr_image)`` uploads the picture as a texture and draws it; the
window keeps the picture's aspect ratio when resized. ``closed`` turns True when the
user closes the window or presses Escape or Q. Needs a display (``DISPLAY``; tests
use Xvfb); without one it fails with a message that says so.
"""

from __future__ import annotations

import numpy as np

VERTEX = """
#version 330
in vec2 in_xy;
out vec2 uv;
uniform vec2 scale;
void main() {
    uv = vec2(in_xy.x * 0.5 + 0.5, 0.5 - in_xy.y * 0.5);
    gl_Position = vec4(in_xy * scale, 0.0, 1.0);
}
"""
FRAGMENT = """
#version 330
in vec2 uv;
out vec4 colour;
uniform sampler2D picture;
void main() { colour = vec4(texture(picture, uv).bgr, 1.0); }
"""


class Window:
    """A resizable window that shows BGR uint8 pictures.

    Args:
        title: window title. size: initial (width, height) in pixels.
    """

    def __init__(self, title: str = "kickcap", size: tuple[int, int] = (960, 660)) -> None:
        try:
            import glfw
        except ImportError as err:  # pragma: no cover - glfw is a dependency
            raise ImportError("the window needs the 'glfw' package (pip install glfw)") from err
        import moderngl

        self._glfw = glfw
        if not glfw.init():
            raise OSError("cannot open a window: GLFW found no display (is DISPLAY set? "
                          "run without --window for headless output)")
        glfw.window_hint(glfw.CONTEXT_VERSION_MAJOR, 3)
        glfw.window_hint(glfw.CONTEXT_VERSION_MINOR, 3)
        glfw.window_hint(glfw.OPENGL_PROFILE, glfw.OPENGL_CORE_PROFILE)
        self._win = glfw.create_window(size[0], size[1], title, None, None)
        if not self._win:
            glfw.terminate()
            raise OSError("cannot open a window: GLFW could not create an OpenGL 3.3 window")
        glfw.make_context_current(self._win)
        glfw.swap_interval(0)
        self.ctx = moderngl.create_context()
        self.prog = self.ctx.program(vertex_shader=VERTEX, fragment_shader=FRAGMENT)
        quad = np.array([-1, -1, 1, -1, -1, 1, 1, 1], dtype="f4")
        self.vao = self.ctx.vertex_array(self.prog, [(self.ctx.buffer(quad.tobytes()), "2f",
                                                      "in_xy")])
        self.texture = None
        self.shown = 0

    @property
    def closed(self) -> bool:
        glfw = self._glfw
        if self._win is None:
            return True
        glfw.poll_events()
        if glfw.get_key(self._win, glfw.KEY_ESCAPE) == glfw.PRESS or \
                glfw.get_key(self._win, glfw.KEY_Q) == glfw.PRESS:
            glfw.set_window_should_close(self._win, True)
        return bool(glfw.window_should_close(self._win))

    def show(self, picture: np.ndarray) -> None:
        """Draw one (H, W, 3) uint8 BGR picture, letterboxed."""
        self._draw(picture)
        self._glfw.swap_buffers(self._win)
        self._glfw.poll_events()
        self.shown += 1

    def _draw(self, picture: np.ndarray) -> None:
        self._last = picture
        glfw = self._glfw
        h, w = picture.shape[:2]
        glfw.make_context_current(self._win)
        if self.texture is None or self.texture.size != (w, h):
            if self.texture is not None:
                self.texture.release()
            self.texture = self.ctx.texture((w, h), 3)
        self.texture.write(np.ascontiguousarray(picture).tobytes())
        fw, fh = glfw.get_framebuffer_size(self._win)
        self.ctx.viewport = (0, 0, fw, fh)
        self.ctx.clear(0.1, 0.1, 0.1)
        sx, sy = 1.0, 1.0
        if fw * h > fh * w:
            sx = (fh * w / h) / fw
        else:
            sy = (fw * h / w) / fh
        self.prog["scale"].value = (sx, sy)
        self.texture.use(0)
        self.vao.render(mode=self.ctx.TRIANGLE_STRIP)

    def read(self) -> np.ndarray:
        """The window's content with the last picture drawn, (H, W, 3) uint8 BGR (tests)."""
        self._draw(self._last)
        fw, fh = self._glfw.get_framebuffer_size(self._win)
        data = self.ctx.screen.read(components=3, alignment=1)
        img = np.frombuffer(data, np.uint8).reshape(fh, fw, 3)[::-1]
        return img[..., ::-1].copy()

    def close(self) -> None:
        if self._win is not None:
            self._glfw.destroy_window(self._win)
            self._win = None
            self._glfw.terminate()
