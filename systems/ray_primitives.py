"""Per-ray primitives shared by the ray kernels (``raycast``, ``solids``).

Pure numba functions on one unit ray ``o + t d``:

* :func:`ray_interval` -- the parameter interval inside one packed obstacle
  and the outward normal of the face it enters;
* :func:`ray_terrain` -- the first entry into the terrain solid (an exact
  walk over the heightfield cells and their diagonals) with its normal.
"""

from __future__ import annotations

import math

import numpy as np
from arakne.systems.jit import njit

from arakne.systems.ground_data import (
    CX, CY, CZ, COS, CYLINDER, HX, HY, HZ, KIND, RAD, RAMP, SIN, SPHERE, tri_height,
)

__all__ = ["ray_gap", "ray_interval", "ray_terrain"]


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
def ray_interval(k, data, ox, oy, oz, dx, dy, dz):
    """Where a unit ray's line is inside obstacle k: ``(t0, t1, nx, ny, nz)``.

    ``[t0, t1]`` is the parameter interval inside the solid (``t0 > t1``: the
    line misses it; ``t0`` may be negative when the origin is inside) and
    ``(nx, ny, nz)`` the outward unit normal of the face entered at ``t0``.
    """
    kind = int(data[k, KIND])
    px = ox - data[k, CX]
    py = oy - data[k, CY]
    pz = oz - data[k, CZ]
    t0 = -np.inf
    t1 = np.inf
    if kind == SPHERE:
        r = data[k, RAD]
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
        r = data[k, RAD]
        hh = data[k, HY]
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
    co = data[k, COS]
    si = data[k, SIN]
    lx = px * co - pz * si
    lz = px * si + pz * co
    ldx = dx * co - dz * si
    ldz = dx * si + dz * co
    lnx, lny, lnz = 0.0, 1.0, 0.0
    for ax in range(3):
        if ax == 0:
            o, d, h = lx, ldx, data[k, HX]
        elif ax == 1:
            o, d, h = py, dy, data[k, HY]
        else:
            o, d, h = lz, ldz, data[k, HZ]
        ta, tb = _slab(o, d, h, t0, t1)
        if ta > tb:
            return np.inf, -np.inf, nx, ny, nz
        if ta > t0:
            sgn = -1.0 if d > 0.0 else 1.0
            lnx, lny, lnz = (sgn, 0.0, 0.0) if ax == 0 else ((0.0, sgn, 0.0) if ax == 1 else (0.0, 0.0, sgn))
        t0, t1 = ta, tb
    if kind == RAMP:
        # slope half-space y - kk*z <= 0 (the plane passes through the centre)
        hy = data[k, HY]
        hz = data[k, HZ]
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
def ray_gap(H, R, size, ox, oy, oz, dx, dy, dz, t):
    """Height of the ray point at t above the surface (under the clamped point; < 0: below it)."""
    half = 0.5 * size
    x = min(max(ox + t * dx, -half), half)
    z = min(max(oz + t * dz, -half), half)
    h, _, _ = tri_height(H, R, size, x, z)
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
    _, gx, gz = tri_height(H, R, size, x, z)
    inv = 1.0 / math.sqrt(gx * gx + 1.0 + gz * gz)
    return -gx * inv, inv, -gz * inv


@njit(cache=True, nogil=True)
def _crossing(H, R, size, ox, oz, dx, dz, ta, tb, ga, gb):
    """Where the gap falls from ga > 0 to gb <= 0 on one triangle's piece [ta, tb], and its normal."""
    nx, ny, nz = _piece_normal(H, R, size, ox, oz, dx, dz, ta, tb)
    return ta + (tb - ta) * ga / (ga - gb), nx, ny, nz


@njit(cache=True, nogil=True)
def ray_terrain(H, R, size, ox, oy, oz, dx, dy, dz, tmax):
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
    ga = ray_gap(H, R, size, ox, oy, oz, dx, dy, dz, t0)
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
                gd = ray_gap(H, R, size, ox, oy, oz, dx, dy, dz, td)
                if gd <= 0.0:
                    return _crossing(H, R, size, ox, oz, dx, dz, ta, td, ga, gd)
                ta = td
                ga = gd
        gb = ray_gap(H, R, size, ox, oy, oz, dx, dy, dz, tb)
        if gb <= 0.0:
            return _crossing(H, R, size, ox, oz, dx, dz, ta, tb, ga, gb)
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
