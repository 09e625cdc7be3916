"""The scalar FABRIK passes, one chain at a time (the kernels of :func:`systems.fabrik.solve`).

``systems.fabrik`` describes the algorithm; :func:`solve_range` solves a range
of chains and :data:`solve_chains` runs it in blocks of :data:`BLOCK`, serial or
parallel.  The vectorised solve of ``systems.fabrik_lanes`` falls back on
:func:`solve_range` for the rare chains it does not solve itself, so the two
give the same bits.
"""

from __future__ import annotations

import math

import numpy as np
from arakne.systems.jit import njit, prange

from arakne.systems.parallel import CHAIN, twin
from arakne.systems.tolerances import COLLINEAR_RTOL, EPS

# ---------------------------------------------------------------------------
# numba helpers (scalar, per chain)
# ---------------------------------------------------------------------------

@njit(cache=True, nogil=True)
def _perp_unit(ux, uy, uz, bx, by, bz, use_b):
    """Unit vector perpendicular to the unit vector u.

    Taken from b's component orthogonal to u when ``use_b`` and that component
    is not vanishing, else from +y, else +z, else +x (deterministic).
    """
    for attempt in range(4):
        if attempt == 0:
            if not use_b:
                continue
            cx, cy, cz = bx, by, bz
        elif attempt == 1:
            cx, cy, cz = 0.0, 1.0, 0.0
        elif attempt == 2:
            cx, cy, cz = 0.0, 0.0, 1.0
        else:
            cx, cy, cz = 1.0, 0.0, 0.0
        cn = math.sqrt(cx * cx + cy * cy + cz * cz)
        if cn <= 0.0:
            continue
        cx /= cn
        cy /= cn
        cz /= cn
        d = cx * ux + cy * uy + cz * uz
        px = cx - d * ux
        py = cy - d * uy
        pz = cz - d * uz
        pn = math.sqrt(px * px + py * py + pz * pz)
        if pn > 1e-6:
            return px / pn, py / pn, pz / pn
    return 0.0, 1.0, 0.0  # unreachable: +x, +z cannot both be parallel to u


@njit(cache=True, nogil=True)
def _fallback_dir(c, out, poles, has_pole, tiny):
    """Last-resort direction for one chain: toward the pole, else +y."""
    if has_pole:
        gx = poles[c, 0] - out[c, 0, 0]
        gy = poles[c, 1] - out[c, 0, 1]
        gz = poles[c, 2] - out[c, 0, 2]
        gn = math.sqrt(gx * gx + gy * gy + gz * gz)
        if gn > tiny:
            return gx / gn, gy / gn, gz / gn
    return 0.0, 1.0, 0.0


@njit(cache=True, nogil=True)
def is_degenerate(c, out, m, tx, ty, tz, dist, lin):
    """True when FABRIK could not bend the warm start (all on one line)."""
    rx = out[c, 0, 0]
    ry = out[c, 0, 1]
    rz = out[c, 0, 2]
    lin2 = lin * lin
    have_axis = False
    ux = 0.0
    uy = 0.0
    uz = 0.0
    if dist > lin:
        ux = (tx - rx) / dist
        uy = (ty - ry) / dist
        uz = (tz - rz) / dist
        have_axis = True
    n_inner_off_root = 0
    for i in range(1, m):
        wx = out[c, i, 0] - rx
        wy = out[c, i, 1] - ry
        wz = out[c, i, 2] - rz
        w2 = wx * wx + wy * wy + wz * wz
        if w2 <= lin2:
            continue
        n_inner_off_root += 1
        if not have_axis:
            wn = math.sqrt(w2)
            ux = wx / wn
            uy = wy / wn
            uz = wz / wn
            have_axis = True
            continue
        d = wx * ux + wy * uy + wz * uz
        px = wx - d * ux
        py = wy - d * uy
        pz = wz - d * uz
        if px * px + py * py + pz * pz > lin2:
            return False
    if dist > lin:
        return True
    # Target on the root: a two-bone chain is always on one line; only re-seed
    # it when it is collapsed on the root.
    if m == 2:
        return n_inner_off_root == 0
    return True


@njit(cache=True, nogil=True)
def _reseed(c, out, lengths, m, full, tx, ty, tz, dist, poles, has_pole, tiny):
    """Replace a degenerate warm start by a pose bent toward the pole / +y."""
    rx = out[c, 0, 0]
    ry = out[c, 0, 1]
    rz = out[c, 0, 2]
    if has_pole:
        bx = poles[c, 0] - rx
        by = poles[c, 1] - ry
        bz = poles[c, 2] - rz
    else:
        bx = 0.0
        by = 1.0
        bz = 0.0
    wiggle = 0.0
    if dist > COLLINEAR_RTOL * full:
        ux = (tx - rx) / dist
        uy = (ty - ry) / dist
        uz = (tz - rz) / dist
        px, py, pz = _perp_unit(ux, uy, uz, bx, by, bz, True)
    else:
        # Target on the root: bend toward the pole, spread along a normal.
        gx, gy, gz = _fallback_dir(c, out, poles, has_pole, tiny)
        px, py, pz = gx, gy, gz
        ux, uy, uz = _perp_unit(px, py, pz, 0.0, 1.0, 0.0, False)
        wiggle = 0.25 * full
    cum = 0.0
    for i in range(1, m):
        cum += lengths[c, i - 1]
        t = cum / full
        a = dist * t + wiggle * math.sin(2.0 * math.pi * t)
        h = 0.5 * full * math.sin(math.pi * t)
        out[c, i, 0] = rx + a * ux + h * px
        out[c, i, 1] = ry + a * uy + h * py
        out[c, i, 2] = rz + a * uz + h * pz
    out[c, m, 0] = tx
    out[c, m, 1] = ty
    out[c, m, 2] = tz


@njit(cache=True, nogil=True, inline="always")
def _forward(c, out, lengths, m, tx, ty, tz, poles, has_pole, tiny):
    """Forward pass: root fixed, each joint pulled toward its parent.

    Inlined into :func:`solve_range` by numba (``inline="always"``): a plain call inside
    the iteration loop measured 12-22 % slower on 20 000 three-bone chains, inlined it
    costs nothing measurable (CHANGELOG.md).
    """
    for i in range(m):
        ax = out[c, i, 0]
        ay = out[c, i, 1]
        az = out[c, i, 2]
        vx = out[c, i + 1, 0] - ax
        vy = out[c, i + 1, 1] - ay
        vz = out[c, i + 1, 2] - az
        d = math.sqrt(vx * vx + vy * vy + vz * vz)
        if not d > tiny:
            # coincident: head toward the target, else the fallback
            vx = tx - ax
            vy = ty - ay
            vz = tz - az
            d = math.sqrt(vx * vx + vy * vy + vz * vz)
            if not d > tiny:
                vx, vy, vz = _fallback_dir(c, out, poles, has_pole, tiny)
                d = 1.0
        s = lengths[c, i] / d
        out[c, i + 1, 0] = ax + vx * s
        out[c, i + 1, 1] = ay + vy * s
        out[c, i + 1, 2] = az + vz * s


#: chains per call of the block kernels: a parallel kernel runs blocks of chains, and a block is
#: one call (handing arrays to a compiled helper costs about as much as solving a short chain)
BLOCK = 64


@njit(cache=True, nogil=True, inline="always")
def pole_joint(ax, ay, az, jx, jy, jz, bx, by, bz, qx0, qy0, qz0, tiny):
    """The pole step of one inner joint: joint ``j`` turned about the axis ``a`` -> ``b`` toward the pole ``q``.

    Rotating the joint's projection onto the plane normal to the axis onto the
    pole's projection's direction is rotating it by the signed angle between
    them; the bone lengths to ``a`` and ``b`` stay.  ``j`` comes back as it
    was when the axis is shorter than ``tiny``, the joint is on it (straight
    there: no plane) or the pole is on it (no preferred side).

    Returns
    -------
    (x, y, z) : float
        The joint's new position.
    """
    nx, ny, nz = bx - ax, by - ay, bz - az
    nn = math.sqrt(nx * nx + ny * ny + nz * nz)
    if not nn > tiny:
        return jx, jy, jz
    nx /= nn
    ny /= nn
    nz /= nn
    vx, vy, vz = jx - ax, jy - ay, jz - az
    a = vx * nx + vy * ny + vz * nz
    px, py, pz = vx - a * nx, vy - a * ny, vz - a * nz
    r = math.sqrt(px * px + py * py + pz * pz)
    if not r > tiny:
        return jx, jy, jz
    qx, qy, qz = qx0 - ax, qy0 - ay, qz0 - az
    qa = qx * nx + qy * ny + qz * nz
    qx -= qa * nx
    qy -= qa * ny
    qz -= qa * nz
    qn = math.sqrt(qx * qx + qy * qy + qz * qz)
    if not qn > tiny:
        return jx, jy, jz
    s = r / qn
    return ax + a * nx + qx * s, ay + a * ny + qy * s, az + a * nz + qz * s


@njit(cache=True, nogil=True)
def solve_range(lo, hi, joints, lengths, targets, poles, has_pole, iters, tols, out):
    """Solve chains ``lo .. hi-1`` into ``out`` (see :func:`solve`), each on its own."""
    kp1 = out.shape[1]
    k = kp1 - 1
    for c in range(lo, hi):
        for j in range(kp1):
            out[c, j, 0] = joints[c, j, 0]
            out[c, j, 1] = joints[c, j, 1]
            out[c, j, 2] = joints[c, j, 2]
        m = 0
        full = 0.0
        for b in range(k):
            lb = lengths[c, b]
            if lb != 0.0:
                m = b + 1
            full += lb
        rx = out[c, 0, 0]
        ry = out[c, 0, 1]
        rz = out[c, 0, 2]
        if m == 0 or not full > 0.0:
            for j in range(1, kp1):
                out[c, j, 0] = rx
                out[c, j, 1] = ry
                out[c, j, 2] = rz
            continue
        tiny = EPS * full
        tx = targets[c, 0]
        ty = targets[c, 1]
        tz = targets[c, 2]
        dx = tx - rx
        dy = ty - ry
        dz = tz - rz
        dist = math.sqrt(dx * dx + dy * dy + dz * dz)

        if dist >= full:
            # A. out of reach: straight line from the root toward the target
            ux = dx / dist
            uy = dy / dist
            uz = dz / dist
            cum = 0.0
            for i in range(m):
                cum += lengths[c, i]
                out[c, i + 1, 0] = rx + ux * cum
                out[c, i + 1, 1] = ry + uy * cum
                out[c, i + 1, 2] = rz + uz * cum
        else:
            # B. within reach: FABRIK iterations from the warm start
            if m >= 2 and is_degenerate(c, out, m, tx, ty, tz, dist,
                                         COLLINEAR_RTOL * full):
                _reseed(c, out, lengths, m, full, tx, ty, tz, dist, poles,
                        has_pole, tiny)
            n_it = iters[c]
            tol = tols[c]
            tol2 = tol * tol
            for _ in range(n_it):
                # backward: tip on the target, each joint toward its child
                out[c, m, 0] = tx
                out[c, m, 1] = ty
                out[c, m, 2] = tz
                for i in range(m - 1, 0, -1):
                    bx = out[c, i + 1, 0]
                    by = out[c, i + 1, 1]
                    bz = out[c, i + 1, 2]
                    vx = out[c, i, 0] - bx
                    vy = out[c, i, 1] - by
                    vz = out[c, i, 2] - bz
                    d = math.sqrt(vx * vx + vy * vy + vz * vz)
                    if not d > tiny:
                        # coincident with its child: head back toward the root
                        vx = rx - bx
                        vy = ry - by
                        vz = rz - bz
                        d = math.sqrt(vx * vx + vy * vy + vz * vz)
                        if not d > tiny:
                            vx, vy, vz = _fallback_dir(c, out, poles, has_pole,
                                                       tiny)
                            d = 1.0
                    s = lengths[c, i] / d
                    out[c, i, 0] = bx + vx * s
                    out[c, i, 1] = by + vy * s
                    out[c, i, 2] = bz + vz * s
                # forward: root fixed, each joint pulled toward its parent
                _forward(c, out, lengths, m, tx, ty, tz, poles, has_pole, tiny)
                ex = out[c, m, 0] - tx
                ey = out[c, m, 1] - ty
                ez = out[c, m, 2] - tz
                if ex * ex + ey * ey + ez * ez < tol2:
                    break
            if n_it <= 0:
                # no iteration asked: still put the warm start on the bone lengths
                _forward(c, out, lengths, m, tx, ty, tz, poles, has_pole, tiny)

            # pole step on the inner joints
            if has_pole:
                qx0 = poles[c, 0]
                qy0 = poles[c, 1]
                qz0 = poles[c, 2]
                for i in range(1, m):
                    out[c, i, 0], out[c, i, 1], out[c, i, 2] = pole_joint(
                        out[c, i - 1, 0], out[c, i - 1, 1], out[c, i - 1, 2], out[c, i, 0], out[c, i, 1],
                        out[c, i, 2], out[c, i + 1, 0], out[c, i + 1, 1], out[c, i + 1, 2], qx0, qy0, qz0, tiny)

        # padding joints sit on the tip
        for j in range(m + 1, kp1):
            out[c, j, 0] = out[c, m, 0]
            out[c, j, 1] = out[c, m, 1]
            out[c, j, 2] = out[c, m, 2]


@twin(cost=CHAIN)
def solve_chains(joints, lengths, targets, poles, has_pole, iters, tols, out):
    n = out.shape[0]
    for b in prange((n + BLOCK - 1) // BLOCK):
        solve_range(b * BLOCK, min(n, (b + 1) * BLOCK), joints, lengths, targets, poles, has_pole, iters,
                     tols, out)
