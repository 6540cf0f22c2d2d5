"""GLSL 3.30 sources for the studio renderer (``app/studio/render.py``).

All lighting is in the world frame: a directional light (``u_to_light``, unit vector
towards the light), ``u_ambient + u_diffuse * max(0, n . l) * shadow`` times the
albedo; the fragment writes BGR so that the frame buffer reads back in OpenCV order.
The shadow is one light-space depth map shared by every view, sampled on the floor
with 4 hardware-filtered taps (soft edges of about a centimetre).

The room is static, so each camera renders it once, unshadowed (``ROOM_*``). Per frame,
inside a scissor box around the actor: the plate is copied back texel for pixel by one
screen-covering triangle (``PLATE_*``), the actor's shadow is laid over the floor as a
patch whose colour multiplies the room's (``SHADOW_*``: the lit fraction s gives
``(ambient + diffuse d s) / (ambient + diffuse d)``), then the actor is drawn
(``ACTOR_*``). Gain and noise are applied on the CPU.
"""

SHADING = """
uniform sampler2DShadow u_shadow;
uniform vec3 u_to_light;
uniform float u_ambient;
uniform float u_diffuse;
uniform float u_texel;
out vec4 f_color;

float lit_fraction(vec4 lp) {
    vec3 c = lp.xyz / lp.w * 0.5 + 0.5;
    if (c.x <= 0.0 || c.y <= 0.0 || c.x >= 1.0 || c.y >= 1.0 || c.z >= 1.0) return 1.0;
    float s = 0.0;
    s += texture(u_shadow, vec3(c.xy + vec2(-1.5, -0.5) * u_texel, c.z));
    s += texture(u_shadow, vec3(c.xy + vec2(0.5, -1.5) * u_texel, c.z));
    s += texture(u_shadow, vec3(c.xy + vec2(1.5, 0.5) * u_texel, c.z));
    s += texture(u_shadow, vec3(c.xy + vec2(-0.5, 1.5) * u_texel, c.z));
    return 0.25 * s;
}

float lit_point(vec4 lp) {
    vec3 c = lp.xyz / lp.w * 0.5 + 0.5;
    return texture(u_shadow, c);
}

void shade(vec3 albedo, vec3 normal, float lit) {
    float d = max(dot(normalize(normal), u_to_light), 0.0);
    vec3 c = albedo * (u_ambient + u_diffuse * d * lit);
    f_color = vec4(c.bgr, 1.0);
}
"""

ROOM_VERTEX = """
#version 330
uniform mat4 u_view_proj;
in vec3 in_pos;
in vec3 in_normal;
in vec2 in_uv;
out vec3 v_normal;
out vec2 v_uv;
void main() {
    gl_Position = u_view_proj * vec4(in_pos, 1.0);
    v_normal = in_normal;
    v_uv = in_uv;
}
"""

ROOM_FRAGMENT = (
    "#version 330\nuniform sampler2D u_texture;\nin vec3 v_normal;\nin vec2 v_uv;\n"
    + SHADING
    + """
void main() {
    shade(texture(u_texture, v_uv).rgb, v_normal, 1.0);
}
"""
)

SHADOW_VERTEX = """
#version 330
uniform mat4 u_view_proj;
uniform mat4 u_light_proj;
in vec3 in_pos;
out vec4 v_light;
void main() {
    gl_Position = u_view_proj * vec4(in_pos, 1.0);
    v_light = u_light_proj * vec4(in_pos + vec3(0.0, 0.0, 0.004), 1.0);
}
"""

SHADOW_FRAGMENT = (
    "#version 330\nin vec4 v_light;\nuniform float u_floor_lit;\n"
    + SHADING
    + """
void main() {
    float full = u_ambient + u_diffuse * u_floor_lit;
    float f = (u_ambient + u_diffuse * u_floor_lit * lit_fraction(v_light)) / full;
    f_color = vec4(f, f, f, 1.0);
}
"""
)

ACTOR_TRANSFORM = """
#version 330
uniform mat4 u_bones[13];
in vec3 in_pos;
in vec3 in_normal;
in vec3 in_color;
in float in_bone;
"""

ACTOR_VERTEX = (
    ACTOR_TRANSFORM
    + """
uniform mat4 u_view_proj;
uniform mat4 u_light_proj;
out vec3 v_normal;
out vec3 v_color;
out vec4 v_light;
void main() {
    mat4 m = u_bones[int(in_bone + 0.5)];
    vec4 world = m * vec4(in_pos, 1.0);
    v_normal = mat3(m) * in_normal;
    v_color = in_color;
    v_light = u_light_proj * vec4(world.xyz + 0.012 * v_normal, 1.0);
    gl_Position = u_view_proj * world;
}
"""
)

ACTOR_FRAGMENT = (
    "#version 330\nin vec3 v_normal;\nin vec3 v_color;\nin vec4 v_light;\n"
    + SHADING
    + """
void main() {
    float d = dot(normalize(v_normal), u_to_light);
    shade(v_color, v_normal, d > 0.0 ? lit_point(v_light) : 1.0);
}
"""
)

DEPTH_VERTEX = (
    ACTOR_TRANSFORM
    + """
uniform mat4 u_proj;
void main() {
    gl_Position = u_proj * (u_bones[int(in_bone + 0.5)] * vec4(in_pos, 1.0));
}
"""
)

DEPTH_FRAGMENT = """
#version 330
void main() {}
"""

MASK_FRAGMENT = """
#version 330
out vec4 f_color;
void main() { f_color = vec4(1.0); }
"""

PLATE_VERTEX = """
#version 330
void main() {
    vec2 p = vec2(float((gl_VertexID & 1) * 4 - 1), float((gl_VertexID & 2) * 2 - 1));
    gl_Position = vec4(p, 1.0, 1.0);  // depth 1: resets the depth buffer to far
}
"""

PLATE_FRAGMENT = """
#version 330
uniform sampler2D u_plate;
out vec4 f_color;
void main() { f_color = texelFetch(u_plate, ivec2(gl_FragCoord.xy), 0); }
"""


def multi_light(n: int) -> dict[str, tuple[str, str]]:
    """The room, shadow-patch and actor programs for ``n`` (2 or 3) directional lights,
    each with its shadow map (light 0 keeps the one-light names; light i the suffix i).
    One light uses the sources above unchanged."""
    extra = range(1, n)
    decl = "".join(
        f"uniform sampler2DShadow u_shadow{i};\nuniform vec3 u_to_light{i};\n"
        f"uniform float u_diffuse{i};\nuniform float u_floor_lit{i};\n" for i in extra)
    # pcf and tap are lit_fraction and lit_point for any map; the one-light sources
    # keep their own copies unchanged, so the studio's own look renders bit for bit.
    common = SHADING + decl + """
float pcf(sampler2DShadow m, vec4 lp) {
    vec3 c = lp.xyz / lp.w * 0.5 + 0.5;
    if (c.x <= 0.0 || c.y <= 0.0 || c.x >= 1.0 || c.y >= 1.0 || c.z >= 1.0) return 1.0;
    float s = 0.0;
    s += texture(m, vec3(c.xy + vec2(-1.5, -0.5) * u_texel, c.z));
    s += texture(m, vec3(c.xy + vec2(0.5, -1.5) * u_texel, c.z));
    s += texture(m, vec3(c.xy + vec2(1.5, 0.5) * u_texel, c.z));
    s += texture(m, vec3(c.xy + vec2(-0.5, 1.5) * u_texel, c.z));
    return 0.25 * s;
}

float tap(sampler2DShadow m, vec4 lp) {
    vec3 c = lp.xyz / lp.w * 0.5 + 0.5;
    return texture(m, c);
}
"""
    room = ("#version 330\nuniform sampler2D u_texture;\nin vec3 v_normal;\nin vec2 v_uv;\n"
            + common + "void main() {\n    vec3 n = normalize(v_normal);\n"
            "    float k = u_ambient + u_diffuse * max(dot(n, u_to_light), 0.0);\n"
            + "".join(f"    k += u_diffuse{i} * max(dot(n, u_to_light{i}), 0.0);\n"
                      for i in extra)
            + "    f_color = vec4((texture(u_texture, v_uv).rgb * k).bgr, 1.0);\n}\n")
    lights_out = "".join(f"uniform mat4 u_light_proj{i};\nout vec4 v_light{i};\n" for i in extra)
    lights_in = "".join(f"in vec4 v_light{i};\n" for i in extra)
    shadow_v = SHADOW_VERTEX.replace("out vec4 v_light;", "out vec4 v_light;\n" + lights_out)
    shadow_v = shadow_v.replace("}\n", "".join(
        f"    v_light{i} = u_light_proj{i} * vec4(in_pos + vec3(0.0, 0.0, 0.004), 1.0);\n"
        for i in extra) + "}\n")
    shadow_f = ("#version 330\nin vec4 v_light;\n" + lights_in + "uniform float u_floor_lit;\n"
                + common + "void main() {\n"
                "    float full = u_ambient + u_diffuse * u_floor_lit;\n"
                "    float lit = u_ambient + u_diffuse * u_floor_lit * pcf(u_shadow, v_light);\n"
                + "".join(f"    full += u_diffuse{i} * u_floor_lit{i};\n"
                          f"    lit += u_diffuse{i} * u_floor_lit{i} * pcf(u_shadow{i}, "
                          f"v_light{i});\n" for i in extra)
                + "    float f = lit / full;\n    f_color = vec4(f, f, f, 1.0);\n}\n")
    actor_v = ACTOR_VERTEX.replace("out vec4 v_light;", "out vec4 v_light;\n" + lights_out)
    actor_v = actor_v.replace("    gl_Position = u_view_proj * world;", "".join(
        f"    v_light{i} = u_light_proj{i} * vec4(world.xyz + 0.012 * v_normal, 1.0);\n"
        for i in extra) + "    gl_Position = u_view_proj * world;")
    terms = [("", "")] + [(str(i), str(i)) for i in extra]
    actor_f = ("#version 330\nin vec3 v_normal;\nin vec3 v_color;\nin vec4 v_light;\n"
               + lights_in + common + "void main() {\n    vec3 n = normalize(v_normal);\n"
               "    float k = u_ambient;\n    float d;\n"
               + "".join(f"    d = dot(n, u_to_light{a});\n"
                         f"    k += u_diffuse{a} * max(d, 0.0) * "
                         f"(d > 0.0 ? tap(u_shadow{b}, v_light{b}) : 1.0);\n" for a, b in terms)
               + "    f_color = vec4((v_color * k).bgr, 1.0);\n}\n")
    return {"room": (ROOM_VERTEX, room), "shadow": (shadow_v, shadow_f),
            "actor": (actor_v, actor_f)}
