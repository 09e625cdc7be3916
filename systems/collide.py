"""Overlap queries of yaw-rotated boxes (spider bodies) against the ground.

Pure kernels (numpy / numba).  :func:`boxes_collide` tests every query box
against every obstacle and the heightfield in one call:

* box vs box: exact (both rotate about y only: 2D SAT in xz + y interval);
* box vs sphere: closest point of the box to the centre;
* box vs cylinder (vertical): y interval + circle vs rectangle in xz;
* box vs ramp: exact SAT for the two convex polyhedra (the box's and the
  wedge's face normals and the cross products of their edge directions);
* box vs terrain: exact maximum of the piecewise-linear surface over the
  box footprint clipped to the terrain square (the maximum of a linear
  function on each triangle is reached at a vertex of the footprint /
  triangle-edge arrangement: footprint corners, crossings of the footprint
  edges with the grid lines and cell diagonals, and grid vertices inside);
  it collides when that maximum rises above the box bottom.

A contact (penetration <= 1e-6 m, i.e. touching) is not a collision.

Note: the kernels inline helpers from other modules; their cache folder is
named by a digest of every kernel source (``systems.jit``), so an edit of any
helper recompiles the kernels that use it.
"""

from __future__ import annotations

import math

import numpy as np
from arakne.systems.jit import njit, prange

from arakne.systems.ground_data import (
    BOX, COS, CX, CY, CZ, HX, HY, HZ, KIND, MAXX, MAXY, MAXZ, MINX, MINY, MINZ, RAD, RAMP, SIN, SPHERE,
    as_heights, grid_crossings, pack_obstacles, tri_height,
)

from arakne.systems.parallel import ROW, twin

__all__ = ["boxes_collide", "terrain_max_in_box", "EPS"]

EPS = 1e-6


# --------------------------------------------------------------------------
# obstacles


@njit(cache=True, nogil=True)
def _box_box(cx, cy, cz, c1, s1, hx, hy, hz, data, k):
    if abs(cy - data[k, CY]) >= hy + data[k, HY] - EPS:
        return False
    tx = data[k, CX] - cx
    tz = data[k, CZ] - cz
    c2 = data[k, COS]
    s2 = data[k, SIN]
    gx = data[k, HX]
    gz = data[k, HZ]
    # world xz axes: local x = (c, -s), local z = (s, c)
    for a in range(4):
        if a == 0:
            ax, az = c1, -s1
        elif a == 1:
            ax, az = s1, c1
        elif a == 2:
            ax, az = c2, -s2
        else:
            ax, az = s2, c2
        r1 = hx * abs(ax * c1 - az * s1) + hz * abs(ax * s1 + az * c1)
        r2 = gx * abs(ax * c2 - az * s2) + gz * abs(ax * s2 + az * c2)
        if abs(ax * tx + az * tz) >= r1 + r2 - EPS:
            return False
    return True


@njit(cache=True, nogil=True)
def _box_point_dist2(cx, cy, cz, c1, s1, hx, hy, hz, px, py, pz, flat):
    """Squared distance from a point to the box (``flat``: ignore y)."""
    dx = px - cx
    dz = pz - cz
    xl = dx * c1 - dz * s1
    zl = dx * s1 + dz * c1
    ex = max(abs(xl) - hx, 0.0)
    ez = max(abs(zl) - hz, 0.0)
    d2 = ex * ex + ez * ez
    if not flat:
        ey = max(abs(py - cy) - hy, 0.0)
        d2 += ey * ey
    return d2


@njit(cache=True, nogil=True)
def _box_sphere(cx, cy, cz, c1, s1, hx, hy, hz, data, k):
    r = data[k, RAD] - EPS
    if r <= 0.0:
        return False
    d2 = _box_point_dist2(cx, cy, cz, c1, s1, hx, hy, hz, data[k, CX], data[k, CY], data[k, CZ], False)
    return d2 < r * r


@njit(cache=True, nogil=True)
def _box_cylinder(cx, cy, cz, c1, s1, hx, hy, hz, data, k):
    if abs(cy - data[k, CY]) >= hy + data[k, HY] - EPS:
        return False
    r = data[k, RAD] - EPS
    if r <= 0.0:
        return False
    d2 = _box_point_dist2(cx, cy, cz, c1, s1, hx, hy, hz, data[k, CX], 0.0, data[k, CZ], True)
    return d2 < r * r


@njit(cache=True, nogil=True)
def _box_ramp(cx, cy, cz, c1, s1, hx, hy, hz, data, k):
    rcx = data[k, CX]
    rcy = data[k, CY]
    rcz = data[k, CZ]
    c2 = data[k, COS]
    s2 = data[k, SIN]
    gx = data[k, HX]
    gy = data[k, HY]
    gz = data[k, HZ]
    kk = gy / gz if gz > 0.0 else 0.0
    # wedge vertices (world): local (+-gx, -gy, -gz), (+-gx, -gy, +gz), (+-gx, +gy, +gz)
    V = np.empty((6, 3))
    n = 0
    for sx in (-1.0, 1.0):
        for yz in range(3):
            if yz == 0:
                ly, lz = -gy, -gz
            elif yz == 1:
                ly, lz = -gy, gz
            else:
                ly, lz = gy, gz
            lx = sx * gx
            V[n, 0] = rcx + lx * c2 + lz * s2
            V[n, 1] = rcy + ly
            V[n, 2] = rcz - lx * s2 + lz * c2
            n += 1
    # axes
    bxx, bxz = c1, -s1  # box local x (world)
    bzx, bzz = s1, c1  # box local z
    rxx, rxz = c2, -s2
    rzx, rzz = s2, c2
    # slope normal (0, 1, -kk) local -> world; slope edge direction (0, kk, 1) local
    A = np.empty((8, 3))
    A[0, 0], A[0, 1], A[0, 2] = bxx, 0.0, bxz
    A[1, 0], A[1, 1], A[1, 2] = bzx, 0.0, bzz
    A[2, 0], A[2, 1], A[2, 2] = rxx, 0.0, rxz
    A[3, 0], A[3, 1], A[3, 2] = rzx, 0.0, rzz
    A[4, 0], A[4, 1], A[4, 2] = 0.0, 1.0, 0.0
    A[5, 0], A[5, 1], A[5, 2] = -kk * rzx, 1.0, -kk * rzz
    ex, ey, ez = rzx, kk, rzz  # slope edge direction (world)
    # box x axis cross e, box z axis cross e
    A[6, 0] = 0.0 * ez - bxz * ey
    A[6, 1] = bxz * ex - bxx * ez
    A[6, 2] = bxx * ey - 0.0 * ex
    A[7, 0] = 0.0 * ez - bzz * ey
    A[7, 1] = bzz * ex - bzx * ez
    A[7, 2] = bzx * ey - 0.0 * ex
    for a in range(8):
        ax, ay, az = A[a, 0], A[a, 1], A[a, 2]
        ln = math.sqrt(ax * ax + ay * ay + az * az)
        if ln < 1e-12:
            continue
        ax /= ln
        ay /= ln
        az /= ln
        pc = ax * cx + ay * cy + az * cz
        rb = hx * abs(ax * bxx + az * bxz) + hy * abs(ay) + hz * abs(ax * bzx + az * bzz)
        lo = np.inf
        hi = -np.inf
        for v in range(6):
            p = ax * V[v, 0] + ay * V[v, 1] + az * V[v, 2]
            lo = min(lo, p)
            hi = max(hi, p)
        if min(pc + rb, hi) - max(pc - rb, lo) <= EPS:
            return False
    return True


# --------------------------------------------------------------------------
# terrain


@njit(cache=True, nogil=True)
def _clip_poly(px, pz, n, axis, sign, bound, qx, qz):
    """Sutherland-Hodgman: keep sign*coord <= sign*bound.  Returns the new count."""
    m = 0
    for a in range(n):
        b = (a + 1) % n
        ax, az = px[a], pz[a]
        bx, bz = px[b], pz[b]
        ca = ax if axis == 0 else az
        cb = bx if axis == 0 else bz
        ina = sign * ca <= sign * bound
        inb = sign * cb <= sign * bound
        if ina:
            qx[m] = ax
            qz[m] = az
            m += 1
        if ina != inb:
            t = (bound - ca) / (cb - ca)
            qx[m] = ax + t * (bx - ax)
            qz[m] = az + t * (bz - az)
            m += 1
    return m


@njit(cache=True, nogil=True)
def _terrain_max(H, R, size, cx, cz, c1, s1, hx, hz, stop):
    """Max surface height over the footprint inside the square (-inf if none).

    Returns early once a height above ``stop`` is found.
    """
    half = 0.5 * size
    cell = size / (R - 1)
    px = np.empty(12)
    pz = np.empty(12)
    qx = np.empty(12)
    qz = np.empty(12)
    # footprint corners, counter-clockwise in (x, z) or not: orientation handled below
    n = 0
    for sx, sz in ((-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)):
        lx = sx * hx
        lz = sz * hz
        px[n] = cx + lx * c1 + lz * s1
        pz[n] = cz - lx * s1 + lz * c1
        n += 1
    n = _clip_poly(px, pz, n, 0, -1.0, -half, qx, qz)
    n = _clip_poly(qx, qz, n, 0, 1.0, half, px, pz)
    n = _clip_poly(px, pz, n, 1, -1.0, -half, qx, qz)
    n = _clip_poly(qx, qz, n, 1, 1.0, half, px, pz)
    if n == 0:
        return -np.inf
    best = -np.inf
    for a in range(n):
        x = min(max(px[a], -half), half)
        z = min(max(pz[a], -half), half)
        h, _, _ = tri_height(H, R, size, x, z)
        best = max(best, h)
    if best > stop:
        return best
    # crossings of the polygon edges with grid lines x = const, z = const, and diagonals
    for a in range(n):
        b = (a + 1) % n
        ax, az = px[a], pz[a]
        bx, bz = px[b], pz[b]
        fa_x = (ax + half) / cell
        fb_x = (bx + half) / cell
        fa_z = (az + half) / cell
        fb_z = (bz + half) / cell
        for fam in range(3):
            wa, wb, q0, q1 = grid_crossings(fam, fa_x, fb_x, fa_z, fb_z)
            for q in range(q0, q1):
                t = (q - wa) / (wb - wa)
                x = min(max(ax + t * (bx - ax), -half), half)
                z = min(max(az + t * (bz - az), -half), half)
                h, _, _ = tri_height(H, R, size, x, z)
                if h > best:
                    best = h
                    if best > stop:
                        return best
    # grid vertices inside the (convex) polygon
    minx = np.inf
    maxx = -np.inf
    minz = np.inf
    maxz = -np.inf
    area = 0.0
    for a in range(n):
        b = (a + 1) % n
        minx = min(minx, px[a])
        maxx = max(maxx, px[a])
        minz = min(minz, pz[a])
        maxz = max(maxz, pz[a])
        area += px[a] * pz[b] - px[b] * pz[a]
    orient = 1.0 if area >= 0.0 else -1.0
    j0 = max(int(math.ceil((minx + half) / cell)), 0)
    j1 = min(int(math.floor((maxx + half) / cell)), R - 1)
    i0 = max(int(math.ceil((minz + half) / cell)), 0)
    i1 = min(int(math.floor((maxz + half) / cell)), R - 1)
    for i in range(i0, i1 + 1):
        z = -half + i * cell
        for j in range(j0, j1 + 1):
            h = H[i, j]
            if h <= best:
                continue
            x = -half + j * cell
            inside = True
            for a in range(n):
                b = (a + 1) % n
                cr = (px[b] - px[a]) * (z - pz[a]) - (pz[b] - pz[a]) * (x - px[a])
                if orient * cr < -1e-12:
                    inside = False
                    break
            if inside:
                best = h
                if best > stop:
                    return best
    return best


# --------------------------------------------------------------------------
# driver


@njit(cache=True, nogil=True)
def _collide_one(C, Y, Hf, r, H, R, size, data):
    cx, cy, cz = C[r, 0], C[r, 1], C[r, 2]
    c1 = math.cos(Y[r])
    s1 = math.sin(Y[r])
    hx, hy, hz = abs(Hf[r, 0]), abs(Hf[r, 1]), abs(Hf[r, 2])
    ex = hx * abs(c1) + hz * abs(s1)
    ez = hx * abs(s1) + hz * abs(c1)
    for k in range(data.shape[0]):
        # AABB reject (touching is not a collision)
        if cx + ex <= data[k, MINX] or cx - ex >= data[k, MAXX]:
            continue
        if cz + ez <= data[k, MINZ] or cz - ez >= data[k, MAXZ]:
            continue
        if cy + hy <= data[k, MINY] or cy - hy >= data[k, MAXY]:
            continue
        kind = int(data[k, KIND])
        if kind == BOX:
            if _box_box(cx, cy, cz, c1, s1, hx, hy, hz, data, k):
                return True
        elif kind == RAMP:
            if _box_ramp(cx, cy, cz, c1, s1, hx, hy, hz, data, k):
                return True
        elif kind == SPHERE:
            if _box_sphere(cx, cy, cz, c1, s1, hx, hy, hz, data, k):
                return True
        else:
            if _box_cylinder(cx, cy, cz, c1, s1, hx, hy, hz, data, k):
                return True
    bottom = cy - hy + EPS
    if _terrain_bound(H, R, size, cx - ex, cx + ex, cz - ez, cz + ez) <= bottom:
        return False  # over every height vertex round the footprint: clear of the terrain
    return _terrain_max(H, R, size, cx, cz, c1, s1, hx, hz, bottom) > bottom


collide_one = _collide_one
"""``collide_one(C, Y, Hf, r, H, R, size, data)``: whether box ``r`` of :func:`boxes_collide`'s arrays collides
(for other modules' kernels)."""


@njit(cache=True, nogil=True)
def _terrain_bound(H, R, size, x0, x1, z0, z1):
    """Highest height vertex of the cells under the rectangle [x0, x1] x [z0, z1] (clamped to the square).

    The surface is linear on each cell's triangles, so no point of it over the
    rectangle is higher: a box bottom above this is clear, with no clipping.
    """
    half = 0.5 * size
    cell = size / (R - 1)
    j0 = min(max(int(math.floor((x0 + half) / cell)), 0), R - 2)
    j1 = min(max(int(math.floor((x1 + half) / cell)), 0), R - 2)
    i0 = min(max(int(math.floor((z0 + half) / cell)), 0), R - 2)
    i1 = min(max(int(math.floor((z1 + half) / cell)), 0), R - 2)
    best = -np.inf
    for i in range(i0, i1 + 2):
        for j in range(j0, j1 + 2):
            if H[i, j] > best:
                best = H[i, j]
    return best


@twin(cost=ROW)
def _collide(C, Y, Hf, H, size, data, out):
    R = H.shape[0]
    for r in prange(C.shape[0]):
        out[r] = _collide_one(C, Y, Hf, r, H, R, size, data)


def _prep(centers, yaws, half):
    C = np.ascontiguousarray(centers, dtype=np.float64).reshape(-1, 3)
    m = C.shape[0]
    y = np.asarray(yaws, dtype=np.float64)
    if y.ndim > 0:
        y = y.reshape(-1)
    # writable C arrays, copied only when they are not: a broadcast view is read-only, and a read-only
    # or F-ordered array is another numba type (another compiled kernel than the warm-up's)
    ok = y.shape == (m,) and y.flags.c_contiguous and y.flags.writeable
    Y = y if ok else np.array(np.broadcast_to(y, (m,)), order="C")
    Hf = np.asarray(half, dtype=np.float64)
    if not (Hf.shape == (m, 3) and Hf.flags.c_contiguous and Hf.flags.writeable):
        Hf = np.array(np.broadcast_to(Hf, (m, 3)), order="C")
    return C, Y, Hf


def boxes_collide(centers, yaws, half, heights, size, obstacles) -> np.ndarray:
    """Which of m yaw-rotated boxes overlap an obstacle or the terrain.

    ``centers`` (m,3) world box centres, ``yaws`` (m,) radians (yaw about +y,
    body->world ``x' = x cos + z sin, z' = -x sin + z cos``), ``half`` (m,3)
    half sizes in the box frame (x, y, z); ``yaws`` and ``half`` broadcast.
    ``heights``/``size`` describe the terrain square, ``obstacles`` a
    :class:`components.Obstacles` (or None / :class:`PackedObstacles`).
    Returns (m,) bool.  Touching (penetration <= 1e-6) is not a collision.
    """
    C, Y, Hf = _prep(centers, yaws, half)
    H = as_heights(heights)
    po = pack_obstacles(obstacles)
    out = np.empty(C.shape[0], dtype=np.bool_)
    _collide(C.shape[0], C, Y, Hf, H, float(size), po.data, out)
    return out


@njit(cache=True, nogil=True)
def _terrain_max_many(C, Y, Hf, H, size, out):
    R = H.shape[0]
    for r in range(C.shape[0]):
        out[r] = _terrain_max(H, R, size, C[r, 0], C[r, 2], math.cos(Y[r]), math.sin(Y[r]),
                              abs(Hf[r, 0]), abs(Hf[r, 2]), np.inf)


def terrain_max_in_box(centers, yaws, half, heights, size) -> np.ndarray:
    """Exact highest terrain point under each box footprint (-inf if the footprint is off the square)."""
    C, Y, Hf = _prep(centers, yaws, half)
    out = np.empty(C.shape[0])
    _terrain_max_many(C, Y, Hf, as_heights(heights), float(size), out)
    return out
