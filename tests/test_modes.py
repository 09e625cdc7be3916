"""Locomotion modes: walkers and climbers are separate row sets, each moved by its own stages.

A mod that replaces or removes a walker stage (``steering``, ``grounding``,
``body``) leaves the climbers exactly as they were, and the climbing stages
leave the walkers alone.
"""

from __future__ import annotations

import numpy as np
import pytest

from arakne.game.level import load_level
from arakne.game.pipeline import STAGES
from arakne.systems.modes import modes_of, split

WALKER_STAGES = ("steering", "grounding", "body")
CLIMB_STAGES = ("climb_steering", "climb_grounding", "climb_body")


class Nothing:
    """A stage that does nothing."""

    def process(self, dt):
        pass


def replacing(name):
    return lambda pipeline: pipeline.replace(name, Nothing())


def removing(name):
    return lambda pipeline: pipeline.remove(name)


def climber_state(sim):
    """Every array of the climbers' bodies and legs (copies)."""
    c, m = sim.crowd, modes_of(sim.crowd)
    s, legs = m.climbers, m.climber_legs
    return {"pos": c.pos[s].copy(), "up": c.up[s].copy(), "forward": c.forward[s].copy(),
            "yaw": c.yaw[s].copy(), "handle": c.handle[legs].copy(), "target_pos": c.target_pos[legs].copy(),
            "joints": c.joints[legs].copy(), "stepping": c.stepping[legs].copy()}


def walk(sim, frames, every=1):
    out = []
    for f in range(frames):
        sim.step(1 / 60)
        if f % every == 0:
            out.append(climber_state(sim))
    return out


def same(a, b) -> bool:
    return len(a) == len(b) and all(np.array_equal(x[k], y[k]) for x, y in zip(a, b) for k in x)


def mixed_level():
    """A climber going onto a 3 m block and a walker 12 m away (too far for the avoidance to meet)."""
    return {"format": 1, "terrain": {"kind": "plane", "size": 40},
            "obstacles": [{"shape": "box", "center": [0, 1.5, 3], "size": [4, 3, 3]}],
            "spiders": [{"position": [0, -4], "heading": 0, "target": [0, 3.2], "mover": {"climb": True}},
                        {"position": [12, -4], "heading": 0, "target": [12, 6]}]}


def test_the_split_is_disjoint_and_whole():
    climb = np.array([False, True, False, True])
    spider = np.array([0, 0, 1, 1, 1, 2, 3, 3])
    m = split(climb, spider)
    assert m.walkers.tolist() == [0, 2] and m.climbers.tolist() == [1, 3]
    assert m.walker_legs.tolist() == [0, 1, 5] and m.climber_legs.tolist() == [2, 3, 4, 6, 7]
    assert not m.every_walker
    assert split(np.zeros(2, bool), np.array([0, 1])).every_walker


def test_the_split_follows_a_change_of_climb(make_sim):
    sim = make_sim(mixed_level())
    assert modes_of(sim.crowd).climbers.tolist() == [0]
    sim.crowd.climb[1] = True
    assert modes_of(sim.crowd).climbers.tolist() == [0, 1]
    assert modes_of(sim.crowd).walker_legs.size == 0


def test_every_mode_has_its_own_stages():
    for walker, climber in zip(WALKER_STAGES, CLIMB_STAGES):
        assert STAGES.index(walker) + 1 == STAGES.index(climber)  # each climbing stage right after its twin


@pytest.mark.slow
def test_tower_climber_reaches_its_top_with_body_replaced_by_nothing(make_sim):
    """The tower's climber walks the same with ``body`` doing nothing: it is ``climb_body`` that places it."""
    level = load_level("tower")
    plain = make_sim(level)
    hollow = make_sim(level, setups=[replacing("body")])
    a, b = walk(plain, 700, every=20), walk(hollow, 700, every=20)
    assert same(a, b)
    assert hollow.crowd.waypoint[0] >= 1  # arrived on the block's top and went on to the next target
    assert hollow.crowd.pos[0, 1] > 3.0  # it is on the top (3 m)


@pytest.mark.slow
@pytest.mark.parametrize("edit", ["replace", "remove"])
@pytest.mark.parametrize("stage", WALKER_STAGES)
def test_a_walker_stage_edited_leaves_the_climber_untouched(make_sim, stage, edit):
    base = walk(make_sim(mixed_level()), 240, every=8)
    sim = make_sim(mixed_level(), setups=[(replacing if edit == "replace" else removing)(stage)])
    walker_before = sim.crowd.pos[1].copy()
    got = walk(sim, 240, every=8)
    assert same(base, got)  # footholds, feet, chains and body of the climber: every frame equal
    assert base[-1]["pos"][0, 1] > 1.0  # it did climb (the comparison is not of a spider standing still)
    if stage == "steering":
        assert np.array_equal(sim.crowd.pos[1, [0, 2]], walker_before[[0, 2]])  # nobody moved the walker


def test_grounding_replaced_leaves_the_climbers_footholds_unchanged(make_sim):
    plain = make_sim(mixed_level())
    hollow = make_sim(mixed_level(), setups=[replacing("grounding")])
    walker_targets = hollow.crowd.target_pos[modes_of(hollow.crowd).walker_legs].copy()
    climber_targets = hollow.crowd.target_pos[modes_of(hollow.crowd).climber_legs].copy()
    for _ in range(200):
        plain.step(1 / 60)
        hollow.step(1 / 60)
        pc, hc = modes_of(plain.crowd).climber_legs, modes_of(hollow.crowd).climber_legs
        assert np.array_equal(plain.crowd.target_pos[pc], hollow.crowd.target_pos[hc])
        assert np.array_equal(plain.crowd.handle[pc], hollow.crowd.handle[hc])
    # the climber's footholds were found anew all along (the comparison is not of targets left alone)
    assert not np.array_equal(hollow.crowd.target_pos[modes_of(hollow.crowd).climber_legs], climber_targets)
    # the walker's targets were nobody's business: never cast again
    assert np.array_equal(hollow.crowd.target_pos[modes_of(hollow.crowd).walker_legs], walker_targets)


@pytest.mark.parametrize("stage", CLIMB_STAGES)
def test_a_climbing_stage_removed_leaves_the_walker_untouched(make_sim, stage):
    plain = make_sim(mixed_level())
    cut = make_sim(mixed_level(), setups=[removing(stage)])
    for _ in range(150):
        plain.step(1 / 60)
        cut.step(1 / 60)
    w = modes_of(plain.crowd).walker_legs
    assert np.array_equal(plain.crowd.pos[1], cut.crowd.pos[1])
    assert np.array_equal(plain.crowd.handle[w], cut.crowd.handle[w])
    assert plain.crowd.pos[1, 2] > -2.0  # the walker walked
