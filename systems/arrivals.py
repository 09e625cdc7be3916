"""Which spiders arrived at the end of their route this step: the ``arakne_arrived`` event in one compiled pass.

The simulation asks after every step; a handful of numpy operations on a
small crowd cost more than the answer, so the question is one call that
also marks the arrivals told (an arrival is told once per target).
"""

from __future__ import annotations

import numpy as np

from arakne.systems.jit import njit

__all__ = ["ARRIVED_SLACK", "new_arrivals", "warmup"]

ARRIVED_SLACK = 0.01
"""How far beyond ``stop_distance`` (m) a spider still counts as arrived (the arrive stage stops it just short)."""


def _new_arrivals_numpy(pos, target, has_target, stop_distance, count, waypoint, patrol, told, told_target,
                        rows) -> int:
    """The kernel's stand-in without numba: the same rows, the same marks."""
    d = np.hypot(pos[:, 0] - target[:, 0], pos[:, 2] - target[:, 1])
    at = has_target & (d <= stop_distance + ARRIVED_SLACK)
    if not at.any():
        return 0
    at &= (count > 0) & (waypoint >= count - 1) & ~(patrol & (count > 1))
    new = np.flatnonzero(at & ~(told & np.all(told_target == target, axis=1)))
    told[new] = True
    told_target[new] = target[new]
    rows[:len(new)] = new
    return len(new)


@njit(cache=True, nogil=True, python=_new_arrivals_numpy)
def new_arrivals(pos, target, has_target, stop_distance, count, waypoint, patrol, told, told_target, rows) -> int:
    """Mark and list the spiders at the end of their route whose arrival at this target was not told yet.

    A spider has arrived when it has a target within ``stop_distance +``
    :data:`ARRIVED_SLACK` in xz and that target is its route's last
    waypoint (a patrol of two or more never ends).

    Parameters
    ----------
    pos : (S, 3) float64
    target : (S, 2) float64
        xz of each spider's current target.
    has_target : (S,) bool
    stop_distance : (S,) float64
    count : (S,) int64
        Waypoints in each route (0: none).
    waypoint : (S,) int64
        The waypoint each spider walks to.
    patrol : (S,) bool
    told : (S,) bool
        In and out: the arrival was told (set here for the new ones).
    told_target : (S, 2) float64
        In and out: the target it was told for.
    rows : (S,) int64
        Out: the new arrivals' rows, in order, in its first entries.

    Returns
    -------
    int
        How many rows of ``rows`` are new arrivals.
    """
    n = 0
    for s in range(pos.shape[0]):
        if not has_target[s]:
            continue
        if not np.hypot(pos[s, 0] - target[s, 0], pos[s, 2] - target[s, 1]) <= stop_distance[s] + ARRIVED_SLACK:
            continue
        c = count[s]
        if c <= 0 or waypoint[s] < c - 1 or (patrol[s] and c > 1):
            continue
        if told[s] and told_target[s, 0] == target[s, 0] and told_target[s, 1] == target[s, 1]:
            continue
        told[s] = True
        told_target[s, 0] = target[s, 0]
        told_target[s, 1] = target[s, 1]
        rows[n] = s
        n += 1
    return n


def warmup() -> None:
    """Load (or compile) the kernel."""
    one = np.zeros(1)
    new_arrivals(np.zeros((1, 3)), np.zeros((1, 2)), np.ones(1, bool), one, np.ones(1, np.int64),
                 np.zeros(1, np.int64), np.zeros(1, bool), np.zeros(1, bool), np.zeros((1, 2)),
                 np.zeros(1, np.int64))
