"""Solid-geometry queries on the ground: signed distance, segment depth, rays.

Pure kernels (numpy / numba), batched, deterministic.  The ground is the union
of solids:

* the **terrain**: every point ``(x, y, z)`` with ``|x|, |z| <= size/2`` and
  ``y <= h(x, z)`` (the heightfield surface on the triangle split of
  ``docs/architecture.md``; vertical side walls under the square's border;
  unbounded below);
* each **obstacle** of :class:`components.Obstacles`: yaw-rotated boxes,
  ramps (the wedge: the box's footprint, rising along local +z from its
  bottom face to its top face), spheres and vertical cylinders.

Functions:

* :func:`signed_distance` -- distance to the union, negative inside, with the
  outward unit normal (the gradient) on request.  Outside the solids it is
  the exact Euclidean distance.  Inside it is ``-max_i depth_i``, the depth
  into the deepest single solid: the exact distance to the union's boundary
  unless solids overlap there (then a lower bound of it).  The sign is exact.
* :func:`segment_penetration` -- the deepest point of each segment (bone)
  in a solid: ``max_t max(0, -signed_distance(a + t (b - a)))``.  Exact for
  every obstacle; for the terrain within :data:`~systems.tolerances.
  TERRAIN_SEGMENT_TOL` below the exact value (never above it), and exact in
  sign (positive iff some point of the segment is strictly under the surface).
* :func:`box_penetration` -- the same for oriented boxes (spider bodies
  posed by their up and forward): exact for obstacles, within
  :data:`~systems.tolerances.BOX_TERRAIN_TOL` for the terrain.
* :func:`cast_rays` -- rays in any direction: nearest hit ``t``, the outward
  surface normal there and a hit mask.  A ray whose origin is inside a solid
  hits at ``t = 0`` with the normal of that solid's nearest surface (the
  signed-distance gradient); an origin on a surface counts as inside only if
  the ray goes into the solid.

Note: the kernels are numba ``cache=True`` and inline helpers from other
modules (``systems.ground_data``, ``systems.ray_primitives``); numba only invalidates
a cache when the function's *own* file changes, so after editing those helpers
touch this file too (or delete ``systems/__pycache__/*.nbi``).
"""

from __future__ import annotations

import math

import numpy as np
from arakne.systems.jit import njit, prange

from arakne.systems.ground_data import (
    COS, CX, CY, CYLINDER, CZ, HX, HY, HZ, KIND, MAXX, MAXY, MAXZ, MINX, MINY, MINZ, RAD, RAMP, SIN, SPHERE,
    as_heights, as_points, pack_obstacles, tri_height,
)
from arakne.systems.ray_primitives import ray_gap, ray_interval, ray_terrain
from arakne.systems.tolerances import BOX_TERRAIN_TOL, SURFACE_EPS, TERRAIN_SEGMENT_TOL

__all__ = ["box_frames", "box_penetration", "boxes_least_distance", "cast_rays", "overlaps_box", "sd_union",
           "segment_depth", "segment_penetration", "signed_distance", "surface_normal"]

#: golden-section steps of the box search: the bracket shrinks to 0.618**30 ~ 5e-7 of the box
#: (a body box: the depth is found within ~1e-6 m)
GOLDEN_STEPS = 30

#: a segment is first tested against the highest height vertex under its xz bounds when there are at
#: most this many of them (a bone: a few; a long segment goes straight to the exact walk)
QUICK_EXIT_VERTICES = 64


# --------------------------------------------------------------------------
# signed distance of one convex obstacle


@njit(cache=True, nogil=True)
def _extrude(d2, e):
    """Exact SDF of (2D solid with SDF ``d2``) x (interval with SDF ``e``).

    Returns ``(d, w2, we)``: the gradient is ``w2 * grad(d2) + we * grad(e)``.
    """
    if d2 > 0.0 and e > 0.0:
        d = math.sqrt(d2 * d2 + e * e)
        return d, d2 / d, e / d
    if d2 >= e:
        return d2, 1.0, 0.0
    return e, 0.0, 1.0


@njit(cache=True, nogil=True)
def _sgn(v):
    return -1.0 if v < 0.0 else 1.0


@njit(cache=True, nogil=True)
def _seg2(pu, pv, au, av, bu, bv):
    """Squared distance and closest point of 2D point p to segment ab."""
    eu = bu - au
    ev = bv - av
    ln2 = eu * eu + ev * ev
    t = 0.0
    if ln2 > 0.0:
        t = min(max(((pu - au) * eu + (pv - av) * ev) / ln2, 0.0), 1.0)
    qu = au + t * eu
    qv = av + t * ev
    return (pu - qu) ** 2 + (pv - qv) ** 2, qu, qv


@njit(cache=True, nogil=True)
def _sd_wedge2(z, y, hz, hy):
    """Exact 2D SDF of the ramp's profile (triangle (-hz,-hy), (hz,-hy), (hz,hy) in (z, y)).

    Returns ``(d, gz, gy)``.
    """
    kk = hy / hz if hz > 0.0 else 0.0
    inv = 1.0 / math.sqrt(1.0 + kk * kk)
    # outward edge normals and signed line distances: bottom, back, slope
    lb = -hy - y
    lk = z - hz
    ls = (y - kk * z) * inv
    if lb <= 0.0 and lk <= 0.0 and ls <= 0.0:
        if lb >= lk and lb >= ls:
            return lb, 0.0, -1.0
        if lk >= ls:
            return lk, 1.0, 0.0
        return ls, -kk * inv, inv
    best, qz, qy = _seg2(z, y, -hz, -hy, hz, -hy)
    d2, az, ay = _seg2(z, y, hz, -hy, hz, hy)
    if d2 < best:
        best, qz, qy = d2, az, ay
    d2, az, ay = _seg2(z, y, hz, hy, -hz, -hy)
    if d2 < best:
        best, qz, qy = d2, az, ay
    d = math.sqrt(best)
    if d > 0.0:
        return d, (z - qz) / d, (y - qy) / d
    return 0.0, -kk * inv, inv


@njit(cache=True, nogil=True)
def _sd_obstacle(data, k, px, py, pz):
    """Exact signed distance of a point to obstacle k and the outward unit gradient."""
    kind = int(data[k, KIND])
    dx = px - data[k, CX]
    dy = py - data[k, CY]
    dz = pz - data[k, CZ]
    if kind == SPHERE:
        ln = math.sqrt(dx * dx + dy * dy + dz * dz)
        if ln > 0.0:
            return ln - data[k, RAD], dx / ln, dy / ln, dz / ln
        return -data[k, RAD], 0.0, 1.0, 0.0
    if kind == CYLINDER:
        rho = math.sqrt(dx * dx + dz * dz)
        ux, uz = (dx / rho, dz / rho) if rho > 0.0 else (1.0, 0.0)
        d, w2, we = _extrude(rho - data[k, RAD], abs(dy) - data[k, HY])
        return d, w2 * ux, we * _sgn(dy), w2 * uz
    co = data[k, COS]
    si = data[k, SIN]
    lx = dx * co - dz * si
    lz = dx * si + dz * co
    hx, hy, hz = data[k, HX], data[k, HY], data[k, HZ]
    if kind == RAMP:
        d2, gz, gy = _sd_wedge2(lz, dy, hz, hy)
        d, w2, we = _extrude(d2, abs(lx) - hx)
        gx, gy, gz = we * _sgn(lx), w2 * gy, w2 * gz
    else:
        dr, wa, wb = _extrude(abs(lx) - hx, abs(lz) - hz)
        d, w2, we = _extrude(dr, abs(dy) - hy)
        gx, gy, gz = w2 * wa * _sgn(lx), we * _sgn(dy), w2 * wb * _sgn(lz)
    # local -> world (x' = x cos + z sin, z' = -x sin + z cos)
    return d, gx * co + gz * si, gy, -gx * si + gz * co


@njit(cache=True, nogil=True)
def _aabb_dist2(data, k, px, py, pz):
    ex = max(data[k, MINX] - px, 0.0, px - data[k, MAXX])
    ey = max(data[k, MINY] - py, 0.0, py - data[k, MAXY])
    ez = max(data[k, MINZ] - pz, 0.0, pz - data[k, MAXZ])
    return ex * ex + ey * ey + ez * ez


# --------------------------------------------------------------------------
# signed distance of the terrain solid


@njit(cache=True, nogil=True)
def _closest_on_tri(px, py, pz, ax, ay, az, bx, by, bz, cx, cy, cz):
    """Closest point of triangle abc to p (Ericson, Real-Time Collision Detection 5.1.5)."""
    abx, aby, abz = bx - ax, by - ay, bz - az
    acx, acy, acz = cx - ax, cy - ay, cz - az
    apx, apy, apz = px - ax, py - ay, pz - az
    d1 = abx * apx + aby * apy + abz * apz
    d2 = acx * apx + acy * apy + acz * apz
    if d1 <= 0.0 and d2 <= 0.0:
        return ax, ay, az
    bpx, bpy, bpz = px - bx, py - by, pz - bz
    d3 = abx * bpx + aby * bpy + abz * bpz
    d4 = acx * bpx + acy * bpy + acz * bpz
    if d3 >= 0.0 and d4 <= d3:
        return bx, by, bz
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        v = d1 / (d1 - d3)
        return ax + v * abx, ay + v * aby, az + v * abz
    cpx, cpy, cpz = px - cx, py - cy, pz - cz
    d5 = abx * cpx + aby * cpy + abz * cpz
    d6 = acx * cpx + acy * cpy + acz * cpz
    if d6 >= 0.0 and d5 <= d6:
        return cx, cy, cz
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        w = d2 / (d2 - d6)
        return ax + w * acx, ay + w * acy, az + w * acz
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        w = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        return bx + w * (cx - bx), by + w * (cy - by), bz + w * (cz - bz)
    den = 1.0 / (va + vb + vc)
    v = vb * den
    w = vc * den
    return ax + abx * v + acx * w, ay + aby * v + acy * w, az + abz * v + acz * w


@njit(cache=True, nogil=True)
def _sd_terrain(H, R, size, px, py, pz):
    """Exact signed distance to the terrain solid and the outward unit gradient.

    The boundary is the surface (searched cell ring by cell ring around the
    point, cells culled by their bounding boxes), the side walls under the
    border and the four vertical corner edges.  The cost grows with
    (distance / cell)^2: cheap near the ground, ~50 us at 30 cells away.
    """
    half = 0.5 * size
    cell = size / (R - 1)
    xc = min(max(px, -half), half)
    zc = min(max(pz, -half), half)
    h, gx, gz = tri_height(H, R, size, xc, zc)
    inside = xc == px and zc == pz and py <= h
    # the surface point above / below the clamped point
    qx, qy, qz = xc, h, zc
    best = (px - xc) ** 2 + (py - h) ** 2 + (pz - zc) ** 2
    inv = 1.0 / math.sqrt(gx * gx + 1.0 + gz * gz)
    fx, fy, fz = -gx * inv, inv, -gz * inv  # normal of the nearest feature (used at distance 0)
    # side walls x = +-half, z = +-half: the foot of the perpendicular if it lies on the wall
    for w in range(4):
        sx = 1.0 if w % 2 == 0 else -1.0
        if w < 2:
            wx, wz = sx * half, pz
        else:
            wx, wz = px, sx * half
        if abs(wx) <= half and abs(wz) <= half:
            d2 = (px - wx) ** 2 + (pz - wz) ** 2
            if d2 < best:  # (before the height lookup: most points are far from the walls)
                hw, _, _ = tri_height(H, R, size, wx, wz)
                if py <= hw:
                    best, qx, qy, qz = d2, wx, py, wz
                    fx, fy, fz = (sx, 0.0, 0.0) if w < 2 else (0.0, 0.0, sx)
    # corner edges (+-half, y <= h_corner, +-half)
    for ci in (0, R - 1):
        for cj in (0, R - 1):
            ex = -half if cj == 0 else half
            ez = -half if ci == 0 else half
            ey = min(py, H[ci, cj])
            d2 = (px - ex) ** 2 + (py - ey) ** 2 + (pz - ez) ** 2
            if d2 < best:
                best, qx, qy, qz = d2, ex, ey, ez
                fx, fy, fz = _sgn(ex) * 0.7071067811865476, 0.0, _sgn(ez) * 0.7071067811865476
    # surface triangles, ring by ring around the clamped point's cell
    jc = min(max(int(math.floor((xc + half) / cell)), 0), R - 2)
    ic = min(max(int(math.floor((zc + half) / cell)), 0), R - 2)
    for ring in range(R):
        lo = (ring - 1) * cell
        if lo > 0.0 and lo * lo >= best:
            break
        for i in range(ic - ring, ic + ring + 1):
            if i < 0 or i > R - 2:
                continue
            edge_row = i == ic - ring or i == ic + ring
            step = 1 if edge_row else 2 * ring
            for j in range(jc - ring, jc + ring + 1, max(step, 1)):
                if j < 0 or j > R - 2:
                    continue
                x0 = -half + j * cell
                z0 = -half + i * cell
                h00, h01, h10, h11 = H[i, j], H[i, j + 1], H[i + 1, j], H[i + 1, j + 1]
                ex = max(x0 - px, 0.0, px - x0 - cell)
                ez = max(z0 - pz, 0.0, pz - z0 - cell)
                ey = max(min(h00, h01, h10, h11) - py, 0.0, py - max(h00, h01, h10, h11))
                if ex * ex + ey * ey + ez * ez >= best:
                    continue
                for tri in range(2):
                    if tri == 0:  # (i,j),(i+1,j+1),(i,j+1)
                        ax, ay, az = x0 + cell, h01, z0
                    else:  # (i,j),(i+1,j),(i+1,j+1)
                        ax, ay, az = x0, h10, z0 + cell
                    cx, cy, cz = _closest_on_tri(px, py, pz, x0, h00, z0, x0 + cell, h11, z0 + cell, ax, ay, az)
                    d2 = (px - cx) ** 2 + (py - cy) ** 2 + (pz - cz) ** 2
                    if d2 < best:
                        best, qx, qy, qz = d2, cx, cy, cz
                        if tri == 0:
                            gu, gv = (h01 - h00) / cell, (h11 - h01) / cell
                        else:
                            gu, gv = (h11 - h10) / cell, (h10 - h00) / cell
                        inv = 1.0 / math.sqrt(gu * gu + 1.0 + gv * gv)
                        fx, fy, fz = -gu * inv, inv, -gv * inv
    d = math.sqrt(best)
    if d <= 1e-12:
        return 0.0, fx, fy, fz
    if inside:
        return -d, (qx - px) / d, (qy - py) / d, (qz - pz) / d
    return d, (px - qx) / d, (py - qy) / d, (pz - qz) / d


# --------------------------------------------------------------------------
# union


@njit(cache=True, nogil=True)
def sd_union(H, R, size, data, px, py, pz):
    """Signed distance to the union (see the module docstring) and its gradient.

    One point of :func:`signed_distance` (for other modules' kernels): ``(d, nx, ny, nz)``.
    """
    d, nx, ny, nz = _sd_terrain(H, R, size, px, py, pz)
    # (the loop of _sd_listed, written out: a call per point would count references to its arrays)
    for k in range(data.shape[0]):
        a2 = _aabb_dist2(data, k, px, py, pz)
        if a2 > 0.0 and (d <= 0.0 or a2 >= d * d):
            continue  # outside its box: it cannot be nearer (or deeper) than the current one
        dk, ax, ay, az = _sd_obstacle(data, k, px, py, pz)
        if dk < d:
            d, nx, ny, nz = dk, ax, ay, az
    return d, nx, ny, nz


@njit(cache=True, nogil=True)
def _gather_box(n, grid, start, items, x0, x1, z0, z1, buf):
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
    """:func:`_gather_box` of the square of half-width ``r`` round (x, z)."""
    if not (r < np.inf):
        return -1
    return _gather_box(n, grid, start, items, x - r, x + r, z - r, z + r, buf)


@njit(cache=True, nogil=True)
def _sd_listed(data, cand, m, d, nx, ny, nz, px, py, pz):
    """The obstacle loop of :func:`sd_union` from the terrain's ``(d, n)``, over ``cand[:m]`` (ascending), or all (m < 0)."""
    n = data.shape[0] if m < 0 else m
    for q in range(n):
        k = q if m < 0 else cand[q]
        a2 = _aabb_dist2(data, k, px, py, pz)
        if a2 > 0.0 and (d <= 0.0 or a2 >= d * d):
            continue
        dk, ax, ay, az = _sd_obstacle(data, k, px, py, pz)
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
    d, nx, ny, nz = _sd_terrain(H, R, size, px, py, pz)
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


@njit(cache=True, nogil=True, parallel=True)
def _sd_many(P, H, size, data, grid, start, items, D, N):
    n = P.shape[0]
    for b in prange((n + SD_BLOCK - 1) // SD_BLOCK):
        _sd_range(b * SD_BLOCK, min(n, (b + 1) * SD_BLOCK), P, H, size, data, grid, start, items, D, N)


@njit(cache=True, nogil=True)
def _sd_serial(P, H, size, data, grid, start, items, D, N):
    _sd_range(0, P.shape[0], P, H, size, data, grid, start, items, D, N)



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
        d, nx, ny, nz = _sd_terrain(H, R, size, px, py, pz)
        return _sd_listed(data, buf, shared, d, nx, ny, nz, px, py, pz)
    return _sd_near(H, R, size, data, grid, start, items, own, px, py, pz)


LEAST_STRIDE = 8
"""Every this many-th sample of a box is measured first (an upper bound of its least distance)."""
LIPSCHITZ_SLACK = 1e-9
"""Relative slack of the distance bound between samples (rounding)."""


@njit(cache=True, nogil=True)
def _boxes_least_range(lo, hi, pos, up, fwd, half, unit, H, size, data, grid, start, items, D, N):
    """Bodies ``lo .. hi-1`` of :func:`boxes_least_distance`."""
    R = H.shape[0]
    m = unit.shape[0]
    buf = np.empty(NEAR_MAX, np.int64)
    own = np.empty(NEAR_MAX, np.int64)
    seen = np.empty((m, 4))
    top_h = -np.inf
    for i in range(R):
        for j in range(H.shape[1]):
            top_h = max(top_h, H[i, j])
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
        dc = _sd_terrain(H, R, size, cx, cy, cz)[0]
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


@njit(cache=True, nogil=True, parallel=True)
def _boxes_least_parallel(pos, up, fwd, half, unit, H, size, data, grid, start, items, D, N):
    n = pos.shape[0]
    for b in prange(n):
        _boxes_least_range(b, b + 1, pos, up, fwd, half, unit, H, size, data, grid, start, items, D, N)


@njit(cache=True, nogil=True)
def _boxes_least_serial(pos, up, fwd, half, unit, H, size, data, grid, start, items, D, N):
    _boxes_least_range(0, pos.shape[0], pos, up, fwd, half, unit, H, size, data, grid, start, items, D, N)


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
    kernel = _boxes_least_parallel if n * unit.shape[0] >= PARALLEL_MIN and n > 1 else _boxes_least_serial
    kernel(pos, up, forward, half, unit, H, float(size), po.data, po.grid, po.start, po.items, D, N)
    return D, N


PARALLEL_MIN = 8192
"""Fewer queries than this run serially: a parallel launch costs more than it saves."""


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
    (_sd_many if n >= PARALLEL_MIN else _sd_serial)(P, H, float(size), po.data, po.grid, po.start, po.items, D, N)
    return (D, N) if with_normal else D


def surface_normal(points, heights, size, obstacles) -> np.ndarray:
    """Outward unit normal (n, 3) of the nearest solid surface to each point."""
    return signed_distance(points, heights, size, obstacles, with_normal=True)[1]


# --------------------------------------------------------------------------
# segment penetration


@njit(cache=True, nogil=True)
def _min_lines(A, B, m, t):
    v = np.inf
    for f in range(m):
        v = min(v, A[f] + B[f] * t)
    return v


@njit(cache=True, nogil=True)
def _planes_depth_max(ox, oy, oz, ex, ey, ez, data, k):
    """Exact max over t in [0, 1] of min over the box / wedge face planes of their inner distance.

    ``o + t e`` is the segment relative to the obstacle's centre (world axes).
    The inner distance to a convex polytope is the minimum of its plane
    distances, a concave piecewise-linear function of t: its maximum is at an
    end or where two planes cross.
    """
    co = data[k, COS]
    si = data[k, SIN]
    lox, loz = ox * co - oz * si, ox * si + oz * co
    lex, lez = ex * co - ez * si, ex * si + ez * co
    hx, hy, hz = data[k, HX], data[k, HY], data[k, HZ]
    A = np.empty(6)  # plane distance at t: A + B t
    B = np.empty(6)
    A[0], B[0] = hx - lox, -lex
    A[1], B[1] = hx + lox, lex
    A[2], B[2] = hy + oy, ey
    m = 6
    if int(data[k, KIND]) == RAMP:
        kk = hy / hz if hz > 0.0 else 0.0
        inv = 1.0 / math.sqrt(1.0 + kk * kk)
        A[3], B[3] = hz - loz, -lez
        A[4], B[4] = -(oy - kk * loz) * inv, -(ey - kk * lez) * inv
        m = 5
    else:
        A[3], B[3] = hy - oy, -ey
        A[4], B[4] = hz - loz, -lez
        A[5], B[5] = hz + loz, lez
    best = max(_min_lines(A, B, m, 0.0), _min_lines(A, B, m, 1.0))
    for p in range(m):
        for q in range(p + 1, m):
            den = B[p] - B[q]
            if den != 0.0:
                t = (A[q] - A[p]) / den
                if t > 0.0 and t < 1.0:
                    best = max(best, _min_lines(A, B, m, t))
    return best


@njit(cache=True, nogil=True)
def _cylinder_depth_at(ox, oy, oz, ex, ey, ez, r, hh, t):
    return min(r - math.sqrt((ox + t * ex) ** 2 + (oz + t * ez) ** 2), hh - abs(oy + t * ey))


@njit(cache=True, nogil=True)
def _cylinder_depth_line(ox, oy, oz, ex, ey, ez, r, hh):
    """Exact max over t in [0, 1] of min(r - rho(t), hh - |y(t)|) (a concave function).

    The maximum is at an end, at the line's closest approach to the axis, at
    y = 0, or where the two terms cross (a quadratic on each side of y = 0).
    """
    best = max(_cylinder_depth_at(ox, oy, oz, ex, ey, ez, r, hh, 0.0),
               _cylinder_depth_at(ox, oy, oz, ex, ey, ez, r, hh, 1.0))
    a = ex * ex + ez * ez  # rho(t)^2 = a t^2 + 2 b t + c
    b = ox * ex + oz * ez
    c = ox * ox + oz * oz
    cand = np.full(6, -1.0)
    if a > 0.0:
        cand[0] = -b / a
    if ey != 0.0:
        cand[1] = -oy / ey
    n = 2
    for sg in (-1.0, 1.0):
        # rho(t) = (r - hh) + sg * y(t) = l0 + l1 t  ->  (a - l1^2) t^2 + 2 (b - l0 l1) t + c - l0^2 = 0
        l0 = r - hh + sg * oy
        l1 = sg * ey
        qa, qb, qc = a - l1 * l1, b - l0 * l1, c - l0 * l0
        if abs(qa) < 1e-300:
            if qb != 0.0:
                cand[n] = -qc / (2.0 * qb)
            n += 2
            continue
        disc = qb * qb - qa * qc
        if disc >= 0.0:
            sq = math.sqrt(disc)
            cand[n] = (-qb - sq) / qa
            cand[n + 1] = (-qb + sq) / qa
        n += 2
    for t in cand:
        if t > 0.0 and t < 1.0:
            best = max(best, _cylinder_depth_at(ox, oy, oz, ex, ey, ez, r, hh, t))
    return best


@njit(cache=True, nogil=True)
def _obstacle_depth_line(data, k, ax, ay, az, bx, by, bz):
    """Exact max along segment ab of obstacle k's inner depth (a concave function; <= 0: clear)."""
    kind = int(data[k, KIND])
    ox, oy, oz = ax - data[k, CX], ay - data[k, CY], az - data[k, CZ]
    ex, ey, ez = bx - ax, by - ay, bz - az
    if kind == SPHERE:
        ln2 = ex * ex + ey * ey + ez * ez
        t = 0.0
        if ln2 > 0.0:
            t = min(max(-(ox * ex + oy * ey + oz * ez) / ln2, 0.0), 1.0)
        d = math.sqrt((ox + t * ex) ** 2 + (oy + t * ey) ** 2 + (oz + t * ez) ** 2)
        return data[k, RAD] - d
    if kind == CYLINDER:
        return _cylinder_depth_line(ox, oy, oz, ex, ey, ez, data[k, RAD], data[k, HY])
    return _planes_depth_max(ox, oy, oz, ex, ey, ez, data, k)


@njit(cache=True, nogil=True)
def _terrain_depth(H, R, size, ax, ay, az, ex, ey, ez, t):
    d, _, _, _ = _sd_terrain(H, R, size, ax + t * ex, ay + t * ey, az + t * ez)
    return -d


@njit(cache=True, nogil=True)
def _terrain_depth_max(H, R, size, ax, ay, az, bx, by, bz, tol):
    """Deepest penetration of segment ab into the terrain, within ``tol`` below the exact value.

    First the exact maximum of the vertical gap h - y (piecewise linear along
    the segment: its maximum is at an end or a crossing of a grid line or
    cell diagonal); the depth is 0 where the gap is <= 0.  Otherwise a
    branch-and-bound on the 1-Lipschitz depth D = -signed distance
    (unclipped, so that clear parts are pruned at once): an interval [a, b]
    can hold at most (D(a) + D(b) + |b - a|) / 2.
    """
    half = 0.5 * size
    cell = size / (R - 1)
    ex, ey, ez = bx - ax, by - ay, bz - az
    t0, t1 = 0.0, 1.0
    for o, e in ((ax, ex), (az, ez)):
        if e == 0.0:
            if o < -half or o > half:
                return 0.0
        else:
            ta, tb = (-half - o) / e, (half - o) / e
            if ta > tb:
                ta, tb = tb, ta
            t0, t1 = max(t0, ta), min(t1, tb)
    if t0 > t1:
        return 0.0
    gbest = -np.inf
    tg = t0
    for t in (t0, t1):
        g = -ray_gap(H, R, size, ax, ay, az, ex, ey, ez, t)
        if g > gbest:
            gbest, tg = g, t
    fa_x = (ax + t0 * ex + half) / cell
    fb_x = (ax + t1 * ex + half) / cell
    fa_z = (az + t0 * ez + half) / cell
    fb_z = (az + t1 * ez + half) / cell
    for fam in range(3):
        if fam == 0:
            wa, wb = fa_x, fb_x
        elif fam == 1:
            wa, wb = fa_z, fb_z
        else:
            wa, wb = fa_x - fa_z, fb_x - fb_z
        if wa == wb:
            continue
        for q in range(int(math.ceil(min(wa, wb))), int(math.floor(max(wa, wb))) + 1):
            t = t0 + (t1 - t0) * (q - wa) / (wb - wa)
            g = -ray_gap(H, R, size, ax, ay, az, ex, ey, ez, t)
            if g > gbest:
                gbest, tg = g, t
    if gbest <= 0.0:
        return 0.0
    ln = math.sqrt(ex * ex + ey * ey + ez * ez)
    best = max(_terrain_depth(H, R, size, ax, ay, az, ex, ey, ez, tg), 0.0)
    if ln * (t1 - t0) <= 2.0 * tol:
        return max(best, _terrain_depth(H, R, size, ax, ay, az, ex, ey, ez, 0.5 * (t0 + t1)))
    cap = 256
    sa = np.empty(cap)
    sb = np.empty(cap)
    da = np.empty(cap)
    db = np.empty(cap)
    sa[0], sb[0] = t0, t1
    da[0] = _terrain_depth(H, R, size, ax, ay, az, ex, ey, ez, t0)
    db[0] = _terrain_depth(H, R, size, ax, ay, az, ex, ey, ez, t1)
    best = max(best, da[0], db[0])
    top = 1
    while top > 0:
        top -= 1
        a, b, fa, fb = sa[top], sb[top], da[top], db[top]
        if 0.5 * (fa + fb + (b - a) * ln) <= best + tol:
            continue
        m = 0.5 * (a + b)
        fm = _terrain_depth(H, R, size, ax, ay, az, ex, ey, ez, m)
        best = max(best, fm)
        if top + 2 > cap:  # cannot happen before (b - a) * ln < tol at 2^-250 of a metre
            continue
        sa[top], sb[top], da[top], db[top] = m, b, fm, fb
        sa[top + 1], sb[top + 1], da[top + 1], db[top + 1] = a, m, fa, fm
        top += 2
    return best


@njit(cache=True, nogil=True)
def _terrain_clear(H, R, size, ax, ay, az, bx, by, bz):
    """True when segment ab is above every height vertex under its xz bounds (then it is clear).

    The surface over a cell is no higher than the cell's highest vertex, so
    :func:`_terrain_depth_max` finds such a segment clear (0) too: a cheap
    exact pre-test, tried when at most ``QUICK_EXIT_VERTICES`` vertices are
    under the segment (a bone; a long segment goes straight to the walk).
    """
    half = 0.5 * size
    cell = size / (R - 1)
    j0 = min(max(int(math.floor((min(ax, bx) + half) / cell)), 0), R - 1)
    j1 = min(max(int(math.ceil((max(ax, bx) + half) / cell)), 0), R - 1)
    i0 = min(max(int(math.floor((min(az, bz) + half) / cell)), 0), R - 1)
    i1 = min(max(int(math.ceil((max(az, bz) + half) / cell)), 0), R - 1)
    if (i1 - i0 + 1) * (j1 - j0 + 1) > QUICK_EXIT_VERTICES:
        return False
    low = min(ay, by) - SURFACE_EPS
    for i in range(i0, i1 + 1):
        for j in range(j0, j1 + 1):
            if not low > H[i, j]:
                return False
    return True


@njit(cache=True, nogil=True)
def segment_depth(H, R, size, data, ax, ay, az, bx, by, bz, tol):
    """One segment of :func:`segment_penetration` (for other modules' kernels): every obstacle looked at.

    The loop of :func:`_segment_depth_listed`, written out: called per leg, a call
    passing the candidate array would count references to it.
    """
    if _terrain_clear(H, R, size, ax, ay, az, bx, by, bz):
        best = 0.0
    else:
        best = _terrain_depth_max(H, R, size, ax, ay, az, bx, by, bz, tol)
    lox, hix = min(ax, bx), max(ax, bx)
    loy, hiy = min(ay, by), max(ay, by)
    loz, hiz = min(az, bz), max(az, bz)
    for k in range(data.shape[0]):
        if overlaps_box(data, k, lox, hix, loy, hiy, loz, hiz):
            best = max(best, _obstacle_depth_line(data, k, ax, ay, az, bx, by, bz))
    return best


@njit(cache=True, nogil=True)
def overlaps_box(data, k, lox, hix, loy, hiy, loz, hiz):
    """Whether the box [lo, hi] overlaps obstacle k's bounds (open: touching is no overlap)."""
    return not (hix <= data[k, MINX] or lox >= data[k, MAXX] or hiy <= data[k, MINY] or loy >= data[k, MAXY]
                or hiz <= data[k, MINZ] or loz >= data[k, MAXZ])


@njit(cache=True, nogil=True)
def _segment_candidates(n, grid, start, items, ax, az, bx, bz, buf):
    """The obstacles whose xz box may overlap segment ab's (:func:`_gather_box`, a little wider for rounding)."""
    lox, hix = min(ax, bx), max(ax, bx)
    loz, hiz = min(az, bz), max(az, bz)
    pad = NEAR_PAD * (1.0 + abs(lox) + abs(hix) + abs(loz) + abs(hiz))
    return _gather_box(n, grid, start, items, lox - pad, hix + pad, loz - pad, hiz + pad, buf)


@njit(cache=True, nogil=True)
def _segment_depth_listed(H, R, size, data, cand, m, ax, ay, az, bx, by, bz, tol):
    """:func:`segment_depth` over the obstacles ``cand[:m]`` (every one for m < 0).

    The obstacles whose box overlaps the segment's are all listed, and the
    depth is their maximum: the same value as over every obstacle.
    """
    if _terrain_clear(H, R, size, ax, ay, az, bx, by, bz):
        best = 0.0
    else:
        best = _terrain_depth_max(H, R, size, ax, ay, az, bx, by, bz, tol)
    lox, hix = min(ax, bx), max(ax, bx)
    loy, hiy = min(ay, by), max(ay, by)
    loz, hiz = min(az, bz), max(az, bz)
    n = data.shape[0] if m < 0 else m
    for q in range(n):
        k = q if m < 0 else cand[q]
        if overlaps_box(data, k, lox, hix, loy, hiy, loz, hiz):
            best = max(best, _obstacle_depth_line(data, k, ax, ay, az, bx, by, bz))
    return best


@njit(cache=True, nogil=True)
def _segments_range(lo, hi, A, B, H, size, data, grid, start, items, tol, out):
    R = H.shape[0]
    buf = np.empty(NEAR_MAX, np.int64)
    n = data.shape[0]
    for r in range(lo, hi):
        ax, ay, az, bx, by, bz = A[r, 0], A[r, 1], A[r, 2], B[r, 0], B[r, 1], B[r, 2]
        m = _segment_candidates(n, grid, start, items, ax, az, bx, bz, buf) if n > NEAR_MIN_OBSTACLES else -1
        out[r] = _segment_depth_listed(H, R, size, data, buf, m, ax, ay, az, bx, by, bz, tol)


@njit(cache=True, nogil=True, parallel=True)
def _segments_many(A, B, H, size, data, grid, start, items, tol, out):
    n = A.shape[0]
    for b in prange((n + SD_BLOCK - 1) // SD_BLOCK):
        _segments_range(b * SD_BLOCK, min(n, (b + 1) * SD_BLOCK), A, B, H, size, data, grid, start, items, tol, out)


@njit(cache=True, nogil=True)
def _segments_serial(A, B, H, size, data, grid, start, items, tol, out):
    _segments_range(0, A.shape[0], A, B, H, size, data, grid, start, items, tol, out)



def segment_penetration(a, b, heights, size, obstacles, tol=TERRAIN_SEGMENT_TOL) -> np.ndarray:
    """Deepest penetration of each segment ``a[i] -> b[i]`` into the ground's solids.

    Parameters
    ----------
    a, b : (n, 3) float64
        Segment ends (e.g. every bone of every leg: joints[..., :-1, :] and
        joints[..., 1:, :] reshaped to (n, 3)).
    heights, size, obstacles : as :func:`signed_distance`.
    tol : float
        Terrain accuracy: the result is within ``tol`` metres below the exact
        depth into the terrain (never above it).

    Returns
    -------
    depth : (n,) float64
        ``max_t max(0, -signed_distance(a + t (b - a)))``: 0 when clear; exact
        for boxes, ramps, spheres and cylinders (to rounding); positive iff
        some point of the segment is strictly inside a solid.
    """
    A = as_points(a)
    B = as_points(b)
    if A.shape != B.shape:
        raise ValueError(f"a {A.shape} and b {B.shape} differ in shape")
    H = as_heights(heights)
    po = pack_obstacles(obstacles)
    out = np.empty(A.shape[0])
    fn = _segments_many if A.shape[0] >= PARALLEL_MIN else _segments_serial
    fn(A, B, H, float(size), po.data, po.grid, po.start, po.items, float(tol), out)
    return out


#: chains per call of the chain kernels (a parallel kernel runs blocks in parallel; handing arrays
#: to a compiled helper costs about as much as testing a clear bone, so it is once a block)
CHAIN_BLOCK = 64


@njit(cache=True, nogil=True)
def _chains_range(joints, nbones, lift, H, top, size, data, grid, start, items, tol, out, lo, hi):
    """Depth of chains ``lo .. hi-1`` (see :func:`chain_penetration`); ``top`` is ``H.max()``.

    A bone above every height vertex (``top``) or above those under it
    (:func:`_terrain_clear`, written out here), and off every obstacle's
    bounds, is clear (0) at once; any other goes through :func:`segment_depth`.
    """
    R = H.shape[0]
    half = 0.5 * size
    cell = size / (R - 1)
    buf = np.empty(NEAR_MAX, np.int64)
    nob = data.shape[0]
    for c in range(lo, hi):
        best = 0.0
        for i in range(nbones[c]):
            ax, ay, az = joints[c, i, 0], joints[c, i, 1] + lift, joints[c, i, 2]
            bx, by, bz = joints[c, i + 1, 0], joints[c, i + 1, 1] + lift, joints[c, i + 1, 2]
            lox, hix = min(ax, bx), max(ax, bx)
            loy, hiy = min(ay, by), max(ay, by)
            loz, hiz = min(az, bz), max(az, bz)
            low = loy - SURFACE_EPS
            clear = low > top
            if not clear:
                j0 = min(max(int(math.floor((lox + half) / cell)), 0), R - 1)
                j1 = min(max(int(math.ceil((hix + half) / cell)), 0), R - 1)
                i0 = min(max(int(math.floor((loz + half) / cell)), 0), R - 1)
                i1 = min(max(int(math.ceil((hiz + half) / cell)), 0), R - 1)
                if (i1 - i0 + 1) * (j1 - j0 + 1) <= QUICK_EXIT_VERTICES:
                    clear = True
                    for vi in range(i0, i1 + 1):
                        for vj in range(j0, j1 + 1):
                            if not low > H[vi, vj]:
                                clear = False
            m = _segment_candidates(nob, grid, start, items, ax, az, bx, bz, buf) if nob > NEAR_MIN_OBSTACLES else -1
            if clear:
                for q in range(nob if m < 0 else m):
                    if overlaps_box(data, q if m < 0 else buf[q], lox, hix, loy, hiy, loz, hiz):
                        clear = False
                        break
            if not clear:
                best = max(best, _segment_depth_listed(H, R, size, data, buf, m, ax, ay, az, bx, by, bz, tol))
        out[c] = best


@njit(cache=True, nogil=True, parallel=True)
def _chains_many(joints, nbones, lift, H, top, size, data, grid, start, items, tol, out):
    n = joints.shape[0]
    for b in prange((n + CHAIN_BLOCK - 1) // CHAIN_BLOCK):
        _chains_range(joints, nbones, lift, H, top, size, data, grid, start, items, tol, out, b * CHAIN_BLOCK,
                      min(n, (b + 1) * CHAIN_BLOCK))


@njit(cache=True, nogil=True)
def _chains_serial(joints, nbones, lift, H, top, size, data, grid, start, items, tol, out):
    _chains_range(joints, nbones, lift, H, top, size, data, grid, start, items, tol, out, 0, joints.shape[0])


def chain_penetration(joints, nbones, heights, size, obstacles, lift=0.0, tol=TERRAIN_SEGMENT_TOL) -> np.ndarray:
    """Deepest penetration of any bone of each chain into the ground's solids.

    The same depth as :func:`segment_penetration` over the chain's real bones,
    in one pass over the joints (no per-bone arrays).

    Parameters
    ----------
    joints : (n, k+1, 3) float64
        Chains, root to tip; bones past ``nbones`` are padding and ignored.
    nbones : (n,) int
    heights, size, obstacles : as :func:`signed_distance`.
    lift : float
        Every bone is tested this much higher (m).
    tol : float
        Terrain accuracy, as :func:`segment_penetration`.

    Returns
    -------
    depth : (n,) float64
    """
    J = np.ascontiguousarray(joints, dtype=np.float64)
    nb = np.ascontiguousarray(nbones, dtype=np.int64).reshape(-1)
    if J.ndim != 3 or J.shape[2] != 3 or len(nb) != J.shape[0] or (nb > J.shape[1] - 1).any():
        raise ValueError(f"joints {J.shape} and nbones {nb.shape} do not match")
    H = as_heights(heights)
    po = pack_obstacles(obstacles)
    out = np.empty(J.shape[0])
    fn = _chains_many if J.shape[0] * max(J.shape[1] - 1, 1) >= PARALLEL_MIN else _chains_serial
    fn(J, nb, float(lift), H, float(H.max()), float(size), po.data, po.grid, po.start, po.items, float(tol), out)
    return out


# --------------------------------------------------------------------------
# oriented boxes (spider bodies)


@njit(cache=True, nogil=True)
def _box_line(data, k, B, u, v):
    """Obstacle k's deepest inner depth along the box's line at (u, v), parallel to F."""
    px = B[0] + u * B[3] + v * B[6]
    py = B[1] + u * B[4] + v * B[7]
    pz = B[2] + u * B[5] + v * B[8]
    hx, hy, hz = B[14] * B[9], B[14] * B[10], B[14] * B[11]
    return _obstacle_depth_line(data, k, px - hx, py - hy, pz - hz, px + hx, py + hy, pz + hz)


@njit(cache=True, nogil=True)
def _box_slice(data, k, B, u):
    """Max over v of :func:`_box_line` (and, with ``u`` = nan, over u and v)."""
    g = 0.6180339887498949
    outer = math.isnan(u)
    lo, hi = (-B[12], B[12]) if outer else (-B[13], B[13])
    x1 = hi - g * (hi - lo)
    x2 = lo + g * (hi - lo)
    f1 = _box_slice(data, k, B, x1) if outer else _box_line(data, k, B, u, x1)
    f2 = _box_slice(data, k, B, x2) if outer else _box_line(data, k, B, u, x2)
    for _ in range(GOLDEN_STEPS):
        if f1 < f2:
            lo, x1, f1 = x1, x2, f2
            x2 = lo + g * (hi - lo)
            f2 = _box_slice(data, k, B, x2) if outer else _box_line(data, k, B, u, x2)
        else:
            hi, x2, f2 = x2, x1, f1
            x1 = hi - g * (hi - lo)
            f1 = _box_slice(data, k, B, x1) if outer else _box_line(data, k, B, u, x1)
    if outer:
        return max(f1, f2, _box_slice(data, k, B, lo), _box_slice(data, k, B, hi))
    return max(f1, f2, _box_line(data, k, B, u, lo), _box_line(data, k, B, u, hi))


@njit(cache=True, nogil=True)
def _box_terrain_depth(H, R, size, B, tol):
    """Deepest point of box B under the terrain, within ``tol`` below the exact value.

    Branch-and-bound over sub-boxes: one with centre q and half-diagonal rho
    holds at most D(q) + rho (D = -signed distance is 1-Lipschitz).
    """
    half = 0.5 * size
    cell = size / (R - 1)
    # quick exit: the box's lowest point above every vertex under its xz bounds
    ex = abs(B[12] * B[3]) + abs(B[13] * B[6]) + abs(B[14] * B[9])
    ey = abs(B[12] * B[4]) + abs(B[13] * B[7]) + abs(B[14] * B[10])
    ez = abs(B[12] * B[5]) + abs(B[13] * B[8]) + abs(B[14] * B[11])
    if B[0] - ex > half or B[0] + ex < -half or B[2] - ez > half or B[2] + ez < -half:
        return 0.0
    j0 = min(max(int(math.floor((B[0] - ex + half) / cell)), 0), R - 1)
    j1 = min(max(int(math.ceil((B[0] + ex + half) / cell)), 0), R - 1)
    i0 = min(max(int(math.floor((B[2] - ez + half) / cell)), 0), R - 1)
    i1 = min(max(int(math.ceil((B[2] + ez + half) / cell)), 0), R - 1)
    top = -np.inf
    for i in range(i0, i1 + 1):
        for j in range(j0, j1 + 1):
            top = max(top, H[i, j])
    if B[1] - ey >= top:
        return 0.0
    cap = 256
    S = np.empty((cap, 6))
    S[0, 0], S[0, 1], S[0, 2], S[0, 3], S[0, 4], S[0, 5] = 0.0, 0.0, 0.0, B[12], B[13], B[14]
    n = 1
    best = 0.0
    while n > 0:
        n -= 1
        qu, qv, qw, eu, ev, ew = S[n, 0], S[n, 1], S[n, 2], S[n, 3], S[n, 4], S[n, 5]
        px = B[0] + qu * B[3] + qv * B[6] + qw * B[9]
        py = B[1] + qu * B[4] + qv * B[7] + qw * B[10]
        pz = B[2] + qu * B[5] + qv * B[8] + qw * B[11]
        d, _, _, _ = _sd_terrain(H, R, size, px, py, pz)
        best = max(best, -d)
        if -d + math.sqrt(eu * eu + ev * ev + ew * ew) <= best + tol or n + 2 > cap:
            continue
        # split the longest half-axis
        for c in range(2):
            sg = -1.0 if c == 0 else 1.0
            S[n, 0], S[n, 1], S[n, 2], S[n, 3], S[n, 4], S[n, 5] = qu, qv, qw, eu, ev, ew
            if eu >= ev and eu >= ew:
                S[n, 0], S[n, 3] = qu + sg * 0.5 * eu, 0.5 * eu
            elif ev >= ew:
                S[n, 1], S[n, 4] = qv + sg * 0.5 * ev, 0.5 * ev
            else:
                S[n, 2], S[n, 5] = qw + sg * 0.5 * ew, 0.5 * ew
            n += 1
    return best


@njit(cache=True, nogil=True)
def _box_point_dist(B, px, py, pz):
    """Distance from a point to the oriented box B (0 inside)."""
    dx, dy, dz = px - B[0], py - B[1], pz - B[2]
    e2 = 0.0
    for a in range(3):
        q = dx * B[3 + 3 * a] + dy * B[4 + 3 * a] + dz * B[5 + 3 * a]
        e = max(abs(q) - B[12 + a], 0.0)
        e2 += e * e
    return math.sqrt(e2)


@njit(cache=True, nogil=True)
def _box_depth(H, R, size, data, B, tol):
    best = _box_terrain_depth(H, R, size, B, tol)
    ex = abs(B[12] * B[3]) + abs(B[13] * B[6]) + abs(B[14] * B[9])
    ey = abs(B[12] * B[4]) + abs(B[13] * B[7]) + abs(B[14] * B[10])
    ez = abs(B[12] * B[5]) + abs(B[13] * B[8]) + abs(B[14] * B[11])
    for k in range(data.shape[0]):
        if B[0] + ex <= data[k, MINX] or B[0] - ex >= data[k, MAXX]:
            continue
        if B[1] + ey <= data[k, MINY] or B[1] - ey >= data[k, MAXY]:
            continue
        if B[2] + ez <= data[k, MINZ] or B[2] - ez >= data[k, MAXZ]:
            continue
        if int(data[k, KIND]) == SPHERE:
            best = max(best, data[k, RAD] - _box_point_dist(B, data[k, CX], data[k, CY], data[k, CZ]))
        else:
            best = max(best, _box_slice(data, k, B, np.nan))
    return best


@njit(cache=True, nogil=True, parallel=True)
def _boxes_many(Bs, H, size, data, tol, out):
    R = H.shape[0]
    for r in prange(Bs.shape[0]):
        out[r] = _box_depth(H, R, size, data, Bs[r], tol)


def box_frames(up, forward) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Orthonormal (left, up, forward) axes, each (m, 3), from up and forward vectors.

    ``forward`` is made orthogonal to ``up`` (Gram-Schmidt); ``left = up x forward``.
    """
    U = np.asarray(up, dtype=np.float64).reshape(-1, 3)
    U = U / np.linalg.norm(U, axis=1, keepdims=True)
    F = np.asarray(forward, dtype=np.float64).reshape(-1, 3)
    F = F - np.einsum("ij,ij->i", F, U)[:, None] * U
    F = F / np.linalg.norm(F, axis=1, keepdims=True)
    return np.cross(U, F), U, F


def box_penetration(centers, up, forward, half, heights, size, obstacles, tol=BOX_TERRAIN_TOL) -> np.ndarray:
    """Deepest penetration of each oriented box into the ground's solids.

    Parameters
    ----------
    centers : (m, 3) float64
    up, forward : (m, 3) float64
        The box frame (as the trace's ``up`` and ``forward``); ``left = up x forward``.
    half : (3,) or (m, 3) float64
        Half sizes along (left, up, forward): a spider body is
        ``(width, thickness, length) / 2``.
    heights, size, obstacles : as :func:`signed_distance`.
    tol : float
        Terrain accuracy: within ``tol`` metres below the exact depth.

    Returns
    -------
    depth : (m,) float64
        ``max over the box of max(0, -signed_distance)``: exact for spheres,
        within ~1e-6 m for boxes, ramps and cylinders (nested golden-section
        searches of concave functions, :data:`GOLDEN_STEPS`); for the terrain
        within ``tol`` below the exact value.
    """
    C = as_points(centers)
    L, U, F = box_frames(up, forward)
    m = C.shape[0]
    Hw = np.abs(np.broadcast_to(np.asarray(half, dtype=np.float64), (m, 3)))
    Bs = np.ascontiguousarray(np.concatenate([C, L, U, F, Hw], axis=1))
    H = as_heights(heights)
    po = pack_obstacles(obstacles)
    out = np.empty(m)
    _boxes_many(Bs, H, float(size), po.data, float(tol), out)
    return out


# --------------------------------------------------------------------------
# rays


@njit(cache=True, nogil=True)
def _aabb_ray(data, k, ox, oy, oz, dx, dy, dz, tmax):
    """Whether the ray's [0, tmax] part meets obstacle k's bounding box."""
    t0, t1 = 0.0, tmax
    for o, d, lo, hi in ((ox, dx, data[k, MINX], data[k, MAXX]),
                         (oy, dy, data[k, MINY], data[k, MAXY]),
                         (oz, dz, data[k, MINZ], data[k, MAXZ])):
        if d == 0.0:
            if o < lo or o > hi:
                return False
        else:
            ta, tb = (lo - o) / d, (hi - o) / d
            if ta > tb:
                ta, tb = tb, ta
            t0, t1 = max(t0, ta), min(t1, tb)
            if t0 > t1:
                return False
    return True


@njit(cache=True, nogil=True)
def _ray_solids(H, R, size, data, ox, oy, oz, dx, dy, dz, tmax):
    """Nearest hit of a unit ray in [0, tmax]: ``(t, nx, ny, nz)``, t = inf on a miss."""
    best, nx, ny, nz = np.inf, 0.0, 0.0, 0.0
    half = 0.5 * size
    g, gx, gz = np.inf, 0.0, 0.0
    if abs(ox) <= half and abs(oz) <= half:
        h, gx, gz = tri_height(H, R, size, ox, oz)
        g = oy - h
    if g < -SURFACE_EPS:  # strictly under the surface
        best = 0.0
        _, nx, ny, nz = _sd_terrain(H, R, size, ox, oy, oz)
    else:
        s = 0.0
        if g <= SURFACE_EPS:  # on the surface: a hit at 0 only if the ray goes into the solid
            if dy - gx * dx - gz * dz < 0.0:
                best = 0.0
                inv = 1.0 / math.sqrt(gx * gx + 1.0 + gz * gz)
                nx, ny, nz = -gx * inv, inv, -gz * inv
            else:
                s = 2.0 * SURFACE_EPS  # start just off the surface
        if best > 0.0:
            t, ax, ay, az = ray_terrain(H, R, size, ox + s * dx, oy + s * dy, oz + s * dz, dx, dy, dz, tmax - s)
            if t < np.inf:
                if ax == 0.0 and ay == 0.0 and az == 0.0:  # started in the solid (on a wall)
                    _, ax, ay, az = _sd_terrain(H, R, size, ox, oy, oz)
                best, nx, ny, nz = t + s, ax, ay, az
    for k in range(data.shape[0]):
        if not _aabb_ray(data, k, ox, oy, oz, dx, dy, dz, min(best, tmax)):
            continue
        t0, t1, ax, ay, az = ray_interval(k, data, ox, oy, oz, dx, dy, dz)
        if t0 > t1:
            continue
        if t0 >= 0.0:
            if t0 < best:
                best, nx, ny, nz = t0, ax, ay, az
        elif t1 > SURFACE_EPS and best > 0.0:
            _, nx, ny, nz = _sd_obstacle(data, k, ox, oy, oz)
            best = 0.0
    if best > tmax:
        return np.inf, 0.0, 0.0, 0.0
    return best, nx, ny, nz


@njit(cache=True, nogil=True)
def _rays_one(O, D, r, H, R, size, data, tmax, T, N, hit):
    dx, dy, dz = D[r, 0], D[r, 1], D[r, 2]
    ln = math.sqrt(dx * dx + dy * dy + dz * dz)
    t, a, b, c = np.inf, 0.0, 0.0, 0.0
    if ln > 0.0 and tmax[r] >= 0.0:
        t, a, b, c = _ray_solids(H, R, size, data, O[r, 0], O[r, 1], O[r, 2], dx / ln, dy / ln, dz / ln, tmax[r])
    T[r] = t
    N[r, 0] = a
    N[r, 1] = b
    N[r, 2] = c
    hit[r] = t < np.inf


@njit(cache=True, nogil=True, parallel=True)
def _rays_parallel(O, D, tmax, H, size, data, T, N, hit):
    R = H.shape[0]
    for r in prange(O.shape[0]):
        _rays_one(O, D, r, H, R, size, data, tmax, T, N, hit)


@njit(cache=True, nogil=True)
def _rays_serial(O, D, tmax, H, size, data, T, N, hit):
    R = H.shape[0]
    for r in range(O.shape[0]):
        _rays_one(O, D, r, H, R, size, data, tmax, T, N, hit)


def cast_rays(origins, dirs, max_t, heights, size, obstacles):
    """Cast rays in any direction at the ground's solids, batched.

    Parameters
    ----------
    origins : (n, 3) float64
    dirs : (n, 3) or (3,) float64
        Directions, any length > 0 (``t`` is in metres along the unit direction).
    max_t : float or (n,) float64
        Only hits with ``0 <= t <= max_t`` count.
    heights, size, obstacles : as :func:`signed_distance`.

    Returns
    -------
    t : (n,) float64
        Distance to the nearest hit (inf on a miss).  Exact on each shape
        (the terrain's surface and side walls, every obstacle).  An origin
        inside a solid gives 0.
    normal : (n, 3) float64
        Outward unit normal of the surface hit (the entered face); for an
        origin inside a solid, that solid's nearest-surface normal; zeros on
        a miss.
    hit : (n,) bool
    """
    O = as_points(origins)
    D = as_points(dirs)
    n = O.shape[0]
    if D.shape[0] != n:
        if D.shape[0] != 1:
            raise ValueError(f"origins {O.shape} and dirs {D.shape} differ in length")
        D = np.ascontiguousarray(np.broadcast_to(D, O.shape))
    M = np.ascontiguousarray(np.broadcast_to(np.asarray(max_t, dtype=np.float64), (n,)))
    H = as_heights(heights)
    po = pack_obstacles(obstacles)
    T = np.empty(n)
    N = np.empty((n, 3))
    hit = np.empty(n, dtype=np.bool_)
    fn = _rays_parallel if n >= 256 else _rays_serial
    fn(O, D, M, H, float(size), po.data, T, N, hit)
    return T, N, hit
