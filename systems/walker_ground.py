"""The walkers' grounding of one frame, fused: one compiled call over every walker leg.

Pure kernel (no esper).  :func:`ground_walker_legs` does, in one call, what
the ``grounding`` stage did as a chain of kernels and numpy steps: each
body's move and turn rate over the frame (``(pos - last_pos) / dt``, y = 0;
:func:`systems.arrive.wrap_angle` of the yaw change over ``dt``), the
rhythm's lead times (:func:`systems.rhythm.lead_times`), the led rest targets
ridden with the body frame and cast down
(:func:`systems.footing.ride_and_cast`), the room over a foothold near an
obstacle (:func:`systems.foot_targets.no_room`), the planted feet's re-cast
(:func:`systems.footing.recast_feet`, a climber's legs left alone) and the
targets written where their ray hit.  It calls the same per-row kernels as
those steps, so every number is theirs bit for bit.

A foothold cut off from its leg root (or out of its reach) and one past a
drop need the rare, longer searches of
:func:`systems.foot_targets.search_targets` (``_fix_cut_targets``, then
:func:`systems.ledges.keep_targets_on_top`); then the kernel stops before the
feet and the caller finishes with :func:`search_walker_legs`: those searches,
the feet and the targets in a second compiled call (the same float operations
in the same order as the numpy searches, so the same bits), or with the numpy
searches and :func:`finish_walker_legs`.
"""

from __future__ import annotations

import math

import numpy as np

from arakne.systems.collide import collide_one
from arakne.systems.footing import CHUNK, NEAR_SOLID, NEEDS_FIX, PAST_DROP, cast_edge, feet_rows, ride_rows
from arakne.systems.ground_data import near_boxes
from arakne.systems.ground_service import FLOOR
from arakne.systems.jit import njit, prange
from arakne.systems.parallel import ROW, twin
from arakne.systems.raycast import down_one
from arakne.systems.rhythm import lead_times_into
from arakne.systems.solid_rays import ray_solids
from arakne.systems.solid_segments import segments_range
from arakne.systems.stepping import npmax
from arakne.systems.terrain_gen import height_at_clamped
from arakne.systems.tolerances import TERRAIN_SEGMENT_TOL

__all__ = ["ground_walker_legs", "finish_walker_legs", "search_walker_legs", "NEEDS_SEARCH", "warmup"]

NEEDS_SEARCH = 1
"""Status of :func:`ground_walker_legs`: some foothold is cut off or past a drop (the caller finishes)."""

ROOM_DEPTH = 1e-3
"""A foothold whose room over it is cut deeper than this (m) is in a seam (``foot_targets.no_room``'s test)."""
PROBE_HALF = 1e-4
"""Half size (m) of the box ``gait.point_in_solid`` probes a point with."""

_PI = np.pi
_TWO_PI = 2.0 * np.pi


@njit(cache=True, nogil=True)
def _no_room_one(px, py, pz, H, R, size, data, grid, start, items, floor, lift, room, P1, A1, B1, m3, out1, Y1,
                 half1):  # pragma: no cover - compiled
    """``foot_targets.no_room`` of one foothold: a solid on it or just over it (``room``)."""
    P1[0, 0], P1[0, 1], P1[0, 2] = px, py, pz
    near_boxes(P1, room, data, grid, start, items, out1)
    if not out1[0]:
        return False
    ax, ay, az = px + lift[0], py + lift[1], pz + lift[2]
    A1[0, 0], A1[0, 1], A1[0, 2] = ax, ay, az
    B1[0, 0], B1[0, 1], B1[0, 2] = px + room[0], py + room[1], pz + room[2]
    segments_range(0, 1, A1, B1, H, size, data, grid, start, items, TERRAIN_SEGMENT_TOL, m3)
    if m3[0] > ROOM_DEPTH:
        return True
    if height_at_clamped(H, R, size, ax, az) > ay:  # gait.point_in_solid: under the terrain
        return True
    return collide_one(A1, Y1, half1, 0, floor, floor.shape[0], size, data)  # or in an obstacle's box


@njit(cache=True, nogil=True)
def _room_rows(lo, hi, points, flags, H, size, data, grid, start, items, floor, lift, room):  # pragma: no cover
    """Rows ``lo .. hi-1`` flagged near a solid: :data:`footing.NEEDS_FIX` where the foothold has no room."""
    R = H.shape[0]
    P1, A1, B1 = np.empty((1, 3)), np.empty((1, 3)), np.empty((1, 3))
    m3, out1, Y1 = np.empty(1), np.empty(1, np.bool_), np.zeros(1)
    half1 = np.full((1, 3), PROBE_HALF)
    for i in range(lo, hi):
        if flags[i] & NEAR_SOLID:
            if _no_room_one(points[i, 0], points[i, 1], points[i, 2], H, R, size, data, grid, start, items, floor,
                            lift, room, P1, A1, B1, m3, out1, Y1, half1):
                flags[i] |= NEEDS_FIX


# --------------------------------------------------------------------------
# the searches of a cut-off foothold and of one past a drop (foot_targets.search_targets)


@njit(cache=True, nogil=True)
def _along_down(tx, ty, tz, vertical, ux, uy, uz, H, R, size, data, grid, start, items):  # pragma: no cover
    """``foot_targets.cast_along_down`` of one ray along -up (or straight down): ``(px, py, pz, hit)``."""
    py, h, _, _, _ = cast_edge(tx, ty, tz, H, R, size, data, grid, start, items)
    px, pz = tx, tz
    if h and not vertical and (-ux != 0.0 or -uz != 0.0):  # tilted: one refinement along the body's down
        t = (ty - py) / npmax(uy, 0.2)
        sx, sz = tx + -ux * t, tz + -uz * t
        y2, h2, _, _, _ = down_one(sx, ty, sz, H, R, size, data, grid, start, items)
        if h2:
            px, py, pz = sx, y2, sz
    return px, py, pz, h


@njit(cache=True, nogil=True)
def _fix_cut_one(i, leg, ux, uy, uz, reach, roots, origins, points, H, R, size, data, grid, start, items, floor,
                 lift, room, wall_margin, pull_back, clear, P1, A1, B1, m3, out1, Y1, half1):  # pragma: no cover
    """``foot_targets._fix_cut_targets`` of row ``i`` (leg ``leg``, its body's up ``u``): ``points[i]`` in place."""
    rx, ry, rz = roots[i, 0], roots[i, 1], roots[i, 2]
    wx, wy, wz = origins[i, 0] - rx, origins[i, 1] - ry, origins[i, 2] - rz
    dist = math.sqrt(wx * wx + wy * wy + wz * wz)
    t = np.inf  # the ray from the root to the origin (solid_rays.cast_rays)
    if dist > 0.0:
        t, _, _, _ = ray_solids(H, R, size, data, rx, ry, rz, wx / dist, wy / dist, wz / dist, dist)
    back = npmax((t if t < np.inf else dist) - wall_margin, 0.0) / npmax(dist, 1e-12)
    ox, oy, oz = rx + wx * back, ry + wy * back, rz + wz * back
    s = wx * ux + wy * uy + wz * uz
    fx, fy, fz = wx - s * ux, wy - s * uy, wz - s * uz
    npb = pull_back.shape[0]
    for j in range(npb + 2):  # in place, then nearer the body, last straight down
        vertical = j == npb + 1
        keep = 1.0 if j == 0 else pull_back[min(j, npb) - 1]
        c = 1.0 - keep
        tx, ty, tz = ox - fx * c * back, oy - fy * c * back, oz - fz * c * back
        px, py, pz, h = _along_down(tx, ty, tz, vertical, ux, uy, uz, H, R, size, data, grid, start, items)
        good = False
        if h:
            A1[0, 0], A1[0, 1], A1[0, 2] = rx, ry, rz
            B1[0, 0], B1[0, 1], B1[0, 2] = px + lift[0], py + lift[1], pz + lift[2]
            segments_range(0, 1, A1, B1, H, size, data, grid, start, items, TERRAIN_SEGMENT_TOL, m3)
            if m3[0] <= clear:
                ex, ey, ez = px - rx, py - ry, pz - rz
                if math.sqrt(ex * ex + ey * ey + ez * ez) <= reach:
                    good = not _no_room_one(px, py, pz, H, R, size, data, grid, start, items, floor, lift, room,
                                            P1, A1, B1, m3, out1, Y1, half1)
        if good if vertical else h:  # the straight-down try replaces only a failed one by a good one
            points[i, 0], points[i, 1], points[i, 2] = px, py, pz
        if good:
            return


@njit(cache=True, nogil=True)
def _pull_in_one(i, cx, cz, ox, oy, oz, ref, limit, keeps, points, H, R, size, data, grid, start,
                 items):  # pragma: no cover - compiled
    """``ledges._pull_in`` of row ``i``: the first of ``keeps`` within a step, in ``points[i]``; found one."""
    for j in range(keeps.shape[0]):
        keep = keeps[j]
        tx, tz = cx + (ox - cx) * keep, cz + (oz - cz) * keep
        y, h, _, _, _ = down_one(tx, oy, tz, H, R, size, data, grid, start, items)
        if h and abs(ref - y) <= limit:
            points[i, 0], points[i, 1], points[i, 2] = tx, y, tz
            return True
    return False


@njit(cache=True, nogil=True)
def _on_top_one(i, leg, o, pos, up, fwd, root_local, reach, max_step_height, default_height, stepping, step_from,
                handle, target_pos, H, R, size, data, grid, start, items, drop_slack, beside_top, pull_in,
                last_pull_in, origins, points, hit):  # pragma: no cover - compiled
    """``ledges.keep_targets_on_top`` of the walker row ``i`` (leg ``leg`` of body ``o``), in place."""
    ref = step_from[leg, 1] if stepping[leg] else handle[leg, 1]
    limit = max_step_height[leg] + drop_slack
    if not (hit[i] and ref - points[i, 1] > limit):
        return
    if ref > pos[o, 1] - beside_top * default_height[o]:  # ledges._off_the_top: a foot on a top beside the body
        y, h, _, _, _ = down_one(pos[o, 0], ref + limit, pos[o, 2], H, R, size, data, grid, start, items)
        body_ground = y if h else -np.inf
        if ref - body_ground > limit and abs(body_ground - points[i, 1]) <= limit:
            return
    cx, cz = pos[o, 0], pos[o, 2]
    ox, oy, oz = origins[i, 0], origins[i, 1], origins[i, 2]
    if _pull_in_one(i, cx, cz, ox, oy, oz, ref, limit, pull_in, points, H, R, size, data, grid, start, items):
        return
    a, b, c = root_local[leg, 0], root_local[leg, 1], root_local[leg, 2]  # frames.body_to_world
    lx = up[o, 1] * fwd[o, 2] - up[o, 2] * fwd[o, 1]
    ly = up[o, 2] * fwd[o, 0] - up[o, 0] * fwd[o, 2]
    lz = up[o, 0] * fwd[o, 1] - up[o, 1] * fwd[o, 0]
    ex = target_pos[leg, 0] - (pos[o, 0] + (lx * a + up[o, 0] * b + fwd[o, 0] * c))
    ey = target_pos[leg, 1] - (pos[o, 1] + (ly * a + up[o, 1] * b + fwd[o, 1] * c))
    ez = target_pos[leg, 2] - (pos[o, 2] + (lz * a + up[o, 2] * b + fwd[o, 2] * c))
    far = math.sqrt(ex * ex + ey * ey + ez * ez) > reach[leg]
    points[i, 0], points[i, 1], points[i, 2] = target_pos[leg, 0], target_pos[leg, 1], target_pos[leg, 2]
    hit[i] = True  # the last target (it was on the top) ...
    if far:  # ... unless the body has gone on out of its reach: then nearer the body still
        _pull_in_one(i, cx, cz, ox, oy, oz, ref, limit, last_pull_in, points, H, R, size, data, grid, start, items)


@njit(cache=True, nogil=True)
def _search_rows(lo, hi, rows, spider, pos, up, fwd, root_local, reach, climb, max_step_height, default_height,
                 stepping, step_from, handle, target_pos, H, size, data, grid, start, items, floor, lift, room,
                 wall_margin, pull_back, clear, drop_slack, beside_top, pull_in, last_pull_in, origins, roots, points,
                 hit, flags):  # pragma: no cover - compiled
    """Rows ``lo .. hi-1`` of :func:`search_walker_legs`: a cut-off foothold's search, then the drop's."""
    R = H.shape[0]
    P1, A1, B1 = np.empty((1, 3)), np.empty((1, 3)), np.empty((1, 3))
    m3, out1, Y1 = np.empty(1), np.empty(1, np.bool_), np.zeros(1)
    half1 = np.full((1, 3), PROBE_HALF)
    for i in range(lo, hi):
        leg = rows[i]
        o = spider[leg]
        if flags[i] & NEEDS_FIX:
            _fix_cut_one(i, leg, up[o, 0], up[o, 1], up[o, 2], reach[leg], roots, origins, points, H, R, size, data,
                         grid, start, items, floor, lift, room, wall_margin, pull_back, clear, P1, A1, B1, m3, out1,
                         Y1, half1)
        if not climb[o]:
            _on_top_one(i, leg, o, pos, up, fwd, root_local, reach, max_step_height, default_height, stepping,
                        step_from, handle, target_pos, H, R, size, data, grid, start, items, drop_slack, beside_top,
                        pull_in, last_pull_in, origins, points, hit)


@twin(cost=ROW)
def _search_finish(rows, every, spider, pos, up, fwd, root_local, reach, climb, max_step_height, default_height,
                   stepping, step_from, handle, target_pos, ground_normal, H, size, data, grid, start, items, floor,
                   lift, room, wall_margin, pull_back, clear, drop_slack, beside_top, pull_in, last_pull_in,
                   on_surface, recast, origins, roots, points, hit, flags):  # pragma: no cover - compiled
    """:func:`search_walker_legs` on the Crowd's own arrays: the searches, the feet's re-cast, the targets."""
    n = rows.shape[0]
    searched = False
    for i in range(n):
        if flags[i] & (NEEDS_FIX | PAST_DROP):
            searched = True
            break
    if searched:  # (a drop is an edge: then every walker row is looked at)
        for k in prange((n + CHUNK - 1) // CHUNK):
            _search_rows(k * CHUNK, min(n, (k + 1) * CHUNK), rows, spider, pos, up, fwd, root_local, reach, climb,
                         max_step_height, default_height, stepping, step_from, handle, target_pos, H, size, data,
                         grid, start, items, floor, lift, room, wall_margin, pull_back, clear, drop_slack,
                         beside_top, pull_in, last_pull_in, origins, roots, points, hit, flags)
    skip = _skip(every, spider, climb, stepping)
    n_legs = spider.shape[0]
    for k in prange((n_legs + CHUNK - 1) // CHUNK):
        feet_rows(k * CHUNK, min(n_legs, (k + 1) * CHUNK), spider, skip, handle, ground_normal, max_step_height,
                   pos, H, size, data, grid, start, items, on_surface, recast)
    for k in prange((n + CHUNK - 1) // CHUNK):
        _finish_rows(k * CHUNK, min(n, (k + 1) * CHUNK), rows, hit, points, target_pos)


@njit(cache=True, nogil=True)
def _moves(dt, pos, last_pos, yaw, last_yaw, rhythm, climb, leg_count, speed, step_gap, leg_start, stride_speed,
           max_stride, aim, facing, with_facing, vel, turn_rate, lead_time, turn_lo, turn_hi):  # pragma: no cover
    """Each body's move (y = 0) and turn rate over ``dt``, and the rhythm's lead times (``rhythm.lead_times``)."""
    s = pos.shape[0]
    on = np.empty(s, np.bool_)
    for o in range(s):
        vel[o, 0] = (pos[o, 0] - last_pos[o, 0]) / dt
        vel[o, 1] = 0.0
        vel[o, 2] = (pos[o, 2] - last_pos[o, 2]) / dt
        turn_rate[o] = (((yaw[o] - last_yaw[o]) + _PI) % _TWO_PI - _PI) / dt
        on[o] = rhythm[o] and not climb[o] and leg_count[o] > 0
    lead_times_into(on, speed, step_gap, leg_start, stride_speed, max_stride, aim, pos, yaw, facing, with_facing,
                lead_time, turn_lo, turn_hi)


@njit(cache=True, nogil=True)
def _finish_rows(lo, hi, rows, hit, points, target_pos):  # pragma: no cover - compiled
    for i in range(lo, hi):
        if hit[i]:
            leg = rows[i]
            target_pos[leg, 0], target_pos[leg, 1], target_pos[leg, 2] = points[i, 0], points[i, 1], points[i, 2]


@njit(cache=True, nogil=True)
def _skip(every, spider, climb, stepping):  # pragma: no cover - compiled
    """The legs the feet's re-cast passes over: the stepping ones, and a climber's (``grounding``'s rows)."""
    if every:
        return stepping
    skip = np.empty(spider.shape[0], np.bool_)
    for leg in range(spider.shape[0]):
        skip[leg] = stepping[leg] or climb[spider[leg]]
    return skip


@twin(cost=ROW)
def _finish(rows, every, spider, climb, stepping, handle, ground_normal, max_step_height, pos, H, size, data, grid,
            start, items, on_surface, recast, hit, points, target_pos):  # pragma: no cover - compiled
    """The planted feet's re-cast (a climber's legs skipped), then the targets that hit (:func:`finish_walker_legs`)."""
    skip = _skip(every, spider, climb, stepping)
    n_legs = spider.shape[0]
    for k in prange((n_legs + CHUNK - 1) // CHUNK):
        feet_rows(k * CHUNK, min(n_legs, (k + 1) * CHUNK), spider, skip, handle, ground_normal, max_step_height,
                   pos, H, size, data, grid, start, items, on_surface, recast)
    n = rows.shape[0]
    for k in prange((n + CHUNK - 1) // CHUNK):
        _finish_rows(k * CHUNK, min(n, (k + 1) * CHUNK), rows, hit, points, target_pos)


@twin(cost=ROW)
def _ground(rows, every, dt, lead_on, spider, pos, last_pos, yaw, last_yaw, up, fwd, rhythm, climb, leg_count,
            leg_start, speed, stride_speed, max_stride, aim, facing, with_facing, rest_local, root_local, step_gap,
            leg_speed, reach, max_step_height, default_height, stepping, handle, step_from, target_pos,
            ground_normal, H, size, data, grid, start, items, floor, lead_steps, max_turn, clear, drop_slack,
            on_surface, recast, lift, room, origins, roots, points, hit, flags):  # pragma: no cover - compiled
    """:func:`ground_walker_legs` on the Crowd's own arrays; returns 0 (done) or :data:`NEEDS_SEARCH`."""
    s = pos.shape[0]
    vel, turn_rate = np.zeros((s, 3)), np.zeros(s)
    lead_time, turn_lo, turn_hi = np.zeros(s), np.full(s, -np.inf), np.full(s, np.inf)
    if lead_on:
        _moves(dt, pos, last_pos, yaw, last_yaw, rhythm, climb, leg_count, speed, step_gap, leg_start, stride_speed,
               max_stride, aim, facing, with_facing, vel, turn_rate, lead_time, turn_lo, turn_hi)
    n = rows.shape[0]
    for k in prange((n + CHUNK - 1) // CHUNK):
        lo, hi = k * CHUNK, min(n, (k + 1) * CHUNK)
        ride_rows(lo, hi, rows, spider, pos, up, fwd, vel, turn_rate, lead_on, lead_steps, max_turn, lead_time,
                   turn_lo, turn_hi, rest_local, root_local, step_gap, leg_speed, reach, max_step_height,
                   default_height, climb, stepping, handle, step_from, H, size, data, grid, start, items, lift,
                   room, clear, drop_slack, origins, roots, points, hit, flags)
        _room_rows(lo, hi, points, flags, H, size, data, grid, start, items, floor, lift, room)
    for i in range(n):
        if flags[i] & (NEEDS_FIX | PAST_DROP):
            return NEEDS_SEARCH
    skip = _skip(every, spider, climb, stepping)  # as _finish (a parallel loop cannot be called from here)
    n_legs = spider.shape[0]
    for k in prange((n_legs + CHUNK - 1) // CHUNK):
        feet_rows(k * CHUNK, min(n_legs, (k + 1) * CHUNK), spider, skip, handle, ground_normal, max_step_height,
                   pos, H, size, data, grid, start, items, on_surface, recast)
    for k in prange((n + CHUNK - 1) // CHUNK):
        _finish_rows(k * CHUNK, min(n, (k + 1) * CHUNK), rows, hit, points, target_pos)
    return 0


_work: dict = {}
"""Rows -> the per-row arrays of the last call with that many rows (used and read within one stage call)."""


def _arrays(n: int):
    got = _work.get(n)
    if got is None:
        if len(_work) >= 8:
            _work.clear()
        got = _work[n] = (np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3)), np.empty(n, np.bool_),
                          np.empty(n, np.int8))
    return got


def ground_walker_legs(crowd, rows, every, ground, dt, lead_steps, max_turn, clear, drop_slack, on_surface, recast,
                       lift, room):
    """Ground the walker legs ``rows`` of ``crowd``: their targets and planted feet, in one call.

    Parameters
    ----------
    crowd : components.Crowd
        Read: the body poses (``pos``, ``last_pos``, ``yaw``, ``last_yaw``,
        ``up``, ``forward``), the rhythm's keys (:func:`systems.rhythm.lead_times`)
        and the legs' (``rest_local``, ``root_local``, ``step_gap``, ...).
        Written (status 0 only): ``handle`` y and ``ground_normal`` of the
        planted feet (:func:`systems.footing.recast_feet`, climbers' legs
        left alone) and ``target_pos`` of ``rows`` where the ray hit.
    rows : (r,) int64
        The walkers' legs (``systems.modes.Modes.walker_legs``), ascending.
    every : bool
        Every spider walks (``rows`` is every leg).
    ground : systems.ground_service.Ground
    dt : float or None
        The frame's step; None (or <= 0): no lead.
    lead_steps, max_turn, clear, drop_slack : float
        As :func:`systems.footing.ride_and_cast`.
    on_surface, recast : float
        As :func:`systems.footing.recast_feet`.
    lift, room : (3,) float64
        ``ik.LIFT`` and ``foot_targets.foot_room()``.

    Returns
    -------
    status : int
        0: done.  :data:`NEEDS_SEARCH`: the legs ``flags`` marks
        :data:`systems.footing.NEEDS_FIX` (cut off, out of reach, no room) or
        :data:`systems.footing.PAST_DROP` need the searches of
        ``foot_targets``; nothing is written yet: search ``points`` (in
        place), then :func:`finish_walker_legs`.
    points : (r, 3) float64, the footholds
    hit : (r,) bool
    origins, roots : (r, 3) float64, the rays' origins and the legs' roots
    flags : (r,) int8
        These arrays are reused by the next call with as many rows.
    """
    n = rows.shape[0]
    origins, roots, points, hit, flags = _arrays(n)
    lead_on = dt is not None and dt > 0.0
    c, p = crowd, ground.packed
    s = c.pos.shape[0]
    aim = c.corner if c.corner.shape[0] == s else c.target
    status = _ground(n, rows, bool(every), float(dt) if lead_on else 0.0, lead_on, c.spider, c.pos, c.last_pos,
                     c.yaw, c.last_yaw, c.up, c.forward, c.rhythm, c.climb, c.leg_count, c.leg_start, c.speed,
                     c.stride_speed, c.max_stride, np.ascontiguousarray(aim, np.float64), c.facing,
                     c.facing.shape[0] == s, c.rest_local, c.root_local, c.step_gap, c.leg_speed, c.reach,
                     c.max_step_height, c.default_height, c.stepping, c.handle, c.step_from, c.target_pos,
                     c.ground_normal, ground.heights, ground.size, p.data, p.grid, p.start, p.items, FLOOR,
                     float(lead_steps), float(max_turn), float(clear), float(drop_slack), float(on_surface),
                     float(recast), lift, room, origins, roots, points, hit, flags)
    return status, points, hit, origins, roots, flags


def finish_walker_legs(crowd, rows, every, ground, hit, points, on_surface, recast) -> None:
    """The end of :func:`ground_walker_legs` after the searches: the planted feet's re-cast, then ``target_pos``."""
    c, p = crowd, ground.packed
    _finish(len(c.spider), rows, bool(every), c.spider, c.climb, c.stepping, c.handle, c.ground_normal,
            c.max_step_height, c.pos, ground.heights, ground.size, p.data, p.grid, p.start, p.items,
            float(on_surface), float(recast), hit, points, c.target_pos)


_tuples: dict = {}
"""A parameter tuple -> its float64 array (the fractions of the searches)."""


def _fractions(values) -> np.ndarray:
    got = _tuples.get(values)
    if got is None:
        if len(_tuples) >= 16:
            _tuples.clear()
        got = _tuples[values] = np.ascontiguousarray(values, np.float64).reshape(-1)
    return got


def search_walker_legs(crowd, rows, every, ground, found, grounding, ledges, lift, room) -> None:
    """The rest of :func:`ground_walker_legs` after :data:`NEEDS_SEARCH`, in one call: the searches, then the feet.

    Does what :func:`systems.foot_targets.search_targets` and then
    :func:`finish_walker_legs` do, bit for bit: each foothold flagged
    :data:`systems.footing.NEEDS_FIX` is moved in front of what cuts it off,
    or nearer the body (``foot_targets._fix_cut_targets``: the ray from the
    root, the tries at ``grounding.pull_back``, the last one straight down);
    then, since some foothold was flagged, every walker's target past a drop
    is pulled back onto the top (``ledges.keep_targets_on_top``); then the
    planted feet's re-cast and the targets that hit.  Each row's searches
    read its own row only, so rows run in any order (serial or parallel).

    Parameters
    ----------
    crowd : components.Crowd
        Read: the body frames, ``root_local``, ``reach``, ``climb``,
        ``max_step_height``, ``default_height``, ``stepping``, ``step_from``,
        ``target_pos`` (the last targets).  Written: as :func:`finish_walker_legs`.
    rows : (r,) int64
        The walkers' legs, as given to :func:`ground_walker_legs`.
    every : bool
        Every spider walks.
    ground : systems.ground_service.Ground
    found : tuple
        :func:`ground_walker_legs`' ``(points, hit, origins, roots, flags)``:
        ``points`` (r, 3) float64 and ``hit`` (r,) bool are searched in
        place; ``origins``, ``roots`` (r, 3) float64 and ``flags`` (r,) int8 are read.
    grounding, ledges : systems.params.GroundingParams, systems.params.LedgeParams
        ``wall_margin``, ``pull_back``, ``target_clear``, ``on_surface``,
        ``foot_recast``; ``drop_slack``, ``beside_top``, ``pull_in``, ``last_pull_in``.
    lift, room : (3,) float64
        ``ik.LIFT`` and ``foot_targets.foot_room()``.
    """
    points, hit, origins, roots, flags = found
    c, p = crowd, ground.packed
    _search_finish(len(c.spider), rows, bool(every), c.spider, c.pos, c.up, c.forward, c.root_local, c.reach,
                   c.climb, c.max_step_height, c.default_height, c.stepping, c.step_from, c.handle, c.target_pos,
                   c.ground_normal, ground.heights, ground.size, p.data, p.grid, p.start, p.items, FLOOR, lift,
                   room, float(grounding.wall_margin), _fractions(grounding.pull_back),
                   float(grounding.target_clear), float(ledges.drop_slack), float(ledges.beside_top),
                   _fractions(ledges.pull_in), _fractions(ledges.last_pull_in), float(grounding.on_surface),
                   float(grounding.foot_recast), origins, roots, points, hit, flags)


def warmup() -> None:
    """Load (or compile) the kernels, serial and parallel, on tiny stand-in crowds (with and without climbers)."""
    from arakne.systems import footing
    from arakne.systems.ground_data import sample_obstacles
    from arakne.systems.ground_service import Ground
    from arakne.systems.params import GROUNDING, LEDGES

    for n in (1, _ground.min_items):
        c = footing._sample_crowd(n)
        s = n
        c.last_pos, c.yaw, c.last_yaw = c.pos.copy(), np.zeros(s), np.zeros(s)
        c.rhythm, c.leg_count, c.leg_start = np.ones(s, bool), np.ones(s, np.int64), np.arange(s, dtype=np.int64)
        c.speed, c.stride_speed, c.max_stride = np.ones(s), np.ones(s), np.ones(s)
        c.target, c.corner, c.facing = np.zeros((s, 2)), np.zeros((0, 2)), np.zeros(s)
        rows = np.arange(n, dtype=np.int64)
        lift, room = np.zeros(3), np.array([0.0, 0.2, 0.0])
        for obstacles in (None, sample_obstacles()):
            g = Ground.of(np.zeros((3, 3)), 4.0, obstacles)
            _, points, hit, origins, roots, flags = ground_walker_legs(c, rows, False, g, 0.01, 1.0, 0.6, 0.05, 1e-3,
                                                                       0.01, 0.05, lift, room)
            finish_walker_legs(c, rows, False, g, hit, points, 0.01, 0.05)
            flags[:] = NEEDS_FIX | PAST_DROP  # every search, on every row
            search_walker_legs(c, rows, False, g, (points, hit, origins, roots, flags), GROUNDING, LEDGES, lift,
                               room)
