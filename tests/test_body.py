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


def _crowd_sim(make_sim, obstacles, target=(0, 8), body=None):
    return make_sim({"format": 1, "terrain": {"kind": "plane", "size": 30}, "obstacles": obstacles,
                     "spiders": [{"position": [0, -6], "heading": 0, "target": list(target),
                                  "body": body or {}, "mover": {"navigate": False}}]})  # the body stage alone


def test_free_body_sits_at_mean_feet_plus_default_height(make_sim):
    sim = _crowd_sim(make_sim, [], body={"height_from": "all"})
    c = sim.crowd
    rose = False
    for _ in range(30):
        sim.step()
        assert c.pos[0, 1] == pytest.approx(c.handle[:, 1].mean() + 0.6)
        rose |= c.pos[0, 1] > 0.65
    assert rose and not c.blocked[0]  # swinging feet included: it rose with them


def test_planted_body_sits_over_its_planted_feet(make_sim):
    sim = _crowd_sim(make_sim, [])
    c = sim.crowd
    lifted = False
    for _ in range(40):
        sim.step()
        assert c.pos[0, 1] == pytest.approx(c.handle[~c.stepping, 1].mean() + 0.6)
        lifted |= c.handle[c.stepping, 1].max(initial=0.0) > 0.1
    assert lifted and not c.blocked[0]  # feet in the air did not lift the body


def _flat_walk(make_sim, height_from, speed=2.0, frames=300, pairs=4):
    sim = make_sim({"format": 1, "terrain": {"kind": "plane", "size": 60},
                    "spiders": [{"position": [0, -25], "heading": 0, "target": [0, 25],
                                 "body": {"height_from": height_from}, "legs": {"pairs": pairs},
                                 "mover": {"move_speed": speed}}]})
    ys = []
    for _ in range(frames):
        sim.step()
        ys.append(sim.crowd.pos[0, 1])
    return np.array(ys), sim.crowd.pos[0, 2] + 25


def test_planted_body_does_not_bob_on_flat_ground(make_sim):
    ys, walked = _flat_walk(make_sim, "planted")
    assert walked > 6.0  # it walked at about 2 m/s
    assert np.ptp(ys[60:]) <= 0.02  # after the first second (issue 25: 2 cm)
    ys_all, _ = _flat_walk(make_sim, "all")
    assert np.ptp(ys_all[60:]) > 0.08  # the report's formula bobs with each step (about 15 cm)


def test_planted_body_keeps_its_height_over_planted_feet_on_hills(make_sim):
    import judge
    from helpers import run_records

    sim = make_sim({"format": 1, "terrain": {"kind": "noise", "size": 60, "resolution": 128, "seed": 3,
                                             "noise": {"amplitude": 2.0}},
                    "spiders": [{"position": [0, -20], "heading": 0, "target": [0, 20]}]})
    recs = run_records(sim, 400)
    a = judge.arrays(recs)
    assert a["body"][-1, 2] > -10.0  # it walked up and down hills
    err = np.abs(judge.height_along_up(a)[30:] - 0.6)
    assert err.max() <= 0.035 and np.median(err) <= 0.01  # no lag on slopes beyond the filter's cap
    ctx = {"spec": sim.specs[0], "terrain": sim.terrain, "obstacles": sim.obstacles}
    assert judge.all_walk_checks(recs, ctx) == []  # every rule, the planted height (5 cm) included


def test_search_finds_the_gap_under_a_low_bar(make_sim):
    sim = _crowd_sim(make_sim, [{"shape": "box", "center": [0, 0.9, -6], "size": [4, 0.4, 4]}])
    c = sim.crowd
    sim.step()
    # normal height 0.6 (top 0.75) hits the bar bottom at 0.7: the body went down a step or more
    assert c.pos[0, 1] + 0.15 <= 0.7 + 1e-9 and not c.blocked[0]
    rise = c.pos[0, 1] - c.handle[~c.stepping, 1].mean()  # over the planted feet (some are already lifting)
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
