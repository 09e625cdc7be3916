"""Surface-walking kernels: footholds, body clearance and headings on any face.

Pure batched numpy over every leg (or body) of every climbing spider; the
rays and distances come from :mod:`systems.solids` (exact on every shape and
the heightfield).  Used by the stages only for spiders with ``mover.climb``.

Footholds are found the way wall-walking spiders probe, in this order:

1. **corner ray** from the leg root to the point over the rest target: if
   a solid cuts it, the foot goes where it enters that face (a concave
   corner: floor to wall, wall to ceiling);
2. **down ray** along the body's down from over the rest target;
3. **bent ray** round a convex edge: on from the end of the down ray back
   toward the body, then up again (a U round the rim of a wall or a slab);
4. **nearest surface point** of the rest target, when every ray passes by
   (a rest point out past a rim met at a slant, or past a box's corner):
   the foot stays on the solid it walks round instead of being left behind.
"""

from __future__ import annotations

import numpy as np


from arakne.systems.ground_service import derived, ground

__all__ = ["footholds", "box_surface_samples", "body_clearance", "solid_corners", "push_out",
           "face_heading", "transport", "rotate_in_plane", "probe_normal"]

Y = np.array([0.0, 1.0, 0.0])
VIEW_SLACK = 0.05
"""A foothold is seen from its root when the ray there is cut no earlier than this (m) before it."""
CORNER_MIN_T = 0.05
"""A corner ray cut closer than this (m) to its root is the root grazing a face: ignored."""


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.maximum(n, 1e-300)


def _segment(origins, dirs, length, terrain, obstacles):
    """Rays along unit ``dirs`` up to ``length``: (points, normals, hit)."""
    t, n, h = ground(terrain, obstacles).rays(origins, dirs, length)
    p = origins + dirs * np.where(h, t, 0.0)[:, None]
    return p, n, h


def footholds(roots, rest, up, inward, rise, depth, across, terrain, obstacles):
    """Where each foot can stand on any face near its rest point.

    Parameters
    ----------
    roots, rest : (n, 3) float64
        Leg roots and rest targets in the world.
    up : (n, 3) float64
        Body up of each leg's spider (unit).
    inward : (n, 3) float64
        Unit direction in the body plane from the rest target toward the
        body (the bent ray's second leg).
    rise : (n,) float64
        Height over the rest target the down ray starts from.
    depth : (n,) float64
        How far under the rest target the down ray looks (and the bent ray
        dips before turning).
    across : (n,) float64
        Length of the bent ray's leg back toward the body.
    terrain : components.Terrain
    obstacles : components.Obstacles

    Returns
    -------
    points : (n, 3) float64
    normals : (n, 3) float64
        Outward unit normal of the face under each foothold.
    hit : (n,) bool
        False where every ray missed (keep the old target).
    """
    n = len(roots)
    points = rest.copy()
    normals = np.zeros((n, 3))
    hit = np.zeros(n, bool)
    if n == 0:
        return points, normals, hit
    over = rest + up * rise[:, None]
    # 1. corner: root -> over the rest point
    way = over - roots
    dist = np.linalg.norm(way, axis=1)
    t, nrm, h = ground(terrain, obstacles).rays(roots, way, dist)
    corner = h & (t > CORNER_MIN_T)
    points[corner] = roots[corner] + _unit(way[corner]) * t[corner, None]
    normals[corner] = nrm[corner]
    hit |= corner
    # an origin inside a solid (a root grazing it) starts the down ray from the root's side
    start = np.where((h & ~corner)[:, None], roots, over)
    # 2. down along -up
    rows = np.flatnonzero(~hit)
    if rows.size:
        p, nn, hh = _segment(start[rows], -up[rows], (rise + depth)[rows], terrain, obstacles)
        points[rows[hh]], normals[rows[hh]] = p[hh], nn[hh]
        hit[rows[hh]] = True
    # 3. bent round a convex edge: back toward the body, then up
    rows = np.flatnonzero(~hit)
    if rows.size:
        a = start[rows] - up[rows] * (rise + depth)[rows, None]
        p, nn, hh = _segment(a, inward[rows], across[rows], terrain, obstacles)
        points[rows[hh]], normals[rows[hh]] = p[hh], nn[hh]
        hit[rows[hh]] = True
        rest_rows = ~hh
        if rest_rows.any():
            r2 = rows[rest_rows]
            b = a[rest_rows] + inward[r2] * across[r2, None]
            p, nn, hh = _segment(b, up[r2], 2.0 * (rise + depth)[r2], terrain, obstacles)
            points[r2[hh]], normals[r2[hh]] = p[hh], nn[hh]
            hit[r2[hh]] = True
    # 4. the nearest surface point (a rest point out past a rim or a corner, every ray over it)
    rows = np.flatnonzero(~hit)
    if rows.size:
        d, nn = ground(terrain, obstacles).distance(rest[rows], with_normal=True)
        near = d < (rise + depth)[rows]
        r = rows[near]
        points[r] = rest[r] - nn[near] * d[near, None]
        normals[r] = nn[near]
        hit[r] = True
    # a foothold the leg cannot see from its root (round an edge) moves to where the view is cut
    rows = np.flatnonzero(hit)
    if rows.size:
        way = points[rows] - roots[rows]
        dist = np.linalg.norm(way, axis=1)
        t, nrm, h = ground(terrain, obstacles).rays(roots[rows], way, dist)
        cut = h & (t < dist - VIEW_SLACK) & (t > CORNER_MIN_T)
        r = rows[cut]
        points[r] = roots[r] + way[cut] * (t[cut] / dist[cut])[:, None]
        normals[r] = nrm[cut]
    return points, normals, hit


def box_surface_samples(spacing: float, size_max: np.ndarray) -> tuple[np.ndarray, float]:
    """Points on the surface of the cube [-1, 1]^3, a grid per face.

    Scaled by a body's half size the grid spacing is at most ``spacing`` for a
    box as large as ``size_max`` (the largest body).

    Returns
    -------
    samples : (m, 3) float64
    radius : float
        Every point of such a box's surface lies within this distance (m)
        of a sample (half the diagonal of a grid cell).
    """
    counts = [max(2, int(np.ceil(float(s) / spacing)) + 1) for s in size_max]
    g = [np.linspace(-1.0, 1.0, c) for c in counts]
    cells = sorted(float(s) / (c - 1) for s, c in zip(size_max, counts))
    out = []
    for axis in range(3):
        o1, o2 = [i for i in range(3) if i != axis]
        u, v = np.meshgrid(g[o1], g[o2], indexing="ij")
        for sign in (-1.0, 1.0):
            p = np.zeros((u.size, 3))
            p[:, axis] = sign
            p[:, o1], p[:, o2] = u.ravel(), v.ravel()
            out.append(p)
    return np.unique(np.concatenate(out), axis=0), 0.5 * float(np.hypot(cells[-1], cells[-2]))


def _least_distance(pos, up, forward, half, unit_samples, terrain, obstacles):
    return ground(terrain, obstacles).least_distance(pos, up, forward, half, unit_samples)


def body_clearance(pos, up, forward, half, coarse, fine, margin, terrain, obstacles):
    """Least signed distance of each body box's surface to the solids, and the normal there.

    A coarse grid first: where every coarse sample is further than its cell's
    radius plus ``margin`` from the solids the whole box is (the distance is
    1-Lipschitz), and that bound is returned; the other boxes are tested on
    the fine grid and against the corners of the boxes and ramps (exactly:
    a corner can poke in between fine samples).

    Parameters
    ----------
    pos, up, forward : (s, 3) float64
    half : (s, 3) float64
        Half sizes [width, thickness, length] / 2 (body frame x, y, z).
    coarse, fine : ((m, 3) float64, float)
        From :func:`box_surface_samples`.
    margin : float

    Returns
    -------
    clearance : (s,) float64
        Negative when a sample is inside a solid; a lower bound >= ``margin``
        for the boxes cleared by the coarse grid.
    normal : (s, 3) float64
        Outward normal of the solid nearest the worst sample.
    """
    d, nrm = _least_distance(pos, up, forward, half, coarse[0], terrain, obstacles)
    d = d - coarse[1]
    rows = np.flatnonzero(d < margin)
    if rows.size:
        d[rows], nrm[rows] = _least_distance(pos[rows], up[rows], forward[rows], half[rows], fine[0],
                                             terrain, obstacles)
        dc, nc = _corner_distance(pos[rows], up[rows], forward[rows], half[rows], margin, obstacles)
        worse = dc < d[rows]
        d[rows[worse]], nrm[rows[worse]] = dc[worse], nc[worse]
    return d, nrm


def solid_corners(obstacles) -> np.ndarray:
    """(v, 3) the corners of every box and ramp: the points that poke deepest between samples."""
    out = [np.zeros((0, 3))]
    for name, local in (("boxes", _BOX_CORNERS), ("ramps", _RAMP_CORNERS)):
        a = getattr(obstacles, name, None)
        if a is None or len(a) == 0:
            continue
        a = np.asarray(a, dtype=np.float64)
        lp = local[None, :, :] * np.abs(a[:, None, 3:6])
        c, s = np.cos(a[:, 6])[:, None], np.sin(a[:, 6])[:, None]
        w = np.empty_like(lp)
        w[..., 0] = a[:, None, 0] + c * lp[..., 0] + s * lp[..., 2]
        w[..., 1] = a[:, None, 1] + lp[..., 1]
        w[..., 2] = a[:, None, 2] - s * lp[..., 0] + c * lp[..., 2]
        out.append(w.reshape(-1, 3))
    return np.concatenate(out)


_BOX_CORNERS = np.array([[x, y, z] for x in (-1.0, 1.0) for y in (-1.0, 1.0) for z in (-1.0, 1.0)])
_RAMP_CORNERS = np.array([[x, -1.0, z] for x in (-1.0, 1.0) for z in (-1.0, 1.0)]
                         + [[x, 1.0, 1.0] for x in (-1.0, 1.0)])


CORNERS_NEAR = 16
"""Most solid corners tested against one body box (the nearest ones, within its reach)."""


def _build_corner_tree(obstacles):
    corners = solid_corners(obstacles)
    from scipy.spatial import cKDTree  # only for climbing: kept off the start-up path

    return corners, (cKDTree(corners) if len(corners) else None)


def _corner_tree(obstacles):
    """(corners, k-d tree over them) of ``obstacles``, built once per obstacle version (the ground service)."""
    return derived(obstacles, "corner_tree", _build_corner_tree)


def _corner_distance(pos, up, forward, half, margin, obstacles):
    """Least signed distance of the solids' corners to each body box, and the way out (as a normal).

    A corner of a box or ramp can poke between the body's surface samples
    (up to a few cm on the fine grid); tested exactly here, for the corners
    near each box (a k-d tree query).  ``inf`` where no corner is near.
    """
    s = len(pos)
    d, nrm = np.full(s, np.inf), np.zeros((s, 3))
    corners, tree = _corner_tree(obstacles)
    if tree is None or s == 0:
        return d, nrm
    reach = np.linalg.norm(half, axis=1).max() + margin
    k = min(CORNERS_NEAR, len(corners))
    _, idx = tree.query(pos, k=k, distance_upper_bound=reach)
    idx = np.asarray(idx).reshape(s, k)
    near = idx < len(corners)
    if not near.any():
        return d, nrm
    pts = corners[np.where(near, idx, 0)]  # (s, k, 3)
    left = np.cross(up, forward)
    rel = pts - pos[:, None, :]
    local = np.stack([np.sum(rel * left[:, None], -1), np.sum(rel * up[:, None], -1),
                      np.sum(rel * forward[:, None], -1)], axis=-1)
    q = np.abs(local) - half[:, None, :]
    outside = np.linalg.norm(np.maximum(q, 0.0), axis=-1)
    sd = np.where(near, outside + np.minimum(q.max(axis=-1), 0.0), np.inf)
    worst = np.argmin(sd, axis=1)
    r = np.arange(len(pos))
    qw, lw = q[r, worst], local[r, worst]
    grad = np.where((outside[r, worst] > 1e-12)[:, None], np.maximum(qw, 0.0), 0.0)
    inside = outside[r, worst] <= 1e-12
    k = np.argmax(qw, axis=1)
    grad[inside, k[inside]] = 1.0
    grad *= np.sign(lw)
    g = grad[:, 0:1] * left + grad[:, 1:2] * up + grad[:, 2:3] * forward
    # the body moves away from the corner: against the box's outward normal there
    return sd[r, worst], np.where(np.isfinite(sd[r, worst])[:, None], -_unit(g), 0.0)


def push_out(points, margin, terrain, obstacles):
    """Move points that are closer than ``margin`` to (or inside) a solid out along its normal.

    Returns
    -------
    points : (n, 3) float64
    """
    if len(points) == 0:
        return points
    d, nrm = ground(terrain, obstacles).distance(points, with_normal=True)
    low = d < margin
    out = points.copy()
    out[low] += nrm[low] * (margin - d[low])[:, None]
    return out


def face_heading(pos, up, forward, target, keep):
    """Unit direction in the body plane that leads over the faces toward ``target`` [x, z].

    The way to the target seen in the face's plane, plus the face's own
    uphill when the target lies behind the face (into the solid: climb) or
    its downhill when it lies in front of it (the far side: go down).
    Where ``keep`` is set (upside down near the target's x, z) forward is
    kept, so the spider walks on to the rim instead of stopping under it.

    Parameters
    ----------
    pos, up, forward : (s, 3) float64
    target : (s, 2) float64
    keep : (s,) bool

    Returns
    -------
    heading : (s, 3) float64
    """
    d = np.zeros_like(pos)
    d[:, 0] = target[:, 0] - pos[:, 0]
    d[:, 2] = target[:, 1] - pos[:, 2]
    d = _unit(d)
    into = np.sum(d * up, axis=1)
    dp = d - into[:, None] * up
    yp = Y[None, :] - up[:, 1:2] * up
    h = dp - into[:, None] * yp
    hn = np.linalg.norm(h, axis=1)
    out = np.where((hn > 1e-6)[:, None], h / np.maximum(hn, 1e-300)[:, None], forward)
    out[keep] = forward[keep]
    return out


def transport(forward, up):
    """Forward made orthogonal to a (slightly turned) up, kept unit: (s, 3)."""
    f = forward - np.sum(forward * up, axis=1, keepdims=True) * up
    bad = np.linalg.norm(f, axis=1) < 1e-9
    if bad.any():  # forward along up: any direction in the plane
        alt = np.cross(up[bad], np.array([1.0, 0.0, 0.0]))
        alt2 = np.cross(up[bad], np.array([0.0, 0.0, 1.0]))
        f[bad] = np.where((np.linalg.norm(alt, axis=1) > 1e-6)[:, None], alt, alt2)
    return _unit(f)


def rotate_in_plane(forward, goal, up, max_angle):
    """Turn ``forward`` about ``up`` toward ``goal`` by at most ``max_angle`` (s,) radians.

    Returns
    -------
    forward : (s, 3) float64
    err : (s,) float64
        The angle left between the new forward and ``goal``.
    """
    left = np.cross(up, forward)
    ang = np.arctan2(np.sum(goal * left, axis=1), np.sum(goal * forward, axis=1))
    turn = np.clip(ang, -max_angle, max_angle)
    out = _unit(np.cos(turn)[:, None] * forward + np.sin(turn)[:, None] * left)
    return out, np.abs(ang - turn)


def probe_normal(origins, dirs, length, terrain, obstacles):
    """A probe ray per body: (t, normal, hit), ``t`` inf on a miss."""
    return ground(terrain, obstacles).rays(origins, dirs, length)
