"""Plans for a walker standing on a top the walkable map does not hold.

The walkable map (:mod:`systems.navgrid`) is one layer: the ground a foot
finds coming from the square's ground.  A spider standing on the top of an
obstacle higher than ``max_step_height`` (it was placed there) is off that
map.  Pure helpers (no esper):

* :func:`top_region` finds the spider's own top on the map's cells: every
  cell whose first surface below ``max_step_height`` over the feet is within
  a step of the feet, connected to the spider by steps of at most
  ``max_step_height``;
* :func:`plan_from_top` plans from there: to the map cell that can be
  stepped down to (within ``max_step_height`` of a top cell within a body's
  width of it) that makes the way to the goal shortest, then on the map; or,
  when no such cell exists, to the point of the top nearest the goal, kept
  ``margin`` inside the top's edge, and says the goal is unreachable.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

from arakne.systems.navgrid import NavGrid, room
from arakne.systems.raycast import cast_down

STEP_SLACK = 1e-3
"""A step this much (m) more than max_step_height still counts."""


def off_map(grid: NavGrid, xz, feet_y: float, max_step: float) -> bool:
    """Whether a spider at ``xz`` with feet at ``feet_y`` stands off the map's layer.

    It is on the map when the walkable cell nearest to it has ground within a
    step of its feet (a spider pushed next to a wall is still on the map).
    """
    near = grid.nearest_walkable(grid.cell_of(xz))
    if near is None:
        return True
    return abs(float(grid.ground[near]) - feet_y) > max_step + STEP_SLACK


def top_region(grid: NavGrid, terrain, obstacles, xz, feet_y: float, max_step: float):
    """The top the spider stands on, on the map's cells.

    Returns
    -------
    region : (n, n) bool, cells of the top connected to the spider's cell
    top : (n, n) float64, the top's height in those cells (nan elsewhere)
    """
    n = grid.n
    rows, cols = np.mgrid[0:n, 0:n]
    xzc = grid.centre(np.stack([rows.ravel(), cols.ravel()], axis=1))
    o = np.column_stack([xzc[:, 0], np.full(len(xzc), feet_y + max_step), xzc[:, 1]])
    p, h, _ = cast_down(o, terrain.heights, terrain.size, obstacles)
    top = np.where(h, p[:, 1], np.nan).reshape(n, n)
    near = np.abs(top - feet_y) <= max_step + STEP_SLACK
    # neighbouring cells of the top differ by at most a step (else an edge)
    ok = near.copy()
    t = np.where(near, top, 0.0)
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        a = np.roll(np.roll(t, -dr, 0), -dc, 1)
        an = np.roll(np.roll(near, -dr, 0), -dc, 1)
        bad = near & an & (np.abs(a - t) > max_step + STEP_SLACK)
        ok &= ~bad
    lab, _ = ndimage.label(ok, structure=np.ones((3, 3), bool))
    r, c = grid.cell_of(xz)
    if lab[r, c] == 0:
        cells = np.argwhere(ok)
        if len(cells) == 0:
            return np.zeros((n, n), bool), np.full((n, n), np.nan)
        k = int(np.argmin((cells[:, 0] - r) ** 2 + (cells[:, 1] - c) ** 2))
        r, c = int(cells[k, 0]), int(cells[k, 1])
    region = lab == lab[r, c]
    return region, np.where(region, top, np.nan)


def exits(grid: NavGrid, region: np.ndarray, top: np.ndarray, max_step: float, gap: float) -> np.ndarray:
    """(n, n) bool: walkable map cells within ``gap`` (m) of a top cell and within a step of it."""
    k = int(math.ceil(gap / grid.cell))
    hi = np.where(region, top, -np.inf)
    lo = np.where(region, top, np.inf)
    disc = np.hypot(*np.mgrid[-k:k + 1, -k:k + 1]) <= k
    top_hi = ndimage.maximum_filter(hi, footprint=disc, mode="constant", cval=-np.inf)
    top_lo = ndimage.minimum_filter(lo, footprint=disc, mode="constant", cval=np.inf)
    g = grid.ground
    return grid.walkable & (g >= top_lo - max_step - STEP_SLACK) & (g <= top_hi + max_step + STEP_SLACK)


def plan_from_top(grid: NavGrid, terrain, obstacles, start_xz, goal_xz, feet_y: float, max_step: float,
                  gap: float, margin: float, plan_on_map, stop_distance: float = 0.0):
    """Corners from a start on a top off the map (see the module docstring).

    ``stop_distance`` : how far short of its aim arrive stops (the stop on a
    top is aimed that much further toward the goal).
    ``plan_on_map(from_xz)`` plans on the map from an exit, as
    :func:`systems.pathplan.plan` does, returning ``(corners, unreachable)``.

    Returns
    -------
    corners : (k, 2) float64; unreachable : bool
    """
    start_xz = np.asarray(start_xz, dtype=np.float64)
    goal_xz = np.asarray(goal_xz, dtype=np.float64)
    region, top = top_region(grid, terrain, obstacles, start_xz, feet_y, max_step)
    if not region.any():
        return np.zeros((0, 2)), True
    way = exits(grid, region, top, max_step, gap)
    if way.any():
        cells = np.argwhere(way)
        xz = grid.centre(cells)
        cost = np.hypot(*(xz - start_xz).T) + np.hypot(*(xz - goal_xz).T)
        k = int(np.argmin(cost))  # first of equals (row-major): deterministic
        out = xz[k]
        tops = np.argwhere(region)
        txz = grid.centre(tops)
        edge = txz[int(np.argmin(np.hypot(*(txz - out).T)))]
        rest, unreachable = plan_on_map(out)
        return np.concatenate([np.stack([edge, out]), rest]), unreachable
    # no way down: stop on the top, as near the goal as the edge allows
    inner = region & (room(region, grid.cell) >= margin)
    gr, gc = grid.cell_of(goal_xz)
    if region[gr, gc] and np.all(np.abs(grid.centre((gr, gc)) - goal_xz) <= grid.cell):
        return goal_xz[None, :].copy(), False  # the goal is on this top
    cells = np.argwhere(inner if inner.any() else region)
    xz = grid.centre(cells)
    d = np.hypot(*(xz - goal_xz).T)
    k = int(np.argmin(d))
    stand = xz[k]
    # arrive stops about stop_distance short of its aim: aim that much further, so it stops at ``stand``
    aim = stand + (goal_xz - stand) / max(float(d[k]), 1e-9) * min(stop_distance, float(d[k]))
    return aim[None, :], True
