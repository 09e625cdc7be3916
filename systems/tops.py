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

from arakne.systems.navgrid import NavGrid, near_obstacles, room, step_ok
from arakne.systems.ground_service import ground
from arakne.systems.params import NAVIGATE


def off_map(grid: NavGrid, xz, feet_y: float, max_step: float) -> bool:
    """Whether a spider at ``xz`` with feet at ``feet_y`` stands off the map's layer.

    It is on the map when the walkable cell nearest to it has ground within a
    step of its feet (a spider pushed next to a wall is still on the map).
    """
    near = grid.nearest_walkable(grid.cell_of(xz))
    if near is None:
        return True
    return abs(float(grid.ground[near]) - feet_y) > max_step + NAVIGATE.step_slack


def top_region(grid: NavGrid, terrain, obstacles, xz, feet_y: float, max_step: float):
    """The top the spider stands on, on the map's cells.

    Returns
    -------
    region : (n, n) bool, cells of the top connected to the spider's cell
    top : (n, n) float64, the top's height in those cells (nan elsewhere)
    """
    from scipy import ndimage  # only for a spider on a top: kept off the start-up path

    n = grid.n
    # a top off the map is an obstacle's: rays only near the obstacles the spider's cell is among
    g = ground(terrain, obstacles)
    xs = grid.x0 + np.arange(n) * grid.cell  # the map is square: x0 == z0
    cand = near_obstacles(xs, g.packed, grid.cell)
    r, c = grid.cell_of(xz)
    cand[r, c] = True
    lab0, _ = ndimage.label(cand, structure=np.ones((3, 3), bool))
    rows, cols = np.nonzero(lab0 == lab0[r, c])
    win = (slice(rows.min(), rows.max() + 1), slice(cols.min(), cols.max() + 1))
    r0, c0 = int(rows.min()), int(cols.min())
    cells = np.argwhere(cand[win]) + (r0, c0)
    xzc = grid.centre(cells)
    o = np.column_stack([xzc[:, 0], np.full(len(xzc), feet_y + max_step), xzc[:, 1]])
    p, h, _ = g.down(o)
    top = np.full(cand[win].shape, np.nan)
    top[cells[:, 0] - r0, cells[:, 1] - c0] = np.where(h, p[:, 1], np.nan)
    near = np.abs(top - feet_y) <= max_step + NAVIGATE.step_slack
    # neighbouring cells of the top differ by at most a step (else an edge)
    ok = step_ok(np.where(near, top, 0.0), near, max_step + NAVIGATE.step_slack)
    lab, _ = ndimage.label(ok, structure=np.ones((3, 3), bool))
    r, c = r - r0, c - c0
    if lab[r, c] == 0:
        cells = np.argwhere(ok)
        if len(cells) == 0:
            return np.zeros((n, n), bool), np.full((n, n), np.nan)
        k = int(np.argmin((cells[:, 0] - r) ** 2 + (cells[:, 1] - c) ** 2))
        r, c = int(cells[k, 0]), int(cells[k, 1])
    region = np.zeros((n, n), bool)
    region[win] = lab == lab[r, c]
    full = np.full((n, n), np.nan)
    full[win] = top
    top = full
    return region, np.where(region, top, np.nan)


_DISC_DIRECT = 16
"""Largest disc radius (cells) filtered with a footprint in one call; a larger one goes row by row."""


def _disc_filter(a: np.ndarray, k: int, filter1d, pick, cval: float) -> np.ndarray:
    """The max (or min) of ``a`` over a disc of radius ``k`` cells round each cell, outside ``cval``.

    The same values as ``ndimage.maximum_filter(a, footprint=disc)`` (a max is
    exact in any order): the disc is a stack of rows, each row a 1-D filter of
    its half width, shifted to its offset.  Memory: three arrays of ``a``'s size.
    """
    n0 = a.shape[0]
    out = np.full(a.shape, cval)
    widths = {}
    for dy in range(-min(k, n0 - 1), min(k, n0 - 1) + 1):
        w = int(math.isqrt(k * k - dy * dy))
        while (w + 1) ** 2 + dy * dy <= k * k:  # isqrt is exact; the loop only guards the bound
            w += 1
        row = widths.get(w)
        if row is None:
            row = widths[w] = filter1d(a, size=2 * w + 1, axis=1, mode="constant", cval=cval)
        # out[i] takes row[i + dy]
        if dy >= 0:
            pick(out[: n0 - dy], row[dy:], out=out[: n0 - dy])
        else:
            pick(out[-dy:], row[: n0 + dy], out=out[-dy:])
    return out


def exits(grid: NavGrid, region: np.ndarray, top: np.ndarray, max_step: float, gap: float) -> np.ndarray:
    """(n, n) bool: walkable map cells within ``gap`` (m) of a top cell and within a step of it."""
    from scipy import ndimage  # only for a spider on a top: kept off the start-up path

    k = math.ceil(gap / grid.cell)
    out = np.zeros(region.shape, bool)
    rows, cols = np.nonzero(region)
    if rows.size == 0:
        return out
    win = (slice(max(rows.min() - k, 0), rows.max() + k + 1), slice(max(cols.min() - k, 0), cols.max() + k + 1))
    hi = np.where(region[win], top[win], -np.inf)
    lo = np.where(region[win], top[win], np.inf)
    if k <= _DISC_DIRECT:
        disc = np.hypot(*np.mgrid[-k:k + 1, -k:k + 1]) <= k
        top_hi = ndimage.maximum_filter(hi, footprint=disc, mode="constant", cval=-np.inf)
        top_lo = ndimage.minimum_filter(lo, footprint=disc, mode="constant", cval=np.inf)
    else:  # a body as large as the map: scipy's footprint filter would take memory by the footprint's cells
        top_hi = _disc_filter(hi, k, ndimage.maximum_filter1d, np.maximum, -np.inf)
        top_lo = _disc_filter(lo, k, ndimage.minimum_filter1d, np.minimum, np.inf)
    g = grid.ground[win]
    out[win] = grid.walkable[win] & (g >= top_lo - max_step - NAVIGATE.step_slack) & (g <= top_hi + max_step + NAVIGATE.step_slack)
    return out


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
    rr, cc = np.nonzero(region)
    win = (slice(max(rr.min() - 1, 0), rr.max() + 2), slice(max(cc.min() - 1, 0), cc.max() + 2))
    inner = np.zeros_like(region)
    inner[win] = region[win] & (room(region[win], grid.cell) >= margin)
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
