"""Signed distance to each single solid of the ground: the obstacle shapes and the terrain.

Part of the ground's solid-geometry queries (``systems.solids`` lists them all).

Note: the kernels inline helpers from other modules; their cache folder is
named by a digest of every kernel source (``systems.jit``), so an edit of any
helper recompiles the kernels that use it.
"""

from __future__ import annotations

import math

import numpy as np
from arakne.systems.jit import njit

from arakne.systems.ground_data import (
    COS, CX, CY, CYLINDER, CZ, HX, HY, HZ, KIND, MAXX, MAXY, MAXZ, MINX, MINY, MINZ, RAD, RAMP, SIN, SPHERE, tri_height,
)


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
def sd_obstacle(data, k, px, py, pz):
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
def aabb_dist2(data, k, px, py, pz):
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
def sd_terrain(H, R, size, px, py, pz):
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
