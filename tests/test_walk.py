"""Whole-world headless walks, judged from the trace like an outside tool would."""

import json
import math

import numpy as np
import pytest

import judge
from helpers import ctx, level, run_records, spider

from arakne.game.constants import MAX_PAIRS


@pytest.mark.slow
@pytest.mark.parametrize("pairs", [1, 3, 4, 6])
def test_walks_12m_with_a_turn_and_keeps_every_rule(make_sim, pairs):
    sim = make_sim(level(spider((0, 0), (-6, 10), 90, legs={"pairs": pairs}), size=40))
    recs = run_records(sim, 1500)
    assert judge.all_walk_checks(recs, ctx(sim)) == []
    c = sim.crowd
    d = math.hypot(*(c.target[0] - c.pos[0, [0, 2]]))
    assert d <= 0.3 + 0.25
    assert c.steps[0] >= 6 * pairs  # it really walked on its legs
    assert np.isfinite(c.joints).all()


def test_changing_pairs_while_walking_rebuilds_cleanly(make_sim):
    import esper

    from arakne.components import Leg

    sim = make_sim(level(spider((0, 0), (0, 15), 90, legs={"pairs": 4}), size=40))
    recs = run_records(sim, 60)
    for pairs in (5, 6, 5, 1, 3):
        sim.set_pairs(0, pairs)
        assert sim.crowd.leg_count[0] == 2 * pairs
        with sim.world():
            assert len(esper.get_component(Leg)) == 2 * pairs
        more = run_records(sim, 60)
        assert judge.gait(judge.arrays(more)) == []
        assert judge.bone_lengths(judge.arrays(more), list(sim.specs[0].legs.segments)) == []
        assert np.isfinite(sim.crowd.joints).all()
    assert sim.crowd.pos[0, 2] > 5.0  # it kept walking


def test_pairs_outside_the_caps_are_refused(make_sim):
    from arakne.game.errors import UserError

    sim = make_sim(level(spider((0, 0), (-6, 10), 90, legs={"pairs": 4}), size=40))
    for pairs in (0, MAX_PAIRS + 1, 99):  # refused, never clamped silently
        with pytest.raises(UserError, match=f"set_pairs: pairs: must be between 1 and {MAX_PAIRS}"):
            sim.set_pairs(0, pairs)
    assert sim.set_pairs(0, 1) == 1
    assert sim.set_pairs(0, MAX_PAIRS) == MAX_PAIRS


def test_components_are_views_of_the_batched_state(make_sim):
    import esper

    from arakne.components import Body, Leg, LegTarget, Pole

    sim = make_sim(level(spider((0, 0), (-6, 10), 90, legs={"pairs": 2}), size=40))
    run_records(sim, 30)
    with sim.world():
        legs = sorted(esper.get_components(Leg, LegTarget, Pole), key=lambda e: e[1][0].index)
        (_, body), = esper.get_component(Body)
    assert [leg.index for _, (leg, _, _) in legs] == [0, 1, 2, 3]
    c = sim.crowd
    for _, (leg, target, pole) in legs:
        assert np.array_equal(leg.handle, c.handle[leg.row])
        assert np.array_equal(leg.joints, c.joints[leg.row])
        assert np.array_equal(target.position, c.target_pos[leg.row])
    body.position[0] += 1.0  # a write through the component is the real state
    assert c.pos[0, 0] == body.position[0]


def test_same_input_same_trace(make_sim):
    data = level(spider((0, 0), (-6, 10), 90, legs={"pairs": 3}), size=40)
    a = [json.dumps(r) for r in run_records(make_sim(data), 300)]
    b = [json.dumps(r) for r in run_records(make_sim(data), 300)]
    assert a == b


@pytest.mark.slow
def test_waypoints_in_order_then_patrol(make_sim):
    data = level(spider((0, 0), (0, 4), 90, legs={"pairs": 4}), size=40)
    data["spiders"][0]["heading"] = 0
    data["targets"] = [[4, 4], [4, 0]]
    data["patrol"] = True
    sim = make_sim(data)
    seen = []
    for _ in range(4000):
        sim.step(1 / 60)
        t = tuple(sim.crowd.target[0])
        if not seen or seen[-1] != t:
            seen.append(t)
    assert seen[:4] == [(0, 4), (4, 4), (4, 0), (4, 4)]


def test_no_target_stands_still(make_sim):
    data = level(spider((0, 0), (-6, 10), 90, legs={"pairs": 4}), size=40)
    del data["spiders"][0]["target"]
    sim = make_sim(data)
    start = sim.crowd.pos.copy()
    run_records(sim, 120)
    assert np.allclose(sim.crowd.pos[:, [0, 2]], start[:, [0, 2]])
    assert sim.crowd.steps[0] == 0


def test_crowd_docstring_lists_exactly_its_fields():
    import dataclasses
    import re

    from arakne.components import Crowd

    doc = Crowd.__doc__
    fields = {f.name for f in dataclasses.fields(Crowd)}
    listed = set(re.findall(r"\b[a-z_]+\b", doc)) & fields
    shaped = set(re.findall(r"\b([a-z_]+) \((?:S|L)\b", doc))  # "name (S,3)", "name (L,)"
    assert fields - listed == set(), f"fields missing from the docstring: {fields - listed}"
    assert shaped - fields == set(), f"docstring names that are no fields: {shaped - fields}"
