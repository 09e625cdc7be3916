"""Ground kernels: heightfield generation, exact height lookup and meshes.

Pure functions (numpy / numba / opensimplex only).  Heightfield layout and the
triangle split are fixed in ``docs/architecture.md``:

* ``heights[row, col]``, row = z index, col = x index, ``R`` vertices a side,
  ``x_col = -size/2 + col * size / (R - 1)`` (same for z);
* cell (i, j) is split along the diagonal (i, j)-(i+1, j+1) into the triangles
  ``(i,j),(i+1,j+1),(i,j+1)`` and ``(i,j),(i+1,j),(i+1,j+1)`` (vertex index
  ``v = i*R + j``), wound counter-clockwise seen from above (normal +y).

Noise follows the report's NoiseTuner (Sebastian Lague's procedural planets)::

    value = 0; f = frequency; a = 1
    for each octave:
        v = simplex(x * f + offset_x, z * f + offset_z)      # in [-1, 1]
        value += (v + 1) * 0.5 * a
        f *= lacunarity; a *= persistence
    height = max(0, value - min_value) * strength * amplitude

with x, z the world coordinates (metres) of the grid vertices.  The simplex
noise is ``opensimplex.OpenSimplex(seed).noise2array`` (numba-parallel; its
kernels are compiled with ``cache=True``, so the JIT happens once per machine
and later processes load the cached machine code).
"""

from __future__ import annotations

import os
from functools import lru_cache

import numpy as np
from arakne.systems.jit import njit

from arakne.systems.ground_data import as_heights, tri_height

__all__ = [
    "grid_coords",
    "heightfield",
    "height_at",
    "mesh",
    "obstacle_meshes",
    "combine_meshes",
]


# --------------------------------------------------------------------------
# generation


def grid_coords(size: float, R: int) -> tuple[np.ndarray, np.ndarray]:
    """World x of each column and z of each row: two (R,) float64 arrays."""
    R = int(R)
    if R < 2:
        raise ValueError(f"resolution must be >= 2 (got {R})")
    half = 0.5 * float(size)
    c = -half + np.arange(R, dtype=np.float64) * (float(size) / (R - 1))
    c[-1] = half  # exact end point
    return c, c.copy()


@lru_cache(maxsize=16)
def _simplex(seed: int):
    return _opensimplex().OpenSimplex(int(seed))


@lru_cache(maxsize=1)
def _opensimplex():
    """opensimplex, imported lazily (numba compile/cache load on first use).

    Its kernels are cached by numba's own rules (next to its sources, else the
    user's cache folder, else ``NUMBA_CACHE_DIR`` only): on a read-only install
    run by a user without a writable home numba refuses them ("cannot cache
    function").  Then they are cached in the system's temporary folder, said in
    one line on stderr.
    """
    import sys

    try:
        import opensimplex
    except RuntimeError as exc:
        if "cannot cache" not in str(exc):
            raise
        import tempfile

        from numba.core import config

        for name in [m for m in sys.modules if m == "opensimplex" or m.startswith("opensimplex.")]:
            del sys.modules[name]  # the half-imported package, imported again below
        uid = os.getuid() if hasattr(os, "getuid") else "user"
        folder = os.path.join(tempfile.gettempdir(), f"arakne-numba-{uid}")
        why = (f"NUMBA_CACHE_DIR {config.CACHE_DIR!r} cannot be written" if config.CACHE_DIR
               else "numba cannot cache opensimplex's kernels (a read-only install, no writable home)")
        config.CACHE_DIR = folder
        print(f"arakne: {why}; caching them in {folder}", file=sys.stderr)
        import opensimplex
    return opensimplex


def _noise_get(noise, name, default):
    if noise is None:
        return default
    if isinstance(noise, dict):
        return noise.get(name, default)
    return getattr(noise, name, default)


def heightfield(kind: str, size: float, resolution: int, seed: int, noise) -> np.ndarray:
    """Build the (R, R) float64 heightfield for a terrain.

    ``kind == "plane"``: a 2x2 field of zeros (``resolution`` is ignored).
    ``kind == "noise"``: layered simplex noise (see the module docstring) on an
    ``resolution`` x ``resolution`` grid spanning ``[-size/2, size/2]^2``.
    ``noise`` is a :class:`components.NoiseSettings` (or anything with the same
    attributes / keys).  Deterministic for a given seed and settings.
    """
    if kind == "plane":
        return np.zeros((2, 2), dtype=np.float64)
    if kind != "noise":
        raise ValueError(f"unknown terrain kind {kind!r} (expected 'plane' or 'noise')")

    R = int(resolution)
    xs, zs = grid_coords(size, R)
    amplitude = float(_noise_get(noise, "amplitude", 1.0))
    freq = float(_noise_get(noise, "frequency", 0.08))
    octaves = int(_noise_get(noise, "octaves", 4))
    persistence = float(_noise_get(noise, "persistence", 0.5))
    lacunarity = float(_noise_get(noise, "lacunarity", 2.0))
    min_value = float(_noise_get(noise, "min_value", 0.0))
    strength = float(_noise_get(noise, "strength", 1.0))
    off = _noise_get(noise, "offset", (0.0, 0.0))
    ox, oz = float(off[0]), float(off[1])

    gen = _simplex(seed)
    value = np.zeros((R, R), dtype=np.float64)
    a = 1.0
    for _ in range(max(0, octaves)):
        # noise2array(x, y) -> (y.size, x.size): rows = z, columns = x.
        v = gen.noise2array(xs * freq + ox, zs * freq + oz)
        v += 1.0
        v *= 0.5 * a
        value += v
        freq *= lacunarity
        a *= persistence
    value -= min_value
    np.maximum(value, 0.0, out=value)
    value *= strength * amplitude
    return value


# --------------------------------------------------------------------------
# exact lookup on the triangle split


@njit(cache=True, nogil=True)
def height_at_clamped(H, R, size, x, z):
    """Surface height at (x, z) clamped into the square (one point of :func:`height_at`, for kernels)."""
    half = 0.5 * size
    if x < -half:
        x = -half
    elif x > half:
        x = half
    if z < -half:
        z = -half
    elif z > half:
        z = half
    h, _, _ = tri_height(H, R, size, x, z)
    return h


@njit(cache=True, nogil=True)
def _height_at_many(H, size, xs, zs, out):
    R = H.shape[0]
    for k in range(xs.shape[0]):
        out[k] = height_at_clamped(H, R, size, xs[k], zs[k])


def height_at(heights: np.ndarray, size: float, x, z) -> np.ndarray:
    """Exact surface height (on the architecture's triangle split), batched.

    ``x`` and ``z`` broadcast together (e.g. two (n,) arrays); points outside
    the square are clamped to it.  Returns float64 of the broadcast shape.
    """
    H = as_heights(heights)
    xb, zb = np.broadcast_arrays(np.asarray(x, dtype=np.float64), np.asarray(z, dtype=np.float64))
    shape = xb.shape
    xf = np.ascontiguousarray(xb).reshape(-1)
    zf = np.ascontiguousarray(zb).reshape(-1)
    out = np.empty(xf.shape[0], dtype=np.float64)
    _height_at_many(H, float(size), xf, zf, out)
    return out.reshape(shape)


# --------------------------------------------------------------------------
# meshes


def mesh(heights: np.ndarray, size: float):
    """Triangle mesh of the heightfield.

    Returns ``(vertices (R*R,3) float32, triangles (2(R-1)^2,3) uint32,
    normals (R*R,3) float32)``.  Vertex ``v = i*R + j`` is at
    ``(x_j, heights[i, j], z_i)``; triangles follow the architecture split
    (two per cell, in cell order) and face +y; normals are smooth (central
    differences of the heights, one-sided at the border), unit length.
    """
    H = as_heights(heights)
    R = H.shape[0]
    xs, zs = grid_coords(size, R)
    X, Z = np.meshgrid(xs, zs)  # (R, R): X[i, j] = xs[j], Z[i, j] = zs[i]
    vertices = np.stack([X, H, Z], axis=-1).reshape(-1, 3).astype(np.float32)

    i, j = np.meshgrid(np.arange(R - 1, dtype=np.uint32), np.arange(R - 1, dtype=np.uint32), indexing="ij")
    v00 = (i * R + j).reshape(-1)
    v10 = v00 + R  # (i+1, j)
    v01 = v00 + 1  # (i, j+1)
    v11 = v10 + 1  # (i+1, j+1)
    tris = np.empty((2 * (R - 1) ** 2, 3), dtype=np.uint32)
    tris[0::2, 0] = v00
    tris[0::2, 1] = v11
    tris[0::2, 2] = v01
    tris[1::2, 0] = v00
    tris[1::2, 1] = v10
    tris[1::2, 2] = v11

    cell = float(size) / (R - 1)
    dhdz, dhdx = np.gradient(H, cell, cell)  # axis 0 = rows = z, axis 1 = cols = x
    n = np.stack([-dhdx, np.ones_like(H), -dhdz], axis=-1).reshape(-1, 3)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    return vertices, tris, n.astype(np.float32)


def _orient(vertices: np.ndarray, tris: np.ndarray, outward: np.ndarray) -> np.ndarray:
    """Flip every triangle whose geometric normal disagrees with ``outward`` (per triangle)."""
    a = vertices[tris[:, 0]]
    b = vertices[tris[:, 1]]
    c = vertices[tris[:, 2]]
    g = np.cross(b - a, c - a)
    flip = np.einsum("ij,ij->i", g, outward) < 0
    tris = tris.copy()
    tris[flip, 1], tris[flip, 2] = tris[flip, 2].copy(), tris[flip, 1].copy()
    return tris


def _flat_faces(faces: list[np.ndarray], centre: np.ndarray):
    """Flat-shaded mesh from convex planar polygons (each (k,3), any winding)."""
    verts, norms, tris, outs = [], [], [], []
    base = 0
    for poly in faces:
        k = len(poly)
        nrm = np.cross(poly[1] - poly[0], poly[2] - poly[0])
        nrm = nrm / np.linalg.norm(nrm)
        if np.dot(nrm, poly.mean(axis=0) - centre) < 0:
            nrm = -nrm
        verts.append(poly)
        norms.append(np.repeat(nrm[None], k, axis=0))
        for t in range(1, k - 1):
            tris.append((base, base + t, base + t + 1))
            outs.append(nrm)
        base += k
    v = np.concatenate(verts)
    t = _orient(v, np.asarray(tris, dtype=np.int64), np.asarray(outs))
    return v, t, np.concatenate(norms)


def _local_to_world(p_local: np.ndarray, cx, cy, cz, yaw) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    x, y, z = p_local[..., 0], p_local[..., 1], p_local[..., 2]
    return np.stack([cx + x * c + z * s, cy + y, cz - x * s + z * c], axis=-1)


def _box_mesh(row):
    cx, cy, cz, hx, hy, hz, yaw = (float(v) for v in row[:7])
    P = lambda a, b, c: np.array([a, b, c], dtype=np.float64)  # noqa: E731
    faces = [
        np.array([P(hx, -hy, -hz), P(hx, hy, -hz), P(hx, hy, hz), P(hx, -hy, hz)]),
        np.array([P(-hx, -hy, -hz), P(-hx, -hy, hz), P(-hx, hy, hz), P(-hx, hy, -hz)]),
        np.array([P(-hx, hy, -hz), P(-hx, hy, hz), P(hx, hy, hz), P(hx, hy, -hz)]),
        np.array([P(-hx, -hy, -hz), P(hx, -hy, -hz), P(hx, -hy, hz), P(-hx, -hy, hz)]),
        np.array([P(-hx, -hy, hz), P(hx, -hy, hz), P(hx, hy, hz), P(-hx, hy, hz)]),
        np.array([P(-hx, -hy, -hz), P(-hx, hy, -hz), P(hx, hy, -hz), P(hx, -hy, -hz)]),
    ]
    v, t, n = _flat_faces(faces, np.zeros(3))
    return _finish(v, t, n, cx, cy, cz, yaw)


def _ramp_mesh(row):
    cx, cy, cz, hx, hy, hz, yaw = (float(v) for v in row[:7])
    P = lambda a, b, c: np.array([a, b, c], dtype=np.float64)  # noqa: E731
    faces = [
        # bottom
        np.array([P(-hx, -hy, -hz), P(hx, -hy, -hz), P(hx, -hy, hz), P(-hx, -hy, hz)]),
        # back (high) face at z = +hz
        np.array([P(-hx, -hy, hz), P(hx, -hy, hz), P(hx, hy, hz), P(-hx, hy, hz)]),
        # slope from the low edge (z=-hz, y=-hy) to the high edge (z=+hz, y=+hy)
        np.array([P(-hx, -hy, -hz), P(hx, -hy, -hz), P(hx, hy, hz), P(-hx, hy, hz)]),
        # sides (triangles)
        np.array([P(hx, -hy, -hz), P(hx, -hy, hz), P(hx, hy, hz)]),
        np.array([P(-hx, -hy, -hz), P(-hx, -hy, hz), P(-hx, hy, hz)]),
    ]
    # centroid of the wedge (strictly inside): used only to orient the faces
    v, t, n = _flat_faces(faces, np.array([0.0, -hy / 3.0, hz / 3.0]))
    return _finish(v, t, n, cx, cy, cz, yaw)


def _sphere_mesh(row, stacks=16, slices=24):
    cx, cy, cz, r = (float(v) for v in row[:4])
    th = np.linspace(0.0, np.pi, stacks + 1)  # polar angle from +y
    ph = np.linspace(0.0, 2 * np.pi, slices + 1)
    T, Pp = np.meshgrid(th, ph, indexing="ij")
    n = np.stack([np.sin(T) * np.sin(Pp), np.cos(T), np.sin(T) * np.cos(Pp)], axis=-1).reshape(-1, 3)
    v = n * r
    W = slices + 1
    tris = []
    for a in range(stacks):
        for b in range(slices):
            p00, p01 = a * W + b, a * W + b + 1
            p10, p11 = p00 + W, p01 + W
            if a != 0:
                tris.append((p00, p10, p01))
            if a != stacks - 1:
                tris.append((p01, p10, p11))
    t = np.asarray(tris, dtype=np.int64)
    out = v[t].mean(axis=1)
    t = _orient(v, t, out)
    return _finish(v, t, n, cx, cy, cz, 0.0)


def _cylinder_mesh(row, slices=24):
    cx, cy, cz, r, hh = (float(v) for v in row[:5])
    ph = np.linspace(0.0, 2 * np.pi, slices + 1)
    ring = np.stack([np.sin(ph), np.zeros_like(ph), np.cos(ph)], axis=-1)  # (slices+1, 3)
    side_v = np.concatenate([ring * r + [0, -hh, 0], ring * r + [0, hh, 0]])
    side_n = np.concatenate([ring, ring])
    W = slices + 1
    st = []
    for b in range(slices):
        st.append((b, b + 1, W + b))
        st.append((b + 1, W + b + 1, W + b))
    st = np.asarray(st, dtype=np.int64)
    st = _orient(side_v, st, side_v[st].mean(axis=1) * [1, 0, 1])
    verts, norms, tris = [side_v], [side_n], [st]
    base = len(side_v)
    for sign in (1.0, -1.0):
        cap = np.concatenate([[[0.0, sign * hh, 0.0]], ring[:-1] * r + [0, sign * hh, 0]])
        ct = np.asarray([(0, 1 + b, 1 + (b + 1) % slices) for b in range(slices)], dtype=np.int64)
        ct = _orient(cap, ct, np.repeat([[0.0, sign, 0.0]], slices, axis=0))
        verts.append(cap)
        norms.append(np.repeat([[0.0, sign, 0.0]], len(cap), axis=0))
        tris.append(ct + base)
        base += len(cap)
    return _finish(np.concatenate(verts), np.concatenate(tris), np.concatenate(norms), cx, cy, cz, 0.0)


def _finish(v, t, n, cx, cy, cz, yaw):
    vw = _local_to_world(v, cx, cy, cz, yaw)
    nw = _local_to_world(n, 0.0, 0.0, 0.0, yaw)
    return vw.astype(np.float32), t.astype(np.uint32), nw.astype(np.float32)


def obstacle_meshes(obstacles) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, str]]:
    """One world-space mesh per obstacle, for rendering.

    Returns a list of ``(vertices (k,3) float32, triangles (t,3) uint32,
    normals (k,3) float32, kind)`` with kind in ``"box" "ramp" "sphere"
    "cylinder"`` (boxes first, then ramps, spheres, cylinders, in array
    order).  Boxes and ramps are flat-shaded, spheres and cylinder sides
    smooth; every triangle is wound counter-clockwise seen from outside.
    """
    out = []
    if obstacles is None:
        return out
    for row in np.asarray(obstacles.boxes, dtype=np.float64).reshape(-1, 7):
        out.append((*_box_mesh(row), "box"))
    for row in np.asarray(obstacles.ramps, dtype=np.float64).reshape(-1, 7):
        out.append((*_ramp_mesh(row), "ramp"))
    for row in np.asarray(obstacles.spheres, dtype=np.float64).reshape(-1, 4):
        out.append((*_sphere_mesh(row), "sphere"))
    for row in np.asarray(obstacles.cylinders, dtype=np.float64).reshape(-1, 5):
        out.append((*_cylinder_mesh(row), "cylinder"))
    return out


def combine_meshes(meshes) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Concatenate ``(vertices, triangles, normals, ...)`` tuples into one mesh."""
    if not meshes:
        return (np.zeros((0, 3), np.float32), np.zeros((0, 3), np.uint32), np.zeros((0, 3), np.float32))
    vs, ts, ns = [], [], []
    base = 0
    for m in meshes:
        v, t, n = m[0], m[1], m[2]
        vs.append(v)
        ts.append(t.astype(np.int64) + base)
        ns.append(n)
        base += len(v)
    return (np.concatenate(vs).astype(np.float32), np.concatenate(ts).astype(np.uint32), np.concatenate(ns).astype(np.float32))
