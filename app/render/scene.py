"""The scene renderer: one off-screen framebuffer, a sun shadow map, six draw calls.

Per frame: the shadow pass draws the ball and every capsule (bones, posts, crossbar)
into a 1024^2 depth map from the sun, over a fixed box that holds the studio and the
goal; then the sky (a screen triangle), the pitch, the capsules (one instanced call),
the ball and the net (blended lines) are drawn and the colour buffer is read back -
already BGR and top row first (see ``gl.perspective`` and ``shaders.to_bgr``).
"""

from __future__ import annotations

import numpy as np

from app.render import meshes, shaders
from app.render.camera import FollowCamera
from app.render.gl import create_context, look_at, mat_bytes, ortho, quat_matrix

SUN = np.array([-0.45, -0.55, 0.70]) / np.linalg.norm([-0.45, -0.55, 0.70])
"""Unit vector towards the sun: high, behind the kicker's left shoulder."""
HORIZON = (0.66, 0.76, 0.88)
FOG = 0.006  # 1/m
SHADOW_BOX = (-14.0, 14.0, -10.0, 18.0, 5.0)  # x0, x1, y0, y1, top: what casts shadows

KIT = {  # linear albedo by bone kind
    "head": (0.62, 0.42, 0.30), "torso": (0.05, 0.18, 0.62), "upper_arm": (0.05, 0.18, 0.62),
    "forearm": (0.62, 0.42, 0.30), "thigh": (0.9, 0.9, 0.92), "shank": (0.05, 0.18, 0.62),
    "foot": (0.04, 0.04, 0.04),
}
POST_COLOR = (0.9, 0.9, 0.9)
MAX_CAPSULES = 32


def _kind(name: str) -> str:
    return name[2:] if name[:2] in ("l_", "r_") else name


class SceneRenderer:
    """Renders :class:`physics.world.WorldState` snapshots.

    Args:
        size: (width, height) pixels of the images returned.
        camera: the camera (default a :class:`FollowCamera`); it keeps state between
            frames (smoothing), so use one renderer per replay or live view.
        shadow_size: shadow map side, texels.
        ctx: an existing moderngl context to share (default: a new EGL one).
    """

    def __init__(self, size=(640, 360), camera: FollowCamera | None = None,
                 shadow_size: int = 1024, ctx=None) -> None:
        import moderngl

        self.size = (int(size[0]), int(size[1]))
        self.camera = camera or FollowCamera()
        self.ctx = ctx or create_context()
        ctx = self.ctx
        w, h = self.size
        self.fbo = ctx.framebuffer(color_attachments=[ctx.renderbuffer((w, h), 4)],
                                   depth_attachment=ctx.depth_renderbuffer((w, h)))
        self.shadow = ctx.depth_texture((shadow_size, shadow_size))
        self.shadow.compare_func = "<="
        self.shadow.filter = (moderngl.LINEAR, moderngl.LINEAR)
        self.shadow.repeat_x = self.shadow.repeat_y = False
        self.shadow_fbo = ctx.framebuffer(depth_attachment=self.shadow)
        prog = ctx.program
        S = shaders
        self.p_sky = prog(vertex_shader=S.SKY_VERTEX, fragment_shader=S.SKY_FRAGMENT)
        self.p_ball = prog(vertex_shader=S.BALL_VERTEX, fragment_shader=S.BALL_FRAGMENT)
        self.p_caps = prog(vertex_shader=S.CAPSULE_VERTEX, fragment_shader=S.CAPSULE_FRAGMENT)
        self.p_net = prog(vertex_shader=S.NET_VERTEX, fragment_shader=S.NET_FRAGMENT)
        self.d_ball = prog(vertex_shader=S.BALL_VERTEX, fragment_shader=S.DEPTH_FRAGMENT)
        self.d_caps = prog(vertex_shader=S.CAPSULE_VERTEX, fragment_shader=S.DEPTH_FRAGMENT)

        buf = ctx.buffer
        tri = np.array([[-1, -1], [3, -1], [-1, 3]], dtype=np.float32)
        self.v_sky = ctx.vertex_array(self.p_sky, [(buf(tri.tobytes()), "2f", "in_xy")])
        g = 300.0
        quad = np.array([[-g, -g], [g, -g], [g, g], [-g, -g], [g, g], [-g, g]], dtype=np.float32)
        self.quad = buf(quad.tobytes())
        self.p_ground = self.v_ground = None  # built with the goal (its lines are compiled in)
        sv, si = meshes.sphere()
        sbuf, sidx = buf(sv.tobytes()), buf(si.tobytes())
        self.v_ball = ctx.vertex_array(self.p_ball, [(sbuf, "3f", "in_pos")], sidx)
        self.vd_ball = ctx.vertex_array(self.d_ball, [(sbuf, "3f", "in_pos")], sidx)
        cv, ci = meshes.capsule()
        cbuf, cidx = buf(cv.tobytes()), buf(ci.tobytes())
        self.inst = buf(reserve=MAX_CAPSULES * 11 * 4, dynamic=True)
        layout = [(cbuf, "4f", "in_vert"),
                  (self.inst, "3f 3f 2f 3f/i", "i_centre", "i_axis", "i_size", "i_color")]
        self.v_caps = ctx.vertex_array(self.p_caps, layout, cidx)
        self.vd_caps = ctx.vertex_array(self.d_caps, [(cbuf, "4f", "in_vert"),
                                                       (self.inst, "3f 3f 2f 12x/i", "i_centre",
                                                        "i_axis", "i_size")], cidx)
        self._goal = None
        self.v_net = None
        self.light_vp = self._light_matrix()

    # --- static parts ---------------------------------------------------------------

    def _light_matrix(self) -> np.ndarray:
        x0, x1, y0, y1, top = SHADOW_BOX
        centre = np.array([(x0 + x1) / 2, (y0 + y1) / 2, 0.0])
        view = look_at(centre + SUN * 40.0, centre, up=(0.0, 1.0, 0.0))
        corners = np.array([[x, y, z, 1.0] for x in (x0, x1) for y in (y0, y1) for z in (0, top)])
        c = (view @ corners.T).T[:, :3]
        lo, hi = c.min(axis=0), c.max(axis=0)
        proj = ortho(lo[0], hi[0], lo[1], hi[1], -hi[2] - 1.0, -lo[2] + 1.0)
        return proj @ view

    def _set_goal(self, state) -> None:
        goal = state.goal
        if goal == self._goal:
            return
        self._goal = goal
        lines = meshes.net_lines(goal)
        self.v_net = self.ctx.vertex_array(
            self.p_net, [(self.ctx.buffer(lines.tobytes()), "3f 3f", "in_pos", "in_normal")]
        )
        seg, arcs = meshes.pitch_lines(goal, state.touchline_x, state.halfway_y)
        if self.p_ground is not None:
            self.v_ground.release()
            self.p_ground.release()
        self.p_ground = pg = self.ctx.program(vertex_shader=shaders.GROUND_VERTEX,
                                              fragment_shader=shaders.ground_fragment(seg, arcs))
        self.v_ground = self.ctx.vertex_array(pg, [(self.quad, "2f", "in_xy")])
        pg["line_half"].value = goal.post_radius
        pg["stripe_origin"].value = goal.line_y
        self.posts = [(0.5 * (a + b), (b - a) / np.linalg.norm(b - a),
                       goal.post_radius, 0.5 * np.linalg.norm(b - a)) for a, b in goal.posts()]

    def _capsules(self, state) -> np.ndarray:
        """(N, 11) instance rows: centre, axis, radius, half length, colour."""
        b = state.bones
        rows = []
        for i, name in enumerate(b.names):
            if not (b.tracked[i] and np.all(np.isfinite(b.centre[i]))):
                continue  # an unknown bone is not drawn where it was left
            rows.append([*b.centre[i], *b.axis[i], b.radius[i], b.half_length[i],
                         *KIT[_kind(name)]])
        for c, a, r, h in self.posts:
            rows.append([*c, *a, r, h, *POST_COLOR])
        return np.array(rows, dtype=np.float32).reshape(-1, 11)[:MAX_CAPSULES]

    # --- a frame ----------------------------------------------------------------------

    def render(self, state) -> np.ndarray:
        """One image of ``state``: (H, W, 3) uint8, BGR, top row first."""
        with self.ctx:  # current, whatever other context was made since
            return self._render(state)

    def _render(self, state) -> np.ndarray:
        import moderngl

        ctx = self.ctx
        self._set_goal(state)
        w, h = self.size
        view, proj, eye = self.camera.matrices(state, w / h)
        vp = proj @ view
        rot = quat_matrix(state.ball.orientation)
        caps = self._capsules(state)
        self.inst.write(caps.tobytes())
        n_caps = len(caps)
        ball = dict(ball_rot=np.ascontiguousarray(rot.T, dtype=np.float32).tobytes(),
                    ball_pos=tuple(float(v) for v in state.ball.position),
                    ball_r=float(state.ball_radius))

        # shadow pass
        self.shadow_fbo.use()
        ctx.viewport = (0, 0, *self.shadow.size)
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.disable(moderngl.BLEND | moderngl.CULL_FACE)
        self.shadow_fbo.clear(depth=1.0)
        light = mat_bytes(self.light_vp)
        self.d_caps["view_proj"].write(light)
        self.vd_caps.render(instances=n_caps)
        self.d_ball["view_proj"].write(light)
        for k, v in ball.items():
            self._set(self.d_ball, k, v)
        self.vd_ball.render()

        # colour pass
        self.fbo.use()
        ctx.viewport = (0, 0, w, h)
        self.fbo.clear(0.0, 0.0, 0.0, 1.0, depth=1.0)
        self.shadow.use(location=0)
        common = dict(view_proj=mat_bytes(vp), light_vp=light, eye=tuple(float(v) for v in eye),
                      sun_dir=tuple(SUN), horizon=HORIZON, fog_density=FOG, shadow_map=0)
        for p in (self.p_ground, self.p_caps, self.p_ball, self.p_net):
            for k, v in common.items():
                self._set(p, k, v)
        for k, v in ball.items():
            self._set(self.p_ball, k, v)
            self._set(self.p_net, k, v)
        # front to back, so the rasteriser's early depth test skips hidden pixels
        self.v_caps.render(instances=n_caps)
        self.v_ball.render()
        self.v_ground.render()
        ctx.depth_func = "<="  # the sky lies on the far plane: only where nothing was drawn
        # mat3 columns = camera axes in world: the bytes of view's rotation, row-major
        rot = np.ascontiguousarray(view[:3, :3], np.float32)
        self._set(self.p_sky, "cam_to_world", rot.tobytes())
        # tan of the half field of view; proj[1, 1] < 0 carries the row flip
        self._set(self.p_sky, "tan_half", (float(1.0 / proj[0, 0]), float(1.0 / proj[1, 1])))
        for k in ("sun_dir", "horizon"):
            self._set(self.p_sky, k, common[k])
        self.v_sky.render()
        ctx.depth_func = "<"
        ctx.enable(moderngl.BLEND)
        ctx.blend_func = moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA
        self.v_net.render(moderngl.LINES)
        ctx.disable(moderngl.BLEND)
        data = self.fbo.read(components=3, alignment=1)
        return np.frombuffer(data, dtype=np.uint8).reshape(h, w, 3).copy()

    @staticmethod
    def _set(prog, name, value) -> None:
        if name not in prog:
            return  # optimised away by the GLSL compiler
        u = prog[name]
        if isinstance(value, bytes):
            u.write(value)
        else:
            u.value = value

    def release(self) -> None:
        with self.ctx:
            for obj in (self.fbo, self.shadow_fbo, self.shadow):
                obj.release()
