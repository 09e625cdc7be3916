"""Ground data shared by the ground kernels: heights, packed obstacles, change keys.

The one home of what ``terrain_gen``, ``raycast``, ``collide`` and ``solids``
all need, so that they import it from here and never from each other:

* :func:`as_heights` and :func:`tri_height` -- the heightfield and its exact
  height on the triangle split of ``docs/architecture.md``;
* :func:`pack_obstacles` -- :class:`components.Obstacles` as one record array
  (the column indices ``KIND, CX, ... MAXY``) plus an xz grid of cell lists,
  in memory linear in the number of obstacles;
* :func:`ground_key` and :func:`changed` -- the one change-detection scheme
  for ground data (a terrain's heights, an obstacle set's arrays): the render
  meshes key on ``ground_key``; the packed obstacles are kept per obstacle
  set and its ``version`` (no hashing per kernel call).

  ``ground_key(g)`` is ``(g.version, the arrays' dtypes, shapes and
  bytes)`` (hashable; a dict lookup hashes the bytes).  The ``version`` counter is bumped by whoever rebuilds the data
  (the terrain stage) and by :func:`changed`, which code that edits arrays in
  place should call.  Content hashing is the fallback for a forgotten
  ``changed``: it covers every byte of arrays up to :data:`HASH_BYTES` in all
  and an even sample of larger ones (there, only ``changed`` is sure).

Note: ``tri_height`` is inlined into other modules' numba kernels; their
cache folder is named by a digest of every kernel source (``systems.jit``), so
an edit of it recompiles them.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from arakne.systems.jit import njit

__all__ = [
    "BOX", "RAMP", "SPHERE", "CYLINDER", "PackedObstacles", "pack_obstacles", "points_near_obstacles",
    "as_heights", "as_points", "tri_height", "ground_key", "changed", "sample_obstacles", "HASH_BYTES", "MAX_GRID_ITEMS_PER_OBSTACLE",
]

#: ``ground_key`` hashes every byte of ground arrays up to this size in all, a sample above it
HASH_BYTES = 1 << 20

#: the obstacle grid holds at most this many cell entries per obstacle (plus one
#: per cell): coarser cells when big obstacles would cover too many
MAX_GRID_ITEMS_PER_OBSTACLE = 16


# --------------------------------------------------------------------------
# heights


@njit(cache=True, nogil=True, inline="always")
def grid_crossings(fam, fa_x, fb_x, fa_z, fb_z):
    """The grid lines one family crosses between two points, in cell units: ``(wa, wb, q0, q1)``.

    ``fa_*`` and ``fb_*`` are the points' coordinates in cells from the
    square's corner; family 0 is the lines x = const, 1 z = const, 2 the cell
    diagonals x - z = const.  The lines crossed are ``q`` in ``range(q0, q1)``,
    each at the fraction ``(q - wa) / (wb - wa)`` of the way (no line where
    ``wa == wb``: an empty range).  Inlined by numba into the crossing loops of
    ``collide._terrain_max`` and ``solid_segments.terrain_depth_max``.
    """
    if fam == 0:
        wa, wb = fa_x, fb_x
    elif fam == 1:
        wa, wb = fa_z, fb_z
    else:
        wa, wb = fa_x - fa_z, fb_x - fb_z
    if wa == wb:
        return wa, wb, 0, 0
    return wa, wb, int(math.ceil(min(wa, wb))), int(math.floor(max(wa, wb))) + 1


@njit(cache=True, nogil=True)
def tri_height(H, R, size, x, z):
    """Height and gradient (dh/dx, dh/dz) at (x, z) on the triangle split; x, z inside the square.

    ``H`` (R, R) heights spanning ``[-size/2, size/2]^2`` (docs/architecture.md).
    """
    half = 0.5 * size
    cell = size / (R - 1)
    fu = (x + half) / cell
    fv = (z + half) / cell
    j = int(np.floor(fu))
    i = int(np.floor(fv))
    if j < 0:
        j = 0
    elif j > R - 2:
        j = R - 2
    if i < 0:
        i = 0
    elif i > R - 2:
        i = R - 2
    u = fu - j
    v = fv - i
    h00 = H[i, j]
    h11 = H[i + 1, j + 1]
    if u >= v:
        # triangle (i,j),(i+1,j+1),(i,j+1): u = col fraction, v = row fraction
        h10 = H[i, j + 1]
        du = h10 - h00
        dv = h11 - h10
    else:
        # triangle (i,j),(i+1,j),(i+1,j+1)
        h01 = H[i + 1, j]
        du = h11 - h01
        dv = h01 - h00
    h = h00 + u * du + v * dv
    return h, du / cell, dv / cell


def as_heights(heights) -> np.ndarray:
    """The heightfield as a C-contiguous float64 (R, R) array, R >= 2 (ValueError otherwise)."""
    H = np.ascontiguousarray(heights, dtype=np.float64)
    if H.ndim != 2 or H.shape[0] != H.shape[1] or H.shape[0] < 2:
        raise ValueError(f"heights must be a square (R, R) array with R >= 2 (got shape {H.shape})")
    return H


def as_points(origins) -> np.ndarray:
    """Points as a C-contiguous float64 (n, 3) array (one (3,) point is (1, 3)); ValueError otherwise."""
    O = np.ascontiguousarray(origins, dtype=np.float64)
    if O.ndim == 1:
        O = O.reshape(1, -1)
    if O.ndim != 2 or O.shape[1] != 3:
        raise ValueError(f"origins must be (n, 3) (got shape {np.shape(origins)})")
    return O


# --------------------------------------------------------------------------
# obstacles

BOX, RAMP, SPHERE, CYLINDER = 0, 1, 2, 3
#: record columns of :attr:`PackedObstacles.data` (see there)
KIND, CX, CY, CZ, HX, HY, HZ, COS, SIN, RAD, MINX, MAXX, MINZ, MAXZ, MINY, MAXY = range(16)
WIDTH = 16

class PackedObstacles(NamedTuple):
    """Obstacles as one (N, 16) float64 record array plus an xz grid.

    data columns: kind (0 box, 1 ramp, 2 sphere, 3 cylinder), cx, cy, cz,
    hx, hy, hz (sphere: r, r, r; cylinder: r, half_height, r), cos yaw,
    sin yaw, radius, minx, maxx, minz, maxz, miny, maxy (world AABB).
    grid: [x0, z0, cell_x, cell_z, nx, nz]; cell (i=z, j=x) holds
    items[start[i*nx+j] : start[i*nx+j+1]].
    """

    data: np.ndarray
    grid: np.ndarray
    start: np.ndarray
    items: np.ndarray


# --------------------------------------------------------------------------
# packing


def _rows(a, w) -> np.ndarray:
    a = np.asarray(a, dtype=np.float64)
    return a.reshape(-1, w) if a.size else np.zeros((0, w))


@njit(cache=True)
def _cell_range(data, k, x0, z0, cwx, cwz, nx, nz):
    eps = 1e-9
    j0 = max(int(math.floor((data[k, MINX] - eps - x0) / cwx)), 0)
    j1 = min(int(math.floor((data[k, MAXX] + eps - x0) / cwx)), nx - 1)
    i0 = max(int(math.floor((data[k, MINZ] - eps - z0) / cwz)), 0)
    i1 = min(int(math.floor((data[k, MAXZ] + eps - z0) / cwz)), nz - 1)
    return i0, i1, j0, j1


@njit(cache=True)
def _count_items(data, x0, z0, cwx, cwz, nx, nz):
    """Total cell-list length of a grid (how many cells each obstacle's box covers, summed)."""
    total = 0
    for k in range(data.shape[0]):
        i0, i1, j0, j1 = _cell_range(data, k, x0, z0, cwx, cwz, nx, nz)
        total += max(i1 - i0 + 1, 0) * max(j1 - j0 + 1, 0)
    return total


@njit(cache=True)
def _build_grid(data, x0, z0, cwx, cwz, nx, nz):
    n = data.shape[0]
    start = np.zeros(nx * nz + 1, dtype=np.int64)
    for k in range(n):
        i0, i1, j0, j1 = _cell_range(data, k, x0, z0, cwx, cwz, nx, nz)
        for i in range(i0, i1 + 1):
            for j in range(j0, j1 + 1):
                start[i * nx + j + 1] += 1
    for c in range(nx * nz):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    items = np.empty(start[nx * nz], dtype=np.int64)
    for k in range(n):
        i0, i1, j0, j1 = _cell_range(data, k, x0, z0, cwx, cwz, nx, nz)
        for i in range(i0, i1 + 1):
            for j in range(j0, j1 + 1):
                c = i * nx + j
                items[fill[c]] = k
                fill[c] += 1
    return start, items


def _pack_uncached(boxes, ramps, spheres, cylinders) -> PackedObstacles:
    parts = []
    for kind, a in ((BOX, boxes), (RAMP, ramps)):
        if len(a):
            d = np.zeros((len(a), WIDTH))
            d[:, KIND] = kind
            d[:, CX:CZ + 1] = a[:, 0:3]
            d[:, HX:HZ + 1] = np.abs(a[:, 3:6])
            c, s = np.cos(a[:, 6]), np.sin(a[:, 6])
            d[:, COS], d[:, SIN] = c, s
            ex = d[:, HX] * np.abs(c) + d[:, HZ] * np.abs(s)
            ez = d[:, HX] * np.abs(s) + d[:, HZ] * np.abs(c)
            d[:, MINX], d[:, MAXX] = d[:, CX] - ex, d[:, CX] + ex
            d[:, MINZ], d[:, MAXZ] = d[:, CZ] - ez, d[:, CZ] + ez
            d[:, MINY], d[:, MAXY] = d[:, CY] - d[:, HY], d[:, CY] + d[:, HY]
            parts.append(d)
    if len(spheres):
        d = np.zeros((len(spheres), WIDTH))
        d[:, KIND] = SPHERE
        d[:, CX:CZ + 1] = spheres[:, 0:3]
        r = np.abs(spheres[:, 3])
        d[:, HX] = d[:, HY] = d[:, HZ] = d[:, RAD] = r
        d[:, COS] = 1.0
        parts.append(d)
    if len(cylinders):
        d = np.zeros((len(cylinders), WIDTH))
        d[:, KIND] = CYLINDER
        d[:, CX:CZ + 1] = cylinders[:, 0:3]
        r = np.abs(cylinders[:, 3])
        d[:, HX] = d[:, HZ] = d[:, RAD] = r
        d[:, HY] = np.abs(cylinders[:, 4])
        d[:, COS] = 1.0
        parts.append(d)
    for d in parts:
        if d[0, KIND] >= SPHERE:
            d[:, MINX], d[:, MAXX] = d[:, CX] - d[:, HX], d[:, CX] + d[:, HX]
            d[:, MINZ], d[:, MAXZ] = d[:, CZ] - d[:, HZ], d[:, CZ] + d[:, HZ]
            d[:, MINY], d[:, MAXY] = d[:, CY] - d[:, HY], d[:, CY] + d[:, HY]
    data = np.ascontiguousarray(np.concatenate(parts)) if parts else np.zeros((0, WIDTH))
    n = len(data)
    if n == 0:
        return PackedObstacles(data, np.array([0.0, 0.0, 1.0, 1.0, 0.0, 0.0]), np.zeros(1, np.int64), np.zeros(0, np.int64))
    x0, x1 = data[:, MINX].min(), data[:, MAXX].max()
    z0, z1 = data[:, MINZ].min(), data[:, MAXZ].max()
    pad = 1e-6 * (1.0 + max(abs(x0), abs(x1), abs(z0), abs(z1)))
    x0, x1, z0, z1 = x0 - pad, x1 + pad, z0 - pad, z1 + pad
    w, dpt = x1 - x0, z1 - z0
    cs = math.sqrt(w * dpt / (4.0 * n))  # about 4 cells per obstacle
    nx = int(min(256, max(1, math.ceil(w / cs))))
    nz = int(min(256, max(1, math.ceil(dpt / cs))))
    # big obstacles cover many cells: coarsen until the cell lists are linear in n
    while True:
        cwx, cwz = w / nx, dpt / nz
        if nx * nz == 1 or _count_items(data, x0, z0, cwx, cwz, nx, nz) <= MAX_GRID_ITEMS_PER_OBSTACLE * n:
            break
        nx, nz = max(1, nx // 2), max(1, nz // 2)
    start, items = _build_grid(data, x0, z0, cwx, cwz, nx, nz)
    grid = np.array([x0, z0, cwx, cwz, float(nx), float(nz)])
    return PackedObstacles(data, grid, start, items)


#: packed obstacle sets by ``id``: (the Obstacles, its stamp, its arrays, the packing); the entry holds the
#: object and its arrays, so no id in a live entry can be reused by another object
_PACKED: dict = {}
_EMPTY = None


def _stamp(obstacles, arrays) -> tuple:
    return (int(getattr(obstacles, "version", 0)),) + tuple(id(a) for a in arrays)


def pack_obstacles(obstacles) -> PackedObstacles:
    """Pack a :class:`components.Obstacles` (or None) for the kernels, once per version.

    The packing is kept per obstacle set and rebuilt when its ``version``
    changes (:func:`changed`) or one of its arrays is replaced; no call hashes
    the arrays.  An array edited in place without :func:`changed` is not seen.
    """
    global _EMPTY
    if isinstance(obstacles, PackedObstacles):
        return obstacles
    if obstacles is None:
        if _EMPTY is None:
            _EMPTY = _pack_uncached(np.zeros((0, 7)), np.zeros((0, 7)), np.zeros((0, 4)), np.zeros((0, 5)))
        return _EMPTY
    arrays = _arrays(obstacles)
    stamp = _stamp(obstacles, arrays)
    hit = _PACKED.get(id(obstacles))
    if hit is not None and hit[0] is obstacles and hit[1] == stamp:
        return hit[3]
    packed = _pack_uncached(*(_rows(a, w) for a, w in zip(arrays, (7, 7, 4, 5))))
    _PACKED.pop(id(obstacles), None)
    if len(_PACKED) >= 16:
        _PACKED.pop(next(iter(_PACKED)))
    _PACKED[id(obstacles)] = (obstacles, stamp, arrays, packed)
    return packed


@njit(cache=True, nogil=True, inline="always")
def near_bounds(data, k, x, y, z, mx, my, mz):
    """Whether (x, y, z) lies within (mx, my, mz) of obstacle k's bounding box (closed: on the edge is near).

    The comparisons of the numpy test: point >= (min - margin), point <= (max + margin).
    Inlined by numba into the per-point loops (``_near_boxes``, ``footing._ride_rows``).
    """
    return (x >= data[k, MINX] - mx and x <= data[k, MAXX] + mx
            and y >= data[k, MINY] - my and y <= data[k, MAXY] + my
            and z >= data[k, MINZ] - mz and z <= data[k, MAXZ] + mz)


def points_near_obstacles(points: np.ndarray, obstacles, margin) -> np.ndarray:
    """(n,) which points lie within ``margin`` ((3,) or scalar, m) of some obstacle's bounding box (a cheap pre-test).

    Each point looks only at the obstacles its grid cells (within ``margin`` in xz) list.
    """
    po = pack_obstacles(obstacles)
    n = len(points)
    if n == 0 or len(po.data) == 0:
        return np.zeros(n, bool)
    P = as_points(points)
    m = np.array(np.broadcast_to(np.asarray(margin, dtype=np.float64), (3,)), order="C")  # writable: one compiled kernel
    out = np.empty(n, dtype=np.bool_)
    _near_boxes(P, m, po.data, po.grid, po.start, po.items, out)
    return out


@njit(cache=True, nogil=True)
def _near_boxes(P, m, data, grid, start, items, out):
    gnx = int(grid[4])
    gnz = int(grid[5])
    for r in range(P.shape[0]):
        px, py, pz = P[r, 0], P[r, 1], P[r, 2]
        found = False
        if math.isfinite(px) and math.isfinite(pz):
            # the cells of the square round the point (a little wider: the cell lookup rounds)
            mx, mz = abs(m[0]), abs(m[2])
            pad = 1e-9 * (1.0 + abs(px) + abs(pz) + mx + mz)
            j0 = max(int(math.floor((px - mx - pad - grid[0]) / grid[2])), 0)
            j1 = min(int(math.floor((px + mx + pad - grid[0]) / grid[2])), gnx - 1)
            i0 = max(int(math.floor((pz - mz - pad - grid[1]) / grid[3])), 0)
            i1 = min(int(math.floor((pz + mz + pad - grid[1]) / grid[3])), gnz - 1)
            for i in range(i0, i1 + 1):
                for j in range(j0, j1 + 1):
                    c = i * gnx + j
                    for q in range(start[c], start[c + 1]):
                        k = items[q]
                        if near_bounds(data, k, px, py, pz, m[0], m[1], m[2]):
                            found = True
                            break
                    if found:
                        break
                if found:
                    break
        out[r] = found


near_boxes = _near_boxes
"""``near_boxes(P, m, data, grid, start, items, out)``: the kernel of :func:`points_near_obstacles` (for kernels)."""


def sample_obstacles():
    """One obstacle of each shape, for warming the kernels up."""
    from arakne.components.ground import Obstacles

    return Obstacles(
        boxes=np.array([[0.0, 0.5, 0.0, 0.5, 0.5, 0.5, 0.3]]),
        ramps=np.array([[1.0, 0.5, 0.0, 0.5, 0.5, 0.5, 0.0]]),
        spheres=np.array([[2.0, 0.5, 0.0, 0.5]]),
        cylinders=np.array([[3.0, 0.5, 0.0, 0.5, 0.5]]),
    )

# --------------------------------------------------------------------------
# change detection


def _digest(arrays) -> tuple:
    """The arrays' dtypes, shapes and bytes (an even sample of them over HASH_BYTES in all)."""
    arrays = [a if isinstance(a, np.ndarray) else np.asarray(a) for a in arrays]
    total = sum(a.nbytes for a in arrays)
    if total <= HASH_BYTES:
        return tuple((a.dtype.str, a.shape, a.tobytes()) for a in arrays)
    step = -(-total // HASH_BYTES)
    return tuple((a.dtype.str, a.shape, a.reshape(-1)[::step].tobytes()) for a in arrays)


def _arrays(ground):
    if hasattr(ground, "heights"):
        return (ground.heights,)
    return tuple(getattr(ground, k) for k in ("boxes", "ramps", "spheres", "cylinders"))


def ground_key(ground) -> tuple:
    """Cache key of a :class:`Terrain` or :class:`Obstacles`: ``(version, content)``.

    Equal keys mean equal data (up to the sampling of arrays over
    :data:`HASH_BYTES`; see the module docstring).  None (no ground) gives ``(0, ())``.
    """
    if ground is None:
        return (0, ())
    return (int(getattr(ground, "version", 0)), _digest(_arrays(ground)))


def changed(ground) -> None:
    """Say that a Terrain's heights or an Obstacles' arrays were edited in place.

    Bumps ``ground.version`` so that every cache keyed on :func:`ground_key`
    (packed obstacles, the renderer's meshes) rebuilds.
    """
    ground.version += 1
