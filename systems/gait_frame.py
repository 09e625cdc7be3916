"""The ``gait`` stage of one frame, fused: one compiled call over every leg.

Pure kernel (no esper).  :func:`gait_frame` does, for a crowd with no
climber and the built-in choice of steps, what ``gait.step_legs`` did one
kernel and one numpy step at a time: the lags (:func:`systems.stepping.lags`),
the rhythm (:func:`systems.rhythm.advance_rhythm`), the choice of the legs
that start (``gait.default_choice``: :func:`systems.stepping.choose_steps`
for the spiders off the rhythm, :func:`systems.rhythm.choose_rhythm` for the
others), the lift-off (``stepping``, ``step_from``, ``step_t``, ``steps``),
the swing (:func:`systems.stepping.advance_steps`) and the swinging feet's
ground check (:func:`systems.footing.swing_clear`).  It calls those kernels'
own compiled cores in the same order on the same arrays, so every number is
theirs, bit for bit.  Only the feet by an obstacle (the exact box test and
the push out of a solid) and a swing check big enough for the parallel build
are left to the caller.
"""

from __future__ import annotations

import numpy as np

from arakne.systems.footing import FLOOR_BELOW, PROBE_MARGIN, swing_rows
from arakne.systems.jit import njit
from arakne.systems.parallel import PARALLEL_WORK, ROW
from arakne.systems.rhythm import GALLOP, advance_rhythm_into, choose_rhythm_into
from arakne.systems.stepping import advance_into, choose_into, lags_into

__all__ = ["CLIMBERS", "PARALLEL_SWING", "gait_frame", "warmup"]

CLIMBERS = -1
"""``gait_frame``'s count when the crowd has a climber: nothing was done (the caller takes the long way)."""
PARALLEL_SWING = -2
"""``gait_frame``'s count of feet left when the swing check is the parallel build's: the caller runs it."""


@njit(cache=True, nogil=True)
def _gait_frame(dt, allow_gallop, handle, target, step_from, step_t, stepping, leg_speed, step_gap, step_height,
                reach, spider, opp, front, back, speed, leg_start, leg_count, rhythm, climb, wave, duty_slow,
                duty_fall, stride_speed, max_stride, gallop_speed, walk_speed, gait, gait_want, phase, duty, stance,
                step_rate, swing_rate, swing_extra, steps, pos, with_ground, H, size, data, grid, gstart, items,
                gap, start, rows, left):  # pragma: no cover - compiled
    """:func:`gait_frame` (see there): ``start`` (L,) False on entry, ``rows``, ``left`` (L,) written.

    Returns ``(m, n_left)``: the first ``m`` entries of ``rows`` are the
    swinging feet, ``n_left`` of them flagged in ``left`` (or
    :data:`CLIMBERS`, :data:`PARALLEL_SWING`).
    """
    n_legs = spider.shape[0]
    n_spiders = speed.shape[0]
    for s in range(n_spiders):
        if climb[s]:
            return 0, CLIMBERS
    on = np.empty(n_spiders, np.bool_)
    all_on, any_on = True, False
    for s in range(n_spiders):
        on[s] = rhythm[s]
        all_on = all_on and on[s]
        any_on = any_on or on[s]
    lag = np.empty(n_legs)
    lags_into(handle, target, lag)
    advance_rhythm_into(speed, leg_speed, step_gap, leg_start, leg_count, stepping, lag, front, opp, wave, on, duty_slow,
                    duty_fall, stride_speed, max_stride, gallop_speed, walk_speed, allow_gallop, gait, gait_want,
                    phase, duty, stance, step_rate, swing_rate, swing_extra, dt)
    hurry = np.zeros(n_spiders, np.bool_)
    if not all_on:  # gait.default_choice: choose_steps for all, the rhythm's choice over it for the spiders on one
        choose_into(lag, step_gap, stepping, opp, front, back, reach, True, start)
    if any_on:
        choose_rhythm_into(lag, step_gap, reach, stepping, spider, leg_start, leg_count, opp, front, back, on, gait,
                       gait_want, wave, phase, duty, stance, step_rate, start, np.empty(n_legs), np.empty(n_legs),
                       hurry)
    for r in range(n_legs):  # the lift-off
        if start[r]:
            stepping[r] = True
            step_from[r, 0], step_from[r, 1], step_from[r, 2] = handle[r, 0], handle[r, 1], handle[r, 2]
            step_t[r] = 0.0
            steps[spider[r]] += 1
    gallop = np.empty(n_spiders, np.bool_)
    any_gallop = False
    for s in range(n_spiders):
        gallop[s] = gait[s] == GALLOP
        any_gallop = any_gallop or gallop[s]
    advance_into(handle, target, step_from, step_t, stepping, leg_speed, step_gap, step_height, reach, dt,
             np.zeros((1, 3)), False, any_on, spider, swing_rate, swing_extra, hurry, gallop, any_on and any_gallop,
             opp, np.empty(n_legs), np.zeros(n_legs, np.bool_))
    if not with_ground:
        return 0, 0
    m = 0
    for r in range(n_legs):  # gait.keep_swing_above_ground: the swinging feet (no climber here)
        if stepping[r]:
            rows[m] = r
            m += 1
    if m == 0:
        return 0, 0
    if m * ROW >= PARALLEL_WORK:  # parallel.parallel_for: footing's parallel build is the caller's
        return m, PARALLEL_SWING
    swing_rows(0, m, rows, spider, handle, step_from, target, step_height, pos, H, size, data, grid, gstart, items,
                gap, PROBE_MARGIN, FLOOR_BELOW, left)
    n_left = 0
    for r in range(m):
        if left[r]:
            n_left += 1
    return m, n_left


def gait_frame(crowd, dt: float, ground, allow_gallop: bool, gap: float):
    """The built-in gait of one frame for a crowd without climbers, in place; see the module docstring.

    Parameters
    ----------
    crowd : Crowd
        Reads and writes the arrays of ``gait.step_legs`` (``handle``,
        ``stepping``, ``step_from``, ``step_t`` (L,), ``steps`` and the rhythm's
        (S,)).
    dt : float
    ground : Ground or None
        The ground the swinging feet are kept on (``systems.ground_service``);
        None: not kept.
    allow_gallop : bool
        False keeps every spider walking.
    gap : float
        The swinging feet's ground check's gap (m, ``GAIT.surface_gap``).

    Returns
    -------
    start : (L,) bool
        The legs that started a step.
    rows : (m,) int or None
        The swinging feet left to the caller: those by an obstacle (its exact
        box test), or, when ``check``, every swinging foot (the ground check
        itself, its parallel build); None when there are none.
    check : bool
    done : bool
        False when the crowd has a climber: nothing was done.
    """
    g = _no_ground() if ground is None else ground
    po = g.packed
    c = crowd
    n = len(c.spider)
    start = np.zeros(n, np.bool_)
    rows, left = np.empty(n, np.int64), np.empty(n, np.bool_)
    m, n_left = _gait_frame(
        float(dt), bool(allow_gallop), c.handle, c.target_pos, c.step_from, c.step_t, c.stepping, c.leg_speed,
        c.step_gap, c.step_height, c.reach, c.spider, c.opp, c.front, c.back, c.speed, c.leg_start, c.leg_count,
        c.rhythm, c.climb, c.wave, c.duty_slow, c.duty_fall, c.stride_speed, c.max_stride, c.gallop_speed,
        c.walk_speed, c.gait, c.gait_want, c.phase, c.duty, c.stance, c.step_rate, c.swing_rate, c.swing_extra,
        c.steps, c.pos, ground is not None, g.heights, g.size, po.data, po.grid, po.start, po.items, float(gap),
        start, rows, left)
    if n_left == CLIMBERS:
        return start, None, False, False
    if n_left == PARALLEL_SWING:
        return start, rows[:m], True, True
    if n_left > 0:
        return start, rows[:m][left[:m]], False, True
    return start, None, False, True


_NO_GROUND: list = []


def _no_ground():
    """The ground whose arrays are passed for ``ground`` None (never read; their types are every ground's)."""
    if not _NO_GROUND:
        from arakne.systems.ground_service import Ground

        _NO_GROUND.append(Ground.of(np.zeros((2, 2)), 1.0))
    return _NO_GROUND[0]


def warmup() -> None:
    """Load (or compile) the kernel, with and without a ground, on a rhythm and off it."""
    from types import SimpleNamespace

    from arakne.systems.ground_data import sample_obstacles
    from arakne.systems.ground_service import Ground

    g = Ground.of(np.zeros((3, 3)), 4.0, sample_obstacles())
    one = np.ones(1)
    for rhythm in (True, False):
        c = SimpleNamespace(
            handle=np.zeros((4, 3)), target_pos=np.ones((4, 3)), step_from=np.zeros((4, 3)), step_t=np.zeros(4),
            stepping=np.zeros(4, bool), leg_speed=np.full(4, 6.0), step_gap=np.full(4, 0.5),
            step_height=np.full(4, 0.1), reach=np.full(4, 2.0), spider=np.zeros(4, np.int64),
            opp=np.array([1, 0, 3, 2]), front=np.array([-1, -1, 0, 1]), back=np.array([2, 3, -1, -1]),
            speed=one.copy(), leg_start=np.zeros(1, np.int64), leg_count=np.array([4]), rhythm=np.array([rhythm]),
            climb=np.zeros(1, bool), wave=np.zeros(1, bool), duty_slow=one * 0.8, duty_fall=one * 0.045,
            stride_speed=one * 2.0, max_stride=one * 2.0, gallop_speed=one * 4.5, walk_speed=one * 3.5,
            gait=np.zeros(1, np.int64), gait_want=np.zeros(1, np.int64), phase=np.zeros(1), duty=np.zeros(1),
            stance=np.zeros(1), step_rate=np.zeros(1), swing_rate=np.zeros(1), swing_extra=np.zeros(1),
            steps=np.zeros(1, np.int64), pos=np.array([[0.0, 0.5, 0.0]]))
        gait_frame(c, 1 / 60, g, True, 1e-3)
        gait_frame(c, 1 / 60, None, True, 1e-3)
