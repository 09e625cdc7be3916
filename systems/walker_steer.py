"""The walkers' steering of one frame, fused: one compiled call over the whole crowd.

Pure kernel (no esper).  :func:`steer_walkers` does what the ``steering``
stage's steps did one array at a time: the arrive step
(:func:`systems.arrive.arrive`, the ``facing`` turn round it included), the
avoidance (:func:`systems.avoid.keep_clear`: the bent velocities, the moves
taken back, the crowd at a shared target), the clip to the terrain square, and
the new heading and forward vector (:func:`systems.frames.forward_on`) of
every walker.  :func:`moves_on` tells whether the arrivals send anyone on
(a spider standing at the end of its route costs no waypoint look-up).  A lone spider, or a crowd with avoidance off, skips the
neighbour grid's passes it has no use for.

Every number is the numpy steps' own, bit for bit: the same kernels
(:func:`systems.arrive.arrive_rows`, :func:`systems.avoid.steer_one`,
``hold_moves``, ``crowded_pass``, :func:`systems.frames.forward_on_rows`) in the same
order, with the glue between them written out element by element in numpy's
operations and order.  Crowds big enough for the parallel avoidance
(:data:`SERIAL_MOST`) keep the unfused steps.
"""

from __future__ import annotations

import numpy as np

from arakne.systems.arrive import arrive_rows, wrap_one
from arakne.systems import avoid as _avoid
from arakne.systems.avoid import (CONTACTS, CROWD_RINGS, HORIZON, JAMMED, MARGIN, crowded_pass, hold_moves,
                                  neighbour_grid, speeds_of, steer_one)
from arakne.systems.frames import forward_on_rows
from arakne.systems.jit import njit

__all__ = ["SERIAL_MOST", "moves_on", "steer_walkers", "warmup"]

SERIAL_MOST = _avoid._steer.min_items - 1
"""The most spiders :func:`steer_walkers` takes; a bigger crowd's avoidance runs in parallel, unfused."""


@njit(cache=True, nogil=True)
def _max_into(acc, v):
    """numpy's ``maximum`` of two floats (a NaN wins)."""
    return acc if (acc >= v or acc != acc) else v


@njit(cache=True, nogil=True)
def _at_least(x, low):
    """Python's ``max(x, low)`` of two floats (``x`` unless ``low`` is greater)."""
    return low if low > x else x


@njit(cache=True, nogil=True)
def _clip(x, half):
    """``np.clip(x, -half, half)`` of a float, in numpy's order (the lower bound, then the upper; a NaN stays)."""
    y = x if (x != x or x > -half) else -half
    return y if (y != y or y < half) else half


@njit(cache=True, nogil=True)
def _crowded_arrivals(old, goal, wants, radius, stop_distance, jammed):
    """:func:`systems.avoid.crowded_arrivals` (two spiders or more, ``jammed`` given), element by element.

    Only a spider that wants its final target and is jammed can be crowded
    (``crowded_pass`` looks at no other): with none, no pass is made.
    """
    n = old.shape[0]
    out = np.zeros(n, np.bool_)
    want = np.empty(n, np.bool_)
    anyone = False
    for i in range(n):
        want[i] = wants[i] and jammed[i]
        anyone = anyone or want[i]
    if not anyone:  # nobody jammed on the way to a final target: nobody is crowded
        return out
    near = np.empty(n)
    rmax = radius[0]
    for i in range(n):
        near[i] = stop_distance[i] + CROWD_RINGS * (2.0 * radius[i] + MARGIN)
        rmax = _max_into(rmax, radius[i])
    cell = _at_least(2.0 * rmax + 2.0 * MARGIN, 1e-3)
    there = np.empty(n, np.bool_)
    for i in range(n):
        there[i] = np.hypot(old[i, 0] - goal[i, 0], old[i, 1] - goal[i, 1]) < stop_distance[i] + 0.05
    settled = np.empty(n, np.bool_)
    for _ in range(int(CROWD_RINGS) + 1):  # one ring further out each pass
        for i in range(n):
            settled[i] = there[i] or jammed[i] or out[i]
        nxt = np.zeros(n, np.bool_)
        crowded_pass(old, goal, want, radius, near, settled, cell, nxt)
        same = True
        for i in range(n):
            if nxt[i] != out[i]:
                same = False
        if same:
            break
        out = nxt
    return out


@njit(cache=True, nogil=True)
def _keep_clear(pos, new_xz, dt, goal, final, has_final, has_target, avoid, size, move_speed, stop_distance,
                arrived):
    """:func:`systems.avoid.keep_clear` of the crowd into ``new_xz`` (s, 2); the crowded ones join ``arrived``."""
    n = pos.shape[0]
    old = np.empty((n, 2))
    radius = np.empty(n)
    vel = np.empty((n, 2))
    for i in range(n):
        old[i, 0], old[i, 1] = pos[i, 0], pos[i, 2]
        radius[i] = 0.5 * np.hypot(size[i, 0], size[i, 2])
        vel[i, 0] = (new_xz[i, 0] - old[i, 0]) / dt
        vel[i, 1] = (new_xz[i, 1] - old[i, 1]) / dt
    # avoid_velocities
    top = 0.0
    rmax = radius[0]
    for i in range(n):
        top = _max_into(top, move_speed[i])
        rmax = _max_into(rmax, radius[i])
    cell = _at_least(2.0 * rmax + MARGIN + 2.0 * top * HORIZON, 1e-3)
    cx, cz, nx_, nz_, start, order = neighbour_grid(old, cell)
    speed = speeds_of(vel)
    touching = np.empty(CONTACTS, np.int64)
    bent = np.empty((n, 2))
    for i in range(n):
        steer_one(i, old, vel, speed, radius, move_speed, avoid, cx, cz, nx_, nz_, start, order, touching, bent)
    if n == 1:  # no one to keep apart from, no crowd at the target
        new_xz[0, 0] = old[0, 0] + bent[0, 0] * dt
        new_xz[0, 1] = old[0, 1] + bent[0, 1] * dt
        return
    # keep_apart
    new = np.empty((n, 2))
    step = 0.0
    for i in range(n):
        new[i, 0] = old[i, 0] + bent[i, 0] * dt
        new[i, 1] = old[i, 1] + bent[i, 1] * dt
        step = _max_into(step, np.hypot(new[i, 0] - old[i, 0], new[i, 1] - old[i, 1]))
    moved = np.empty((n, 2))
    hold_moves(old, new, radius, _at_least(2.0 * rmax + 2.0 * step, 1e-3), moved)
    # crowded_arrivals: the ones jammed near a final target others stand on
    wants = np.empty(n, np.bool_)
    jammed = np.empty(n, np.bool_)
    for i in range(n):
        wants[i] = has_target[i] and avoid[i] and (final[i] if has_final else True)
        wanted = np.hypot(new_xz[i, 0] - old[i, 0], new_xz[i, 1] - old[i, 1])
        jammed[i] = wanted > 1e-9 and np.hypot(moved[i, 0] - old[i, 0], moved[i, 1] - old[i, 1]) < JAMMED * wanted
    crowded = _crowded_arrivals(old, goal, wants, radius, stop_distance, jammed)
    for i in range(n):
        new_xz[i, 0], new_xz[i, 1] = moved[i, 0], moved[i, 1]
        arrived[i] = arrived[i] or crowded[i]


@njit(cache=True, nogil=True)
def steer_walkers(pos, yaw, goal, has_target, move_speed, slow_distance, stop_distance, turn_speed, dt, final,
                  has_final, facing, has_facing, avoid, size, up, forward, speed, climb, half):
    """One frame of the ``steering`` stage for s spiders (the walkers move; every spider is avoided).

    Parameters
    ----------
    pos : (s, 3) float64
        Body positions; the walkers' x and z are written.
    yaw, speed : (s,) float64
        Headings and speeds along the facing; the walkers' are written.
    goal : (s, 2) float64
        What each heads for (the corner navigate gave, else the target).
    has_target, avoid, climb : (s,) bool
        ``climb``: climbers, which enter the avoidance with their wanted move
        but are not moved here.
    move_speed, slow_distance, stop_distance, turn_speed : (s,) float64
    dt : float
    final : (s,) bool
        Whether ``goal`` is the last point of the way (read when ``has_final``).
    has_final : bool
    facing : (s,) float64
        ``mover.facing`` (read when ``has_facing``).
    has_facing : bool
    size : (s, 3) float64
        Body sizes (the avoidance's discs).
    up : (s, 3) float64
    forward : (s, 3) float64
        The walkers' rows are written (the heading in the body plane).
    half : float
        Half the terrain square's side (x and z are clipped to it).

    Returns
    -------
    arrived : (s,) bool
        Walkers at their final target, or stopped by a crowd there.
    count : int
        How many arrived.
    """
    n = pos.shape[0]
    turned = False
    if has_facing:
        for i in range(n):
            if facing[i] != 0.0:
                turned = True
    heading = yaw
    if turned:  # steer the heading of travel; the body's yaw is facing behind it
        heading = np.empty(n)
        for i in range(n):
            heading[i] = wrap_one(yaw[i] + facing[i])
    new_xz, new_yaw, spd, arrived = np.empty((n, 2)), np.empty(n), np.empty(n), np.empty(n, np.bool_)
    arrive_rows(pos, heading, goal, has_target, move_speed, slow_distance, stop_distance, turn_speed, dt, final,
            has_final, new_xz, new_yaw, spd, arrived)
    if turned:
        for i in range(n):
            new_yaw[i] = wrap_one(new_yaw[i] - facing[i])
    anyone = False
    for i in range(n):
        if avoid[i]:
            anyone = True
    if anyone:
        _keep_clear(pos, new_xz, dt, goal, final, has_final, has_target, avoid, size, move_speed, stop_distance,
                    arrived)
    fwd = np.empty((n, 3))
    forward_on_rows(up, new_yaw, forward, True, fwd)
    count = 0
    for i in range(n):
        if climb[i]:
            arrived[i] = False
            continue
        pos[i, 0] = _clip(new_xz[i, 0], half)
        pos[i, 2] = _clip(new_xz[i, 1], half)
        yaw[i] = new_yaw[i]
        forward[i, 0], forward[i, 1], forward[i, 2] = fwd[i, 0], fwd[i, 1], fwd[i, 2]
        speed[i] = spd[i]
        if arrived[i]:
            count += 1
    return arrived, count


@njit(cache=True, nogil=True)
def moves_on(arrived, waypoint, count, patrol) -> bool:
    """Whether :func:`systems.waypoints.next_waypoints` sends any spider that ``arrived`` on (else it changes nothing).

    Parameters
    ----------
    arrived : (s,) bool
    waypoint : (s,) int64
        ``Crowd.waypoint``.
    count : (r,) int64 and patrol : (r,) bool
        ``Route.count`` and ``Route.patrol`` (the first ``r`` spiders have a route).

    Returns
    -------
    bool
        True when an arrived spider has a waypoint after its current one, or
        patrols a route of more than one.  A crowd standing at the ends of its
        routes gives False: no waypoint is looked up.
    """
    for i in range(min(arrived.shape[0], count.shape[0])):
        if arrived[i] and (waypoint[i] + 1 < count[i] or (patrol[i] and count[i] > 1)):
            return True
    return False


def warmup() -> None:
    """Load (or compile) :func:`steer_walkers` for the types the stage passes."""
    for n in (1, 2):
        f, b = np.ones(n), np.ones(n, np.bool_)
        pos = np.zeros((n, 3))
        pos[:, 0] = np.arange(n)
        up = np.zeros((n, 3))
        up[:, 1] = 1.0
        fwd = np.zeros((n, 3))
        fwd[:, 2] = 1.0
        steer_walkers(pos, np.zeros(n), np.ones((n, 2)), b, f, f, f * 0.1, f, 1 / 60, b, True, np.zeros(n), True, b,
                      np.full((n, 3), 0.5), up, fwd, np.zeros(n), ~b, 10.0)
    moves_on(np.ones(2, np.bool_), np.zeros(2, np.int64), np.array([1, 3]), np.zeros(2, np.bool_))
