"""Levels and obstacle sets made by code: the benchmarks' scenes, which the tests walk too.

- :func:`crowd_level`: n spiders of 4 pairs on a grid, all walking across a plane or hills;
- :func:`posts_level`: such a crowd among thin posts scattered over a plane (a forest);
- :func:`walled`: walls for the planner, a long one across, a U and scattered segments;
- :func:`mixed_obstacles`: obstacles of every shape spread over the terrain square.

Every one is seeded: the same arguments give the same level.
"""

from __future__ import annotations

import math

import numpy as np

from arakne.components import Obstacles


def crowd_level(n: int, terrain: str, tilt: float = 1.0) -> dict:
    """n spiders of 4 pairs on a grid 3.2 m apart, all walking across the map ("plane" or "noise")."""
    side = math.ceil(math.sqrt(n))
    size = max(30.0, side * 3.2 + 16.0)
    spiders = []
    for i in range(n):
        x = -side * 1.6 + 3.2 * (i % side) + 1.6
        z = -side * 1.6 + 3.2 * (i // side) + 1.6
        lim = size / 2 - 1.0
        spiders.append({"position": [x, z], "heading": 0, "body": {"tilt": tilt},
                        "target": [x, max(-lim, min(lim, z + size * 0.25))]})
    t = {"kind": terrain, "size": size, "resolution": 256 if terrain == "noise" else 2}
    if terrain == "noise":
        t["noise"] = {"amplitude": 1.2, "octaves": 5}
    return {"format": 1, "name": f"{n} spiders on {terrain}", "terrain": t, "spiders": spiders}


def posts_level(n: int, posts: int, seed: int = 1) -> dict:
    """:func:`crowd_level` on a plane with ``posts`` thin posts (cylinders 1.2 m high) scattered over it."""
    level = crowd_level(n, "plane")
    size = level["terrain"]["size"]
    xz = np.random.default_rng(seed).uniform(-size / 2 + 2, size / 2 - 2, (posts, 2))
    level["obstacles"] = [{"shape": "cylinder", "center": [float(x), 0.6, float(z)], "radius": 0.25,
                           "height": 1.2} for x, z in xz]
    level["name"] = f"{n} spiders among {posts} posts"
    return level


def walled(size: float, seed: int = 1) -> Obstacles:
    """Walls 2 m high on a ``size`` m square: a long one across, a U, and scattered segments (seeded)."""
    rng = np.random.default_rng(seed)
    rows = [[0.0, 1.0, 0.0, 0.3 * size, 1.0, 0.25, 0.0],  # 60 % of the side, open at both ends
            [0.25 * size, 1.0, -0.25 * size, 0.1 * size, 1.0, 0.25, 0.0],
            [0.15 * size, 1.0, -0.32 * size, 0.25, 1.0, 0.07 * size, 0.0],
            [0.35 * size, 1.0, -0.32 * size, 0.25, 1.0, 0.07 * size, 0.0]]
    for _ in range(int(size / 4)):
        x, z = rng.uniform(-0.45 * size, 0.45 * size, 2)
        rows.append([x, 1.0, z, rng.uniform(1, 4), 1.0, 0.25, rng.uniform(0, math.pi)])
    return Obstacles(boxes=np.array(rows))


def mixed_obstacles(n: int = 50, size: float = 40.0, seed: int = 0) -> Obstacles:
    """n obstacles, a quarter of each shape, spread over the terrain square."""
    rng = np.random.default_rng(seed)
    q = [n // 4 + (1 if i < n % 4 else 0) for i in range(4)]
    s = 0.45 * size

    def centres(m):
        return np.column_stack([rng.uniform(-s, s, m), rng.uniform(0.0, 2.5, m), rng.uniform(-s, s, m)])

    return Obstacles(
        boxes=np.column_stack([centres(q[0]), rng.uniform(0.3, 1.5, (q[0], 3)), rng.uniform(-math.pi, math.pi, q[0])]),
        ramps=np.column_stack([centres(q[1]), rng.uniform(0.3, 1.5, (q[1], 3)), rng.uniform(-math.pi, math.pi, q[1])]),
        spheres=np.column_stack([centres(q[2]), rng.uniform(0.3, 1.5, q[2])]),
        cylinders=np.column_stack([centres(q[3]), rng.uniform(0.3, 1.5, (q[3], 2))]),
    )
