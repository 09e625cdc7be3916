"""The legs' IK of one frame, fused: one compiled call over every leg.

Pure kernel (no esper).  :func:`solve_and_clear` does, for every leg, what
the ``ik`` stage's numpy steps did one array at a time: its root and pole
placed from the body frame, the FABRIK solve from the pole pose (or warm)
with the tip's miss (the kernel of :func:`systems.fabrik.solve_from_pole`),
and the depth of its bones in the ground's solids (the kernel of
:func:`systems.solid_segments.chain_penetration`).  When every leg's inputs
are sound, every tip is on its handle and no chain is in a solid, which is
the common frame, the solved joints are the crowd's and the stage is done;
otherwise the call says which and leaves the solve's results for the caller
to finish: :func:`finish_legs` does it in a second compiled call (a
straggler's retries from last frame's pose, more rounds, the exact two-bone
pose; the clearance pass's other poles, each solved and measured, the least
deep kept), where ``ik.finish_legs_steps`` does the same in numpy steps.

Every number is the unfused steps' own, bit for bit: the same kernels on the
same rows (each chain's result depends on its own inputs only), and where
the steps were numpy (``ik.two_bone``, ``ik.alternative_poles``, the scores'
``argmin``) the same float operations in the same order.
"""

from __future__ import annotations

import math

import numpy as np

from arakne.systems.fabrik_lanes import pole_range
from arakne.systems.fabrik_passes import BLOCK, solve_range
from arakne.systems.ground_data import WIDTH
from arakne.systems.jit import njit, prange
from arakne.systems.parallel import CHAIN, twin
from arakne.systems.solid_segments import CHAIN_BLOCK, chains_range
from arakne.systems.stepping import npmax, npmin
from arakne.systems.tolerances import TERRAIN_SEGMENT_TOL

__all__ = ["DONE", "REFUSED", "STRAGGLERS", "IN_SOLID", "LEG_ARRAYS", "NO_GROUND", "scratch", "solve_and_clear",
           "finish_legs", "ring_turns", "warmup"]

#: :func:`solve_and_clear`'s answers: the crowd's joints are this frame's ...
DONE = 0
#: ... a leg's inputs are refused (out of range or not finite): nothing is the crowd's yet (the checked
#: solve says what is wrong)
REFUSED = 1
#: ... a tip misses its handle by more than its tolerance (the straggler retries are the caller's)
STRAGGLERS = 2
#: ... a chain goes deeper than the clearance into a solid (the clearance pass is the caller's)
IN_SOLID = 3

#: the Crowd arrays :func:`solve_and_clear` reads (and writes: ``pole``, ``joints``), in its order
LEG_ARRAYS = ("pos", "up", "forward", "root_local", "pole_local", "spider", "lengths", "handle", "nbones",
              "iterations", "tolerance", "pole", "joints")


#: the ground arguments of a solve with no ground (never read; the types of a ground's, an empty
#: ``ground_data.PackedObstacles``)
NO_GROUND = (np.zeros((2, 2)), 0.0, 1.0, np.zeros((0, WIDTH)), np.array([0.0, 0.0, 1.0, 1.0, 0.0, 0.0]),
             np.zeros(1, np.int64), np.zeros(0, np.int64))


@twin(cost=CHAIN)
def _solve_clear(pos, up, fwd, root_local, pole_local, owner, lengths, handle, nbones, iters, tols, pole, joints,
                 warm, on_ground, lift, clearance, H, top, size, data, grid, start, items, seg_tol,
                 roots, out, miss, bad, depth):  # pragma: no cover - compiled
    """:func:`solve_and_clear` on the crowd's arrays and the scratch (its answer, one of DONE .. IN_SOLID)."""
    n = out.shape[0]
    k = lengths.shape[1]
    s = pos.shape[0]
    for c in range(n):  # rows the kernels would read out of bounds
        if nbones[c] < 0 or nbones[c] > k or owner[c] < 0 or owner[c] >= s:
            return REFUSED
    for b in prange((n + BLOCK - 1) // BLOCK):
        pole_range(b * BLOCK, min(n, (b + 1) * BLOCK), True, pos, up, fwd, root_local, pole_local, owner,
                    roots, pole, lengths, handle, nbones, iters, tols, out, miss, bad, joints, warm)
    for c in range(n):
        if bad[c]:
            return REFUSED
    for c in range(n):
        if miss[c] > tols[c]:
            return STRAGGLERS
    if on_ground:
        for b in prange((n + CHAIN_BLOCK - 1) // CHAIN_BLOCK):
            chains_range(out, nbones, lift, H, top, size, data, grid, start, items, seg_tol, depth,
                          b * CHAIN_BLOCK, min(n, (b + 1) * CHAIN_BLOCK))
        for c in range(n):
            if depth[c] > clearance:
                return IN_SOLID
    for c in range(n):
        for j in range(k + 1):
            for d in range(3):
                joints[c, j, d] = out[c, j, d]
    return DONE


# --------------------------------------------------------------------------
# the rare frames: a straggler's retries, the clearance pass (ik._stragglers, ik.clear_legs)


@njit(cache=True, nogil=True)
def _tip_miss(J, c, t, hx, hy, hz):  # pragma: no cover - compiled
    """``|J[c, t] - h|`` (``ik._misses`` of one chain)."""
    ex, ey, ez = J[c, t, 0] - hx, J[c, t, 1] - hy, J[c, t, 2] - hz
    return math.sqrt(ex * ex + ey * ey + ez * ez)


@njit(cache=True, nogil=True)
def _copy_chain(src, s, dst, d):  # pragma: no cover - compiled
    for j in range(src.shape[1]):
        dst[d, j, 0], dst[d, j, 1], dst[d, j, 2] = src[s, j, 0], src[s, j, 1], src[s, j, 2]


@njit(cache=True, nogil=True)
def _two_bone_into(rx, ry, rz, hx, hy, hz, px, py, pz, l0, l1, least, src, s, dst, d_):  # pragma: no cover
    """``ik.two_bone`` of one chain (``least`` < 0: none), from the pose ``src[s]`` into ``dst[d_]``."""
    wx, wy, wz = hx - rx, hy - ry, hz - rz
    d = math.sqrt(wx * wx + wy * wy + wz * wz)
    if d > 1e-12:
        m = npmax(d, 1e-12)
        ux, uy, uz = wx / m, wy / m, wz / m
    else:
        ux, uy, uz = 0.0, -1.0, 0.0
    lo = abs(l0 - l1) if least < 0.0 else npmax(abs(l0 - l1), least)
    d = npmin(npmax(d, lo), l0 + l1)  # np.clip
    along = (l0 * l0 - l1 * l1 + d * d) / (2.0 * npmax(d, 1e-12))
    high = math.sqrt(npmax(l0 * l0 - along * along, 0.0))
    w0, w1, w2 = uy * 0.0 - uz * 1.0, uz * 0.0 - ux * 0.0, ux * 1.0 - uy * 0.0  # np.cross(u, +y)
    if not math.sqrt(w0 * w0 + w1 * w1 + w2 * w2) > 1e-9:
        w0, w1, w2 = 1.0, 0.0, 0.0
    kx, ky, kz = src[s, 1, 0], src[s, 1, 1], src[s, 1, 2]
    for ref in range(2):  # the pole's side, else the knee's
        if ref == 0:
            ox, oy, oz = kx - rx, ky - ry, kz - rz
        else:
            ox, oy, oz = px - rx, py - ry, pz - rz
        t = ox * ux + oy * uy + oz * uz
        ox, oy, oz = ox - t * ux, oy - t * uy, oz - t * uz
        n = math.sqrt(ox * ox + oy * oy + oz * oz)
        if n > 1e-9:
            m = npmax(n, 1e-12)
            w0, w1, w2 = ox / m, oy / m, oz / m
    t = w0 * ux + w1 * uy + w2 * uz
    w0, w1, w2 = w0 - t * ux, w1 - t * uy, w2 - t * uz
    n = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    w0, w1, w2 = w0 / n, w1 / n, w2 / n
    _copy_chain(src, s, dst, d_)  # (onto itself: no change)
    dst[d_, 0, 0], dst[d_, 0, 1], dst[d_, 0, 2] = rx, ry, rz
    dst[d_, 1, 0] = rx + along * ux + high * w0
    dst[d_, 1, 1] = ry + along * uy + high * w1
    dst[d_, 1, 2] = rz + along * uz + high * w2
    for j in range(2, dst.shape[1]):
        dst[d_, j, 0], dst[d_, j, 1], dst[d_, j, 2] = rx + d * ux, ry + d * uy, rz + d * uz


@njit(cache=True, nogil=True)
def _straggle(F, f, err, nb, prev, leg, rx, ry, rz, L1, T1, Q1, I1, TOL1, G, W, extra_rounds):  # pragma: no cover
    """``ik._stragglers`` of the chain ``F[f]`` (missing by ``err``): from last frame's pose ``prev[leg]``, more
    rounds, a two-bone chain solved exactly.  ``L1 .. TOL1`` hold the chain's inputs (one row); ``G``, ``W``
    (1, k+1, 3) are scratch.  False (nothing written) where ``fabrik.solve`` would refuse last frame's pose."""
    kp1 = F.shape[1]
    dx, dy, dz = rx - prev[leg, 0, 0], ry - prev[leg, 0, 1], rz - prev[leg, 0, 2]
    for j in range(kp1):  # last frame's pose, moved with the root
        x, y, z = prev[leg, j, 0] + dx, prev[leg, j, 1] + dy, prev[leg, j, 2] + dz
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
            return False
        W[0, j, 0], W[0, j, 1], W[0, j, 2] = x, y, z
    hx, hy, hz = T1[0, 0], T1[0, 1], T1[0, 2]
    tol = TOL1[0]
    _copy_chain(F, f, G, 0)
    solve_range(0, 1, W, L1, T1, Q1, True, I1, TOL1, W)
    e_again = _tip_miss(W, 0, nb, hx, hy, hz)
    if e_again < err:
        _copy_chain(W, 0, G, 0)
    still = npmin(err, e_again) > tol
    for _ in range(extra_rounds):  # near full stretch FABRIK crawls: more rounds
        if not still:
            break
        solve_range(0, 1, G, L1, T1, Q1, True, I1, TOL1, G)
        still = _tip_miss(G, 0, nb, hx, hy, hz) > tol
    if still and nb == 2:  # a two-bone chain folded tight: solved exactly
        _two_bone_into(rx, ry, rz, hx, hy, hz, Q1[0, 0], Q1[0, 1], Q1[0, 2], L1[0, 0], L1[0, 1], -1.0, G, 0, W, 0)
        if _tip_miss(W, 0, nb, hx, hy, hz) < _tip_miss(G, 0, nb, hx, hy, hz):
            _copy_chain(W, 0, G, 0)
    _copy_chain(G, 0, F, f)
    return True


@njit(cache=True, nogil=True)
def _one_row(c, lengths, handle, pole, iters, tols, L1, T1, Q1, I1, TOL1):  # pragma: no cover - compiled
    """Chain ``c``'s inputs into the one-row arrays (its pole ``pole[c]``)."""
    for b in range(lengths.shape[1]):
        L1[0, b] = lengths[c, b]
    for d in range(3):
        T1[0, d] = handle[c, d]
        Q1[0, d] = pole[c, d]
    I1[0] = iters[c]
    TOL1[0] = tols[c]


@njit(cache=True, nogil=True)
def _straggler_range(lo, hi, lengths, handle, nbones, iters, tols, pole, prev, roots, out, miss, extra_rounds,
                     fail):  # pragma: no cover - compiled
    """``ik._stragglers`` of the stage's chains ``lo .. hi-1`` that miss their handle (``out`` in place)."""
    kp1 = out.shape[1]
    k = lengths.shape[1]
    L1, T1, Q1 = np.empty((1, k)), np.empty((1, 3)), np.empty((1, 3))
    I1, TOL1 = np.empty(1, np.int64), np.empty(1)
    G, W = np.empty((1, kp1, 3)), np.empty((1, kp1, 3))
    for c in range(lo, hi):
        if miss[c] > tols[c]:
            _one_row(c, lengths, handle, pole, iters, tols, L1, T1, Q1, I1, TOL1)
            if not _straggle(out, c, miss[c], nbones[c], prev, c, roots[c, 0], roots[c, 1], roots[c, 2], L1, T1,
                             Q1, I1, TOL1, G, W, extra_rounds):
                fail[c] = True


@njit(cache=True, nogil=True)
def _clear_row(leg, pos, up, fwd, root_local, pole_local, rest_local, owner, reach, lengths, handle, nbones, iters,
               tols, pole, prev, roots, out, depth, cos_t, sin_t, lift, H, top, size, data, grid, start, items,
               seg_tol, extra_rounds, fold_open):  # pragma: no cover - compiled
    """``ik.clear_legs`` of the leg ``leg`` in a solid: its pose and pole re-solved with other poles; False where
    ``fabrik.solve`` would refuse a candidate (nothing written then)."""
    k = lengths.shape[1]
    kp1 = k + 1
    na = 15 + cos_t.shape[0]
    o = owner[leg]
    rx, ry, rz = roots[leg, 0], roots[leg, 1], roots[leg, 2]
    hx, hy, hz = handle[leg, 0], handle[leg, 1], handle[leg, 2]
    # ik.alternative_poles: the shifted poles and the low ones in the body frame (frames.body_to_world)
    x = root_local[leg, 0]
    x = rest_local[leg, 0] if x == 0.0 else x
    side = 1.0 if x >= 0.0 else -1.0  # ik.leg_side
    r = reach[leg]
    lx = up[o, 1] * fwd[o, 2] - up[o, 2] * fwd[o, 1]
    ly = up[o, 2] * fwd[o, 0] - up[o, 0] * fwd[o, 2]
    lz = up[o, 0] * fwd[o, 1] - up[o, 1] * fwd[o, 0]
    P = np.empty((8, 3))
    P[0, 0], P[0, 1], P[0, 2] = pole[leg, 0], pole[leg, 1], pole[leg, 2]
    z = 0.0
    for q in range(7):
        if q == 0:
            sa, sb, sc = z, 0.6 * r, z
        elif q == 1:
            sa, sb, sc = 0.5 * side * r, 0.5 * r, z
        elif q == 2:
            sa, sb, sc = z, z, 0.6 * r
        elif q == 3:
            sa, sb, sc = z, z, -0.6 * r
        elif q == 4:
            sa, sb, sc = side * r, -0.1 * r, z
        elif q == 5:
            sa, sb, sc = 0.5 * side * r, z, 0.8 * r
        else:
            sa, sb, sc = 0.5 * side * r, z, -0.8 * r
        if q < 4:
            a = root_local[leg, 0] + pole_local[leg, 0] + sa
            b = root_local[leg, 1] + pole_local[leg, 1] + sb
            c = root_local[leg, 2] + pole_local[leg, 2] + sc
        else:
            a, b, c = root_local[leg, 0] + sa, root_local[leg, 1] + sb, root_local[leg, 2] + sc
        P[q + 1, 0] = pos[o, 0] + (lx * a + up[o, 0] * b + fwd[o, 0] * c)
        P[q + 1, 1] = pos[o, 1] + (ly * a + up[o, 1] * b + fwd[o, 1] * c)
        P[q + 1, 2] = pos[o, 2] + (lz * a + up[o, 2] * b + fwd[o, 2] * c)
    ux, uy, uz = hx - rx, hy - ry, hz - rz
    nu = npmax(math.sqrt(ux * ux + uy * uy + uz * uz), 1e-12)
    ux, uy, uz = ux / nu, uy / nu, uz / nu
    CP = np.empty((na, 3))
    f0x = f0y = f0z = 0.0
    for q in range(8):  # the others (not the plain pole), then each one mirrored through the root -> handle line
        s = (P[q, 0] - rx) * ux + (P[q, 1] - ry) * uy + (P[q, 2] - rz) * uz
        fx, fy, fz = rx + s * ux, ry + s * uy, rz + s * uz
        if q > 0:
            CP[q - 1, 0], CP[q - 1, 1], CP[q - 1, 2] = P[q, 0], P[q, 1], P[q, 2]
        CP[7 + q, 0], CP[7 + q, 1], CP[7 + q, 2] = 2.0 * fx - P[q, 0], 2.0 * fy - P[q, 1], 2.0 * fz - P[q, 2]
        if q == 0:
            f0x, f0y, f0z = fx, fy, fz
    ox, oy, oz = P[0, 0] - f0x, P[0, 1] - f0y, P[0, 2] - f0z  # ik._ring: the plain pole turned round that line
    sx, sy, sz = uy * oz - uz * oy, uz * ox - ux * oz, ux * oy - uy * ox
    for q in range(cos_t.shape[0]):
        co, si = cos_t[q], sin_t[q]
        CP[15 + q, 0] = f0x + co * ox + si * sx
        CP[15 + q, 1] = f0y + co * oy + si * sy
        CP[15 + q, 2] = f0z + co * oz + si * sz
    # ik.solve_rows of every candidate: from its pole pose, then the straggler retries
    CR, CT = np.empty((na, 3)), np.empty((na, 3))
    CL = np.empty((na, k))
    CN, CI, CTOL = np.empty(na, np.int64), np.empty(na, np.int64), np.empty(na)
    for q in range(na):
        CR[q, 0], CR[q, 1], CR[q, 2] = rx, ry, rz
        CT[q, 0], CT[q, 1], CT[q, 2] = hx, hy, hz
        for b in range(k):
            CL[q, b] = lengths[leg, b]
        CN[q], CI[q], CTOL[q] = nbones[leg], iters[leg], tols[leg]
    CJ = np.empty((na, kp1, 3))
    CM, CB = np.empty(na), np.empty(na, np.bool_)
    pole_range(0, na, False, pos, up, fwd, root_local, pole_local, owner, CR, CP, CL, CT, CN, CI, CTOL, CJ, CM, CB,
               prev, False)
    for q in range(na):
        if CB[q]:
            return False
    L1, T1, Q1 = np.empty((1, k)), np.empty((1, 3)), np.empty((1, 3))
    I1, TOL1 = np.empty(1, np.int64), np.empty(1)
    G, W = np.empty((1, kp1, 3)), np.empty((1, kp1, 3))
    nb = nbones[leg]
    for q in range(na):
        if CM[q] > CTOL[q]:
            _one_row(q, CL, CT, CP, CI, CTOL, L1, T1, Q1, I1, TOL1)
            if not _straggle(CJ, q, CM[q], nb, prev, leg, rx, ry, rz, L1, T1, Q1, I1, TOL1, G, W, extra_rounds):
                return False
    folded = False
    if nb == 2:  # a two-bone knee on each pole's side exactly (FABRIK folded tight ignores the pole)
        l0, l1 = lengths[leg, 0], lengths[leg, 1]
        for q in range(na):
            _two_bone_into(rx, ry, rz, hx, hy, hz, CP[q, 0], CP[q, 1], CP[q, 2], l0, l1, -1.0, CJ, q, W, 0)
            if _tip_miss(W, 0, nb, hx, hy, hz) <= _tip_miss(CJ, q, nb, hx, hy, hz) + 1e-6:
                _copy_chain(W, 0, CJ, q)
        inner = abs(l0 - l1)
        ex, ey, ez = hx - rx, hy - ry, hz - rz
        if math.sqrt(ex * ex + ey * ey + ez * ez) < inner:  # a foot inside the fold: opened
            least = inner + fold_open * npmin(l0, l1)
            for q in range(na):
                _two_bone_into(rx, ry, rz, hx, hy, hz, CP[q, 0], CP[q, 1], CP[q, 2], l0, l1, least, CJ, q, CJ, q)
            folded = True
    D = np.empty(na)
    chains_range(CJ, CN, lift, H, top, size, data, grid, start, items, seg_tol, D, 0, na)
    base = npmax(_tip_miss(out, leg, nb, hx, hy, hz), tols[leg]) + 1e-6
    best, score = 0, np.inf
    for q in range(na):  # np.argmin of the scores (the first least; a NaN first)
        sq = D[q] if (_tip_miss(CJ, q, nb, hx, hy, hz) <= base or folded) else np.inf
        if sq != sq:
            best, score = q, sq
            break
        if q == 0 or sq < score:
            best, score = q, sq
    if score < depth[leg] - 1e-9:
        _copy_chain(CJ, best, out, leg)
        pole[leg, 0], pole[leg, 1], pole[leg, 2] = CP[best, 0], CP[best, 1], CP[best, 2]
    return True


@twin(cost=CHAIN)
def _finish(pos, up, fwd, root_local, pole_local, owner, lengths, handle, nbones, iters, tols, pole, joints,
            rest_local, reach, stragglers, on_ground, lift, clearance, H, top, size, data, grid, start, items,
            seg_tol, extra_rounds, fold_open, cos_t, sin_t, roots, out, miss, depth):  # pragma: no cover - compiled
    """:func:`finish_legs` on the crowd's arrays and the scratch: DONE, or REFUSED (the numpy steps take over)."""
    n = out.shape[0]
    fail = np.zeros(n, np.bool_)
    if stragglers:
        for b in prange((n + BLOCK - 1) // BLOCK):
            _straggler_range(b * BLOCK, min(n, (b + 1) * BLOCK), lengths, handle, nbones, iters, tols, pole,
                             joints, roots, out, miss, extra_rounds, fail)
        for c in range(n):
            if fail[c]:
                return REFUSED
    if on_ground:
        if stragglers:  # the depths of the retried poses
            for b in prange((n + CHAIN_BLOCK - 1) // CHAIN_BLOCK):
                chains_range(out, nbones, lift, H, top, size, data, grid, start, items, seg_tol, depth,
                             b * CHAIN_BLOCK, min(n, (b + 1) * CHAIN_BLOCK))
        m = 0
        for c in range(n):
            if depth[c] > clearance:
                m += 1
        rows = np.empty(m, np.int64)
        m = 0
        for c in range(n):
            if depth[c] > clearance:
                rows[m] = c
                m += 1
        for i in prange(m):
            if not _clear_row(rows[i], pos, up, fwd, root_local, pole_local, rest_local, owner, reach, lengths,
                              handle, nbones, iters, tols, pole, joints, roots, out, depth, cos_t, sin_t, lift, H,
                              top, size, data, grid, start, items, seg_tol, extra_rounds, fold_open):
                fail[rows[i]] = True
        for c in range(n):
            if fail[c]:
                return REFUSED
    for c in range(n):
        for j in range(out.shape[1]):
            for d in range(3):
                joints[c, j, d] = out[c, j, d]
    return DONE


def scratch(n: int, k: int) -> tuple:
    """The working arrays of :func:`solve_and_clear` for ``n`` legs of ``k`` bones at most.

    Returns
    -------
    roots : (n, 3) float64
    out : (n, k+1, 3) float64
    miss : (n,) float64
    bad : (n,) bool
    depth : (n,) float64
    """
    return np.empty((n, 3)), np.empty((n, k + 1, 3)), np.empty(n), np.empty(n, np.bool_), np.empty(n)


def solve_and_clear(legs: tuple, work: tuple, ground: tuple, warm: bool, lift: float, clearance: float,
                    tol: float = TERRAIN_SEGMENT_TOL) -> int:
    """Place, solve and measure every leg in one pass; the joints are the crowd's when nothing is left to do.

    Parameters
    ----------
    legs : tuple of arrays, in :data:`LEG_ARRAYS` order
        ``pos``, ``up``, ``forward`` (s, 3) float64, the body frames;
        ``root_local``, ``pole_local`` (n, 3) float64, body-frame points;
        ``spider`` (n,) int64, each leg's body row; ``lengths`` (n, k)
        float64; ``handle`` (n, 3) float64, the targets; ``nbones`` (n,)
        int64; ``iterations`` (n,) int64; ``tolerance`` (n,) float64;
        ``pole`` (n, 3) float64, out: the poles placed from the body frames;
        ``joints`` (n, k+1, 3) float64, last frame's (the warm start's) in,
        this frame's out when the answer is :data:`DONE`.  All C-contiguous.
    work : tuple
        :func:`scratch` ``(n, k)``: out, the roots, the solved joints, each
        tip's miss, each leg's refusal and each chain's depth (the last only
        once the solve is done and every tip is on its handle).
    ground : tuple or None
        ``(heights (R, R) float64, heights.max(), size, data, grid, start,
        items)`` (``ground_data.PackedObstacles``' arrays), or None: no
        depth is measured.
    warm : bool
        Legs that barely moved start from ``joints`` (``IK.warm_start``).
    lift : float
        Bones are tested this much higher (m).
    clearance : float
        A chain deeper than this into a solid is :data:`IN_SOLID` (m).
    tol : float
        Terrain accuracy of the depth (``solid_segments.chain_penetration``).

    Returns
    -------
    answer : int
        :data:`DONE`, :data:`REFUSED`, :data:`STRAGGLERS` or :data:`IN_SOLID`.
    """
    n = legs[6].shape[0]
    on = ground is not None
    return _solve_clear(n, *legs, bool(warm) and legs[6].shape[1] >= 2, on, float(lift), float(clearance),
                        *(ground if on else NO_GROUND), float(tol), *work)


_turns: dict = {}


def ring_turns(ring: int) -> tuple:
    """``(cos, sin)`` (t,) float64 of the turns of ``ik._ring`` (``IK.ring`` steps, 0 and 180 degrees left out).

    Computed with numpy as ``ik._ring`` computes them (the same bits).
    """
    got = _turns.get(ring)
    if got is None:
        turns = [k for k in range(1, ring) if 2 * k != ring]
        a = 2.0 * np.pi * np.array(turns, dtype=np.float64) / ring
        got = _turns[ring] = (np.ascontiguousarray(np.cos(a)), np.ascontiguousarray(np.sin(a)))
    return got


def finish_legs(legs: tuple, work: tuple, ground: tuple, stragglers: bool, rest_local, reach, lift: float,
                clearance: float, extra_rounds: int, fold_open: float, ring: int,
                tol: float = TERRAIN_SEGMENT_TOL) -> int:
    """Finish a frame :func:`solve_and_clear` left (:data:`STRAGGLERS` or :data:`IN_SOLID`) in one compiled call.

    What the ``ik`` stage's numpy steps do after it, bit for bit: with
    ``stragglers``, each chain that misses its handle is retried from last
    frame's pose moved with its root, then for up to ``extra_rounds`` more
    rounds of iterations, and a two-bone chain still short is solved exactly
    (``ik._stragglers``); then, on a ground, every chain deeper than
    ``clearance`` into a solid is solved again from each other pole of
    ``ik.alternative_poles`` (each with those retries), two-bone candidates
    exactly on their pole's side (a foot inside the fold opened by
    ``fold_open`` of the shorter bone), and the least deep candidate whose
    tip is on its handle as well as the plain solve's is kept with its pole
    (``ik.clear_legs``); then the joints are the crowd's.  Each leg's work
    reads its own rows (and last frame's joints), so legs run in any order.

    Parameters
    ----------
    legs : tuple of arrays, in :data:`LEG_ARRAYS` order
        As :func:`solve_and_clear` (``joints`` is still last frame's: read,
        then written with this frame's when the answer is :data:`DONE`;
        ``pole`` is written for the legs whose pole changed).
    work : tuple
        The :func:`scratch` that :func:`solve_and_clear` filled.
    ground : tuple or None
        As :func:`solve_and_clear`; None: no clearance pass.
    stragglers : bool
        The first call's answer was :data:`STRAGGLERS` (else :data:`IN_SOLID`:
        the depths in ``work`` are the chains').
    rest_local : (n, 3) float64
        The legs' rest feet in the body frame (``ik.leg_side``).
    reach : (n,) float64
    lift, clearance : float
        As :func:`solve_and_clear`.
    extra_rounds : int, fold_open : float, ring : int
        ``IK.extra_rounds``, ``IK.fold_open``, ``IK.ring``.
    tol : float
        Terrain accuracy of the depths.

    Returns
    -------
    answer : int
        :data:`DONE`, or :data:`REFUSED` where ``fabrik.solve`` would refuse
        a retry's start (last frame's pose not finite) or a candidate's pole:
        the joints are not written then (the numpy steps say what is wrong).
    """
    n = legs[6].shape[0]
    on = ground is not None
    cos_t, sin_t = ring_turns(int(ring))
    return _finish(n, *legs, rest_local, reach, bool(stragglers), on, float(lift), float(clearance),
                   *(ground if on else NO_GROUND), float(tol), int(extra_rounds), float(fold_open), cos_t, sin_t,
                   work[0], work[1], work[2], work[4])


def warmup() -> None:
    """Compile (or load) the kernel, serial and parallel, with and without a ground, warm and cold."""
    from arakne.systems.ground_data import sample_obstacles
    from arakne.systems.ground_service import Ground

    g = Ground.of(np.zeros((3, 3)), 4.0, sample_obstacles())
    p = g.packed
    for n in (1, _solve_clear.min_items):
        fwd = np.zeros((1, 3))
        fwd[0, 2] = 1.0
        up = np.zeros((1, 3))
        up[0, 1] = 1.0
        legs = (np.zeros((1, 3)), up, fwd, np.zeros((n, 3)), np.tile([[0.3, 0.5, 0.0]], (n, 1)),
                np.zeros(n, np.int64), np.full((n, 2), 0.5), np.tile([[0.6, -0.2, 0.0]], (n, 1)),
                np.full(n, 2, np.int64), np.full(n, 10, np.int64), np.full(n, 1e-3), np.empty((n, 3)),
                np.zeros((n, 3, 3)))
        work = scratch(n, 2)
        for ground, warm in ((None, False), ((g.heights, g.top, g.size, p.data, p.grid, p.start, p.items), True)):
            solve_and_clear(legs, work, ground, warm, 1e-3, 0.01)
            work[2][:] = 1.0  # every chain a straggler, every chain in a solid
            work[4][:] = 1.0
            for stragglers in (True, False):
                finish_legs(legs, work, ground, stragglers, np.zeros((n, 3)), np.ones(n), 1e-3, 0.01, 1, 0.25, 12)
