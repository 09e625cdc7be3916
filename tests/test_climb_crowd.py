"""Climbing spiders keep clear of the others too (found by random levels: climbers walked through walkers)."""

from __future__ import annotations

import judge
import pytest
from arakne.game.trace import summary
from helpers import level, run_records, spider

CROSSING = [((-8, 0), 90, (8, 0)), ((8, 0), -90, (-8, 0)), ((0, -8), 0, (0, 8)), ((0, 8), 180, (0, -8))]


@pytest.mark.slow
@pytest.mark.parametrize("climbers", [(0,), (0, 2), (0, 1, 2, 3)])
def test_climbers_and_walkers_crossing_never_overlap_and_all_arrive(make_sim, climbers):
    sim = make_sim(level(*(spider(p, t, h, mover={"climb": s in climbers}) for s, (p, h, t) in enumerate(CROSSING)),
                         size=40))
    start = sim.crowd.pos.copy()
    recs = run_records(sim, 1300)
    assert judge.bodies_apart(recs, sim.crowd.size) == []
    info = summary(sim, 1300, 1 / 60, 0.0, start)["spiders"]
    for s in range(4):
        assert info[s]["distance_to_target"] <= sim.crowd.stop_distance[s] + 0.6, (s, info[s])
        assert judge.gait(judge.arrays(recs, s)) == []


@pytest.mark.slow
def test_a_climber_side_by_side_with_another_keeps_its_distance(make_sim):
    data = {"format": 1, "terrain": {"kind": "plane", "size": 40},
            "spiders": [{"position": [-1.0, -8], "target": [1.0, 8], "mover": {"climb": True}},
                        {"position": [1.0, -8], "target": [-1.0, 8], "mover": {"climb": True},
                         "legs": {"pairs": 6}}]}
    sim = make_sim(data)
    recs = run_records(sim, 900)
    assert judge.bodies_apart(recs, sim.crowd.size) == []
