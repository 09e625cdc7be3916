"""Signed distance to the ground (the union of its solids), batched, with the normal.

Part of the ground's solid-geometry queries (``systems.solids`` lists them all).

Note: the kernels inline helpers from other modules; their cache folder is
named by a digest of every kernel source (``systems.jit``), so an edit of any
helper recompiles the kernels that use it.
"""

from __future__ import annotations

import math

import numpy as np
from arakne.systems.jit import njit, prange

from arakne.systems.parallel import POINT, twin

from arakne.systems.ground_data import as_heights, as_points, pack_obstacles
from arakne.systems.solid_shapes import aabb_dist2, sd_obstacle, sd_terrain


# --------------------------------------------------------------------------
# union


@njit(cache=True, nogil=True)
def sd_union(H, R, size, data, px, py, pz):
    """Signed distance to the union (see the module docstring) and its gradient.

    One point of :func:`signed_distance` (for other modules' kernels): ``(d, nx, ny, nz)``.
    """
    d, nx, ny, nz = sd_terrain(H, R, size, px, py, pz)
    return _sd_listed(data, _EVERY, -1, d, nx, ny, nz, px, py, pz)


_EVERY = np.zeros(0, np.int64)
"""The candidate list of :func:`sd_union`'s call of :func:`_sd_listed` (none: every obstacle)."""


@njit(cache=True, nogil=True)
def gather_box(n, grid, start, items, x0, x1, z0, z1, buf):
    """Obstacles the grid lists in cells the xz rectangle [x0, x1] x [z0, z1] touches, ascending, each once.

    Returns how many went into ``buf``; -1 when the rectangle covers more than
    :data:`NEAR_MAX_CELLS` cells, the candidates do not fit in ``buf``, there are
    at most :data:`NEAR_MIN_OBSTACLES` obstacles, or a bound is not finite: then
    every one of the ``n`` obstacles is to be looked at.
    """
    if n <= NEAR_MIN_OBSTACLES or not (-np.inf < x0 <= x1 < np.inf and -np.inf < z0 <= z1 < np.inf):
        return -1
    gnx = int(grid[4])
    gnz = int(grid[5])
    j0 = max(int(math.floor((x0 - grid[0]) / grid[2])), 0)
    j1 = min(int(math.floor((x1 - grid[0]) / grid[2])), gnx - 1)
    i0 = max(int(math.floor((z0 - grid[1]) / grid[3])), 0)
    i1 = min(int(math.floor((z1 - grid[1]) / grid[3])), gnz - 1)
    if j1 < j0 or i1 < i0:
        return 0  # the rectangle misses every obstacle's box
    if (j1 - j0 + 1) * (i1 - i0 + 1) > NEAR_MAX_CELLS:
        return -1
    m = 0
    for i in range(i0, i1 + 1):
        for j in range(j0, j1 + 1):
            c = i * gnx + j
            for q in range(start[c], start[c + 1]):
                if m == buf.shape[0]:
                    return -1
                buf[m] = items[q]
                m += 1
    # ascending, each once (an obstacle over several cells is listed in each)
    for a in range(1, m):
        v = buf[a]
        b = a - 1
        while b >= 0 and buf[b] > v:
            buf[b + 1] = buf[b]
            b -= 1
        buf[b + 1] = v
    u = 0
    for q in range(m):
        if u == 0 or buf[q] != buf[u - 1]:
            buf[u] = buf[q]
            u += 1
    return u


@njit(cache=True, nogil=True)
def _gather_near(n, grid, start, items, x, z, r, buf):
    """:func:`gather_box` of the square of half-width ``r`` round (x, z)."""
    if not (r < np.inf):
        return -1
    return gather_box(n, grid, start, items, x - r, x + r, z - r, z + r, buf)


@njit(cache=True, nogil=True, inline="always")
def _sd_listed(data, cand, m, d, nx, ny, nz, px, py, pz):
    """The obstacle loop of :func:`sd_union` from the terrain's ``(d, n)``, over ``cand[:m]`` (ascending), or all (m < 0).

    Inlined into its callers by numba (``inline="always"``): a plain call costs
    :func:`sd_union` 16-20 % on 200 000 points (it counts references to its
    arrays); inlined, nothing measurable (CHANGELOG.md).
    """
    n = data.shape[0] if m < 0 else m
    for q in range(n):
        k = q if m < 0 else cand[q]
        a2 = aabb_dist2(data, k, px, py, pz)
        if a2 > 0.0 and (d <= 0.0 or a2 >= d * d):
            continue
        dk, ax, ay, az = sd_obstacle(data, k, px, py, pz)
        if dk < d:
            d, nx, ny, nz = dk, ax, ay, az
    return d, nx, ny, nz


@njit(cache=True, nogil=True)
def _sd_near(H, R, size, data, grid, start, items, buf, px, py, pz):
    """:func:`sd_union`, testing only the obstacles the grid lists near the point.

    The terrain's distance ``d`` bounds the search: an obstacle the loop of
    :func:`sd_union` would look at (its box nearer than ``|d|``, or holding
    the point) has its xz box within ``|d|`` of the point, so it is listed
    in a grid cell of the square of half-width ``|d|`` (a little more for
    rounding) round it.  Those obstacles, in ascending order, go through the
    same loop: the result is bit for bit :func:`sd_union`'s.  ``buf`` is
    (NEAR_MAX,) int64 scratch.
    """
    d, nx, ny, nz = sd_terrain(H, R, size, px, py, pz)
    m = -1
    if data.shape[0] > NEAR_MIN_OBSTACLES:  # (no call for a few: it would count references to its arrays)
        r = abs(d) + NEAR_PAD * (1.0 + abs(px) + abs(pz) + abs(d))
        m = _gather_near(data.shape[0], grid, start, items, px, pz, r, buf)
    return _sd_listed(data, buf, m, d, nx, ny, nz, px, py, pz)


NEAR_MIN_OBSTACLES = 8
"""With at most this many obstacles :func:`_sd_near` loops over all of them (the grid would not pay)."""
NEAR_MAX_CELLS = 64
"""A search square over more grid cells than this loops over every obstacle instead."""
NEAR_MAX = 256
"""Most candidates :func:`_sd_near` gathers (more: it loops over every obstacle)."""
NEAR_PAD = 1e-9
"""Relative widening of the search square (rounding of the cell lookups)."""
SD_BLOCK = 256
"""Points per task of the parallel signed-distance kernel (one scratch buffer each)."""


@njit(cache=True, nogil=True)
def _sd_range(lo, hi, P, H, size, data, grid, start, items, D, N):
    R = H.shape[0]
    buf = np.empty(NEAR_MAX, np.int64)
    for r in range(lo, hi):
        d, a, b, c = _sd_near(H, R, size, data, grid, start, items, buf, P[r, 0], P[r, 1], P[r, 2])
        D[r] = d
        N[r, 0] = a
        N[r, 1] = b
        N[r, 2] = c


@twin(cost=POINT)
def _sd(P, H, size, data, grid, start, items, D, N):
    n = P.shape[0]
    for b in prange((n + SD_BLOCK - 1) // SD_BLOCK):
        _sd_range(b * SD_BLOCK, min(n, (b + 1) * SD_BLOCK), P, H, size, data, grid, start, items, D, N)


@njit(cache=True, nogil=True)
def _posed(pos, s, unit, q, half, lx, ly, lz, ux, uy, uz, fx, fy, fz):
    """Sample ``q`` of box ``s`` in the world (the numpy formula's order of operations)."""
    a = unit[q, 0] * half[s, 0]
    b = unit[q, 1] * half[s, 1]
    c = unit[q, 2] * half[s, 2]
    return (((pos[s, 0] + a * lx) + b * ux) + c * fx, ((pos[s, 1] + a * ly) + b * uy) + c * fy,
            ((pos[s, 2] + a * lz) + b * uz) + c * fz)


@njit(cache=True, nogil=True)
def _sd_shared(H, R, size, data, grid, start, items, buf, own, shared, top, px, py, pz):
    """:func:`sd_union` of a point with the candidates ``buf[:shared]`` (or its own search, shared < 0).

    A point higher over the terrain's highest vertex ``top`` than an obstacle
    is near needs no terrain distance: the terrain cannot be the nearest, and
    the nearest obstacle (the first of equals) is the one the loop finds.
    """
    if shared >= 0:
        above = py - top
        if above > 0.0:
            d, nx, ny, nz = _sd_listed(data, buf, shared, np.inf, 0.0, 1.0, 0.0, px, py, pz)
            if above * (1.0 - LIPSCHITZ_SLACK) - LIPSCHITZ_SLACK > d:
                return d, nx, ny, nz
        d, nx, ny, nz = sd_terrain(H, R, size, px, py, pz)
        return _sd_listed(data, buf, shared, d, nx, ny, nz, px, py, pz)
    return _sd_near(H, R, size, data, grid, start, items, own, px, py, pz)


LEAST_STRIDE = 8
"""Every this many-th sample of a box is measured first (an upper bound of its least distance)."""
LIPSCHITZ_SLACK = 1e-9
"""Relative slack of the distance bound between samples (rounding)."""


@njit(cache=True, nogil=True)
def _boxes_least_range(lo, hi, pos, up, fwd, half, unit, H, top_h, size, data, grid, start, items, D, N):
    """Bodies ``lo .. hi-1`` of :func:`boxes_least_distance` (``top_h``: the highest height)."""
    R = H.shape[0]
    m = unit.shape[0]
    buf = np.empty(NEAR_MAX, np.int64)
    own = np.empty(NEAR_MAX, np.int64)
    seen = np.empty((m, 4))
    for s in range(lo, hi):
        ux, uy, uz = up[s, 0], up[s, 1], up[s, 2]
        fx, fy, fz = fwd[s, 0], fwd[s, 1], fwd[s, 2]
        lx = uy * fz - uz * fy  # np.cross(up, forward)
        ly = uz * fx - ux * fz
        lz = ux * fy - uy * fx
        # every sample is within rho of the centre, so its terrain distance within rho of the
        # centre's (1-Lipschitz): one square of |d_centre| + 2 rho holds every sample's candidates
        rho = 0.0
        for q in range(m):
            a = unit[q, 0] * half[s, 0]
            b = unit[q, 1] * half[s, 1]
            c = unit[q, 2] * half[s, 2]
            ox = (a * lx + b * ux) + c * fx  # the sample's offset from the centre (any frame)
            oy = (a * ly + b * uy) + c * fy
            oz = (a * lz + b * uz) + c * fz
            rho = max(rho, math.sqrt(ox * ox + oy * oy + oz * oz))
        cx, cy, cz = pos[s, 0], pos[s, 1], pos[s, 2]
        dc = sd_terrain(H, R, size, cx, cy, cz)[0]
        r = abs(dc) + 2.0 * rho * (1.0 + NEAR_PAD) + NEAR_PAD * (1.0 + abs(cx) + abs(cz) + abs(dc) + rho)
        shared = _gather_near(data.shape[0], grid, start, items, cx, cz, r, buf)
        # a first pass over every STRIDE-th sample bounds the least distance from above; the
        # second skips a sample whose distance is bound to be more (1-Lipschitz: at least the
        # last measured sample's less the way between them), so the least value and its first
        # sample are the ones a pass over all of them finds
        top = np.inf
        for q in range(0, m, LEAST_STRIDE):
            px, py, pz = _posed(pos, s, unit, q, half, lx, ly, lz, ux, uy, uz, fx, fy, fz)
            d, nx, ny, nz = _sd_shared(H, R, size, data, grid, start, items, buf, own, shared, top_h, px, py, pz)
            seen[q, 0], seen[q, 1], seen[q, 2], seen[q, 3] = d, nx, ny, nz
            top = min(top, d)
        best = np.inf
        bx, by, bz = 0.0, 0.0, 0.0
        first = True
        rd = np.nan  # the last measured sample: its distance and place
        rx, ry, rz = 0.0, 0.0, 0.0
        for q in range(m):
            px, py, pz = _posed(pos, s, unit, q, half, lx, ly, lz, ux, uy, uz, fx, fy, fz)
            if q % LEAST_STRIDE == 0:
                d, nx, ny, nz = seen[q, 0], seen[q, 1], seen[q, 2], seen[q, 3]
            else:
                gap = math.sqrt((px - rx) ** 2 + (py - ry) ** 2 + (pz - rz) ** 2)
                low = rd - gap - LIPSCHITZ_SLACK * (1.0 + abs(rd) + gap)
                if low > top:  # (false for NaN)
                    continue
                d, nx, ny, nz = _sd_shared(H, R, size, data, grid, start, items, buf, own, shared, top_h, px, py, pz)
            rd, rx, ry, rz = d, px, py, pz
            # np.argmin: the first least value, a NaN before anything
            if first or (best == best and (d < best or d != d)):
                best, bx, by, bz = d, nx, ny, nz
                first = False
        D[s] = best
        N[s, 0] = bx
        N[s, 1] = by
        N[s, 2] = bz


@twin(cost=POINT)
def _boxes_least(pos, up, fwd, half, unit, H, size, data, grid, start, items, D, N):
    top_h = -np.inf
    for i in range(H.shape[0]):
        for j in range(H.shape[1]):
            top_h = max(top_h, H[i, j])
    for b in prange(pos.shape[0]):
        _boxes_least_range(b, b + 1, pos, up, fwd, half, unit, H, top_h, size, data, grid, start, items, D, N)


def boxes_least_distance(pos, up, forward, half, unit_samples, heights, size, obstacles):
    """The least signed distance over points fixed to oriented boxes, and the normal there, per box.

    Box ``s``'s points are ``pos[s] + (u * half[s]) . (left, up, forward)`` for each unit
    sample ``u`` (left = up x forward): :func:`signed_distance` of them all and the first
    least value per box (``np.argmin``), in one pass with no (s, m, 3) arrays.

    Parameters
    ----------
    pos, up, forward, half : (s, 3) float64
    unit_samples : (m, 3) float64
    heights, size, obstacles : the ground

    Returns
    -------
    d : (s,) float64
    normal : (s, 3) float64
    """
    f8 = np.float64
    pos, up, forward, half = (np.ascontiguousarray(np.reshape(a, (-1, 3)), f8) for a in (pos, up, forward, half))
    unit = np.ascontiguousarray(np.reshape(unit_samples, (-1, 3)), f8)
    H = as_heights(heights)
    po = pack_obstacles(obstacles)
    n = pos.shape[0]
    if unit.shape[0] == 0:
        raise ValueError("boxes_least_distance needs at least one sample")
    D = np.empty(n)
    N = np.empty((n, 3))
    _boxes_least(n * unit.shape[0] if n > 1 else 0, pos, up, forward, half, unit, H, float(size), po.data, po.grid, po.start, po.items, D, N)
    return D, N


def signed_distance(points, heights, size, obstacles, with_normal=False):
    """Signed distance of each point to the ground's solids (negative inside).

    Parameters
    ----------
    points : (n, 3) float64
    heights : (R, R) float64
        Heightfield spanning ``[-size/2, size/2]^2``.
    size : float
    obstacles : components.Obstacles or PackedObstacles or None
    with_normal : bool
        Also return the outward unit normal of the nearest surface (the
        gradient of the distance; at a surface point, that face's normal).

    Returns
    -------
    d : (n,) float64
        Exact distance outside; inside, minus the depth into the deepest
        single solid (exact unless solids overlap there).  Exact in sign.
    normals : (n, 3) float64, only with ``with_normal``
    """
    P = as_points(points)
    H = as_heights(heights)
    po = pack_obstacles(obstacles)
    n = P.shape[0]
    D = np.empty(n)
    N = np.empty((n, 3))
    _sd(n, P, H, float(size), po.data, po.grid, po.start, po.items, D, N)
    return (D, N) if with_normal else D


def surface_normal(points, heights, size, obstacles) -> np.ndarray:
    """Outward unit normal (n, 3) of the nearest solid surface to each point."""
    return signed_distance(points, heights, size, obstacles, with_normal=True)[1]
