"""Ray casts against the ground: the heightfield and the obstacle colliders.

Pure kernels (numpy / numba).  One batched call casts all rays.

* :func:`cast_down` -- vertical rays (-y), the feet's ground query.  The
  heightfield is a *floor*: inside the terrain square a ray always hits at the
  exact triangle height ``h(x, z)``, even from below.  An obstacle is hit on
  its upper surface when that surface is at or below the origin (so an
  obstacle that contains the origin, or floats above it, is ignored).  The
  result is the highest of these hits.
* :func:`cast_rays` -- arbitrary rays (mouse picking, the camera): the ground
  solids' ray kernel (:func:`systems.solid_rays.cast_rays`, one rule for an
  origin inside a solid) plus the hit points.

Obstacles are packed (``systems.ground_data.pack_obstacles``) into a flat
record array plus a uniform xz grid (CSR cell lists) so each down ray only
tests the few obstacles whose footprint box covers its cell; packing is cached
on ``ground_data.ground_key``.

Note: the kernels inline helpers from other modules; their cache folder is
named by a digest of every kernel source (``systems.jit``), so an edit of any
helper recompiles the kernels that use it.
"""

from __future__ import annotations

import math
import numpy as np
from arakne.systems.jit import njit, prange

from arakne.systems.ground_data import (
    BOX, CX, CY, CZ, COS, HX, HY, HZ, KIND, RAD, RAMP, SIN, SPHERE, PackedObstacles, as_heights,
    as_points, pack_obstacles, tri_height,
)
from arakne.systems.parallel import ROW, twin

__all__ = ["cast_down", "cast_rays", "down_one", "pack_obstacles", "PackedObstacles"]  # packing re-exported from ground_data

# --------------------------------------------------------------------------
# down rays


@njit(cache=True, nogil=True)
def down_one(ox, oy, oz, H, R, size, data, grid, start, items):
    """One ray of :func:`cast_down` (for other modules' kernels): ``(y, hit, nx, ny, nz)``."""
    best = -np.inf
    nx_, ny_, nz_ = 0.0, 1.0, 0.0
    half = 0.5 * size
    if ox >= -half and ox <= half and oz >= -half and oz <= half:
        h, gx, gz = tri_height(H, R, size, ox, oz)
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
            kind = int(data[k, KIND])
            dx = ox - data[k, CX]
            dz = oz - data[k, CZ]
            cy = data[k, CY]
            if kind <= RAMP:
                co = data[k, COS]
                si = data[k, SIN]
                xl = dx * co - dz * si
                zl = dx * si + dz * co
                hx = data[k, HX]
                hz = data[k, HZ]
                if abs(xl) <= hx and abs(zl) <= hz:
                    hy = data[k, HY]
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
                r = data[k, RAD]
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
                        top = cy + data[k, HY]
                        if top <= oy and top > best:
                            best = top
                            nx_, ny_, nz_ = 0.0, 1.0, 0.0
    if best == -np.inf:
        return oy, False, 0.0, 1.0, 0.0
    return best, True, nx_, ny_, nz_


@twin(cost=ROW)
def _down(O, H, size, data, grid, start, items, P, hit, N):
    R = H.shape[0]
    for r in prange(O.shape[0]):
        y, h, a, b, c = down_one(O[r, 0], O[r, 1], O[r, 2], H, R, size, data, grid, start, items)
        P[r, 0] = O[r, 0]
        P[r, 1] = y
        P[r, 2] = O[r, 2]
        hit[r] = h
        N[r, 0] = a
        N[r, 1] = b
        N[r, 2] = c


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
    O = as_points(origins)
    H = as_heights(heights)
    po = pack_obstacles(obstacles)
    n = O.shape[0]
    P = np.empty((n, 3))
    hit = np.empty(n, dtype=np.bool_)
    N = np.empty((n, 3))
    _down(n, O, H, float(size), po.data, po.grid, po.start, po.items, P, hit, N)
    return P, hit, N


# --------------------------------------------------------------------------
# arbitrary rays


def cast_rays(origins, directions, heights, size, obstacles, max_dist=1e9):
    """Cast arbitrary rays (e.g. camera picking rays) at the ground, batched.

    :func:`systems.solid_rays.cast_rays` (the one ray kernel) with the hit
    points.  ``directions`` (n,3) need not be unit length: ``t`` is the
    distance in metres along the normalised direction, and only hits with
    ``0 <= t <= max_dist`` count.  The terrain is solid under its surface
    inside its square (a ray entering the square from the side below the
    border hits the side); obstacles are exact solids.  An origin inside a
    solid hits at t = 0 (on a surface: only if the ray goes into the solid).

    Returns ``(t (n,), hit (n,) bool, points (n,3))``; a miss has
    ``t = inf``, ``hit False`` and point = origin.
    """
    from arakne.systems.solid_rays import cast_rays as solid_rays

    O = as_points(origins)
    D = as_points(directions)
    if D.shape[0] != O.shape[0]:
        if D.shape[0] == 1:
            D = np.ascontiguousarray(np.broadcast_to(D, O.shape))
        else:
            raise ValueError(f"origins {O.shape} and directions {D.shape} differ in length")
    T, _, hit = solid_rays(O, D, float(max_dist), heights, size, obstacles)
    ln = np.sqrt(D[:, 0] * D[:, 0] + D[:, 1] * D[:, 1] + D[:, 2] * D[:, 2])
    s = np.where(hit, T, 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        P = O + s[:, None] * np.where(hit[:, None], D / np.where(ln > 0.0, ln, 1.0)[:, None], 0.0)
    return T, hit, P
