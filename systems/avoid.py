"""Local avoidance between spider bodies: predictive separation plus a hard no-overlap rule.

Pure numba kernels over all spiders at once, with a uniform neighbour grid
(counting sort into cells), so the cost grows with the spiders near each one, not
with the square of the crowd.

The steering is the time-to-closest-approach rule that game crowds use
(Reynolds' unaligned collision avoidance; Karamouzas et al.'s predictive
forces): for each neighbour, where will the two be at their closest within
``HORIZON`` seconds, walking at their wanted velocities?  If closer than
their radii and a margin, steer away from that point, harder the sooner and
the deeper; a nearly head-on meeting (no side to choose) leans right, so
crossings become a roundabout, not a deadlock.  Two bodies already in
contact never walk further into each other: the closing part of the
velocity is removed and, if that leaves the walker nearly still, it slides
along the other to its right.

Bodies are discs of the footprint's half diagonal (a disc holds the yawed
box at any yaw), so discs apart means boxes apart.  :func:`keep_apart` then
takes back the move of any spider that would come closer to another than
their radii while already that close: moves that are taken back leave the
last frame's (non-overlapping) positions, so bodies never overlap.
"""

from __future__ import annotations

import math

import numpy as np
from arakne.systems.jit import njit, prange

from arakne.systems.parallel import STEER, twin

HORIZON = 1.0
"""How far ahead (s) meetings are foreseen."""
MARGIN = 0.15
"""Room (m) kept between two body discs when steering."""
STRENGTH = 1.5
"""Steering gain: velocity change per unit urgency, in move speeds."""
CROWD_RINGS = 3.0
"""How many body widths round a shared final target a waiting crowd may fill."""
JAMMED = 0.3
"""A spider let walk less than this share of its wanted move is jammed."""
RIGHT_BIAS = 0.35
"""Share of each avoidance turned to the walker's right (breaks symmetric meetings)."""


def body_radius(size: np.ndarray) -> np.ndarray:
    """(s,) disc radius of each body footprint: half the diagonal of [width, length]."""
    return 0.5 * np.hypot(size[:, 0], size[:, 2])


@njit(cache=True, nogil=True)
def neighbour_grid(xz, cell):
    """Counting-sort neighbour grid: the agents of cell (gx, gz) are
    ``order[start[k]:start[k + 1]]`` with ``k = gx * nz + gz``."""
    n = xz.shape[0]
    cx = np.empty(n, np.int64)
    cz = np.empty(n, np.int64)
    for i in range(n):
        cx[i] = int(math.floor(xz[i, 0] / cell))
        cz[i] = int(math.floor(xz[i, 1] / cell))
    x0, z0 = cx.min(), cz.min()
    cx -= x0
    cz -= z0
    nx = cx.max() + 1
    nz = cz.max() + 1
    start = np.zeros(nx * nz + 1, np.int64)
    for i in range(n):
        start[cx[i] * nz + cz[i] + 1] += 1
    for k in range(nx * nz):
        start[k + 1] += start[k]
    fill = start[:-1].copy()
    order = np.empty(n, np.int64)
    for i in range(n):
        k = cx[i] * nz + cz[i]
        order[fill[k]] = i
        fill[k] += 1
    return cx, cz, nx, nz, start, order


#: contacts a spider's steering remembers from its first pass over the neighbours (more: a second pass)
CONTACTS = 32


@njit(cache=True, nogil=True)
def steer_one(i, xz, vel, speed, radius, max_speed, active, cx, cz, nx_, nz_, start, order, touching, out):
    """The avoiding velocity of spider ``i`` (the neighbour grid given).

    ``speed`` (s,) is each spider's wanted speed (``|vel|``): a neighbour
    farther than the two radii, the margin and both speeds' worth of the
    horizon cannot come close, so it is passed over before the closest
    approach is worked out.  ``touching`` is scratch for the neighbours in
    contact, found in the same pass.
    """
    vx = vel[i, 0]
    vz = vel[i, 1]
    if not active[i]:
        out[i, 0] = vx
        out[i, 1] = vz
        return
    sp = math.hypot(vx, vz)
    if sp > 1e-9:
        fx, fz = vx / sp, vz / sp
    else:
        fx, fz = 0.0, 0.0
    rx, rz = -fz, fx  # right of the walking direction (y up)
    ax = 0.0
    az = 0.0
    contacts = 0
    for gx in range(max(cx[i] - 1, 0), min(cx[i] + 2, nx_)):
        for gz in range(max(cz[i] - 1, 0), min(cz[i] + 2, nz_)):
            k = gx * nz_ + gz
            for a in range(start[k], start[k + 1]):
                j = order[a]
                if j == i:
                    continue
                px = xz[i, 0] - xz[j, 0]
                pz = xz[i, 1] - xz[j, 1]
                reach = radius[i] + radius[j] + MARGIN
                p2 = px * px + pz * pz
                far = reach + (sp + speed[j]) * HORIZON  # |closest approach| >= |p| - |v_i - v_j| * HORIZON
                if p2 > far * far * (1.0 + 1e-9):
                    continue
                if p2 <= reach * reach * (1.0 + 1e-9):  # in contact range (the second pass's test)
                    if contacts < touching.shape[0]:
                        touching[contacts] = j
                    contacts += 1
                wx = vx - vel[j, 0]
                wz = vz - vel[j, 1]
                w2 = wx * wx + wz * wz
                t = 0.0
                if w2 > 1e-12:
                    t = min(max(-(px * wx + pz * wz) / w2, 0.0), HORIZON)
                qx = px + wx * t
                qz = pz + wz * t
                if qx * qx + qz * qz > reach * reach * (1.0 + 1e-9):  # clearly apart: skip the hypot
                    continue
                d = math.hypot(qx, qz)
                if d >= reach:
                    continue
                urgency = (reach - d) / reach * (1.0 - 0.5 * t / HORIZON)
                if d > 1e-6:
                    ux, uz = qx / d, qz / d
                elif sp > 1e-9:
                    ux, uz = rx, rz
                else:
                    dd = math.hypot(px, pz)
                    ux, uz = (px / dd, pz / dd) if dd > 1e-9 else (1.0, 0.0)
                # lean right only when the meeting is nearly head-on (no side to choose)
                bias = RIGHT_BIAS * max(0.0, 1.0 - d / (0.5 * reach))
                ax += urgency * ((1.0 - bias) * ux + bias * rx)
                az += urgency * ((1.0 - bias) * uz + bias * rz)
    nx = vx + STRENGTH * max_speed[i] * ax
    nz = vz + STRENGTH * max_speed[i] * az
    # in contact: never walk further into a neighbour; slide along it (to the right if stuck)
    if contacts <= touching.shape[0]:
        for c in range(contacts):
            nx, nz = _slide(i, touching[c], xz, radius, sp, rx, rz, nx, nz)
    else:  # more contacts than the scratch holds: the neighbours again, in the same order
        for gx in range(max(cx[i] - 1, 0), min(cx[i] + 2, nx_)):
            for gz in range(max(cz[i] - 1, 0), min(cz[i] + 2, nz_)):
                k = gx * nz_ + gz
                for a in range(start[k], start[k + 1]):
                    j = order[a]
                    if j != i:
                        nx, nz = _slide(i, j, xz, radius, sp, rx, rz, nx, nz)
    m = math.hypot(nx, nz)
    if m > max_speed[i]:
        nx *= max_speed[i] / m
        nz *= max_speed[i] / m
    out[i, 0] = nx
    out[i, 1] = nz


@njit(cache=True, nogil=True)
def _slide(i, j, xz, radius, sp, rx, rz, nx, nz):
    """Velocity ``(nx, nz)`` of ``i`` with the part walking into ``j`` removed, if they touch."""
    px = xz[i, 0] - xz[j, 0]
    pz = xz[i, 1] - xz[j, 1]
    touch = radius[i] + radius[j] + MARGIN
    if px * px + pz * pz > touch * touch * (1.0 + 1e-9):  # clearly apart
        return nx, nz
    dd = math.hypot(px, pz)
    if dd >= touch or dd < 1e-9:
        return nx, nz
    ex, ez = px / dd, pz / dd  # from j to i
    into = nx * ex + nz * ez
    if into < 0.0:
        nx -= into * ex
        nz -= into * ez
        if math.hypot(nx, nz) < 0.25 * sp:
            tx, tz = ez, -ex  # a tangent; pick the one on the walker's right
            if tx * rx + tz * rz < 0.0:
                tx, tz = -tx, -tz
            nx += 0.5 * sp * tx
            nz += 0.5 * sp * tz
    return nx, nz


@njit(cache=True, nogil=True)
def speeds_of(vel):
    n = vel.shape[0]
    speed = np.empty(n)
    for i in range(n):
        speed[i] = math.hypot(vel[i, 0], vel[i, 1])
    return speed


#: spiders per block of the parallel steering (one scratch a block)
STEER_BLOCK = 256


@twin(cost=STEER)
def _steer(xz, vel, radius, max_speed, active, cell, out):
    cx, cz, nx_, nz_, start, order = neighbour_grid(xz, cell)
    speed = speeds_of(vel)
    n = xz.shape[0]
    for b in prange((n + STEER_BLOCK - 1) // STEER_BLOCK):
        touching = np.empty(CONTACTS, np.int64)
        for i in range(b * STEER_BLOCK, min(n, (b + 1) * STEER_BLOCK)):
            steer_one(i, xz, vel, speed, radius, max_speed, active, cx, cz, nx_, nz_, start, order, touching,
                       out)


def avoid_velocities(xz, vel, radius, max_speed, active, dt: float = 1 / 60):
    """Wanted velocities bent away from foreseen meetings.

    Parameters
    ----------
    xz : (s, 2) float64, body positions [x, z]
    vel : (s, 2) float64, wanted velocities
    radius : (s,) float64, body disc radii
    max_speed : (s,) float64, speed caps (the result never exceeds them)
    active : (s,) bool, spiders that steer (the others keep ``vel`` but are avoided)

    Returns
    -------
    out : (s, 2) float64
    """
    xz = np.ascontiguousarray(xz, dtype=np.float64)
    vel = np.ascontiguousarray(vel, dtype=np.float64)
    out = np.empty_like(vel)
    if len(xz) == 0:
        return out
    radius = np.ascontiguousarray(radius, dtype=np.float64)
    top = float(np.max(max_speed, initial=0.0))
    cell = max(2.0 * float(radius.max()) + MARGIN + 2.0 * top * HORIZON, 1e-3)
    _steer(len(xz), xz, vel, radius, np.ascontiguousarray(max_speed, dtype=np.float64),
           np.ascontiguousarray(active, dtype=np.bool_), cell, out)
    return out


@njit(cache=True, nogil=True)
def hold_moves(old, new, radius, cell, out):
    n = old.shape[0]
    for i in range(n):
        out[i, 0] = new[i, 0]
        out[i, 1] = new[i, 1]
    held = np.zeros(n, np.bool_)
    cx, cz, nx_, nz_, start, order = neighbour_grid(old, cell)
    changed = True
    passes = 0
    while changed and passes < n + 1:
        changed = False
        passes += 1
        for i in range(n):
            if held[i]:
                continue
            for gx in range(max(cx[i] - 1, 0), min(cx[i] + 2, nx_)):
                for gz in range(max(cz[i] - 1, 0), min(cz[i] + 2, nz_)):
                    k = gx * nz_ + gz
                    for a in range(start[k], start[k + 1]):
                        if held[i]:
                            break
                        j = order[a]
                        if j == i:
                            continue
                        r = radius[i] + radius[j]
                        dn = math.hypot(out[i, 0] - out[j, 0], out[i, 1] - out[j, 1])
                        if dn >= r:
                            continue
                        do = math.hypot(old[i, 0] - old[j, 0], old[i, 1] - old[j, 1])
                        if dn >= do:  # too close already, but not closing in
                            continue
                        for m in (i, j):
                            if not held[m]:
                                held[m] = True
                                out[m, 0] = old[m, 0]
                                out[m, 1] = old[m, 1]
                        changed = True
    return held


def keep_apart(old_xz, new_xz, radius):
    """New positions with the moves that would bring two bodies into contact taken back.

    Parameters
    ----------
    old_xz, new_xz : (s, 2) float64, positions before and after this frame's move
    radius : (s,) float64, body disc radii

    Returns
    -------
    xz : (s, 2) float64
    held : (s,) bool, spiders whose move was taken back
    """
    old = np.ascontiguousarray(old_xz, dtype=np.float64)
    new = np.ascontiguousarray(new_xz, dtype=np.float64)
    out = np.empty_like(new)
    if len(old) == 0:
        return out, np.zeros(0, bool)
    radius = np.ascontiguousarray(radius, dtype=np.float64)
    step = float(np.max(np.hypot(*(new - old).T), initial=0.0))
    cell = max(2.0 * float(radius.max()) + 2.0 * step, 1e-3)
    held = hold_moves(old, new, radius, cell, out)
    return out, held


@njit(cache=True, nogil=True)
def crowded_pass(xz, goal, wants, radius, near, settled, cell, out):
    n = xz.shape[0]
    cx, cz, nx_, nz_, start, order = neighbour_grid(xz, cell)
    for i in range(n):
        out[i] = False
        if not wants[i]:
            continue
        di = math.hypot(xz[i, 0] - goal[i, 0], xz[i, 1] - goal[i, 1])
        if di > near[i]:
            continue
        for gx in range(max(cx[i] - 1, 0), min(cx[i] + 2, nx_)):
            for gz in range(max(cz[i] - 1, 0), min(cz[i] + 2, nz_)):
                k = gx * nz_ + gz
                for a in range(start[k], start[k + 1]):
                    j = order[a]
                    if j == i or out[i]:
                        continue
                    dij = math.hypot(xz[i, 0] - xz[j, 0], xz[i, 1] - xz[j, 1])
                    dj = math.hypot(xz[j, 0] - goal[i, 0], xz[j, 1] - goal[i, 1])
                    if settled[j] and dij < radius[i] + radius[j] + 2.0 * MARGIN and dj < di:
                        out[i] = True


def crowded_arrivals(xz, goal, wants, radius, stop_distance, jammed=None) -> np.ndarray:
    """Spiders that cannot get nearer their final target because others stand there.

    A spider counts as there when it is jammed (the others took most of its
    move), within ``stop_distance`` plus ``CROWD_RINGS`` body widths of its
    goal, and touches a settled spider (one at its own target, jammed, or
    itself stopped this way) that is nearer to that goal: a crowd sent to
    one point fills the space round it ring by ring instead of pushing for
    ever (the waypoint after it can then be taken); the one nearest the
    point keeps going.

    Parameters
    ----------
    xz, goal : (s, 2) float64; wants : (s,) bool, spiders heading for a final target
    radius, stop_distance : (s,) float64
    jammed : (s,) bool, optional, spiders whose move the crowd took (default: all)

    Returns
    -------
    crowded : (s,) bool
    """
    out = np.zeros(len(xz), bool)
    if len(xz) < 2 or not np.any(wants):
        return out
    xz = np.ascontiguousarray(xz, dtype=np.float64)
    goal = np.ascontiguousarray(goal, dtype=np.float64)
    wants = np.ascontiguousarray(wants, dtype=np.bool_)
    radius = np.ascontiguousarray(radius, dtype=np.float64)
    near = stop_distance + CROWD_RINGS * (2.0 * radius + MARGIN)
    cell = max(2.0 * float(radius.max()) + 2.0 * MARGIN, 1e-3)
    jammed = np.ones(len(xz), bool) if jammed is None else np.asarray(jammed, dtype=bool)
    wants = wants & jammed
    there = np.hypot(*(xz - goal).T) < stop_distance + 0.05
    for _ in range(int(CROWD_RINGS) + 1):  # one ring further out each pass
        settled = there | jammed | out
        nxt = np.zeros(len(xz), bool)
        crowded_pass(xz, goal, wants, radius, near, settled, cell, nxt)
        if np.array_equal(nxt, out):
            break
        out = nxt
    return out


def keep_clear(crowd, new_xz: np.ndarray, dt: float, goal=None, final=None):
    """This frame's moves of the crowd, bent round the other spiders and never into them.

    Spiders with ``avoid`` off walk as they want (the others still keep clear
    of them, and none is let into contact).  Returns the new [x, z] (s, 2) and
    which spiders are stopped by a crowd at their final target
    (:func:`crowded_arrivals`; ``goal`` is what each heads for, ``final``
    whether that is its last point).
    """
    old = crowd.pos[:, [0, 2]]
    radius = body_radius(crowd.size)
    vel = (new_xz - old) / dt
    vel = avoid_velocities(old, vel, radius, crowd.move_speed, crowd.avoid)
    crowded = np.zeros(len(old), bool)
    if len(old) == 1:  # no one to keep apart from, no crowd at the target
        return old + vel * dt, crowded
    moved, _ = keep_apart(old, old + vel * dt, radius)
    if goal is not None:
        wants = crowd.has_target & crowd.avoid & (np.ones(len(old), bool) if final is None else final)
        wanted = np.hypot(*(new_xz - old).T)
        jammed = (wanted > 1e-9) & (np.hypot(*(moved - old).T) < JAMMED * wanted)
        crowded = crowded_arrivals(old, goal, wants, radius, crowd.stop_distance, jammed)
    return moved, crowded
