"""Meshes and instance transforms for the renderer (pure numpy, no OpenGL).

Unit meshes are drawn many times with one per-instance 4x4 matrix each; every
matrix built here is ``R @ diag(s)`` plus a translation (its 3x3 columns are
mutually orthogonal), which lets the vertex shader transform normals with
``M3 @ (n / s**2)`` instead of an inverse-transpose.

Instance rows are float32 ``(n, 20)``: the matrix in column-major order (what
GLSL's ``mat4(c0, c1, c2, c3)`` expects) then an RGBA colour whose alpha
selects the material (:data:`MATTE`, :data:`GLOSSY`, :data:`UNLIT`).
"""

from __future__ import annotations

import numpy as np

MATTE, GLOSSY, UNLIT = 0.0, 1.0, 2.0
INSTANCE_FLOATS = 20


# -- unit meshes -----------------------------------------------------------------

def unit_sphere(stacks: int = 12, slices: int = 18):
    """Radius-1 sphere: ``(vertices, normals, indices)`` (float32, float32, uint32)."""
    th = np.linspace(0.0, np.pi, stacks + 1)
    ph = np.linspace(0.0, 2.0 * np.pi, slices + 1)
    T, P = np.meshgrid(th, ph, indexing="ij")
    n = np.stack([np.sin(T) * np.sin(P), np.cos(T), np.sin(T) * np.cos(P)], axis=-1).reshape(-1, 3)
    w = slices + 1
    a, b = np.meshgrid(np.arange(stacks), np.arange(slices), indexing="ij")
    p00 = (a * w + b).ravel()
    p01, p10 = p00 + 1, p00 + w
    p11 = p10 + 1
    # counter-clockwise seen from outside
    idx = np.concatenate([np.stack([p00, p10, p01], 1), np.stack([p01, p10, p11], 1)])
    return n.astype(np.float32), n.astype(np.float32), idx.astype(np.uint32).ravel()


def unit_octahedron(scale: float = 1.15):
    """The coarsest round mesh (6 vertices, 8 faces), its vertices at radius ``scale``
    (1.15: about the unit circle's area on screen); normals are the unit directions."""
    n = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], np.float32)
    idx = []
    for sx in (0, 1):
        for sy in (2, 3):
            for sz in (4, 5):
                t = [sx, sy, sz]
                # counter-clockwise seen from outside
                if np.dot(np.cross(n[t[1]] - n[t[0]], n[t[2]] - n[t[0]]), n[t].sum(axis=0)) < 0:
                    t = [t[0], t[2], t[1]]
                idx += t
    return n * np.float32(scale), n.copy(), np.array(idx, np.uint32)


def unit_cylinder(slices: int = 12, top_radius: float = 1.0):
    """Open tube from y=0 (radius 1) to y=1 (radius ``top_radius``), axis +y."""
    ph = np.linspace(0.0, 2.0 * np.pi, slices + 1)
    ring = np.stack([np.sin(ph), np.zeros_like(ph), np.cos(ph)], axis=-1)
    bottom = ring.copy()
    top = ring * top_radius + [0.0, 1.0, 0.0]
    v = np.concatenate([bottom, top])
    slope = 1.0 - top_radius  # the side leans in: its normal tilts up
    n = ring + [0.0, slope, 0.0]
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    n = np.concatenate([n, n])
    w = slices + 1
    b = np.arange(slices)
    idx = np.concatenate([np.stack([b, b + 1, w + b], 1), np.stack([b + 1, w + b + 1, w + b], 1)])
    return v.astype(np.float32), n.astype(np.float32), idx.astype(np.uint32).ravel()


def unit_box():
    """Cube [-1, 1]^3 with flat face normals."""
    verts, norms, idx = [], [], []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            u, w = (axis + 1) % 3, (axis + 2) % 3
            quad = []
            for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                p = np.zeros(3)
                p[axis], p[u], p[w] = sign, a, b
                quad.append(p)
            nrm = np.zeros(3)
            nrm[axis] = sign
            base = len(verts)
            verts.extend(quad)
            norms.extend([nrm] * 4)
            tri = [(0, 1, 2), (0, 2, 3)] if sign > 0 else [(0, 2, 1), (0, 3, 2)]
            idx.extend(base + i for t in tri for i in t)
    return (np.array(verts, np.float32), np.array(norms, np.float32), np.array(idx, np.uint32))


def unit_quad():
    """Square [-1, 1]^2 in the xz plane facing +y (decals: the shader rounds it off)."""
    v = np.array([[-1, 0, -1], [1, 0, -1], [1, 0, 1], [-1, 0, 1]], np.float32)
    n = np.tile(np.array([0, 1, 0], np.float32), (4, 1))
    idx = np.array([0, 2, 1, 0, 3, 2], np.uint32)  # counter-clockwise seen from above
    return v, n, idx


# -- instances ------------------------------------------------------------------------

def _pack(m: np.ndarray, colour) -> np.ndarray:
    n = len(m)
    out = np.empty((n, INSTANCE_FLOATS), np.float32)
    out[:, :16] = np.transpose(m, (0, 2, 1)).reshape(n, 16)  # column-major
    out[:, 16:] = np.broadcast_to(np.asarray(colour, np.float32), (n, 4))
    return out


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (n,3) arrays: ``np.cross``'s values without its per-call overhead."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


def segments(a, b, radius, colour) -> np.ndarray:
    """Instances of the unit cylinder stretched from points ``a`` to ``b`` (n,3)."""
    a = np.asarray(a, np.float64).reshape(-1, 3)
    b = np.asarray(b, np.float64).reshape(-1, 3)
    n = len(a)
    if n == 0:
        return np.zeros((0, INSTANCE_FLOATS), np.float32)
    axis = b - a
    length = np.linalg.norm(axis, axis=1)
    y = np.where(length[:, None] > 1e-9, axis / np.maximum(length, 1e-12)[:, None], [0.0, 1.0, 0.0])
    ref = np.where(np.abs(y[:, 0:1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 0.0, 1.0]])
    z = _cross(ref, y)
    z /= np.linalg.norm(z, axis=1, keepdims=True)
    x = _cross(y, z)
    r = np.broadcast_to(np.asarray(radius, np.float64), (n,))[:, None]
    # the matrix columns (x r, y length, z r, a) straight into the rows (what _pack writes)
    out = np.zeros((n, INSTANCE_FLOATS), np.float32)
    out[:, 0:3] = x * r
    out[:, 4:7] = y * np.maximum(length, 1e-6)[:, None]
    out[:, 8:11] = z * r
    out[:, 12:15] = a
    out[:, 15] = 1.0
    out[:, 16:] = np.broadcast_to(np.asarray(colour, np.float32), (n, 4))
    return out


def spheres(centres, radii, colour, yaw=None) -> np.ndarray:
    """Instances of the unit sphere (or box): ``radii`` (n,) or (n,3) semi-axes, turned by ``yaw``."""
    c = np.asarray(centres, np.float64).reshape(-1, 3)
    n = len(c)
    if n == 0:
        return np.zeros((0, INSTANCE_FLOATS), np.float32)
    r = np.asarray(radii, np.float64)
    r = np.broadcast_to(r[:, None] if r.ndim == 1 else r.reshape(-1, 3) if r.ndim == 2 else r, (n, 3))
    yaw = np.zeros(n) if yaw is None else np.broadcast_to(np.asarray(yaw, np.float64), (n,))
    cy, sy = np.cos(yaw), np.sin(yaw)
    # body frame x (left) -> (cos, 0, -sin); z (forward) -> (sin, 0, cos); written as _pack's rows
    out = np.zeros((n, INSTANCE_FLOATS), np.float32)
    out[:, 0], out[:, 2] = cy * r[:, 0], -sy * r[:, 0]
    out[:, 5] = r[:, 1]
    out[:, 8], out[:, 10] = sy * r[:, 2], cy * r[:, 2]
    out[:, 12:15] = c
    out[:, 15] = 1.0
    out[:, 16:] = np.broadcast_to(np.asarray(colour, np.float32), (n, 4))
    return out


def oriented(centres, radii, left, up, forward, colour) -> np.ndarray:
    """Instances of a unit mesh in a body frame: ``radii`` (n,3) semi-axes along
    (left, up, forward), each (n,3) unit and orthogonal; ``colour`` (4,) or (n,4)."""
    c = np.asarray(centres, np.float64).reshape(-1, 3)
    n = len(c)
    if n == 0:
        return np.zeros((0, INSTANCE_FLOATS), np.float32)
    r = np.broadcast_to(np.asarray(radii, np.float64), (n, 3))
    out = np.zeros((n, INSTANCE_FLOATS), np.float32)  # the matrix columns as _pack writes them
    out[:, 0:3] = left * r[:, 0:1]
    out[:, 4:7] = up * r[:, 1:2]
    out[:, 8:11] = forward * r[:, 2:3]
    out[:, 12:15] = c
    out[:, 15] = 1.0
    out[:, 16:] = np.broadcast_to(np.asarray(colour, np.float32), (n, 4))
    return out


def body_frames(up, forward, yaw) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Orthonormal ``(left, up, forward)`` (s,3) each, left = up x forward.

    ``forward`` is made orthogonal to ``up``; where the frame is degenerate
    (zero or parallel vectors) the level frame of ``yaw`` is used.
    """
    up = np.asarray(up, np.float64).reshape(-1, 3)
    fwd = np.asarray(forward, np.float64).reshape(-1, 3)
    yaw = np.asarray(yaw, np.float64).reshape(-1)
    level_f = np.stack([np.sin(yaw), np.zeros_like(yaw), np.cos(yaw)], axis=1)
    un = np.linalg.norm(up, axis=1, keepdims=True)
    u = np.where(un > 1e-9, up / np.maximum(un, 1e-12), [[0.0, 1.0, 0.0]])
    f = fwd - u * np.sum(fwd * u, axis=1, keepdims=True)
    fn = np.linalg.norm(f, axis=1, keepdims=True)
    bad = ~(fn > 1e-9)
    if bad.any():
        lf = level_f - u * np.sum(level_f * u, axis=1, keepdims=True)
        f = np.where(bad, lf, f)
        fn = np.linalg.norm(f, axis=1, keepdims=True)
        u = np.where(fn > 1e-9, u, [[0.0, 1.0, 0.0]])
        f = np.where(fn > 1e-9, f, level_f)
        fn = np.linalg.norm(f, axis=1, keepdims=True)
    f = f / np.maximum(fn, 1e-12)
    left = np.cross(u, f)
    return left, u, f


boxes = spheres  # same transform (the unit box spans [-1, 1]^3: radii are half sizes)


def decals(centres, normals, headings, radii, colour, opacity, lift: float = 0.012) -> np.ndarray:
    """Instances of :func:`unit_quad` lying on the ground: flat ovals (decals).

    ``centres`` (n,3) ground points, ``normals`` (n,3) the ground's normals
    there, ``headings`` (n,) radians about +y (the oval's long axis points
    along ``(sin h, 0, cos h)``, tilted into the ground plane), ``radii``
    ``(across, along)`` semi-axes.  The colour row is RGB ``colour`` and, in
    alpha, the per-instance ``opacity`` (n,) (not a material: decals have their
    own shader).  Each oval is raised by ``lift`` along its normal.
    """
    c = np.asarray(centres, np.float64).reshape(-1, 3)
    n = len(c)
    if n == 0:
        return np.zeros((0, INSTANCE_FLOATS), np.float32)
    up = np.asarray(normals, np.float64).reshape(-1, 3)
    up = up / np.maximum(np.linalg.norm(up, axis=1, keepdims=True), 1e-12)
    h = np.broadcast_to(np.asarray(headings, np.float64), (n,))
    fwd = np.stack([np.sin(h), np.zeros(n), np.cos(h)], axis=1)
    fwd -= up * np.sum(fwd * up, axis=1, keepdims=True)  # into the ground plane
    flen = np.linalg.norm(fwd, axis=1, keepdims=True)
    fwd = np.where(flen > 1e-6, fwd / np.maximum(flen, 1e-12), np.cross([[1.0, 0.0, 0.0]], up))
    fwd /= np.maximum(np.linalg.norm(fwd, axis=1, keepdims=True), 1e-12)
    side = np.cross(up, fwd)  # x = y cross z, as for the body frame in :func:`spheres`
    across, along = (float(v) for v in radii)
    m = np.zeros((n, 4, 4))
    m[:, :3, 0] = side * across
    m[:, :3, 1] = up
    m[:, :3, 2] = fwd * along
    m[:, :3, 3] = c + up * lift
    m[:, 3, 3] = 1.0
    out = _pack(m, (*colour[:3], 0.0))
    out[:, 19] = np.clip(np.broadcast_to(np.asarray(opacity, np.float64), (n,)), 0.0, 1.0)
    return out


def polyline(points, radius, colour, closed=False) -> np.ndarray:
    p = np.asarray(points, np.float64).reshape(-1, 3)
    if len(p) < 2:
        return np.zeros((0, INSTANCE_FLOATS), np.float32)
    a, b = (p, np.roll(p, -1, axis=0)) if closed else (p[:-1], p[1:])
    return segments(a, b, radius, colour)


def box_edges(centre, half, yaw, radius, colour) -> np.ndarray:
    """The 12 edges of a yawed box, as thin segments."""
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], np.float64)
    corners *= np.asarray(half, np.float64)
    c, s = np.cos(yaw), np.sin(yaw)
    world = np.empty_like(corners)
    world[:, 0] = centre[0] + corners[:, 0] * c + corners[:, 2] * s
    world[:, 1] = centre[1] + corners[:, 1]
    world[:, 2] = centre[2] - corners[:, 0] * s + corners[:, 2] * c
    pairs = [(i, j) for i in range(8) for j in range(i + 1, 8) if bin(i ^ j).count("1") == 1]
    a = world[[i for i, _ in pairs]]
    b = world[[j for _, j in pairs]]
    return segments(a, b, radius, colour)


def concat(parts) -> np.ndarray:
    parts = [p for p in parts if len(p)]
    if not parts:
        return np.zeros((0, INSTANCE_FLOATS), np.float32)
    return np.concatenate(parts).astype(np.float32, copy=False)


# -- ground colours -----------------------------------------------------------------

#: the report's SettingsColor idea: a gradient over the normalised height
GRADIENT = (
    (0.00, (0.20, 0.40, 0.15)),   # deep green lows
    (0.30, (0.33, 0.54, 0.20)),   # meadow
    (0.52, (0.50, 0.58, 0.26)),   # dry grass
    (0.68, (0.55, 0.45, 0.28)),   # earth
    (0.80, (0.45, 0.35, 0.26)),   # brown
    (0.90, (0.55, 0.54, 0.52)),   # grey rock
    (1.00, (0.95, 0.96, 0.98)),   # snow
)
PLANE_COLOUR = (0.40, 0.56, 0.27)
SKIRT_COLOUR = (0.33, 0.24, 0.17)


def gradient(t: np.ndarray) -> np.ndarray:
    """(n,) values in [0, 1] -> (n, 3) colours along :data:`GRADIENT`."""
    t = np.clip(np.asarray(t, np.float64), 0.0, 1.0)
    keys = np.array([k for k, _ in GRADIENT])
    cols = np.array([c for _, c in GRADIENT])
    return np.stack([np.interp(t, keys, cols[:, i]) for i in range(3)], axis=-1)


def _box_blur(h: np.ndarray, k: int) -> np.ndarray:
    """Mean over a (2k+1)^2 window (edges clamped), via cumulative sums."""
    p = np.pad(h, k, mode="edge")
    c = np.cumsum(np.cumsum(np.pad(p, ((1, 0), (1, 0))), axis=0), axis=1)
    n = 2 * k + 1
    return (c[n:, n:] - c[:-n, n:] - c[n:, :-n] + c[:-n, :-n]) / (n * n)


def cavity(heights: np.ndarray, size: float, radius: float = 2.0) -> np.ndarray:
    """(R, R) how far each vertex lies below (+) or above (-) its surroundings, in metres."""
    H = np.asarray(heights, np.float64)
    R = H.shape[0]
    k = int(max(1, round(radius / (float(size) / (R - 1)))))
    if R < 3:
        return np.zeros_like(H)
    return _box_blur(H, min(k, R // 2)) - H


def terrain_colours(vertices: np.ndarray, normals: np.ndarray, size: float | None = None) -> np.ndarray:
    """(n, 4) float32 vertex colours: height gradient, steep slopes toward rock.

    With ``size`` (the vertices then being the full R x R grid), hollows are
    darkened and crests lightened a little (a cheap ambient occlusion) so the
    relief reads under a high sun.
    """
    y = vertices[:, 1].astype(np.float64)
    lo, hi = float(y.min(initial=0.0)), float(y.max(initial=0.0))
    if hi - lo < 1e-3:
        rgb = np.broadcast_to(np.array(PLANE_COLOUR), (len(y), 3)).copy()
    else:
        rgb = gradient((y - lo) / (hi - lo))
        steep = np.clip((0.92 - normals[:, 1]) / 0.25, 0.0, 1.0)[:, None]
        rgb = rgb * (1.0 - 0.55 * steep) + np.array([0.45, 0.42, 0.38]) * (0.55 * steep)
        R = int(round(np.sqrt(len(y))))
        if size is not None and R * R == len(y):
            cav = cavity(y.reshape(R, R), size).reshape(-1)
            rgb *= np.clip(1.0 - 1.6 * cav, 0.72, 1.12)[:, None]
    out = np.ones((len(y), 4), np.float32)
    out[:, :3] = rgb
    out[:, 3] = 0.0  # matte
    return out


def terrain_skirt(heights: np.ndarray, size: float, depth: float = 1.5):
    """Vertical side walls around the terrain square (the level reads as a slab).

    Returns ``(vertices, normals, colours, indices)`` with outward normals.
    """
    from arakne.systems.terrain_gen import grid_coords

    H = np.asarray(heights, np.float64)
    R = H.shape[0]
    xs, zs = grid_coords(size, R)
    floor = float(H.min()) - depth
    half = 0.5 * float(size)
    sides = [  # (top edge points, outward normal)
        (np.stack([xs, H[0, :], np.full(R, -half)], 1), (0.0, 0.0, -1.0)),
        (np.stack([xs, H[-1, :], np.full(R, half)], 1), (0.0, 0.0, 1.0)),
        (np.stack([np.full(R, -half), H[:, 0], zs], 1), (-1.0, 0.0, 0.0)),
        (np.stack([np.full(R, half), H[:, -1], zs], 1), (1.0, 0.0, 0.0)),
    ]
    verts, norms, idx = [], [], []
    base = 0
    for top, nrm in sides:
        bottom = top.copy()
        bottom[:, 1] = floor
        verts += [top, bottom]
        norms.append(np.repeat([nrm], 2 * R, axis=0))
        k = np.arange(R - 1)
        t = np.concatenate([np.stack([k, k + 1, R + k], 1), np.stack([k + 1, R + k + 1, R + k], 1)]) + base
        # orient outward
        v = np.concatenate(verts)
        g = np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]])
        flip = g @ np.asarray(nrm) < 0
        t[flip] = t[flip][:, [0, 2, 1]]
        idx.append(t)
        base += 2 * R
    v = np.concatenate(verts).astype(np.float32)
    n = np.concatenate(norms).astype(np.float32)
    col = np.ones((len(v), 4), np.float32)
    col[:, :3] = SKIRT_COLOUR
    col[:, 3] = 0.0  # matte
    # darken toward the bottom
    shade = np.clip((v[:, 1] - floor) / max(depth, 1e-6), 0.0, 1.0)
    col[:, :3] *= (0.55 + 0.45 * shade)[:, None]
    return v, n, col, np.concatenate(idx).astype(np.uint32).ravel()


OBSTACLE_COLOURS = {
    "box": (0.62, 0.56, 0.50),
    "ramp": (0.70, 0.55, 0.36),
    "sphere": (0.52, 0.54, 0.58),
    "cylinder": (0.50, 0.58, 0.62),
}


# -- terrain chunks (frustum culling) ---------------------------------------------------

def chunk_order(tris: np.ndarray, vertices: np.ndarray, R: int, cells: int = 16):
    """Reorder heightfield triangles by square chunks of ``cells`` x ``cells`` cells.

    ``tris`` (2(R-1)^2, 3) in the mesh's cell order.  Returns ``(indices (m,)
    uint32, first (c,), count (c,), lo (c,3), hi (c,3))``: each chunk's index
    range in the reordered buffer and its bounding box (:func:`tile_order`
    with one tile a chunk).
    """
    return tile_order(tris, vertices, R, cells=cells, tile=cells)[:5]


def tile_order(tris: np.ndarray, vertices: np.ndarray, R: int, cells: int = 16, tile: int = 4):
    """Heightfield triangles ordered by chunk, and inside each chunk by tiles of ``tile`` x ``tile`` cells.

    The chunks are :func:`chunk_order`'s (each one contiguous in the buffer,
    so culled and drawn as before); its tiles follow row by row, each one
    contiguous too, so the ground a shadow can reach can be told apart tile
    by tile.  ``tris`` (2(R-1)^2, 3) in the mesh's cell order.  Returns
    ``(indices (m,) uint32, first (t,), count (t,), lo (t,3), hi (t,3),
    chunk (t,))``: each tile's index range in the buffer, its bounding box
    and its chunk (tiles in buffer order, chunk after chunk).
    """
    n_cells = R - 1
    cell = np.arange(len(tris)) // 2
    row, col = cell // n_cells, cell % n_cells
    ci, cj = row // cells, col // cells
    per_side = (n_cells + cells - 1) // cells
    per_chunk = (cells + tile - 1) // tile
    ti, tj = (row - ci * cells) // tile, (col - cj * cells) // tile
    key = ((ci * per_side + cj) * per_chunk + ti) * per_chunk + tj
    order = np.argsort(key, kind="stable")
    tris, key = tris[order], key[order]
    used, inverse = np.unique(key, return_inverse=True)
    counts = np.bincount(inverse, minlength=len(used)) * 3
    first = np.concatenate([[0], np.cumsum(counts)[:-1]])
    pts = vertices[tris.reshape(-1)].reshape(-1, 3, 3)
    lo = np.full((len(used), 3), np.inf)
    hi = np.full((len(used), 3), -np.inf)
    np.minimum.at(lo, inverse, pts.min(axis=1))
    np.maximum.at(hi, inverse, pts.max(axis=1))
    return tris.reshape(-1).astype(np.uint32), first, counts, lo, hi, used // (per_chunk * per_chunk)


def frustum_planes(view_proj: np.ndarray) -> np.ndarray:
    """(6, 4) planes ``a x + b y + c z + d >= 0`` inside (Gribb & Hartmann)."""
    m = view_proj
    planes = np.array([m[3] + m[0], m[3] - m[0], m[3] + m[1], m[3] - m[1], m[3] + m[2], m[3] - m[2]])
    return planes / np.linalg.norm(planes[:, :3], axis=1, keepdims=True)


def boxes_visible(planes: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(c,) bool: which axis-aligned boxes are at least partly inside the frustum."""
    # the box corner farthest along each plane normal
    pos = np.where(planes[None, :, :3] >= 0.0, hi[:, None, :], lo[:, None, :])
    d = np.einsum("cpk,pk->cp", pos, planes[:, :3]) + planes[None, :, 3]
    return np.all(d >= 0.0, axis=1)


def merge_ranges(first: np.ndarray, count: np.ndarray, keep: np.ndarray) -> list[tuple[int, int]]:
    """Visible chunks as few ``(first, count)`` draws (neighbours in the buffer merged)."""
    sel = np.asarray(keep, bool) & (np.asarray(count) > 0)
    f, c = np.asarray(first)[sel], np.asarray(count)[sel]
    if not len(f):
        return []
    starts = np.flatnonzero(np.r_[True, f[1:] != f[:-1] + c[:-1]])
    ends = np.r_[starts[1:], len(f)] - 1
    return list(zip(f[starts].tolist(), (f[ends] + c[ends] - f[starts]).tolist()))


# -- shadow receivers (which ground can a caster's shadow reach) ----------------------------

def instance_boxes(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World axis-aligned boxes ``(centre (n,3), half (n,3))`` of unit-mesh instances.

    Every unit mesh lies in the cube [-1, 1]^3: an instance's box is its
    translation plus, per axis, the sum of the absolute matrix columns.
    """
    rows = np.asarray(rows, np.float32).reshape(-1, INSTANCE_FLOATS)
    axes = rows[:, :12].reshape(-1, 3, 4)[:, :, :3]  # (n, column, xyz)
    return rows[:, 12:15].astype(np.float64), np.abs(axes).sum(axis=1).astype(np.float64)


def shadow_cover(light_vp: np.ndarray, centre: np.ndarray, half: np.ndarray, cells: int = 128,
                 margin: float = 0.0) -> np.ndarray:
    """(cells+1, cells+1) summed-area table of the shadow map covered by boxes.

    ``centre``/``half`` (n,3) world boxes (the shadow casters); the sun's
    projection ``light_vp`` is orthographic, so a box's footprint in the map
    is the rectangle ``L c +- |L| h``.  A cell counts as covered when any
    footprint, grown by ``margin`` (light NDC), touches it.
    """
    table = np.zeros((cells + 1, cells + 1), np.int64)
    if not len(centre):
        return table
    L = np.asarray(light_vp, np.float64)[:2]
    c = np.asarray(centre, np.float64) @ L[:, :3].T + L[:, 3]
    h = np.asarray(half, np.float64) @ np.abs(L[:, :3]).T + margin
    scale = cells / 2.0
    lo = np.clip(np.floor((c - h + 1.0) * scale), 0, cells).astype(np.int64)
    hi = np.clip(np.ceil((c + h + 1.0) * scale), 0, cells).astype(np.int64)
    ok = np.all(hi > lo, axis=1)
    lo, hi = lo[ok], hi[ok]
    diff = np.zeros((cells + 1, cells + 1), np.int64)
    np.add.at(diff, (lo[:, 0], lo[:, 1]), 1)
    np.add.at(diff, (hi[:, 0], lo[:, 1]), -1)
    np.add.at(diff, (lo[:, 0], hi[:, 1]), -1)
    np.add.at(diff, (hi[:, 0], hi[:, 1]), 1)
    cover = (np.cumsum(np.cumsum(diff, axis=0), axis=1)[:cells, :cells] > 0).astype(np.int64)
    table[1:, 1:] = np.cumsum(np.cumsum(cover, axis=0), axis=1)
    return table


def shadowed_by_others(light_vp: np.ndarray, centre: np.ndarray, half: np.ndarray, c_centre: np.ndarray,
                       c_half: np.ndarray, margin: float = 0.0) -> np.ndarray:
    """(n,) bool: which of the boxes ``centre``/``half`` (n,3) another box's shadow can reach.

    The others are the rest of these boxes and the casters ``c_centre``/``c_half`` (m,3).  In the
    sun's orthographic projection ``light_vp`` a box can be shadowed only where another box's
    footprint (grown by ``margin``, light NDC) overlaps its own; a convex solid's own shadow falls
    on its faces turned from the sun alone, which the sun does not light anyway.
    """
    centre, half = np.asarray(centre, np.float64).reshape(-1, 3), np.asarray(half, np.float64).reshape(-1, 3)
    if not len(centre):
        return np.zeros(0, bool)
    L = np.asarray(light_vp, np.float64)[:2]
    def rects(c, h, grow):
        return c @ L[:, :3].T + L[:, 3], h @ np.abs(L[:, :3]).T + grow
    a, ah = rects(centre, half, 0.0)
    b, bh = rects(np.vstack([centre, np.asarray(c_centre, np.float64).reshape(-1, 3)]),
                  np.vstack([half, np.asarray(c_half, np.float64).reshape(-1, 3)]), margin)
    hit = np.all(np.abs(a[:, None, :] - b[None, :, :]) <= ah[:, None, :] + bh[None, :, :], axis=2)
    hit[np.arange(len(centre)), np.arange(len(centre))] = False  # not by itself
    return hit.any(axis=1)


def boxes_in_shadow(light_vp: np.ndarray, table: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(c,) bool: which world boxes ``lo``..``hi`` (the receivers) overlap a covered cell of ``table``.

    A box that does not may only read the cleared (lit) map: it can be drawn without the shadow lookup.
    """
    lo, hi = np.asarray(lo, np.float64), np.asarray(hi, np.float64)
    return centred_boxes_in_shadow(light_vp, table, 0.5 * (lo + hi), 0.5 * (hi - lo))


def centred_boxes_in_shadow(light_vp: np.ndarray, table: np.ndarray, centre: np.ndarray,
                            half: np.ndarray) -> np.ndarray:
    """:func:`boxes_in_shadow` of boxes given by ``centre`` and ``half`` (c,3) float64 (kept from frame to frame)."""
    cells = table.shape[0] - 1
    L = np.asarray(light_vp, np.float64)[:2]
    c = centre @ L[:, :3].T + L[:, 3]
    h = half @ np.abs(L[:, :3]).T
    scale = cells / 2.0
    a = np.clip(np.floor((c - h + 1.0) * scale), 0, cells).astype(np.int64)
    b = np.clip(np.ceil((c + h + 1.0) * scale), 0, cells).astype(np.int64)
    a[:, 0] *= cells + 1
    b[:, 0] *= cells + 1
    t = table.ravel()
    total = t[b[:, 0] + b[:, 1]] - t[a[:, 0] + b[:, 1]] - t[b[:, 0] + a[:, 1]] + t[a[:, 0] + a[:, 1]]
    return total > 0


def chunk_lod(vertices: np.ndarray, R: int, cells: int = 16, block: int = 4, blocks: bool = False) -> list:
    """Coarse triangles of each terrain chunk (:func:`chunk_order`'s chunks), crack-free.

    Each ``block`` x ``block`` square of cells becomes a fan around its centre
    vertex through its corners, and through every vertex of its sides that lie
    on the chunk's border: the border stays the fine mesh's polyline, so a
    coarse chunk meets fine and coarse neighbours without cracks, and the
    inside has about ``1/block^2`` of the triangles.  Returns, per chunk,
    ``(m, 3)`` uint32 triangles facing +y, or None (chunks not a whole number
    of blocks: drawn fine).  With ``blocks``, each entry is ``(triangles,
    counts)``: the triangles come block after block, row by row (the tiles of
    :func:`tile_order` when ``block`` is its ``tile``), ``counts`` (blocks,)
    triangles each.
    """
    n_cells = R - 1
    per_side = (n_cells + cells - 1) // cells
    h = block // 2
    out = []
    for ci in range(per_side):
        for cj in range(per_side):
            i0, j0 = ci * cells, cj * cells
            ni, nj = min(cells, n_cells - i0), min(cells, n_cells - j0)
            if block < 2 or block % 2 or ni % block or nj % block:
                out.append(None)
                continue
            tris = []
            per_block = []
            for bi in range(ni // block):
                for bj in range(nj // block):
                    a, b = i0 + bi * block, j0 + bj * block  # the block's first vertex (row, column)
                    ring = []  # its boundary, in order around it
                    def side(points, on_border):
                        ring.extend(points if on_border else points[:1])
                    rng = range(block)
                    side([(a, b + k) for k in rng], a == i0)                        # row a, left to right
                    side([(a + k, b + block) for k in rng], b + block == j0 + nj)   # column b+block, down
                    side([(a + block, b + block - k) for k in rng], a + block == i0 + ni)
                    side([(a + block - k, b) for k in rng], b == j0)
                    c = (a + h) * R + (b + h)
                    ids = [r * R + q for r, q in ring]
                    tris += [(c, ids[k], ids[(k + 1) % len(ids)]) for k in range(len(ids))]
                    per_block.append(len(ids))
            t = np.array(tris, np.int64)
            p = np.asarray(vertices, np.float64)
            g = np.cross(p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]])
            flip = g[:, 1] < 0
            t[flip] = t[flip][:, [0, 2, 1]]
            t = t.astype(np.uint32)
            out.append((t, np.array(per_block, np.int64)) if blocks else t)
    return out
