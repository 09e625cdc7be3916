"""Rays in any direction at the ground's solids (one rule for an origin inside a solid).

Part of the ground's solid-geometry queries (``systems.solids`` lists them all).

Note: the kernels inline helpers from other modules; their cache folder is
named by a digest of every kernel source (``systems.jit``), so an edit of any
helper recompiles the kernels that use it.
"""

from __future__ import annotations

import math

import numpy as np
from arakne.systems.jit import njit, prange

from arakne.systems.parallel import RAY, twin

from arakne.systems.ground_data import (
    as_heights, as_points, MAXX, MAXY, MAXZ, MINX, MINY, MINZ, pack_obstacles, tri_height,
)
from arakne.systems.ray_primitives import ray_interval, ray_terrain
from arakne.systems.solid_shapes import sd_obstacle, sd_terrain
from arakne.systems.tolerances import SURFACE_EPS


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
        _, nx, ny, nz = sd_terrain(H, R, size, ox, oy, oz)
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
                    _, ax, ay, az = sd_terrain(H, R, size, ox, oy, oz)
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
            _, nx, ny, nz = sd_obstacle(data, k, ox, oy, oz)
            best = 0.0
    if best > tmax:
        return np.inf, 0.0, 0.0, 0.0
    return best, nx, ny, nz


ray_solids = _ray_solids
"""``ray_solids(H, R, size, data, ox, oy, oz, dx, dy, dz, tmax)``: one unit ray of :func:`cast_rays` (for kernels)."""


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


@twin(cost=RAY)
def _rays(O, D, tmax, H, size, data, T, N, hit):
    R = H.shape[0]
    for r in prange(O.shape[0]):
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
    _rays(n, O, D, M, H, float(size), po.data, T, N, hit)
    return T, N, hit
