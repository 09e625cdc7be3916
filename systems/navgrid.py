"""The walkable map: where a spider's body fits and its feet can step, on a grid.

Pure kernels (numpy / scipy.ndimage / the project's numba ray and box
queries); no esper.  :func:`build_navgrid` samples the terrain square on a
regular grid of cell centres (row = z, column = x, like the heightfield) and
marks a cell walkable when

* the ground there is a surface a foot ray would find from a neighbouring
  cell (rays start ``min(max_step_height, default_height)`` over the highest
  neighbouring ground, as the grounding stage casts them) and is not inside a
  solid;
* the body fits over it, at its default height or ducked / raised the way
  the ``body`` stage searches (``systems.body.search_heights``), tested as a
  ``width x width`` square at yaw 0 and 45 degrees (nearly a disc, so the
  spider may face any way);
* the step to every walkable neighbour is at most ``max_step_height``
  (cells at a drop are not walkable: a ledge is an edge);
* the body stays inside the terrain square.

It also stores a clearance cost (cells near a solid cost more, so plans keep
the long body and the legs off walls where there is room), the connected
components (8-neighbour) and, for every cell, the nearest walkable cell.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from arakne.systems.body import MIN_CLEARANCE, search_heights
from arakne.systems.collide import boxes_collide
from arakne.systems.raycast import cast_down, pack_obstacles
from arakne.systems.terrain_gen import height_at

CELL = 0.25
"""Default cell side (m) of the walkable map."""
MAX_CELLS = 320
"""Most cells per side: larger squares get coarser cells."""
CLEARANCE_COST = 10.0
"""Extra cost of a cell touching a solid; falls off (squared) to 0 at the wanted clearance."""
GROUND_PASSES = 8
"""Most passes of the foot-ray propagation (each climbs one ``rise`` further up ramps)."""


@dataclass(slots=True)
class NavGrid:
    """A walkable map of the terrain square for one body shape.

    x0, z0 : world x, z of the centre of cell (0, 0); cell : side (m); n : cells a side.
    ground : (n, n) float64, the ground height a foot finds in each cell.
    walkable : (n, n) bool.
    weights : (n, n) float32, cost of entering a cell (>= 1; inf where not walkable).
    label : (n, n) int32, connected component of each walkable cell (0 = none).
    nearest : (2, n, n) int, (row, col) of the nearest walkable cell.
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
    nearest: np.ndarray
    room: np.ndarray

    def cell_of(self, xz) -> tuple[int, int]:
        """(row, col) of the cell holding world point ``xz``, clamped to the grid."""
        c = int(round((float(xz[0]) - self.x0) / self.cell))
        r = int(round((float(xz[1]) - self.z0) / self.cell))
        return min(max(r, 0), self.n - 1), min(max(c, 0), self.n - 1)

    def centre(self, rc) -> np.ndarray:
        """World [x, z] of cell centres; ``rc`` (..., 2) as (row, col)."""
        rc = np.asarray(rc, dtype=np.float64)
        return np.stack([self.x0 + rc[..., 1] * self.cell, self.z0 + rc[..., 0] * self.cell], axis=-1)


def cell_size(size: float, cell: float = CELL, max_cells: int = MAX_CELLS) -> float:
    """The cell side for a terrain square of side ``size``."""
    return max(cell, size / max_cells)


def ground_grid(heights, size, packed, xs, zs, rise, passes=GROUND_PASSES) -> np.ndarray:
    """Ground height per cell as the feet would find it, walking in from the neighbours.

    Parameters
    ----------
    heights : (R, R) float64, the terrain; size : float
    packed : PackedObstacles
    xs, zs : (n,) float64, cell centre coordinates
    rise : float, how far over the ground a foot ray starts

    Returns
    -------
    ground : (n, n) float64
    """
    X, Z = np.meshgrid(xs, zs)
    terrain = height_at(heights, size, X.ravel(), Z.ravel()).reshape(X.shape)
    ref = terrain.copy()
    ground = None
    for _ in range(passes):
        o = np.stack([X.ravel(), (ref + rise).ravel(), Z.ravel()], axis=1)
        pts, hit, _ = cast_down(o, heights, size, packed)
        new = np.where(hit, pts[:, 1], -np.inf).reshape(X.shape)
        if ground is not None and np.array_equal(new, ground):
            break
        ground = new
        ref = np.maximum(terrain, ndimage.maximum_filter(np.where(np.isfinite(ground), ground, -1e9), 3))
    return ground


def body_fits(centres_xz, ground, heights, size, packed, half, default_height, max_step, reach):
    """Whether the body fits over each ground point, ducking or rising as the body stage would.

    Parameters
    ----------
    centres_xz : (m, 2) float64; ground : (m,) float64
    half : (3,) float64, body half sizes [width, thickness, length] / 2
    default_height, max_step, reach : float

    Returns
    -------
    fits : (m,) bool, at both test yaws (0 and 45 degrees), as a width x width square.
    """
    m = len(ground)
    sq = np.array([half[0], half[1], half[0]])
    candidate = ground + default_height
    lower = np.minimum(ground + half[1] + MIN_CLEARANCE, candidate)
    upper = np.maximum(np.minimum(candidate + max_step, ground + 0.9 * reach), candidate)
    fits = np.ones(m, bool)
    for yaw in (0.0, math.pi / 4):
        c = np.stack([centres_xz[:, 0], candidate, centres_xz[:, 1]], axis=1)
        hit = boxes_collide(c, yaw, sq, heights, size, packed)
        rows = np.flatnonzero(hit & fits)
        if rows.size:
            hs, valid = search_heights(candidate[rows], lower[rows], upper[rows])
            j = hs.shape[1]
            cc = np.repeat(c[rows], j, axis=0)
            cc[:, 1] = hs.ravel()
            free = ~boxes_collide(cc, yaw, sq, heights, size, packed).reshape(len(rows), j)
            fits[rows] = (free & valid).any(axis=1)
    return fits


def step_ok(ground: np.ndarray, ok: np.ndarray, max_step: float) -> np.ndarray:
    """Cells whose ground differs by at most ``max_step`` from every ``ok`` 8-neighbour."""
    g = np.where(ok, ground, np.nan)
    pad = np.pad(g, 1, constant_values=np.nan)
    n0, n1 = g.shape
    worst = np.zeros_like(g)
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            if dr or dc:
                nb = pad[1 + dr: 1 + dr + n0, 1 + dc: 1 + dc + n1]
                worst = np.fmax(worst, np.abs(nb - g))
    return ok & ~(worst > max_step)


def build_navgrid(heights, size, obstacles, half, default_height, max_step, reach, foot_radius,
                  cell: float | None = None) -> NavGrid:
    """The walkable map of the terrain square for one body shape.

    Parameters
    ----------
    heights : (R, R) float64; size : float, the terrain square
    obstacles : components.Obstacles (or PackedObstacles)
    half : (3,) float64, body half sizes
    default_height, max_step, reach : float, body height, step limit, longest leg
    foot_radius : float, how far from the body centre the feet stand (xz);
        plans keep this much room from solids where they can
    cell : float, optional, cell side (default :func:`cell_size`)

    Returns
    -------
    NavGrid
    """
    size = float(size)
    cell = cell_size(size) if cell is None else float(cell)
    n = max(2, int(math.floor(size / cell)))
    x0 = -0.5 * (n - 1) * cell
    xs = x0 + cell * np.arange(n)
    packed = pack_obstacles(obstacles)
    half = np.asarray(half, dtype=np.float64)
    rise = min(float(max_step), float(default_height))
    ground = ground_grid(heights, size, packed, xs, xs, rise)
    X, Z = np.meshgrid(xs, xs)
    xz = np.stack([X.ravel(), Z.ravel()], axis=1)
    g = ground.ravel()
    found = np.isfinite(g)
    g0 = np.where(found, g, 0.0)
    # a foot just over the ground must not be inside a solid (the ray started in one)
    probe = np.stack([xz[:, 0], g0 + 0.02, xz[:, 1]], axis=1)
    inside = boxes_collide(probe, 0.0, np.full(3, 1e-3), np.full((2, 2), -1e6), size, packed)
    ok = found & ~inside
    rows = np.flatnonzero(ok)
    ok[rows] = body_fits(xz[rows], g0[rows], heights, size, packed, half, default_height,
                         max_step, reach)
    ok = ok.reshape(n, n)
    margin = half[0] + 0.5 * cell
    inner = (np.abs(X) <= 0.5 * size - margin) & (np.abs(Z) <= 0.5 * size - margin)
    walkable = step_ok(np.where(np.isfinite(ground), ground, 0.0), ok, max_step) & inner

    # clearance: distance to the nearest cell where the body does not fit
    blocked = ~walkable
    _, idx = ndimage.distance_transform_edt(blocked, return_indices=True)  # to the nearest walkable cell
    room = ndimage.distance_transform_edt(walkable) * cell  # from the nearest non-walkable
    want = max(float(foot_radius) - half[0], cell) + 0.2
    short = np.clip(1.0 - (room - cell) / want, 0.0, 1.0)
    weights = (1.0 + CLEARANCE_COST * short * short).astype(np.float32)
    weights[blocked] = np.inf
    label, _ = ndimage.label(walkable, structure=np.ones((3, 3), bool))
    return NavGrid(x0=x0, z0=x0, cell=cell, n=n, ground=ground, walkable=walkable, weights=weights,
                   label=label.astype(np.int32), nearest=idx, room=room)
