"""Arakne inside a user's own esper world, stepped by plain esper.process()."""

import esper
import pytest

from arakne.components import Body, Leg
from arakne.game.level import parse_level
from arakne.game.world import Simulation

LEVEL = {"format": 1, "terrain": {"kind": "plane", "size": 30},
         "spiders": [{"position": [0, 0], "heading": 0, "target": [0, 6]}]}


class Counter(esper.Processor):
    def __init__(self):
        self.seen = []

    def process(self, *args):  # called with and without dt below
        for _, body in esper.get_component(Body):
            self.seen.append(float(body.position[2]))


@pytest.mark.slow
def test_spiders_live_in_the_users_world_beside_their_processors():
    esper.switch_world("my-game")
    try:
        mine = esper.create_entity()
        counter = Counter()
        esper.add_processor(counter, priority=-5)  # runs after Arakne's stages
        sim = Simulation(parse_level(LEVEL), context="my-game")
        assert esper.current_world == "my-game"
        for _ in range(60):
            esper.process(1 / 60)
        for _ in range(60):
            esper.process()  # esper's examples call it bare: Arakne steps 1/60 s
        assert len(counter.seen) == 120
        assert counter.seen[-1] > counter.seen[0] + 1.0  # the spider walked, seen after its body moved
        assert len(esper.get_component(Leg)) == 8
        sim.close()
        # the user's world, entity and processor survive; Arakne's part is gone
        assert "my-game" in esper.list_worlds()
        assert esper.entity_exists(mine)
        assert esper.get_component(Leg) == [] and esper.get_processor(Counter) is counter
        assert esper._processors == [counter] and counter.priority == -5
    finally:
        esper.switch_world("default")
        esper.delete_world("my-game")


def test_each_simulation_has_its_own_world():
    a = Simulation(parse_level(LEVEL))
    b = Simulation(parse_level(LEVEL))
    try:
        assert a.context != b.context
        for _ in range(30):
            a.step()
        assert b.crowd.pos[0, 2] == 0.0 and a.crowd.pos[0, 2] > 0.0
        assert esper.get_component(Leg) == []  # the caller's world has none
        with b.world():
            assert len(esper.get_component(Leg)) == 8
    finally:
        a.close()
        b.close()
    assert a.context not in esper.list_worlds() and b.context not in esper.list_worlds()
