"""The body stage's avoidance search, as a kernel and on a crowd."""

import numpy as np
import pytest

from arakne.systems.body import search_heights
from arakne.systems.params import BODY

AVOID_STEP = BODY.avoid_step
from arakne.systems.collide import boxes_collide


def test_search_order_is_down_then_up_in_015_steps():
    h, valid = search_heights(np.array([1.0]), np.array([0.6]), np.array([1.5]))
    tried = h[0][valid[0]]
    assert tried[0] == 1.0
    assert np.allclose(tried[1:3], [1.0 - AVOID_STEP, 1.0 - 2 * AVOID_STEP])
    downs = tried[1:][tried[1:] < 1.0]
    ups = tried[1:][tried[1:] > 1.0]
    assert downs.min() >= 0.6 - 1e-9 and ups.max() <= 1.5 + 1e-9
    assert np.all(np.diff(downs) < 0) and np.all(np.diff(ups) > 0)
    assert list(tried[1:]).index(ups[0]) > list(tried[1:]).index(downs[-1])  # all downs come first


def test_bounds_respected_per_row():
    h, valid = search_heights(np.array([1.0, 2.0]), np.array([0.9, 1.0]), np.array([1.1, 3.0]))
    assert set(np.round(h[0][valid[0]], 6)) == {1.0}  # no 0.15 step fits in either direction
    assert (h[1][valid[1]] >= 1.0 - 1e-9).all() and (h[1][valid[1]] <= 3.0 + 1e-9).all()


def _crowd_sim(make_sim, obstacles, target=(0, 8)):
    return make_sim({"format": 1, "terrain": {"kind": "plane", "size": 30}, "obstacles": obstacles,
                     "spiders": [{"position": [0, -6], "heading": 0, "target": list(target),
                                  "mover": {"navigate": False}}]})  # the body stage alone


def test_free_body_sits_at_mean_feet_plus_default_height(make_sim):
    sim = _crowd_sim(make_sim, [])
    sim.step()
    c = sim.crowd
    assert c.pos[0, 1] == pytest.approx(c.handle[:, 1].mean() + 0.6)
    assert not c.blocked[0]


def test_blocked_body_returns_to_its_last_valid_pose(make_sim):
    sim = _crowd_sim(make_sim, [{"shape": "box", "center": [0, 1.5, -4.5], "size": [8, 3, 0.4]}])
    c = sim.crowd
    for _ in range(200):
        before = c.pos.copy(), c.yaw.copy()
        sim.step()
        if c.blocked[0]:
            assert np.array_equal(c.pos, c.last_pos) and c.speed[0] == 0.0
            break
    assert c.blocked[0]
    ob = sim.obstacles
    assert not boxes_collide(c.pos, c.yaw, c.size * 0.5, sim.terrain.heights, sim.terrain.size, ob).any()


def test_search_finds_the_gap_under_a_low_bar(make_sim):
    sim = _crowd_sim(make_sim, [{"shape": "box", "center": [0, 0.9, -6], "size": [4, 0.4, 4]}])
    c = sim.crowd
    sim.step()
    # normal height 0.6 (top 0.75) hits the bar bottom at 0.7: the body went down a step or more
    assert c.pos[0, 1] + 0.15 <= 0.7 + 1e-9 and not c.blocked[0]
    rise = c.pos[0, 1] - c.handle[:, 1].mean()  # feet lead the body: some are already lifting
    assert rise == pytest.approx(0.6 - AVOID_STEP * round((0.6 - rise) / AVOID_STEP))


@pytest.mark.slow
def test_a_hundred_spiders_keep_every_rule_on_hills(make_sim):
    from arakne.systems.raycast import cast_down
    from arakne.systems.stepping import gait_violations

    spiders = [{"position": [-18 + 4 * (i % 10), -18 + 4 * (i // 10)], "heading": 0,
                "target": [-18 + 4 * (i % 10), -18 + 4 * (i // 10) + 8]} for i in range(100)]
    sim = make_sim({"format": 1, "terrain": {"kind": "noise", "size": 60, "resolution": 128, "seed": 2},
                    "spiders": spiders})
    c = sim.crowd
    reach = c.lengths.sum(axis=1)
    prev_h, prev_st = c.handle.copy(), c.stepping.copy()
    for f in range(400):
        sim.step()
        assert not gait_violations(c.stepping, c.opp, c.front).any()
        planted = ~c.stepping & ~prev_st
        assert np.linalg.norm(c.handle - prev_h, axis=1)[planted].max(initial=0) < 1e-3
        bones = np.linalg.norm(np.diff(c.joints, axis=1), axis=2)
        assert np.allclose(bones, c.lengths, rtol=1e-3)
        rd = np.linalg.norm(c.handle - c.joints[:, 0], axis=1)
        ok = rd < reach - 1e-6
        assert np.linalg.norm(c.joints[:, -1] - c.handle, axis=1)[ok].max() < 0.01
        if f % 20 == 0:
            pts = c.handle[~c.stepping]
            g, hit, _ = cast_down(pts + [0, 0.05, 0], sim.terrain.heights, sim.terrain.size, sim.obstacles)
            assert np.abs(pts[:, 1] - g[:, 1])[hit].max() < 0.03
        prev_h, prev_st = c.handle.copy(), c.stepping.copy()
    assert (c.pos[:, 2] > np.array([s["position"][1] for s in spiders]) + 4).all()


def test_huge_legs_bound_the_height_search(make_sim):
    MAX_SEARCH = BODY.max_search

    h, valid = search_heights(np.array([1.0, 5.0]), np.array([0.5, 0.0]), np.array([2.0, 20_000.0]))
    assert h.shape[1] <= 1 + 2 * MAX_SEARCH
    assert h[1, valid[1]].max() == pytest.approx(20_000.0)  # the whole span, in coarser steps
    assert h[0, 1] == pytest.approx(1.0 - AVOID_STEP)  # the other spider keeps its fine step
    h, _ = search_heights(np.array([1.0]), np.array([0.6]), np.array([1.5]))
    assert np.allclose(np.diff(h[0, :3]), -AVOID_STEP)  # ordinary spans keep the report's step
    # spiders with 800 m legs inside a slab: built and stepped without 10^5 heights each
    spiders = [{"position": [i - 5.0, 0.0], "legs": {"segments": [400, 400], "max_step_height": 500}}
               for i in range(10)]
    sim = make_sim({"format": 1, "terrain": {"kind": "plane", "size": 30}, "spiders": spiders,
                    "obstacles": [{"shape": "box", "center": [0, 0.3, 0], "size": [30, 0.6, 30]}]})
    sim.step(1 / 60)
    assert np.isfinite(sim.crowd.pos).all()
