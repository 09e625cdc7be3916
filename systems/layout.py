"""Leg layout kernel: where the legs of a spider sit on its body.

Pure numpy, no esper. All results are in the **body frame** (x = left, y = up,
z = forward), relative to the body centre, which rides ``default_height`` above
the ground. Legs are pair-major, front to back: pair k holds leg 2k (left, +x)
and leg 2k+1 (right, -x).

Used by level validation (is the rest pose reachable?) and by spawning.
"""

from __future__ import annotations

import numpy as np

__all__ = ["leg_directions", "leg_sides", "pole_offsets", "rest_layout", "rig_neighbours", "RIG_MIRROR_TOLERANCE"]

RIG_MIRROR_TOLERANCE = 0.01
"""Two rig legs whose roots are mirror images across x = 0 within this (m) are a pair; a root
within half of it of x = 0 is on the centre line (a tail, a middle leg)."""


def _check_pairs(pairs: int) -> int:
    if isinstance(pairs, bool) or int(pairs) != pairs or pairs < 1:
        raise ValueError(f"pairs must be a positive integer, got {pairs!r}")
    return int(pairs)


def leg_sides(pairs: int) -> np.ndarray:
    """Side sign of each leg.

    Parameters
    ----------
    pairs : int
        Number of leg pairs, >= 1.

    Returns
    -------
    sides : ndarray, shape (2*pairs,), float
        +1 for left legs (even index), -1 for right legs (odd index).
    """
    n = 2 * _check_pairs(pairs)
    sides = np.ones(n)
    sides[1::2] = -1.0
    return sides


def rest_layout(
    pairs: int,
    width: float,
    length: float,
    handle_distance: float,
    delta_z: float,
    default_height: float,
    *,
    even_spans: bool = True,
) -> tuple[np.ndarray, np.ndarray]:
    """Leg roots and rest foot targets of one spider, in the body frame.

    Pair k's roots sit at ``z_k = length/2 - k*length/(pairs-1)`` (``z = 0``
    when ``pairs == 1``), ``x = +-width/2``, ``y = 0``. Each leg points out
    along its root's horizontal direction from the body centre,
    ``normalize([x_root, z_root])`` (``side * x`` when the root is on the
    centre), and every leg spans the same: its rest target is on the ground
    below the body (``y = -default_height``), ``handle_distance - width/2``
    (at least 0) out from its root along that direction, then zig-zagged
    across it (forward for a side-middle leg, as in the report): the left
    leg of pair k by ``+delta_z`` when k is even and ``-delta_z`` when k is
    odd, the right leg the opposite way, along the horizontal perpendicular
    to the leg whose z is positive. Every foot is then
    ``hypot(handle_distance - width/2, delta_z)`` from its root. A leg at
    the middle of a side (one pair) stands ``handle_distance`` from the body
    centre as in the report; the legs at the ends reach out as far as it
    does instead of folding up beside their roots (a circle of radius
    ``handle_distance`` round the centre leaves an end leg of a 1.4 m body
    only 0.74 m of span, less after its zig-zag).

    Parameters
    ----------
    pairs : int
        Number of leg pairs, >= 1.
    width, length : float
        Body width (x) and length (z), m.
    handle_distance : float
        Horizontal distance of a side-middle rest target from the body centre, m.
    delta_z : float
        Zig-zag offset along z, m.
    default_height : float
        Height of the body centre above the ground, m.
    even_spans : bool
        False gives the report's layout instead: rest targets on a circle of
        radius ``handle_distance`` round the body centre, along the roots'
        directions, zig-zagged along z (climbing spiders keep it: the climb
        stage is tuned to it).

    Returns
    -------
    roots : ndarray, shape (2*pairs, 3)
        Leg roots, body frame.
    rests : ndarray, shape (2*pairs, 3)
        Rest foot targets, body frame.
    """
    p = _check_pairs(pairs)
    k = np.arange(p, dtype=float)
    z = length / 2.0 - k * length / (p - 1) if p > 1 else np.zeros(1)
    sides = leg_sides(p)

    roots = np.zeros((2 * p, 3))
    roots[:, 0] = sides * (width / 2.0)
    roots[0::2, 2] = z
    roots[1::2, 2] = z

    direction = leg_directions(roots)
    pair_sign = np.where(np.arange(p) % 2 == 0, 1.0, -1.0)
    zig = np.repeat(pair_sign, 2) * sides * delta_z  # left: +pair_sign, right: -pair_sign
    rests = np.empty((2 * p, 3))
    rests[:, 1] = -default_height
    if not even_spans:  # the report's circle round the centre, zig-zag along z
        rests[:, 0] = direction[:, 0] * handle_distance
        rests[:, 2] = direction[:, 1] * handle_distance + zig
        return roots, rests
    across = np.stack([-direction[:, 1], direction[:, 0]], axis=1) * sides[:, None]  # its z >= 0
    span = max(handle_distance - width / 2.0, 0.0)
    rests[:, 0] = roots[:, 0] + direction[:, 0] * span + across[:, 0] * zig
    rests[:, 2] = roots[:, 2] + direction[:, 1] * span + across[:, 1] * zig
    return roots, rests


def leg_directions(roots: np.ndarray) -> np.ndarray:
    """Horizontal unit direction each leg points out along, in the body frame.

    Parameters
    ----------
    roots : ndarray, shape (2*pairs, 3)
        Leg roots, pair-major (even rows left).

    Returns
    -------
    direction : ndarray, shape (2*pairs, 2)
        ``[x, z]`` of ``normalize([x_root, z_root])``; ``[side, 0]`` for a
        root on the body centre.
    """
    xz = roots[:, [0, 2]]
    norm = np.hypot(xz[:, 0], xz[:, 1])
    direction = np.zeros_like(xz)
    ok = norm > 1e-12
    direction[ok] = xz[ok] / norm[ok, None]
    direction[~ok, 0] = leg_sides(len(roots) // 2)[~ok]
    return direction


def pole_offsets(roots: np.ndarray, feet: np.ndarray, pole_delta, *, over_foot: bool = True) -> np.ndarray:
    """Pole of each leg, as an offset from its root, in the body frame.

    As in the report, the pole is placed from the leg's rest foot: ``pole =
    foot + outward * d[0] + up * d[1] + forward * d[2]`` with ``pole_delta =
    d = [outward, up, forward]``, where outward is the leg's own horizontal
    direction (:func:`leg_directions`: away from the body on both sides, and
    forward/back for the end legs). The IK starts each chain aimed at its
    pole, so a pole over the foot (rather than over the root) gives the
    first bone a creature's slope, up and out toward the knee, instead of
    pointing it almost straight up.

    Parameters
    ----------
    roots : ndarray, shape (2*pairs, 3)
        Leg roots, body frame (:func:`rest_layout`).
    feet : ndarray, shape (2*pairs, 3)
        Rest feet the poles stand over, body frame (the layout without its
        zig-zag, so the poles of a pair mirror each other).
    pole_delta : array_like, shape (3,)
        [outward, up, forward], m.
    over_foot : bool
        False places the pole from the root instead, outward along the body's
        x (``root + [side * outward, up, forward]``; climbing spiders keep it).

    Returns
    -------
    offsets : ndarray, shape (2*pairs, 3)
        Pole minus root of each leg, body frame.
    """
    delta = np.asarray(pole_delta, dtype=float).reshape(3)
    roots = np.asarray(roots, dtype=float)
    if not over_foot:
        offsets = np.tile(delta, (len(roots), 1))
        offsets[:, 0] *= leg_sides(len(roots) // 2)
        return offsets
    direction = leg_directions(roots)
    offsets = np.asarray(feet, dtype=float) - roots
    offsets[:, 0] += direction[:, 0] * delta[0]
    offsets[:, 2] += direction[:, 1] * delta[0] + delta[2]
    offsets[:, 1] += delta[1]
    return offsets


def rig_neighbours(roots: np.ndarray, tol: float = RIG_MIRROR_TOLERANCE) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The gait's neighbour tables of one creature of any build (a ``legs.rig``), from its roots.

    A leg's side is the sign of its root's x (left +x, right -x; within
    ``tol / 2`` of x = 0 it is on the centre line, a side of its own).  Two
    legs are a pair when their roots mirror each other across x = 0 within
    ``tol`` (each left leg takes the nearest free mirror, in leg order).  On
    each side the legs are ordered front to back by root z (ties by index):
    a leg's front neighbour is the one before it, its back neighbour the one
    after.  Build time only (a loop over the legs of one creature).

    Parameters
    ----------
    roots : ndarray, shape (n, 3)
        Leg roots, body frame, in the rig's leg order.
    tol : float
        Mirror tolerance (m).

    Returns
    -------
    opp, front, back : ndarray, shape (n,), int64
        Leg index (0..n-1) of the opposite leg, the leg in front and the leg
        behind on the same side; -1 when there is none.
    """
    roots = np.asarray(roots, dtype=np.float64).reshape(-1, 3)
    n = len(roots)
    x = roots[:, 0]
    side = np.where(x > tol / 2.0, 1, np.where(x < -tol / 2.0, -1, 0))
    opp = np.full(n, -1, np.int64)
    right = np.flatnonzero(side < 0)
    mirror = np.array([-1.0, 1.0, 1.0])
    for i in np.flatnonzero(side > 0):
        if right.size == 0:
            break
        d = np.linalg.norm(roots[right] - roots[i] * mirror, axis=1)
        d[opp[right] >= 0] = np.inf
        j = int(np.argmin(d))
        if d[j] <= tol:
            opp[i], opp[right[j]] = right[j], i
    front = np.full(n, -1, np.int64)
    back = np.full(n, -1, np.int64)
    for s in (1, -1, 0):
        legs = np.flatnonzero(side == s)
        order = legs[np.lexsort((legs, -roots[legs, 2]))]  # front (largest z) first, ties by index
        front[order[1:]] = order[:-1]
        back[order[:-1]] = order[1:]
    return opp, front, back
