"""The body frame: orientation math and body <-> world transforms, batched.

The body frame has x = left, y = up, z = forward (left = up x forward).  It
is stored as two world-space unit vectors per spider, ``up`` and
``forward``; ``yaw`` is only the heading of ``forward`` about +y.  This is
the one place that turns body-frame points into world points (and back):
every stage, the renderer and the judge go through :func:`body_to_world`.

On the ground (``up_y`` well above 0) ``forward`` is kept in the vertical
plane of the heading, so the heading stays exactly ``yaw`` while the body
pitches; where ``up`` is near horizontal (a wall) ``forward`` is the heading
projected into the body plane and may point up or down the wall.
"""

from __future__ import annotations

from arakne.systems.jit import njit, prange
import numpy as np

from arakne.systems.parallel import ROW, twin

__all__ = [
    "MAX_TURN",
    "angle_between",
    "blend_up",
    "body_to_world",
    "forward_on",
    "group_eigh",
    "level_directions",
    "level_frame",
    "line_normals",
    "orient",
    "plane_normals",
    "rotation",
    "turn_toward",
    "world_to_body",
]

Y = np.array([0.0, 1.0, 0.0])
MAX_TURN = np.radians(3.5)
"""Most the body's up turns in one frame (radians); the rule allows 4 degrees."""
VERTICAL_PLANE_MIN_UP_Y = 0.2
"""Below this ``up_y`` the forward vector is a projection, not a vertical-plane tilt."""


def level_directions(k: int) -> np.ndarray:
    """(k, 3) unit level directions round the vertical, evenly spaced, the first +z ([sin a, 0, cos a])."""
    a = 2.0 * np.pi * np.arange(k) / k
    return np.column_stack([np.sin(a), np.zeros(k), np.cos(a)])


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.maximum(n, 1e-300)


def rotation(up: np.ndarray, forward: np.ndarray) -> np.ndarray:
    """Body->world rotations, columns (left, up, forward).

    Parameters
    ----------
    up, forward : (s, 3) float64
        Unit, orthogonal.

    Returns
    -------
    rot : (s, 3, 3) float64
        ``world = rot @ local`` for a body-frame offset ``local``.
    """
    left = np.empty_like(up)
    left[..., 0] = up[..., 1] * forward[..., 2] - up[..., 2] * forward[..., 1]
    left[..., 1] = up[..., 2] * forward[..., 0] - up[..., 0] * forward[..., 2]
    left[..., 2] = up[..., 0] * forward[..., 1] - up[..., 1] * forward[..., 0]
    return np.stack([left, up, forward], axis=-1)


def body_to_world(pos: np.ndarray, up: np.ndarray, forward: np.ndarray, local: np.ndarray,
                  owner: np.ndarray | None = None) -> np.ndarray:
    """Place body-frame points (x left, y up, z forward) in the world.

    Parameters
    ----------
    pos, up, forward : (s, 3) float64
        Body positions and frames.
    local : (n, 3) float64
        Points in the frame of their body.
    owner : (n,) int, optional
        Row of each point's body; defaults to ``arange(n)`` (then s == n).

    Returns
    -------
    world : (n, 3) float64
    """
    pos, up, forward, local, owner = _frame_args(pos, up, forward, local, owner)
    return _to_world(pos, up, forward, local, owner)


def world_to_body(pos: np.ndarray, up: np.ndarray, forward: np.ndarray, world: np.ndarray,
                  owner: np.ndarray | None = None) -> np.ndarray:
    """Inverse of :func:`body_to_world` (same shapes)."""
    pos, up, forward, world, owner = _frame_args(pos, up, forward, world, owner)
    return _to_body(pos, up, forward, world, owner)


def _frame_args(pos, up, forward, points, owner):
    """Contiguous float64 (s, 3) frames and (n, 3) points, and an owner row per point."""
    f8 = np.float64
    pos, up, forward = (np.ascontiguousarray(v, f8).reshape(-1, 3) for v in (pos, up, forward))
    points = np.asarray(points, f8).reshape(-1, 3)
    if owner is None:
        if len(points) == 1 and len(pos) != 1:  # one offset for every body
            points = np.broadcast_to(points, pos.shape)
        owner = np.arange(len(points), dtype=np.int64)
    return pos, up, forward, np.ascontiguousarray(points), np.ascontiguousarray(owner, np.int64).reshape(-1)


@njit(cache=True, nogil=True)
def _left(up, fwd, o):  # pragma: no cover - compiled
    """left = up x forward of body ``o``."""
    return (up[o, 1] * fwd[o, 2] - up[o, 2] * fwd[o, 1], up[o, 2] * fwd[o, 0] - up[o, 0] * fwd[o, 2],
            up[o, 0] * fwd[o, 1] - up[o, 1] * fwd[o, 0])


@njit(cache=True, nogil=True)
def _to_world(pos, up, fwd, local, owner):  # pragma: no cover - compiled
    out = np.empty_like(local)
    for i in range(local.shape[0]):
        o = owner[i]
        lx, ly, lz = _left(up, fwd, o)
        a, b, c = local[i, 0], local[i, 1], local[i, 2]
        for d, ld in ((0, lx), (1, ly), (2, lz)):
            out[i, d] = pos[o, d] + (ld * a + up[o, d] * b + fwd[o, d] * c)
    return out


@njit(cache=True, nogil=True)
def _to_body(pos, up, fwd, world, owner):  # pragma: no cover - compiled
    out = np.empty_like(world)
    for i in range(world.shape[0]):
        o = owner[i]
        lx, ly, lz = _left(up, fwd, o)
        dx, dy, dz = world[i, 0] - pos[o, 0], world[i, 1] - pos[o, 1], world[i, 2] - pos[o, 2]
        out[i, 0] = lx * dx + ly * dy + lz * dz
        out[i, 1] = up[o, 0] * dx + up[o, 1] * dy + up[o, 2] * dz
        out[i, 2] = fwd[o, 0] * dx + fwd[o, 1] * dy + fwd[o, 2] * dz
    return out


def warmup() -> None:
    """Load (or compile) the frame kernels."""
    z = np.zeros((1, 3))
    body_to_world(z, z + [0.0, 1.0, 0.0], z + [0.0, 0.0, 1.0], z)
    world_to_body(z, z + [0.0, 1.0, 0.0], z + [0.0, 0.0, 1.0], z, np.zeros(1, np.int64))
    group_eigh(np.eye(3), np.ones(3, bool), np.zeros(1, np.int64), np.full(1, 3))
    forward_on(z + [0.0, 1.0, 0.0], np.zeros(1), z + [0.0, 0.0, 1.0])
    orient(z + [0.0, 1.0, 0.0], np.ones(1, bool), np.ones(1), z + [0.0, 1.0, 0.0], np.zeros(1),
           z + [0.0, 0.0, 1.0], 0.1)
    orient(z + [0.0, 1.0, 0.0], np.ones(1, bool), np.ones(1), z + [0.0, 1.0, 0.0], np.zeros(1),
           z + [0.0, 0.0, 1.0], None)
    n = _orient.min_items  # the parallel kernels too
    zn = np.zeros((n, 3))
    group_eigh(np.zeros((3 * n, 3)), np.ones(3 * n, bool), np.arange(0, 3 * n, 3), np.full(n, 3))
    for fraction in (0.1, None):
        orient(zn + [0.0, 1.0, 0.0], np.ones(n, bool), np.ones(n), zn + [0.0, 1.0, 0.0], np.zeros(n),
               zn + [0.0, 0.0, 1.0], fraction)


def level_frame(yaw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(up, forward)`` of level bodies facing ``yaw``: up +y exactly."""
    yaw = np.asarray(yaw, dtype=np.float64)
    up = np.zeros(yaw.shape + (3,))
    up[..., 1] = 1.0
    fwd = np.zeros(yaw.shape + (3,))
    fwd[..., 0], fwd[..., 2] = np.sin(yaw), np.cos(yaw)
    return up, fwd


def forward_on(up: np.ndarray, yaw: np.ndarray, previous: np.ndarray | None = None) -> np.ndarray:
    """Unit forward vectors orthogonal to ``up`` that keep the heading ``yaw``.

    Where ``up_y >= VERTICAL_PLANE_MIN_UP_Y`` forward is ``h + a*y``
    normalised, ``h = (sin yaw, 0, cos yaw)`` and ``a`` chosen so it is
    orthogonal to ``up``: the heading of forward about +y is exactly ``yaw``
    (and for ``up == +y`` forward is exactly ``h``).  Elsewhere (walls) it is
    ``previous`` (or ``h``) projected into the plane orthogonal to ``up``.

    Parameters
    ----------
    up : (s, 3) float64, unit
    yaw : (s,) float64
    previous : (s, 3) float64, optional

    Returns
    -------
    forward : (s, 3) float64
    """
    up = np.ascontiguousarray(up, dtype=np.float64)
    yaw = np.ascontiguousarray(yaw, dtype=np.float64)
    out = np.empty_like(up)
    has_previous = previous is not None
    previous = np.ascontiguousarray(previous, dtype=np.float64) if has_previous else up
    if len(up):
        _forward_on(up, yaw, previous, has_previous, out)
    return out


def _forward_on_numpy(up, yaw, previous, has_previous, out) -> None:
    """:func:`_forward_on` in numpy (the kernel's stand-in while kernels run as Python)."""
    h = np.zeros_like(up)
    h[:, 0], h[:, 2] = np.sin(yaw), np.cos(yaw)
    uy = up[:, 1]
    steep = uy < VERTICAL_PLANE_MIN_UP_Y
    a = -np.sum(h * up, axis=1) / np.where(steep, 1.0, uy)
    fwd = h.copy()
    fwd[:, 1] = np.where(steep, 0.0, a)
    if steep.any():
        base = previous[steep] if has_previous else h[steep]
        proj = base - np.sum(base * up[steep], axis=1, keepdims=True) * up[steep]
        fwd[steep] = proj
    out[:] = _unit(fwd)


@njit(cache=True, nogil=True, python=_forward_on_numpy)
def _forward_on(up, yaw, previous, has_previous, out):
    """:func:`forward_on` into ``out`` (s, 3), row by row, with numpy's operations in numpy's order."""
    for i in range(up.shape[0]):
        ux, uy, uz = up[i, 0], up[i, 1], up[i, 2]
        hx, hz = np.sin(yaw[i]), np.cos(yaw[i])
        if uy < VERTICAL_PLANE_MIN_UP_Y:
            if has_previous:
                bx, by, bz = previous[i, 0], previous[i, 1], previous[i, 2]
            else:
                bx, by, bz = hx, 0.0, hz
            dot = (bx * ux + by * uy) + bz * uz
            fx, fy, fz = bx - dot * ux, by - dot * uy, bz - dot * uz
        else:
            fx, fy, fz = hx, -((hx * ux + 0.0 * uy) + hz * uz) / uy, hz
        fn = max(np.sqrt((fx * fx + fy * fy) + fz * fz), 1e-300)
        out[i, 0], out[i, 1], out[i, 2] = fx / fn, fy / fn, fz / fn


forward_on_rows = _forward_on
"""The kernel of :func:`forward_on` (``up``, ``yaw``, ``previous``, ``has_previous``, ``out``), for fused kernels."""


def plane_normals(points: np.ndarray, use: np.ndarray, start: np.ndarray, count: np.ndarray,
                  reference: np.ndarray, min_points: int = 3,
                  min_spread: float = 0.02) -> tuple[np.ndarray, np.ndarray]:
    """Normals of the least-squares planes through groups of points.

    The normal is the eigenvector of the smallest eigenvalue of each group's
    covariance, turned to the side of ``reference``.  A group is usable with
    at least ``min_points`` used points that are not on a line (second
    eigenvalue at least ``min_spread`` times the largest).

    Parameters
    ----------
    points : (n, 3) float64
    use : (n,) bool
        Points that take part (planted feet).
    start, count : (s,) int
        Group g is rows ``start[g] : start[g] + count[g]`` (contiguous).
    reference : (s, 3) float64
        Side the normal points to (the current up).

    Returns
    -------
    normals : (s, 3) float64
        Unit; ``reference`` where unusable.
    ok : (s,) bool
    """
    m, vals, vecs = group_eigh(points, use, start, count)  # ascending
    normal = vecs[:, :, 0]
    flip = np.sum(normal * reference, axis=1) < 0.0
    normal[flip] *= -1.0
    ok = (m >= min_points) & (vals[:, 1] > min_spread * np.maximum(vals[:, 2], 1e-300))
    ok &= vals[:, 2] > 1e-12
    return np.where(ok[:, None], normal, reference), ok


def line_normals(points: np.ndarray, use: np.ndarray, start: np.ndarray, count: np.ndarray,
                 ground: np.ndarray, reference: np.ndarray,
                 min_length: float = 0.1) -> tuple[np.ndarray, np.ndarray]:
    """Up for groups with too few feet for a plane: the ground normal made orthogonal to the feet's line.

    For two (or more, nearly collinear) feet the plane through them is only
    fixed up to a turn about their line; the one closest to the mean surface
    normal under them is taken.

    Parameters
    ----------
    points : (n, 3) float64
    use : (n,) bool
    start, count : (s,) int
    ground : (n, 3) float64
        Surface normal under each point.
    reference : (s, 3) float64
        Used where a group has fewer than 2 used points spread ``min_length`` apart.

    Returns
    -------
    normals : (s, 3) float64
    ok : (s,) bool
    """
    w = use.astype(np.float64)
    g = _unit(np.add.reduceat(ground * w[:, None], start))
    m, vals, vecs = group_eigh(points, use, start, count)
    line = vecs[:, :, 2]
    n = g - np.sum(g * line, axis=1, keepdims=True) * line
    nn = np.linalg.norm(n, axis=1)
    ok = (m >= 2) & (vals[:, 2] > (0.5 * min_length) ** 2) & (nn > 0.1)
    n = n / np.maximum(nn, 1e-300)[:, None]
    flip = np.sum(n * reference, axis=1) < 0.0
    n[flip] *= -1.0
    return np.where(ok[:, None], n, reference), ok


def group_eigh(points: np.ndarray, use: np.ndarray, start: np.ndarray,
               count: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eigen-decomposition of each group's scatter matrix (the used points about their mean).

    One pass per group and a cyclic Jacobi solve of the 3x3 matrix, instead
    of a batched LAPACK call on (s, 3, 3) temporaries: the tilt reads this
    every frame for every spider.

    Parameters
    ----------
    points : (n, 3) float64
    use : (n,) bool
    start, count : (s,) int
        Group g is rows ``start[g] : start[g] + count[g]``.

    Returns
    -------
    m : (s,) float64
        Used points in each group.
    vals : (s, 3) float64
        Eigenvalues, ascending.
    vecs : (s, 3, 3) float64
        Unit eigenvectors in the columns, in the order of ``vals``.
    """
    return _group_eigh(len(start), np.ascontiguousarray(points, np.float64).reshape(-1, 3),
                       np.ascontiguousarray(use, np.bool_).reshape(-1),
                       np.ascontiguousarray(start, np.int64).reshape(-1),
                       np.ascontiguousarray(count, np.int64).reshape(-1))


#: bodies per block of the parallel frame kernels
BODY_BLOCK = 256


@twin(cost=ROW)
def _group_eigh(points, use, start, count):  # pragma: no cover - compiled
    s = start.shape[0]
    m_out = np.zeros(s)
    vals_out = np.zeros((s, 3))
    vecs_out = np.zeros((s, 3, 3))
    for b in prange((s + BODY_BLOCK - 1) // BODY_BLOCK):
        _eigh_range(b * BODY_BLOCK, min(s, (b + 1) * BODY_BLOCK), points, use, start, count, m_out, vals_out,
                    vecs_out)
    return m_out, vals_out, vecs_out


@njit(cache=True, nogil=True)
def _eigh_range(lo_g, hi_g, points, use, start, count, m_out, vals_out, vecs_out):  # pragma: no cover
    """Groups ``lo_g .. hi_g-1`` of :func:`group_eigh` (cyclic Jacobi on each 3x3 scatter matrix)."""
    a = np.empty((3, 3))
    v = np.empty((3, 3))
    for g in range(lo_g, hi_g):
        lo, hi = start[g], start[g] + count[g]
        m = 0.0
        cx = cy = cz = 0.0
        for i in range(lo, hi):
            if use[i]:
                m += 1.0
                cx += points[i, 0]
                cy += points[i, 1]
                cz += points[i, 2]
        k = max(m, 1.0)
        cx, cy, cz = cx / k, cy / k, cz / k
        a[:, :] = 0.0
        for i in range(lo, hi):
            if use[i]:
                d0, d1, d2 = points[i, 0] - cx, points[i, 1] - cy, points[i, 2] - cz
                a[0, 0] += d0 * d0
                a[0, 1] += d0 * d1
                a[0, 2] += d0 * d2
                a[1, 1] += d1 * d1
                a[1, 2] += d1 * d2
                a[2, 2] += d2 * d2
        a[1, 0], a[2, 0], a[2, 1] = a[0, 1], a[0, 2], a[1, 2]
        v[:, :] = 0.0
        v[0, 0] = v[1, 1] = v[2, 2] = 1.0
        scale = abs(a[0, 0]) + abs(a[1, 1]) + abs(a[2, 2])
        for _sweep in range(32):
            off = a[0, 1] * a[0, 1] + a[0, 2] * a[0, 2] + a[1, 2] * a[1, 2]
            if off <= 1e-36 * scale * scale or off == 0.0:
                break
            for pair in range(3):
                p = 0 if pair < 2 else 1
                q = 1 if pair == 0 else 2
                apq = a[p, q]
                if apq == 0.0:
                    continue
                theta = (a[q, q] - a[p, p]) / (2.0 * apq)
                t = 1.0 / (abs(theta) + np.sqrt(theta * theta + 1.0))
                if theta < 0.0:
                    t = -t
                c = 1.0 / np.sqrt(t * t + 1.0)
                sn = t * c
                a[p, p] -= t * apq
                a[q, q] += t * apq
                a[p, q] = 0.0
                a[q, p] = 0.0
                r = 3 - p - q
                arp, arq = a[r, p], a[r, q]
                a[r, p] = a[p, r] = c * arp - sn * arq
                a[r, q] = a[q, r] = sn * arp + c * arq
                for j in range(3):
                    vjp, vjq = v[j, p], v[j, q]
                    v[j, p] = c * vjp - sn * vjq
                    v[j, q] = sn * vjp + c * vjq
        e0, e1, e2 = 0, 1, 2  # sort the diagonal ascending (stable)
        if a[e1, e1] < a[e0, e0]:
            e0, e1 = e1, e0
        if a[e2, e2] < a[e1, e1]:
            e1, e2 = e2, e1
            if a[e1, e1] < a[e0, e0]:
                e0, e1 = e1, e0
        m_out[g] = m
        for col in range(3):
            e = e0 if col == 0 else (e1 if col == 1 else e2)
            vals_out[g, col] = a[e, e]
            for j in range(3):
                vecs_out[g, j, col] = v[j, e]


def angle_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(s,) angles between unit vectors (radians), robust near 0 and pi."""
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=1), np.sum(a * b, axis=1))


def _rotate_toward(a: np.ndarray, b: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rotate unit ``a`` toward unit ``b`` by ``angle`` (in their common plane)."""
    full = angle_between(a, b)
    perp = b - np.sum(a * b, axis=1, keepdims=True) * a
    pn = np.linalg.norm(perp, axis=1, keepdims=True)
    ok = (pn[:, 0] > 1e-12) & (full > 0.0)
    perp = perp / np.maximum(pn, 1e-300)
    ang = np.minimum(angle, full)[:, None]
    out = np.cos(ang) * a + np.sin(ang) * perp
    return np.where(ok[:, None], _unit(out), a)


def blend_up(target: np.ndarray, tilt: np.ndarray) -> np.ndarray:
    """Up that turns from +y toward ``target`` by ``tilt`` of the angle (0: +y exactly)."""
    ys = np.broadcast_to(Y, target.shape)
    out = _rotate_toward(np.ascontiguousarray(ys), target, tilt * angle_between(ys, target))
    out[tilt <= 0.0] = Y
    return out


def turn_toward(up: np.ndarray, target: np.ndarray, fraction: np.ndarray,
                max_angle: float = MAX_TURN) -> np.ndarray:
    """Smooth ``up`` toward ``target``: a ``fraction`` of the angle, at most ``max_angle``.

    Parameters
    ----------
    up, target : (s, 3) float64, unit
    fraction : (s,) or () float64, 0..1

    Returns
    -------
    up : (s, 3) float64, unit
    """
    full = angle_between(up, target)
    return _rotate_toward(up, target, np.minimum(full * fraction, max_angle))


@njit(cache=True, nogil=True)
def _rotate3(ax, ay, az, bx, by, bz, angle):
    """_rotate_toward for one pair of unit vectors (see there)."""
    cx, cy, cz = ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx
    dot = ax * bx + ay * by + az * bz
    full = np.arctan2(np.sqrt(cx * cx + cy * cy + cz * cz), dot)
    px, py, pz = bx - dot * ax, by - dot * ay, bz - dot * az
    pn = np.sqrt(px * px + py * py + pz * pz)
    if not (pn > 1e-12 and full > 0.0):
        return ax, ay, az
    d = max(pn, 1e-300)
    ang = min(angle, full)
    c, sn = np.cos(ang), np.sin(ang)
    ox, oy, oz = c * ax + sn * px / d, c * ay + sn * py / d, c * az + sn * pz / d
    on = max(np.sqrt(ox * ox + oy * oy + oz * oz), 1e-300)
    return ox / on, oy / on, oz / on


@njit(cache=True, nogil=True)
def _angle3(ax, ay, az, bx, by, bz):
    cx, cy, cz = ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx
    return np.arctan2(np.sqrt(cx * cx + cy * cy + cz * cz), ax * bx + ay * by + az * bz)


@twin(cost=ROW)
def _orient(normal, ok, tilt, up, yaw, forward, fraction, max_angle, snap, up_out, fwd_out):
    n = up.shape[0]
    for b in prange((n + BODY_BLOCK - 1) // BODY_BLOCK):
        _orient_range(b * BODY_BLOCK, min(n, (b + 1) * BODY_BLOCK), normal, ok, tilt, up, yaw, forward, fraction,
                      max_angle, snap, up_out, fwd_out)


@njit(cache=True, nogil=True)
def _orient_range(lo, hi, normal, ok, tilt, up, yaw, forward, fraction, max_angle, snap, up_out, fwd_out):
    for i in range(lo, hi):
        ux, uy, uz = up[i, 0], up[i, 1], up[i, 2]
        if ok[i]:  # blend_up: from +y toward the normal by tilt of the angle
            nx, ny, nz = normal[i, 0], normal[i, 1], normal[i, 2]
            if tilt[i] <= 0.0:
                gx, gy, gz = 0.0, 1.0, 0.0
            else:
                gx, gy, gz = _rotate3(0.0, 1.0, 0.0, nx, ny, nz, tilt[i] * _angle3(0.0, 1.0, 0.0, nx, ny, nz))
        else:
            gx, gy, gz = ux, uy, uz
        if snap:
            vx, vy, vz = gx, gy, gz
        else:  # turn_toward
            full = _angle3(ux, uy, uz, gx, gy, gz)
            vx, vy, vz = _rotate3(ux, uy, uz, gx, gy, gz, min(full * fraction, max_angle))
        if tilt[i] <= 0.0:
            vx, vy, vz = 0.0, 1.0, 0.0
        up_out[i, 0], up_out[i, 1], up_out[i, 2] = vx, vy, vz
        # forward_on
        hx, hz = np.sin(yaw[i]), np.cos(yaw[i])
        if vy < VERTICAL_PLANE_MIN_UP_Y:
            bx, by, bz = forward[i, 0], forward[i, 1], forward[i, 2]
            dot = bx * vx + by * vy + bz * vz
            fx, fy, fz = bx - dot * vx, by - dot * vy, bz - dot * vz
        else:
            fx, fy, fz = hx, -(hx * vx + hz * vz) / vy, hz
        fn = max(np.sqrt(fx * fx + fy * fy + fz * fz), 1e-300)
        fwd_out[i, 0], fwd_out[i, 1], fwd_out[i, 2] = fx / fn, fy / fn, fz / fn


eigh_range = _eigh_range
"""Groups ``lo .. hi-1`` of :func:`group_eigh` into given outputs (for other modules' kernels)."""
orient_range = _orient_range
"""Bodies ``lo .. hi-1`` of :func:`orient` into given outputs (for other modules' kernels)."""


def orient(normal, ok, tilt, up, yaw, forward, fraction, max_angle=MAX_TURN):
    """One frame's new body frame: :func:`blend_up`, :func:`turn_toward` and :func:`forward_on` fused.

    Parameters
    ----------
    normal : (s, 3) float64, unit, the feet planes' normals
    ok : (s,) bool, where ``normal`` is known (elsewhere up stays)
    tilt : (s,) float64, 0..1 (0: +y exactly)
    up, forward : (s, 3) float64, unit, the current frame
    yaw : (s,) float64
    fraction : float or None, share of the angle turned this frame (None: snap to the goal, no cap)

    Returns
    -------
    up, forward : (s, 3) float64
    """
    up_out = np.empty_like(up)
    fwd_out = np.empty_like(up)
    _orient(len(up), np.ascontiguousarray(normal, dtype=np.float64), np.ascontiguousarray(ok, dtype=np.bool_),
            np.ascontiguousarray(tilt, dtype=np.float64), np.ascontiguousarray(up, dtype=np.float64),
            np.ascontiguousarray(yaw, dtype=np.float64), np.ascontiguousarray(forward, dtype=np.float64),
            0.0 if fraction is None else float(fraction), float(max_angle), fraction is None, up_out, fwd_out)
    return up_out, fwd_out
