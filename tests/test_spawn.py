"""Where a spider starts: over the terrain, or on top of the obstacle its position is in."""

from __future__ import annotations

import judge
import numpy as np
import pytest
from helpers import level


def one(obstacles, pos=(0.0, 0.0), **spider):
    """A 20 m plane with these obstacles and one spider placed at ``pos``."""
    return level(dict({"position": list(pos)}, **spider), obstacles=obstacles, size=20)


@pytest.mark.slow
def test_a_spider_placed_in_a_box_starts_on_its_top(make_sim):
    sim = make_sim(one([{"shape": "box", "center": [0, 0.75, 0], "size": [4, 1.5, 4], "yaw": 30}]))
    c = sim.crowd
    assert c.pos[0, 1] > 1.5 + 0.3  # the body over the top, not in the box
    sd = judge._sd(c.joints[:, -1], sim.terrain, sim.obstacles)
    assert np.abs(sd).max() < 0.03  # every foot on a surface
    assert (c.joints[:, -1, 1] > 1.5 - 0.03).all()  # on the box's top, well inside its footprint
    for _ in range(30):
        sim.step()
    assert not c.blocked[0]


def test_a_spider_under_a_table_stays_under_it(make_sim):
    sim = make_sim(one([{"shape": "box", "center": [0, 2.5, 0], "size": [4, 0.3, 4]}]))
    assert abs(sim.crowd.pos[0, 1] - 0.6) < 0.05


def test_a_spider_in_a_sphere_starts_on_it(make_sim):
    sim = make_sim(one([{"shape": "sphere", "center": [0, 0.0, 0], "radius": 1.0}]))
    assert sim.crowd.pos[0, 1] > 1.0


def test_a_spider_beside_a_wall_it_overlaps_steps_aside_not_inside(make_sim):
    """Found on a random level: the centre beside a thin wall, the body box through it; it started inside and stuck."""
    from arakne.systems.solids import box_penetration

    wall = {"shape": "box", "center": [0.4, 0.9, 0], "size": [0.3, 1.8, 3.0]}  # 0.25..0.55 in x
    sim = make_sim(one([wall], target=[-6.0, 0.0]))
    c, t = sim.crowd, sim.terrain
    depth = box_penetration(c.pos, c.up, c.forward, 0.5 * c.size, t.heights, t.size, sim.obstacles)
    assert depth.max() <= 0.01
    assert abs(c.pos[0, 1] - 0.6) < 0.05  # on the ground beside the wall, not on its top
    assert 0.25 < np.hypot(c.pos[0, 0], c.pos[0, 2]) < 0.4 and c.pos[0, 0] < 0  # the least way out: away from it
    start = c.pos.copy()
    for _ in range(120):
        sim.step()
    assert np.linalg.norm(c.pos[0, [0, 2]] - start[0, [0, 2]]) > 0.5  # it walks off, toward its target
