"""Every foot stays within reach of its root: tiny step gaps, the terrain's edge."""

import numpy as np
import pytest

from arakne.game.level import load_level
from arakne.systems.frames import body_to_world
from arakne.systems.stepping import choose_steps, gait_violations


def worst_reach(sim, frames):
    """Largest foot-to-root distance over chain length, and the body's worst overshoot of the square."""
    worst, outside = 0.0, -np.inf
    half = sim.terrain.size / 2.0
    for _ in range(frames):
        sim.step(1 / 60)
        c = sim.crowd
        assert not gait_violations(c.stepping, c.opp, c.front).any()
        roots = body_to_world(c.pos, c.up, c.forward, c.root_local, c.spider)
        worst = max(worst, float((np.linalg.norm(c.handle - roots, axis=1) / c.reach).max()))
        outside = max(outside, float(np.abs(c.pos[:, [0, 2]]).max() - half))
    return worst, outside


@pytest.mark.slow
@pytest.mark.parametrize("gap", [0.01, 0.001])
def test_tiny_step_gap_starves_no_leg(make_sim, gap):
    level = load_level("playground")
    spiders = [s.model_copy(update={"legs": s.legs.model_copy(update={"step_gap": gap})})
               for s in level.spiders]
    sim = make_sim(level.model_copy(update={"spiders": spiders}))
    worst, _ = worst_reach(sim, 900)
    assert worst <= 1.0, worst
    assert np.all(sim.crowd.steps > 100)


@pytest.mark.slow
@pytest.mark.parametrize("start, heading, target", [([9.5, 0.0], 90, [9.9, 5.0]),
                                                     ([9.9, 9.9], 45, [9.9, -9.9])])
def test_spider_at_the_terrain_edge(make_sim, start, heading, target):
    sim = make_sim({"format": 1, "terrain": {"kind": "plane", "size": 20},
                    "spiders": [{"position": start, "heading": heading, "target": target}]})
    worst, outside = worst_reach(sim, 600)
    assert worst <= 1.0, worst
    assert outside <= 1e-9  # the body stays on the square
    c = sim.crowd
    assert np.hypot(*(c.pos[0, [0, 2]] - target)) < 0.5 * np.hypot(*np.subtract(start, target))


def test_an_overdue_leg_holds_its_neighbours_back():
    # one side of a 3-pair spider: rows 0, 2, 4 (front to back), opposite legs 1, 3, 5
    opp = np.array([1, 0, 3, 2, 5, 4])
    front = np.array([-1, -1, 0, 1, 2, 3])
    back = np.array([2, 3, 4, 5, -1, -1])
    gap = np.full(6, 0.01)
    stepping = np.array([False, False, True, False, False, False])  # leg 2 in the air
    lag = np.array([0.05, 0.02, 0.0, 0.9, 0.03, 0.02])  # leg 3 is far behind but its opposite is up
    start = choose_steps(lag, gap, stepping, opp, front, back, np.full(6, 1.0))
    assert not start[1] and not start[5]  # 3's planted neighbours wait for it
    stepping[2] = False  # leg 2 landed: leg 3 goes first
    start = choose_steps(lag, gap, stepping, opp, front, back, np.full(6, 1.0))
    assert start[3] and not start[1] and not start[2] and not start[5]
