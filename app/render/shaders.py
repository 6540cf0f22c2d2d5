"""GLSL 3.30 of the scene renderer.

Every fragment shader ends with ``to_bgr``: colours are computed linear, gamma-encoded
and written blue-green-red, so a framebuffer read is already an OpenCV image. Lighting
is one sun (with a 4-tap PCF shadow map) and a hemisphere sky, with distance fog.
"""

HEADER = "#version 330\n"

LIGHTING = """
uniform vec3 sun_dir;      // unit, towards the sun
uniform vec3 eye;          // camera position, metres
uniform mat4 light_vp;     // world -> light clip (orthographic)
uniform sampler2DShadow shadow_map;
uniform vec3 horizon;      // fog and sky-at-horizon colour (linear)
uniform float fog_density; // 1/m

float sun_visibility(vec3 p, vec3 n) {
    vec4 lp = light_vp * vec4(p + n * 0.02, 1.0);
    vec3 s = lp.xyz * 0.5 + 0.5;
    if (s.x < 0.0 || s.x > 1.0 || s.y < 0.0 || s.y > 1.0 || s.z > 1.0) return 1.0;
    return texture(shadow_map, vec3(s.xy, s.z - 0.0008));  // 2x2 PCF by the sampler
}

vec3 sky_light(vec3 n) {
    return mix(vec3(0.10, 0.13, 0.07), vec3(0.42, 0.52, 0.68), n.z * 0.5 + 0.5);
}

const vec3 SUN_COLOR = vec3(1.0, 0.95, 0.86) * 1.15;

vec3 fogged(vec3 c, vec3 p) {
    return mix(c, horizon, 1.0 - exp(-length(eye - p) * fog_density));
}

vec3 lit(vec3 albedo, vec3 p, vec3 n, float spec, float shininess) {
    float vis = sun_visibility(p, n);
    float ndl = max(dot(n, sun_dir), 0.0);
    vec3 h = normalize(normalize(eye - p) + sun_dir);
    float sp = ndl > 0.0 ? spec * pow(max(dot(n, h), 0.0), shininess) : 0.0;
    return fogged(albedo * (sky_light(n) * 0.6 + SUN_COLOR * ndl * vis) + sp * vis, p);
}

vec4 to_bgr(vec3 c) {
    c = sqrt(clamp(c, 0.0, 1.0));  // gamma 2.0: close to sRGB and far cheaper than pow
    return vec4(c.bgr, 1.0);
}
"""

# --- sky: one triangle over the screen, the colour from the view ray -------------------

SKY_VERTEX = HEADER + """
in vec2 in_xy;
uniform mat3 cam_to_world;   // camera axes in world coordinates (columns)
uniform vec2 tan_half;       // tan of the half field of view, x and y (y row-flipped)
out vec3 v_ray;
void main() {
    v_ray = cam_to_world * vec3(in_xy * tan_half, -1.0);  // linear in screen space: exact
    gl_Position = vec4(in_xy, 1.0, 1.0);                  // at the far plane
}
"""

SKY_FRAGMENT = HEADER + """
in vec3 v_ray;
out vec4 frag;
uniform vec3 sun_dir;
uniform vec3 horizon;
void main() {
    vec3 d = normalize(v_ray);
    vec3 c = mix(horizon, vec3(0.16, 0.36, 0.78), sqrt(max(d.z, 0.0)));
    float s = max(dot(d, sun_dir), 0.0);
    float s2 = s * s, s4 = s2 * s2, s8 = s4 * s4, s16 = s8 * s8;
    c += vec3(1.0, 0.9, 0.7) * (s16 * 0.18 + step(0.9995, s) * 3.0);
    frag = vec4(sqrt(clamp(c, 0.0, 1.0)).bgr, 1.0);
}
"""

# --- the pitch: grass with mowing stripes, analytic line markings ----------------------

GROUND_VERTEX = HEADER + """
in vec2 in_xy;
uniform mat4 view_proj;
out vec3 v_pos;
void main() { v_pos = vec3(in_xy, 0.0); gl_Position = view_proj * vec4(v_pos, 1.0); }
"""

GROUND_FRAGMENT_TEMPLATE = HEADER + LIGHTING + """
in vec3 v_pos;
out vec4 frag;
uniform float line_half;
uniform float stripe_origin;

float hash(vec2 p) {  // no sin(): cheap on a software rasteriser
    vec3 q = fract(vec3(p.xyx) * 0.1031);
    q += dot(q, q.yzx + 33.33);
    return fract((q.x + q.y) * q.z);
}
float vnoise(vec2 p) {
    vec2 i = floor(p), f = fract(p);
    f = f * f * (3.0 - 2.0 * f);
    return mix(mix(hash(i), hash(i + vec2(1, 0)), f.x),
               mix(hash(i + vec2(0, 1)), hash(i + vec2(1, 1)), f.x), f.y);
}
float box_dist(vec2 p, vec2 lo, vec2 hi) {
    return length(max(max(lo - p, p - hi), 0.0));
}
float arc_dist(vec2 p, vec2 c, float r, vec3 keep) {
    return dot(keep.xy, p) > keep.z ? abs(length(p - c) - r) : 1e6;
}
void main() {
    vec2 p = v_pos.xy;
    float d = 1e6;
    //LINES
    float foot = length(fwidth(p));            // metres covered by this pixel
    float aa = max(foot * 0.7, 0.004);
    float line = 1.0 - smoothstep(line_half - aa, line_half + aa, d);
    float stripe = mod(floor((p.y - stripe_origin) / 5.5), 2.0);
    vec3 g = mix(vec3(0.085, 0.26, 0.055), vec3(0.12, 0.34, 0.075), stripe);
    float fine = clamp(1.0 - foot * 6.0, 0.0, 1.0);   // no shimmer in the distance
    float n = vnoise(p * 1.3) * 0.6 + (vnoise(p * 9.0) - 0.5) * 0.45 * fine + 0.2;
    g *= 0.82 + 0.3 * n;
    vec3 albedo = mix(g, vec3(0.80, 0.82, 0.80), line);
    float vis = sun_visibility(v_pos, vec3(0.0, 0.0, 1.0));
    vec3 c = albedo * (sky_light(vec3(0.0, 0.0, 1.0)) * 0.6 + SUN_COLOR * sun_dir.z * vis);
    frag = to_bgr(fogged(c, v_pos));
}
"""


def ground_fragment(segments, arcs) -> str:
    """The pitch shader with its markings compiled in (constants run far faster than a
    uniform array on llvmpipe). segments: (S, 4) axis-aligned x0, y0, x1, y1; arcs:
    (A, 6) cx, cy, r, nx, ny, d (see ``meshes.pitch_lines``)."""
    code = []
    for x0, y0, x1, y1 in segments:
        if x0 != x1 and y0 != y1:
            raise ValueError(f"pitch line {(x0, y0, x1, y1)} is not along x or y")
        lo, hi = (min(x0, x1), min(y0, y1)), (max(x0, x1), max(y0, y1))
        code.append(f"d = min(d, box_dist(p, vec2({lo[0]:.4f}, {lo[1]:.4f}), "
                    f"vec2({hi[0]:.4f}, {hi[1]:.4f})));")
    for cx, cy, r, nx, ny, dd in arcs:
        code.append(f"d = min(d, arc_dist(p, vec2({cx:.4f}, {cy:.4f}), {r:.4f}, "
                    f"vec3({nx:.4f}, {ny:.4f}, {dd:.4f})));")
    return GROUND_FRAGMENT_TEMPLATE.replace("//LINES", "\n    ".join(code))


# --- the ball: a truncated icosahedron (black pentagons, white hexagons) ---------------

BALL_VERTEX = HEADER + """
in vec3 in_pos;
uniform mat4 view_proj;
uniform mat3 ball_rot;
uniform vec3 ball_pos;
uniform float ball_r;
out vec3 v_local;
out vec3 v_world;
out vec3 v_normal;
void main() {
    vec3 n = ball_rot * in_pos;
    v_local = in_pos;
    v_normal = n;
    v_world = ball_pos + n * ball_r;
    gl_Position = view_proj * vec4(v_world, 1.0);
}
"""

BALL_FRAGMENT = HEADER + LIGHTING + """
in vec3 v_local;
in vec3 v_world;
in vec3 v_normal;
out vec4 frag;
// Face normals of a truncated icosahedron, folded into the first octant (the set is
// symmetric under sign flips): pentagons along the icosahedron's vertices, hexagons
// along its faces; a direction lies in the face that the radial ray meets first,
// the one with the largest dot(n, face) / face distance.
const float A = 0.525731, B = 0.850651;   // pentagon: cyclic (0, A, B)
const float C = 0.577350;                 // hexagon: (C, C, C)
const float E = 0.356822, F = 0.934172;   // hexagon: cyclic (E, 0, F)
const float PENT = 1.0 / 1.026532;        // hexagon / pentagon face distance
void main() {
    vec3 m = abs(normalize(v_local));
    float p1 = A * m.y + B * m.z, p2 = B * m.x + A * m.z, p3 = A * m.x + B * m.y;
    float pent = max(p1, max(p2, p3)) * PENT;
    float h0 = C * (m.x + m.y + m.z);
    float h1 = E * m.x + F * m.z, h2 = F * m.x + E * m.y, h3 = F * m.y + E * m.z;
    float vals[7] = float[7](p1 * PENT, p2 * PENT, p3 * PENT, h0, h1, h2, h3);
    float best = 0.0, second = 0.0;
    for (int i = 0; i < 7; ++i) {
        float v = vals[i];
        if (v > best) { second = best; best = v; } else if (v > second) second = v;
    }
    float hex = max(h0, max(h1, max(h2, h3)));
    vec3 albedo = pent > hex ? vec3(0.03) : vec3(0.86);
    float edge = (best - second) / best;
    float aa = fwidth(edge) + 1e-4;
    albedo *= mix(0.35, 1.0, smoothstep(0.006, 0.006 + aa, edge));
    frag = to_bgr(lit(albedo, v_world, normalize(v_normal), 0.35, 40.0));
}
"""

# --- capsules (bones, posts, crossbar), instanced --------------------------------------

CAPSULE_VERTEX = HEADER + """
in vec4 in_vert;     // unit-sphere position, hemisphere sign
in vec3 i_centre;
in vec3 i_axis;
in vec2 i_size;      // radius, half cylinder length
in vec3 i_color;
uniform mat4 view_proj;
out vec3 v_world;
out vec3 v_normal;
out vec3 v_color;
void main() {
    vec3 z = i_axis;
    vec3 h = abs(z.z) < 0.9 ? vec3(0.0, 0.0, 1.0) : vec3(1.0, 0.0, 0.0);
    vec3 x = normalize(cross(h, z));
    vec3 y = cross(z, x);
    vec3 n = x * in_vert.x + y * in_vert.y + z * in_vert.z;
    v_world = i_centre + n * i_size.x + z * (in_vert.w * i_size.y);
    v_normal = n;
    v_color = i_color;
    gl_Position = view_proj * vec4(v_world, 1.0);
}
"""

CAPSULE_FRAGMENT = HEADER + LIGHTING + """
in vec3 v_world;
in vec3 v_normal;
in vec3 v_color;
out vec4 frag;
void main() {
    frag = to_bgr(lit(v_color, v_world, normalize(v_normal), 0.25, 24.0));
}
"""

# --- the net: lines, bulging where the ball presses into it ----------------------------

NET_VERTEX = HEADER + """
in vec3 in_pos;
in vec3 in_normal;   // outwards from the goal
uniform mat4 view_proj;
uniform vec3 ball_pos;
uniform float ball_r;
out vec3 v_world;
void main() {
    vec3 p = in_pos;
    float reach = ball_r + 0.4;
    float push = max(0.0, reach - length(p - ball_pos));
    float inside = step(dot(ball_pos - p, in_normal), 0.02);
    p += in_normal * push * push / reach * 1.6 * inside;
    v_world = p;
    gl_Position = view_proj * vec4(p, 1.0);
}
"""

NET_FRAGMENT = HEADER + """
in vec3 v_world;
out vec4 frag;
uniform vec3 eye;
uniform vec3 horizon;
uniform float fog_density;
void main() {
    float fog = 1.0 - exp(-length(eye - v_world) * fog_density);
    vec3 c = pow(mix(vec3(0.9), horizon, fog), vec3(1.0 / 2.2));
    frag = vec4(c.bgr, 0.55);
}
"""

# --- the shadow pass: depth only ------------------------------------------------------

DEPTH_FRAGMENT = HEADER + """
void main() {}
"""
