"""Ray casts against the ground: the heightfield and the obstacle colliders.

Pure kernels (numpy / numba).  One batched call casts all rays.

* :func:`cast_down` -- vertical rays (-y), the feet's ground query.  The
  heightfield is a *floor*: inside the terrain square a ray always hits at the
  exact triangle height ``h(x, z)``, even from below.  An obstacle is hit on
  its upper surface when that surface is at or below the origin (so an
  obstacle that contains the origin, or floats above it, is ignored).  The
  result is the highest of these hits.
* :func:`cast_rays` -- arbitrary rays (mouse picking): exact analytic hits on
  the obstacles, an exact cell walk (2D DDA) over the heightfield triangles.

Obstacles are packed once per content into a flat record array plus a uniform
xz grid (CSR cell lists) so each down ray only tests the few obstacles whose
footprint box covers its cell.  Packing is cached on the array contents.

Note: the kernels are numba ``cache=True`` and inline ``_tri_height`` from
``systems.terrain_gen``; numba only invalidates a cache when the function's
*own* file changes, so after editing that helper touch this file and
``systems/collide.py`` too (or delete ``systems/__pycache__/*.nbi``).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit, prange

from arakne.systems.terrain_gen import _as_heights, _tri_height

__all__ = ["cast_down", "cast_rays", "pack_obstacles", "PackedObstacles", "warmup"]

BOX, RAMP, SPHERE, CYLINDER = 0, 1, 2, 3
# record columns
_K, _CX, _CY, _CZ, _HX, _HY, _HZ, _C, _S, _R, _MINX, _MAXX, _MINZ, _MAXZ, _MINY, _MAXY = range(16)
_W = 16

PARALLEL_MIN = 2048  # below this many rays/boxes the serial kernel is used (no thread start-up)


class PackedObstacles(NamedTuple):
    """Obstacles as one (N, 16) float64 record array plus an xz grid.

    data columns: kind (0 box, 1 ramp, 2 sphere, 3 cylinder), cx, cy, cz,
    hx, hy, hz (sphere: r, r, r; cylinder: r, half_height, r), cos yaw,
    sin yaw, radius, minx, maxx, minz, maxz, miny, maxy (world AABB).
    grid: [x0, z0, cell_x, cell_z, nx, nz]; cell (i=z, j=x) holds
    items[start[i*nx+j] : start[i*nx+j+1]].
    """

    data: np.ndarray
    grid: np.ndarray
    start: np.ndarray
    items: np.ndarray


# --------------------------------------------------------------------------
# packing


def _rows(a, w) -> np.ndarray:
    a = np.asarray(a, dtype=np.float64)
    return a.reshape(-1, w) if a.size else np.zeros((0, w))


@njit(cache=True)
def _cell_range(data, k, x0, z0, cwx, cwz, nx, nz):
    eps = 1e-9
    j0 = max(int(math.floor((data[k, _MINX] - eps - x0) / cwx)), 0)
    j1 = min(int(math.floor((data[k, _MAXX] + eps - x0) / cwx)), nx - 1)
    i0 = max(int(math.floor((data[k, _MINZ] - eps - z0) / cwz)), 0)
    i1 = min(int(math.floor((data[k, _MAXZ] + eps - z0) / cwz)), nz - 1)
    return i0, i1, j0, j1


@njit(cache=True)
def _build_grid(data, x0, z0, cwx, cwz, nx, nz):
    n = data.shape[0]
    start = np.zeros(nx * nz + 1, dtype=np.int64)
    for k in range(n):
        i0, i1, j0, j1 = _cell_range(data, k, x0, z0, cwx, cwz, nx, nz)
        for i in range(i0, i1 + 1):
            for j in range(j0, j1 + 1):
                start[i * nx + j + 1] += 1
    for c in range(nx * nz):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    items = np.empty(start[nx * nz], dtype=np.int64)
    for k in range(n):
        i0, i1, j0, j1 = _cell_range(data, k, x0, z0, cwx, cwz, nx, nz)
        for i in range(i0, i1 + 1):
            for j in range(j0, j1 + 1):
                c = i * nx + j
                items[fill[c]] = k
                fill[c] += 1
    return start, items


def _pack_uncached(boxes, ramps, spheres, cylinders) -> PackedObstacles:
    parts = []
    for kind, a in ((BOX, boxes), (RAMP, ramps)):
        if len(a):
            d = np.zeros((len(a), _W))
            d[:, _K] = kind
            d[:, _CX:_CZ + 1] = a[:, 0:3]
            d[:, _HX:_HZ + 1] = np.abs(a[:, 3:6])
            c, s = np.cos(a[:, 6]), np.sin(a[:, 6])
            d[:, _C], d[:, _S] = c, s
            ex = d[:, _HX] * np.abs(c) + d[:, _HZ] * np.abs(s)
            ez = d[:, _HX] * np.abs(s) + d[:, _HZ] * np.abs(c)
            d[:, _MINX], d[:, _MAXX] = d[:, _CX] - ex, d[:, _CX] + ex
            d[:, _MINZ], d[:, _MAXZ] = d[:, _CZ] - ez, d[:, _CZ] + ez
            d[:, _MINY], d[:, _MAXY] = d[:, _CY] - d[:, _HY], d[:, _CY] + d[:, _HY]
            parts.append(d)
    if len(spheres):
        d = np.zeros((len(spheres), _W))
        d[:, _K] = SPHERE
        d[:, _CX:_CZ + 1] = spheres[:, 0:3]
        r = np.abs(spheres[:, 3])
        d[:, _HX] = d[:, _HY] = d[:, _HZ] = d[:, _R] = r
        d[:, _C] = 1.0
        parts.append(d)
    if len(cylinders):
        d = np.zeros((len(cylinders), _W))
        d[:, _K] = CYLINDER
        d[:, _CX:_CZ + 1] = cylinders[:, 0:3]
        r = np.abs(cylinders[:, 3])
        d[:, _HX] = d[:, _HZ] = d[:, _R] = r
        d[:, _HY] = np.abs(cylinders[:, 4])
        d[:, _C] = 1.0
        parts.append(d)
    for d in parts:
        if d[0, _K] >= SPHERE:
            d[:, _MINX], d[:, _MAXX] = d[:, _CX] - d[:, _HX], d[:, _CX] + d[:, _HX]
            d[:, _MINZ], d[:, _MAXZ] = d[:, _CZ] - d[:, _HZ], d[:, _CZ] + d[:, _HZ]
            d[:, _MINY], d[:, _MAXY] = d[:, _CY] - d[:, _HY], d[:, _CY] + d[:, _HY]
    data = np.ascontiguousarray(np.concatenate(parts)) if parts else np.zeros((0, _W))
    n = len(data)
    if n == 0:
        return PackedObstacles(data, np.array([0.0, 0.0, 1.0, 1.0, 0.0, 0.0]), np.zeros(1, np.int64), np.zeros(0, np.int64))
    x0, x1 = data[:, _MINX].min(), data[:, _MAXX].max()
    z0, z1 = data[:, _MINZ].min(), data[:, _MAXZ].max()
    pad = 1e-6 * (1.0 + max(abs(x0), abs(x1), abs(z0), abs(z1)))
    x0, x1, z0, z1 = x0 - pad, x1 + pad, z0 - pad, z1 + pad
    w, dpt = x1 - x0, z1 - z0
    cs = math.sqrt(w * dpt / (4.0 * n))  # about 4 cells per obstacle
    nx = int(min(256, max(1, math.ceil(w / cs))))
    nz = int(min(256, max(1, math.ceil(dpt / cs))))
    cwx, cwz = w / nx, dpt / nz
    start, items = _build_grid(data, x0, z0, cwx, cwz, nx, nz)
    grid = np.array([x0, z0, cwx, cwz, float(nx), float(nz)])
    return PackedObstacles(data, grid, start, items)


_CACHE: dict = {}


def pack_obstacles(obstacles) -> PackedObstacles:
    """Pack a :class:`components.Obstacles` (or None) for the kernels; cached on content."""
    if isinstance(obstacles, PackedObstacles):
        return obstacles
    if obstacles is None:
        arrs = (np.zeros((0, 7)), np.zeros((0, 7)), np.zeros((0, 4)), np.zeros((0, 5)))
    else:
        arrs = (
            _rows(obstacles.boxes, 7),
            _rows(obstacles.ramps, 7),
            _rows(obstacles.spheres, 4),
            _rows(obstacles.cylinders, 5),
        )
    key = tuple((a.shape, a.tobytes()) for a in arrs)
    hit = _CACHE.get(key)
    if hit is not None:
        return hit
    packed = _pack_uncached(*arrs)
    if len(_CACHE) >= 16:
        _CACHE.pop(next(iter(_CACHE)))
    _CACHE[key] = packed
    return packed


# --------------------------------------------------------------------------
# down rays


@njit(cache=True, nogil=True)
def _down_one(ox, oy, oz, H, R, size, data, grid, start, items):
    best = -np.inf
    nx_, ny_, nz_ = 0.0, 1.0, 0.0
    half = 0.5 * size
    if ox >= -half and ox <= half and oz >= -half and oz <= half:
        h, gx, gz = _tri_height(H, R, size, ox, oz)
        best = h
        inv = 1.0 / math.sqrt(gx * gx + 1.0 + gz * gz)
        nx_, ny_, nz_ = -gx * inv, inv, -gz * inv
    gnx = int(grid[4])
    gnz = int(grid[5])
    fj = (ox - grid[0]) / grid[2]
    fi = (oz - grid[1]) / grid[3]
    if fj >= 0.0 and fi >= 0.0 and fj <= gnx and fi <= gnz:
        j = min(int(fj), gnx - 1)
        i = min(int(fi), gnz - 1)
        c = i * gnx + j
        for q in range(start[c], start[c + 1]):
            k = items[q]
            kind = int(data[k, _K])
            dx = ox - data[k, _CX]
            dz = oz - data[k, _CZ]
            cy = data[k, _CY]
            if kind <= RAMP:
                co = data[k, _C]
                si = data[k, _S]
                xl = dx * co - dz * si
                zl = dx * si + dz * co
                hx = data[k, _HX]
                hz = data[k, _HZ]
                if abs(xl) <= hx and abs(zl) <= hz:
                    hy = data[k, _HY]
                    if kind == BOX:
                        top = cy + hy
                        if top <= oy and top > best:
                            best = top
                            nx_, ny_, nz_ = 0.0, 1.0, 0.0
                    else:
                        kk = hy / hz if hz > 0.0 else 0.0
                        top = cy - hy + (zl + hz) * kk
                        if top <= oy and top > best:
                            best = top
                            inv = 1.0 / math.sqrt(1.0 + kk * kk)
                            nx_, ny_, nz_ = -kk * si * inv, inv, -kk * co * inv
            else:
                r = data[k, _R]
                d2 = dx * dx + dz * dz
                if d2 <= r * r:
                    if kind == SPHERE:
                        dy = math.sqrt(r * r - d2)
                        top = cy + dy
                        if top <= oy and top > best:
                            best = top
                            if r > 0.0:
                                nx_, ny_, nz_ = dx / r, dy / r, dz / r
                            else:
                                nx_, ny_, nz_ = 0.0, 1.0, 0.0
                    else:
                        top = cy + data[k, _HY]
                        if top <= oy and top > best:
                            best = top
                            nx_, ny_, nz_ = 0.0, 1.0, 0.0
    if best == -np.inf:
        return oy, False, 0.0, 1.0, 0.0
    return best, True, nx_, ny_, nz_


@njit(cache=True, nogil=True)
def _down_serial(O, H, size, data, grid, start, items, P, hit, N):
    R = H.shape[0]
    for r in range(O.shape[0]):
        y, h, a, b, c = _down_one(O[r, 0], O[r, 1], O[r, 2], H, R, size, data, grid, start, items)
        P[r, 0] = O[r, 0]
        P[r, 1] = y
        P[r, 2] = O[r, 2]
        hit[r] = h
        N[r, 0] = a
        N[r, 1] = b
        N[r, 2] = c


@njit(cache=True, nogil=True, parallel=True)
def _down_parallel(O, H, size, data, grid, start, items, P, hit, N):
    R = H.shape[0]
    for r in prange(O.shape[0]):
        y, h, a, b, c = _down_one(O[r, 0], O[r, 1], O[r, 2], H, R, size, data, grid, start, items)
        P[r, 0] = O[r, 0]
        P[r, 1] = y
        P[r, 2] = O[r, 2]
        hit[r] = h
        N[r, 0] = a
        N[r, 1] = b
        N[r, 2] = c


def _origins(origins) -> np.ndarray:
    O = np.ascontiguousarray(origins, dtype=np.float64)
    if O.ndim == 1:
        O = O.reshape(1, -1)
    if O.ndim != 2 or O.shape[1] != 3:
        raise ValueError(f"origins must be (n, 3) (got shape {np.shape(origins)})")
    return O


def cast_down(origins, heights, size, obstacles):
    """Cast vertical rays (pointing -y) from all ``origins`` at once.

    Parameters: ``origins`` (n,3); ``heights`` (R,R) heightfield spanning
    ``[-size/2, size/2]^2``; ``obstacles`` a :class:`components.Obstacles`
    (or None, or a :class:`PackedObstacles`).

    Returns ``(points (n,3), hit (n,) bool, normals (n,3))``: the hit point
    is ``(x, y_hit, z)`` with ``y_hit = max(terrain h(x,z) if inside the
    square, upper surfaces of obstacles at or below the origin)``; the normal
    is the unit surface normal there (terrain triangle normal, box / cylinder
    top +y, ramp slope normal, sphere radial).  A miss (outside the square
    and no obstacle below) gives ``hit False``, point = origin, normal +y.
    """
    O = _origins(origins)
    H = _as_heights(heights)
    po = pack_obstacles(obstacles)
    n = O.shape[0]
    P = np.empty((n, 3))
    hit = np.empty(n, dtype=np.bool_)
    N = np.empty((n, 3))
    fn = _down_parallel if n >= PARALLEL_MIN else _down_serial
    fn(O, H, float(size), po.data, po.grid, po.start, po.items, P, hit, N)
    return P, hit, N


# --------------------------------------------------------------------------
# arbitrary rays


@njit(cache=True, nogil=True)
def _slab(o, d, half, t0, t1):
    """Clip [t0, t1] to where a ray's coordinate o + t*d lies in [-half, half] (t0 > t1: never)."""
    if abs(d) < 1e-300:
        if o < -half or o > half:
            return np.inf, -np.inf
        return t0, t1
    ta = (-half - o) / d
    tb = (half - o) / d
    if ta > tb:
        ta, tb = tb, ta
    return max(t0, ta), min(t1, tb)


@njit(cache=True, nogil=True)
def _ray_interval(k, data, ox, oy, oz, dx, dy, dz):
    """Where a unit ray's line is inside obstacle k: ``(t0, t1, nx, ny, nz)``.

    ``[t0, t1]`` is the parameter interval inside the solid (``t0 > t1``: the
    line misses it; ``t0`` may be negative when the origin is inside) and
    ``(nx, ny, nz)`` the outward unit normal of the face entered at ``t0``.
    """
    kind = int(data[k, _K])
    px = ox - data[k, _CX]
    py = oy - data[k, _CY]
    pz = oz - data[k, _CZ]
    t0 = -np.inf
    t1 = np.inf
    if kind == SPHERE:
        r = data[k, _R]
        b = px * dx + py * dy + pz * dz
        c = px * px + py * py + pz * pz - r * r
        disc = b * b - c
        if disc < 0.0:
            return np.inf, -np.inf, 0.0, 1.0, 0.0
        sq = math.sqrt(disc)
        t0 = -b - sq
        if r > 0.0:
            return t0, -b + sq, (px + t0 * dx) / r, (py + t0 * dy) / r, (pz + t0 * dz) / r
        return t0, -b + sq, 0.0, 1.0, 0.0
    nx, ny, nz = 0.0, 1.0, 0.0
    if kind == CYLINDER:
        r = data[k, _R]
        hh = data[k, _HY]
        ta, tb = _slab(py, dy, hh, t0, t1)
        if ta > tb:
            return np.inf, -np.inf, nx, ny, nz
        t0, t1 = ta, tb
        ny = -1.0 if dy > 0.0 else 1.0
        a = dx * dx + dz * dz
        c = px * px + pz * pz - r * r
        if a < 1e-300:
            if c > 0.0:
                return np.inf, -np.inf, nx, ny, nz
        else:
            b = px * dx + pz * dz
            disc = b * b - a * c
            if disc < 0.0:
                return np.inf, -np.inf, nx, ny, nz
            sq = math.sqrt(disc)
            ta = (-b - sq) / a
            if ta > t0:
                t0 = ta
                if r > 0.0:
                    nx, ny, nz = (px + ta * dx) / r, 0.0, (pz + ta * dz) / r
            t1 = min(t1, (-b + sq) / a)
        return t0, t1, nx, ny, nz
    # box / ramp in the local frame (yaw only): x, y, z slabs, then the ramp's slope
    co = data[k, _C]
    si = data[k, _S]
    lx = px * co - pz * si
    lz = px * si + pz * co
    ldx = dx * co - dz * si
    ldz = dx * si + dz * co
    lnx, lny, lnz = 0.0, 1.0, 0.0
    for ax in range(3):
        if ax == 0:
            o, d, h = lx, ldx, data[k, _HX]
        elif ax == 1:
            o, d, h = py, dy, data[k, _HY]
        else:
            o, d, h = lz, ldz, data[k, _HZ]
        ta, tb = _slab(o, d, h, t0, t1)
        if ta > tb:
            return np.inf, -np.inf, nx, ny, nz
        if ta > t0:
            sgn = -1.0 if d > 0.0 else 1.0
            lnx, lny, lnz = (sgn, 0.0, 0.0) if ax == 0 else ((0.0, sgn, 0.0) if ax == 1 else (0.0, 0.0, sgn))
        t0, t1 = ta, tb
    if kind == RAMP:
        # slope half-space y - kk*z <= 0 (the plane passes through the centre)
        hy = data[k, _HY]
        hz = data[k, _HZ]
        kk = hy / hz if hz > 0.0 else 0.0
        num = -(py - kk * lz)
        den = dy - kk * ldz
        if abs(den) < 1e-300:
            if num < 0.0:
                return np.inf, -np.inf, nx, ny, nz
        else:
            t = num / den
            if den < 0.0:
                if t > t0:
                    t0 = t
                    inv = 1.0 / math.sqrt(1.0 + kk * kk)
                    lnx, lny, lnz = 0.0, inv, -kk * inv
            else:
                t1 = min(t1, t)
    # local -> world (x' = x cos + z sin, z' = -x sin + z cos)
    return t0, t1, lnx * co + lnz * si, lny, -lnx * si + lnz * co


@njit(cache=True, nogil=True)
def _ray_obstacle(k, data, ox, oy, oz, dx, dy, dz):
    """Entry distance of a unit ray into obstacle k (inf: miss or origin inside)."""
    t0, t1, _, _, _ = _ray_interval(k, data, ox, oy, oz, dx, dy, dz)
    if t0 < 0.0 or t0 > t1:
        return np.inf
    return t0


@njit(cache=True, nogil=True)
def _g(H, R, size, ox, oy, oz, dx, dy, dz, t):
    half = 0.5 * size
    x = min(max(ox + t * dx, -half), half)
    z = min(max(oz + t * dz, -half), half)
    h, _, _ = _tri_height(H, R, size, x, z)
    return oy + t * dy - h


@njit(cache=True, nogil=True)
def _grid_step(o, d, k, half, cell):
    """Grid walk along one axis from cell k: (step, t of the next line, t between lines)."""
    if d > 0.0:
        return 1, (-half + (k + 1) * cell - o) / d, cell / d
    if d < 0.0:
        return -1, (-half + k * cell - o) / d, -cell / d
    return 0, np.inf, np.inf


@njit(cache=True, nogil=True)
def _piece_normal(H, R, size, ox, oz, dx, dz, ta, tb):
    """Upward unit normal of the triangle under the ray between t = ta and tb (one triangle)."""
    half = 0.5 * size
    tm = 0.5 * (ta + tb)
    x = min(max(ox + tm * dx, -half), half)
    z = min(max(oz + tm * dz, -half), half)
    _, gx, gz = _tri_height(H, R, size, x, z)
    inv = 1.0 / math.sqrt(gx * gx + 1.0 + gz * gz)
    return -gx * inv, inv, -gz * inv


@njit(cache=True, nogil=True)
def _ray_terrain(H, R, size, ox, oy, oz, dx, dy, dz, tmax):
    """First t in [0, tmax] where a unit ray meets the solid under the surface.

    Returns ``(t, nx, ny, nz)``: ``t = inf`` when it never does; the normal is
    the hit triangle's (upward) or the side wall's outward one, and (0, 0, 0)
    when the origin itself is in the solid (t = 0).
    """
    half = 0.5 * size
    cell = size / (R - 1)
    tx0, tx1 = _slab(ox, dx, half, 0.0, tmax)
    t0, t1 = _slab(oz, dz, half, tx0, tx1)
    if t0 > t1:
        return np.inf, 0.0, 0.0, 0.0
    ga = _g(H, R, size, ox, oy, oz, dx, dy, dz, t0)
    if ga <= 0.0:
        if t0 <= 0.0:
            return t0, 0.0, 0.0, 0.0
        if tx0 >= t0:  # entered through a wall x = +-half
            return t0, (-1.0 if dx > 0.0 else 1.0), 0.0, 0.0
        return t0, 0.0, 0.0, (-1.0 if dz > 0.0 else 1.0)
    px = min(max(ox + t0 * dx, -half), half)
    pz = min(max(oz + t0 * dz, -half), half)
    j = min(max(int(math.floor((px + half) / cell)), 0), R - 2)
    i = min(max(int(math.floor((pz + half) / cell)), 0), R - 2)
    # next grid line crossings
    sj, tnx, tdx = _grid_step(ox, dx, j, half, cell)
    si, tnz, tdz = _grid_step(oz, dz, i, half, cell)
    ta = t0
    wd = (dx - dz) / cell
    w0 = (ox - oz) / cell
    for _ in range(4 * R + 8):
        tb = min(tnx, tnz, t1)
        if tb < ta:
            tb = ta
        # diagonal u == v of this cell: (x - x_j) - (z - z_i) == 0
        if wd != 0.0:
            td = ((j - i) - w0) / wd
            if td > ta and td < tb:
                gd = _g(H, R, size, ox, oy, oz, dx, dy, dz, td)
                if gd <= 0.0:
                    nx, ny, nz = _piece_normal(H, R, size, ox, oz, dx, dz, ta, td)
                    return ta + (td - ta) * ga / (ga - gd), nx, ny, nz
                ta = td
                ga = gd
        gb = _g(H, R, size, ox, oy, oz, dx, dy, dz, tb)
        if gb <= 0.0:
            nx, ny, nz = _piece_normal(H, R, size, ox, oz, dx, dz, ta, tb)
            return ta + (tb - ta) * ga / (ga - gb), nx, ny, nz
        ta = tb
        ga = gb
        if tb >= t1:
            return np.inf, 0.0, 0.0, 0.0
        if tnx <= tnz:
            j += sj
            tnx += tdx
            if j < 0 or j > R - 2:
                return np.inf, 0.0, 0.0, 0.0
        else:
            i += si
            tnz += tdz
            if i < 0 or i > R - 2:
                return np.inf, 0.0, 0.0, 0.0
    return np.inf, 0.0, 0.0, 0.0


@njit(cache=True, nogil=True)
def _ray_one(O, D, r, H, R, size, data, tmax):
    ox, oy, oz = O[r, 0], O[r, 1], O[r, 2]
    dx, dy, dz = D[r, 0], D[r, 1], D[r, 2]
    ln = math.sqrt(dx * dx + dy * dy + dz * dz)
    if not (ln > 0.0) or not (tmax >= 0.0):
        return np.inf, 0.0, 0.0, 0.0
    dx /= ln
    dy /= ln
    dz /= ln
    best, _, _, _ = _ray_terrain(H, R, size, ox, oy, oz, dx, dy, dz, tmax)
    for k in range(data.shape[0]):
        t = _ray_obstacle(k, data, ox, oy, oz, dx, dy, dz)
        if t < best:
            best = t
    if best > tmax:
        best = np.inf
    return best, dx, dy, dz


@njit(cache=True, nogil=True)
def _ray_write(O, D, r, H, R, size, data, tmax, T, hit, P):
    """Cast ray r and store its distance, hit flag and point (origin on a miss)."""
    t, dx, dy, dz = _ray_one(O, D, r, H, R, size, data, tmax)
    T[r] = t
    found = t < np.inf
    hit[r] = found
    s = t if found else 0.0
    P[r, 0] = O[r, 0] + s * dx
    P[r, 1] = O[r, 1] + s * dy
    P[r, 2] = O[r, 2] + s * dz


@njit(cache=True, nogil=True, parallel=True)
def _rays_parallel(O, D, H, size, data, tmax, T, hit, P):
    R = H.shape[0]
    for r in prange(O.shape[0]):
        _ray_write(O, D, r, H, R, size, data, tmax, T, hit, P)


@njit(cache=True, nogil=True)
def _rays_serial(O, D, H, size, data, tmax, T, hit, P):
    R = H.shape[0]
    for r in range(O.shape[0]):
        _ray_write(O, D, r, H, R, size, data, tmax, T, hit, P)


def cast_rays(origins, directions, heights, size, obstacles, max_dist=1e9):
    """Cast arbitrary rays (e.g. camera picking rays) at the ground, batched.

    ``directions`` (n,3) need not be unit length: ``t`` is the distance in
    metres along the normalised direction, and only hits with
    ``0 <= t <= max_dist`` count.  The terrain is solid under its surface
    inside its square (a ray starting under it hits at t = 0; a ray entering
    the square from the side below the border hits the side).  Obstacles are
    exact solids; one that contains the origin is ignored.

    Returns ``(t (n,), hit (n,) bool, points (n,3))``; a miss has
    ``t = inf``, ``hit False`` and point = origin.
    """
    O = _origins(origins)
    D = _origins(directions)
    if D.shape[0] != O.shape[0]:
        if D.shape[0] == 1:
            D = np.ascontiguousarray(np.broadcast_to(D, O.shape))
        else:
            raise ValueError(f"origins {O.shape} and directions {D.shape} differ in length")
    H = _as_heights(heights)
    po = pack_obstacles(obstacles)
    n = O.shape[0]
    T = np.empty(n)
    hit = np.empty(n, dtype=np.bool_)
    P = np.empty((n, 3))
    fn = _rays_parallel if n >= 256 else _rays_serial
    fn(O, D, H, float(size), po.data, float(max_dist), T, hit, P)
    return T, hit, P


def sample_obstacles():
    """One obstacle of each shape, for warming the kernels up."""
    from arakne.components.ground import Obstacles

    return Obstacles(
        boxes=np.array([[0.0, 0.5, 0.0, 0.5, 0.5, 0.5, 0.3]]),
        ramps=np.array([[1.0, 0.5, 0.0, 0.5, 0.5, 0.5, 0.0]]),
        spheres=np.array([[2.0, 0.5, 0.0, 0.5]]),
        cylinders=np.array([[3.0, 0.5, 0.0, 0.5, 0.5]]),
    )


def warmup() -> None:
    """Load (or compile) the ray kernels."""
    ob = sample_obstacles()
    h = np.zeros((3, 3))
    for n in (1, PARALLEL_MIN):
        o = np.zeros((n, 3))
        o[:, 1] = 2.0
        cast_down(o, h, 4.0, ob)
    d = np.zeros((1, 3))
    d[:, 1] = -1.0
    cast_rays(np.array([[0.0, 2.0, 0.0]]), d, h, 4.0, ob, 10.0)
    cast_rays(np.zeros((256, 3)) + [0, 2, 0], np.zeros((256, 3)) + [0, -1, 0], h, 4.0, ob, 10.0)
