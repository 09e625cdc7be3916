"""GLSL 3.30 core sources of the renderer."""

from __future__ import annotations

HEADER = "#version 330 core\n"

# -- shared lighting -------------------------------------------------------------
LIGHTING = """
uniform vec3 u_eye;
uniform vec3 u_sun_dir;      // unit, toward the sun
uniform vec3 u_sun_col;
uniform vec3 u_sky_col;      // ambient from above
uniform vec3 u_bounce_col;   // ambient from below
uniform vec3 u_fog_col;
uniform float u_fog_density;
uniform sampler2DShadow u_shadow;
uniform float u_shadow_texel;
uniform int u_use_shadow;

float shadow_at(vec4 lp, float ndl) {
    if (u_use_shadow == 0) return 1.0;
    vec3 p = lp.xyz / lp.w * 0.5 + 0.5;
    if (p.x <= 0.0 || p.x >= 1.0 || p.y <= 0.0 || p.y >= 1.0 || p.z >= 1.0) return 1.0;
    float bias = 0.0008 + 0.0025 * (1.0 - ndl);
    float t = u_shadow_texel;
    float s = texture(u_shadow, vec3(p.xy + vec2(-0.6, -0.6) * t, p.z - bias));
    s += texture(u_shadow, vec3(p.xy + vec2(0.6, -0.6) * t, p.z - bias));
    s += texture(u_shadow, vec3(p.xy + vec2(-0.6, 0.6) * t, p.z - bias));
    s += texture(u_shadow, vec3(p.xy + vec2(0.6, 0.6) * t, p.z - bias));
    return s * 0.25;
}

vec3 shade(vec3 base, float material, vec3 N, vec3 P, vec4 light_pos) {
    vec3 V = normalize(u_eye - P);
    if (material > 1.5) {
        return base;  // unlit gizmo colour
    }
    if (dot(N, V) < 0.0 && material > 0.5) N = -N;
    float ndl = max(dot(N, u_sun_dir), 0.0);
    float sh = ndl > 0.0 ? shadow_at(light_pos, ndl) : 1.0;
    vec3 ambient = mix(u_bounce_col, u_sky_col, N.y * 0.5 + 0.5);
    vec3 col = base * (ambient + u_sun_col * ndl * mix(0.18, 1.0, sh));
    if (material > 0.5) {  // glossy chitin: specular highlight and a little rim light
        vec3 H = normalize(u_sun_dir + V);
        col += u_sun_col * pow(max(dot(N, H), 0.0), 48.0) * 0.55 * sh;
        col += u_sky_col * pow(1.0 - max(dot(N, V), 0.0), 3.0) * 0.35;
    }
    return col;
}

vec3 fog(vec3 col, vec3 P) {
    float d = length(P - u_eye) * u_fog_density;
    return mix(col, u_fog_col, 1.0 - exp(-d * d));
}
"""

# -- static meshes (terrain, obstacles): world-space vertices with colours -----------
STATIC_VS = HEADER + """
layout(location = 0) in vec3 a_pos;
layout(location = 1) in vec3 a_nrm;
layout(location = 2) in vec4 a_col;
uniform mat4 u_vp;
uniform mat4 u_light_vp;
out vec3 v_pos;
out vec3 v_nrm;
out vec4 v_col;
out vec4 v_lpos;
void main() {
    v_pos = a_pos;
    v_nrm = a_nrm;
    v_col = a_col;
    v_lpos = u_light_vp * vec4(a_pos, 1.0);
    gl_Position = u_vp * vec4(a_pos, 1.0);
}
"""

STATIC_FS = HEADER + LIGHTING + """
in vec3 v_pos;
in vec3 v_nrm;
in vec4 v_col;
in vec4 v_lpos;
uniform float u_grid;    // 0: no grid lines; 1: full strength
out vec4 frag;

float grid_line(vec2 c) {
    vec2 g = abs(fract(c - 0.5) - 0.5) / max(fwidth(c), vec2(1e-4));
    return 1.0 - min(min(g.x, g.y), 1.0);
}

void main() {
    vec3 N = normalize(v_nrm);
    vec3 base = v_col.rgb;
    if (u_grid > 0.0 && N.y > 0.5) {
        float d = length(v_pos - u_eye);
        float fade = exp(-d * 0.035);
        float minor = grid_line(v_pos.xz);
        float major = grid_line(v_pos.xz / 5.0);
        base *= 1.0 - u_grid * fade * (0.10 * minor + 0.22 * major);
    }
    vec3 col = shade(base, v_col.a, N, v_pos, v_lpos);
    frag = vec4(fog(col, v_pos), 1.0);
}
"""

# -- instanced unit meshes (legs, body, markers, gizmos) ------------------------------
INSTANCED_VS = HEADER + """
layout(location = 0) in vec3 a_pos;
layout(location = 1) in vec3 a_nrm;
layout(location = 3) in vec4 i_m0;
layout(location = 4) in vec4 i_m1;
layout(location = 5) in vec4 i_m2;
layout(location = 6) in vec4 i_m3;
layout(location = 7) in vec4 i_col;
uniform mat4 u_vp;
uniform mat4 u_light_vp;
out vec3 v_pos;
out vec3 v_nrm;
out vec4 v_col;
out vec4 v_lpos;
void main() {
    mat4 m = mat4(i_m0, i_m1, i_m2, i_m3);
    vec4 w = m * vec4(a_pos, 1.0);
    mat3 m3 = mat3(m);
    // m3 = R * diag(s): the normal matrix is m3 * diag(1 / s^2)
    vec3 s2 = vec3(dot(m3[0], m3[0]), dot(m3[1], m3[1]), dot(m3[2], m3[2]));
    v_nrm = m3 * (a_nrm / max(s2, vec3(1e-12)));
    v_pos = w.xyz;
    v_col = i_col;
    v_lpos = u_light_vp * w;
    gl_Position = u_vp * w;
}
"""

INSTANCED_FS = HEADER + LIGHTING + """
in vec3 v_pos;
in vec3 v_nrm;
in vec4 v_col;
in vec4 v_lpos;
out vec4 frag;
void main() {
    vec3 col = shade(v_col.rgb, v_col.a, normalize(v_nrm), v_pos, v_lpos);
    frag = vec4(fog(col, v_pos), 1.0);
}
"""

DEPTH_FS = HEADER + """
void main() {}
"""

# -- sky: a full-screen triangle behind everything --------------------------------------
SKY_VS = HEADER + """
out vec2 v_ndc;
void main() {
    vec2 p = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2)) * 2.0 - 1.0;
    v_ndc = p;
    gl_Position = vec4(p, 1.0, 1.0);
}
"""

SKY_FS = HEADER + """
in vec2 v_ndc;
uniform mat4 u_inv_vp;
uniform vec3 u_eye;
uniform vec3 u_sun_dir;
uniform vec3 u_horizon;
uniform vec3 u_zenith;
uniform vec3 u_below;
out vec4 frag;
void main() {
    vec4 w = u_inv_vp * vec4(v_ndc, 1.0, 1.0);
    vec3 dir = normalize(w.xyz / w.w - u_eye);
    float h = dir.y;
    vec3 col = h >= 0.0 ? mix(u_horizon, u_zenith, pow(clamp(h, 0.0, 1.0), 0.55))
                        : mix(u_horizon, u_below, clamp(-h * 4.0, 0.0, 1.0));
    float sun = max(dot(dir, u_sun_dir), 0.0);
    col += vec3(1.0, 0.92, 0.75) * (pow(sun, 900.0) * 1.2 + pow(sun, 24.0) * 0.18);
    frag = vec4(col, 1.0);
}
"""

# -- HUD: a textured screen quad in pixels -------------------------------------------------
HUD_VS = HEADER + """
layout(location = 0) in vec2 a_xy;
layout(location = 1) in vec2 a_uv;
uniform vec2 u_screen;
out vec2 v_uv;
void main() {
    v_uv = a_uv;
    gl_Position = vec4(a_xy.x / u_screen.x * 2.0 - 1.0, 1.0 - a_xy.y / u_screen.y * 2.0, 0.0, 1.0);
}
"""

HUD_FS = HEADER + """
in vec2 v_uv;
uniform sampler2D u_tex;
out vec4 frag;
void main() {
    frag = texture(u_tex, v_uv);
}
"""
