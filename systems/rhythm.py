"""Gait kernels of the rhythm: the duty factor, stride and step rate by speed, the gait by speed.

Each walking spider carries a phase that runs 0..1 once a cycle (one step of
every leg).  Its speed v sets, every frame (:func:`advance_rhythm`):

* the duty factor ``duty = duty_slow - duty_fall * v`` (Hololena: linear),
  at most ``leg_speed / (leg_speed + v)`` (a foot swings at most leg_speed
  relative to the body), at least ``WALK_DUTY`` in a walk (so neighbours
  are never up together) and ``1 / pairs`` plus a margin in a gallop (a pair is
  always planted);
* the stance ``L = step_gap * clamp(sqrt(v / stride_speed), min_stride, max_stride)``
  (how far the body moves over a planted foot);
* the step rate ``f = v * duty / L``, so a planted foot moves exactly with
  the ground; the swing lasts ``(1 - duty) / f``; stride and rate both grow
  with v.

Each leg's own phase is the spider's plus its offset (:func:`leg_offset`):
the walk's ``"alternate"`` order puts neighbours and the two legs of a pair
half a cycle apart (the alternating tetrapod of spiders); ``"wave"`` puts each
leg ``0.75 - duty / 2`` of a cycle after the one in front of it on its side
(a metachronal wave running front to back, several along a long body); the
gallop moves the two legs of a pair together, pair after pair from the front,
``1 / pairs`` of a cycle apart.  A leg starts its swing when its phase
enters the swing window ``[duty, 1)`` (:func:`choose_rhythm`), only if the
invariant of the gait in use allows it (a walk: no pair, no same-side
neighbours in the air together; a gallop: the legs of a pair lift and land
together, one pair at least is planted).  A foot that lags far behind its
target (turning on the spot, rough ground) steps off the beat under the same
invariant, and while it waits the feet of its spider in the air land at once
(``hurry`` of :func:`choose_rhythm`), so a sudden start or change of speed leaves no foot out of
reach.

Above ``gallop_speed`` the spider asks for the gallop, below ``walk_speed``
for the walk again (hysteresis); the change waits until no foot is in the
air, starts no step meanwhile, and restarts the phase so that the first group
of the new gait is due at once, so the invariant of the gait in use holds at
every frame and no step is lost.

Batched over all spiders and legs (numba loops; no Python loop a leg).
"""

from __future__ import annotations

import math

import numpy as np
from arakne.systems.jit import njit

from arakne.systems.params import GAIT

WALK, GALLOP = 0, 1
GAITS = ("walk", "gallop")
"""Names of the gaits, by their number in ``Crowd.gait``."""

WALK_DUTY = 0.52
"""Lowest duty factor of a walk: below 0.5 a leg's swing would overlap its neighbours'."""
BEAT_TIME = 1.0 / 60.0
"""A gallop's pair lifts this long after the pair before the one in front of it lands (s)."""
GALLOP_MARGIN = 0.08
"""A gallop's duty factor is at least ``1 / pairs`` plus this: one pair is always planted."""

# compile-time constants (numba reads a global once, when it compiles)
MIN_STRIDE = GAIT.min_stride
OFF_BEAT = GAIT.off_beat
LATE_SHARE = GAIT.late_share
MIN_LAG_SHARE = GAIT.min_lag_share
MAX_SWING_TIME = GAIT.max_swing_time
SLOW_SWING = GAIT.slow_swing
LAG_EXTREME = GAIT.lag_extreme
OVERDUE_REACH = GAIT.overdue_reach


@njit(cache=True, nogil=True)
def _duty(v, duty_slow, duty_fall, leg_speed, gait, pairs):  # pragma: no cover - compiled
    b = duty_slow - duty_fall * v
    cap = leg_speed / (leg_speed + v)
    if cap < b:
        b = cap
    if gait == GALLOP:
        low = 1.0 / max(pairs, 1) + GALLOP_MARGIN
    else:
        low = WALK_DUTY
    if b < low:
        b = low
    if b > 0.98:
        b = 0.98
    return b


@njit(cache=True, nogil=True)
def _advance_rhythm(speed, leg_speed, step_gap, leg_start, leg_count, stepping, lag, front, opp, wave, on,
                    duty_slow, duty_fall, stride_speed, max_stride, gallop_speed, walk_speed, allow_gallop, gait,
                    gait_want, phase, duty, stance, step_rate, swing_rate, swing_extra,
                    dt):  # pragma: no cover - compiled
    for s in range(speed.shape[0]):
        n = leg_count[s]
        if not on[s] or n == 0:
            gait[s], gait_want[s] = WALK, WALK
            duty[s], stance[s], step_rate[s] = 0.0, 0.0, 0.0
            swing_rate[s], swing_extra[s] = 0.0, 0.0
            continue
        r0 = leg_start[s]
        v = speed[s] if speed[s] > 0.0 else 0.0
        pairs = n // 2
        g = gait[s]
        want = g
        if g == WALK and allow_gallop and pairs >= 2 and v > gallop_speed[s]:
            want = GALLOP
        elif g == GALLOP and (v < walk_speed[s] or not allow_gallop):
            want = WALK
        gait_want[s] = want
        change = False
        if want != g:
            change = True
            for r in range(r0, r0 + n):
                change = change and not stepping[r]
            if change:  # every foot planted: change now
                g = want
                gait[s] = g
        b = _duty(v, duty_slow[s], duty_fall[s], leg_speed[r0], g, pairs)
        k = math.sqrt(v / stride_speed[s])
        if k < MIN_STRIDE:
            k = MIN_STRIDE
        if k > max_stride[s]:
            k = max_stride[s]
        length = step_gap[r0] * k
        f = v * b / length
        duty[s], stance[s], step_rate[s] = b, length, f
        slowest = SLOW_SWING * step_gap[r0] / leg_speed[r0]
        if slowest > MAX_SWING_TIME:
            slowest = MAX_SWING_TIME
        t_swing = (1.0 - b) / f if f > 0.0 else slowest
        if t_swing > slowest:
            t_swing = slowest
        swing_rate[s], swing_extra[s] = 1.0 / t_swing, v * t_swing
        if change:  # the group of the foot lagging most is due at once
            far = r0
            for r in range(r0, r0 + n):
                if lag[r] > lag[far]:
                    far = r
            p = b - _offset(far, r0, front, opp, g, wave[s], b, pairs, f * BEAT_TIME)
            phase[s] = p - math.floor(p)
        p = phase[s] + f * dt
        phase[s] = p - math.floor(p)


def advance_rhythm(crowd, dt: float, lag: np.ndarray | None = None, allow_gallop: bool = True) -> None:
    """This frame's duty factor, stance and step rate of every spider; the gait by speed; the phase on.

    Writes ``crowd.duty``, ``stance``, ``step_rate``, ``swing_rate``,
    ``swing_extra``, ``gait``, ``gait_want`` and ``phase`` (S,) in place.  The
    swing lasts ``(1 - duty) / step_rate``, at most ``GAIT.slow_swing`` times
    the first version's swing (``step_gap / leg_speed``) and
    ``GAIT.max_swing_time``.  A spider with ``gait.rhythm`` off, a climber and
    one with no legs get 0 (they step without a rhythm).  ``allow_gallop``
    False keeps every spider walking (a mod's own choice of steps).  At a
    change of gait the phase restarts so that the group of the foot lagging
    most (``lag``, (L,) distances of the handles to their targets; default 0)
    is due at once.

    Parameters
    ----------
    crowd : Crowd
        Reads ``speed`` (S,), ``leg_speed``, ``step_gap``, ``stepping`` (L,) and
        the ``gait`` keys (S,).
    dt : float
    allow_gallop : bool
    """
    on = crowd.rhythm & ~crowd.climb
    lag = np.zeros(crowd.n_legs) if lag is None else np.ascontiguousarray(lag, np.float64)
    _advance_rhythm(crowd.speed, crowd.leg_speed, crowd.step_gap, crowd.leg_start, crowd.leg_count,
                    crowd.stepping, lag, crowd.front, crowd.opp, crowd.wave, on, crowd.duty_slow, crowd.duty_fall, crowd.stride_speed,
                    crowd.max_stride, crowd.gallop_speed, crowd.walk_speed, bool(allow_gallop), crowd.gait,
                    crowd.gait_want, crowd.phase, crowd.duty, crowd.stance, crowd.step_rate, crowd.swing_rate,
                    crowd.swing_extra, float(dt))



@njit(cache=True, nogil=True)
def _lead_times(on, speed, step_gap, leg_start, stride_speed, max_stride, aim, pos, yaw, facing, with_facing,
                lead_time, lo, hi):  # pragma: no cover - compiled
    for s in range(on.shape[0]):
        if not on[s]:
            lead_time[s], lo[s], hi[s] = 0.0, -np.inf, np.inf
            continue
        v = speed[s] if speed[s] > 0.0 else 0.0
        k = math.sqrt(v / stride_speed[s])  # the stance of _advance_rhythm
        if k < MIN_STRIDE:
            k = MIN_STRIDE
        if k > max_stride[s]:
            k = max_stride[s]
        lead_time[s] = step_gap[leg_start[s]] * k / (2.0 * v) if v > 0.0 else np.inf
        travel = yaw[s] + facing[s] if with_facing else yaw[s]
        a = math.atan2(aim[s, 0] - pos[s, 0], aim[s, 1] - pos[s, 2]) - travel
        left = (a + math.pi) % (2.0 * math.pi) - math.pi
        lo[s] = left if left < 0.0 else 0.0
        hi[s] = left if left > 0.0 else 0.0


lead_times_into = _lead_times
"""``lead_times_into(on, ..., lead_time, lo, hi)``: the kernel of :func:`lead_times` (for other modules' kernels)."""


def lead_times(crowd) -> tuple[np.ndarray, np.ndarray]:
    """How far the foot targets of the spiders on a rhythm lead the body (``systems.footing.ride_and_cast``).

    A foot lands on its target and stays there for a stance, while the body
    moves ``stance`` over it: it is centred under its rest point when the
    target leads by half a stance, ``stance / (2 v)`` seconds of the move (at
    most the legs' own lead, so a spider at a crawl or turning on the spot
    leads no more than without a rhythm).  The turn is led as long, but never
    past the heading the spider turns to: the heading of its way to the point
    it heads for (the planned corner, ``crowd.corner``, once the ``navigate``
    stage ran, else its target), less ``mover.facing``.  A turn that ends
    before the foot lifts again would leave the foot turned ahead of the body
    for its whole stance.

    Parameters
    ----------
    crowd : Crowd
        Reads ``speed``, ``rhythm``, ``climb``, ``leg_count``, ``pos``, ``yaw``,
        ``facing``, ``corner`` or ``target`` (S,), ``step_gap`` (L,) and the
        ``gait`` keys ``stride_speed``, ``max_stride``.

    Returns
    -------
    lead_time : (S,) float64
        Seconds (0 where the legs' own lead holds: no rhythm, a climber, no
        legs; inf for a spider on a rhythm standing still).
    turn_bounds : (S, 2) float64
        [lo, hi] of the lead of the turn (rad): [min(0, t), max(0, t)] for
        the turn t still to go; unbounded without a rhythm.
    """
    n = crowd.n_spiders
    on = crowd.rhythm & ~crowd.climb & (crowd.leg_count > 0)
    lead_time, lo, hi = np.empty(n), np.empty(n), np.empty(n)
    aim = crowd.corner if len(crowd.corner) == n else crowd.target
    with_facing = len(crowd.facing) == n
    _lead_times(on, crowd.speed, crowd.step_gap, crowd.leg_start, crowd.stride_speed, crowd.max_stride,
                np.ascontiguousarray(aim, np.float64), crowd.pos, crowd.yaw,
                crowd.facing if with_facing else np.zeros(n), with_facing, lead_time, lo, hi)
    return lead_time, np.column_stack([lo, hi])


@njit(cache=True, nogil=True, inline="always")
def _rank(r, front):  # pragma: no cover - compiled
    """How many legs are in front of leg ``r`` on its side (0 = the front leg)."""
    k = 0
    f = front[r]
    while f >= 0 and k < 64:
        k += 1
        f = front[f]
    return k


@njit(cache=True, nogil=True, inline="always")
def _offset(r, r0, front, opp, g, wave, b, pairs, beat):  # pragma: no cover - compiled
    k = _rank(r, front)
    side = (r - r0) % 2
    if opp[r] >= 0:
        side = 0 if r < opp[r] else 1
    if g == GALLOP:  # each pair lifts as the one before the one in front lands, a frame later (beat)
        o = -k * ((1.0 - b) / max(pairs - 1, 1) + beat)
    elif wave:
        o = 0.5 * side - k * (0.75 - 0.5 * b)
    else:
        o = 0.5 * ((k + side) % 2)
    return o - math.floor(o)


def leg_offset(crowd) -> np.ndarray:
    """(L,) each leg's phase offset in its spider's gait in use (0..1; see the module docstring)."""
    out = np.zeros(crowd.n_legs)
    _offsets(crowd.spider, crowd.leg_start, crowd.leg_count, crowd.front, crowd.opp, crowd.gait, crowd.wave,
             crowd.duty, crowd.step_rate * BEAT_TIME, out)
    return out


@njit(cache=True, nogil=True)
def _offsets(spider, leg_start, leg_count, front, opp, gait, wave, duty, beat, out):  # pragma: no cover - compiled
    for r in range(spider.shape[0]):
        s = spider[r]
        out[r] = _offset(r, leg_start[s], front, opp, gait[s], wave[s], duty[s], leg_count[s] // 2, beat[s])


@njit(cache=True, nogil=True)
def _choose_rhythm(lag, step_gap, reach, stepping, spider, leg_start, leg_count, opp, front, back, on, gait,
                   gait_want, wave, phase, duty, stance, step_rate, start, prio, rival,
                   hurry):  # pragma: no cover - compiled
    """:func:`choose_rhythm` (rows of the spiders not ``on`` are left alone).

    The alternating walk (most spiders) is done in flat passes over the legs, as
    :func:`systems.stepping.choose_steps`: a leg's offset there is 0 or 0.5, so
    whether a leg of either offset is due is worked out once a spider; the
    wave and the gallop go spider by spider (:func:`_choose_one`).
    """
    n_spiders = leg_start.shape[0]
    flat = np.zeros(n_spiders, np.bool_)  # the spiders of the flat passes
    due_zero = np.zeros(n_spiders, np.bool_)
    due_half = np.zeros(n_spiders, np.bool_)
    for s in range(n_spiders):
        hurry[s] = False
        if not on[s]:
            continue
        r0, n = leg_start[s], leg_count[s]
        if gait_want[s] != gait[s]:  # a change of gait waits for every foot to land
            for r in range(r0, r0 + n):
                start[r] = False
        elif gait[s] != GALLOP and not wave[s]:
            flat[s] = True
            b = duty[s]
            late = b + LATE_SHARE * (1.0 - b)
            for h in range(2):  # a leg of offset 0, of offset 0.5 (the psi of _choose_one)
                o = 0.5 * h
                psi = phase[s] + (o - math.floor(o))
                psi -= math.floor(psi)
                if h == 0:
                    due_zero[s] = psi >= b and psi < late
                else:
                    due_half[s] = psi >= b and psi < late
        else:
            _choose_one(s, lag, step_gap, reach, stepping, leg_start, leg_count, opp, front, back, gait, gait_want,
                        wave, phase, duty, stance, step_rate, start, prio, rival)
    n_legs = spider.shape[0]
    for r in range(n_legs):  # the alternating walk, as _choose_one
        s = spider[r]
        if not flat[s]:
            continue
        if stepping[r]:  # a foot in the air cannot start and blocks nothing
            start[r] = False
            rival[r] = -np.inf
            prio[r] = -np.inf
            continue
        length = stance[s]
        least = OFF_BEAT * length
        gap = step_gap[r] if step_gap[r] > least else least
        gap = gap if gap > 1e-9 else 1e-9
        due = False
        if lag[r] > MIN_LAG_SHARE * length:
            side = (r - leg_start[s]) % 2
            if opp[r] >= 0:
                side = 0 if r < opp[r] else 1
            due = due_half[s] if (_rank(r, front) + side) % 2 else due_zero[s]
        want = due or lag[r] > gap
        p = lag[r] / gap - float(r) * 1e-12
        if due:
            p += 1.0  # the leg whose turn it is goes first
        prio[r] = p
        start[r] = want
        rival[r] = p if want else -np.inf
        if want:
            busy = ((opp[r] >= 0 and stepping[opp[r]]) or (front[r] >= 0 and stepping[front[r]])
                    or (back[r] >= 0 and stepping[back[r]]))
            if busy:
                start[r] = False
                limit = LAG_EXTREME * gap
                if OVERDUE_REACH * reach[r] < limit:
                    limit = OVERDUE_REACH * reach[r]
                if not lag[r] > limit:
                    rival[r] = -np.inf
    for r in range(n_legs):  # a start loses to a neighbour of higher priority (as stepping._choose)
        if start[r] and flat[spider[r]]:
            for nb in (opp[r], front[r], back[r]):
                if not ((rival[nb] if nb >= 0 else -np.inf) < prio[r]):
                    start[r] = False
                    break
    for r in range(n_legs):  # a foot left behind, still waiting
        s = spider[r]
        if on[s] and not hurry[s] and not start[r] and not stepping[r]:
            least = OFF_BEAT * stance[s]
            gap = step_gap[r] if step_gap[r] > least else least
            if lag[r] > gap:
                hurry[s] = True


@njit(cache=True, nogil=True, inline="always")
def _choose_one(s, lag, step_gap, reach, stepping, leg_start, leg_count, opp, front, back, gait, gait_want, wave,
                phase, duty, stance, step_rate, start, prio, rival):  # pragma: no cover - compiled
    """The starts of spider ``s`` (its gait in use; no change of gait waiting).

    A foot in the air cannot start and blocks nothing (its rival is -inf); the
    phase of a planted foot is looked at only when it lags enough to be due."""
    r0, n = leg_start[s], leg_count[s]
    b, length, g = duty[s], stance[s], gait[s]
    beat = step_rate[s] * BEAT_TIME
    pairs = n // 2
    least = OFF_BEAT * length
    min_lag = MIN_LAG_SHARE * length
    late = b + LATE_SHARE * (1.0 - b)
    walk = g != GALLOP
    for r in range(r0, r0 + n):
        if stepping[r]:
            start[r] = False
            rival[r] = -np.inf
            prio[r] = -np.inf
            continue
        gap = step_gap[r] if step_gap[r] > least else least
        gap = gap if gap > 1e-9 else 1e-9
        due = False
        if lag[r] > min_lag:
            psi = phase[s] + _offset(r, r0, front, opp, g, wave[s], b, pairs, beat)
            psi -= math.floor(psi)
            due = psi >= b and psi < late
        want = due or lag[r] > gap
        p = lag[r] / gap - float(r) * 1e-12
        if due:
            p += 1.0  # the leg whose turn it is goes first
        prio[r] = p
        start[r] = want
        rival[r] = p if want else -np.inf
        if walk and want:
            busy = ((opp[r] >= 0 and stepping[opp[r]]) or (front[r] >= 0 and stepping[front[r]])
                    or (back[r] >= 0 and stepping[back[r]]))
            if busy:
                start[r] = False
                limit = LAG_EXTREME * gap
                if OVERDUE_REACH * reach[r] < limit:
                    limit = OVERDUE_REACH * reach[r]
                if not lag[r] > limit:
                    rival[r] = -np.inf
    if walk:  # the walk: a start loses to a neighbour of higher priority (as stepping._choose)
        for r in range(r0, r0 + n):
            if start[r]:
                for nb in (opp[r], front[r], back[r]):
                    if not ((rival[nb] if nb >= 0 else -np.inf) < prio[r]):
                        start[r] = False
                        break
        return
    # the gallop: a pair (a unit: a leg and its opposite) lifts whole, and one unit stays planted
    planted = 0
    for r in range(r0, r0 + n):
        o = opp[r]
        if o < 0 or r < o:
            both = not stepping[r] and (o < 0 or not stepping[o])
            if both:
                planted += 1
            if o >= 0:
                w = (start[r] or start[o]) and both
                p = prio[r] if prio[r] > prio[o] else prio[o]
                start[r], start[o] = w, w
                prio[r], prio[o] = p, p
            else:
                start[r] = start[r] and both
    allowed = planted - 1
    while True:  # more wishes than allowed: the units of highest priority go
        count = 0
        worst, worst_p = -1, np.inf
        for r in range(r0, r0 + n):
            o = opp[r]
            if start[r] and (o < 0 or r < o):
                count += 1
                if prio[r] < worst_p:
                    worst, worst_p = r, prio[r]
        if count <= allowed or worst < 0:
            break
        start[worst] = False
        if opp[worst] >= 0:
            start[opp[worst]] = False

def choose_rhythm(crowd, lag: np.ndarray, start: np.ndarray, on: np.ndarray,
                  hurry: np.ndarray | None = None) -> np.ndarray:
    """The legs of the spiders ``on`` that start a step this frame, written into ``start``.

    A leg starts when its phase enters its swing window (and its foot lags at
    all) or when it lags more than ``max(step_gap, OFF_BEAT * stance)``, and the
    invariant of its spider's gait allows it: a walk as
    :func:`systems.stepping.choose_steps` (the leg whose turn it is first); a
    gallop moves a pair whole and keeps a pair planted.  Nothing starts while
    a change of gait waits for the feet to land.

    Parameters
    ----------
    crowd : Crowd
    lag : (L,) float64
        Distance from each handle to its target.
    start : (L,) bool
        Written in place for the legs of the spiders ``on``; the others are kept.
    on : (S,) bool
    hurry : (S,) bool, optional
        Written in place: True for a spider with a planted foot left behind
        (lagging over ``OFF_BEAT`` stances and its step gap) that may not start:
        its swings are then made as fast as allowed, so the foot goes before it
        is out of reach (a sudden start or change of speed, a turn on the spot).

    Returns
    -------
    start : (L,) bool
    """
    n = crowd.n_legs
    if hurry is None:
        hurry = np.zeros(crowd.n_spiders, dtype=np.bool_)
    _choose_rhythm(np.ascontiguousarray(lag, np.float64), crowd.step_gap, crowd.reach, crowd.stepping,
                   crowd.spider, crowd.leg_start, crowd.leg_count, crowd.opp, crowd.front, crowd.back, on,
                   crowd.gait, crowd.gait_want, crowd.wave, crowd.phase, crowd.duty, crowd.stance, crowd.step_rate,
                   start, np.empty(n), np.empty(n), hurry)
    return start


def swing_rates(crowd, on: np.ndarray, hurry: np.ndarray) -> tuple:
    """The rhythm's part of :func:`systems.stepping.advance_steps` (its ``rhythm`` argument).

    Per spider (S,): the swing progress per second of the spiders ``on``
    (``crowd.swing_rate``, 0 for the others: they swing at leg_speed), the way
    the target moves during a swing (``crowd.swing_extra``, m, which the lag
    rules of the swing do not count; both written by :func:`advance_rhythm`),
    ``hurry`` (from :func:`choose_rhythm`) and whether it gallops.
    """
    return crowd.spider, crowd.swing_rate, crowd.swing_extra, hurry, crowd.gait == GALLOP, crowd.opp


advance_rhythm_into = _advance_rhythm
"""The kernel of :func:`advance_rhythm` (for other modules' kernels)."""
choose_rhythm_into = _choose_rhythm
"""The kernel of :func:`choose_rhythm` (for other modules' kernels)."""


def warmup() -> None:
    """Load (or compile) the kernels."""
    from arakne.components.crowd import Crowd

    c = Crowd()
    one = np.ones(1)
    c.speed, c.leg_start, c.leg_count = np.array([1.0]), np.array([0]), np.array([4])
    c.leg_speed, c.step_gap, c.stepping, c.reach = np.full(4, 6.0), np.full(4, 0.5), np.zeros(4, bool), np.full(4, 2.0)
    c.rhythm, c.climb, c.wave = np.array([True]), np.array([False]), np.array([False])
    c.duty_slow, c.duty_fall, c.stride_speed, c.max_stride = one * 0.8, one * 0.045, one * 2.0, one * 2.0
    c.gallop_speed, c.walk_speed = one * 4.5, one * 3.5
    c.gait, c.gait_want = np.zeros(1, np.int64), np.zeros(1, np.int64)
    c.phase, c.duty, c.stance, c.step_rate = np.zeros(1), np.zeros(1), np.zeros(1), np.zeros(1)
    c.swing_rate, c.swing_extra = np.zeros(1), np.zeros(1)
    c.spider, c.opp = np.zeros(4, np.int64), np.array([1, 0, 3, 2])
    c.front, c.back = np.array([-1, -1, 0, 1]), np.array([2, 3, -1, -1])
    advance_rhythm(c, 1 / 60)
    c.pos, c.yaw, c.facing, c.target = np.zeros((1, 3)), np.zeros(1), np.zeros(1), np.ones((1, 2))
    c.corner = np.zeros((0, 2))
    lead_times(c)
    leg_offset(c)
    choose_rhythm(c, np.ones(4), np.zeros(4, bool), np.array([True]))
