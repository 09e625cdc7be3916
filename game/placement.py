"""Where a spider starts: the ground under its spawn point, the top it stands on, the step aside.

The geometry every spawn uses, a level's spiders at the start and a game's
``Simulation.spawn`` at run time alike.
"""

from __future__ import annotations

import numpy as np

from arakne.systems.params import SPAWN


def spawn_ground(terrain, obstacles, specs, xz: np.ndarray, yaw) -> np.ndarray:
    """(s,) ground y under each spawn point: the terrain, or the top of the obstacle it stands in.

    A spider whose level body over the terrain would be inside an
    obstacle even fully ducked (its position is on a box, a rock...)
    starts on the highest surface there instead; one that fits (under a
    table, ducking under a low bar) stays below.  One whose centre is
    beside a solid its body still overlaps (a wall by its side) steps
    aside, the least way that frees it (``xz`` is moved in place).
    ``specs`` are the spiders' SpiderSpecs, one per row of ``xz``.
    """
    from arakne.systems import ground_service

    t = terrain
    g = ground_service.ground(terrain, obstacles)
    ground = g.height(xz[:, 0], xz[:, 1])
    if len(xz) == 0 or obstacles is None:
        return ground
    sizes = np.array([[sp.body.width, sp.body.thickness, sp.body.length] for sp in specs], np.float64)
    from arakne.systems.body import lowest_height

    ducked = lowest_height(sizes[:, 1], [sp.body.default_height for sp in specs])
    centers = np.column_stack([xz[:, 0], ground + ducked, xz[:, 1]])  # as low as the body may duck
    up = np.tile([0.0, 1.0, 0.0], (len(xz), 1))
    yaw = np.asarray(yaw, np.float64)
    fwd = np.column_stack([np.sin(yaw), np.zeros_like(yaw), np.cos(yaw)])
    inside = g.box_depth(centers, up, fwd, sizes * 0.5) > 0.01
    if inside.any():
        origins = np.column_stack([xz[:, 0], np.full(len(xz), 1e4), xz[:, 1]])  # above every solid
        hit_pts, hit, _ = g.down(origins[inside])
        ground[inside] = np.where(hit, hit_pts[:, 1], ground[inside])
        # a body whose centre is beside a solid it still overlaps (a wall by its side)
        # starts on the highest surface under its footprint
        rows = np.flatnonzero(inside)
        centers[rows, 1] = ground[rows] + ducked[rows]
        still = rows[g.solids.box_depth(centers[rows], up[rows], fwd[rows],
                                        sizes[rows] * 0.5) > 0.01]  # the obstacles only: a slope is no wall
        if still.size:
            ground[still] = step_aside(terrain, obstacles, xz, still, up, fwd, sizes, ducked)
    return ground


def step_aside(terrain, obstacles, xz, rows, up, fwd, sizes, ducked) -> np.ndarray:
    """Move the spawn points ``xz[rows]`` (in place) the least way that frees their bodies; their ground.

    ``SPAWN.aside_directions`` level directions, steps of ``SPAWN.aside_step``
    up to ``SPAWN.aside_max``; ties go to the first direction.  A spider with
    no free place that near starts on the highest surface under its
    footprint, where it stands.
    """
    from arakne.systems import ground_service
    from arakne.systems.frames import level_directions

    t = terrain
    gr = ground_service.ground(terrain, obstacles)
    dirs = level_directions(SPAWN.aside_directions)[:, [0, 2]]
    steps = np.arange(1, int(round(SPAWN.aside_max / SPAWN.aside_step)) + 1) * SPAWN.aside_step
    out = np.empty(len(rows))
    half = t.size / 2.0
    for i, r in enumerate(rows):  # once per spider stuck in a solid at spawn
        cand = xz[r] + (steps[:, None, None] * dirs[None]).reshape(-1, 2)  # step-major
        cand = cand[(np.abs(cand) <= half).all(axis=1)]
        g = gr.height(cand[:, 0], cand[:, 1])
        centers = np.column_stack([cand[:, 0], g + ducked[r], cand[:, 1]])
        n = len(cand)
        depth = gr.solids.box_depth(centers, np.tile(up[r], (n, 1)), np.tile(fwd[r], (n, 1)),
                                    np.tile(sizes[r] * 0.5 + SPAWN.aside_room, (n, 1)))
        free = np.flatnonzero(depth <= 0.0)
        if free.size:
            xz[r] = cand[free[0]]
            out[i] = g[free[0]]
        else:
            out[i] = footprint_top(terrain, obstacles, xz[r:r + 1], fwd[r:r + 1], sizes[r:r + 1])[0]
    return out


def footprint_top(terrain, obstacles, xz, fwd, sizes) -> np.ndarray:
    """(m,) the highest surface under each body's footprint (its centre, corners and edge midpoints)."""
    from arakne.systems import ground_service

    left = np.column_stack([fwd[:, 2], np.zeros(len(fwd)), -fwd[:, 0]])
    a, b = np.meshgrid([-0.5, 0.0, 0.5], [-0.5, 0.0, 0.5])
    pts = (np.column_stack([xz[:, 0], np.zeros(len(xz)), xz[:, 1]])[:, None, :]
           + (a.ravel()[None, :, None] * sizes[:, None, 0:1]) * left[:, None, :]
           + (b.ravel()[None, :, None] * sizes[:, None, 2:3]) * fwd[:, None, :])  # (m, 9, 3)
    pts[..., 1] = 1e4
    hit_pts, hit, _ = ground_service.ground(terrain, obstacles).down(pts.reshape(-1, 3))
    y = np.where(hit, hit_pts[:, 1], -np.inf).reshape(len(xz), -1)
    return y.max(axis=1)
