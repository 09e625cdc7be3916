"""Plan a way over a walkable map: grid A*, then a few corners.

Pure kernels (no esper).  The search is pyastar2d's C A* over the map's cell
costs (8 neighbours); measured against a numba heap A* (octile costs) it was
about 3x faster on the same maps (see benchmarks/nav_bench.py).  The cell path is then
pulled tight (:func:`simplify`): a straight run replaces cells when it is
walkable and costs no more than the cells it skips, so the corners keep the
clearance the search paid for.
"""

from __future__ import annotations

import math

import numpy as np
import pyastar2d
from arakne.systems.jit import njit

from arakne.systems.navgrid import NavGrid

APPROACH = 1.0
"""How far (m) before the stop short of an unreachable goal the last turn is made."""


@njit(cache=True, nogil=True)
def _line_cost(weights, r0, c0, r1, c1, cell):
    """Cost of walking straight between two cell centres (inf if it crosses a blocked cell)."""
    n0, n1 = weights.shape
    dr = r1 - r0
    dc = c1 - c0
    length = math.hypot(dr, dc) * cell
    steps = int(3 * max(abs(dr), abs(dc))) + 1
    total = 0.0
    for k in range(steps + 1):
        t = k / steps
        fr = r0 + dr * t
        fc = c0 + dc * t
        # blocked: any cell the body centre brushes near this sample; cost: the cell under it
        for er in (-0.3, 0.3):
            for ec in (-0.3, 0.3):
                r = int(math.floor(fr + er + 0.5))
                c = int(math.floor(fc + ec + 0.5))
                if r < 0 or r >= n0 or c < 0 or c >= n1:
                    return np.inf
                if not (weights[r, c] < np.inf):
                    return np.inf
        worst = weights[int(math.floor(fr + 0.5)), int(math.floor(fc + 0.5))]
        wk = 0.5 if (k == 0 or k == steps) else 1.0
        total += wk * worst
    return total * length / steps


@njit(cache=True, nogil=True)
def _pull(cells, weights, cell):
    """Indices into ``cells`` of the corners of the pulled-tight path (first and last kept).

    From each corner, the farthest cell found by galloping out and bisecting
    back whose straight line costs no more than the cells it replaces (the
    search's own cost measure; 2 % slack), so shortcuts never trade the
    clearance the search paid for.
    """
    m = cells.shape[0]
    step = np.zeros(m)
    for k in range(1, m):
        d = math.hypot(cells[k, 0] - cells[k - 1, 0], cells[k, 1] - cells[k - 1, 1]) * cell
        step[k] = d * 0.5 * (weights[cells[k, 0], cells[k, 1]] + weights[cells[k - 1, 0], cells[k - 1, 1]])
    along = np.cumsum(step)  # cost of the cell path from its start
    keep = np.empty(m, np.int64)
    keep[0] = 0
    nk = 1
    i = 0
    while i < m - 1:
        # gallop out (1, 2, 4, ... cells) while the shortcut pays, then bisect back
        good = i + 1
        bad = m
        k = 2
        while i + k < m:
            j = i + k
            if _line_cost(weights, cells[i, 0], cells[i, 1], cells[j, 0], cells[j, 1], cell) \
                    <= (along[j] - along[i]) * 1.02 + 1e-9:
                good = j
                k *= 2
            else:
                bad = j
                break
        if bad == m and good < m - 1:
            j = m - 1
            if _line_cost(weights, cells[i, 0], cells[i, 1], cells[j, 0], cells[j, 1], cell) \
                    <= (along[j] - along[i]) * 1.02 + 1e-9:
                good = j
        while bad - good > 1:
            j = (good + bad) // 2
            if _line_cost(weights, cells[i, 0], cells[i, 1], cells[j, 0], cells[j, 1], cell) \
                    <= (along[j] - along[i]) * 1.02 + 1e-9:
                good = j
            else:
                bad = j
        keep[nk] = good
        nk += 1
        i = good
    return keep[:nk]


def simplify(cells: np.ndarray, weights: np.ndarray, cell: float = 1.0) -> np.ndarray:
    """The corners of a cell path, pulled tight.

    Parameters
    ----------
    cells : (m, 2) int, (row, col) cells from start to goal
    weights : (n, n) float32, the map's cell costs
    cell : float, cell side (m)

    Returns
    -------
    corners : (k, 2) int, a subset of ``cells``, first and last included
    """
    cells = np.ascontiguousarray(cells, dtype=np.int64)
    if len(cells) <= 2:
        return cells
    return cells[_pull(cells, weights, float(cell))]


def straight_clear(grid: NavGrid, start_xz, goal_xz) -> bool:
    """Whether walking straight from start to goal crosses only walkable cells of base cost.

    Open ground needs no search: the plan is then the goal itself.
    """
    return bool(straight_clear_many(grid, np.reshape(start_xz, (1, 2)), np.reshape(goal_xz, (1, 2)))[0])


@njit(cache=True, nogil=True)
def _straight_many(weights, walkable, cells):
    """Per row of ``cells`` (m, 4) = (r0, c0, r1, c1): whether the straight line is clear at base cost."""
    m = cells.shape[0]
    out = np.zeros(m, np.bool_)
    for i in range(m):
        r0, c0, r1, c1 = cells[i, 0], cells[i, 1], cells[i, 2], cells[i, 3]
        if not (walkable[r0, c0] and walkable[r1, c1]):
            continue
        cost = _line_cost(weights, r0, c0, r1, c1, 1.0)
        out[i] = cost <= math.hypot(r1 - r0, c1 - c0) * (1.0 + 1e-6) + 1e-9
    return out


def straight_clear_many(grid: NavGrid, starts: np.ndarray, goals: np.ndarray) -> np.ndarray:
    """:func:`straight_clear` of many ways at once.

    Parameters
    ----------
    starts, goals : (m, 2) float64, world [x, z]

    Returns
    -------
    clear : (m,) bool
    """
    if len(starts) == 0:
        return np.zeros(0, bool)
    cells = np.concatenate([grid.cells_of(starts), grid.cells_of(goals)], axis=1)
    return _straight_many(grid.weights, grid.walkable, cells)


@njit(cache=True, nogil=True)
def follow_paths(path, path_len, path_next, xz, target, radius, corner, corner_final):
    """Pass the corners within ``radius`` (m) of each spider; its corner to head for, and whether it is the last.

    ``path`` (s, k, 2), ``path_len``/``path_next`` (s,) int64 (``path_next``
    updated), ``xz``/``target`` (s, 2); writes ``corner`` (s, 2) and
    ``corner_final`` (s,) bool.  A spider without a path heads for its target.
    """
    for s in range(path.shape[0]):
        k = path_len[s]
        if k <= 0:
            corner[s, 0] = target[s, 0]
            corner[s, 1] = target[s, 1]
            corner_final[s] = True
            continue
        nxt = path_next[s]
        while nxt < k - 1 and np.hypot(path[s, nxt, 0] - xz[s, 0], path[s, nxt, 1] - xz[s, 1]) < radius:
            nxt += 1
        path_next[s] = nxt
        corner[s, 0] = path[s, nxt, 0]
        corner[s, 1] = path[s, nxt, 1]
        corner_final[s] = nxt == k - 1


def _frame_start_numpy(pos, walk_from, distance_walked, blocked, blocked_run, navigate, climb, has_target, goal,
                       target, planned, replan_blocked, path_len, unreachable, moved, stuck, want) -> int:
    """:func:`frame_start` in numpy (the kernel's stand-in while kernels run as Python)."""
    xz = pos[:, [0, 2]]
    distance_walked += np.hypot(*(xz - walk_from).T)
    walk_from[:] = xz
    blocked_run[:] = np.where(blocked, blocked_run + 1, 0)
    walking = navigate & ~climb
    moved[:] = ~np.all(goal == target, axis=1)
    stuck[:] = blocked_run >= replan_blocked
    want[:] = walking & has_target & (moved | ~planned | stuck)
    path_len[~walking] = 0
    unreachable[~walking] = False
    return int(want.sum())


@njit(cache=True, nogil=True, python=_frame_start_numpy)
def frame_start(pos, walk_from, distance_walked, blocked, blocked_run, navigate, climb, has_target, goal, target,
                planned, replan_blocked, path_len, unreachable, moved, stuck, want) -> int:
    """The navigate stage's per-frame bookkeeping for ``s`` spiders, in place; how many want a plan.

    ``distance_walked`` (s,) grows by the xz move since ``walk_from`` (s, 2),
    which becomes the body's xz (``pos`` (s, 3)); ``blocked_run`` (s,) int64
    counts the frames each has been ``blocked``.  A spider that does not
    walk by the map (``navigate`` off, or climbing) gets no path
    (``path_len`` 0, not ``unreachable``).  Outputs (s,) bool: ``moved``
    (``target`` is not the ``goal`` planned for), ``stuck`` (blocked at least
    ``replan_blocked`` frames) and ``want`` (walks by the map, has a target,
    and moved, was never ``planned`` or is stuck).
    """
    count = 0
    for i in range(pos.shape[0]):
        x, z = pos[i, 0], pos[i, 2]
        distance_walked[i] += np.hypot(x - walk_from[i, 0], z - walk_from[i, 1])
        walk_from[i, 0] = x
        walk_from[i, 1] = z
        blocked_run[i] = blocked_run[i] + 1 if blocked[i] else 0
        walking = navigate[i] and not climb[i]
        moved[i] = not (goal[i, 0] == target[i, 0] and goal[i, 1] == target[i, 1])
        stuck[i] = blocked_run[i] >= replan_blocked
        want[i] = walking and has_target[i] and (moved[i] or not planned[i] or stuck[i])
        if want[i]:
            count += 1
        if not walking:
            path_len[i] = 0
            unreachable[i] = False
    return count


@njit(cache=True, nogil=True)
def frame_and_follow(pos, walk_from, distance_walked, blocked, blocked_run, navigate, climb, has_target, goal, target,
                     planned, replan_blocked, path_len, unreachable, moved, stuck, want, path, path_next, radius,
                     corner, corner_final) -> int:
    """:func:`frame_start`, then, when no spider wants a plan, :func:`follow_paths` from the bodies' xz.

    The arguments are those of the two (``xz`` is ``pos``'s x and z).  Returns
    how many want a plan: when some do, nothing is followed (the caller plans
    them, then calls :func:`follow_paths` itself).
    """
    count = frame_start(pos, walk_from, distance_walked, blocked, blocked_run, navigate, climb, has_target, goal,
                        target, planned, replan_blocked, path_len, unreachable, moved, stuck, want)
    if count == 0:
        n = pos.shape[0]
        xz = np.empty((n, 2))
        for i in range(n):
            xz[i, 0], xz[i, 1] = pos[i, 0], pos[i, 2]
        follow_paths(path, path_len, path_next, xz, target, radius, corner, corner_final)
    return count


def grid_path(grid: NavGrid, start: tuple[int, int], goal: tuple[int, int]) -> np.ndarray | None:
    """Cheapest 8-neighbour cell path (pyastar2d), or None when there is none."""
    if start == goal:
        return np.array([start], dtype=np.int64)
    path = pyastar2d.astar_path(grid.weights, start, goal, allow_diagonal=True)
    return None if path is None else np.asarray(path, dtype=np.int64)


def nearest_reachable(grid: NavGrid, start: tuple[int, int], goal_xz,
                      stand_room: float = 0.0) -> tuple[int, int] | None:
    """The cell connected to ``start`` nearest to ``goal_xz`` (None if start has no component).

    Cells with at least ``stand_room`` metres to the nearest unwalkable cell
    are preferred (so the feet of a spider that stops there stay off the
    walls); without any, the nearest connected cell.  Ties go to the first
    cell in row-major order.  Searched in growing squares round the goal
    (:func:`_nearest_good`), which gives the cell a scan of the whole map
    would.
    """
    lab = grid.label[start]
    if lab == 0:
        return None
    good = _stand_mask(grid, int(lab), float(stand_room))
    r, c = _nearest_good(good, float(grid.x0), float(grid.z0), float(grid.cell),
                         float(goal_xz[0]), float(goal_xz[1]))
    if r < 0:
        return None
    return int(r), int(c)


@njit(cache=True, nogil=True)
def _nearest_good(good, x0, z0, cell, gx, gz):
    """(row, col) of the ``good`` cell whose centre is nearest to ``(gx, gz)``, first in row-major order of equals.

    Scans squares of growing half-width round the goal's cell and stops when
    the best centre found is nearer than any centre outside the square can
    be (a margin keeps float rounding from deciding), so the answer is the
    whole map's argmin.  ``good`` is ``(n, n)`` bool; ``(-1, -1)`` when no
    cell is good.
    """
    n0, n1 = good.shape
    ur = (gz - z0) / cell
    uc = (gx - x0) / cell
    gr = min(max(int(math.floor(ur + 0.5)), 0), n0 - 1) if math.isfinite(ur) else 0
    gc = min(max(int(math.floor(uc + 0.5)), 0), n1 - 1) if math.isfinite(uc) else 0
    half = 4
    while True:
        r0 = max(gr - half, 0)
        r1 = min(gr + half, n0 - 1)
        c0 = max(gc - half, 0)
        c1 = min(gc + half, n1 - 1)
        best = np.inf
        br = -1
        bc = -1
        for i in range(r0, r1 + 1):
            dz = (z0 + i * cell) - gz
            dz2 = dz * dz
            for j in range(c0, c1 + 1):
                if good[i, j]:
                    dx = (x0 + j * cell) - gx
                    d2 = dx * dx + dz2
                    if d2 < best:
                        best = d2
                        br = i
                        bc = j
        whole = r0 == 0 and c0 == 0 and r1 == n0 - 1 and c1 == n1 - 1
        if whole:
            return br, bc
        # the nearest any centre outside the square can be
        bound = np.inf
        if r0 > 0:
            bound = min(bound, max(ur - (r0 - 1), 0.0) * cell)
        if r1 < n0 - 1:
            bound = min(bound, max((r1 + 1) - ur, 0.0) * cell)
        if c0 > 0:
            bound = min(bound, max(uc - (c0 - 1), 0.0) * cell)
        if c1 < n1 - 1:
            bound = min(bound, max((c1 + 1) - uc, 0.0) * cell)
        if br >= 0 and best * (1.0 + 1e-9) + 1e-12 < bound * bound:
            return br, bc
        half *= 2


_STAND_CELLS: dict = {}
"""(id(label), id(room), component, room) -> (label, room, good): the cells
:func:`nearest_reachable` picks from, per map (a map's label and room never change
once built; holding them keeps their ids from being reused)."""
STAND_CELLS_KEPT = 16


def _stand_mask(grid: NavGrid, lab: int, stand_room: float) -> np.ndarray:
    """(n, n) bool: cells of component ``lab`` with ``stand_room`` to spare (all of its cells if none has)."""
    key = (id(grid.label), id(grid.room), lab, stand_room)
    hit = _STAND_CELLS.get(key)
    if hit is not None and hit[0] is grid.label and hit[1] is grid.room:
        return hit[2]
    mine = grid.label == lab
    roomy = mine & (grid.room >= stand_room)
    good = np.ascontiguousarray(roomy if roomy.any() else mine)
    while len(_STAND_CELLS) >= STAND_CELLS_KEPT:
        _STAND_CELLS.pop(next(iter(_STAND_CELLS)))
    _STAND_CELLS[key] = (grid.label, grid.room, good)
    return good


def stand_point(grid: NavGrid, edge, goal_xz, feet, obstacles, stop_distance: float,
                start: tuple[int, int]) -> np.ndarray:
    """Where to aim so a spider stopping short of an unreachable goal keeps its feet out of solids.

    Walks back from ``edge`` (the reachable point nearest the goal) away from
    the goal in 2 cm steps until the feet's footprint, faced at the goal, is
    clear of every obstacle; returns that point moved ``stop_distance`` back
    toward the goal (arrive stops about that far short of its aim), after an
    approach corner ``APPROACH`` m further back, so the spider comes in
    facing the goal and stops where its feet were checked.  Falls back to
    ``edge`` when no such point is found within 3 m.

    Returns
    -------
    points : (1 or 2, 2) float64, [approach,] aim
    """
    from arakne.systems.ground_service import solids

    edge = np.asarray(edge, dtype=np.float64)
    u = goal_xz - edge
    d = float(np.hypot(*u))
    if d < 1e-9:
        return edge
    u = u / d
    t = np.arange(0.0, 3.0, 0.02)
    pts = edge[None, :] - t[:, None] * u[None, :]
    rc = grid.cells_of(pts)
    ok = grid.walkable[rc[:, 0], rc[:, 1]] & (grid.label[rc[:, 0], rc[:, 1]] == grid.label[start])
    g = np.nan_to_num(grid.ground[rc[:, 0], rc[:, 1]], neginf=0.0)
    centres = np.stack([pts[:, 0], g + 0.045, pts[:, 1]], axis=1)
    half = np.array([float(feet[0]) + 0.03, 0.015, float(feet[1]) + 0.03])
    free = ~solids(obstacles).boxes_collide(centres, math.atan2(u[0], u[1]), half)
    good = np.flatnonzero(ok & free)
    if good.size == 0:
        return edge[None, :]
    stand = pts[good[0]]
    aim = stand + u * max(stop_distance - 0.02, 0.0)
    back = stand - u * APPROACH
    br, bc = grid.cell_of(back)
    if not (grid.walkable[br, bc] and grid.label[br, bc] == grid.label[start]):
        return aim[None, :]
    return np.stack([back, aim])


def plan(grid: NavGrid, start_xz, goal_xz, stop_distance: float, stand_room: float = 0.0,
         feet=None, obstacles=None):
    """The corners from ``start_xz`` to ``goal_xz`` (or to the reachable point nearest it).

    Parameters
    ----------
    grid : NavGrid
    start_xz, goal_xz : (2,) float64
    stop_distance : float, a goal this close to the nearest reachable point counts as reached
    stand_room : float, room (m) wanted round the point a spider stops at when
        the goal is unreachable (see :func:`nearest_reachable`)
    feet : (2,) float64, optional, half extents [side, ahead] of the feet's
        footprint; with ``obstacles``, the stop short of an unreachable goal is
        refined so that no foot stands in a solid (:func:`stand_point`)

    Returns
    -------
    corners : (k, 2) float64, world [x, z] corners after the start; the last is the
        goal itself when reachable, else the nearest reachable point (k >= 1),
        or an empty array when the start is nowhere near walkable ground
    unreachable : bool
    """
    goal_xz = np.asarray(goal_xz, dtype=np.float64)
    if not grid.walkable.any():
        return np.zeros((0, 2)), True
    if straight_clear(grid, start_xz, goal_xz):
        return goal_xz[None, :].copy(), False
    s = grid.cell_of(start_xz)
    s = grid.nearest_walkable(s)
    g = grid.cell_of(goal_xz)
    inside = abs(goal_xz[0] - grid.x0 - (grid.n - 1) * grid.cell / 2) <= grid.n * grid.cell / 2 and \
        abs(goal_xz[1] - grid.z0 - (grid.n - 1) * grid.cell / 2) <= grid.n * grid.cell / 2
    unreachable = False
    end = goal_xz
    tail = None
    if not (inside and grid.walkable[g] and grid.label[g] == grid.label[s]):
        g = nearest_reachable(grid, s, goal_xz, stand_room)
        if g is None:
            return np.zeros((0, 2)), True
        end = grid.centre(g)
        gap = float(np.hypot(*(end - goal_xz)))
        unreachable = gap > max(float(stop_distance), grid.cell)
        if unreachable and feet is not None:
            tail = stand_point(grid, end, goal_xz, feet, obstacles, float(stop_distance), s)
            g = grid.cell_of(tail[0])
            end = tail[-1]
    if straight_clear(grid, start_xz, grid.centre(g)):  # open ground to the stop: no search
        cells = np.array([s, g], dtype=np.int64)
    else:
        cells = grid_path(grid, s, g)
    if cells is None:  # cut by cells marked blocked since the map was built
        return np.zeros((0, 2)), True
    corners = grid.centre(simplify(cells, grid.weights, grid.cell))[1:]
    if tail is not None:
        corners = np.concatenate([corners[:-1], tail])
    elif len(corners) == 0:
        corners = end[None, :]
    else:
        corners[-1] = end
    return np.ascontiguousarray(corners), unreachable
