"""The steering stage's fused kernel gives the bits of its steps one by one."""

import copy
import dataclasses
import math

import numpy as np
import pytest

from arakne.levels.generated import crowd_level
from arakne.systems.modes import modes_of
from arakne.systems.steering import steer_fused, steer_unfused

DT = 1 / 60


def crowd_arrays(crowd) -> dict:
    fields = (getattr(crowd, f.name) for f in dataclasses.fields(crowd))
    return {k: v.tobytes() + str(v.shape).encode() for k, v in zip((f.name for f in dataclasses.fields(crowd)), fields)
            if isinstance(v, np.ndarray)}


def staged_crowd(make_sim):
    """Twelve spiders set up so that every branch of the steering runs within a few frames.

    Two walk at each other; one with avoidance off walks into one that stands
    (its move is taken back); five stand packed round one final target (a
    crowd fills round it); one walks sideways (``facing``), one climbs
    (avoided, not moved), one walks off the terrain square (clipped), one
    turns at once (``turn_speed`` 0).
    """
    sim = make_sim(crowd_level(12, "plane"))
    sim.step()
    c = sim.crowd
    c.has_target[:] = True
    c.pos[0, [0, 2]], c.target[0], c.yaw[0] = (0.0, 0.0), (6.0, 0.0), math.pi / 2
    c.pos[1, [0, 2]], c.target[1], c.yaw[1] = (2.5, 0.05), (-6.0, 0.0), -math.pi / 2
    ring = [(0.0, 0.0), (1.8, 0.0), (-1.8, 0.0), (0.0, 1.8), (0.0, -1.8)]
    for s, (dx, dz) in zip(range(2, 7), ring):
        c.pos[s, [0, 2]] = (8.0 + dx, 6.0 + dz)
        c.target[s] = (8.0, 6.0)
        c.yaw[s] = math.atan2(-dx, -dz) if dx or dz else 0.0
    c.facing[7] = math.pi / 2
    c.climb[8] = True
    half = sim.terrain.size / 2.0
    c.pos[9, [0, 2]], c.target[9] = (half - 0.05, 0.0), (half + 5.0, 0.0)
    c.yaw[9] = math.pi / 2
    c.turn_speed[0] = 0.0
    c.pos[10, [0, 2]], c.has_target[10] = (-8.0, -6.0), False
    c.pos[11, [0, 2]], c.target[11], c.yaw[11], c.avoid[11] = (-8.0, -8.0), (-8.0, 0.0), 0.0, False
    c.corner[:] = c.target  # head straight for the targets (no plan)
    c.corner_final[:] = True
    c.corner_final[3] = False  # a corner on the way: no slowing there
    return sim, c, half


@pytest.mark.parametrize("planned", [True, False])
def test_fused_steering_gives_the_bits_of_the_steps(make_sim, planned):
    sim, crowd, half = staged_crowd(make_sim)
    if not planned:  # navigate has not run: the targets are headed for
        crowd.corner, crowd.corner_final = np.zeros((0, 2)), np.zeros(0, bool)
    a, b = copy.deepcopy(crowd), copy.deepcopy(crowd)
    held = crowded = clipped = 0
    for frame in range(40):
        before = a.pos[:, [0, 2]].copy()
        want = steer_unfused(a, modes_of(a), DT, half)
        got, count = steer_fused(b, DT, half)
        assert np.array_equal(got, want) and count == int(want.sum()), frame
        assert crowd_arrays(b) == crowd_arrays(a), frame
        goal = a.corner if planned else a.target
        moved = np.hypot(*(a.pos[:, [0, 2]] - before).T)
        held += int(np.sum((moved == 0.0) & a.has_target & ~a.climb & (np.hypot(*(before - goal).T) > 1.0)))
        crowded += int(np.sum(want & (np.hypot(*(a.pos[:, [0, 2]] - goal).T) >= a.stop_distance)))
        clipped += int(a.pos[9, 0] == half)
        assert np.array_equal(a.pos[8], crowd.pos[8])  # the climber is left to climb_steering
    assert held and crowded and clipped, (held, crowded, clipped)  # the branches did run



@pytest.mark.parametrize("facing", [0.0, 1.2])
def test_a_lone_spider_steers_as_the_steps_do(make_sim, facing):
    """One spider: the avoidance has no neighbour, its move still goes through it (the same bits)."""
    sim = make_sim(crowd_level(1, "plane"))
    sim.step()
    crowd = sim.crowd
    crowd.facing[0] = facing
    crowd.target[0] = crowd.corner[0] = (3.0, -2.0)
    a, b = copy.deepcopy(crowd), copy.deepcopy(crowd)
    half = sim.terrain.size / 2.0
    start = a.pos[0, [0, 2]].copy()
    for frame in range(120):
        want = steer_unfused(a, modes_of(a), DT, half)
        got, count = steer_fused(b, DT, half)
        assert np.array_equal(got, want) and count == int(want.sum()), frame
        assert crowd_arrays(b) == crowd_arrays(a), frame
    assert np.hypot(*(a.pos[0, [0, 2]] - start)) > 1.0  # it did walk


def test_moves_on_says_whether_next_waypoints_changes_anything():
    """The steering stage looks waypoints up only when an arrival sends someone on: the same answer as the look-up."""
    from arakne.components import Route
    from arakne.systems.walker_steer import moves_on
    from arakne.systems.waypoints import next_waypoints

    rng = np.random.default_rng(2)
    answers = set()
    for trial in range(300):
        s = int(rng.integers(1, 7))
        r = int(rng.integers(0, s + 1))  # spiders past the routes' rows have none
        count = rng.integers(0, 4, r)
        route = Route(points=rng.normal(size=(r, 3, 2)), count=count, loop_from=rng.integers(0, 2, r),
                      patrol=rng.random(r) < 0.4, own=count.copy(), shared=np.zeros((0, 2)))
        waypoint = np.minimum(rng.integers(0, 4, s), np.concatenate([np.maximum(count - 1, 0), np.zeros(s - r, int)]))
        arrived = rng.random(s) < 0.5
        target = np.full((s, 2), np.nan)  # a spider sent on gets a waypoint: a number
        next_waypoints(route, waypoint.copy(), target, arrived)
        says = moves_on(arrived, waypoint, route.count, route.patrol)
        assert says == (not np.isnan(target).all()), trial
        answers.add(says)
    assert answers == {True, False}
