"""Leg layout kernel: where the legs of a spider sit on its body.

Pure numpy, no esper. All results are in the **body frame** (x = left, y = up,
z = forward), relative to the body centre, which rides ``default_height`` above
the ground. Legs are pair-major, front to back: pair k holds leg 2k (left, +x)
and leg 2k+1 (right, -x).

Used by level validation (is the rest pose reachable?) and by spawning.
"""

from __future__ import annotations

import numpy as np

__all__ = ["rest_layout", "pole_offsets", "leg_sides"]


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
) -> tuple[np.ndarray, np.ndarray]:
    """Leg roots and rest foot targets of one spider, in the body frame.

    Pair k's roots sit at ``z_k = length/2 - k*length/(pairs-1)`` (``z = 0``
    when ``pairs == 1``), ``x = +-width/2``, ``y = 0``. A leg's rest target is
    on the ground below the body (``y = -default_height``), at
    ``handle_distance`` from the body centre along the root's horizontal
    direction ``normalize([x_root, z_root])`` (``side * x`` axis when the root
    is on the body centre), then zig-zagged along z: the left leg of pair k
    moves by ``+delta_z`` when k is even and ``-delta_z`` when k is odd, the
    right leg the opposite way.

    Parameters
    ----------
    pairs : int
        Number of leg pairs, >= 1.
    width, length : float
        Body width (x) and length (z), m.
    handle_distance : float
        Horizontal distance of a rest target from the body centre, m.
    delta_z : float
        Zig-zag offset along z, m.
    default_height : float
        Height of the body centre above the ground, m.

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

    xz = roots[:, [0, 2]]
    norm = np.hypot(xz[:, 0], xz[:, 1])
    direction = np.zeros_like(xz)
    ok = norm > 1e-12
    direction[ok] = xz[ok] / norm[ok, None]
    direction[~ok, 0] = sides[~ok]

    rests = np.empty((2 * p, 3))
    rests[:, 0] = direction[:, 0] * handle_distance
    rests[:, 1] = -default_height
    rests[:, 2] = direction[:, 1] * handle_distance
    pair_sign = np.where(np.arange(p) % 2 == 0, 1.0, -1.0)
    zig = np.repeat(pair_sign, 2) * sides  # left: +pair_sign, right: -pair_sign
    rests[:, 2] += zig * delta_z
    return roots, rests


def pole_offsets(pairs: int, pole_delta) -> np.ndarray:
    """Pole of each leg, as an offset from its root, in the body frame.

    ``pole = root + [side * outward, up, forward]`` with ``pole_delta =
    [outward, up, forward]`` and side = +1 for left legs (even index), -1 for
    right legs (odd index), so "outward" points away from the body on both
    sides.

    Parameters
    ----------
    pairs : int
        Number of leg pairs, >= 1.
    pole_delta : array_like, shape (3,)
        [outward, up, forward], m.

    Returns
    -------
    offsets : ndarray, shape (2*pairs, 3)
        Pole minus root of each leg, body frame.
    """
    delta = np.asarray(pole_delta, dtype=float).reshape(3)
    sides = leg_sides(pairs)
    offsets = np.tile(delta, (len(sides), 1))
    offsets[:, 0] *= sides
    return offsets
