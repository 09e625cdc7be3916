"""The walkers' body placement of one frame, fused: one compiled call over every walker.

Pure kernel (no esper).  :func:`place_pose` does, for each walker, what the
``body`` stage's numpy steps did one array at a time: the plane of its
planted feet (:func:`systems.frames.plane_normals`, with
:func:`systems.frames.line_normals` where the plane is not known), the new
body frame (:func:`systems.frames.orient`), the ground height the body keeps
its height over (the ``height_from`` filter), the height bounds of the
report's search, the test of the whole body's yaw box at the wanted height
(:func:`systems.collide.boxes_collide`) and the test for a drop under the body
centre (:func:`systems.ledges.over_drop`).  A walker that neither collides nor
stands over a drop is placed and accepted here; the caller finishes the others
(the box in pieces, the search, the restore).

Every number is the numpy steps' own, bit for bit: the same operations in the
same order, numpy's summation order included (:func:`_reduceat_sum`).
"""

from __future__ import annotations

import numpy as np

from arakne.systems.body_box import yaw_boxes
from arakne.systems.collide import collide_one
from arakne.systems.frames import BODY_BLOCK, eigh_range, orient_range
from arakne.systems.jit import njit, prange
from arakne.systems.parallel import ROW, twin
from arakne.systems.raycast import down_one

__all__ = ["place_pose", "warmup"]


@njit(cache=True, nogil=True)
def _term(a, i, d, use, weighted):  # pragma: no cover - compiled
    if weighted:
        return a[i, d] * (1.0 if use[i] else 0.0)
    return a[i, d]


@njit(cache=True, nogil=True)
def _reduceat_sum(a, lo, hi, d, use, weighted):  # pragma: no cover - compiled
    """``np.add.reduceat`` of column ``d`` of rows ``lo .. hi-1`` of ``a`` (times ``use`` as 0/1 when ``weighted``).

    numpy adds the first row to the pairwise sum of the others (eight
    accumulators from eight terms on); a group here is one spider's legs (at
    most 32 rows), under numpy's block of 128, so one level of it is all
    there is.
    """
    first = _term(a, lo, d, use, weighted)
    b = lo + 1
    n = hi - b
    if n <= 0:
        return first
    if n < 8:
        res = _term(a, b, d, use, weighted)
        for i in range(b + 1, hi):
            res += _term(a, i, d, use, weighted)
        return first + res
    r0, r1 = _term(a, b, d, use, weighted), _term(a, b + 1, d, use, weighted)
    r2, r3 = _term(a, b + 2, d, use, weighted), _term(a, b + 3, d, use, weighted)
    r4, r5 = _term(a, b + 4, d, use, weighted), _term(a, b + 5, d, use, weighted)
    r6, r7 = _term(a, b + 6, d, use, weighted), _term(a, b + 7, d, use, weighted)
    i = 8
    while i < n - (n % 8):
        r0 += _term(a, b + i, d, use, weighted)
        r1 += _term(a, b + i + 1, d, use, weighted)
        r2 += _term(a, b + i + 2, d, use, weighted)
        r3 += _term(a, b + i + 3, d, use, weighted)
        r4 += _term(a, b + i + 4, d, use, weighted)
        r5 += _term(a, b + i + 5, d, use, weighted)
        r6 += _term(a, b + i + 6, d, use, weighted)
        r7 += _term(a, b + i + 7, d, use, weighted)
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += _term(a, b + i, d, use, weighted)
        i += 1
    return first + res


@njit(cache=True, nogil=True)
def _normals_range(lo, hi, rows, leg_start, leg_count, handle, planted, ground_normal, up, line_min,
                   m_all, vals_all, vecs_all, normal, ok, line, ok2):  # pragma: no cover - compiled
    """Walkers ``lo .. hi-1``: the plane normal of their planted feet and, where unknown, the line's."""
    for i in range(lo, hi):
        r = rows[i]
        a = leg_start[r]
        e = a + leg_count[r]
        eigh_range(r, r + 1, handle, planted, leg_start, leg_count, m_all, vals_all, vecs_all)
        mm = m_all[r]
        ux, uy, uz = up[r, 0], up[r, 1], up[r, 2]
        nx, ny, nz = vecs_all[r, 0, 0], vecs_all[r, 1, 0], vecs_all[r, 2, 0]
        if (nx * ux + ny * uy) + nz * uz < 0.0:
            nx, ny, nz = nx * -1.0, ny * -1.0, nz * -1.0
        v1, v2 = vals_all[r, 1], vals_all[r, 2]
        good = (mm >= 3) and (v1 > 0.02 * max(v2, 1e-300)) and (v2 > 1e-12)
        ok[i] = good
        if good:
            normal[i, 0], normal[i, 1], normal[i, 2] = nx, ny, nz
            continue
        normal[i, 0], normal[i, 1], normal[i, 2] = ux, uy, uz
        # line_normals: the ground's mean normal under the planted feet, made orthogonal to their line
        gx = _reduceat_sum(ground_normal, a, e, 0, planted, True)
        gy = _reduceat_sum(ground_normal, a, e, 1, planted, True)
        gz = _reduceat_sum(ground_normal, a, e, 2, planted, True)
        gn = max(np.sqrt((gx * gx + gy * gy) + gz * gz), 1e-300)
        gx, gy, gz = gx / gn, gy / gn, gz / gn
        lx, ly, lz = vecs_all[r, 0, 2], vecs_all[r, 1, 2], vecs_all[r, 2, 2]
        dot = (gx * lx + gy * ly) + gz * lz
        qx, qy, qz = gx - dot * lx, gy - dot * ly, gz - dot * lz
        nn = np.sqrt((qx * qx + qy * qy) + qz * qz)
        good2 = (mm >= 2) and (v2 > line_min) and (nn > 0.1)
        d = max(nn, 1e-300)
        qx, qy, qz = qx / d, qy / d, qz / d
        if (qx * ux + qy * uy) + qz * uz < 0.0:
            qx, qy, qz = qx * -1.0, qy * -1.0, qz * -1.0
        ok2[i] = good2
        if good2:
            line[i, 0], line[i, 1], line[i, 2] = qx, qy, qz
        else:
            line[i, 0], line[i, 1], line[i, 2] = ux, uy, uz


@njit(cache=True, nogil=True)
def _place_range(lo, hi, rows, leg_start, leg_count, handle, planted, reach, max_step_height, up, forward, yaw,
                 size, pos, default_height, height_all, climb, move_speed, ground_ref, ground_vel, ground_raw,
                 ground_set, last_pos, last_yaw, last_up, blocked, normal, ok, tilt_m, up_m, yaw_m, fwd_m,
                 fraction, max_angle, snap, filtered, dt, k, w, consts, H, gsize, data, grid, start, items,
                 whole, tilted, feet, uy_out, candidate, lower, upper, hits, drop, saved, saved_set,
                 up_o, fwd_o, C, Hf):  # pragma: no cover - compiled
    """Walkers ``lo .. hi-1`` of :func:`place_pose` once their normals are known."""
    min_up_y, lead_rate, ground_max_lag, min_clearance, drop_slack = consts[0], consts[1], consts[2], consts[3], \
        consts[4]
    R = H.shape[0]
    dummy = np.empty((1, 1, 3))
    orient_range(lo, hi, normal, ok, tilt_m, up_m, yaw_m, fwd_m, fraction, max_angle, snap, up_o, fwd_o)
    for i in range(lo, hi):
        r = rows[i]
        a = leg_start[r]
        c = leg_count[r]
        e = a + c
        up[r, 0], up[r, 1], up[r, 2] = up_o[i, 0], up_o[i, 1], up_o[i, 2]
        forward[r, 0], forward[r, 1], forward[r, 2] = fwd_o[i, 0], fwd_o[i, 1], fwd_o[i, 2]
        fx = _reduceat_sum(handle, a, e, 0, planted, False) / c
        fy = _reduceat_sum(handle, a, e, 1, planted, False) / c
        fz = _reduceat_sum(handle, a, e, 2, planted, False) / c
        feet[i, 0], feet[i, 1], feet[i, 2] = fx, fy, fz
        ux, uz = up[r, 0], up[r, 2]
        uy = max(up[r, 1], min_up_y)
        uy_out[i] = uy
        saved[i, 0], saved[i, 1], saved[i, 2] = ground_ref[r], ground_vel[r], ground_raw[r]
        saved_set[i] = ground_set[r]
        # the ground height under the body: the plane along up through the mean (planted) foot
        n_planted = 0.0
        for j in range(a, e):
            if planted[j]:
                n_planted += 1.0
        if height_all[r] or n_planted == 0.0:
            rx, ry, rz = fx, fy, fz
        else:
            div = max(n_planted, 1.0)
            rx = _reduceat_sum(handle, a, e, 0, planted, True) / div
            ry = _reduceat_sum(handle, a, e, 1, planted, True) / div
            rz = _reduceat_sum(handle, a, e, 2, planted, True) / div
        ox, oz = pos[r, 0] - rx, pos[r, 2] - rz
        raw = ry - (ox * ux + oz * uz) / uy
        base = raw
        if not height_all[r]:  # a critically damped filter of it (see systems.body.place_walkers)
            x, v, target = ground_ref[r], ground_vel[r], raw
            fresh = (not ground_set[r]) if filtered else True
            if filtered and dt > 0.0:
                cap = lead_rate * move_speed[r]
                prev = target if fresh else ground_raw[r]
                lead = min(max((target - prev) / dt, -cap), cap)
                e0 = x - (target - lead * dt)
                d0 = v - lead
                x = target + (e0 + (d0 + w * e0) * dt) * k
                v = lead + (d0 - w * (d0 + w * e0) * dt) * k
            x = min(max(x, target - ground_max_lag), target + ground_max_lag)
            if fresh:
                x = target
                v = 0.0
            ground_raw[r] = target
            ground_set[r] = True
            ground_ref[r], ground_vel[r] = x, v
            base = x
        # the search's bounds, along up over the ground, as body y values
        most = reach[a]
        for j in range(a + 1, e):
            most = max(most, reach[j])
        h0 = default_height[r]
        low = min(size[r, 1] * 0.5 + min_clearance, h0)
        high = max(min(h0 + max_step_height[a], 0.9 * most), h0)
        cand = base + h0 / uy
        candidate[i] = cand
        lower[i] = base + low / uy
        upper[i] = base + high / uy
        # the whole body's yaw box at the wanted height
        yaw_boxes(up, forward, yaw, size, 1, 1, rows[i:i + 1], False, dummy, dummy, whole, tilted)
        C[i, 0], C[i, 1], C[i, 2] = pos[r, 0] + 0.0, cand + 0.0, pos[r, 2] + 0.0
        Hf[i, 0], Hf[i, 1], Hf[i, 2] = whole[r, 0], whole[r, 1], whole[r, 2]
        hit = collide_one(C, yaw_m, Hf, i, H, R, gsize, data)
        hits[i] = hit
        if not hit:
            pos[r, 1] = cand
        # a centre over a drop deeper than a step below the feet
        step = max_step_height[a]
        y, got, _nx, _ny, _nz = down_one(pos[r, 0], fy + step, pos[r, 2], H, R, gsize, data, grid, start, items)
        below = y if got else -np.inf
        over = (not climb[r]) and (fy - below > step + drop_slack)
        drop[i] = over
        if not hit and not over:  # placed: this pose is the last valid one
            last_pos[r, 0], last_pos[r, 1], last_pos[r, 2] = pos[r, 0], pos[r, 1], pos[r, 2]
            last_yaw[r] = yaw[r]
            last_up[r, 0], last_up[r, 1], last_up[r, 2] = up[r, 0], up[r, 1], up[r, 2]
            blocked[r] = False


@twin(cost=ROW)
def _place(rows, leg_start, leg_count, handle, stepping, ground_normal, reach, max_step_height, up, forward, yaw,
           tilt, size, pos, default_height, height_all, climb, move_speed, ground_ref, ground_vel, ground_raw,
           ground_set, last_pos, last_yaw, last_up, blocked, fraction, max_angle, snap, filtered, dt, k, w, consts,
           line_min, H, gsize, data, grid, start, items, feet, uy_out, candidate, lower, upper, hits, drop, saved,
           saved_set):  # pragma: no cover - compiled
    """:func:`place_pose` on the Crowd's own arrays: the normals of every walker, then the rest of its pose."""
    m = rows.shape[0]
    s = up.shape[0]
    planted = np.empty(stepping.shape[0], np.bool_)
    for j in range(stepping.shape[0]):
        planted[j] = not stepping[j]
    m_all, vals_all, vecs_all = np.zeros(s), np.zeros((s, 3)), np.zeros((s, 3, 3))
    normal, line = np.empty((m, 3)), np.empty((m, 3))
    ok, ok2 = np.empty(m, np.bool_), np.zeros(m, np.bool_)
    tilt_m, yaw_m, up_m, fwd_m = np.empty(m), np.empty(m), np.empty((m, 3)), np.empty((m, 3))
    for i in range(m):
        r = rows[i]
        tilt_m[i], yaw_m[i] = tilt[r], yaw[r]
        for d in range(3):
            up_m[i, d], fwd_m[i, d] = up[r, d], forward[r, d]
    blocks = (m + BODY_BLOCK - 1) // BODY_BLOCK
    for b in prange(blocks):
        _normals_range(b * BODY_BLOCK, min(m, (b + 1) * BODY_BLOCK), rows, leg_start, leg_count, handle, planted,
                       ground_normal, up, line_min, m_all, vals_all, vecs_all, normal, ok, line, ok2)
    unknown = False  # a tilting body with no plane: then every unknown plane is its feet's line
    for i in range(m):
        if not ok[i] and tilt_m[i] > 0.0:
            unknown = True
    if unknown:
        for i in range(m):
            if not ok[i]:
                normal[i, 0], normal[i, 1], normal[i, 2] = line[i, 0], line[i, 1], line[i, 2]
                ok[i] = ok2[i]
    whole, tilted = np.empty((s, 3)), np.empty(s, np.bool_)
    up_o, fwd_o, C, Hf = np.empty((m, 3)), np.empty((m, 3)), np.empty((m, 3)), np.empty((m, 3))
    for b in prange(blocks):
        _place_range(b * BODY_BLOCK, min(m, (b + 1) * BODY_BLOCK), rows, leg_start, leg_count, handle, planted,
                     reach, max_step_height, up, forward, yaw, size, pos, default_height, height_all, climb,
                     move_speed, ground_ref, ground_vel, ground_raw, ground_set, last_pos, last_yaw, last_up,
                     blocked, normal, ok, tilt_m, up_m, yaw_m, fwd_m, fraction, max_angle, snap, filtered, dt, k,
                     w, consts, H, gsize, data, grid, start, items, whole, tilted, feet, uy_out, candidate, lower,
                     upper, hits, drop, saved, saved_set, up_o, fwd_o, C, Hf)


def place_pose(crowd, rows, ground, fraction, dt, *, ground_time, lead_rate, max_lag, min_up_y,
               min_clearance, drop_slack, max_angle, line_length=0.1):
    """Orient the walkers ``rows`` and place the ones that are free where they want to be (in ``crowd``).

    Parameters
    ----------
    crowd : the Crowd (its arrays are read and written in place)
    rows : (m,) int64, ascending, the walkers
    ground : systems.ground_service.Ground, the terrain and obstacles
    fraction : float or None
        Share of the angle between up and its goal turned this frame
        (``1 - exp(-dt / up_time)``); None snaps (a new spider).
    dt : float or None
        The frame's step; None snaps the height filter too.
    ground_time, lead_rate, max_lag, min_up_y, min_clearance, drop_slack, max_angle : float
        ``BODY`` and ``LEDGES`` settings (``max_angle``: ``frames.MAX_TURN``).
    line_length : float
        ``min_length`` of :func:`systems.frames.line_normals`.

    Returns
    -------
    feet : (m, 3) float64, the mean foot of each walker
    uy : (m,) float64, its new up_y, at least ``min_up_y``
    candidate, lower, upper : (m,) float64, the wanted body y and the search's bounds
    hits : (m,) bool, the whole yaw box collides at ``candidate``
    drop : (m,) bool, the centre stands over a drop deeper than a step
    saved : (m, 3) float64 and saved_set : (m,) bool
        ``ground_ref``, ``ground_vel``, ``ground_raw`` and ``ground_set`` as
        they were before this frame's filter step (to restore a refused pose).

    Writes ``crowd.up``, ``forward`` and the height filter's state of every
    walker; a walker with neither ``hits`` nor ``drop`` also gets its ``pos``
    y, ``last_pos``, ``last_yaw``, ``last_up`` and ``blocked`` False.
    """
    m = len(rows)
    feet, uy, candidate = np.empty((m, 3)), np.empty(m), np.empty(m)
    lower, upper = np.empty(m), np.empty(m)
    hits, drop = np.empty(m, np.bool_), np.empty(m, np.bool_)
    saved, saved_set = np.empty((m, 3)), np.empty(m, np.bool_)
    filtered = dt is not None
    step = float(dt) if filtered else 0.0
    w = 1.0 / ground_time
    k = float(np.exp(-w * step)) if filtered and step > 0.0 else 0.0
    consts = np.array([min_up_y, lead_rate, max_lag, min_clearance, drop_slack])
    c, p = crowd, ground.packed
    _place(m, rows, c.leg_start, c.leg_count, c.handle, c.stepping, c.ground_normal, c.reach, c.max_step_height,
           c.up, c.forward, c.yaw, c.tilt, c.size, c.pos, c.default_height, c.height_all, c.climb, c.move_speed,
           c.ground_ref, c.ground_vel, c.ground_raw, c.ground_set, c.last_pos, c.last_yaw, c.last_up, c.blocked,
           0.0 if fraction is None else float(fraction), float(max_angle), fraction is None, filtered, step, k, w,
           consts, (0.5 * line_length) ** 2, ground.heights, ground.size, p.data, p.grid, p.start, p.items,
           feet, uy, candidate, lower, upper, hits, drop, saved, saved_set)
    return feet, uy, candidate, lower, upper, hits, drop, saved, saved_set
