"""A walker on a top never falls: a drop deeper than max_step_height is an edge (docs/algorithms.md, Ledges).

Defaults: default_height 0.6, max_step_height 1, body 1 x 0.3 x 1.4, stop_distance 0.3.
"""

import numpy as np
import pytest

import judge
from helpers import box, ctx, level
from helpers import walk as walk_all
from arakne.systems.ledges import keep_targets_on_top, over_drop
from arakne.systems.tops import off_map, plan_from_top, top_region


def walk(make_sim, data, frames):
    sim, recs, info = walk_all(make_sim, data, frames)
    return sim, recs, info[0]


def rules(sim, recs):
    """Every walker frame rule (docs/algorithms.md): feet, bones (2 cm), the body box in its real frame, speed.

    The body's height is checked apart (it changes over a step).
    """
    return judge.all_walk_checks(recs, ctx(sim), skip_height=True)


def body_drops(recs):
    """Largest fall of the body in one frame (m)."""
    y = judge.arrays(recs)["body"][:, 1]
    return float(max(-np.diff(y).min(initial=0.0), 0.0))


TALL = box([0, 1, 0], [3, 2, 3])  # 2 m: twice max_step_height


@pytest.mark.slow
def test_on_a_tall_box_it_stays_on_top_and_says_the_ground_is_unreachable(make_sim):
    sim, recs, info = walk(make_sim, level({"position": [0, 0], "target": [0, 8]}, obstacles=[TALL], size=20), 600)
    assert rules(sim, recs) == []
    a = judge.arrays(recs)
    assert a["body"][:, 1].min() >= 2.0 + 0.45 and body_drops(recs) < 0.1  # never falls
    assert (a["handles"][:, :, 1] >= 2.0 - 1e-6).all()  # no foot ever goes down the drop
    assert info["unreachable"] and info["blocked_frames"] == 0
    end = np.array(info["end"])
    assert abs(end[0]) < 1.5 and 0.3 < end[2] < 1.5  # walked toward the target, stopped on the top
    assert np.ptp(a["body"][-60:, [0, 2]], axis=0).max() < 0.03  # and (all but) stands still there
    path = recs[-1]["spiders"][0]["path"]
    assert len(path) == 1 and abs(path[-1][1]) < 1.5  # the path ends on the top


@pytest.mark.slow
def test_straight_walker_on_a_tall_box_stops_blocked_at_the_edge(make_sim):
    """navigate off: the drop stops it as a wall would (blocked), it never walks off."""
    spider = {"position": [0, 0], "target": [0, 8], "mover": {"navigate": False}}
    sim, recs, info = walk(make_sim, level(spider, obstacles=[TALL], size=20), 300)
    assert rules(sim, recs) == []
    a = judge.arrays(recs)
    assert a["body"][:, 1].min() >= 2.45 and (a["handles"][:, :, 1] >= 2.0 - 1e-6).all()
    assert info["blocked"] and 1.2 < info["end"][2] <= 1.5  # its centre stops over the edge


@pytest.mark.slow
@pytest.mark.parametrize("pairs", [2, 4])
def test_down_a_ramp_off_a_tall_box(make_sim, pairs):
    """A ramp (rising along +z to the box's back edge) is the way down: it finds it and arrives."""
    ramp = {"shape": "ramp", "center": [0, 1, -4.5], "size": [2, 2, 5], "yaw": 0}
    spider = {"position": [0, 0.5], "target": [0, 8], "legs": {"pairs": pairs}}
    sim, recs, info = walk(make_sim, level(spider, obstacles=[box([0, 1, 0], [4, 2, 4]), ramp], size=24), 1400)
    assert rules(sim, recs) == []
    a = judge.arrays(recs)
    assert a["body"][:, 2].min() < -5.0  # went down the ramp at the back
    assert body_drops(recs) < 0.3
    assert not info["unreachable"] and info["blocked_frames"] <= 30
    assert info["distance_to_target"] <= sim.crowd.stop_distance[0] + 0.25, info


@pytest.mark.slow
def test_a_low_box_is_stepped_off(make_sim):
    sim, recs, info = walk(make_sim, level({"position": [0, 0], "target": [0, 6]},
                                           obstacles=[box([0, 0.25, 0], [3, 0.5, 3])], size=20), 700)
    assert rules(sim, recs) == []
    assert not info["unreachable"] and info["blocked_frames"] == 0
    assert info["distance_to_target"] <= sim.crowd.stop_distance[0] + 0.25, info
    assert judge.arrays(recs)["body"][-1, 1] == pytest.approx(0.6, abs=0.02)


@pytest.mark.slow
def test_stairs_down_from_a_top_off_the_map(make_sim):
    """2 m top, then a 1 m box, then the ground: each a step; the planner finds the stair."""
    obs = [TALL, box([0, 0.5, 3], [3, 1, 3])]
    sim, recs, info = walk(make_sim, level({"position": [0, -0.5], "target": [0, 8]}, obstacles=obs, size=20), 600)
    assert rules(sim, recs) == []
    assert not info["unreachable"] and info["blocked_frames"] == 0
    assert info["distance_to_target"] <= sim.crowd.stop_distance[0] + 0.25, info


@pytest.mark.slow
def test_along_a_raised_platform_edge(make_sim):
    """A 1.5 m platform 3 m wide; the spider walks 11 m along it 0.5 m from its edge (its feet reach past it)."""
    plat = box([0, 0.75, 0], [3, 1.5, 14])
    sim, recs, info = walk(make_sim, level({"position": [0.8, -5.5], "target": [1.0, 5.5]}, obstacles=[plat], size=24),
                           800)
    assert rules(sim, recs) == []
    a = judge.arrays(recs)
    assert a["body"][:, 1].min() >= 1.5 + 0.45 and (a["handles"][:, :, 1] >= 1.5 - 1e-6).all()
    assert not info["unreachable"] and info["blocked_frames"] == 0
    assert info["distance_to_target"] <= sim.crowd.stop_distance[0] + 0.25, info


# -- the pieces -----------------------------------------------------------------------


def test_targets_past_a_drop_are_pulled_onto_the_top(make_sim):
    sim = make_sim(level({"position": [0, 0], "target": [0, 8]}, obstacles=[TALL], size=20))
    c = sim.crowd
    points = c.target_pos.copy()
    far = np.flatnonzero(c.rest_local[:, 2] > 0)[0]
    points[far] = [0.0, 0.0, 2.5]  # on the ground past the front edge
    origins = points.copy()
    origins[:, 1] = 2.6
    hit = np.ones(len(points), bool)
    keep_targets_on_top(c, points, hit, origins, sim.terrain, sim.obstacles)
    assert points[far, 1] == pytest.approx(2.0) and abs(points[far, 2]) <= 1.5
    others = np.arange(len(points)) != far
    assert np.array_equal(points[others], c.target_pos[others])  # the rest untouched


def test_over_drop_only_past_more_than_a_step(make_sim):
    sim = make_sim(level({"position": [0, 0], "target": [0, 8]}, obstacles=[TALL], size=20))
    c = sim.crowd
    feet = np.array([2.0])
    assert not over_drop(c, feet, sim.terrain, sim.obstacles)[0]
    pos = c.pos.copy()
    pos[0, 2] = 1.6
    assert over_drop(c, feet, sim.terrain, sim.obstacles, pos)[0]
    assert not over_drop(c, np.array([0.9]), sim.terrain, sim.obstacles, pos)[0]  # a 0.9 m step


def test_top_region_and_plans_from_it(make_sim):
    sim = make_sim(level({"position": [0, 0], "target": [0, 8]}, obstacles=[TALL], size=20))
    sim.step()
    grid = next(iter(sim.pipeline.get("navigate").grids.values()))
    assert off_map(grid, (0.0, 0.0), 2.0, 1.0) and not off_map(grid, (0.0, 5.0), 0.0, 1.0)
    region, top = top_region(grid, sim.terrain, sim.obstacles, (0.0, 0.0), 2.0, 1.0)
    xz = grid.centre(np.argwhere(region))
    assert np.abs(xz).max() <= 1.5 and np.nanmax(np.abs(top - 2.0)) < 1e-9
    assert region.sum() == pytest.approx((3.0 / grid.cell) ** 2, rel=0.15)

    def on_map(_):
        raise AssertionError("no way down: the map is not planned on")

    corners, unreachable = plan_from_top(grid, sim.terrain, sim.obstacles, (0, 0), (0, 8), 2.0, 1.0,
                                         0.9, 0.85, on_map, 0.3)
    assert unreachable and len(corners) == 1 and abs(corners[0, 1]) < 1.5
    corners, unreachable = plan_from_top(grid, sim.terrain, sim.obstacles, (0, 0), (1.2, -1.0), 2.0, 1.0,
                                         0.9, 0.85, on_map, 0.3)
    assert not unreachable and np.allclose(corners, [[1.2, -1.0]])  # a goal on its own top
