"""Depth of segments (bones) and chains of bones into the ground's solids.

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

from arakne.systems.ground_data import (
    as_heights, as_points, COS, CX, CY, CYLINDER, CZ, grid_crossings, HX, HY, HZ, KIND, MAXX, MAXY, MAXZ, MINX, MINY, MINZ,
    pack_obstacles, RAD, RAMP, SIN, SPHERE,
)
from arakne.systems.ray_primitives import ray_gap
from arakne.systems.solid_distance import gather_box, NEAR_MAX, NEAR_MIN_OBSTACLES, NEAR_PAD, SD_BLOCK
from arakne.systems.solid_shapes import sd_terrain
from arakne.systems.tolerances import SURFACE_EPS, TERRAIN_SEGMENT_TOL

#: a segment is first tested against the highest height vertex under its xz bounds when there are at
#: most this many of them (a bone: a few; a long segment goes straight to the exact walk)
QUICK_EXIT_VERTICES = 64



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
def obstacle_depth_line(data, k, ax, ay, az, bx, by, bz):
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
    d, _, _, _ = sd_terrain(H, R, size, ax + t * ex, ay + t * ey, az + t * ez)
    return -d


@njit(cache=True, nogil=True)
def terrain_depth_max(H, R, size, ax, ay, az, bx, by, bz, tol):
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
        wa, wb, q0, q1 = grid_crossings(fam, fa_x, fb_x, fa_z, fb_z)
        for q in range(q0, q1):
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


@njit(cache=True, nogil=True, inline="always")
def _terrain_clear(H, R, size, ax, ay, az, bx, by, bz):
    """True when segment ab is above every height vertex under its xz bounds (then it is clear).

    The surface over a cell is no higher than the cell's highest vertex, so
    :func:`terrain_depth_max` finds such a segment clear (0) too: a cheap
    exact pre-test, tried when at most ``QUICK_EXIT_VERTICES`` vertices are
    under the segment (a bone; a long segment goes straight to the walk).
    Inlined by numba (``inline="always"``): in :func:`_chains_range` a plain
    call measured up to 18 % slower than the test written out (8 000 legs),
    inlined no slower (CHANGELOG.md).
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

    :func:`_segment_depth_listed` over every obstacle (the call measured 2 % slower than its loop
    written out, on 100 000 segments, the same bits).
    """
    return _segment_depth_listed(H, R, size, data, NO_CANDIDATES, -1, ax, ay, az, bx, by, bz, tol)


#: the candidate list of "every obstacle" (m = -1): never read
NO_CANDIDATES = np.zeros(0, np.int64)


@njit(cache=True, nogil=True)
def overlaps_box(data, k, lox, hix, loy, hiy, loz, hiz):
    """Whether the box [lo, hi] overlaps obstacle k's bounds (open: touching is no overlap)."""
    return not (hix <= data[k, MINX] or lox >= data[k, MAXX] or hiy <= data[k, MINY] or loy >= data[k, MAXY]
                or hiz <= data[k, MINZ] or loz >= data[k, MAXZ])


@njit(cache=True, nogil=True)
def _segment_candidates(n, grid, start, items, ax, az, bx, bz, buf):
    """The obstacles whose xz box may overlap segment ab's (:func:`gather_box`, a little wider for rounding)."""
    lox, hix = min(ax, bx), max(ax, bx)
    loz, hiz = min(az, bz), max(az, bz)
    pad = NEAR_PAD * (1.0 + abs(lox) + abs(hix) + abs(loz) + abs(hiz))
    return gather_box(n, grid, start, items, lox - pad, hix + pad, loz - pad, hiz + pad, buf)


@njit(cache=True, nogil=True)
def _segment_depth_listed(H, R, size, data, cand, m, ax, ay, az, bx, by, bz, tol):
    """:func:`segment_depth` over the obstacles ``cand[:m]`` (every one for m < 0).

    The obstacles whose box overlaps the segment's are all listed, and the
    depth is their maximum: the same value as over every obstacle.
    """
    if _terrain_clear(H, R, size, ax, ay, az, bx, by, bz):
        best = 0.0
    else:
        best = terrain_depth_max(H, R, size, ax, ay, az, bx, by, bz, tol)
    lox, hix = min(ax, bx), max(ax, bx)
    loy, hiy = min(ay, by), max(ay, by)
    loz, hiz = min(az, bz), max(az, bz)
    n = data.shape[0] if m < 0 else m
    for q in range(n):
        k = q if m < 0 else cand[q]
        if overlaps_box(data, k, lox, hix, loy, hiy, loz, hiz):
            best = max(best, obstacle_depth_line(data, k, ax, ay, az, bx, by, bz))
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


segments_range = _segments_range
"""``segments_range(lo, hi, A, B, ...)``: segments ``lo .. hi-1`` of :func:`segment_penetration` (for kernels)."""


@twin(cost=POINT)
def _segments(A, B, H, size, data, grid, start, items, tol, out):
    n = A.shape[0]
    for b in prange((n + SD_BLOCK - 1) // SD_BLOCK):
        _segments_range(b * SD_BLOCK, min(n, (b + 1) * SD_BLOCK), A, B, H, size, data, grid, start, items, tol, out)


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
    _segments(A.shape[0], A, B, H, float(size), po.data, po.grid, po.start, po.items, float(tol), out)
    return out


#: chains per call of the chain kernels (a parallel kernel runs blocks in parallel; handing arrays
#: to a compiled helper costs about as much as testing a clear bone, so it is once a block)
CHAIN_BLOCK = 64


@njit(cache=True, nogil=True)
def _chains_range(joints, nbones, lift, H, top, size, data, grid, start, items, tol, out, lo, hi):
    """Depth of chains ``lo .. hi-1`` (see :func:`chain_penetration`); ``top`` is ``H.max()``.

    A bone above every height vertex (``top``) or above those under it
    (:func:`_terrain_clear`), and off every obstacle's bounds, is clear (0)
    at once; any other goes through :func:`segment_depth`.
    """
    R = H.shape[0]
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
            clear = loy - SURFACE_EPS > top or _terrain_clear(H, R, size, ax, ay, az, bx, by, bz)
            m = _segment_candidates(nob, grid, start, items, ax, az, bx, bz, buf) if nob > NEAR_MIN_OBSTACLES else -1
            if clear:
                for q in range(nob if m < 0 else m):
                    if overlaps_box(data, q if m < 0 else buf[q], lox, hix, loy, hiy, loz, hiz):
                        clear = False
                        break
            if not clear:
                best = max(best, _segment_depth_listed(H, R, size, data, buf, m, ax, ay, az, bx, by, bz, tol))
        out[c] = best


@twin(cost=POINT)
def _chains(joints, nbones, lift, H, top, size, data, grid, start, items, tol, out):
    n = joints.shape[0]
    for b in prange((n + CHAIN_BLOCK - 1) // CHAIN_BLOCK):
        _chains_range(joints, nbones, lift, H, top, size, data, grid, start, items, tol, out, b * CHAIN_BLOCK,
                      min(n, (b + 1) * CHAIN_BLOCK))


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
    _chains(J.shape[0] * max(J.shape[1] - 1, 1), J, nb, float(lift), H, float(H.max()), float(size), po.data, po.grid,
            po.start, po.items, float(tol), out)
    return out
