"""Foot targets of walkers: the ground queries the ``grounding`` and ``body`` stages share.

A walker's leg target rides with its body frame (led by the body's move),
is found by a ray along the body's down direction onto a top surface, and is
moved in front of a solid that cuts it off from the leg root
(:func:`cast_targets`).  The ``grounding`` stage casts every walker's
targets the same way in one compiled call (``systems.walker_ground``), with
:func:`search_targets` for the few cut off or past a drop; the ``body``
stage casts again, from the restored pose, the targets of the walkers whose
move it refused (:func:`recast_refused`).
Neither calls the other: replacing one stage leaves the other's use intact.
"""

from __future__ import annotations

import numpy as np

from arakne.systems.arrive import wrap_angle
from arakne.systems.footing import NEAR_SOLID, NEEDS_FIX, PAST_DROP, ride_and_cast
from arakne.systems.gait import point_in_solid
from arakne.systems.ground_service import ground
from arakne.systems.ik import LIFT
from arakne.systems.ledges import keep_targets_on_top
from arakne.systems.params import GROUNDING, LEDGES
from arakne.systems.rhythm import lead_times

WORLD_DOWN = np.array([0.0, -1.0, 0.0])
"""Straight down (a direction, not a parameter)."""


def foot_room() -> np.ndarray:
    """(3,) the room a foothold needs over it (``GROUNDING.foot_room`` along +y)."""
    return np.array([0.0, GROUNDING.foot_room, 0.0])


def cast_along_down(origins, down, terrain, obstacles, extra=None):
    """Footholds for rays from ``origins`` along ``down`` (L,3 unit), on top surfaces.

    The spot (x, z) is where the ray meets the surface found under the
    origin (one refinement: a vertical ray under the origin gives the
    distance along the ray, a second one under that point the foothold), so
    a tilted body looks for its feet along its own down direction; the
    foothold is always the top surface under the origin's height there
    (never the side of a solid).  Level rays are one vertical ray.
    ``extra`` (m,3) origins of plain vertical rays ride along in the first
    batch; their ``(points, hit, normals)`` are returned third.
    """
    n = len(origins)
    both = origins if extra is None else np.concatenate([origins, extra])
    all_points, all_hit, all_normals = _cast_vertical(both, terrain, obstacles)
    points, hit = all_points[:n], all_hit[:n]
    tilted = np.flatnonzero(hit & ((down[:, 0] != 0.0) | (down[:, 2] != 0.0)))
    if tilted.size:
        d = down[tilted]
        o = origins[tilted]
        t = (o[:, 1] - points[tilted, 1]) / np.maximum(-d[:, 1], 0.2)  # along the ray to that height
        spot = o + d * t[:, None]
        spot[:, 1] = o[:, 1]
        p, h, _ = ground(terrain, obstacles).down(spot)
        points[tilted[h]] = p[h]
    rest = (all_points[n:], all_hit[n:], all_normals[n:])
    return points, hit, rest


def cast_targets(crowd, rows: np.ndarray, terrain, obstacles, dt: float | None = None, extra=None):
    """Footholds of the targets of legs ``rows`` from the current body poses.

    Each rest point rides with its body frame (led by this frame's move when
    ``dt`` is given), a ray along the body's down direction grounds it, and a
    foothold the leg reaches only through a solid is moved in front of it
    (:func:`_fix_cut_targets`).  ``extra`` (m,3) origins of plain vertical
    rays are cast too (as :func:`cast_along_down` does).

    The riding, the rays and the root-to-foot test run in one pass over the
    legs (:func:`systems.footing.ride_and_cast`); only the legs it flags (a
    foothold near an obstacle, cut off, or past a drop) are looked at again.

    Returns
    -------
    points : (r, 3) float64
    hit : (r,) bool
    extra_hits : tuple
        ``(points, hit, normals)`` of the ``extra`` rays.
    """
    rows = np.asarray(rows)
    vel = turn_rate = None
    if dt is not None and dt > 0.0:  # this frame's move: the mover has moved, the body stage has not yet run
        vel = (crowd.pos - crowd.last_pos) / dt
        vel[:, 1] = 0.0
        turn_rate = wrap_angle(crowd.yaw - crowd.last_yaw) / dt
        lead_time, turn_bounds = lead_times(crowd)
    else:
        lead_time = turn_bounds = None
    points, hit, origins, roots, flags = ride_and_cast(
        crowd, rows, terrain, obstacles, vel, turn_rate, GROUNDING.lead_steps, GROUNDING.max_lead_turn, LIFT,
        foot_room(), GROUNDING.target_clear, LEDGES.drop_slack, lead_time=lead_time, turn_bounds=turn_bounds)
    near = np.flatnonzero(flags & NEAR_SOLID)
    if near.size:  # a foothold the leg reaches only through a solid (in the seam under one)
        flags[near[no_room(points[near], terrain, obstacles)]] |= NEEDS_FIX
    search_targets(crowd, rows, terrain, obstacles, points, hit, origins, roots, flags)
    if extra is None:
        rest = (np.zeros((0, 3)), np.zeros(0, bool), np.zeros((0, 3)))
    else:
        rest = _cast_vertical(extra, terrain, obstacles)
    return points, hit, rest


def search_targets(crowd, rows, terrain, obstacles, points, hit, origins, roots, flags) -> None:
    """The searches of :func:`cast_targets` for the legs ``rows`` its ``flags`` mark (``points``, ``hit`` in place).

    A foothold flagged ``NEEDS_FIX`` (cut off from its root, out of reach,
    no room over it) is moved in front of what cuts it off
    (:func:`_fix_cut_targets`); then, if any was or some is ``PAST_DROP``,
    the targets past a drop are pulled back onto the top
    (:func:`systems.ledges.keep_targets_on_top`).  ``origins``, ``roots``
    (r, 3) and ``flags`` (r,) are :func:`systems.footing.ride_and_cast`'s.
    """
    bad = np.flatnonzero(flags & NEEDS_FIX)
    if bad.size:
        up = crowd.up[crowd.spider[rows]]
        _fix_cut_targets(terrain, obstacles, bad, roots, origins, up, points, crowd.reach[rows[bad]])
    if bad.size or (flags & PAST_DROP).any():  # a drop is an edge
        keep_targets_on_top(crowd, points, hit, origins, terrain, obstacles, rows=rows)


def recast_refused(crowd, spiders: np.ndarray, terrain, obstacles) -> None:
    """Cast again the targets of ``spiders`` whose move the body stage refused (batched).

    The grounding stage runs before the body stage, so in a frame whose move is then
    refused (``blocked``) the targets were cast from the refused pose, whose
    front roots may already be in the wall it met: their footholds would lie
    in the wall's footprint.  Cast from the restored pose instead (it stands
    still: no lead).  A foot that landed this frame on one of those targets
    (its handle is that target exactly) lands on the new one: it is still in
    the frame of its landing, so it does not slide.
    """
    if spiders.size == 0 or crowd.n_legs == 0:
        return
    rows = np.flatnonzero(np.isin(crowd.spider, spiders))
    if rows.size == 0:
        return
    points, hit, _ = cast_targets(crowd, rows, terrain, obstacles)
    old = crowd.target_pos[rows]
    landed = hit & ~crowd.stepping[rows] & np.all(crowd.handle[rows] == old, axis=1)
    crowd.handle[rows[landed]] = points[landed]
    crowd.target_pos[rows[hit]] = points[hit]


def no_room(points, terrain, obstacles) -> np.ndarray:
    """(n,) True where a foothold has a solid on it or just over it (``foot_room()``).

    A foothold in the seam between the ground and a solid resting on it (the
    bottom of a box on the terrain) is reached only through that solid.
    """
    out = np.zeros(len(points), bool)
    near = np.flatnonzero(ground(terrain, obstacles).near(points, foot_room()))  # the terrain has no overhangs
    if near.size:
        p = points[near]
        over = ground(terrain, obstacles).segment_depth(p + LIFT, p + foot_room())
        out[near] = (over > 1e-3) | point_in_solid(p + LIFT, terrain, obstacles)
    return out


def _fix_cut_targets(terrain, obstacles, bad, roots, origins, up, points, reach) -> None:
    """Re-ground the targets ``bad`` in front of what cuts them off, or nearer (in place in ``points``).

    The ray's origin moves in front of the first solid on the way from the
    root to it; then nearer the body (``GROUNDING.pull_back``) until the straight
    root-to-foot line is clear and the foothold is within the leg's ``reach``
    (m,): a leg stretched to a foothold it cannot reach (down off a top) would
    leave the foot on the ground short of it and the straight leg grazing the
    top's edge.  Last, a try straight down (not along the body's down).  A
    target that stays cut off or far keeps the nearest try along the body's down.
    """
    r, o = roots[bad], origins[bad].copy()
    way = o - r
    dist = np.linalg.norm(way, axis=1)
    t, _, cut = ground(terrain, obstacles).rays(r, way, dist)
    back = np.maximum(np.where(cut, t, dist) - GROUNDING.wall_margin, 0.0) / np.maximum(dist, 1e-12)
    o = r + way * back[:, None]
    u = up[bad]
    flat = way - np.sum(way * u, axis=1, keepdims=True) * u
    left = np.arange(bad.size)
    # the last try casts straight down: along a steeply tilted body's down the ray runs
    # far off sideways before it meets a surface (out of reach however near its origin)
    for keep, vertical in [(1.0, False)] + [(k, False) for k in GROUNDING.pull_back] + [(GROUNDING.pull_back[-1], True)]:
        tries = o[left] - flat[left] * (1.0 - keep) * back[left, None]
        down = np.broadcast_to(WORLD_DOWN, tries.shape) if vertical else -u[left]
        p, h, _ = cast_along_down(tries, down, terrain, obstacles)
        d = ground(terrain, obstacles).segment_depth(r[left], p + LIFT)
        inside = no_room(p, terrain, obstacles)
        near = np.linalg.norm(p - r[left], axis=1) <= reach[left]
        good = h & (d <= GROUNDING.target_clear) & ~inside & near
        take = good if vertical else h  # the straight-down try replaces only a failed one by a good one
        points[bad[left[take]]] = p[take]
        left = left[~good]
        if left.size == 0:
            break


def _cast_vertical(origins, terrain, obstacles):
    """``cast_down`` from ``origins`` (m,3); past the square's edge the ground goes on at the edge's height."""
    points, hit, normals = ground(terrain, obstacles).down(origins)
    if not hit.all():
        _beyond_edge(origins, points, hit, terrain, obstacles)
    return points, hit, normals


def _beyond_edge(origins, points, hit, terrain, obstacles) -> None:
    """Re-cast the rays that missed (outside the square) from the nearest edge point, in place."""
    miss = np.flatnonzero(~hit)
    half = terrain.size / 2.0
    edge = origins[miss].copy()
    edge[:, [0, 2]] = np.clip(edge[:, [0, 2]], -half, half)
    again, found, _ = ground(terrain, obstacles).down(edge)
    points[miss, 1] = np.where(found, again[:, 1], points[miss, 1])
    points[miss, 0], points[miss, 2] = origins[miss, 0], origins[miss, 2]
    hit[miss] = found
