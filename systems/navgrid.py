"""The walkable map: where a spider's body fits and its feet can step, on a grid.

Pure kernels (numpy / scipy.ndimage / the project's numba ray and box
queries); no esper.  The map samples the terrain square on a regular grid of
cell centres (row = z, column = x, like the heightfield) and marks a cell
walkable when

* the ground there is a surface a foot ray would find from a neighbouring
  cell (rays start ``min(max_step_height, default_height)`` over the highest
  neighbouring ground, as the grounding stage casts them) and is not inside a
  solid; a top up to ``max_step_height`` over that ground counts too when
  the column under it is solid down to the lower ground (a step: the body
  bumps into its face, rises, and its feet find the top), while a bar
  overhead does not (the body ducks under it);
* the body fits over it, at its default height or ducked / raised the way
  the ``body`` stage searches (``systems.body.search_heights``), tested as a
  ``width x width`` square at yaw 0 and 45 degrees (nearly a disc, so the
  spider may face any way);
* the step to every walkable neighbour is at most ``max_step_height``
  (cells at a drop are not walkable: a ledge is an edge);
* the body stays inside the terrain square.

It also stores a clearance cost (cells near a solid cost more, so plans keep
the long body and the legs off walls where there is room) and the connected
components (8-neighbour).

A map is built by :class:`NavGridBuild` a slice at a time, so a rebuild
(new terrain, edited obstacles) can be spread over frames without a hitch:
:meth:`NavGridBuild.step` spends at most a budget of *work units* (one unit
= one down ray, one box overlap test of one cell, or one cell the bounds
clear of any test) and ends its frame after each whole-map pass (the end of
a foot-ray pass, the body-fit set-up, the step / component pass, each half of
the clearance pass).  Progress depends only on the data and the budget,
never on the clock, so a run stays deterministic.  :func:`build_navgrid`
runs the same steps with no budget: a map built over frames equals it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from arakne.systems.jit import njit

from arakne.systems.body import search_heights
from arakne.systems.params import BODY
from arakne.systems.ground_data import MAXX, MAXZ, MINX, MINZ
from arakne.systems.ground_service import Ground

CELL = 0.25
"""Default cell side (m) of the walkable map."""
MAX_CELLS = 320
"""Most cells per side: larger squares get coarser cells."""
CLEARANCE_COST = 10.0
"""Extra cost of a cell touching a solid; falls off (squared) to 0 at the wanted clearance."""
GROUND_PASSES = 64
"""Most passes of the foot-ray propagation: each pass climbs a ramp by at least one cell (it stops once nothing changes)."""
STEP_PROBES = np.array([0.0, 1 / 3, 2 / 3, 1.0])
"""Where (fractions of the way up, the ends 2 cm inside) a step's column is probed for a solid."""
WORK_PER_FRAME = 8192
"""Work units (down rays + box tests, one cell each; a cell that needs no test is one too) a rebuild spends in one frame."""
PROBE = 1e-3
"""Half size (m) of the box probed 2 cm over the ground: a foot there must not be inside a solid."""
END_FRAME = -1
"""What a build step yields when the next slice does not fit in the frame's work left."""
WHOLE_MAP = -2
"""What a build step yields after a whole-map pass (array operations over every cell): it ends the frame."""


@dataclass(slots=True)
class NavGrid:
    """A walkable map of the terrain square for one body shape.

    x0, z0 : world x, z of the centre of cell (0, 0); cell : side (m); n : cells a side.
    ground : (n, n) float64, the ground height a foot finds in each cell.
    walkable : (n, n) bool.
    weights : (n, n) float32, cost of entering a cell (>= 1; inf where not walkable).
    label : (n, n) int32, connected component of each walkable cell (0 = none).
    room : (n, n) float64, distance (m) from each cell to the nearest cell that is not walkable.
    """

    x0: float
    z0: float
    cell: float
    n: int
    ground: np.ndarray
    walkable: np.ndarray
    weights: np.ndarray
    label: np.ndarray
    room: np.ndarray

    def cell_of(self, xz) -> tuple[int, int]:
        """(row, col) of the cell holding world point ``xz``, clamped to the grid."""
        c = int(round((float(xz[0]) - self.x0) / self.cell))
        r = int(round((float(xz[1]) - self.z0) / self.cell))
        return min(max(r, 0), self.n - 1), min(max(c, 0), self.n - 1)

    def cells_of(self, xz: np.ndarray) -> np.ndarray:
        """(m, 2) int64 (row, col) of the cells holding world points ``xz`` (m, 2), as :meth:`cell_of`."""
        xz = np.asarray(xz, dtype=np.float64).reshape(-1, 2)
        c = np.rint((xz[:, 0] - self.x0) / self.cell)  # round half to even, like round()
        r = np.rint((xz[:, 1] - self.z0) / self.cell)
        return np.clip(np.stack([r, c], axis=1), 0, self.n - 1).astype(np.int64)

    def centre(self, rc) -> np.ndarray:
        """World [x, z] of cell centres; ``rc`` (..., 2) as (row, col)."""
        rc = np.asarray(rc, dtype=np.float64)
        return np.stack([self.x0 + rc[..., 1] * self.cell, self.z0 + rc[..., 0] * self.cell], axis=-1)

    def nearest_walkable(self, rc) -> tuple[int, int] | None:
        """The walkable cell nearest to cell ``rc`` (itself if walkable; None if none is).

        Looked up when a plan starts off the map's walkable cells (rare), so it
        is not stored: ties go to the first cell in row-major order.
        """
        r, c = int(rc[0]), int(rc[1])
        if self.walkable[r, c]:
            return r, c
        cells = np.argwhere(self.walkable)
        if len(cells) == 0:
            return None
        k = int(np.argmin((cells[:, 0] - r) ** 2 + (cells[:, 1] - c) ** 2))
        return int(cells[k, 0]), int(cells[k, 1])


def cell_size(size: float, cell: float = CELL, max_cells: int = MAX_CELLS) -> float:
    """The cell side for a terrain square of side ``size``."""
    return max(cell, size / max_cells)


def fit_heights(ground, default_height, half, max_step, reach):
    """Body centre heights over each ground point: (candidate, lowest, highest), as the body stage searches.

    ground : (m,) float64; returns three (m,) float64.
    """
    candidate = ground + default_height
    lower = np.minimum(ground + half[1] + BODY.min_clearance, candidate)
    upper = np.maximum(np.minimum(candidate + max_step, ground + 0.9 * reach), candidate)
    return candidate, lower, upper


@njit(cache=True, nogil=True)
def _step_ok(ground, ok, max_step, out):
    """out[r, c]: ok there and within max_step of every ok 8-neighbour."""
    n0, n1 = ground.shape
    for r in range(n0):
        for c in range(n1):
            good = ok[r, c]
            if good:
                g = ground[r, c]
                for dr in range(-1, 2):
                    rr = r + dr
                    if rr < 0 or rr >= n0:
                        continue
                    for dc in range(-1, 2):
                        cc = c + dc
                        if cc < 0 or cc >= n1 or not ok[rr, cc]:
                            continue
                        if abs(ground[rr, cc] - g) > max_step:
                            good = False
            out[r, c] = good


@njit(cache=True, nogil=True)
def _spread(ground, terrain, out):
    """out = max(terrain, the 3x3 maximum of the finite ground): where the next foot rays start from."""
    n0, n1 = ground.shape
    for r in range(n0):
        for c in range(n1):
            best = -1e9
            for rr in range(max(r - 1, 0), min(r + 2, n0)):
                for cc in range(max(c - 1, 0), min(c + 2, n1)):
                    g = ground[rr, cc]
                    if g > best and g < np.inf:
                        best = g
            out[r, c] = max(terrain[r, c], best)


@njit(cache=True, nogil=True)
def _mark_boxes(c0, c1, r0, r1, out):
    """out[r0[k]:r1[k], c0[k]:c1[k]] = True for every k."""
    for k in range(c0.shape[0]):
        out[r0[k]:r1[k], c0[k]:c1[k]] = True


def near_obstacles(xs: np.ndarray, packed, pad: float) -> np.ndarray:
    """(n, n) bool: cells whose centre lies within ``pad`` of some obstacle's xz bounding box.

    A box of half size ``pad`` centred on any other cell misses every
    obstacle (the overlap test rejects it on the same bounds).
    xs : (n,) float64, the cell centre coordinates (x of columns, z of rows).
    """
    d = packed.data
    out = np.zeros((len(xs), len(xs)), np.bool_)
    if len(d):
        c0 = np.searchsorted(xs, d[:, MINX] - pad, side="right")
        c1 = np.searchsorted(xs, d[:, MAXX] + pad, side="left")
        r0 = np.searchsorted(xs, d[:, MINZ] - pad, side="right")
        r1 = np.searchsorted(xs, d[:, MAXZ] + pad, side="left")
        _mark_boxes(c0, c1, r0, r1, out)
    return out


@njit(cache=True, nogil=True)
def _edt_1d(f, n, v, z, d):
    """Felzenszwalb-Huttenlocher lower envelope: d[q] = min_p (q - p)^2 + f[p]."""
    k = 0
    v[0] = 0
    z[0] = -np.inf
    z[1] = np.inf
    for q in range(1, n):
        if f[q] == np.inf:
            continue
        if f[v[k]] == np.inf:
            v[k] = q
            continue
        s = ((f[q] + q * q) - (f[v[k]] + v[k] * v[k])) / (2.0 * q - 2.0 * v[k])
        while s <= z[k]:
            k -= 1
            s = ((f[q] + q * q) - (f[v[k]] + v[k] * v[k])) / (2.0 * q - 2.0 * v[k])
        k += 1
        v[k] = q
        z[k] = s
        z[k + 1] = np.inf
    k = 0
    for q in range(n):
        while z[k + 1] < q:
            k += 1
        d[q] = (q - v[k]) ** 2 + f[v[k]]


@njit(cache=True, nogil=True)
def _edt_columns(src, out):
    """One pass of the squared distance transform: ``out[:, c]`` is the lower envelope of ``src[:, c]``.

    The rows' pass is the same kernel on the transposes (views, so no copy).
    """
    n0, n1 = src.shape
    f = np.empty(n0)
    d = np.empty(n0)
    v = np.empty(n0, np.int64)
    z = np.empty(n0 + 1)
    for c in range(n1):
        for r in range(n0):
            f[r] = src[r, c]
        _edt_1d(f, n0, v, z, d)
        for r in range(n0):
            out[r, c] = d[r]


def _room_cols(walkable):
    """Squared distance (cells) down each column to the nearest False cell (the first half of the transform)."""
    col = np.empty(walkable.shape)
    _edt_columns(np.where(walkable, np.inf, 0.0), col)
    return col


def _room_rows(col):
    """Squared distance (cells) to the nearest False cell, from the columns' (the second half)."""
    out = np.empty(col.shape)
    _edt_columns(col.T, out.T)
    return out


@njit(cache=True, nogil=True)
def _label8(mask, out):
    n0, n1 = mask.shape
    stack = np.empty(n0 * n1, np.int64)
    count = 0
    for r0 in range(n0):
        for c0 in range(n1):
            if not mask[r0, c0] or out[r0, c0] != 0:
                continue
            count += 1
            out[r0, c0] = count
            top = 0
            stack[0] = r0 * n1 + c0
            top = 1
            while top > 0:
                top -= 1
                r, c = divmod(stack[top], n1)
                for dr in (-1, 0, 1):
                    for dc in (-1, 0, 1):
                        rr, cc = r + dr, c + dc
                        if 0 <= rr < n0 and 0 <= cc < n1 and mask[rr, cc] and out[rr, cc] == 0:
                            out[rr, cc] = count
                            stack[top] = rr * n1 + cc
                            top += 1
    return count


def label8(mask: np.ndarray) -> np.ndarray:
    """(n0, n1) int32 8-connected components of ``mask``, numbered 1, 2, ... in row-major order of
    their first cell (0 outside), as ``scipy.ndimage.label`` with a 3x3 structure numbers them."""
    out = np.zeros(mask.shape, np.int32)
    _label8(np.ascontiguousarray(mask, dtype=np.bool_), out)
    return out


@njit(cache=True, nogil=True)
def _max_rows(a, k, out):
    n0, n1 = a.shape
    for i in range(n0):
        for j in range(n1):
            best = -np.inf
            for jj in range(max(j - k, 0), min(j + k, n1 - 1) + 1):
                if a[i, jj] > best:
                    best = a[i, jj]
            out[i, j] = best


def max_filter(a: np.ndarray, k: int) -> np.ndarray:
    """(n0, n1) float64 the maximum over the ``(2k+1)^2`` square round each entry, edges clamped
    (``scipy.ndimage.maximum_filter(a, size=2k+1, mode="nearest")``)."""
    a = np.ascontiguousarray(a, dtype=np.float64)
    rows = np.empty_like(a)
    _max_rows(a, int(k), rows)
    cols = np.ascontiguousarray(rows.T)
    out = np.empty_like(cols)
    _max_rows(cols, int(k), out)
    return np.ascontiguousarray(out.T)


def step_ok(ground: np.ndarray, ok: np.ndarray, max_step: float) -> np.ndarray:
    """Cells whose ground differs by at most ``max_step`` from every ``ok`` 8-neighbour.

    ground : (n0, n1) float64; ok : (n0, n1) bool; returns (n0, n1) bool.
    """
    out = np.empty(np.shape(ok), np.bool_)
    _step_ok(np.ascontiguousarray(ground, dtype=np.float64), np.ascontiguousarray(ok, dtype=np.bool_),
             float(max_step), out)
    return out


def room(walkable: np.ndarray, cell: float) -> np.ndarray:
    """(n0, n1) float64: distance (m) from each cell to the nearest cell that is not walkable.

    The exact Euclidean distance transform (as ``scipy.ndimage.distance_transform_edt``
    gives), by the separable lower-envelope method; about 5x faster here.
    """
    return np.sqrt(_room_rows(_room_cols(np.ascontiguousarray(walkable, dtype=np.bool_)))) * cell


class NavGridBuild:
    """A walkable map under construction, advanced a budget of work at a time.

    Parameters
    ----------
    heights : (R, R) float64; size : float, the terrain square (copied: later
        edits of the live terrain do not reach a build under way)
    obstacles : components.Obstacles (or PackedObstacles), packed once here
    half : (3,) float64, body half sizes
    default_height, max_step, reach : float, body height, step limit, longest leg
    foot_radius : float, how far from the body centre the feet stand (xz);
        plans keep this much room from solids where they can
    cell : float, optional, cell side (default :func:`cell_size`)

    ``step(budget)`` spends at most ``budget`` work units and returns how many
    it spent; ``grid`` is the finished :class:`NavGrid` (None until then),
    ``frames`` how many steps it took, ``passes`` how many whole-map passes
    the last step ran (never more than one with a finite budget).
    """

    def __init__(self, heights, size, obstacles, half, default_height, max_step, reach, foot_radius,
                 cell: float | None = None) -> None:
        self.grid: NavGrid | None = None
        self.frames = 0
        self.passes = 0
        self._steps = _build_steps(Ground.of(np.array(heights, dtype=np.float64), size, obstacles),
                                   np.asarray(half, dtype=np.float64),
                                   float(default_height), float(max_step), float(reach),
                                   float(foot_radius), cell)
        next(self._steps)

    @property
    def done(self) -> bool:
        return self.grid is not None

    def step(self, budget: float = WORK_PER_FRAME) -> int:
        """Advance by at most ``budget`` work units (a frame's share); returns the units spent."""
        if self.grid is not None:
            return 0
        self.frames += 1
        self.passes = 0
        spent = 0
        while True:
            try:
                used = self._steps.send(budget - spent)
            except StopIteration as stop:
                self.grid = stop.value
                return spent
            if used < 0:
                self.passes += used == WHOLE_MAP
                if math.isfinite(budget):
                    return spent
                continue
            spent += used
            if spent >= budget:
                return spent


def terrain_bound(heights, size, x, z, r) -> np.ndarray:
    """(m,) an upper bound of the terrain under a footprint within ``r`` (xz, square) of each point.

    The highest heightfield vertex of every triangle such a footprint can
    touch (the surface is piecewise linear: its maximum over a region is at
    most that); a sliding maximum over the vertices, read at the nearest one.
    """
    R = heights.shape[0]
    half = 0.5 * size
    step = size / (R - 1)
    k = math.ceil(r / step + 1.5)
    top = max_filter(heights, k)
    j = np.clip(np.rint((x + half) / step).astype(np.int64), 0, R - 1)
    i = np.clip(np.rint((z + half) / step).astype(np.int64), 0, R - 1)
    return top[i, j]


def _solid_below(x, z, low, top, g: Ground) -> np.ndarray:
    """(m,) bool: whether the column from ``low`` up to ``top`` is solid at every probe (a step, not a bar overhead)."""
    y = low[:, None] + (top - low)[:, None] * STEP_PROBES[None, :]
    y[:, 0] = np.minimum(low + 0.02, top)
    y[:, -1] = np.maximum(top - 0.02, low)
    m = len(x)
    pts = np.stack([np.repeat(x, len(STEP_PROBES)), y.ravel(), np.repeat(z, len(STEP_PROBES))], axis=1)
    inside = g.solids.boxes_collide(pts, 0.0, np.full(3, 1e-4))
    return inside.reshape(m, len(STEP_PROBES)).all(axis=1)


def _share(left: float, per: int, remaining: int) -> int:
    """How many items costing ``per`` units each fit in ``left`` (at least one, at most ``remaining``)."""
    if not math.isfinite(left):
        return remaining
    return int(min(max(1, left // per), remaining))


def _chunk_end(cost: np.ndarray, i: int, left: float) -> int:
    """End of the slice from item ``i`` whose units fit in ``left`` (at least one item).

    cost : (k,) int, cumulative units up to and including each item.
    """
    if not math.isfinite(left):
        return len(cost)
    done = cost[i - 1] if i else 0
    return max(int(np.searchsorted(cost, int(done + left), side="right")), i + 1)


def _build_steps(g: Ground, half, default_height, max_step, reach, foot_radius, cell):
    """The build as a generator: receives the work left in the frame, yields the units each slice used."""
    size = g.size
    cell = cell_size(size) if cell is None else float(cell)
    n = max(2, int(math.floor(size / cell)))
    x0 = -0.5 * (n - 1) * cell
    xs = x0 + cell * np.arange(n)
    X, Z = np.meshgrid(xs, xs)
    xf, zf = X.ravel(), Z.ravel()
    m = n * n
    rise = min(max_step, default_height)
    left = yield 0

    # -- ground: foot rays from over the highest neighbouring ground, repeated
    # until nothing changes; a pass re-casts only the cells whose ray start moved
    terrain = np.empty(m)
    ground = np.full(m, -np.inf)
    ref = terrain
    todo = np.arange(m)
    # a second, higher ray (a step up) only where an obstacle could hold a top: the terrain is
    # found alike from any height
    high = near_obstacles(xs, g.packed, 1e-6).ravel() if max_step > rise else np.zeros(m, bool)
    for p in range(GROUND_PASSES):
        new = ground.copy()
        cost = np.cumsum(1 + high[todo])
        i = 0
        while i < len(todo):
            if left < 2:
                left = yield END_FRAME
            rows = todo[i: _chunk_end(cost, i, left)]
            if p == 0:
                terrain[rows] = g.height(xf[rows], zf[rows])
            up = rows[high[rows]]
            o = np.stack([np.concatenate([xf[rows], xf[up]]),
                          np.concatenate([ref[rows] + rise, ref[up] + max_step]),
                          np.concatenate([zf[rows], zf[up]])], axis=1)
            pts, hit, _ = g.down(o)
            tops = np.where(hit, pts[:, 1], -np.inf)
            low, top = tops[: len(rows)], tops[len(rows):]
            new[rows] = low
            i += len(rows)
            left = yield len(o)
            below = low[high[rows]]
            climb = np.flatnonzero(top > below)
            k = 0
            while k < len(climb):
                if left < len(STEP_PROBES):
                    left = yield END_FRAME
                sel = climb[k: k + _share(left, len(STEP_PROBES), len(climb) - k)]
                step = _solid_below(xf[up[sel]], zf[up[sel]], below[sel], top[sel], g)
                new[up[sel[step]]] = top[sel[step]]
                k += len(sel)
                left = yield len(STEP_PROBES) * len(sel)
        if p > 0 and np.array_equal(new, ground):
            break
        ground = new
        moved = np.empty(m)
        _spread(ground.reshape(n, n), terrain.reshape(n, n), moved.reshape(n, n))
        todo = np.flatnonzero(moved != ref)
        ref = moved
        left = yield WHOLE_MAP
        if len(todo) == 0:
            break

    # -- body fit: a probe just over the ground (a foot must not stand in a
    # solid), the body square at both yaws, then the height search where it hits
    found = np.isfinite(ground)
    g0 = np.where(found, ground, 0.0)

    def heights_over(rows):
        return fit_heights(g0[rows], default_height, half, max_step, reach)

    sq = np.array([half[0], half[1], half[0]])
    yaws = (0.0, math.pi / 4)
    depth = search_heights(*heights_over(slice(0, 1)))[0].shape[1]  # heights a search tries
    fits = np.zeros(m, bool)
    near = near_obstacles(xs, g.packed, PROBE).ravel()  # where a foot could be inside an obstacle
    # where the body square (at either yaw) is clear of every obstacle's bounds and over a
    # terrain that stays below its bottom, no box test can hit: one unit, no test
    reach_xz = half[0] * math.sqrt(2.0)
    clear = found & ~near_obstacles(xs, g.packed, reach_xz + 1e-6).ravel()
    clear[clear] = terrain_bound(g.heights, size, xf[clear], zf[clear], reach_xz) <= heights_over(clear)[0] - half[1]
    left = yield WHOLE_MAP
    cost = np.cumsum(np.where(found, np.where(clear, 1, 2 + near), 0))  # units up to and including each cell
    i = 0
    while i < m:
        if left < 3:
            left = yield END_FRAME
        rows = np.arange(i, _chunk_end(cost, i, left))
        fits[rows[clear[rows]]] = True
        ok = rows[found[rows] & ~clear[rows]]
        test = ok[near[ok]]
        probe = np.stack([xf[test], g0[test] + 0.02, zf[test]], axis=1)
        inside = g.solids.boxes_collide(probe, 0.0, np.full(3, PROBE))
        ok = np.setdiff1d(ok, test[inside], assume_unique=True)
        c = np.stack([xf[ok], heights_over(ok)[0], zf[ok]], axis=1)
        hits = [ok[g.boxes_collide(c, yaw, sq)] for yaw in yaws]
        fits[ok] = True
        i = rows[-1] + 1
        left = yield int(clear[rows].sum()) + len(test) + 2 * len(ok)
        for yaw, hit in zip(yaws, hits):
            hit = hit[fits[hit]]  # one failed yaw is enough
            k = 0
            while k < len(hit):
                if left < depth:
                    left = yield END_FRAME
                sel = hit[k: k + _share(left, depth, len(hit) - k)]
                hs, valid = search_heights(*heights_over(sel))
                j = hs.shape[1]
                cc = np.stack([np.repeat(xf[sel], j), hs.ravel(), np.repeat(zf[sel], j)], axis=1)
                free = ~g.boxes_collide(cc, yaw, sq).reshape(len(sel), j)
                fits[sel] = (free & valid).any(axis=1)
                k += len(sel)
                left = yield len(sel) * j
    left = yield END_FRAME

    # -- steps between neighbours, the square's edge, components
    ground = ground.reshape(n, n)
    margin = half[0] + 0.5 * cell
    inner = (np.abs(X) <= 0.5 * size - margin) & (np.abs(Z) <= 0.5 * size - margin)
    walkable = step_ok(np.where(found.reshape(n, n), ground, 0.0), fits.reshape(n, n), max_step) & inner
    label = label8(walkable)
    left = yield WHOLE_MAP

    # -- clearance: distance to the nearest cell where the body does not fit (columns, then rows)
    cols = _room_cols(walkable)
    left = yield WHOLE_MAP
    space = np.sqrt(_room_rows(cols)) * cell
    want = max(foot_radius - half[0], cell) + 0.2
    short = np.clip(1.0 - (space - cell) / want, 0.0, 1.0)
    weights = (1.0 + CLEARANCE_COST * short * short).astype(np.float32)
    weights[~walkable] = np.inf
    return NavGrid(x0=x0, z0=x0, cell=cell, n=n, ground=ground, walkable=walkable, weights=weights,
                   label=label.astype(np.int32), room=space)


def build_navgrid(heights, size, obstacles, half, default_height, max_step, reach, foot_radius,
                  cell: float | None = None) -> NavGrid:
    """The walkable map of the terrain square for one body shape, built at once.

    Parameters as :class:`NavGridBuild`.

    Returns
    -------
    NavGrid
    """
    build = NavGridBuild(heights, size, obstacles, half, default_height, max_step, reach, foot_radius, cell)
    build.step(math.inf)
    return build.grid
