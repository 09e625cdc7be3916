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
side (:func:`vec_range`: structure-of-arrays scratch, the chain the innermost
loop, per-chain masks, so the square roots and divisions of independent chains
go through SIMD registers together instead of one long dependency chain after
the other); the rare chains that need a fallback direction, a re-seed, padding,
the straight layout or many iterations are solved by the scalar kernel, so the
results are bit for bit those of :func:`solve`.  Given last frame's joints, it
starts the chains that barely moved from them instead, in lanes of their own
(the IK stage's warm start, ``IK.warm_start`` of :mod:`systems.params`, off by
default).

The kernels: ``systems.fabrik_passes`` (the scalar passes) and
``systems.fabrik_lanes`` (the vectorised solve from the pole pose).
"""

from __future__ import annotations

import numpy as np

from arakne.systems.fabrik_lanes import LANE_ITERS, LANES, solve_pole_chains, vec_range
from arakne.systems.fabrik_passes import BLOCK, solve_chains, solve_range

__all__ = ["solve", "solve_from_pole", "chain_lengths_error", "bone_counts", "warmup"]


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
    solve_chains(n, joints, lengths, targets, poles_arr, has_pole, iters, tols, out)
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


def _f8(a, shape):
    """``a`` as a C-contiguous float64 array of ``shape`` (ValueError otherwise)."""
    a = np.ascontiguousarray(a, dtype=np.float64)
    if a.shape != shape:
        raise ValueError(f"expected shape {shape}, got {a.shape}")
    return a


def solve_from_pole(roots, poles, lengths, targets, nbones, iterations,
                    tolerance, body=None, prev=None):
    """Solve chains from the pose laid straight from each root toward its pole, or warm.

    The same result as ``solve(start, lengths, targets, poles, iterations,
    tolerance)`` with ``start`` the straight pose (root + cumulated length
    times the unit root->pole direction, +y when the pole is on the root),
    in one pass over the chains with no (n, k+1, 3) temporaries, and the
    tip-to-target distance of each solved chain.

    With ``prev`` (last frame's joints), a chain that barely moved since
    (``tolerances.WARM_*``: its root and target near last frame's root and
    tip, last frame's bones at their lengths, all its bones real, k >= 2)
    starts instead from ``prev`` moved with its root: the same FABRIK passes,
    stopped at the tolerance (a planted leg under a walking body converges in
    one iteration instead of two or three), then the pole step. A warm chain
    that needs a fallback direction or more than ``LANE_ITERS`` iterations is
    solved cold. The result then depends on ``prev`` (deterministically): it
    is a solve within the tolerance, knees turned toward the poles, bones at
    their lengths, but not bit for bit the cold one.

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
    prev : (n, k+1, 3) float64, optional
        Last frame's joints of the chains, for the warm start.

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
    warm = prev is not None and k >= 2
    if warm:
        prev = _f8(prev, (n, k + 1, 3))
    else:
        prev = np.zeros((1, k + 1, 3))
    out = np.empty((n, k + 1, 3))
    miss = np.empty(n)
    bad = np.zeros(n, dtype=np.bool_)
    if n:
        solve_pole_chains(n, from_body, pos, up, fwd, root_local, pole_local, owner, roots, poles, lengths,
                          targets, nb, iters, tols, out, miss, bad, prev, warm)
    return out, miss, bad


def warmup():
    """Compile (or load from numba's cache) every kernel (serial and parallel) on tiny batches."""
    j = np.zeros((1, 3, 3))
    ln = np.array([[1.0, 1.0]])
    t = np.array([[1.0, 0.5, 0.0]])
    solve(j, ln, t, poles=np.array([[0.0, 2.0, 0.0]]))
    many = solve_chains.min_items
    solve(np.zeros((many, 3, 3)), np.ones((many, 2)), np.tile(t, (many, 1)))
    for n in (1, many):  # the serial kernel and the parallel one
        roots = np.zeros((n, 3))
        poles = np.tile([[0.0, 2.0, 0.0]], (n, 1))
        args = (np.ones((n, 2)), np.tile(t, (n, 1)), np.full(n, 2), np.full(n, 10), np.full(n, 1e-3))
        solve_from_pole(roots, poles, *args)
        body = (np.zeros((1, 3)), [[0.0, 1.0, 0.0]], [[0.0, 0.0, 1.0]], roots, poles, np.zeros(n, np.int64))
        joints, _, _ = solve_from_pole(np.empty((n, 3)), np.empty((n, 3)), *args, body=body)
        solve_from_pole(np.empty((n, 3)), np.empty((n, 3)), *args, body=body, prev=joints)  # warm
