"""Off-screen moderngl rendering of the studio through every camera of a rig.

One EGL context; per camera a canvas framebuffer and its plate texture; one
light-space shadow map for all views. Each camera renders a pinhole image with its own
K (principal point and skew included), R and t, on a canvas a little larger than the
camera's so that the distorted image's corners are covered; ``cv2.remap`` with a map
built once per camera then applies the rig's lens distortion, so a world point
projected with ``Camera.project`` lands on the pixel where it was rendered
(``app/studio/projection.py``).

The room never moves, so it is rendered once per camera (the plate). A frame works
only inside the box of the image that the actor and its shadow can touch: it copies
that part of the plate canvas back, resets the depth there (the actor is drawn over
the room: a foot a centimetre below the floor still shows), multiplies the actor's
shadow into a floor patch, draws the actor, reads the box back (already BGR, top row
first) and remaps it into a copy of the pre-distorted plate. The result equals
rendering and remapping the whole canvas (``whole=True``).
"""

from __future__ import annotations

import functools

import cv2
import numpy as np

from app.render.gl import create_context
from app.studio import shaders
from app.studio.actor import ActorMesh
from app.studio.projection import (
    box_corners,
    build_canvas,
    gl_projection,
    image_roi,
    light_matrix,
    shadow_footprint,
    view_matrix,
)
from app.studio.room import Surface
from app.studio.scene import Scene
from mocap.model import Rig

ACTOR_PAD = 0.16
"""Metres added around the joints' box to hold the body surface."""
SHADOW_PAD = 0.3
"""Metres added around the shadow's footprint (girth and penumbra)."""
ROI_PAD = 6
"""Pixels added around the projected box (bilinear footprint, curved edges)."""
FRONT_FACE = "cw"
"""Meshes are counter-clockwise from outside; every projection here maps image rows
downwards onto GL window rows upwards (a mirror), so outside faces arrive clockwise."""


def _current(method):
    """Run a Renderer method with its own GL context current: several studios (each
    with a context) may live in one process, and GL calls go to the current one."""

    @functools.wraps(method)
    def wrapper(self, *args, **kwargs):
        with self.ctx:
            return method(self, *args, **kwargs)

    return wrapper


def _mat(m: np.ndarray) -> bytes:
    """Column-major float32 bytes of a (..., 4, 4) matrix, as GLSL expects."""
    return np.ascontiguousarray(np.swapaxes(m, -1, -2), dtype=np.float32).tobytes()


def bone_matrices(W: np.ndarray, P: np.ndarray) -> np.ndarray:
    """(13, 4, 4) float64 bone -> world transforms from FK's W (13, 3, 3), P (13, 3)."""
    M = np.zeros((len(W), 4, 4))
    M[:, :3, :3], M[:, :3, 3], M[:, 3, 3] = W, P, 1.0
    return M


def _union(quads: list[np.ndarray]) -> np.ndarray:
    """(4, 3) corners of the axis-aligned floor box holding every (4, 3) floor quad."""
    pts = np.concatenate(quads)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    return np.array([[lo[0], lo[1], 0], [hi[0], lo[1], 0], [hi[0], hi[1], 0], [lo[0], hi[1], 0]])


def gain_lut(gain: float) -> np.ndarray:
    """(256,) uint8 lookup table multiplying grey levels by ``gain``, rounded."""
    return np.clip(np.arange(256) * gain + 0.5, 0, 255).astype(np.uint8)


class Renderer:
    """Renders the room and the actor through every camera of ``rig``.

    Attributes:
        canvases: per camera, the undistorted canvas it renders (K, size, maps).
        plates: per camera, (H, W, 3) uint8 BGR, the empty room without noise or gain.
    """

    def __init__(self, rig: Rig, scene: Scene, actor: ActorMesh, room: list[Surface]) -> None:
        import moderngl

        self.rig, self.scene = rig, scene
        self.ctx = ctx = create_context()
        light = scene.light
        # The lights: (travel direction, diffuse); the first is the scene's main light.
        self._lights = [(light.direction, light.diffuse)] + [
            (lamp.direction, lamp.diffuse) for lamp in light.extra]
        self._to_light = -np.asarray(light.direction, float) / np.linalg.norm(light.direction)
        self._half_room = 0.5 * np.asarray(scene.room.size)
        progs = {
            "room": (shaders.ROOM_VERTEX, shaders.ROOM_FRAGMENT),
            "shadow": (shaders.SHADOW_VERTEX, shaders.SHADOW_FRAGMENT),
            "actor": (shaders.ACTOR_VERTEX, shaders.ACTOR_FRAGMENT),
            "depth": (shaders.DEPTH_VERTEX, shaders.DEPTH_FRAGMENT),
            "mask": (shaders.DEPTH_VERTEX, shaders.MASK_FRAGMENT),
            "plate": (shaders.PLATE_VERTEX, shaders.PLATE_FRAGMENT),
        }
        if len(self._lights) > 1:
            progs.update(shaders.multi_light(len(self._lights)))
        self._prog = {
            k: ctx.program(vertex_shader=v, fragment_shader=f) for k, (v, f) in progs.items()
        }
        n = light.shadow_map
        values = {
            "u_to_light": tuple(self._to_light),
            "u_ambient": light.ambient,
            "u_diffuse": light.diffuse,
            "u_texel": light.softness / n,
            "u_shadow": 0,
            "u_texture": 1,
            "u_floor_lit": max(float(self._to_light[2]), 0.0),
            "u_plate": 2,
        }
        for i, (direction, diffuse) in enumerate(self._lights[1:], start=1):
            to_light = -np.asarray(direction, float) / np.linalg.norm(direction)
            values.update({f"u_to_light{i}": tuple(to_light), f"u_diffuse{i}": diffuse,
                           f"u_shadow{i}": 2 + i, f"u_floor_lit{i}": max(float(to_light[2]), 0)})
        for prog in self._prog.values():
            for name, value in values.items():
                if name in prog:
                    prog[name].value = value
        # One shadow map a light, shared by every view.
        self._shadow_maps = []
        for _ in self._lights:
            tex = ctx.depth_texture((n, n))
            tex.compare_func = "<="
            tex.filter = (moderngl.LINEAR, moderngl.LINEAR)
            tex.repeat_x = tex.repeat_y = False
            self._shadow_maps.append((tex, ctx.framebuffer(depth_attachment=tex)))
        self._shadow_tex, self._shadow_fbo = self._shadow_maps[0]
        # The actor: one vertex/index buffer shared by three programs.
        vbo = ctx.buffer(actor.vertices.tobytes())
        ibo = ctx.buffer(actor.triangles.tobytes())
        full = [(vbo, "3f 3f 3f 1f", "in_pos", "in_normal", "in_color", "in_bone")]
        pos_only = [(vbo, "3f 24x 1f", "in_pos", "in_bone")]
        self._actor = ctx.vertex_array(self._prog["actor"], full, ibo)
        self._depth = ctx.vertex_array(self._prog["depth"], pos_only, ibo)
        self._mask = ctx.vertex_array(self._prog["mask"], pos_only, ibo)
        self._patch_vbo = ctx.buffer(reserve=6 * 3 * 4, dynamic=True)
        self._patch = ctx.vertex_array(self._prog["shadow"], [(self._patch_vbo, "3f", "in_pos")])
        self._plate_tri = ctx.vertex_array(self._prog["plate"], [])
        # Per camera: canvas geometry, a frame buffer, read-back buffer; then the plates.
        self.canvases = [build_canvas(c, scene.render.margin) for c in rig]
        self._views = []
        for cam, canvas in zip(rig, self.canvases, strict=True):
            vp = _mat(gl_projection(canvas.K, canvas.size) @ view_matrix(cam.R, cam.t))
            fbo = ctx.framebuffer(
                color_attachments=[ctx.renderbuffer(canvas.size, components=3)],
                depth_attachment=ctx.depth_renderbuffer(canvas.size),
            )
            buf = np.empty((canvas.size[1], canvas.size[0], 3), np.uint8)
            self._views.append((vp, fbo, buf))
        self._plate_tex = []
        self.plates = self._render_plates(room)

    @_current
    def _render_plates(self, room: list[Surface]) -> list[np.ndarray]:
        import moderngl

        ctx = self.ctx
        surfaces = []
        for surf in room:
            tex = ctx.texture(surf.texture.shape[1::-1], 3, np.ascontiguousarray(surf.texture))
            tex.build_mipmaps()
            tex.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
            tex.anisotropy = 8.0
            vbo = ctx.buffer(np.ascontiguousarray(surf.vertices, np.float32).tobytes())
            vao = ctx.vertex_array(
                self._prog["room"], [(vbo, "3f 3f 2f", "in_pos", "in_normal", "in_uv")]
            )
            surfaces.append((vao, tex, vbo))
        ctx.enable(moderngl.DEPTH_TEST)
        plates = []
        for i, (vp, fbo, buf) in enumerate(self._views):
            fbo.use()
            fbo.clear(*self.scene.room.sky, 1.0, depth=1.0)
            self._prog["room"]["u_view_proj"].write(vp)
            for vao, tex, _ in surfaces:
                tex.use(location=1)
                vao.render()
            fbo.read_into(buf, components=3, alignment=1)
            plate = ctx.texture(fbo.size, 3, buf)  # texel (x, y) = canvas pixel (x, y)
            plate.filter = (moderngl.NEAREST, moderngl.NEAREST)
            self._plate_tex.append(plate)
            c = self.canvases[i]
            plates.append(cv2.remap(buf, c.map1, c.map2, cv2.INTER_LINEAR, cv2.BORDER_REPLICATE))
        for vao, tex, vbo in surfaces:
            vao.release()
            tex.release()
            vbo.release()
        return plates

    @_current
    def render(
        self,
        bones: np.ndarray,
        points: np.ndarray,
        gains: np.ndarray | None = None,
        whole: bool = False,
    ) -> list[np.ndarray]:
        """Render every view of the actor in the room.

        Args:
            bones: (13, 4, 4) float64 bone -> world transforms (:func:`bone_matrices`).
            points: (N, 3) float64, metres, world: the actor's joints and end points;
                they bound what the actor and its shadow can cover.
            gains: (C,) float64 per-camera brightness factors, or None for 1.
            whole: remap the whole canvas instead of the box the actor can touch
                (the same result, slower; for tests).
        Returns:
            per camera, in rig order, (H, W, 3) uint8 BGR, distorted.
        """
        import moderngl

        ctx = self.ctx
        pts = np.asarray(points, float)
        lo, hi = pts.min(axis=0) - ACTOR_PAD, pts.max(axis=0) + ACTOR_PAD
        light = self.scene.light
        mats = _mat(bones)
        # Shadow maps.
        ctx.enable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
        ctx.disable(moderngl.BLEND)
        ctx.front_face = FRONT_FACE
        ctx.cull_face = "front"  # the shadow map holds back faces: no acne on lit sides
        self._prog["depth"]["u_bones"].write(mats)
        patches = []
        for i, ((direction, _), (_, fbo)) in enumerate(zip(self._lights, self._shadow_maps,
                                                             strict=True)):
            lp = _mat(light_matrix(direction, 0.5 * (lo + hi), light.shadow_extent))
            fbo.use()
            fbo.clear(depth=1.0)
            self._prog["depth"]["u_proj"].write(lp)
            self._depth.render()
            suffix = str(i) if i else ""
            self._prog["shadow"][f"u_light_proj{suffix}"].write(lp)
            self._prog["actor"][f"u_light_proj{suffix}"].write(lp)
            patches.append(shadow_footprint(pts, direction, self._half_room, SHADOW_PAD))
        ctx.cull_face = "back"
        self._shadow_tex.use(location=0)
        for i, (tex, _) in enumerate(self._shadow_maps[1:], start=1):
            tex.use(location=2 + i)
        patch = patches[0] if len(patches) == 1 else _union(patches)
        self._patch_vbo.write(patch[[0, 1, 2, 0, 2, 3]].astype(np.float32).tobytes())
        self._prog["actor"]["u_bones"].write(mats)
        touched = np.concatenate([box_corners(lo, hi), patch])
        boxes = []
        for i, (cam, (vp, fbo, _)) in enumerate(zip(self.rig, self._views, strict=True)):
            roi = None if whole else image_roi(cam, touched, ROI_PAD)
            rect = self._canvas_rect(i, roi)
            boxes.append((roi, rect))
            if rect[2] == 0 or rect[3] == 0:
                continue
            fbo.scissor = rect
            fbo.use()
            # The plate triangle restores colour and resets depth to far in the box (a
            # scissored glClear is slow on llvmpipe).
            ctx.disable(moderngl.CULL_FACE)
            ctx.enable(moderngl.DEPTH_TEST)
            ctx.depth_func = "1"
            self._plate_tex[i].use(location=2)
            self._plate_tri.render(vertices=3)
            ctx.depth_func = "<"
            ctx.disable(moderngl.DEPTH_TEST)
            ctx.enable(moderngl.BLEND)
            ctx.blend_func = moderngl.DST_COLOR, moderngl.ZERO
            self._prog["shadow"]["u_view_proj"].write(vp)
            self._patch.render()
            ctx.disable(moderngl.BLEND)
            ctx.enable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
            self._prog["actor"]["u_view_proj"].write(vp)
            self._actor.render()
        out = []
        for i, (roi, rect) in enumerate(boxes):
            lut = None if gains is None or gains[i] == 1.0 else gain_lut(gains[i])
            out.append(self._read(i, roi, rect, lut))
        return out

    def _canvas_rect(self, i: int, roi) -> tuple[int, int, int, int]:
        """(x, y, w, h) box of view ``i``'s canvas that image box ``roi`` samples from
        (the whole canvas for None); canvas rows are GL window rows."""
        c = self.canvases[i]
        if roi is None:
            return (0, 0, *c.size)
        x0, y0, x1, y1 = roi
        if x1 <= x0 or y1 <= y0:
            return (0, 0, 0, 0)
        # A lens map is monotonic along rows and columns (radial distortion that the
        # canvas could be sized for): its extremes lie on the box's border.
        m = c.map1
        edges = np.concatenate(
            [m[y0, x0:x1], m[y1 - 1, x0:x1], m[y0:y1, x0], m[y0:y1, x1 - 1]]
        ).astype(int)
        lo = np.maximum(edges.min(axis=0) - 2, 0)
        hi = np.minimum(edges.max(axis=0) + 4, c.size)
        return (int(lo[0]), int(lo[1]), int(hi[0] - lo[0]), int(hi[1] - lo[1]))

    @_current
    def masks(self, bones: np.ndarray) -> list[np.ndarray]:
        """Per camera, (H, W) uint8 0/255: where the actor itself covers the image."""
        import moderngl

        self.ctx.enable(moderngl.DEPTH_TEST)
        self.ctx.disable(moderngl.BLEND | moderngl.CULL_FACE)
        self._prog["mask"]["u_bones"].write(_mat(bones))
        out = []
        for i, (vp, fbo, _) in enumerate(self._views):
            rect = self._canvas_rect(i, None)
            fbo.scissor = rect
            fbo.use()
            fbo.clear(0.0, 0.0, 0.0, 1.0, depth=1.0)
            self._prog["mask"]["u_proj"].write(vp)
            self._mask.render()
            img = self._read(i, None, rect, None)[:, :, 0]
            out.append(np.where(img >= 128, 255, 0).astype(np.uint8))
        return out

    def _read(self, i: int, roi, rect, lut) -> np.ndarray:
        """Read back the canvas box ``rect`` of view ``i`` and distort it: into the whole
        image (``roi`` None) or into the image box ``roi`` = (x0, y0, x1, y1) over the
        plate; then apply the gain table ``lut`` (None: no gain)."""
        _, fbo, full = self._views[i]
        c = self.canvases[i]
        x, y, w, h = rect
        if roi is None:
            fbo.read_into(full, components=3, alignment=1)
            out = cv2.remap(full, c.map1, c.map2, cv2.INTER_LINEAR, cv2.BORDER_REPLICATE)
            return out if lut is None else cv2.LUT(out, lut, dst=out)
        out = self.plates[i].copy() if lut is None else cv2.LUT(self.plates[i], lut)
        x0, y0, x1, y1 = roi
        if w and h:
            # Whole rows of the box land in place in the canvas buffer (contiguous), so
            # the maps need no shifting; the columns beyond the box are never sampled.
            row = full.shape[1] * 3
            fbo.read_into(
                full,
                viewport=(0, y, full.shape[1], h),
                components=3,
                alignment=1,
                write_offset=y * row,
            )
            box = cv2.remap(
                full,
                c.map1[y0:y1, x0:x1],
                c.map2[y0:y1, x0:x1],
                cv2.INTER_LINEAR,
                borderMode=cv2.BORDER_REPLICATE,
            )
            out[y0:y1, x0:x1] = box if lut is None else cv2.LUT(box, lut)
        return out

    def release(self) -> None:
        """Free the GL context (made current first, so its own objects are freed)."""
        self.ctx.__enter__()
        self.ctx.release()
