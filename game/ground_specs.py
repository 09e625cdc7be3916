"""The ground of a level as components: the Terrain and the Obstacles, and feet carried by moved obstacles."""

from __future__ import annotations

import math
from typing import Iterable

import numpy as np
from arakne.components import NoiseSettings, Obstacles, Terrain


def terrain_from_spec(spec) -> Terrain:
    """The level's terrain, its heightfield generated (version 1, not dirty)."""
    from arakne.systems.terrain import regenerate

    n = spec.noise
    terrain = Terrain(kind=spec.kind, size=float(spec.size), resolution=int(spec.resolution),
                      seed=int(spec.seed),
                      noise=NoiseSettings(amplitude=n.amplitude, frequency=n.frequency,
                                          octaves=n.octaves, persistence=n.persistence,
                                          lacunarity=n.lacunarity, min_value=n.min_value,
                                          strength=n.strength, offset=tuple(n.offset)))
    if spec.kind == "heightmap":
        if spec.grid is None:  # a level made without parse_level: read its grid now
            from arakne.game.level.checks import terrain_problems

            problems = terrain_problems(spec)
            if problems:
                raise problems[0]
        terrain.grid = spec.grid
        terrain.resolution = int(spec.grid.shape[0])
    regenerate(terrain)
    return terrain


def obstacles_from_specs(specs: Iterable) -> Obstacles:
    boxes, ramps, spheres, cylinders = [], [], [], []
    for ob in specs:
        c = list(map(float, ob.center))
        if ob.shape in ("box", "ramp"):
            row = c + [s / 2.0 for s in ob.size] + [math.radians(ob.yaw)]
            (boxes if ob.shape == "box" else ramps).append(row)
        elif ob.shape == "sphere":
            spheres.append(c + [float(ob.radius)])
        elif ob.shape == "cylinder":
            cylinders.append(c + [float(ob.radius), float(ob.height) / 2.0])
    arr = lambda rows, w: np.array(rows, dtype=np.float64).reshape(len(rows), w)
    return Obstacles(boxes=arr(boxes, 7), ramps=arr(ramps, 7), spheres=arr(spheres, 4),
                     cylinders=arr(cylinders, 5))


def carry_feet(crowd, old: Obstacles, new: Obstacles) -> None:
    """Planted feet of ``crowd`` on an obstacle that moved from ``old`` to ``new`` move with it (in place)."""
    c = crowd
    feet = np.flatnonzero(~c.stepping)
    if feet.size == 0:
        return
    p = c.handle[feet]
    moved = np.zeros((len(feet), 3))
    done = np.zeros(len(feet), bool)
    margin = 0.05
    for name in ("boxes", "ramps", "spheres", "cylinders"):
        a, b = getattr(old, name), getattr(new, name)
        if a.shape != b.shape:
            continue
        for i in np.flatnonzero(np.any(a != b, axis=1)):
            o, n = a[i], b[i]
            d = p - o[:3]
            if name in ("boxes", "ramps"):
                co, so = math.cos(o[6]), math.sin(o[6])
                lx, lz = d[:, 0] * co - d[:, 2] * so, d[:, 0] * so + d[:, 2] * co
                on = ((np.abs(lx) <= o[3] + margin) & (np.abs(d[:, 1]) <= o[4] + margin)
                      & (np.abs(lz) <= o[5] + margin))
                cn, sn = math.cos(n[6]), math.sin(n[6])
                to = np.column_stack([n[0] + lx * cn + lz * sn, n[1] + d[:, 1], n[2] - lx * sn + lz * cn])
            elif name == "spheres":
                on = np.linalg.norm(d, axis=1) <= o[3] + margin
                to = p + (n[:3] - o[:3])
            else:
                on = (np.hypot(d[:, 0], d[:, 2]) <= o[3] + margin) & (np.abs(d[:, 1]) <= o[4] + margin)
                to = p + (n[:3] - o[:3])
            on &= ~done
            moved[on] = (to - p)[on]
            done |= on
    if done.any():
        rows = feet[done]
        c.handle[rows] += moved[done]
        c.step_from[rows] += moved[done]


def replace_heights(crowd, terrain, heights) -> None:
    """Make ``heights`` (a checked grid) the terrain's heightfield now; planted feet on the old
    surface (within 3 cm) follow the new one, with their steps' starts (in place)."""
    from arakne.systems.terrain_gen import height_at

    t, c = terrain, crowd
    feet = np.flatnonzero(~c.stepping)
    if feet.size:
        p = c.handle[feet]
        old_h = height_at(t.heights, t.size, p[:, 0], p[:, 2])
        on = np.abs(p[:, 1] - old_h) <= 0.03
        new_h = height_at(heights, t.size, p[:, 0], p[:, 2])
        rows = feet[on]
        dy = (new_h - old_h)[on]
        c.handle[rows, 1] += dy
        c.step_from[rows, 1] += dy
    t.kind = "heightmap"
    t.grid = heights
    t.resolution = int(heights.shape[0])
    t.heights = heights.copy()
    t.version += 1
    t.dirty = False
