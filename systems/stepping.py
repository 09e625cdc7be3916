"""Gait kernels: which legs may start a step, and how a step moves the foot.

Pure numpy over all legs of all spiders.  Neighbour tables (``opp``, ``front``,
``back``) hold the row of the opposite leg and of the legs in front and behind
on the same side, or -1.
"""

from __future__ import annotations

import numpy as np

MAX_STEP_FRACTION = 0.5
"""A step lasts at least two frames, so its lift is always seen."""
LAG_ACCEL = 2.0
"""A foot lagging more than this many step gaps behind its target speeds up."""
LAG_EXTREME = 4.0
"""Past this many step gaps (or the leg's reach) the step is as fast as allowed."""
OVERDUE_REACH = 0.75
"""A planted foot lagging more than this share of its reach (or ``LAG_EXTREME``
step gaps) is overdue: it holds its neighbours back until it has stepped."""


def _gather(values: np.ndarray, rows: np.ndarray, fill) -> np.ndarray:
    """values[rows] with ``fill`` where rows == -1."""
    padded = np.append(values, np.array([fill], dtype=values.dtype))
    return padded[np.where(rows < 0, len(values), rows)]


def neighbours_stepping(stepping: np.ndarray, opp: np.ndarray, front: np.ndarray,
                        back: np.ndarray) -> np.ndarray:
    """True where the opposite leg or a same-side neighbour is in a step.

    Parameters
    ----------
    stepping : (n,) bool
    opp, front, back : (n,) int

    Returns
    -------
    busy : (n,) bool
    """
    return (_gather(stepping, opp, False) | _gather(stepping, front, False)
            | _gather(stepping, back, False))


def gait_violations(stepping: np.ndarray, opp: np.ndarray, front: np.ndarray) -> np.ndarray:
    """Legs that are in the air together with their opposite or the leg in front.

    Returns
    -------
    bad : (n,) bool
        The gait invariant (no pair, no same-side neighbours in the air
        together) holds when no entry is True.
    """
    return stepping & (_gather(stepping, opp, False) | _gather(stepping, front, False))


def choose_steps(lag: np.ndarray, step_gap: np.ndarray, stepping: np.ndarray,
                 opp: np.ndarray, front: np.ndarray, back: np.ndarray,
                 reach: np.ndarray | None = None) -> np.ndarray:
    """Legs that start a step this frame.

    A planted leg wants to step when its handle is more than ``step_gap`` from
    its target.  It may only start when its opposite and both same-side
    neighbours are planted (checked both ways), and when no neighbour that
    also wants to start has a larger lag (ties go to the front leg).  The
    chosen set never breaks the gait invariant.

    A leg that is *overdue* (lag over ``LAG_EXTREME`` step gaps or
    ``OVERDUE_REACH`` of its reach) but has a neighbour in the air holds back
    its planted neighbours of lower priority, so it steps as soon as that
    neighbour lands: with a tiny ``step_gap`` the others would otherwise keep
    stepping in turn and starve it until its foot is far out of reach.

    Parameters
    ----------
    lag : (n,) float64
        Distance from each handle to its target.
    step_gap : (n,) float64
    stepping : (n,) bool
    opp, front, back : (n,) int
    reach : (n,) float64, optional
        Chain lengths; without them only the step-gap rule makes a leg overdue.

    Returns
    -------
    start : (n,) bool
    """
    n = len(lag)
    gap = np.maximum(step_gap, 1e-9)
    want = ~stepping & (lag > step_gap)
    eligible = want & ~neighbours_stepping(stepping, opp, front, back)
    limit = LAG_EXTREME * gap if reach is None else np.minimum(LAG_EXTREME * gap, OVERDUE_REACH * reach)
    holds = eligible | (want & (lag > limit))
    # priority: relative lag, ties broken toward lower rows (front legs first)
    prio = lag / gap - np.arange(n) * 1e-12
    rival = np.where(holds, prio, -np.inf)
    start = eligible.copy()
    for rows in (opp, front, back):
        start &= _gather(rival, rows, -np.inf) < prio
    return start


def step_arc_height(step_height: np.ndarray, from_y: np.ndarray, to_y: np.ndarray) -> np.ndarray:
    """Arc height over the straight path: clears the higher end by step_height."""
    return step_height + 0.5 * np.abs(to_y - from_y)


def advance_steps(handle: np.ndarray, target: np.ndarray, step_from: np.ndarray,
                  step_t: np.ndarray, stepping: np.ndarray, leg_speed: np.ndarray,
                  step_gap: np.ndarray, step_height: np.ndarray, reach: np.ndarray,
                  dt: float, lift_dir: np.ndarray | None = None) -> np.ndarray:
    """Move every foot in a step along its arc; land the ones that arrive.

    The foot follows ``lerp(step_from, target, t)`` lifted by ``h * 4t(1-t)``
    (so it rises in the first half and comes down onto the target, which may
    have moved, in the second).  ``t`` advances at ``leg_speed``; a foot that
    lags more than ``LAG_ACCEL`` gaps speeds up in proportion, and one past
    ``LAG_EXTREME`` gaps (or its reach) finishes in two frames.

    Arrays are updated in place.

    Parameters
    ----------
    handle, target, step_from : (n, 3) float64
    step_t : (n,) float64
        Step progress in [0, 1].
    stepping : (n,) bool
    leg_speed, step_gap, step_height, reach : (n,) float64
    dt : float
    lift_dir : (n, 3) float64, optional
        Unit direction each foot lifts along (default +y; a climber's body up).

    Returns
    -------
    landed : (n,) bool
        Feet that touched down this frame (now planted on their target).
    """
    rows = np.flatnonzero(stepping)
    landed = np.zeros(len(stepping), dtype=bool)
    if rows.size == 0:
        return landed
    start, goal = step_from[rows], target[rows]
    span = np.linalg.norm(goal - start, axis=1)
    gap = np.maximum(step_gap[rows], 1e-6)
    speed = leg_speed[rows] * np.maximum(1.0, span / (LAG_ACCEL * gap))
    dp = speed * dt / np.maximum(span, 1e-6)
    extreme = span > np.minimum(LAG_EXTREME * gap, reach[rows])
    dp = np.where(extreme, MAX_STEP_FRACTION, np.minimum(dp, MAX_STEP_FRACTION))
    t = np.minimum(step_t[rows] + dp, 1.0)
    pos = start + (goal - start) * t[:, None]
    if lift_dir is None:
        lift = step_arc_height(step_height[rows], start[:, 1], goal[:, 1])
        pos[:, 1] += lift * 4.0 * t * (1.0 - t)
    else:
        d = lift_dir[rows]
        lift = step_arc_height(step_height[rows], np.sum(start * d, axis=1), np.sum(goal * d, axis=1))
        pos += d * (lift * 4.0 * t * (1.0 - t))[:, None]
    done = t >= 1.0
    pos[done] = goal[done]
    handle[rows] = pos
    step_t[rows] = np.where(done, 0.0, t)
    stepping[rows[done]] = False
    landed[rows[done]] = True
    return landed
