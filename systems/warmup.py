"""Load (or compile, the first time on a machine) every numba kernel at once.

One place for warming up, so that kernel modules never import each other for
it: ``warmup()`` calls each kernel once on tiny inputs, serial and parallel.
"""

from __future__ import annotations

import numpy as np

__all__ = ["warmup", "ground"]


def ground() -> None:
    """The ground kernels: terrain generation and lookup, rays, box overlap, solids."""
    from arakne.systems import collide, raycast, solids, terrain_gen
    from arakne.systems.ground_data import PARALLEL_MIN, sample_obstacles

    ob = sample_obstacles()
    h = np.zeros((3, 3))
    terrain_gen.heightfield("noise", 4.0, 4, 0, None)
    terrain_gen.height_at(h, 4.0, np.zeros(1), np.zeros(1))
    down = np.array([0.0, -1.0, 0.0])
    for n in (1, PARALLEL_MIN):
        o = np.zeros((n, 3))
        o[:, 1] = 2.0
        raycast.cast_down(o, h, 4.0, ob)
        raycast.cast_rays(o, np.tile(down, (n, 1)), h, 4.0, ob, 10.0)
        collide.boxes_collide(o, np.zeros(n), np.full((n, 3), 0.5), h, 4.0, ob)
        solids.cast_rays(o, down, 10.0, h, 4.0, ob)
    collide.terrain_max_in_box(np.zeros((1, 3)), np.zeros(1), np.full((1, 3), 0.5), h, 4.0)
    p = np.array([[0.0, 2.0, 0.0]])
    solids.signed_distance(p, h, 4.0, ob)
    solids.segment_penetration(p, p + 1.0, h, 4.0, ob)
    solids.box_penetration(p, [[0.0, 1.0, 0.0]], [[0.0, 0.0, 1.0]], [0.5, 0.15, 0.7], h, 4.0, ob)


def warmup() -> None:
    """Every kernel: the ground's and the IK solver's."""
    from arakne.systems import fabrik

    ground()
    fabrik.warmup()
