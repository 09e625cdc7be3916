"""Gait kernels: which legs may start a step, and how a step moves the foot.

Batched over all legs of all spiders: :func:`choose_steps` and
:func:`advance_steps` are numba kernels (one pass over the legs, the same
float operations as the numpy formulas in their docstrings, so bit-identical
to them); the small helpers are numpy.  Neighbour tables (``opp``, ``front``,
``back``) hold the row of the opposite leg and of the legs in front and behind
on the same side, or -1.
"""

from __future__ import annotations

import math

import numpy as np
from arakne.systems.jit import njit

from arakne.systems.params import GAIT

# compile-time constants of the kernels below (numba reads a global once, when it compiles)
MAX_STEP_FRACTION = GAIT.max_step_fraction
LAG_ACCEL = GAIT.lag_accel
LAG_EXTREME = GAIT.lag_extreme
OVERDUE_REACH = GAIT.overdue_reach


@njit(cache=True, nogil=True)
def npmax(a, b):  # pragma: no cover - compiled
    """``np.maximum`` of two floats (the first one on a tie, NaN first)."""
    return a if (a >= b or a != a) else b


@njit(cache=True, nogil=True)
def npmin(a, b):  # pragma: no cover - compiled
    """``np.minimum`` of two floats (the first one on a tie, NaN first)."""
    return a if (a <= b or a != a) else b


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


def _per_leg(a, n: int) -> np.ndarray:
    """``a`` (a scalar or an (n,) array) as an (n,) contiguous float64 array: ``a`` itself when it is one."""
    if isinstance(a, np.ndarray) and a.dtype == np.float64 and a.shape == (n,) and a.flags.c_contiguous:
        return a
    return np.ascontiguousarray(np.broadcast_to(a, (n,)), np.float64)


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
    f8 = np.float64
    start = np.empty(n, dtype=np.bool_)
    _choose(np.ascontiguousarray(lag, f8), _per_leg(step_gap, n),
            np.ascontiguousarray(stepping, np.bool_), np.ascontiguousarray(opp, np.int64),
            np.ascontiguousarray(front, np.int64), np.ascontiguousarray(back, np.int64),
            np.zeros(n) if reach is None else _per_leg(reach, n),
            reach is not None, start)
    return start


@njit(cache=True, nogil=True)
def _choose(lag, step_gap, stepping, opp, front, back, reach, with_reach, start):  # pragma: no cover - compiled
    """:func:`choose_steps` in two passes (the numpy formulas, element by element)."""
    n = lag.shape[0]
    prio = np.empty(n)
    rival = np.empty(n)
    for i in range(n):
        gap = npmax(step_gap[i], 1e-9)
        want = not stepping[i] and lag[i] > step_gap[i]
        busy = ((opp[i] >= 0 and stepping[opp[i]]) or (front[i] >= 0 and stepping[front[i]])
                or (back[i] >= 0 and stepping[back[i]]))
        eligible = want and not busy
        limit = LAG_EXTREME * gap
        if with_reach:
            limit = npmin(limit, OVERDUE_REACH * reach[i])
        p = lag[i] / gap - float(i) * 1e-12
        prio[i] = p
        rival[i] = p if (eligible or (want and lag[i] > limit)) else -np.inf
        start[i] = eligible
    for i in range(n):
        if start[i]:
            for nb in (opp[i], front[i], back[i]):
                if not ((rival[nb] if nb >= 0 else -np.inf) < prio[i]):
                    start[i] = False
                    break


def lags(handle: np.ndarray, target: np.ndarray) -> np.ndarray:
    """(n,) distance from each handle to its target (``np.linalg.norm(handle - target, axis=1)``, one pass).

    Parameters
    ----------
    handle, target : (n, 3) float64
    """
    out = np.empty(len(handle))
    _lags(np.ascontiguousarray(handle, np.float64), np.ascontiguousarray(target, np.float64), out)
    return out


@njit(cache=True, nogil=True)
def _lags(handle, target, out):  # pragma: no cover - compiled
    for i in range(handle.shape[0]):
        dx, dy, dz = handle[i, 0] - target[i, 0], handle[i, 1] - target[i, 1], handle[i, 2] - target[i, 2]
        out[i] = math.sqrt(dx * dx + dy * dy + dz * dz)


def step_arc_height(step_height: np.ndarray, from_y: np.ndarray, to_y: np.ndarray) -> np.ndarray:
    """Arc height over the straight path: clears the higher end by step_height."""
    return step_height + 0.5 * np.abs(to_y - from_y)


def advance_steps(handle: np.ndarray, target: np.ndarray, step_from: np.ndarray,
                  step_t: np.ndarray, stepping: np.ndarray, leg_speed: np.ndarray,
                  step_gap: np.ndarray, step_height: np.ndarray, reach: np.ndarray,
                  dt: float, lift_dir: np.ndarray | None = None, rhythm=None) -> np.ndarray:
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
    rhythm : tuple, optional
        ``(spider, swing_rate, span_extra, hurry, gallop, opp)`` of the rhythm
        (:func:`systems.rhythm.swing_rates`): ``spider`` (n,) int each leg's
        spider; per spider (S,): ``swing_rate`` float64, the swing progress per
        second (where > 0 the step advances by ``swing_rate * dt`` instead of at
        ``leg_speed``, and the lag rules measure the span less ``span_extra``,
        the way the target moves during a swing, m), ``hurry`` bool (every
        swing as fast as allowed) and ``gallop`` bool (the legs of a pair,
        ``opp`` (n,) int, advance by the larger of their two steps, so they
        land together).

    Returns
    -------
    landed : (n,) bool
        Feet that touched down this frame (now planted on their target).
    """
    n = len(stepping)
    landed = np.zeros(n, dtype=bool)
    f8 = np.float64
    per_leg = [_per_leg(a, n) for a in (leg_speed, step_gap, step_height, reach)]
    lift = np.zeros((1, 3)) if lift_dir is None else np.ascontiguousarray(lift_dir, f8)
    inplace = (handle, step_t, stepping)
    ok = all(a.flags.c_contiguous and a.flags.writeable for a in inplace) and handle.dtype == f8 \
        and step_t.dtype == f8 and stepping.dtype == np.bool_
    h, t, st = inplace if ok else (np.ascontiguousarray(handle, f8), np.ascontiguousarray(step_t, f8),
                                   np.ascontiguousarray(stepping, np.bool_))
    if rhythm is None:
        spider, rate, extra, hurry, gallop, opp = (np.zeros(1, np.int64), np.zeros(1), np.zeros(1),
                                                   np.zeros(1, np.bool_), np.zeros(1, np.bool_),
                                                   np.full(1, -1, np.int64))
    else:
        spider, rate, extra, hurry, gallop, opp = rhythm
    _advance(h, np.ascontiguousarray(target, f8), np.ascontiguousarray(step_from, f8), t, st, *per_leg, float(dt),
             lift, lift_dir is not None, rhythm is not None, spider, rate, extra, hurry, gallop, bool(gallop.any()),
             opp, np.empty(n), landed)
    if not ok:  # written in place only on the caller's own arrays
        handle[...], step_t[...], stepping[...] = h, t, st
    return landed


@njit(cache=True, nogil=True)
def _advance(handle, target, step_from, step_t, stepping, leg_speed, step_gap, step_height, reach, dt, lift_dir,
             with_dir, with_rate, spider, rate, extra, hurry, gallop, with_gallop, opp, dps,
             landed):  # pragma: no cover - compiled
    """:func:`advance_steps` over the stepping legs (the numpy formulas, element by element)."""
    for r in range(stepping.shape[0]):
        if not stepping[r]:
            continue
        ex, ey, ez = target[r, 0] - step_from[r, 0], target[r, 1] - step_from[r, 1], target[r, 2] - step_from[r, 2]
        span = math.sqrt(ex * ex + ey * ey + ez * ez)
        gap = npmax(step_gap[r], 1e-6)
        o = spider[r] if with_rate else 0
        if with_rate and rate[o] > 0.0:  # the rhythm's swing time; the target's own way is not a lag
            lagging = npmax(span - extra[o], 0.0)
            dp = rate[o] * dt * npmax(1.0, lagging / (LAG_ACCEL * gap))
            if hurry[o] or lagging > npmin(LAG_EXTREME * gap, reach[r]):
                dp = MAX_STEP_FRACTION
            else:
                dp = npmin(dp, MAX_STEP_FRACTION)
        else:
            speed = leg_speed[r] * npmax(1.0, span / (LAG_ACCEL * gap))
            dp = speed * dt / npmax(span, 1e-6)
            if span > npmin(LAG_EXTREME * gap, reach[r]):
                dp = MAX_STEP_FRACTION
            else:
                dp = npmin(dp, MAX_STEP_FRACTION)
        dps[r] = dp
    if with_rate and with_gallop:  # a gallop's pair: both take the larger step, so they land together
        for r in range(stepping.shape[0]):
            m = opp[r]
            if stepping[r] and m >= 0 and gallop[spider[r]] and stepping[m] and dps[m] > dps[r] \
                    and step_t[m] == step_t[r]:
                dps[r] = dps[m]
    for r in range(stepping.shape[0]):
        if not stepping[r]:
            continue
        sx, sy, sz = step_from[r, 0], step_from[r, 1], step_from[r, 2]
        gx, gy, gz = target[r, 0], target[r, 1], target[r, 2]
        ex, ey, ez = gx - sx, gy - sy, gz - sz
        t = npmin(step_t[r] + dps[r], 1.0)
        if t >= 1.0:
            handle[r, 0], handle[r, 1], handle[r, 2] = gx, gy, gz
            step_t[r] = 0.0
            stepping[r] = False
            landed[r] = True
            continue
        px, py, pz = sx + ex * t, sy + ey * t, sz + ez * t
        if with_dir:
            dx, dy, dz = lift_dir[r, 0], lift_dir[r, 1], lift_dir[r, 2]
            lift = step_height[r] + 0.5 * abs((gx * dx + gy * dy + gz * dz) - (sx * dx + sy * dy + sz * dz))
            a = lift * 4.0 * t * (1.0 - t)
            px, py, pz = px + dx * a, py + dy * a, pz + dz * a
        else:
            py += (step_height[r] + 0.5 * abs(gy - sy)) * 4.0 * t * (1.0 - t)
        handle[r, 0], handle[r, 1], handle[r, 2] = px, py, pz
        step_t[r] = t


lags_into = _lags
"""``lags_into(handle, target, out)``: the kernel of :func:`lags` (for other modules' kernels)."""
choose_into = _choose
"""The kernel of :func:`choose_steps` (for other modules' kernels)."""
advance_into = _advance
"""The kernel of :func:`advance_steps` (for other modules' kernels)."""


def warmup() -> None:
    """Load (or compile) the kernels."""
    opp, no = np.array([1, 0]), np.array([-1, -1])
    choose_steps(np.ones(2), np.full(2, 0.5), np.zeros(2, bool), opp, no, no, np.ones(2))
    choose_steps(np.ones(2), np.full(2, 0.5), np.zeros(2, bool), opp, no, no)
    lags(np.zeros((2, 3)), np.ones((2, 3)))
    one = np.ones(2)
    for lift in (None, np.tile([0.0, 1.0, 0.0], (2, 1))):
        advance_steps(np.zeros((2, 3)), np.ones((2, 3)), np.zeros((2, 3)), np.zeros(2), np.ones(2, bool), one, one,
                      one, one, 1 / 60, lift_dir=lift)
    advance_steps(np.zeros((2, 3)), np.ones((2, 3)), np.zeros((2, 3)), np.zeros(2), np.ones(2, bool), one, one,
                  one, one, 1 / 60, rhythm=(np.zeros(2, np.int64), np.ones(1), np.full(1, 0.1), np.zeros(1, bool),
                                            np.ones(1, bool), np.array([1, 0])))
