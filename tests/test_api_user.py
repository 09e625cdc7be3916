"""The Python API as a game first meets it: Python's own forms of values, one-line errors naming the call."""

from __future__ import annotations

import numpy as np
import pytest

import arakne

PLANE = {"format": 1, "terrain": {"kind": "plane", "size": 20}, "spiders": []}


def test_tuples_and_numpy_values_read_as_json_lists(make_sim):
    sim = make_sim(PLANE)
    a = sim.spawn({"position": (1, 2), "target": np.array([1.0, 6.0]), "legs": {"pairs": np.int64(3)}})
    b = sim.spawn({"position": [1, 2], "target": [1.0, 6.0], "legs": {"pairs": 3}})
    assert sim.specs[sim.row_of(a)] == sim.specs[sim.row_of(b)]
    sim.set_obstacles(({"shape": "box", "center": (0, 0.5, 8), "size": np.array([2.0, 1.0, 2.0])},))
    assert sim.obstacles.boxes.shape[0] == 1
    level = arakne.parse_level({**PLANE, "spiders": [{"position": (0, 0), "target": np.array([0, 5])}],
                                "targets": [(3, 3)]})
    assert level.spiders[0].position == [0.0, 0.0] and level.spiders[0].target == [0.0, 5.0]
    assert level.targets == [[3.0, 3.0]]


def test_python_values_still_refuse_what_json_refuses(make_sim):
    sim = make_sim(PLANE)
    for bad, path in (({"position": (True, 0)}, "spawn: position"),
                      ({"position": ("1", 0)}, "spawn: position"),
                      ({"position": np.array([np.nan, 0.0])}, "spawn: position"),
                      ({"position": (1, 2, 3)}, "spawn: position")):
        with pytest.raises(arakne.UserError, match=f"^{path}"):
            sim.spawn(bad)
    assert sim.ids == []


def test_every_error_names_its_call_and_the_id(make_sim):
    sim = make_sim(PLANE)
    sid = sim.spawn({"position": [0, 0]})
    sim.despawn(sid)
    for call, run in (("despawn", lambda: sim.despawn(sid)), ("set_target", lambda: sim.set_target(sid, (1, 1))),
                      ("set_pairs", lambda: sim.set_pairs(sid, 3))):
        with pytest.raises(arakne.UserError, match=f"^{call}: id: that spider was despawned"):
            run()
    with pytest.raises(arakne.UserError, match="^despawn: id: no spider has this id"):
        sim.despawn(99)
    with pytest.raises(arakne.UserError, match="^despawn: id: a spider id is a whole number"):
        sim.despawn("0")
    with pytest.raises(arakne.UserError, match=r"^set_heights: heights\[0\]\[0\]: must be a finite number"):
        sim.set_heights(np.full((8, 8), np.nan))


def test_every_call_on_a_closed_simulation_raises_simulation_closed(make_sim):
    sim = make_sim(PLANE)
    sid = sim.spawn()
    sim.close()
    for call, run in (("spawn", sim.spawn), ("despawn", lambda: sim.despawn(sid)), ("step", sim.step),
                      ("set_obstacles", lambda: sim.set_obstacles([])),
                      ("set_heights", lambda: sim.set_heights(np.zeros((4, 4)))),
                      ("world", lambda: sim.world().__enter__())):
        with pytest.raises(arakne.SimulationClosed, match=f"^{call}: .*is closed; make a new Simulation"):
            run()
    assert issubclass(arakne.SimulationClosed, arakne.UserError)
    assert issubclass(arakne.SimulationClosed, RuntimeError)


def test_the_event_names_are_at_the_top():
    assert arakne.EVENTS == ("arakne_footfall", "arakne_arrived", "arakne_blocked", "arakne_unreachable")
    assert {"SimulationClosed", "EVENTS"} <= set(dir(arakne)) and {"SimulationClosed", "EVENTS"} <= set(arakne.__all__)


def test_a_shipped_creature_spawns_where_the_game_wants_it(make_sim):
    sim = make_sim({**PLANE, "terrain": {"kind": "plane", "size": 40}})
    ant = arakne.load_level("menagerie").spiders[0]
    sid = sim.spawn({**ant.model_dump(mode="json"), "position": (-2, 6), "target": (-2, -4)})
    same = sim.spawn(ant)  # as it is, where the menagerie has it
    spec = sim.specs[sim.row_of(sid)]
    assert spec.position == [-2.0, 6.0] and spec.legs == ant.legs and spec.body == ant.body
    assert sim.specs[sim.row_of(same)].position == ant.position
    assert sim.crowd.leg_count.tolist() == [6, 6]
