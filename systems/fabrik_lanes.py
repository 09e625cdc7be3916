"""The vectorised FABRIK solve from the pole pose (the kernels of :func:`systems.fabrik.solve_from_pole`).

:func:`vec_range` solves :data:`LANES` chains side by side; the chains it
leaves (a fallback direction, a re-seed, padding, the straight layout or many
iterations) go to the scalar :func:`systems.fabrik_passes._solve_range`, so the
results are bit for bit those of :func:`systems.fabrik.solve` (tested).

The warm start (``IK.warm_start``, off by default): :func:`pole_range` puts the chains that
:func:`_warm_fits` in lanes of their own, started from last frame's joints moved with their
roots (a group of lanes iterates until its slowest chain is done, so warm chains are not mixed
with cold ones); the ones the lanes flag are solved cold. While the kernels run as Python,
:func:`_warm_lane_as_python` gives the warm lanes' bits.
"""

from __future__ import annotations

import math

import numpy as np
from arakne.systems.jit import njit, prange

from arakne.systems.fabrik_passes import BLOCK, is_degenerate, pole_joint, solve_range
from arakne.systems.parallel import CHAIN, twin
from arakne.systems.tolerances import (COLLINEAR_RTOL, EPS, WARM_BONE_RTOL, WARM_ROOT_SHARE,
                                       WARM_TIP_SHARE)


#: chains per group of the vectorised solve (:func:`vec_range`): the chains of a group are
#: solved side by side, the chain the innermost loop, so the compiler packs their square roots
#: and divisions into SIMD registers; a group iterates until its last chain is done
LANES = 16

#: iterations the vectorised solve runs at most on a group; a chain still iterating then
#: (rare: the legs converge in 2-5) is solved again by the scalar kernel
LANE_ITERS = 6

# Measured (10 000 spiders on the plane, frame 30, 80 000 legs of 3 bones), tried and not kept:
# 98.7 % of the legs stop after exactly 2 iterations (the rest after 3), so a group of 16 runs
# 2.10 iterations on average for 2.01 needed: refilling finished lanes could save 4 % at most.
# Building the start pose in the lanes' scratch (no write of ``out`` and gather back, the miss
# from the lanes), lane loops over a fixed LANES trip count (padding lanes flagged), LANES 24 or
# 32 and LANE_ITERS 8 all gave the same joints to the bit but no time beyond the noise (+-3 %);
# LANES 8 is about 35 % slower.


def _warm_lane_as_python(c, out, prev, lengths, targets, poles, iters, tols, skip):
    """One chain of :func:`vec_range`'s warm solve in plain Python: the lanes' operations in their
    order, so its bits are theirs (tested); False where the lanes flag the chain.

    The lanes' NaN (a vector shorter than ``tiny``, which would need the scalar kernel's fallback)
    is a return here, before the division by zero a Python float would raise on.
    """
    kp1 = out.shape[1]
    k = kp1 - 1
    ln = lengths[c]
    rx = out[c, 0, 0]
    ry = out[c, 0, 1]
    rz = out[c, 0, 2]
    mx = rx - prev[c, 0, 0]
    my = ry - prev[c, 0, 1]
    mz = rz - prev[c, 0, 2]
    x = [rx] + [prev[c, j, 0] + mx for j in range(1, kp1)]
    y = [ry] + [prev[c, j, 1] + my for j in range(1, kp1)]
    z = [rz] + [prev[c, j, 2] + mz for j in range(1, kp1)]
    full = 0.0
    for b in range(k):
        full += ln[b]
    tiny = EPS * full
    tx, ty, tz = targets[c, 0], targets[c, 1], targets[c, 2]
    dx, dy, dz = tx - rx, ty - ry, tz - rz
    dist = math.sqrt(dx * dx + dy * dy + dz * dz)
    lin = COLLINEAR_RTOL * full
    lin2 = lin * lin
    nit = iters[c]
    if skip[c] or not (ln[k - 1] != 0.0 and full > 0.0 and dist < full and nit > 0 and dist > lin):
        return False
    ux, uy, uz = (tx - rx) / dist, (ty - ry) / dist, (tz - rz) / dist
    wx, wy, wz = x[1] - rx, y[1] - ry, z[1] - rz
    w2 = wx * wx + wy * wy + wz * wz
    d = wx * ux + wy * uy + wz * uz
    px, py, pz = wx - d * ux, wy - d * uy, wz - d * uz
    if not (w2 > lin2 and px * px + py * py + pz * pz > lin2):
        return False
    tol2 = tols[c] * tols[c]
    it = 0
    while True:
        if it == LANE_ITERS:
            return False
        x[k], y[k], z[k] = tx, ty, tz
        bx, by, bz = tx, ty, tz
        for i in range(k - 1, 0, -1):
            vx, vy, vz = x[i] - bx, y[i] - by, z[i] - bz
            d = math.sqrt(vx * vx + vy * vy + vz * vz)
            if not d > tiny:
                return False
            s = ln[i] / d
            bx, by, bz = bx + vx * s, by + vy * s, bz + vz * s
            x[i], y[i], z[i] = bx, by, bz
        for i in range(k):
            ax, ay, az = x[i], y[i], z[i]
            vx, vy, vz = x[i + 1] - ax, y[i + 1] - ay, z[i + 1] - az
            d = math.sqrt(vx * vx + vy * vy + vz * vz)
            if not d > tiny:
                return False
            s = ln[i] / d
            x[i + 1], y[i + 1], z[i + 1] = ax + vx * s, ay + vy * s, az + vz * s
        ex, ey, ez = x[k] - tx, y[k] - ty, z[k] - tz
        e2 = ex * ex + ey * ey + ez * ez
        if e2 != e2:
            return False
        if e2 < tol2 or not it + 1 < nit:
            break
        it += 1
    qx0, qy0, qz0 = poles[c, 0], poles[c, 1], poles[c, 2]
    for i in range(1, k):
        x[i], y[i], z[i] = pole_joint(x[i - 1], y[i - 1], z[i - 1], x[i], y[i], z[i], x[i + 1], y[i + 1], z[i + 1],
                                      qx0, qy0, qz0, tiny)
    if x[k] != x[k] or y[k] != y[k] or z[k] != z[k]:
        return False
    for j in range(kp1):
        out[c, j, 0] = x[j]
        out[c, j, 1] = y[j]
        out[c, j, 2] = z[j]
    return True


def _vec_range_as_python(idx, cnt, out, prev, warm, lengths, targets, poles, iters, tols, skip, redo):
    """:func:`vec_range` while the kernels run as Python.

    A cold chain goes to the scalar solve (from the start pose, it gives the lanes' result bit for
    bit, tested); a warm one is solved by :func:`_warm_lane_as_python` (the lanes' arithmetic, which
    as Python would divide by zero where the lanes rely on numpy's NaN).
    """
    for i in range(cnt):
        redo[i] = not (warm and _warm_lane_as_python(idx[i], out, prev, lengths, targets, poles, iters,
                                                      tols, skip))


@njit(cache=True, nogil=True, error_model="numpy", python=_vec_range_as_python)
def vec_range(idx, cnt, out, prev, warm, lengths, targets, poles, iters, tols, skip, redo):
    """Solve the plain chains ``idx[:cnt]`` side by side, :data:`LANES` at a time.

    Cold (``warm`` false), a chain starts from its ``out`` rows (the pose :func:`solve_range`
    takes, poles on); warm, from its ``prev`` rows moved with its root (``prev[c, j] + out[c, 0]
    - prev[c, 0]`` for the joints past the root, the root ``out[c, 0]``). A chain is plain when it
    is not ``skip``, all its bones are real (``lengths[c, k-1] != 0``), its target is within reach,
    it has at least one iteration, its start is off the root->target line (:func:`is_degenerate`
    false at its first inner joint), no vector of its passes is shorter than ``tiny`` (no fallback
    direction needed) and it converges within :data:`LANE_ITERS` iterations or its own. A plain
    chain's result, written into ``out``, is bit for bit the one of :func:`solve_range` from its
    start (warm: of :func:`_warm_lane_as_python`): the same operations in the same order, a lane
    left as is once its chain is within its tolerance or has used its iterations, so a group of
    warm chains that barely moved stops after one. Any other chain is flagged in ``redo`` (its
    ``out`` rows left as they were) for the caller. The loops over the lanes have no branch
    (selects) so they compile to SIMD code.

    Parameters
    ----------
    idx : (m,) int64
        The chains to solve are ``idx[:cnt]``.
    cnt : int
    out : (n, k+1, 3) float64, k >= 2
        Start poses (cold; warm: the roots) in, solved chains out.
    prev : (n, k+1, 3) float64
        Last frame's joints (read only when ``warm``).
    warm : bool
    lengths : (n, k) float64
    targets, poles : (n, 3) float64
    iters : (n,) int64
    tols : (n,) float64
    skip : (n,) bool
        Chains left to the caller (bad inputs).
    redo : (m,) bool
        Out: ``redo[i]`` is True for the chain ``idx[i]`` the caller must solve otherwise.
    """
    kp1 = out.shape[1]
    k = kp1 - 1
    W = LANES
    x = np.empty((kp1, W))
    y = np.empty((kp1, W))
    z = np.empty((kp1, W))
    ln = np.empty((k, W))
    lane = np.empty((12, W))  # per-lane scalars, one row each
    tx = lane[0]
    ty = lane[1]
    tz = lane[2]
    qx0 = lane[3]
    qy0 = lane[4]
    qz0 = lane[5]
    tiny = lane[6]
    tol2 = lane[7]
    full = lane[8]
    cx = lane[9]  # the child joint of the backward pass
    cy = lane[10]
    cz = lane[11]
    nit = np.empty(W, np.int64)
    act = np.empty(W, np.bool_)
    flg = np.empty(W, np.bool_)
    nan = np.nan
    for c0 in range(0, cnt, W):
        nc = min(W, cnt - c0)
        for l in range(nc):
            c = idx[c0 + l]
            oc = out[c]
            if warm:  # last frame's pose moved with the root, the root itself exact
                pv = prev[c]
                x[0, l] = oc[0, 0]
                y[0, l] = oc[0, 1]
                z[0, l] = oc[0, 2]
                mx = oc[0, 0] - pv[0, 0]
                my = oc[0, 1] - pv[0, 1]
                mz = oc[0, 2] - pv[0, 2]
                for j in range(1, kp1):
                    x[j, l] = pv[j, 0] + mx
                    y[j, l] = pv[j, 1] + my
                    z[j, l] = pv[j, 2] + mz
            else:
                for j in range(kp1):
                    x[j, l] = oc[j, 0]
                    y[j, l] = oc[j, 1]
                    z[j, l] = oc[j, 2]
            lc = lengths[c]
            for b in range(k):
                ln[b, l] = lc[b]
            tc = targets[c]
            tx[l] = tc[0]
            ty[l] = tc[1]
            tz[l] = tc[2]
            pc = poles[c]
            qx0[l] = pc[0]
            qy0[l] = pc[1]
            qz0[l] = pc[2]
            nit[l] = iters[c]
            tol2[l] = tols[c] * tols[c]
            flg[l] = skip[c]
        # which lanes are plain (the tests of solve_range and is_degenerate, same arithmetic)
        for l in range(nc):
            full[l] = 0.0
        for b in range(k):
            lb = ln[b]
            for l in range(nc):
                full[l] += lb[l]
        x0 = x[0]
        y0 = y[0]
        z0 = z[0]
        x1 = x[1]
        y1 = y[1]
        z1 = z[1]
        lk = ln[k - 1]
        for l in range(nc):
            tiny[l] = EPS * full[l]
            rx = x0[l]
            ry = y0[l]
            rz = z0[l]
            dx = tx[l] - rx
            dy = ty[l] - ry
            dz = tz[l] - rz
            dist = math.sqrt(dx * dx + dy * dy + dz * dz)
            lin = COLLINEAR_RTOL * full[l]
            lin2 = lin * lin
            ux = (tx[l] - rx) / dist
            uy = (ty[l] - ry) / dist
            uz = (tz[l] - rz) / dist
            wx = x1[l] - rx
            wy = y1[l] - ry
            wz = z1[l] - rz
            w2 = wx * wx + wy * wy + wz * wz
            d = wx * ux + wy * uy + wz * uz
            px = wx - d * ux
            py = wy - d * uy
            pz = wz - d * uz
            plain = ((lk[l] != 0.0) & (full[l] > 0.0) & (dist < full[l]) & (nit[l] > 0) & (dist > lin)
                     & (w2 > lin2) & (px * px + py * py + pz * pz > lin2))
            flg[l] = flg[l] | (not plain)
            act[l] = not flg[l]
        xk = x[k]
        yk = y[k]
        zk = z[k]
        it = 0
        while True:
            going = False
            for l in range(nc):
                going = going | act[l]
            if not going:
                break
            if it == LANE_ITERS:
                for l in range(nc):
                    flg[l] = flg[l] | act[l]
                break
            # backward: tip on the target, each joint toward its child. A vector shorter than
            # tiny (the scalar kernel's fallback) puts NaN on the joint: it reaches the tip.
            for l in range(nc):
                a = act[l]
                xk[l] = tx[l] if a else xk[l]
                yk[l] = ty[l] if a else yk[l]
                zk[l] = tz[l] if a else zk[l]
            for l in range(nc):
                cx[l] = xk[l]
                cy[l] = yk[l]
                cz[l] = zk[l]
            for ii in range(k - 1):  # i = k-1 .. 1 (a descending range does not vectorise)
                i = k - 1 - ii
                xi = x[i]
                yi = y[i]
                zi = z[i]
                li = ln[i]
                for l in range(nc):
                    bx = cx[l]
                    by = cy[l]
                    bz = cz[l]
                    vx = xi[l] - bx
                    vy = yi[l] - by
                    vz = zi[l] - bz
                    d = math.sqrt(vx * vx + vy * vy + vz * vz)
                    s = li[l] / d
                    s = s if d > tiny[l] else nan
                    a = act[l]
                    nx = bx + vx * s if a else xi[l]
                    ny = by + vy * s if a else yi[l]
                    nz = bz + vz * s if a else zi[l]
                    xi[l] = nx
                    yi[l] = ny
                    zi[l] = nz
                    cx[l] = nx
                    cy[l] = ny
                    cz[l] = nz
            # forward: root fixed, each joint toward its parent
            for i in range(k):
                xa = x[i]
                ya = y[i]
                za = z[i]
                xi = x[i + 1]
                yi = y[i + 1]
                zi = z[i + 1]
                li = ln[i]
                for l in range(nc):
                    ax = xa[l]
                    ay = ya[l]
                    az = za[l]
                    vx = xi[l] - ax
                    vy = yi[l] - ay
                    vz = zi[l] - az
                    d = math.sqrt(vx * vx + vy * vy + vz * vz)
                    s = li[l] / d
                    s = s if d > tiny[l] else nan
                    a = act[l]
                    xi[l] = ax + vx * s if a else xi[l]
                    yi[l] = ay + vy * s if a else yi[l]
                    zi[l] = az + vz * s if a else zi[l]
            for l in range(nc):
                ex = xk[l] - tx[l]
                ey = yk[l] - ty[l]
                ez = zk[l] - tz[l]
                e2 = ex * ex + ey * ey + ez * ez
                # e2 is NaN (not < tol2) on a lane that needed the fallback: it stops there
                act[l] = act[l] & (not e2 < tol2[l]) & (it + 1 < nit[l]) & (e2 == e2)
            it += 1
        # pole step on the inner joints (a joint is left as is where solve_range skips it)
        for i in range(1, k):
            xa = x[i - 1]
            ya = y[i - 1]
            za = z[i - 1]
            xi = x[i]
            yi = y[i]
            zi = z[i]
            xb = x[i + 1]
            yb = y[i + 1]
            zb = z[i + 1]
            for l in range(nc):
                ax = xa[l]
                ay = ya[l]
                az = za[l]
                nx = xb[l] - ax
                ny = yb[l] - ay
                nz = zb[l] - az
                nn = math.sqrt(nx * nx + ny * ny + nz * nz)
                nx /= nn
                ny /= nn
                nz /= nn
                vx = xi[l] - ax
                vy = yi[l] - ay
                vz = zi[l] - az
                a = vx * nx + vy * ny + vz * nz
                px = vx - a * nx
                py = vy - a * ny
                pz = vz - a * nz
                r = math.sqrt(px * px + py * py + pz * pz)
                qx = qx0[l] - ax
                qy = qy0[l] - ay
                qz = qz0[l] - az
                qa = qx * nx + qy * ny + qz * nz
                qx -= qa * nx
                qy -= qa * ny
                qz -= qa * nz
                qn = math.sqrt(qx * qx + qy * qy + qz * qz)
                s = r / qn
                turn = (nn > tiny[l]) & (r > tiny[l]) & (qn > tiny[l])
                xi[l] = ax + a * nx + qx * s if turn else xi[l]
                yi[l] = ay + a * ny + qy * s if turn else yi[l]
                zi[l] = az + a * nz + qz * s if turn else zi[l]
        for l in range(nc):
            c = idx[c0 + l]
            e = xk[l]
            flag = flg[l] | (e != e) | (yk[l] != yk[l]) | (zk[l] != zk[l])
            redo[c0 + l] = flag
            if not flag:
                for j in range(kp1):
                    out[c, j, 0] = x[j, l]
                    out[c, j, 1] = y[j, l]
                    out[c, j, 2] = z[j, l]


@njit(cache=True, nogil=True, inline="always")
def _warm_fits(c, out, prev, lengths, targets):
    """Whether chain ``c`` may start warm: its bones all real, its root (``out[c, 0]``) and target
    near last frame's root and tip (``prev``) and last frame's bones at their lengths
    (``tolerances.WARM_*``; any NaN says no)."""
    k = lengths.shape[1]
    if not lengths[c, k - 1] != 0.0:
        return False
    full = 0.0
    for b in range(k):
        full += lengths[c, b]
    dx = prev[c, 0, 0] - out[c, 0, 0]
    dy = prev[c, 0, 1] - out[c, 0, 1]
    dz = prev[c, 0, 2] - out[c, 0, 2]
    near = WARM_ROOT_SHARE * full
    if not dx * dx + dy * dy + dz * dz < near * near:
        return False
    dx = prev[c, k, 0] - targets[c, 0]
    dy = prev[c, k, 1] - targets[c, 1]
    dz = prev[c, k, 2] - targets[c, 2]
    near = WARM_TIP_SHARE * full
    if not dx * dx + dy * dy + dz * dz < near * near:
        return False
    for b in range(k):  # | |bone| - length | <= slack, squared (no square root)
        dx = prev[c, b + 1, 0] - prev[c, b, 0]
        dy = prev[c, b + 1, 1] - prev[c, b, 1]
        dz = prev[c, b + 1, 2] - prev[c, b, 2]
        d2 = dx * dx + dy * dy + dz * dz
        lb = lengths[c, b]
        slack = WARM_BONE_RTOL * max(lb, 1.0)
        hi = lb + slack
        lo = max(lb - slack, 0.0)
        if not (lo * lo <= d2 and d2 <= hi * hi):
            return False
    return True


@njit(cache=True, nogil=True)
def pole_range(lo, hi, from_body, pos, up, fwd, root_local, pole_local, owner,
                roots, poles, lengths, targets, nbones, iters, tols, out,
                miss, bad, prev, warm):
    """Chains ``lo .. hi-1`` of :func:`solve_from_pole`: start pose, solve, miss.

    With ``warm``, the chains that :func:`_warm_fits` are solved from ``prev`` side by side first;
    those the lanes flag join the others, solved from the straight pole pose (lanes, then the
    scalar kernel for what they flag).
    """
    kp1 = out.shape[1]
    cold = np.empty(hi - lo, np.int64)
    hot = np.empty(hi - lo, np.int64)
    ncold = 0
    nhot = 0
    for c in range(lo, hi):
        if from_body:
            # frames.body_to_world of root_local and root_local + pole_local,
            # the same arithmetic in the same order (bit-identical)
            o = owner[c]
            lx = up[o, 1] * fwd[o, 2] - up[o, 2] * fwd[o, 1]
            ly = up[o, 2] * fwd[o, 0] - up[o, 0] * fwd[o, 2]
            lz = up[o, 0] * fwd[o, 1] - up[o, 1] * fwd[o, 0]
            a = root_local[c, 0]
            b = root_local[c, 1]
            f = root_local[c, 2]
            pa = a + pole_local[c, 0]
            pb = b + pole_local[c, 1]
            pf = f + pole_local[c, 2]
            roots[c, 0] = pos[o, 0] + (lx * a + up[o, 0] * b + fwd[o, 0] * f)
            roots[c, 1] = pos[o, 1] + (ly * a + up[o, 1] * b + fwd[o, 1] * f)
            roots[c, 2] = pos[o, 2] + (lz * a + up[o, 2] * b + fwd[o, 2] * f)
            poles[c, 0] = pos[o, 0] + (lx * pa + up[o, 0] * pb + fwd[o, 0] * pf)
            poles[c, 1] = pos[o, 1] + (ly * pa + up[o, 1] * pb + fwd[o, 1] * pf)
            poles[c, 2] = pos[o, 2] + (lz * pa + up[o, 2] * pb + fwd[o, 2] * pf)
        rx = roots[c, 0]
        ry = roots[c, 1]
        rz = roots[c, 2]
        # the start pose: straight from the root toward the pole (+y if on it)
        dx = poles[c, 0] - rx
        dy = poles[c, 1] - ry
        dz = poles[c, 2] - rz
        nrm = math.sqrt(dx * dx + dy * dy + dz * dz)
        if nrm > 1e-9:
            s = max(nrm, 1e-12)
            dx /= s
            dy /= s
            dz /= s
        else:
            dx = 0.0
            dy = 1.0
            dz = 0.0
        ok = True
        cum = 0.0
        for j in range(kp1):
            if j > 0:
                lb = lengths[c, j - 1]
                if not (lb >= 0.0 and math.isfinite(lb)):
                    ok = False
                cum += lb
            x = rx + cum * dx
            y = ry + cum * dy
            z = rz + cum * dz
            if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
                ok = False
            out[c, j, 0] = x
            out[c, j, 1] = y
            out[c, j, 2] = z
        for d in range(3):
            if not (math.isfinite(targets[c, d]) and math.isfinite(poles[c, d])):
                ok = False
        if iters[c] < 0 or not (tols[c] >= 0.0 and math.isfinite(tols[c])):
            ok = False
        bad[c] = not ok
        if warm and ok and kp1 >= 3 and _warm_fits(c, out, prev, lengths, targets):
            hot[nhot] = c
            nhot += 1
        else:
            cold[ncold] = c
            ncold += 1
    if kp1 >= 3:
        # the plain chains side by side (SIMD), the warm ones apart (a group runs as many
        # iterations as its slowest chain), the others one by one from their start pose
        redo = np.empty(hi - lo, np.bool_)
        if nhot:
            vec_range(hot, nhot, out, prev, True, lengths, targets, poles, iters, tols, bad, redo)
            for i in range(nhot):
                if redo[i]:
                    cold[ncold] = hot[i]
                    ncold += 1
        vec_range(cold, ncold, out, prev, False, lengths, targets, poles, iters, tols, bad, redo)
        for i in range(ncold):
            if redo[i]:
                c = cold[i]
                solve_range(c, c + 1, out, lengths, targets, poles, True, iters, tols, out)
    else:
        solve_range(lo, hi, out, lengths, targets, poles, True, iters, tols, out)
    for c in range(lo, hi):
        t = nbones[c]
        ex = out[c, t, 0] - targets[c, 0]
        ey = out[c, t, 1] - targets[c, 1]
        ez = out[c, t, 2] - targets[c, 2]
        miss[c] = math.sqrt(ex * ex + ey * ey + ez * ez)


@twin(cost=CHAIN)
def solve_pole_chains(from_body, pos, up, fwd, root_local, pole_local, owner, roots, poles, lengths, targets,
                      nbones, iters, tols, out, miss, bad, prev, warm):
    n = out.shape[0]
    for b in prange((n + BLOCK - 1) // BLOCK):
        pole_range(b * BLOCK, min(n, (b + 1) * BLOCK), from_body, pos, up, fwd, root_local, pole_local,
                    owner, roots, poles, lengths, targets, nbones, iters, tols, out, miss, bad, prev, warm)
