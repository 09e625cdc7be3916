"""Fused per-leg kernels of the ``grounding`` and ``gait`` stages.

Each kernel does in one pass over the legs what those stages did as chains
of numpy calls on (L, 3) temporaries: the led rest target riding with the
body frame, its ray along the body's down (with the refinement and the
edge-of-the-square rule of ``grounding.cast_along_down``), the root-to-foot
clearance; the planted feet's re-cast; the swinging feet's ground check.
Every step is the same float operation, in the same order, as the numpy code
it replaces (``np.maximum``/``np.minimum`` included, see ``stepping.npmax``), so
the results are bit-identical to it.  Work that needs an obstacle close by
(the room over a foothold, a swinging foot by an obstacle) is only flagged
here and done by the callers on those few legs.

Note: the kernels inline helpers from other modules; their cache folder is
named by a digest of every kernel source (``systems.jit``), so an edit of any
helper recompiles the kernels that use it.
"""

from __future__ import annotations

import math

import numpy as np
from arakne.systems.jit import njit, prange

from arakne.systems.ground_data import (
    MAXX, MAXY, MAXZ, MINX, MINY, MINZ, near_bounds, tri_height,
)
from arakne.systems.ground_service import ground
from arakne.systems.parallel import ROW, twin
from arakne.systems.raycast import down_one
from arakne.systems.solids import overlaps_box, sd_union, segment_depth
from arakne.systems.stepping import npmax, npmin
from arakne.systems.terrain_gen import height_at_clamped
from arakne.systems.tolerances import OVER_TERRAIN_EPS, TERRAIN_SEGMENT_TOL

__all__ = ["ride_and_cast", "recast_feet", "swing_clear", "NEEDS_FIX", "NEAR_SOLID", "PAST_DROP", "warmup"]

NEEDS_FIX = 1
"""Flag of :func:`ride_and_cast`: a foothold reached only through a solid (deep, or out of reach and touching)."""
NEAR_SOLID = 2
"""Flag of :func:`ride_and_cast`: a foothold near an obstacle's bounds (its room over it is to be tested)."""
PAST_DROP = 4
"""Flag of :func:`ride_and_cast`: a walker's foothold more than a step below where its foot stands."""

CLEAR_MARGIN = 0.02
"""A point this far (m) outside every obstacle's xz bounds is clear of them (the shortcuts of the kernels)."""
FAST_MAX_OBSTACLES = 32
"""With more obstacles than this the clear test looks them up in the grid (:func:`_clear_xz_grid`)."""
CLEAR_MAX_CELLS = 16
""":func:`_clear_xz_grid` looks up at most this many grid cells (more: False, the full path)."""
OVER_TERRAIN_VERTICES = 36
"""The over-the-terrain shortcut of the root-to-foot test looks at most at this many heightfield vertices."""
PROBE_MARGIN = 1e-3
"""A swinging foot farther than this (m, per axis) from every obstacle's bounds is in none of them."""
FLOOR_BELOW = -1e5
"""A swinging foot under this height could touch ``gait.FLOOR``: its box test is left to the caller."""


@njit(cache=True, nogil=True)
def _cast_edge(ox, oy, oz, H, R, size, data, grid, start, items):
    """A down ray, re-cast from the nearest edge point past the square (``grounding._beyond_edge``).

    Returns ``(y, hit, nx, ny, nz)``; on a re-cast the normal stays the miss's +y.
    """
    y, h, nx, ny, nz = down_one(ox, oy, oz, H, R, size, data, grid, start, items)
    if not h:
        half = size / 2.0
        ex = npmin(npmax(ox, -half), half)
        ez = npmin(npmax(oz, -half), half)
        y2, h2, _, _, _ = down_one(ex, oy, ez, H, R, size, data, grid, start, items)
        if h2:
            y = y2
        h = h2
    return y, h, nx, ny, nz


cast_edge = _cast_edge
"""``cast_edge(ox, oy, oz, H, R, size, data, grid, start, items)``: one ray of ``foot_targets._cast_vertical``."""


@njit(cache=True, nogil=True, inline="always")
def _near_xz(data, k, x, z, margin):
    """Whether (x, z) lies within ``margin`` of obstacle k's xz bounds (the test of the two clear kernels)."""
    return (x >= data[k, MINX] - margin and x <= data[k, MAXX] + margin
            and z >= data[k, MINZ] - margin and z <= data[k, MAXZ] + margin)


@njit(cache=True, nogil=True)
def _clear_xz(data, x, z, margin):
    """Whether (x, z) lies more than ``margin`` outside every obstacle's xz bounds.

    Then no down ray there meets an obstacle, and no obstacle is within
    ``margin`` of a point over it.  False for more than ``FAST_MAX_OBSTACLES``
    obstacles: the kernels then ask :func:`_clear_xz_grid` (the test stays
    this small, with one array, so that it costs nothing in the per-leg loops).
    """
    if data.shape[0] > FAST_MAX_OBSTACLES:
        return False
    for k in range(data.shape[0]):
        if _near_xz(data, k, x, z, margin):
            return False
    return True


@njit(cache=True, nogil=True)
def _clear_xz_grid(data, grid, start, items, x, z, margin):
    """:func:`_clear_xz` over the obstacles the grid lists round (x, z) (any obstacle that near is listed).

    False where the lookup does not apply (a point off the grid's numbers,
    too wide a margin): the callers then take the full path.
    """
    if not (math.isfinite(x) and math.isfinite(z) and margin >= 0.0):
        return False
    gnx = int(grid[4])
    gnz = int(grid[5])
    pad = 1e-9 * (1.0 + abs(x) + abs(z) + margin)
    j0 = max(int(math.floor((x - margin - pad - grid[0]) / grid[2])), 0)
    j1 = min(int(math.floor((x + margin + pad - grid[0]) / grid[2])), gnx - 1)
    i0 = max(int(math.floor((z - margin - pad - grid[1]) / grid[3])), 0)
    i1 = min(int(math.floor((z + margin + pad - grid[1]) / grid[3])), gnz - 1)
    if (j1 - j0 + 1) * (i1 - i0 + 1) > CLEAR_MAX_CELLS:
        return False
    for i in range(i0, i1 + 1):
        for j in range(j0, j1 + 1):
            c = i * gnx + j
            for q in range(start[c], start[c + 1]):
                if _near_xz(data, items[q], x, z, margin):
                    return False
    return True


@njit(cache=True, nogil=True)
def _gap_bound(H, R, size, ax, ay, az, bx, by, bz):
    """An upper bound of how far segment ab goes under the terrain's surface (vertically), or inf.

    The highest heightfield vertex under the segment's xz bounds less its
    lowest end, plus a margin for rounding (a surface point is a blend of its
    triangle's vertices): < 0 means the segment is over the surface, and its
    depth in the terrain (``solids.segment_depth``, never above the vertical
    gap) is at most the bound.  inf when that cannot be told cheaply (near
    the square's border, a long segment).
    """
    half = 0.5 * size
    cell = size / (R - 1)
    x0, x1 = min(ax, bx) - 1e-6, max(ax, bx) + 1e-6
    z0, z1 = min(az, bz) - 1e-6, max(az, bz) + 1e-6
    if not (x0 >= -half and x1 <= half and z0 >= -half and z1 <= half):
        return np.inf
    j0 = min(max(int(math.floor((x0 + half) / cell)), 0), R - 2)
    j1 = min(max(int(math.floor((x1 + half) / cell)), 0), R - 2)
    i0 = min(max(int(math.floor((z0 + half) / cell)), 0), R - 2)
    i1 = min(max(int(math.floor((z1 + half) / cell)), 0), R - 2)
    if (j1 - j0 + 2) * (i1 - i0 + 2) > OVER_TERRAIN_VERTICES:
        return np.inf
    top = -np.inf
    for i in range(i0, i1 + 2):
        for j in range(j0, j1 + 2):
            top = max(top, H[i, j])
    bound = top - min(ay, by) + OVER_TERRAIN_EPS * (1.0 + abs(top))
    return bound if bound == bound else np.inf


@njit(cache=True, nogil=True)
def _touches_obstacle(data, ax, ay, az, bx, by, bz):
    """Whether segment ab's bounds overlap some obstacle's (the bounds test of ``solids.segment_depth``)."""
    lox, hix = min(ax, bx), max(ax, bx)
    loy, hiy = min(ay, by), max(ay, by)
    loz, hiz = min(az, bz), max(az, bz)
    for k in range(data.shape[0]):
        if overlaps_box(data, k, lox, hix, loy, hiy, loz, hiz):
            return True
    return False


# --------------------------------------------------------------------------
# leg targets
#
# Each kernel is a loop over a range of rows (``_*_rows``) run whole (serial) or in chunks of
# ``CHUNK`` rows over the threads (parallel): a call per row would pay numba's reference counting
# of every array argument (~20 ns each) per row.

CHUNK = 256
"""Rows per task of the parallel kernels."""


@njit(cache=True, nogil=True)
def _ride_rows(lo, hi, rows, spider, pos, up, fwd, vel, turn_rate, lead_on, lead_steps, max_turn, lead_time,
               turn_lo, turn_hi, rest_local, root_local, step_gap, leg_speed, reach, max_step_height,
               default_height, climb, stepping, handle, step_from, H, size, data, grid, start, items, lift,
               room, clear, drop_slack, origins, roots, points, hit, flags):
    R = H.shape[0]
    for i in range(lo, hi):
        leg = rows[i]
        o = spider[leg]
        ux, uy, uz = up[o, 0], up[o, 1], up[o, 2]
        fx, fy, fz = fwd[o, 0], fwd[o, 1], fwd[o, 2]
        lx, ly, lz = uy * fz - uz * fy, uz * fx - ux * fz, ux * fy - uy * fx  # left = up x forward
        a, b, c = rest_local[leg, 0], rest_local[leg, 1], rest_local[leg, 2]
        dx = dy = dz = 0.0
        if lead_on:  # the lead of the move and of the turn (tests/test_footing_reference.py: led_rest)
            lead_t = lead_steps * (2.0 * step_gap[leg] / npmax(leg_speed[leg], 1e-6))
            if lead_time[o] > 0.0:  # the rhythm's: half a stance (systems.rhythm.lead_times)
                lead_t = npmin(lead_t, lead_time[o])
            dx, dy, dz = vel[o, 0] * lead_t, vel[o, 1] * lead_t, vel[o, 2] * lead_t
            ln = math.sqrt(dx * dx + dy * dy + dz * dz)
            f = npmin(ln, 0.25 * reach[leg]) / npmax(ln, 1e-12)
            dx, dy, dz = dx * f, dy * f, dz * f
            turn = npmin(npmax(turn_rate[o] * lead_t, npmax(-max_turn, turn_lo[o])), npmin(max_turn, turn_hi[o]))
            if turn == 0.0:  # exactly cos and sin of +-0
                co, si = 1.0, turn
            else:
                co, si = math.cos(turn), math.sin(turn)
            a, c = a * co + c * si, -a * si + c * co
        # ride (frames.body_to_world, plus the lead) and the ray origin over it
        rise = npmin(max_step_height[leg], default_height[o])
        ox = (pos[o, 0] + (lx * a + ux * b + fx * c)) + dx
        oy = (pos[o, 1] + (ly * a + uy * b + fy * c)) + dy
        oz = (pos[o, 2] + (lz * a + uz * b + fz * c)) + dz
        ox, oy, oz = ox + ux * rise, oy + uy * rise, oz + uz * rise
        origins[i, 0], origins[i, 1], origins[i, 2] = ox, oy, oz
        a, b, c = root_local[leg, 0], root_local[leg, 1], root_local[leg, 2]
        rx = pos[o, 0] + (lx * a + ux * b + fx * c)
        ry = pos[o, 1] + (ly * a + uy * b + fy * c)
        rz = pos[o, 2] + (lz * a + uz * b + fz * c)
        roots[i, 0], roots[i, 1], roots[i, 2] = rx, ry, rz
        # grounding.cast_along_down: down ray, edge rule, one refinement along the body's down
        half = 0.5 * size
        if (ox >= -half and ox <= half and oz >= -half and oz <= half
                and (_clear_xz(data, ox, oz, CLEAR_MARGIN) if data.shape[0] <= FAST_MAX_OBSTACLES
                     else _clear_xz_grid(data, grid, start, items, ox, oz, CLEAR_MARGIN))):
            py, _, _ = tri_height(H, R, size, ox, oz)  # only the terrain is under it (as down_one)
            h = True
        else:
            py, h, _, _, _ = _cast_edge(ox, oy, oz, H, R, size, data, grid, start, items)
        px, pz = ox, oz
        if h and (-ux != 0.0 or -uz != 0.0):
            t = (oy - py) / npmax(uy, 0.2)
            sx, sz = ox + -ux * t, oz + -uz * t
            if (sx >= -half and sx <= half and sz >= -half and sz <= half
                    and (_clear_xz(data, sx, sz, CLEAR_MARGIN) if data.shape[0] <= FAST_MAX_OBSTACLES
                     else _clear_xz_grid(data, grid, start, items, sx, sz, CLEAR_MARGIN))):
                y2, _, _ = tri_height(H, R, size, sx, sz)
                h2 = True
            else:  # (no edge rule here)
                y2, h2, _, _, _ = down_one(sx, oy, sz, H, R, size, data, grid, start, items)
            if h2:
                px, py, pz = sx, y2, sz
        points[i, 0], points[i, 1], points[i, 2] = px, py, pz
        hit[i] = h
        flag = 0
        if h:
            ex, ey, ez = px - rx, py - ry, pz - rz
            far = math.sqrt(ex * ex + ey * ey + ez * ez) > reach[leg]
            bx, by, bz = px + lift[0], py + lift[1], pz + lift[2]
            # the root-to-foot test; its depth is at most the vertical gap under the surface, so a
            # leg whose gap is under ``clear`` and that passes no obstacle is clear at once
            if far:  # a foothold out of reach is moved nearer (grounding._fix_cut_targets)
                flag |= NEEDS_FIX
            elif (_gap_bound(H, R, size, rx, ry, rz, bx, by, bz) > clear
                  or _touches_obstacle(data, rx, ry, rz, bx, by, bz)):
                if segment_depth(H, R, size, data, rx, ry, rz, bx, by, bz, TERRAIN_SEGMENT_TOL) > clear:
                    flag |= NEEDS_FIX
            for k in range(data.shape[0]):  # ground_data.points_near_obstacles
                if near_bounds(data, k, px, py, pz, room[0], room[1], room[2]):
                    flag |= NEAR_SOLID
                    break
            if not climb[o]:  # ledges.keep_targets_on_top's test
                ref = step_from[leg, 1] if stepping[leg] else handle[leg, 1]
                if ref - py > max_step_height[leg] + drop_slack:
                    flag |= PAST_DROP
        flags[i] = flag


ride_rows = _ride_rows
"""``ride_rows(lo, hi, ...)``: rows ``lo .. hi-1`` of :func:`ride_and_cast`'s pass (for other modules' kernels)."""


@twin(cost=ROW)
def _ride(rows, spider, pos, up, fwd, vel, turn_rate, lead_on, lead_steps, max_turn, lead_time, turn_lo, turn_hi,
          rest_local, root_local, step_gap, leg_speed, reach, max_step_height, default_height, climb, stepping,
          handle, step_from, H, size, data, grid, start, items, lift, room, clear, drop_slack,
          origins, roots, points, hit, flags):
    n = rows.shape[0]
    for k in prange((n + CHUNK - 1) // CHUNK):
        _ride_rows(k * CHUNK, min(n, (k + 1) * CHUNK), rows, spider, pos, up, fwd, vel, turn_rate, lead_on,
                   lead_steps, max_turn, lead_time, turn_lo, turn_hi, rest_local, root_local, step_gap, leg_speed,
                   reach, max_step_height, default_height, climb, stepping, handle, step_from, H, size, data, grid,
                   start, items, lift, room, clear, drop_slack, origins, roots, points, hit, flags)


def ride_and_cast(crowd, rows, terrain, obstacles, vel, turn_rate, lead_steps, max_turn, lift, room, clear,
                  drop_slack, lead_time=None, turn_bounds=None):
    """Ride the rest targets of legs ``rows`` with their bodies and cast them down, in one pass.

    Parameters
    ----------
    crowd : components.Crowd
    rows : (r,) int
    terrain, obstacles : the ground
    vel : (S, 3) float64 or None
        Each body's velocity in xz (y = 0) for the lead; None: no lead (and no turn).
    turn_rate : (S,) float64 or None
        Each body's turn rate (rad/s).
    lead_steps, max_turn : float
        ``grounding.LEAD_STEPS`` and ``grounding.MAX_LEAD_TURN``: a leg's lead lasts
        ``lead_steps * 2 * step_gap / leg_speed`` (s), its turn at most ``max_turn``.
    lift : (3,) float64
        The root-to-foot segment ends this much over the foothold (``ik.LIFT``).
    room : (3,) float64
        Margin of the near-an-obstacle flag (``grounding.FOOT_ROOM``).
    clear : float
        A segment deeper than this into a solid is flagged (``grounding.TARGET_CLEAR``).
    drop_slack : float
        ``ledges.DROP_SLACK``.
    lead_time : (S,) float64, optional
        Where > 0, each body's lead lasts at most this long (s; the rhythm's half
        stance, :func:`systems.rhythm.lead_times`).  Default: the legs' own.
    turn_bounds : (S, 2) float64, optional
        Each body's lead of the turn is kept within [lo, hi] (rad) besides
        ``max_turn`` (the turn still to go, :func:`systems.rhythm.lead_times`).

    Returns
    -------
    points : (r, 3) float64
        The footholds (the origin where a ray missed).
    hit : (r,) bool
    origins, roots : (r, 3) float64
        Where each ray started; each leg's root.
    flags : (r,) int8
        :data:`NEEDS_FIX`, :data:`NEAR_SOLID`, :data:`PAST_DROP` (hit legs only).
    """
    rows = np.ascontiguousarray(rows, dtype=np.int64).reshape(-1)
    n = rows.shape[0]
    lead_on = vel is not None
    if not lead_on:
        vel = np.zeros((1, 3))
        turn_rate = np.zeros(1)
    f8 = np.float64
    s_count = crowd.pos.shape[0]
    lead_time = (np.zeros(s_count) if lead_time is None or not lead_on
                 else np.ascontiguousarray(lead_time, f8).reshape(s_count))
    if turn_bounds is None or not lead_on:
        turn_lo, turn_hi = np.full(s_count, -np.inf), np.full(s_count, np.inf)
    else:
        tb = np.asarray(turn_bounds, f8).reshape(s_count, 2)
        turn_lo, turn_hi = np.ascontiguousarray(tb[:, 0]), np.ascontiguousarray(tb[:, 1])
    g = ground(terrain, obstacles)
    po = g.packed
    points = np.empty((n, 3))
    origins = np.empty((n, 3))
    roots = np.empty((n, 3))
    hit = np.empty(n, dtype=np.bool_)
    flags = np.empty(n, dtype=np.int8)
    _ride(n, rows, crowd.spider, crowd.pos, crowd.up, crowd.forward, np.ascontiguousarray(vel, f8),
       np.ascontiguousarray(turn_rate, f8), lead_on, float(lead_steps), float(max_turn), lead_time, turn_lo,
       turn_hi, crowd.rest_local,
       crowd.root_local, crowd.step_gap, crowd.leg_speed, crowd.reach, crowd.max_step_height, crowd.default_height,
       crowd.climb, crowd.stepping, crowd.handle, crowd.step_from, g.heights, g.size,
       po.data, po.grid, po.start, po.items, np.asarray(lift, f8), np.asarray(room, f8), float(clear),
       float(drop_slack), origins, roots, points, hit, flags)
    return points, hit, origins, roots, flags


# --------------------------------------------------------------------------
# planted feet


@njit(cache=True, nogil=True)
def _feet_rows(lo, hi, spider, stepping, handle, normal, max_step_height, pos, H, size, data, grid, start, items,
               on_surface, recast):
    R = H.shape[0]
    for leg in range(lo, hi):
        if stepping[leg]:
            continue
        fx, fy, fz = handle[leg, 0], handle[leg, 1], handle[leg, 2]
        half = 0.5 * size
        if (fx >= -half and fx <= half and fz >= -half and fz <= half
                and (_clear_xz(data, fx, fz, CLEAR_MARGIN) if data.shape[0] <= FAST_MAX_OBSTACLES
                     else _clear_xz_grid(data, grid, start, items, fx, fz, CLEAR_MARGIN))):
            # only the terrain is near: a foot within on_surface over or under its surface point is
            # that near the solid (solid_shapes.sd_terrain starts from that point), and the ray hits there
            th, gx, gz = tri_height(H, R, size, fx, fz)
            on = abs(fy - th) <= on_surface and on_surface < CLEAR_MARGIN
            if not on:
                d, _, _, _ = sd_union(H, R, size, data, fx, fy, fz)
                on = abs(d) <= on_surface
            inv = 1.0 / math.sqrt(gx * gx + 1.0 + gz * gz)
            y, h, nx, ny, nz = th, True, -gx * inv, inv, -gz * inv
        else:
            d, _, _, _ = sd_union(H, R, size, data, fx, fy, fz)
            on = abs(d) <= on_surface
            if on:
                oy = fy + recast
            else:
                oy = npmax(npmin(fy + max_step_height[leg], pos[spider[leg], 1]), fy + recast)
            y, h, nx, ny, nz = _cast_edge(fx, oy, fz, H, R, size, data, grid, start, items)
        if h and (not on or abs(y - fy) <= recast):
            handle[leg, 1] = y
            normal[leg, 0], normal[leg, 1], normal[leg, 2] = nx, ny, nz


feet_rows = _feet_rows
"""``feet_rows(lo, hi, ...)``: legs ``lo .. hi-1`` of :func:`recast_feet`'s pass (for other modules' kernels)."""


@twin(cost=ROW)
def _feet(spider, stepping, handle, normal, max_step_height, pos, H, size, data, grid, start, items,
          on_surface, recast):
    n = spider.shape[0]
    for k in prange((n + CHUNK - 1) // CHUNK):
        _feet_rows(k * CHUNK, min(n, (k + 1) * CHUNK), spider, stepping, handle, normal, max_step_height, pos, H,
                   size, data, grid, start, items, on_surface, recast)


def recast_feet(crowd, terrain, obstacles, on_surface, recast) -> None:
    """Re-cast every planted foot vertically in place (``crowd.handle`` y and ``ground_normal``, in place).

    A foot within ``on_surface`` (m) of a solid's surface is cast from
    ``recast`` over itself and moves at most ``recast``; any other from up to
    a step over itself (never over the hip), at least ``recast``.  Past the
    square the ray is re-cast from the nearest edge point.
    """
    g = ground(terrain, obstacles)
    po = g.packed
    _feet(len(crowd.spider), crowd.spider, crowd.stepping, crowd.handle, crowd.ground_normal, crowd.max_step_height, crowd.pos,
       g.heights, g.size, po.data, po.grid, po.start, po.items,
       float(on_surface), float(recast))


# --------------------------------------------------------------------------
# swinging feet


@njit(cache=True, nogil=True)
def _swing_rows(lo, hi, rows, spider, handle, step_from, target, step_height, pos, H, size, data, grid, start,
                items, gap, margin, floor_below, left):
    R = H.shape[0]
    for r in range(lo, hi):
        leg = rows[r]
        px, py, pz = handle[leg, 0], handle[leg, 1], handle[leg, 2]
        half = 0.5 * size
        clear = (px >= -half and px <= half and pz >= -half and pz <= half
                 and (_clear_xz(data, px, pz, CLEAR_MARGIN) if data.shape[0] <= FAST_MAX_OBSTACLES
                     else _clear_xz_grid(data, grid, start, items, px, pz, CLEAR_MARGIN)))
        th = 0.0
        if clear:  # only the terrain is under the foot (as raycast.down_one)
            th, _, _ = tri_height(H, R, size, px, pz)
            y, h = th, True
        else:
            top = npmax(npmax(step_from[leg, 1], target[leg, 1]), py)
            oy = npmin(top + step_height[leg], pos[spider[leg], 1])
            y, h, _, _, _ = down_one(px, oy, pz, H, R, size, data, grid, start, items)
        if h and y > py:
            py = y
            handle[leg, 1] = y
        # gait.point_in_solid: a foot by an obstacle (or near the floor box) is left to the caller
        near = py < floor_below
        if not clear:
            # the test of solids.overlaps_box, written out: an inlined call to it here measured
            # 1.6-1.75 x this kernel's time (200 obstacles; CHANGELOG.md)
            for k in range(data.shape[0]):
                if near:
                    break
                near = not (px + margin <= data[k, MINX] or px - margin >= data[k, MAXX]
                            or pz + margin <= data[k, MINZ] or pz - margin >= data[k, MAXZ]
                            or py + margin <= data[k, MINY] or py - margin >= data[k, MAXY])
        left[r] = near
        if near:
            continue
        under = (th if clear else height_at_clamped(H, R, size, px, pz)) > py
        if under:
            d, nx, ny, nz = sd_union(H, R, size, data, px, py, pz)
            if d < 0.0:
                s = gap - d
                handle[leg, 0] = px + nx * s
                handle[leg, 1] = py + ny * s
                handle[leg, 2] = pz + nz * s


swing_rows = _swing_rows
"""``swing_rows(lo, hi, ...)``: legs ``lo .. hi-1`` of :func:`swing_clear`'s pass (for other modules' kernels)."""


@twin(cost=ROW)
def _swing(rows, spider, handle, step_from, target, step_height, pos, H, size, data, grid, start, items,
           gap, margin, floor_below, left):
    n = rows.shape[0]
    for k in prange((n + CHUNK - 1) // CHUNK):
        _swing_rows(k * CHUNK, min(n, (k + 1) * CHUNK), rows, spider, handle, step_from, target, step_height, pos,
                    H, size, data, grid, start, items, gap, margin, floor_below, left)


def swing_clear(crowd, rows, terrain, obstacles, gap) -> np.ndarray:
    """Keep the swinging feet ``rows`` on or over the ground (``crowd.handle``, in place).

    One down ray from over each foot (never from over the hip) lifts it onto
    the surface under it; a foot then under the terrain's surface is pushed
    ``gap`` (m) out of the solid it is in, along the nearest surface's normal.
    A foot near an obstacle's bounds is only lifted: the rows of those are
    returned, for the caller's exact box test (``gait.point_in_solid``).

    Returns
    -------
    left : (m,) int
        Entries of ``rows`` whose inside test is left to the caller.
    """
    rows = np.ascontiguousarray(rows, dtype=np.int64).reshape(-1)
    g = ground(terrain, obstacles)
    po = g.packed
    left = np.empty(rows.shape[0], dtype=np.bool_)
    _swing(rows.shape[0], rows, crowd.spider, crowd.handle, crowd.step_from, crowd.target_pos, crowd.step_height, crowd.pos,
       g.heights, g.size, po.data, po.grid, po.start, po.items, float(gap),
       PROBE_MARGIN, FLOOR_BELOW, left)
    return np.flatnonzero(left)


def _sample_crowd(n: int):
    """A stand-in crowd of n one-leg spiders (the arrays the kernels read, their dtypes)."""
    from types import SimpleNamespace

    z3 = np.zeros((n, 3))
    up = z3.copy()
    up[:, 1] = 1.0
    fwd = z3.copy()
    fwd[:, 2] = 1.0
    pos = z3.copy()
    pos[:, 1] = 0.5
    feet = z3.copy()
    feet[:, 0] = 0.3
    ones = np.ones(n)
    return SimpleNamespace(spider=np.arange(n, dtype=np.int64), pos=pos, up=up, forward=fwd,
                           rest_local=feet + [0.0, -0.5, 0.0], root_local=feet * 0.3, step_gap=ones * 0.1,
                           leg_speed=ones, reach=ones, max_step_height=ones * 0.2, default_height=ones * 0.5,
                           climb=np.zeros(n, bool), stepping=np.arange(n) % 2 == 0, handle=feet.copy(),
                           step_from=feet.copy(), target_pos=feet.copy(), step_height=ones * 0.1,
                           ground_normal=up.copy())


def warmup() -> None:
    """Load (or compile) the kernels, serial and parallel, on tiny stand-in crowds."""
    from types import SimpleNamespace

    from arakne.systems.ground_data import sample_obstacles

    terrain = SimpleNamespace(heights=np.zeros((3, 3)), size=4.0)
    for n in (1, _ride.min_items):
        c = _sample_crowd(n)
        rows = np.arange(n)
        for obstacles in (None, sample_obstacles()):
            ride_and_cast(c, rows, terrain, obstacles, np.zeros((n, 3)), np.zeros(n), 1.0, 0.6, np.zeros(3),
                          np.zeros(3), 0.05, 1e-3)
            ride_and_cast(c, rows, terrain, obstacles, None, None, 1.0, 0.6, np.zeros(3), np.zeros(3), 0.05, 1e-3)
            recast_feet(c, terrain, obstacles, 0.01, 0.05)
            swing_clear(c, rows, terrain, obstacles, 1e-3)
