"""The spider on uneven ground: hills, platforms, ramps, bars and walls."""

import numpy as np
import pytest

import judge
from helpers import box, ctx, level, run_records, spider
from arakne.systems.collide import boxes_collide
from arakne.systems.stepping import gait_violations


def body_hits(sim, a):
    half = np.repeat(sim.crowd.size[:1] * 0.5, len(a["body"]), axis=0)
    return boxes_collide(a["body"], a["yaw"], half, sim.terrain.heights, sim.terrain.size,
                         sim.obstacles)


@pytest.mark.slow
def test_climbs_a_platform_and_comes_down(make_sim):
    sim = make_sim(level(spider((0, -6), (0, 8)), obstacles=[box([0, 0.175, 1.5], [4, 0.35, 3])]))
    recs = run_records(sim, 900)
    a = judge.arrays(recs)
    assert judge.all_walk_checks(recs, ctx(sim), skip_height=True) == []
    on_top = (np.abs(a["body"][:, 2] - 1.5) < 0.5)
    assert a["body"][on_top, 1].min() > 0.6 + 0.2  # the body rose with the feet
    assert a["body"][-1, 2] > 7 and a["body"][-1, 1] == pytest.approx(0.6, abs=0.02)
    assert not body_hits(sim, a).any()


@pytest.mark.slow
def test_walks_up_a_ramp(make_sim):
    ramp = {"shape": "ramp", "center": [0, 0.25, -1.5], "size": [3, 0.5, 3]}
    sim = make_sim(level(spider((0, -6), (0, 8)), obstacles=[ramp, box([0, 0.25, 1.5], [3, 0.5, 3])]))
    recs = run_records(sim, 900)
    a = judge.arrays(recs)
    assert judge.all_walk_checks(recs, ctx(sim), skip_height=True) == []
    mid = np.abs(a["body"][:, 2] + 1.5) < 0.2
    assert 0.6 + 0.1 < a["body"][mid, 1].mean() < 0.6 + 0.45  # halfway up the slope
    assert a["body"][-1, 2] > 7
    assert not body_hits(sim, a).any()


@pytest.mark.slow
def test_ducking_legs_stay_out_of_the_bar(make_sim):
    sim = make_sim(level(spider((0, -6), (0, 8)), obstacles=[box([0, 0.85, 0], [6, 0.3, 0.4])]))
    recs = run_records(sim, 900)
    assert judge.bones_in_solids(judge.arrays(recs), sim.terrain, sim.obstacles) == []


@pytest.mark.slow
def test_ducks_under_a_floating_bar(make_sim):
    # bar bottom at 0.7, below the normal body top at 0.6 + 0.15
    sim = make_sim(level(spider((0, -6), (0, 8)), obstacles=[box([0, 0.85, 0], [6, 0.3, 0.4])]))
    recs = run_records(sim, 900)
    a = judge.arrays(recs)
    # the legs' bones are judged on their own below (a known failure)
    assert judge.all_walk_checks(recs, ctx(sim), skip_height=True) == []
    under = np.abs(a["body"][:, 2]) < 0.2
    assert under.any() and a["body"][under, 1].max() + 0.15 <= 0.7 + 1e-6
    assert not body_hits(sim, a).any()
    assert a["body"][-1, 2] > 7 and not a["blocked"].any()


@pytest.mark.slow
def test_stops_blocked_at_a_wall_it_cannot_pass(make_sim):
    from arakne.game.trace import summary

    sim = make_sim(level(spider((0, -6), (0, 8), mover={"navigate": False}),
                         obstacles=[box([0, 1.5, 0], [8, 3, 0.4])]))  # the report's straight walk
    start = sim.crowd.pos.copy()
    recs = run_records(sim, 600)
    a = judge.arrays(recs)
    assert not body_hits(sim, a).any()
    assert a["blocked"][-100:].all()
    assert a["body"][:, 2].max() < -0.2 - 0.7 + 1e-6  # the body box never reached the wall
    info = summary(sim, 600, 1 / 60, 0.0, start)["spiders"][0]
    assert info["blocked_frames"] == int(a["blocked"].sum()) and info["blocked"]
    assert judge.gait(a) == [] and judge.bone_lengths(a, [0.6, 0.8, 0.9]) == []


@pytest.mark.slow
def test_walks_on_noise_hills(make_sim):
    sim = make_sim(level(spider((-8, -8), (8, 8)),
                         terrain={"kind": "noise", "size": 40, "resolution": 96, "seed": 3, "noise": {"amplitude": 1.5}}))
    recs = run_records(sim, 1200)
    assert judge.all_walk_checks(recs, ctx(sim)) == []
    assert np.hypot(*(sim.crowd.pos[0, [0, 2]] - 8)) < 0.55


def test_feet_follow_ground_that_changes_under_them(make_sim):
    sim = make_sim(level(spider((0, -6), (0, -6)),  # standing still on its target
                         terrain={"kind": "noise", "size": 30, "resolution": 64, "seed": 1}))
    run_records(sim, 30)
    sim.terrain.seed = 99
    sim.terrain.dirty = True
    recs = run_records(sim, 5)
    a = judge.arrays(recs)
    assert sim.terrain.version >= 1
    assert judge.feet_on_ground(a, sim.terrain, sim.obstacles) == []


@pytest.mark.slow
def test_patrols_hills_for_20000_frames(make_sim):
    sim = make_sim(level(spider((0, 0), (10, 10)),
                         terrain={"kind": "noise", "size": 50, "resolution": 96, "seed": 5,
                                  "noise": {"amplitude": 1.3, "min_value": 0.2}},
                         targets=[[-12, 12], [-12, -12], [12, -12]], patrol=True))
    c = sim.crowd
    reach = c.lengths.sum(axis=1)
    lengths = c.lengths.copy()
    visited = set()
    for f in range(20000):
        sim.step(1 / 60)
        assert not gait_violations(c.stepping, c.opp, c.front).any(), f
        if f % 50 == 0:
            assert np.isfinite(c.joints).all() and np.isfinite(c.pos).all()
            bones = np.linalg.norm(np.diff(c.joints, axis=1), axis=2)
            assert np.allclose(bones, lengths, rtol=1e-3)
            visited.add(int(c.waypoint[0]))
    assert visited == {0, 1, 2, 3}
    assert c.blocked_frames[0] == 0
