"""Batched FABRIK inverse kinematics with pole vectors (pure kernel).

This module holds no esper, pygame or OpenGL code: it is an array kernel that
solves ``n`` independent joint chains at once, compiled with numba.

The algorithm is the one of the Arakne report ("FabrIK implementation" and
"Needing a Pole vector"), for every chain:

1. If the target is at least the chain's full length away from the root, the
   bones are laid in a straight line from the root toward the target.
2. Otherwise, up to ``iterations`` times: a backward pass (the tip is put on
   the target, then each joint is pulled toward its child at its bone length,
   the root excluded), a forward pass (from the fixed root, each joint is
   pulled toward its parent at the parent bone's length), and a stop as soon
   as the tip is closer than ``tolerance`` to the target.
3. Pole step, for each inner joint ``i`` (1 .. nbones-1), in order: on the
   plane through ``joint[i-1]`` with normal ``joint[i+1] - joint[i-1]``, the
   pole and ``joint[i]`` are projected, and ``joint[i]`` is rotated about that
   normal (axis through ``joint[i-1]``) by the signed angle from the projected
   joint to the projected pole. Both of its bones keep their lengths exactly,
   and the tip does not move. A straight (fully stretched) chain is left as is.

Robustness additions (deterministic, documented on :func:`solve`): a vector
with no direction (coincident joints, target on the root, pole on the axis)
never yields a division by zero: a fallback direction is used or the pole
rotation is skipped, and a warm start whose inner joints all lie on the
root->target line (for instance a chain collapsed on its root), which the
FABRIK passes could never bend, is first re-seeded with a pose bent toward the
pole (or +y).

:func:`solve_from_pole` is :func:`solve` from the pose laid straight from each
root toward its pole (the IK stage's history-free start), the roots and poles
optionally placed from body frames, in one pass that also gives each tip's
miss.  The kernels take chains in blocks of :data:`BLOCK` (one call a block:
handing arrays to a compiled helper for every chain cost about as much as a
short chain's solve).  Within a block it solves :data:`LANES` chains side by
side (:func:`_vec_range`: structure-of-arrays scratch, the chain the innermost
loop, per-chain masks, so the square roots and divisions of independent chains
go through SIMD registers together instead of one long dependency chain after
the other); the rare chains that need a fallback direction, a re-seed, padding,
the straight layout or many iterations are solved by the scalar kernel, so the
results are bit for bit those of :func:`solve`.
"""

from __future__ import annotations

import math

import numpy as np
from arakne.systems.jit import njit, prange

from arakne.systems.tolerances import COLLINEAR_RTOL, EPS

__all__ = ["solve", "solve_from_pole", "chain_lengths_error", "bone_counts", "warmup"]

#: Below this many chains the single-threaded kernel is used (thread start-up
#: costs more than it saves on tiny batches).
PARALLEL_MIN_CHAINS = 256


# ---------------------------------------------------------------------------
# numba helpers (scalar, per chain)
# ---------------------------------------------------------------------------

@njit(cache=True, nogil=True)
def _perp_unit(ux, uy, uz, bx, by, bz, use_b):
    """Unit vector perpendicular to the unit vector u.

    Taken from b's component orthogonal to u when ``use_b`` and that component
    is not vanishing, else from +y, else +z, else +x (deterministic).
    """
    for attempt in range(4):
        if attempt == 0:
            if not use_b:
                continue
            cx, cy, cz = bx, by, bz
        elif attempt == 1:
            cx, cy, cz = 0.0, 1.0, 0.0
        elif attempt == 2:
            cx, cy, cz = 0.0, 0.0, 1.0
        else:
            cx, cy, cz = 1.0, 0.0, 0.0
        cn = math.sqrt(cx * cx + cy * cy + cz * cz)
        if cn <= 0.0:
            continue
        cx /= cn
        cy /= cn
        cz /= cn
        d = cx * ux + cy * uy + cz * uz
        px = cx - d * ux
        py = cy - d * uy
        pz = cz - d * uz
        pn = math.sqrt(px * px + py * py + pz * pz)
        if pn > 1e-6:
            return px / pn, py / pn, pz / pn
    return 0.0, 1.0, 0.0  # unreachable: +x, +z cannot both be parallel to u


@njit(cache=True, nogil=True)
def _fallback_dir(c, out, poles, has_pole, tiny):
    """Last-resort direction for one chain: toward the pole, else +y."""
    if has_pole:
        gx = poles[c, 0] - out[c, 0, 0]
        gy = poles[c, 1] - out[c, 0, 1]
        gz = poles[c, 2] - out[c, 0, 2]
        gn = math.sqrt(gx * gx + gy * gy + gz * gz)
        if gn > tiny:
            return gx / gn, gy / gn, gz / gn
    return 0.0, 1.0, 0.0


@njit(cache=True, nogil=True)
def _is_degenerate(c, out, m, tx, ty, tz, dist, lin):
    """True when FABRIK could not bend the warm start (all on one line)."""
    rx = out[c, 0, 0]
    ry = out[c, 0, 1]
    rz = out[c, 0, 2]
    lin2 = lin * lin
    have_axis = False
    ux = 0.0
    uy = 0.0
    uz = 0.0
    if dist > lin:
        ux = (tx - rx) / dist
        uy = (ty - ry) / dist
        uz = (tz - rz) / dist
        have_axis = True
    n_inner_off_root = 0
    for i in range(1, m):
        wx = out[c, i, 0] - rx
        wy = out[c, i, 1] - ry
        wz = out[c, i, 2] - rz
        w2 = wx * wx + wy * wy + wz * wz
        if w2 <= lin2:
            continue
        n_inner_off_root += 1
        if not have_axis:
            wn = math.sqrt(w2)
            ux = wx / wn
            uy = wy / wn
            uz = wz / wn
            have_axis = True
            continue
        d = wx * ux + wy * uy + wz * uz
        px = wx - d * ux
        py = wy - d * uy
        pz = wz - d * uz
        if px * px + py * py + pz * pz > lin2:
            return False
    if dist > lin:
        return True
    # Target on the root: a two-bone chain is always on one line; only re-seed
    # it when it is collapsed on the root.
    if m == 2:
        return n_inner_off_root == 0
    return True


@njit(cache=True, nogil=True)
def _reseed(c, out, lengths, m, full, tx, ty, tz, dist, poles, has_pole, tiny):
    """Replace a degenerate warm start by a pose bent toward the pole / +y."""
    rx = out[c, 0, 0]
    ry = out[c, 0, 1]
    rz = out[c, 0, 2]
    if has_pole:
        bx = poles[c, 0] - rx
        by = poles[c, 1] - ry
        bz = poles[c, 2] - rz
    else:
        bx = 0.0
        by = 1.0
        bz = 0.0
    wiggle = 0.0
    if dist > COLLINEAR_RTOL * full:
        ux = (tx - rx) / dist
        uy = (ty - ry) / dist
        uz = (tz - rz) / dist
        px, py, pz = _perp_unit(ux, uy, uz, bx, by, bz, True)
    else:
        # Target on the root: bend toward the pole, spread along a normal.
        gx, gy, gz = _fallback_dir(c, out, poles, has_pole, tiny)
        px, py, pz = gx, gy, gz
        ux, uy, uz = _perp_unit(px, py, pz, 0.0, 1.0, 0.0, False)
        wiggle = 0.25 * full
    cum = 0.0
    for i in range(1, m):
        cum += lengths[c, i - 1]
        t = cum / full
        a = dist * t + wiggle * math.sin(2.0 * math.pi * t)
        h = 0.5 * full * math.sin(math.pi * t)
        out[c, i, 0] = rx + a * ux + h * px
        out[c, i, 1] = ry + a * uy + h * py
        out[c, i, 2] = rz + a * uz + h * pz
    out[c, m, 0] = tx
    out[c, m, 1] = ty
    out[c, m, 2] = tz


@njit(cache=True, nogil=True)
def _forward(c, out, lengths, m, tx, ty, tz, poles, has_pole, tiny):
    """Forward pass: root fixed, each joint pulled toward its parent."""
    for i in range(m):
        ax = out[c, i, 0]
        ay = out[c, i, 1]
        az = out[c, i, 2]
        vx = out[c, i + 1, 0] - ax
        vy = out[c, i + 1, 1] - ay
        vz = out[c, i + 1, 2] - az
        d = math.sqrt(vx * vx + vy * vy + vz * vz)
        if not d > tiny:
            # coincident: head toward the target, else the fallback
            vx = tx - ax
            vy = ty - ay
            vz = tz - az
            d = math.sqrt(vx * vx + vy * vy + vz * vz)
            if not d > tiny:
                vx, vy, vz = _fallback_dir(c, out, poles, has_pole, tiny)
                d = 1.0
        s = lengths[c, i] / d
        out[c, i + 1, 0] = ax + vx * s
        out[c, i + 1, 1] = ay + vy * s
        out[c, i + 1, 2] = az + vz * s


#: chains per call of the block kernels: a parallel kernel runs blocks of chains, and a block is
#: one call (handing arrays to a compiled helper costs about as much as solving a short chain)
BLOCK = 64


@njit(cache=True, nogil=True)
def _solve_range(lo, hi, joints, lengths, targets, poles, has_pole, iters, tols, out):
    """Solve chains ``lo .. hi-1`` into ``out`` (see :func:`solve`), each on its own."""
    kp1 = out.shape[1]
    k = kp1 - 1
    for c in range(lo, hi):
        for j in range(kp1):
            out[c, j, 0] = joints[c, j, 0]
            out[c, j, 1] = joints[c, j, 1]
            out[c, j, 2] = joints[c, j, 2]
        m = 0
        full = 0.0
        for b in range(k):
            lb = lengths[c, b]
            if lb != 0.0:
                m = b + 1
            full += lb
        rx = out[c, 0, 0]
        ry = out[c, 0, 1]
        rz = out[c, 0, 2]
        if m == 0 or not full > 0.0:
            for j in range(1, kp1):
                out[c, j, 0] = rx
                out[c, j, 1] = ry
                out[c, j, 2] = rz
            continue
        tiny = EPS * full
        tx = targets[c, 0]
        ty = targets[c, 1]
        tz = targets[c, 2]
        dx = tx - rx
        dy = ty - ry
        dz = tz - rz
        dist = math.sqrt(dx * dx + dy * dy + dz * dz)

        if dist >= full:
            # A. out of reach: straight line from the root toward the target
            ux = dx / dist
            uy = dy / dist
            uz = dz / dist
            cum = 0.0
            for i in range(m):
                cum += lengths[c, i]
                out[c, i + 1, 0] = rx + ux * cum
                out[c, i + 1, 1] = ry + uy * cum
                out[c, i + 1, 2] = rz + uz * cum
        else:
            # B. within reach: FABRIK iterations from the warm start
            if m >= 2 and _is_degenerate(c, out, m, tx, ty, tz, dist,
                                         COLLINEAR_RTOL * full):
                _reseed(c, out, lengths, m, full, tx, ty, tz, dist, poles,
                        has_pole, tiny)
            n_it = iters[c]
            tol = tols[c]
            tol2 = tol * tol
            for _ in range(n_it):
                # backward: tip on the target, each joint toward its child
                out[c, m, 0] = tx
                out[c, m, 1] = ty
                out[c, m, 2] = tz
                for i in range(m - 1, 0, -1):
                    bx = out[c, i + 1, 0]
                    by = out[c, i + 1, 1]
                    bz = out[c, i + 1, 2]
                    vx = out[c, i, 0] - bx
                    vy = out[c, i, 1] - by
                    vz = out[c, i, 2] - bz
                    d = math.sqrt(vx * vx + vy * vy + vz * vz)
                    if not d > tiny:
                        # coincident with its child: head back toward the root
                        vx = rx - bx
                        vy = ry - by
                        vz = rz - bz
                        d = math.sqrt(vx * vx + vy * vy + vz * vz)
                        if not d > tiny:
                            vx, vy, vz = _fallback_dir(c, out, poles, has_pole,
                                                       tiny)
                            d = 1.0
                    s = lengths[c, i] / d
                    out[c, i, 0] = bx + vx * s
                    out[c, i, 1] = by + vy * s
                    out[c, i, 2] = bz + vz * s
                # forward: root fixed (_forward, written out: no call in the loop)
                for i in range(m):
                    ax = out[c, i, 0]
                    ay = out[c, i, 1]
                    az = out[c, i, 2]
                    vx = out[c, i + 1, 0] - ax
                    vy = out[c, i + 1, 1] - ay
                    vz = out[c, i + 1, 2] - az
                    d = math.sqrt(vx * vx + vy * vy + vz * vz)
                    if not d > tiny:
                        vx = tx - ax
                        vy = ty - ay
                        vz = tz - az
                        d = math.sqrt(vx * vx + vy * vy + vz * vz)
                        if not d > tiny:
                            vx, vy, vz = _fallback_dir(c, out, poles, has_pole, tiny)
                            d = 1.0
                    s = lengths[c, i] / d
                    out[c, i + 1, 0] = ax + vx * s
                    out[c, i + 1, 1] = ay + vy * s
                    out[c, i + 1, 2] = az + vz * s
                ex = out[c, m, 0] - tx
                ey = out[c, m, 1] - ty
                ez = out[c, m, 2] - tz
                if ex * ex + ey * ey + ez * ez < tol2:
                    break
            if n_it <= 0:
                # no iteration asked: still put the warm start on the bone lengths
                _forward(c, out, lengths, m, tx, ty, tz, poles, has_pole, tiny)

            # pole step on the inner joints
            if has_pole:
                qx0 = poles[c, 0]
                qy0 = poles[c, 1]
                qz0 = poles[c, 2]
                for i in range(1, m):
                    ax = out[c, i - 1, 0]
                    ay = out[c, i - 1, 1]
                    az = out[c, i - 1, 2]
                    nx = out[c, i + 1, 0] - ax
                    ny = out[c, i + 1, 1] - ay
                    nz = out[c, i + 1, 2] - az
                    nn = math.sqrt(nx * nx + ny * ny + nz * nz)
                    if not nn > tiny:
                        continue
                    nx /= nn
                    ny /= nn
                    nz /= nn
                    vx = out[c, i, 0] - ax
                    vy = out[c, i, 1] - ay
                    vz = out[c, i, 2] - az
                    a = vx * nx + vy * ny + vz * nz
                    px = vx - a * nx
                    py = vy - a * ny
                    pz = vz - a * nz
                    r = math.sqrt(px * px + py * py + pz * pz)
                    if not r > tiny:
                        continue  # joint on the axis (straight here): no plane
                    qx = qx0 - ax
                    qy = qy0 - ay
                    qz = qz0 - az
                    qa = qx * nx + qy * ny + qz * nz
                    qx -= qa * nx
                    qy -= qa * ny
                    qz -= qa * nz
                    qn = math.sqrt(qx * qx + qy * qy + qz * qz)
                    if not qn > tiny:
                        continue  # pole on the axis: no preferred side
                    # rotating the projected joint onto the projected pole's
                    # direction about the normal == rotating by the signed angle
                    s = r / qn
                    out[c, i, 0] = ax + a * nx + qx * s
                    out[c, i, 1] = ay + a * ny + qy * s
                    out[c, i, 2] = az + a * nz + qz * s

        # padding joints sit on the tip
        for j in range(m + 1, kp1):
            out[c, j, 0] = out[c, m, 0]
            out[c, j, 1] = out[c, m, 1]
            out[c, j, 2] = out[c, m, 2]


@njit(cache=True, nogil=True)
def _solve_serial(joints, lengths, targets, poles, has_pole, iters, tols, out):
    _solve_range(0, out.shape[0], joints, lengths, targets, poles, has_pole, iters, tols, out)


@njit(cache=True, nogil=True, parallel=True)
def _solve_parallel(joints, lengths, targets, poles, has_pole, iters, tols,
                    out):
    n = out.shape[0]
    for b in prange((n + BLOCK - 1) // BLOCK):
        _solve_range(b * BLOCK, min(n, (b + 1) * BLOCK), joints, lengths, targets, poles, has_pole, iters,
                     tols, out)


# ---------------------------------------------------------------------------
# public API
# ---------------------------------------------------------------------------

def _per_chain(value, n, dtype, name):
    arr = np.asarray(value)
    if arr.ndim == 0:
        return np.full(n, arr.item(), dtype=dtype)
    if arr.shape != (n,):
        raise ValueError(f"{name} must be a scalar or have shape ({n},), "
                         f"got shape {arr.shape}")
    return np.ascontiguousarray(arr, dtype=dtype)


def _as_float_array(value, shape, name):
    arr = np.ascontiguousarray(value, dtype=np.float64)
    if arr.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite")
    return arr


def solve(joints, lengths, targets, poles=None, iterations=10, tolerance=1e-3,
          out=None):
    """Solve a batch of FABRIK chains with optional pole vectors.

    Parameters
    ----------
    joints : array_like, shape (n, k+1, 3), float64
        Current joint positions of each chain, root to tip: the warm start.
        ``joints[:, 0]`` is the root of each chain and is never moved.
    lengths : array_like, shape (n, k), float64
        Bone lengths, ``lengths[c, i]`` = length between joints ``i`` and
        ``i+1`` of chain ``c``; must be finite and >= 0. Zeros at the end of
        a row are padding, so chains of different bone counts share a batch:
        row ``c`` has ``nbones = 1 + index of its last nonzero length`` real
        bones (see :func:`bone_counts`) and its padding joints
        ``nbones+1 .. k`` are returned equal to its tip. A zero inside a row
        is a real bone of length zero (its two joints coincide). A row of
        zeros is a chain of no bone: every joint is put on the root.
    targets : array_like, shape (n, 3), float64
        Target of each chain's tip.
    poles : array_like, shape (n, 3), float64, optional
        Pole of each chain: inner joints are turned toward it. ``None`` skips
        the pole step.
    iterations : int or array_like of int, shape (n,)
        Maximum FABRIK iterations (>= 0) per chain. With 0, the warm start is
        only put back on the bone lengths (one forward pass) before the pole
        step.
    tolerance : float or array_like of float, shape (n,)
        A chain stops iterating once ``|tip - target| < tolerance`` (>= 0).
    out : ndarray, shape (n, k+1, 3), float64, C-contiguous, optional
        Where to write the result. May be ``joints`` itself (in-place solve);
        other partial overlaps with the inputs are not supported.

    Returns
    -------
    ndarray, shape (n, k+1, 3), float64
        The solved joints (``out`` when given).

    Notes
    -----
    Per chain, with ``L`` the full length and ``r`` the root:

    * ``|target - r| >= L``: the bones are laid straight from ``r`` toward the
      target, the tip ``L`` away from ``r``; the pole is not used (a straight
      chain has no plane to turn in).
    * otherwise, FABRIK iterations then the pole step (module docstring).
      Targets closer than the chain can fold (inside its inner radius) are
      not reachable; the chain then runs all its iterations.

    Robustness: every bone keeps its length to ``BONE_LENGTH_RTOL`` (the last
    pass is always a forward pass or the straight layout, and the pole step
    is an exact rotation). A joint with no direction to its neighbour is sent
    toward the root (backward pass) or the target (forward pass), else toward
    the pole, else +y. A pole on a joint's axis, or a joint on its axis, skips
    that joint's pole rotation. If all inner joints of the warm start lie on
    the root->target line (within ``COLLINEAR_RTOL * L``; e.g. a chain
    collapsed on its root), the warm start is replaced by a pose bent toward
    the pole (or +y) since FABRIK could not leave that line. Finite inputs
    always give finite outputs; results are deterministic and each chain's
    result does not depend on the other chains of the batch.

    Raises
    ------
    ValueError
        On wrong shapes, non-finite inputs, negative lengths, negative
        iterations or tolerance.
    """
    joints = np.asarray(joints)
    if joints.ndim != 3 or joints.shape[2] != 3 or joints.shape[1] < 1:
        raise ValueError(f"joints must have shape (n, k+1, 3), "
                         f"got {joints.shape}")
    n, kp1, _ = joints.shape
    k = kp1 - 1
    joints = _as_float_array(joints, (n, kp1, 3), "joints")
    lengths = _as_float_array(lengths, (n, k), "lengths")
    if (lengths < 0.0).any():
        raise ValueError("lengths must be >= 0")
    targets = _as_float_array(targets, (n, 3), "targets")
    if poles is None:
        has_pole = False
        poles_arr = np.zeros((1, 3))
    else:
        has_pole = True
        poles_arr = _as_float_array(poles, (n, 3), "poles")
    iters = _per_chain(iterations, n, np.int64, "iterations")
    if (iters < 0).any():
        raise ValueError("iterations must be >= 0")
    tols = _per_chain(tolerance, n, np.float64, "tolerance")
    if not np.isfinite(tols).all() or (tols < 0.0).any():
        raise ValueError("tolerance must be finite and >= 0")
    if out is None:
        out = np.empty((n, kp1, 3), dtype=np.float64)
    else:
        if (not isinstance(out, np.ndarray) or out.dtype != np.float64
                or out.shape != (n, kp1, 3) or not out.flags.c_contiguous
                or not out.flags.writeable):
            raise ValueError(f"out must be a writeable C-contiguous float64 "
                             f"array of shape {(n, kp1, 3)}")
    if n == 0:
        return out
    kernel = _solve_parallel if n >= PARALLEL_MIN_CHAINS else _solve_serial
    kernel(joints, lengths, targets, poles_arr, has_pole, iters, tols, out)
    return out


def bone_counts(lengths):
    """Number of real bones of each chain (trailing zero lengths are padding).

    Parameters
    ----------
    lengths : array_like, shape (n, k)

    Returns
    -------
    ndarray, shape (n,), int64
        ``1 + index of the last nonzero length`` of each row, 0 for a row of
        zeros.
    """
    lengths = np.asarray(lengths, dtype=np.float64)
    nz = lengths != 0.0
    k = lengths.shape[1]
    last = k - np.argmax(nz[:, ::-1], axis=1)
    return np.where(nz.any(axis=1), last, 0).astype(np.int64)


def chain_lengths_error(joints, lengths):
    """Relative bone-length error of each chain.

    Parameters
    ----------
    joints : array_like, shape (n, k+1, 3)
    lengths : array_like, shape (n, k)

    Returns
    -------
    ndarray, shape (n,), float64
        ``max_i |(|j[i+1]-j[i]| - lengths[i])| / max(lengths[i], 1)`` per
        chain, padding included (a padding bone must have length 0); compare
        with ``tolerances.BONE_LENGTH_RTOL``.
    """
    joints = np.asarray(joints, dtype=np.float64)
    lengths = np.asarray(lengths, dtype=np.float64)
    got = np.linalg.norm(np.diff(joints, axis=1), axis=2)
    err = np.abs(got - lengths) / np.maximum(lengths, 1.0)
    if err.shape[1] == 0:
        return np.zeros(err.shape[0])
    return err.max(axis=1)


# ---------------------------------------------------------------------------
# legs from the pole pose (one pass: roots and poles, start pose, solve, miss)
# ---------------------------------------------------------------------------

#: chains per group of the vectorised solve (:func:`_vec_range`): the chains of a group are
#: solved side by side, the chain the innermost loop, so the compiler packs their square roots
#: and divisions into SIMD registers; a group iterates until its last chain is done
LANES = 16

#: iterations the vectorised solve runs at most on a group; a chain still iterating then
#: (rare: the legs converge in 2-5) is solved again by the scalar kernel
LANE_ITERS = 6

# Measured (10 000 spiders on the plane, frame 30, 80 000 legs of 3 bones), tried and not kept:
# 98.7 % of the legs stop after exactly 2 iterations (the rest after 3), so a group of 16 runs
# 2.10 iterations on average for 2.01 needed: refilling finished lanes could save 4 % at most.
# Building the start pose in the lanes' scratch (no write of ``out`` and gather back, the miss
# from the lanes), lane loops over a fixed LANES trip count (padding lanes flagged), LANES 24 or
# 32 and LANE_ITERS 8 all gave the same joints to the bit but no time beyond the noise (+-3 %);
# LANES 8 is about 35 % slower.


def _vec_range_as_python(lo, hi, out, lengths, targets, poles, iters, tols, skip, redo):
    """:func:`_vec_range` while the kernels run as Python: every chain goes to the scalar solve.

    That solve from the start pose gives the lanes' result bit for bit
    (tested); the lanes' own arithmetic relies on numpy's division by zero.
    """
    redo[:] = True


@njit(cache=True, nogil=True, error_model="numpy", python=_vec_range_as_python)
def _vec_range(lo, hi, out, lengths, targets, poles, iters, tols, skip, redo):
    """Solve the plain chains of ``lo .. hi-1`` side by side, :data:`LANES` at a time.

    ``out`` holds each chain's start pose (as :func:`_solve_range` takes it, poles on). A chain
    is plain when it is not ``skip``, all its bones are real (``lengths[c, k-1] != 0``), its
    target is within reach, it has at least one iteration, its start is off the root->target
    line (:func:`_is_degenerate` false at its first inner joint), and no vector of its passes
    is shorter than ``tiny`` (no fallback direction needed). A plain chain's result, written
    into ``out``, is bit for bit the one of :func:`_solve_range`: the same operations in the
    same order, a lane left as is once its chain has converged or used its iterations. Any
    other chain is flagged in ``redo`` (its ``out`` rows left as they were) for the scalar
    kernel. The loops over the lanes have no branch (selects) so they compile to SIMD code.

    Parameters
    ----------
    lo, hi : int
        The chains (``hi - lo`` of them) to solve.
    out : (n, k+1, 3) float64, k >= 2
        Start poses in, solved chains out.
    lengths : (n, k) float64
    targets, poles : (n, 3) float64
    iters : (n,) int64
    tols : (n,) float64
    skip : (n,) bool
        Chains left to the scalar kernel (bad inputs).
    redo : (hi - lo,) bool
        Out: ``redo[c - lo]`` is True for the chains the scalar kernel must solve.
    """
    kp1 = out.shape[1]
    k = kp1 - 1
    W = LANES
    x = np.empty((kp1, W))
    y = np.empty((kp1, W))
    z = np.empty((kp1, W))
    ln = np.empty((k, W))
    lane = np.empty((12, W))  # per-lane scalars, one row each
    tx = lane[0]
    ty = lane[1]
    tz = lane[2]
    qx0 = lane[3]
    qy0 = lane[4]
    qz0 = lane[5]
    tiny = lane[6]
    tol2 = lane[7]
    full = lane[8]
    cx = lane[9]  # the child joint of the backward pass
    cy = lane[10]
    cz = lane[11]
    nit = np.empty(W, np.int64)
    act = np.empty(W, np.bool_)
    flg = np.empty(W, np.bool_)
    nan = np.nan
    for c0 in range(lo, hi, W):
        nc = min(W, hi - c0)
        for l in range(nc):
            c = c0 + l
            oc = out[c]
            for j in range(kp1):
                x[j, l] = oc[j, 0]
                y[j, l] = oc[j, 1]
                z[j, l] = oc[j, 2]
            lc = lengths[c]
            for b in range(k):
                ln[b, l] = lc[b]
            tc = targets[c]
            tx[l] = tc[0]
            ty[l] = tc[1]
            tz[l] = tc[2]
            pc = poles[c]
            qx0[l] = pc[0]
            qy0[l] = pc[1]
            qz0[l] = pc[2]
            nit[l] = iters[c]
            tol2[l] = tols[c] * tols[c]
            flg[l] = skip[c]
        # which lanes are plain (the tests of _solve_range and _is_degenerate, same arithmetic)
        for l in range(nc):
            full[l] = 0.0
        for b in range(k):
            lb = ln[b]
            for l in range(nc):
                full[l] += lb[l]
        x0 = x[0]
        y0 = y[0]
        z0 = z[0]
        x1 = x[1]
        y1 = y[1]
        z1 = z[1]
        lk = ln[k - 1]
        for l in range(nc):
            tiny[l] = EPS * full[l]
            rx = x0[l]
            ry = y0[l]
            rz = z0[l]
            dx = tx[l] - rx
            dy = ty[l] - ry
            dz = tz[l] - rz
            dist = math.sqrt(dx * dx + dy * dy + dz * dz)
            lin = COLLINEAR_RTOL * full[l]
            lin2 = lin * lin
            ux = (tx[l] - rx) / dist
            uy = (ty[l] - ry) / dist
            uz = (tz[l] - rz) / dist
            wx = x1[l] - rx
            wy = y1[l] - ry
            wz = z1[l] - rz
            w2 = wx * wx + wy * wy + wz * wz
            d = wx * ux + wy * uy + wz * uz
            px = wx - d * ux
            py = wy - d * uy
            pz = wz - d * uz
            plain = ((lk[l] != 0.0) & (full[l] > 0.0) & (dist < full[l]) & (nit[l] > 0) & (dist > lin)
                     & (w2 > lin2) & (px * px + py * py + pz * pz > lin2))
            flg[l] = flg[l] | (not plain)
            act[l] = not flg[l]
        xk = x[k]
        yk = y[k]
        zk = z[k]
        it = 0
        while True:
            going = False
            for l in range(nc):
                going = going | act[l]
            if not going:
                break
            if it == LANE_ITERS:
                for l in range(nc):
                    flg[l] = flg[l] | act[l]
                break
            # backward: tip on the target, each joint toward its child. A vector shorter than
            # tiny (the scalar kernel's fallback) puts NaN on the joint: it reaches the tip.
            for l in range(nc):
                a = act[l]
                xk[l] = tx[l] if a else xk[l]
                yk[l] = ty[l] if a else yk[l]
                zk[l] = tz[l] if a else zk[l]
            for l in range(nc):
                cx[l] = xk[l]
                cy[l] = yk[l]
                cz[l] = zk[l]
            for ii in range(k - 1):  # i = k-1 .. 1 (a descending range does not vectorise)
                i = k - 1 - ii
                xi = x[i]
                yi = y[i]
                zi = z[i]
                li = ln[i]
                for l in range(nc):
                    bx = cx[l]
                    by = cy[l]
                    bz = cz[l]
                    vx = xi[l] - bx
                    vy = yi[l] - by
                    vz = zi[l] - bz
                    d = math.sqrt(vx * vx + vy * vy + vz * vz)
                    s = li[l] / d
                    s = s if d > tiny[l] else nan
                    a = act[l]
                    nx = bx + vx * s if a else xi[l]
                    ny = by + vy * s if a else yi[l]
                    nz = bz + vz * s if a else zi[l]
                    xi[l] = nx
                    yi[l] = ny
                    zi[l] = nz
                    cx[l] = nx
                    cy[l] = ny
                    cz[l] = nz
            # forward: root fixed, each joint toward its parent
            for i in range(k):
                xa = x[i]
                ya = y[i]
                za = z[i]
                xi = x[i + 1]
                yi = y[i + 1]
                zi = z[i + 1]
                li = ln[i]
                for l in range(nc):
                    ax = xa[l]
                    ay = ya[l]
                    az = za[l]
                    vx = xi[l] - ax
                    vy = yi[l] - ay
                    vz = zi[l] - az
                    d = math.sqrt(vx * vx + vy * vy + vz * vz)
                    s = li[l] / d
                    s = s if d > tiny[l] else nan
                    a = act[l]
                    xi[l] = ax + vx * s if a else xi[l]
                    yi[l] = ay + vy * s if a else yi[l]
                    zi[l] = az + vz * s if a else zi[l]
            for l in range(nc):
                ex = xk[l] - tx[l]
                ey = yk[l] - ty[l]
                ez = zk[l] - tz[l]
                e2 = ex * ex + ey * ey + ez * ez
                # e2 is NaN (not < tol2) on a lane that needed the fallback: it stops there
                act[l] = act[l] & (not e2 < tol2[l]) & (it + 1 < nit[l]) & (e2 == e2)
            it += 1
        # pole step on the inner joints (a joint is left as is where _solve_range skips it)
        for i in range(1, k):
            xa = x[i - 1]
            ya = y[i - 1]
            za = z[i - 1]
            xi = x[i]
            yi = y[i]
            zi = z[i]
            xb = x[i + 1]
            yb = y[i + 1]
            zb = z[i + 1]
            for l in range(nc):
                ax = xa[l]
                ay = ya[l]
                az = za[l]
                nx = xb[l] - ax
                ny = yb[l] - ay
                nz = zb[l] - az
                nn = math.sqrt(nx * nx + ny * ny + nz * nz)
                nx /= nn
                ny /= nn
                nz /= nn
                vx = xi[l] - ax
                vy = yi[l] - ay
                vz = zi[l] - az
                a = vx * nx + vy * ny + vz * nz
                px = vx - a * nx
                py = vy - a * ny
                pz = vz - a * nz
                r = math.sqrt(px * px + py * py + pz * pz)
                qx = qx0[l] - ax
                qy = qy0[l] - ay
                qz = qz0[l] - az
                qa = qx * nx + qy * ny + qz * nz
                qx -= qa * nx
                qy -= qa * ny
                qz -= qa * nz
                qn = math.sqrt(qx * qx + qy * qy + qz * qz)
                s = r / qn
                turn = (nn > tiny[l]) & (r > tiny[l]) & (qn > tiny[l])
                xi[l] = ax + a * nx + qx * s if turn else xi[l]
                yi[l] = ay + a * ny + qy * s if turn else yi[l]
                zi[l] = az + a * nz + qz * s if turn else zi[l]
        for l in range(nc):
            c = c0 + l
            e = xk[l]
            flag = flg[l] | (e != e) | (yk[l] != yk[l]) | (zk[l] != zk[l])
            redo[c - lo] = flag
            if not flag:
                for j in range(kp1):
                    out[c, j, 0] = x[j, l]
                    out[c, j, 1] = y[j, l]
                    out[c, j, 2] = z[j, l]


@njit(cache=True, nogil=True)
def _pole_range(lo, hi, from_body, pos, up, fwd, root_local, pole_local, owner,
                roots, poles, lengths, targets, nbones, iters, tols, out,
                miss, bad):
    """Chains ``lo .. hi-1`` of :func:`solve_from_pole`: start pose, solve, miss."""
    kp1 = out.shape[1]
    for c in range(lo, hi):
        if from_body:
            # frames.body_to_world of root_local and root_local + pole_local,
            # the same arithmetic in the same order (bit-identical)
            o = owner[c]
            lx = up[o, 1] * fwd[o, 2] - up[o, 2] * fwd[o, 1]
            ly = up[o, 2] * fwd[o, 0] - up[o, 0] * fwd[o, 2]
            lz = up[o, 0] * fwd[o, 1] - up[o, 1] * fwd[o, 0]
            a = root_local[c, 0]
            b = root_local[c, 1]
            f = root_local[c, 2]
            pa = a + pole_local[c, 0]
            pb = b + pole_local[c, 1]
            pf = f + pole_local[c, 2]
            roots[c, 0] = pos[o, 0] + (lx * a + up[o, 0] * b + fwd[o, 0] * f)
            roots[c, 1] = pos[o, 1] + (ly * a + up[o, 1] * b + fwd[o, 1] * f)
            roots[c, 2] = pos[o, 2] + (lz * a + up[o, 2] * b + fwd[o, 2] * f)
            poles[c, 0] = pos[o, 0] + (lx * pa + up[o, 0] * pb + fwd[o, 0] * pf)
            poles[c, 1] = pos[o, 1] + (ly * pa + up[o, 1] * pb + fwd[o, 1] * pf)
            poles[c, 2] = pos[o, 2] + (lz * pa + up[o, 2] * pb + fwd[o, 2] * pf)
        rx = roots[c, 0]
        ry = roots[c, 1]
        rz = roots[c, 2]
        # the start pose: straight from the root toward the pole (+y if on it)
        dx = poles[c, 0] - rx
        dy = poles[c, 1] - ry
        dz = poles[c, 2] - rz
        nrm = math.sqrt(dx * dx + dy * dy + dz * dz)
        if nrm > 1e-9:
            s = max(nrm, 1e-12)
            dx /= s
            dy /= s
            dz /= s
        else:
            dx = 0.0
            dy = 1.0
            dz = 0.0
        ok = True
        cum = 0.0
        for j in range(kp1):
            if j > 0:
                lb = lengths[c, j - 1]
                if not (lb >= 0.0 and math.isfinite(lb)):
                    ok = False
                cum += lb
            x = rx + cum * dx
            y = ry + cum * dy
            z = rz + cum * dz
            if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
                ok = False
            out[c, j, 0] = x
            out[c, j, 1] = y
            out[c, j, 2] = z
        for d in range(3):
            if not (math.isfinite(targets[c, d]) and math.isfinite(poles[c, d])):
                ok = False
        if iters[c] < 0 or not (tols[c] >= 0.0 and math.isfinite(tols[c])):
            ok = False
        bad[c] = not ok
    if kp1 >= 3:
        # the plain chains side by side (SIMD), the others one by one from their start pose
        redo = np.empty(hi - lo, np.bool_)
        _vec_range(lo, hi, out, lengths, targets, poles, iters, tols, bad, redo)
        for c in range(lo, hi):
            if redo[c - lo]:
                _solve_range(c, c + 1, out, lengths, targets, poles, True, iters, tols, out)
    else:
        _solve_range(lo, hi, out, lengths, targets, poles, True, iters, tols, out)
    for c in range(lo, hi):
        t = nbones[c]
        ex = out[c, t, 0] - targets[c, 0]
        ey = out[c, t, 1] - targets[c, 1]
        ez = out[c, t, 2] - targets[c, 2]
        miss[c] = math.sqrt(ex * ex + ey * ey + ez * ez)


@njit(cache=True, nogil=True)
def _pole_serial(from_body, pos, up, fwd, root_local, pole_local, owner,
                 roots, poles, lengths, targets, nbones, iters, tols, out,
                 miss, bad):
    _pole_range(0, out.shape[0], from_body, pos, up, fwd, root_local, pole_local, owner, roots, poles,
                lengths, targets, nbones, iters, tols, out, miss, bad)


@njit(cache=True, nogil=True, parallel=True)
def _pole_parallel(from_body, pos, up, fwd, root_local, pole_local, owner,
                   roots, poles, lengths, targets, nbones, iters, tols, out,
                   miss, bad):
    n = out.shape[0]
    for b in prange((n + BLOCK - 1) // BLOCK):
        _pole_range(b * BLOCK, min(n, (b + 1) * BLOCK), from_body, pos, up, fwd, root_local, pole_local,
                    owner, roots, poles, lengths, targets, nbones, iters, tols, out, miss, bad)


def _f8(a, shape):
    """``a`` as a C-contiguous float64 array of ``shape`` (ValueError otherwise)."""
    a = np.ascontiguousarray(a, dtype=np.float64)
    if a.shape != shape:
        raise ValueError(f"expected shape {shape}, got {a.shape}")
    return a


def solve_from_pole(roots, poles, lengths, targets, nbones, iterations,
                    tolerance, body=None):
    """Solve chains from the pose laid straight from each root toward its pole.

    The same result as ``solve(start, lengths, targets, poles, iterations,
    tolerance)`` with ``start`` the straight pose (root + cumulated length
    times the unit root->pole direction, +y when the pole is on the root),
    in one pass over the chains with no (n, k+1, 3) temporaries, and the
    tip-to-target distance of each solved chain.

    Parameters
    ----------
    roots, poles : (n, 3) float64
        Roots and poles of the chains; with ``body`` given they are outputs
        (written in place, C-contiguous float64 arrays).
    lengths : (n, k) float64
    targets : (n, 3) float64
    nbones : (n,) int
        Real bones of each chain (the tip is ``joints[c, nbones[c]]``).
    iterations : (n,) int
    tolerance : (n,) float64
    body : tuple (pos, up, forward, root_local, pole_local, owner), optional
        Body frames ``(s, 3)`` and body-frame points ``(n, 3)`` with the body
        row ``owner`` ``(n,)`` of each chain: then ``roots`` is
        ``frames.body_to_world(pos, up, forward, root_local, owner)`` and
        ``poles`` the same of ``root_local + pole_local`` (bit-identical).

    Returns
    -------
    joints : (n, k+1, 3) float64
    miss : (n,) float64
        ``|joints[c, nbones[c]] - targets[c]|``.
    bad : (n,) bool
        Chains whose inputs :func:`solve` would refuse (non-finite, negative
        lengths, iterations or tolerance); their results are meaningless.
    """
    lengths = np.ascontiguousarray(lengths, dtype=np.float64)
    n, k = lengths.shape
    targets = _f8(targets, (n, 3))
    nb = np.ascontiguousarray(nbones, dtype=np.int64).reshape(-1)
    iters = _per_chain(iterations, n, np.int64, "iterations")
    tols = _per_chain(tolerance, n, np.float64, "tolerance")
    if nb.shape != (n,) or (n and (nb.min() < 0 or nb.max() > k)):
        raise ValueError(f"nbones must be ({n},) in [0, {k}]")
    if body is None:
        from_body = False
        roots = _f8(roots, (n, 3))
        poles = _f8(poles, (n, 3))
        pos = up = fwd = root_local = pole_local = np.zeros((1, 3))
        owner = np.zeros(1, np.int64)
    else:
        from_body = True
        for name, a in (("roots", roots), ("poles", poles)):
            if (not isinstance(a, np.ndarray) or a.dtype != np.float64 or a.shape != (n, 3)
                    or not a.flags.c_contiguous or not a.flags.writeable):
                raise ValueError(f"{name} must be a writeable C-contiguous float64 ({n}, 3) array")
        pos, up, fwd, root_local, pole_local, owner = body
        pos, up, fwd = (np.ascontiguousarray(v, np.float64).reshape(-1, 3) for v in (pos, up, fwd))
        root_local = _f8(root_local, (n, 3))
        pole_local = _f8(pole_local, (n, 3))
        owner = np.ascontiguousarray(owner, np.int64).reshape(-1)
        if owner.shape != (n,) or (n and (owner.min() < 0 or owner.max() >= len(pos))):
            raise ValueError(f"owner must be ({n},) rows of the {len(pos)} bodies")
        if up.shape != pos.shape or fwd.shape != pos.shape:
            raise ValueError("pos, up and forward must have the same shape")
    out = np.empty((n, k + 1, 3))
    miss = np.empty(n)
    bad = np.zeros(n, dtype=np.bool_)
    if n:
        kernel = _pole_parallel if n >= PARALLEL_MIN_CHAINS else _pole_serial
        kernel(from_body, pos, up, fwd, root_local, pole_local, owner, roots, poles, lengths, targets,
               nb, iters, tols, out, miss, bad)
    return out, miss, bad


def warmup():
    """Compile (or load from numba's cache) every kernel (serial and parallel) on tiny batches."""
    j = np.zeros((1, 3, 3))
    ln = np.array([[1.0, 1.0]])
    t = np.array([[1.0, 0.5, 0.0]])
    solve(j, ln, t, poles=np.array([[0.0, 2.0, 0.0]]))
    jj = np.zeros((PARALLEL_MIN_CHAINS, 3, 3))
    solve(jj, np.ones((PARALLEL_MIN_CHAINS, 2)),
          np.tile(t, (PARALLEL_MIN_CHAINS, 1)))
    for n in (1, PARALLEL_MIN_CHAINS):  # the serial kernel and the parallel one
        roots = np.zeros((n, 3))
        poles = np.tile([[0.0, 2.0, 0.0]], (n, 1))
        args = (np.ones((n, 2)), np.tile(t, (n, 1)), np.full(n, 2), np.full(n, 10), np.full(n, 1e-3))
        solve_from_pole(roots, poles, *args)
        body = (np.zeros((1, 3)), [[0.0, 1.0, 0.0]], [[0.0, 0.0, 1.0]], roots, poles, np.zeros(n, np.int64))
        solve_from_pole(np.empty((n, 3)), np.empty((n, 3)), *args, body=body)
