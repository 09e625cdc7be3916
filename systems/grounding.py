"""Stage ``grounding``: put every leg target (and planted foot) on a surface a foot can stand on.

Targets ride with the body frame, led by the body's velocity (and turn) so
feet land ahead instead of lagging, and are found by a ray along the body's
down direction from the body side.  A target whose way from the leg root is
cut by a solid (a wall, a hill steeper than the leg can see over) is pulled
back in front of that solid, so no target lies inside or behind it, and a
target the leg could only reach through a solid (past a drop, beyond a
crest) is pulled nearer the body.
Planted handles are re-cast vertically in place (only their height changes)
so a foot follows ground that changes under it.  A miss keeps the last point.
"""

from __future__ import annotations

import esper
import numpy as np

from arakne.systems import climb
from arakne.systems.arrive import wrap_angle
from arakne.systems.common import DEFAULT_DT, ray_origins_y, the_crowd, the_ground
from arakne.systems.frames import body_to_world
from arakne.systems.raycast import cast_down
from arakne.systems.solids import cast_rays, segment_penetration
from arakne.systems.terrain_gen import height_at

LEAD_STEPS = 1.0
"""Targets lead by the body's velocity times this many step durations."""
MAX_LEAD_TURN = 0.6
"""Largest lead of a turn (radians), so a turn at once does not fling the targets."""
FOOT_RECAST = 0.05
"""A planted foot is re-cast from at least this far (m) over itself."""
TARGET_CLEAR = 0.05
"""A target whose straight line from the root goes deeper than this into a solid is pulled in."""
PULL_BACK = (0.75, 0.5)
"""Fractions of the root-to-target way tried, in order, for such a target."""
WALL_MARGIN = 0.12
"""A target cut off by a solid is put this far (m) in front of it."""


def step_time(crowd) -> np.ndarray:
    """(L,) rough duration of one step: two gaps at the leg's speed."""
    return 2.0 * crowd.step_gap / np.maximum(crowd.leg_speed, 1e-6)


def led_rest(crowd, dt: float | None) -> tuple[np.ndarray, np.ndarray]:
    """(L,3) body-frame rest points turned by the lead of the turn, (L,3) world lead of the motion.

    Velocity and turn rate come from this frame's move (``pos - last_pos``,
    ``yaw - last_yaw``): the mover has moved, the body stage has not yet run.
    """
    local = crowd.rest_local
    if dt is None or dt <= 0.0:
        return local, np.zeros_like(local)
    sp = crowd.spider
    lead_t = LEAD_STEPS * step_time(crowd)
    vel = (crowd.pos - crowd.last_pos) / dt
    vel[:, 1] = 0.0
    lead = vel[sp] * lead_t[:, None]
    cap = 0.25 * crowd.reach
    ln = np.linalg.norm(lead, axis=1)
    lead *= (np.minimum(ln, cap) / np.maximum(ln, 1e-12))[:, None]
    turn = np.clip(wrap_angle(crowd.yaw - crowd.last_yaw)[sp] / dt * lead_t,
                   -MAX_LEAD_TURN, MAX_LEAD_TURN)
    c, s = np.cos(turn), np.sin(turn)  # about the body's up: x' = x c + z s, z' = -x s + z c
    out = local.copy()
    out[:, 0] = local[:, 0] * c + local[:, 2] * s
    out[:, 2] = -local[:, 0] * s + local[:, 2] * c
    return out, lead


def cast_along_down(origins, down, terrain, obstacles):
    """Rays from ``origins`` along ``down`` (L,3 unit): where a foot can stand.

    The tilted ray picks the spot (x, z); the foothold there is the top
    surface under the ray's origin height (the down-ray kernel), so a ray
    that meets the side of a solid puts the foot at the foot of that side,
    never on the side itself.  A ray that starts under the terrain, or
    misses, is a vertical ray from its origin (the heightfield is a floor,
    found even from below).
    """
    spot = origins.copy()
    tilted = np.flatnonzero((down[:, 0] != 0.0) | (down[:, 2] != 0.0))
    if tilted.size:
        o = origins[tilted]
        under = height_at(terrain.heights, terrain.size, o[:, 0], o[:, 2]) > o[:, 1]
        t, _, h = cast_rays(o, down[tilted], np.inf, terrain.heights, terrain.size, obstacles)
        p = o + down[tilted] * np.where(h, t, 0.0)[:, None]
        good = h & ~under
        flat = down[tilted[good]].copy()
        flat[:, 1] = 0.0
        flat /= np.maximum(np.linalg.norm(flat, axis=1, keepdims=True), 1e-12)
        spot[tilted[good], 0] = p[good, 0] - 1e-3 * flat[:, 0]  # the side the ray came from
        spot[tilted[good], 2] = p[good, 2] - 1e-3 * flat[:, 2]
    points, hit, _ = cast_down(spot, terrain.heights, terrain.size, obstacles)
    return points, hit


def ground_legs(crowd, terrain, obstacles, dt: float | None = None) -> None:
    """Ride the leg targets with the body frame and ground them (and the planted feet)."""
    n = crowd.n_legs
    if n == 0:
        return
    _, climbing = climb.rows_of(crowd)  # climbing legs: systems.climb grounds them on any face
    held = (crowd.handle[climbing].copy(), crowd.ground_normal[climbing].copy(),
            crowd.target_pos[climbing].copy())
    sp = crowd.spider
    local, lead = led_rest(crowd, dt)
    ride = body_to_world(crowd.pos, crowd.up, crowd.forward, local, sp) + lead
    up = crowd.up[sp]
    rise = np.minimum(crowd.max_step_height, crowd.default_height[sp])
    origins = ride + up * rise[:, None]
    # the way from the root to the ray's origin must be free: else stand in front of what cuts it
    roots = body_to_world(crowd.pos, crowd.up, crowd.forward, crowd.root_local, sp)
    way = origins - roots
    dist = np.linalg.norm(way, axis=1)
    t, _, cut = cast_rays(roots, way, dist, terrain.heights, terrain.size, obstacles)
    if cut.any():
        back = np.maximum(t[cut] - WALL_MARGIN, 0.0) / np.maximum(dist[cut], 1e-12)
        origins[cut] = roots[cut] + way[cut] * back[:, None]
    points, hit = cast_along_down(origins, -up, terrain, obstacles)
    # a foothold the leg could only reach through a solid (past a drop, over a crest): nearer
    bad = np.flatnonzero(hit & (segment_penetration(roots, points, terrain.heights, terrain.size,
                                                    obstacles) > TARGET_CLEAR))
    flat = way - np.sum(way * up, axis=1, keepdims=True) * up
    for keep in PULL_BACK:
        if bad.size == 0:
            break
        o = origins[bad] - flat[bad] * (1.0 - keep)
        p, h = cast_along_down(o, -up[bad], terrain, obstacles)
        d = segment_penetration(roots[bad], p, terrain.heights, terrain.size, obstacles)
        better = h & (d < TARGET_CLEAR)
        points[bad[better]] = p[better]
        bad = bad[~better]
    crowd.target_pos[hit] = points[hit]

    planted = np.flatnonzero(~crowd.stepping)
    if planted.size:
        o = crowd.handle[planted].copy()
        # never from inside what the foot stands on (a hip lower than a step's top)
        o[:, 1] = np.maximum(ray_origins_y(crowd, o[:, 1], planted), o[:, 1] + FOOT_RECAST)
        p, h, normal = cast_down(o, terrain.heights, terrain.size, obstacles)
        crowd.handle[planted[h], 1] = p[h, 1]
        crowd.ground_normal[planted[h]] = normal[h]
    if climbing.size:
        crowd.handle[climbing], crowd.ground_normal[climbing], crowd.target_pos[climbing] = held
        climb.ground(crowd, climbing, terrain, obstacles, dt)


class GroundingProcessor(esper.Processor):
    name = "grounding"

    def process(self, dt: float = DEFAULT_DT) -> None:
        crowd = the_crowd()
        if crowd is None:
            return
        terrain, obstacles = the_ground()
        ground_legs(crowd, terrain, obstacles, dt)
