"""GLSL 3.30 core sources of the renderer.

Sources are specialised with ``#define`` lines (:func:`variant`) rather than
run-time branches: a software rasteriser (Mesa llvmpipe) runs both sides of
an ``if`` on a uniform, so features that are off must not be in the code.
"""

from __future__ import annotations

HEADER = "#version 330 core\n"


def variant(source: str, **defines) -> str:
    """``source`` (which starts with :data:`HEADER`) with ``#define NAME VALUE`` lines added."""
    lines = "".join(f"#define {k} {int(v)}\n" for k, v in defines.items())
    assert source.startswith(HEADER)
    return HEADER + lines + source[len(HEADER):]


# -- shared lighting (fragment) ----------------------------------------------------
# defines: SHADOW_TAPS (0, 1 or 4), GLOSSY (0/1: materials read from colour alpha)
LIGHTING = """
#ifndef SHADOW_TAPS
#define SHADOW_TAPS 1
#endif
#ifndef GLOSSY
#define GLOSSY 0
#endif
uniform vec3 u_eye;
uniform vec3 u_sun_dir;      // unit, toward the sun
uniform vec3 u_sun_col;
uniform vec3 u_sky_col;      // ambient from above
uniform vec3 u_bounce_col;   // ambient from below
uniform vec3 u_fog_col;
uniform sampler2DShadow u_shadow;
uniform float u_shadow_texel;

float shadow_at(vec4 lp, float ndl) {
#if SHADOW_TAPS == 0
    return 1.0;
#else
    vec3 p = lp.xyz / lp.w * 0.5 + 0.5;
    float bias = 0.0008 + 0.0025 * (1.0 - ndl);
    float z = min(p.z, 1.0) - bias;   // outside the map's depth range: lit
#if SHADOW_TAPS == 1
    float s = texture(u_shadow, vec3(p.xy, z));
#else
    float t = u_shadow_texel;
    float s = texture(u_shadow, vec3(p.xy + vec2(-0.6, -0.6) * t, z));
    s += texture(u_shadow, vec3(p.xy + vec2(0.6, -0.6) * t, z));
    s += texture(u_shadow, vec3(p.xy + vec2(-0.6, 0.6) * t, z));
    s += texture(u_shadow, vec3(p.xy + vec2(0.6, 0.6) * t, z));
    s *= 0.25;
#endif
    return s;  // the map's border (clamp) compares as lit outside it
#endif
}

vec3 shade(vec3 base, float material, vec3 N, vec3 P, vec4 light_pos) {
    float ndl = max(dot(N, u_sun_dir), 0.0);
    float sh = shadow_at(light_pos, ndl);
    vec3 ambient = mix(u_bounce_col, u_sky_col, N.y * 0.5 + 0.5);
    vec3 col = base * (ambient + u_sun_col * (ndl * mix(0.18, 1.0, sh)));
#if GLOSSY
    vec3 V = normalize(u_eye - P);
    if (material > 1.5) return base;  // unlit gizmo colour
    if (material > 0.5) {  // glossy chitin: specular highlight and a little rim light
        vec3 H = normalize(u_sun_dir + V);
        float nh = max(dot(N, H), 0.0);
        float nh2 = nh * nh; float nh4 = nh2 * nh2; float nh8 = nh4 * nh4;
        float nh16 = nh8 * nh8; float nh32 = nh16 * nh16;
        col += u_sun_col * (nh32 * nh16 * 0.55 * sh);
        float rim = 1.0 - max(dot(N, V), 0.0);
        col += u_sky_col * (rim * rim * rim * 0.35);
    }
#endif
    return col;
}
"""

# -- vertex side: fog factor per vertex ---------------------------------------------
FOG_VS = """
uniform vec3 u_eye;
uniform float u_fog_density;
float fog_factor(vec3 p) {
    float d = length(p - u_eye) * u_fog_density;
    return 1.0 - exp(-d * d);
}
"""

# -- static meshes (terrain, obstacles): world-space vertices with colours -----------
# Lit per vertex (smooth terrain normals, flat obstacle faces: the same picture
# as per-pixel lighting, at a fraction of the fill cost on a CPU rasteriser),
# with the fog folded in: the fragment only looks the sun's shadow up, adds
# the two terms and draws the grid lines.  Every operation per pixel counts
# on llvmpipe (a full-screen mat4 product costs it ~10 ms a frame).
STATIC_VS = HEADER + FOG_VS + """
layout(location = 0) in vec3 a_pos;
layout(location = 1) in vec3 a_nrm;
layout(location = 2) in vec4 a_col;
uniform mat4 u_vp;
uniform mat4 u_light_vp;
uniform vec3 u_sun_dir;
uniform vec3 u_sun_col;
uniform vec3 u_sky_col;
uniform vec3 u_bounce_col;
uniform vec3 u_fog_col;
uniform float u_grid;  // grid line strength
#ifndef SHADOW_TAPS
#define SHADOW_TAPS 1
#endif
out vec3 v_lit;     // the colour where the sun is shadowed (sky light, fogged); without the shadow lookup, lit
#if SHADOW_TAPS
out vec3 v_sun;     // what the sun adds where it is not shadowed (fogged)
out vec3 v_lpos;    // shadow map coordinates (the sun's projection is orthographic)
#endif
out vec3 v_grid;    // world x, world z, grid strength (upward faces, fades in the fog)
void main() {
    vec3 N = normalize(a_nrm);
    float ndl = max(dot(N, u_sun_dir), 0.0);
    float fog = fog_factor(a_pos);
    vec3 sun = a_col.rgb * u_sun_col * ndl;
    vec3 ambient = a_col.rgb * mix(u_bounce_col, u_sky_col, N.y * 0.5 + 0.5);
    v_lit = (1.0 - fog) * (ambient + 0.18 * sun) + fog * u_fog_col;
#if SHADOW_TAPS
    v_sun = (1.0 - fog) * 0.82 * sun;
    vec3 lp = (u_light_vp * vec4(a_pos, 1.0)).xyz * 0.5 + 0.5;
    lp.z = min(lp.z, 1.0) - (0.0008 + 0.0025 * (1.0 - ndl));  // slope-scaled bias
    v_lpos = lp;
#else
    v_lit += (1.0 - fog) * 0.82 * sun;  // nothing shadows it: the sun's whole share (fewer outputs to interpolate)
#endif
    v_grid = vec3(a_pos.x, a_pos.z, u_grid * (1.0 - fog) * step(0.5, N.y));
    gl_Position = u_vp * vec4(a_pos, 1.0);
}
"""

# defines: GRID (0/1), SHADOW_TAPS (0, 1, 4)
STATIC_FS = HEADER + """
#ifndef GRID
#define GRID 0
#endif
#ifndef SHADOW_TAPS
#define SHADOW_TAPS 1
#endif
in vec3 v_lit;
#if SHADOW_TAPS
in vec3 v_sun;
in vec3 v_lpos;
#endif
in vec3 v_grid;
uniform sampler2DShadow u_shadow;
uniform float u_shadow_texel;
out vec4 frag;

void main() {
#if SHADOW_TAPS == 0
    vec3 col = v_lit;
#else
    vec3 p = v_lpos;
#if SHADOW_TAPS == 1
    float sh = texture(u_shadow, p);
#else
    float t = u_shadow_texel;
    float sh = 0.25 * (texture(u_shadow, p + vec3(-0.6, -0.6, 0.0) * t)
                     + texture(u_shadow, p + vec3(0.6, -0.6, 0.0) * t)
                     + texture(u_shadow, p + vec3(-0.6, 0.6, 0.0) * t)
                     + texture(u_shadow, p + vec3(0.6, 0.6, 0.0) * t));
#endif
    vec3 col = v_lit + v_sun * sh;
#endif
#if GRID
    // lines 1 m apart, every fifth darker; about one pixel wide at any distance
    vec2 c = v_grid.xy;
    vec2 inv = 1.0 / max(fwidth(c), vec2(1e-4));
    vec2 g1 = abs(fract(c - 0.5) - 0.5) * inv;
    vec2 g5 = abs(fract(c * 0.2 - 0.5) - 0.5) * (5.0 * inv);
    float minor = max(1.0 - min(g1.x, g1.y), 0.0);
    float major = max(1.0 - min(g5.x, g5.y), 0.0);
    col *= 1.0 - v_grid.z * (0.10 * minor + 0.22 * major);
#endif
    frag = vec4(col, 1.0);
}
"""

# -- instanced unit meshes (legs, body, markers, gizmos) ------------------------------
INSTANCED_VS = HEADER + FOG_VS + """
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
out float v_fog;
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
    v_fog = fog_factor(w.xyz);
    gl_Position = u_vp * w;
}
"""

INSTANCED_FS = HEADER + "#define GLOSSY 1\n" + LIGHTING + """
in vec3 v_pos;
in vec3 v_nrm;
in vec4 v_col;
in vec4 v_lpos;
in float v_fog;
out vec4 frag;
void main() {
    vec3 N = normalize(v_nrm);
    if (!gl_FrontFacing) N = -N;   // thin gizmo tubes are drawn two-sided
    vec3 col = shade(v_col.rgb, v_col.a, N, v_pos, v_lpos);
    frag = vec4(mix(col, u_fog_col, v_fog), 1.0);
}
"""

# -- instanced, lit per vertex (software GL): the fragment only adds the shadow -------------
# A CPU rasteriser pays for every shaded pixel; crowds of spiders cover many.
# Lighting the vertices (ambient, sun, specular, rim) and keeping one shadow
# lookup per pixel is the same picture on meshes this fine, at a fraction of
# the fill cost (the static meshes do the same).
INSTANCED_VERTEX_LIT_VS = HEADER + FOG_VS + """
layout(location = 0) in vec3 a_pos;
layout(location = 1) in vec3 a_nrm;
layout(location = 3) in vec4 i_m0;
layout(location = 4) in vec4 i_m1;
layout(location = 5) in vec4 i_m2;
layout(location = 6) in vec4 i_m3;
layout(location = 7) in vec4 i_col;
uniform mat4 u_vp;
uniform mat4 u_light_vp;
uniform vec3 u_sun_dir;
uniform vec3 u_sun_col;
uniform vec3 u_sky_col;
uniform vec3 u_bounce_col;
uniform vec3 u_fog_col;
out vec3 v_ambient;   // what is lit by the sky (and unlit colours), fogged
out vec3 v_sun;       // what the sun adds where it is not shadowed, fogged
out vec3 v_lpos;
void main() {
    mat4 m = mat4(i_m0, i_m1, i_m2, i_m3);
    vec4 w = m * vec4(a_pos, 1.0);
    mat3 m3 = mat3(m);
    vec3 s2 = vec3(dot(m3[0], m3[0]), dot(m3[1], m3[1]), dot(m3[2], m3[2]));
    vec3 N = normalize(m3 * (a_nrm / max(s2, vec3(1e-12))));
    vec3 base = i_col.rgb;
    float material = i_col.a;
    float ndl = max(dot(N, u_sun_dir), 0.0);
    vec3 ambient = base * mix(u_bounce_col, u_sky_col, N.y * 0.5 + 0.5);
    vec3 sun = base * u_sun_col * ndl;
    if (material > 1.5) {  // unlit gizmo colour
        ambient = base; sun = vec3(0.0);
    } else if (material > 0.5) {  // glossy chitin: highlight (shadowed with the sun) and rim
        vec3 V = normalize(u_eye - w.xyz);
        vec3 H = normalize(u_sun_dir + V);
        float nh = max(dot(N, H), 0.0);
        float nh2 = nh * nh; float nh4 = nh2 * nh2; float nh8 = nh4 * nh4;
        float nh16 = nh8 * nh8; float nh32 = nh16 * nh16;
        sun += u_sun_col * (nh32 * nh16 * 0.55);
        float rim = 1.0 - max(dot(N, V), 0.0);
        ambient += u_sky_col * (rim * rim * rim * 0.35);
    }
    float fog = fog_factor(w.xyz);
    v_ambient = (1.0 - fog) * (ambient + 0.18 * sun) + fog * u_fog_col;
    v_sun = (1.0 - fog) * 0.82 * sun;
    vec3 lp = (u_light_vp * w).xyz * 0.5 + 0.5;
    lp.z = min(lp.z, 1.0) - (0.0008 + 0.0025 * (1.0 - ndl));
    v_lpos = lp;
    gl_Position = u_vp * w;
}
"""

# defines: SHADOW_TAPS (0 or 1)
INSTANCED_VERTEX_LIT_FS = HEADER + """
#ifndef SHADOW_TAPS
#define SHADOW_TAPS 1
#endif
in vec3 v_ambient;
in vec3 v_sun;
in vec3 v_lpos;
uniform sampler2DShadow u_shadow;
out vec4 frag;
void main() {
#if SHADOW_TAPS == 0
    float sh = 1.0;
#else
    float sh = texture(u_shadow, v_lpos);
#endif
    frag = vec4(v_ambient + v_sun * sh, 1.0);
}
"""

# -- decals (footprints): instanced unit quads on the ground, multiplied into it ------------
# Drawn after the ground with depth writes off and blending DST_COLOR * src:
# the output is the factor the ground's colour (lit, shadowed, fogged) is
# multiplied by, so a mark darkens whatever it lies on and fades with the fog.
DECAL_VS = HEADER + FOG_VS + """
layout(location = 0) in vec3 a_pos;
layout(location = 3) in vec4 i_m0;
layout(location = 4) in vec4 i_m1;
layout(location = 5) in vec4 i_m2;
layout(location = 6) in vec4 i_m3;
layout(location = 7) in vec4 i_col;
uniform mat4 u_vp;
out vec2 v_uv;      // the unit quad's xz: the oval is the unit circle
out vec4 v_col;     // rgb tint, a opacity
out float v_fog;
void main() {
    vec4 w = mat4(i_m0, i_m1, i_m2, i_m3) * vec4(a_pos, 1.0);
    v_uv = a_pos.xz;
    v_col = i_col;
    v_fog = fog_factor(w.xyz);
    gl_Position = u_vp * w;
}
"""

DECAL_FS = HEADER + """
in vec2 v_uv;
in vec4 v_col;
in float v_fog;
out vec4 frag;
void main() {
    float r = length(v_uv);
    if (r > 1.0) discard;
    float a = v_col.a * (1.0 - smoothstep(0.55, 1.0, r)) * (1.0 - v_fog);
    frag = vec4(mix(vec3(1.0), v_col.rgb, a), 1.0);
}
"""

DEPTH_FS = HEADER + """
void main() {}
"""

# -- sky: a full-screen triangle behind everything --------------------------------------
# The view direction is interpolated from the triangle's corners (on the far
# plane w = 1, so the interpolation is linear and exact): no matrix product
# per pixel.
SKY_VS = HEADER + """
uniform mat4 u_inv_vp;
uniform vec3 u_eye;
out vec3 v_dir;   // toward the far plane (not unit)
void main() {
    vec2 p = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2)) * 2.0 - 1.0;
    vec4 w = u_inv_vp * vec4(p, 1.0, 1.0);
    v_dir = (w.xyz - u_eye * w.w) * sign(w.w);   // (w.xyz / w.w - eye), scaled by |w.w|
    gl_Position = vec4(p, 1.0, 1.0);
}
"""

SKY_FS = HEADER + """
in vec3 v_dir;
uniform vec3 u_sun_dir;
uniform vec3 u_horizon;
uniform vec3 u_zenith;
uniform vec3 u_below;
out vec4 frag;
void main() {
    vec3 dir = normalize(v_dir);
    float h = dir.y;
    vec3 up = mix(u_horizon, u_zenith, sqrt(clamp(h, 0.0, 1.0)));
    vec3 down = mix(u_horizon, u_below, clamp(-h * 4.0, 0.0, 1.0));
    vec3 col = h >= 0.0 ? up : down;
    float sun = max(dot(dir, u_sun_dir), 0.0);
    float s2 = sun * sun; float s4 = s2 * s2; float s8 = s4 * s4; float s16 = s8 * s8;
    float s32 = s16 * s16; float s64 = s32 * s32; float s128 = s64 * s64; float s256 = s128 * s128;
    col += vec3(1.0, 0.92, 0.75) * (s256 * s256 * 1.2 + s16 * s8 * 0.18);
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
