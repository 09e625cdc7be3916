"""Arakne as a guest in someone else's esper game: it leaves the game's world as it found it.

Each test plays the user: it sets up esper state of its own (worlds, entities,
processors with priorities, event handlers), brings Arakne in the way the docs
show, and checks the user's state is untouched before, during and after.
"""

import esper
import numpy as np
import pytest
from arakne.components import Body, Crowd, Leg, Owner
from arakne.game.level import parse_level
from arakne.game.pipeline import Stage
from arakne.game.world import DEFAULT_DT, Simulation, SystemFailure

LEVEL = {"format": 1, "terrain": {"kind": "plane", "size": 30},
         "spiders": [{"position": [0, 0], "heading": 0, "target": [0, 8], "legs": {"pairs": 2}}]}
OTHER = {"format": 1, "terrain": {"kind": "plane", "size": 30},
         "spiders": [{"position": [4, 0], "heading": 90, "target": [10, 0], "legs": {"pairs": 3}}]}


class Velocity:
    def __init__(self, x=0.0):
        self.x = x


class Position:
    def __init__(self, x=0.0):
        self.x = x


class Movement(esper.Processor):
    """A user processor in esper's example style: no arguments."""

    def process(self):
        for _, (vel, pos) in esper.get_components(Velocity, Position):
            pos.x += vel.x


class Recorder(esper.Processor):
    def __init__(self, log, tag):
        self.log, self.tag = log, tag

    def process(self, *args, **kwargs):
        self.log.append((self.tag, args, kwargs))


@pytest.fixture
def game():
    """The user's own world ``my-game``, current during the test, deleted after."""
    previous = esper.current_world
    esper.switch_world("my-game")
    yield "my-game"
    esper.switch_world(previous if previous != "my-game" else "default")
    for name in ("my-game", "not-yet", "fresh-1", "fresh-2"):
        if name in esper.list_worlds():
            esper.delete_world(name)


def user_processors():
    return [(type(p).__name__, p.priority) for p in esper._processors if not isinstance(p, Stage)]


# -- the caller's world ------------------------------------------------------------------

@pytest.mark.slow
@pytest.mark.parametrize("context", [None, "my-game"])
def test_every_public_call_returns_with_the_callers_world_current(game, context):
    esper.switch_world("elsewhere")
    try:
        sim = Simulation(parse_level(LEVEL), context=context)
        assert esper.current_world == "elsewhere"
        sim.step()
        assert esper.current_world == "elsewhere"
        sim.step(1 / 30, isolate=True)
        sim.set_target(0, (3, 3))
        assert esper.current_world == "elsewhere"
        assert sim.set_pairs(0, 3) == 3
        assert esper.current_world == "elsewhere"
        with sim.world():
            assert esper.current_world == sim.context
            assert len(esper.get_component(Leg)) == 6
        assert esper.current_world == "elsewhere"
        assert esper.get_component(Leg) == []  # the caller's world never saw a leg
        sim.close()
        assert esper.current_world == "elsewhere"
        sim.close()  # twice is fine
        assert esper.current_world == "elsewhere"
    finally:
        esper.switch_world("my-game")
        esper.delete_world("elsewhere")


def test_a_failing_step_or_set_up_still_restores_the_world(game):
    sim = Simulation(parse_level(LEVEL))
    try:
        def boom(dt=DEFAULT_DT):
            raise RuntimeError("kaput")

        sim.pipeline.get("ik").process = boom
        with pytest.raises(SystemFailure, match="'ik' failed at frame 1"):
            sim.step()
        assert esper.current_world == "my-game"
    finally:
        sim.close()
    before = set(esper.list_worlds())

    def bad_setup(pipeline):
        raise ValueError("bad mod")

    with pytest.raises(ValueError, match="bad mod"):
        Simulation(parse_level(LEVEL), setups=[bad_setup])
    assert esper.current_world == "my-game" and set(esper.list_worlds()) == before


def test_a_closed_simulation_or_a_deleted_world_is_a_clear_error(game):
    sim = Simulation(parse_level(LEVEL), context="not-yet")
    esper.delete_world("not-yet")  # the user drops the world under the spiders
    with pytest.raises(RuntimeError, match="world 'not-yet' of this simulation was deleted"):
        sim.step()
    assert "not-yet" not in esper.list_worlds() and esper.current_world == "my-game"
    sim.close()
    with pytest.raises(RuntimeError, match="is closed"):
        sim.step()
    assert "not-yet" not in esper.list_worlds()


def test_isolate_disables_only_systems_of_mods(game):
    class Boom:
        def process(self, dt):
            raise RuntimeError("mod kaput")

    def setup(pipeline):
        pipeline.owner = "boom-mod"
        pipeline.add(Boom(), name="boom", after="gait")
        pipeline.owner = None

    sim = Simulation(parse_level(LEVEL), setups=[setup])
    try:
        sim.step(isolate=True)
        assert list(sim.disabled) == ["boom"]
        sim.pipeline.get("body").process = lambda dt: 1 / 0  # a built-in stage fails
        with pytest.raises(SystemFailure, match="'body' failed at frame 2: ZeroDivisionError"):
            sim.step(isolate=True)
        assert list(sim.disabled) == ["boom"]
    finally:
        sim.close()


def test_a_world_that_does_not_exist_yet_is_not_taken_over(game):
    assert "not-yet" not in esper.list_worlds()
    sim = Simulation(parse_level(LEVEL), context="not-yet")
    assert esper.current_world == "my-game" and "not-yet" in esper.list_worlds()
    esper.switch_world("not-yet")  # the user moves in beside the spider
    mine = esper.create_entity(Position(1.0), Velocity(2.0))
    movement = Movement()
    esper.add_processor(movement, priority=-1)
    esper.switch_world("my-game")
    sim.close()
    assert "not-yet" in esper.list_worlds()  # a world you name is yours
    esper.switch_world("not-yet")
    assert esper.component_for_entity(mine, Position).x == 1.0
    assert esper.get_processor(Movement) is movement and user_processors() == [("Movement", -1)]
    assert esper.get_component(Leg) == [] and esper.get_component(Crowd) == []
    assert list(esper.get_entities()) == [mine]


def test_close_spares_entities_that_reuse_arakne_ids_after_clear_database(game):
    sim = Simulation(parse_level(LEVEL), context="my-game")
    ours = {ent for ent, mark in esper.get_component(Owner) if mark is sim.owner}
    assert len(ours) == 1 + 1 + 1 + 4  # ground, crowd, spider, four legs
    esper.clear_database()  # the user wipes their world; ids start at 1 again
    theirs = [esper.create_entity(Position(float(i))) for i in range(15)]
    assert ours <= set(theirs)  # the old ids are theirs now
    esper.process()  # Arakne's stages find no crowd of theirs: they do nothing
    sim.close()
    assert sorted(esper.get_entities()) == sorted(theirs)
    assert [esper.component_for_entity(e, Position).x for e in theirs] == list(map(float, range(15)))


# -- esper.process() with and without dt -------------------------------------------------

def walk(sim, frames, call):
    for _ in range(frames):
        call()
    return sim.crowd.pos.copy(), sim.crowd.joints.copy()


@pytest.mark.slow
@pytest.mark.parametrize("call", ["process()", "process(dt)", "process(dt=dt)", "timed_process(dt)",
                                  "process(screen)"])
def test_arakne_runs_under_every_way_of_calling_esper_process(game, call):
    alone = Simulation(parse_level(LEVEL))
    ref = walk(alone, 90, lambda: alone.step(DEFAULT_DT))
    alone.close()
    dt = DEFAULT_DT
    do = {"process()": lambda: esper.process(),
          "process(dt)": lambda: esper.process(dt),
          "process(dt=dt)": lambda: esper.process(dt=dt),
          "timed_process(dt)": lambda: esper.timed_process(dt),
          "process(screen)": lambda: esper.process(object())}[call]  # not a step: the default
    sim = Simulation(parse_level(LEVEL), context="my-game")
    try:
        got = walk(sim, 90, do)
        assert ref[0][0, 2] > 1.0  # it walked
        np.testing.assert_array_equal(got[0], ref[0])
        np.testing.assert_array_equal(got[1], ref[1])
        if call.startswith("timed"):
            assert {"Arakne[steering]", "Arakne[ik]"} <= set(esper.process_times)
    finally:
        sim.close()


def test_processors_take_the_default_step_when_called_bare():
    import inspect

    sim = Simulation(parse_level(LEVEL))
    for name, proc in sim.pipeline.items():
        default = inspect.signature(proc.process).parameters["dt"].default
        assert default == DEFAULT_DT == 1 / 60, name
    sim.close()


def test_the_users_processors_keep_their_arguments_and_priorities(game):
    log = []
    esper.add_processor(Recorder(log, "first"), priority=50)
    esper.add_processor(Recorder(log, "last"), priority=-50)
    sim = Simulation(parse_level(LEVEL), context="my-game")
    try:
        assert user_processors() == [("Recorder", 50), ("Recorder", -50)]
        stages = [p for p in esper._processors if isinstance(p, Stage)]
        assert [s.name for s in stages] == sim.pipeline.names()
        esper.process(0.02, "frame", extra=1)  # the game's own arguments pass through untouched
        assert log == [("first", (0.02, "frame"), {"extra": 1}), ("last", (0.02, "frame"), {"extra": 1})]
    finally:
        sim.close()
    assert user_processors() == [("Recorder", 50), ("Recorder", -50)]


def test_close_removes_exactly_its_own_processors_beside_the_same_classes(game):
    from arakne.systems.ik import IKProcessor

    own_ik = IKProcessor()  # the user runs an IK of ours by hand, in their world
    esper.add_processor(own_ik, priority=3)
    a = Simulation(parse_level(LEVEL), context="my-game")
    b = Simulation(parse_level(OTHER), context="my-game")
    a.close()
    assert esper.get_processor(IKProcessor) is own_ik
    assert [p.processor for p in esper._processors if isinstance(p, Stage)] == \
        [proc for _, proc in b.pipeline.items()]
    b.close()
    assert list(esper._processors) == [own_ik]


# -- two simulations in one world --------------------------------------------------------

@pytest.mark.slow
def test_two_simulations_in_one_world_each_drive_their_own_spiders(game):
    refs = []
    for data in (LEVEL, OTHER):
        alone = Simulation(parse_level(data))
        refs.append(walk(alone, 120, alone.step))
        alone.close()
    a = Simulation(parse_level(LEVEL), context="my-game")
    b = Simulation(parse_level(OTHER), context="my-game")
    try:
        for _ in range(120):
            esper.process()
        for sim, (pos, joints) in zip((a, b), refs):
            np.testing.assert_array_equal(sim.crowd.pos, pos)  # not still, not twice as fast
            np.testing.assert_array_equal(sim.crowd.joints, joints)
        assert len(esper.get_component(Leg)) == 4 + 6 and len(esper.get_component(Body)) == 2
        a.close()
        z = b.crowd.pos[0, 0]
        for _ in range(30):
            b.step()
        assert b.crowd.pos[0, 0] > z and len(esper.get_component(Leg)) == 6
    finally:
        a.close()
        b.close()
    assert esper.get_component(Leg) == [] and list(esper._processors) == []


# -- events ------------------------------------------------------------------------------

class Handlers:
    def __init__(self):
        self.got = []

    def on_hit(self, *args):
        self.got.append(("method",) + args)


@pytest.mark.parametrize("context", [None, "my-game"])
def test_the_users_event_handlers_hear_their_events_before_during_and_after(game, context):
    seen = []

    def on_hit(*args):
        seen.append(args)

    esper.set_handler("hit", on_hit)
    esper.dispatch_event("hit", 0)
    sim = Simulation(parse_level(LEVEL), context=context)
    esper.dispatch_event("hit", 1)
    sim.step()
    esper.dispatch_event("hit", 2)
    later = Handlers()
    esper.set_handler("hit", later.on_hit)  # set while Arakne is there
    sim.set_pairs(0, 3)
    if context is None:
        with sim.world():
            esper.dispatch_event("hit", "not to you")  # Arakne's own world: its own events
    esper.dispatch_event("hit", 3)
    sim.close()
    esper.dispatch_event("hit", 4)
    assert seen == [(0,), (1,), (2,), (3,), (4,)]
    assert later.got == [("method", 3), ("method", 4)]
    esper.remove_handler("hit", on_hit)
    esper.dispatch_event("hit", 5)
    assert seen[-1] == (4,)


# -- the esper calls a game makes, with and without Arakne around ----------------------------

class A:
    pass


class B:
    pass


class C:
    pass


class Slow(esper.Processor):
    def __init__(self, log):
        self.log = log

    def process(self, *args, **kwargs):
        self.log.append(("slow", args, kwargs))


class Fast(Slow):
    def process(self, *args, **kwargs):
        self.log.append(("fast", args, kwargs))


def esper_session(world):
    """The esper calls of a small game, in a fresh world; returns what it saw."""
    out = []
    esper.switch_world(world)
    e1 = esper.create_entity(A())
    e2 = esper.create_entity(B(), C())
    e3 = esper.create_entity()
    out.append(("ids", e1, e2, e3))
    esper.add_component(e3, A())
    esper.add_component(e3, B(), type_alias=C)
    out.append(("has", esper.has_component(e1, A), esper.has_component(e1, B),
                esper.has_components(e2, B, C), esper.has_component(e3, C)))
    out.append(("get", sorted(e for e, _ in esper.get_component(A)),
                sorted(e for e, _ in esper.get_components(B, C))))
    out.append(("try", esper.try_component(e1, B), type(esper.try_component(e3, C)).__name__))
    esper.remove_component(e3, A)
    out.append(("removed", esper.try_remove_component(e3, A), sorted(e for e, _ in esper.get_component(A))))
    try:
        esper.remove_component(e1, B)
    except KeyError:
        out.append(("KeyError", "remove_component"))
    esper.delete_entity(e2)
    out.append(("dead", esper.entity_exists(e2), len(list(esper.get_entities()))))
    esper.delete_entity(e1, immediate=True)
    try:
        esper.components_for_entity(e1)
    except KeyError:
        out.append(("KeyError", "components_for_entity"))
    log = []
    slow, fast = Slow(log), Fast(log)
    esper.add_processor(slow, priority=1)
    esper.add_processor(fast, priority=5)
    esper.process("arg", kw=1)
    esper.timed_process()
    out.append(("processors", log, sorted(esper.process_times), esper.get_processor(Fast) is fast))
    out.append(("after process", esper.entity_exists(e2), len(list(esper.get_entities()))))
    esper.remove_processor(Fast)
    log.clear()
    esper.process()
    out.append(("removed processor", log, esper.get_processor(Fast)))
    heard = []

    def handler(*args):
        heard.append(args)

    esper.set_handler("ev", handler)
    esper.dispatch_event("ev", 1, 2)
    esper.switch_world(world + "-other")
    esper.dispatch_event("ev", "elsewhere")
    other = esper.create_entity(A())
    esper.switch_world(world)
    esper.remove_handler("ev", handler)
    esper.dispatch_event("ev", 3)
    out.append(("events", heard, other))
    out.append(("worlds", world in esper.list_worlds(), world + "-other" in esper.list_worlds()))
    esper.switch_world("default")
    esper.delete_world(world + "-other")
    esper.delete_world(world)
    return out


def test_a_games_esper_calls_see_the_same_with_arakne_made_stepped_and_closed_around_them(game):
    alone = esper_session("fresh-1")
    esper.switch_world("my-game")
    sim = Simulation(parse_level(LEVEL))
    for _ in range(5):
        sim.step()
    assert esper.current_world == "my-game"
    guest = esper_session("fresh-2")
    sim.step()
    sim.set_pairs(0, 1)
    sim.close()
    assert guest == alone
    assert alone[0] == ("ids", 1, 2, 3)


def test_readme_and_embedding_doc_snippets_run_and_leave_no_trace(game):
    import pathlib
    import re

    root = pathlib.Path(__file__).resolve().parents[1]
    readme = (root / "README.md").read_text()
    section = readme.split("## Example", 1)[1].split("\n## ", 1)[0]
    guide = (root / "docs" / "embedding.md").read_text()
    runs = [re.findall(r"```python\n(.*?)```", section, re.DOTALL)]  # one reader, top to bottom
    runs += [[code] for code in re.findall(r"```python\n(.*?)```", guide, re.DOTALL)]
    assert [len(r) for r in runs] == [1, 1, 1, 1, 1, 1]
    for blocks in runs:
        before = set(esper.list_worlds())
        namespace = {}
        for code in blocks:
            code = code.replace("range(600)", "range(30)").replace("FRAMES = 600", "FRAMES = 30")
            exec(compile(code, "snippet", "exec"), namespace)  # noqa: S102 - the docs are the test
        assert set(esper.list_worlds()) <= before | {"game"}
        if "game" in esper.list_worlds():
            esper.switch_world("game")
            assert esper.get_component(Owner) == [] and esper.get_component(Leg) == []
            assert not any(isinstance(p, Stage) for p in esper._processors)
            esper.switch_world("my-game")
            esper.delete_world("game")
        assert esper.current_world == "my-game"


# -- a game in esper's example style, with a spider beside it or in a world of its own --------

def example_game(world, spider=None, frames=120):
    """esper's pygame example without the window: a player that moves, processors without dt.

    ``spider``: None, "same" (Arakne's processors in this world, run by
    esper.process()) or "separate" (its own world, stepped by sim.step()).
    Returns what the game saw each frame and how far the spider walked.
    """
    esper.switch_world(world)
    sim = Simulation(parse_level(LEVEL), context=world) if spider == "same" else \
        Simulation(parse_level(LEVEL)) if spider == "separate" else None
    player = esper.create_entity(Velocity(0.0), Position(100.0))
    enemy = esper.create_entity(Position(400.0))
    drawn = []

    class Render(esper.Processor):
        def process(self):
            drawn.append(sorted((e - player, p.x) for e, p in esper.get_component(Position)))

    esper.add_processor(Render())
    esper.add_processor(Movement())
    seen = []
    for frame in range(frames):
        if frame == 10:
            esper.component_for_entity(player, Velocity).x = 3
        if frame == 60:
            esper.component_for_entity(player, Velocity).x = -2
        esper.process()
        if sim is not None and spider == "separate":
            sim.step()
        seen.append((esper.current_world, user_processors(), drawn[-1],
                     esper.component_for_entity(enemy, Position).x))
    walked = None
    if sim is not None:
        walked = float(sim.crowd.pos[0, 2])
        sim.close()
    seen.append(("after close", user_processors(),
                 sorted(type(c).__name__ for e in esper.get_entities() for c in esper.components_for_entity(e))))
    esper.switch_world("my-game")
    esper.delete_world(world)
    return seen, walked


@pytest.mark.parametrize("spider", ["same", "separate"])
def test_an_esper_example_game_runs_exactly_as_without_arakne(game, spider):
    alone, _ = example_game("fresh-1")
    guest, walked = example_game("fresh-2", spider)
    assert walked > 1.0  # the spider walked under the game's bare esper.process() (or sim.step())
    strip = lambda rows: [(r[1:] if r[0] in ("fresh-1", "fresh-2") else r) for r in rows]
    assert strip(guest) == strip(alone)
    assert all(r[0] == "fresh-2" for r in guest[:-1])
    assert alone[-1] == ("after close", [("Render", 0), ("Movement", 0)], ["Position", "Position", "Velocity"])
