"""Depth of oriented boxes (spider bodies) into the ground's solids.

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
    as_heights, as_points, CX, CY, CZ, KIND, MAXX, MAXY, MAXZ, MINX, MINY, MINZ, pack_obstacles, RAD, SPHERE,
)
from arakne.systems.solid_segments import obstacle_depth_line
from arakne.systems.solid_shapes import sd_terrain
from arakne.systems.tolerances import BOX_TERRAIN_TOL

#: golden-section steps of the box search: the bracket shrinks to 0.618**30 ~ 5e-7 of the box
#: (a body box: the depth is found within ~1e-6 m)
GOLDEN_STEPS = 30


# --------------------------------------------------------------------------
# oriented boxes (spider bodies)


@njit(cache=True, nogil=True)
def _box_line(data, k, B, u, v):
    """Obstacle k's deepest inner depth along the box's line at (u, v), parallel to F."""
    px = B[0] + u * B[3] + v * B[6]
    py = B[1] + u * B[4] + v * B[7]
    pz = B[2] + u * B[5] + v * B[8]
    hx, hy, hz = B[14] * B[9], B[14] * B[10], B[14] * B[11]
    return obstacle_depth_line(data, k, px - hx, py - hy, pz - hz, px + hx, py + hy, pz + hz)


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
        d, _, _, _ = sd_terrain(H, R, size, px, py, pz)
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


@twin(cost=RAY)  # like a ray, each box tests every obstacle (and searches the terrain under it)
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
    _boxes_many(m, Bs, H, float(size), po.data, float(tol), out)
    return out
