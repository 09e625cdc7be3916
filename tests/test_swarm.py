"""The shipped swarm level: 1 000 spiders of mixed sizes over hills keep every rule, deterministically."""

from __future__ import annotations

import hashlib

import judge
import numpy as np
import pytest
from helpers import ctx
from arakne.game.level import load_level
from arakne.game.trace import frame_line
from arakne.game.world import Simulation

FRAMES = 150


@pytest.fixture(scope="module")
def swarm_run():
    sim = Simulation(load_level("swarm"))
    recs = []
    digest = hashlib.sha256()
    try:
        for _ in range(FRAMES):
            sim.step(1 / 60)
            line = frame_line(sim)
            digest.update(line)
            recs.append(__import__("orjson").loads(line))
        yield sim, recs, digest.hexdigest()
    finally:
        sim.close()


def test_swarm_is_a_thousand_spiders_of_mixed_sizes():
    level = load_level("swarm")
    assert len(level.spiders) == 1000
    sizes = {(sp.body.width, sp.body.length, tuple(sp.legs.segments)) for sp in level.spiders}
    assert len(sizes) >= 3 and level.terrain.kind == "noise"


@pytest.mark.slow
def test_swarm_keeps_every_rule(swarm_run):
    sim, recs, _ = swarm_run
    # spiders spread over the block: corners, middle, and every size class
    picks = sorted({0, 1, 39, 40, 499, 500, 960, 999}
                   | {int(i) for i in np.unique(sim.crowd.size[:, 0], return_index=True)[1]})
    for s in picks:
        fails = judge.all_walk_checks(recs, ctx(sim, s), s=s, skip_height=True)
        assert fails == [], f"spider {s}: {fails}"
    assert judge.bodies_apart(recs, sim.crowd.size) == []
    assert np.isfinite(sim.crowd.joints).all() and np.isfinite(sim.crowd.pos).all()
    moved = np.hypot(*(sim.crowd.pos[:, [0, 2]] - np.array([r["body"] for r in recs[0]["spiders"]])[:, [0, 2]]).T)
    assert np.median(moved) > 0.5  # the swarm is under way


@pytest.mark.slow
def test_swarm_runs_are_byte_identical(swarm_run):
    _, _, first = swarm_run
    sim = Simulation(load_level("swarm"))
    digest = hashlib.sha256()
    try:
        for _ in range(FRAMES):
            sim.step(1 / 60)
            digest.update(frame_line(sim))
    finally:
        sim.close()
    assert digest.hexdigest() == first
