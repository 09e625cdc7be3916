"""The pipeline: named stages, ordering by name, edits, and esper priorities."""

from __future__ import annotations

import esper
import pytest
from helpers import scratch_world

from arakne.game.pipeline import STAGES, Pipeline, PipelineError
from arakne.game.world import default_pipeline

BUILT_IN = list(STAGES[:-1])  # headless: no render


class Proc:
    def __init__(self, name=None):
        if name:
            self.name = name

    def process(self, dt):
        pass


class Other(Proc):
    pass


def names_of(*names):
    p = Pipeline()
    for n in names:
        p.add(Proc(), name=n)
    return p


# -- the default order ------------------------------------------------------------

def test_default_stage_order():
    assert STAGES == ("navigate", "steering", "climb_steering", "terrain", "grounding", "climb_grounding", "gait",
                      "body", "climb_body", "ik", "render")
    assert default_pipeline().names() == BUILT_IN
    assert default_pipeline(with_render=True).names() == list(STAGES)


def test_built_in_stages_have_no_owner():
    p = default_pipeline()
    assert all(p.owner_of(n) is None for n in p.names())


# -- add ------------------------------------------------------------------------------

def test_add_after_lands_right_after_the_anchor():
    p = default_pipeline()
    p.add(Proc(), name="x", after="gait")
    assert p.names() == ["navigate", "steering", "climb_steering", "terrain", "grounding", "climb_grounding",
                         "gait", "x", "body", "climb_body", "ik"]
    # a second add after the same anchor also lands right after it; x still after gait
    p.add(Proc(), name="y", after="gait")
    assert p.names()[6:9] == ["gait", "y", "x"]


def test_add_before_lands_right_before_the_anchor():
    p = default_pipeline()
    p.add(Proc(), name="x", before="gait")
    assert p.names()[5:8] == ["climb_grounding", "x", "gait"]
    p.add(Proc(), name="first", before="navigate")
    assert p.names()[0] == "first"


def test_add_after_an_earlier_added_system():
    p = default_pipeline()
    p.add(Proc(), name="x", after="gait")
    p.add(Proc(), name="y", after="x")
    p.add(Proc(), name="z", before="x")
    assert p.names()[6:10] == ["gait", "z", "x", "y"]


def test_add_with_both_anchors():
    p = default_pipeline()
    assert p.add(Proc(), name="x", after="terrain", before="ik") == "x"
    assert p.names().index("x") == p.names().index("terrain") + 1


def test_add_without_anchor_goes_last_but_before_render():
    p = default_pipeline(with_render=True)
    p.add(Proc(), name="x")
    assert p.names()[-2:] == ["x", "render"]
    q = default_pipeline()
    q.add(Proc(), name="x")
    assert q.names()[-1] == "x"


def test_default_name_is_the_processor_name_then_the_class_name():
    p = Pipeline()
    assert p.add(Proc("named")) == "named"
    assert p.add(Other()) == "Other"
    assert p.names() == ["named", "Other"]


def test_anchoring_to_absent_render_means_the_end_headless():
    p = default_pipeline()
    p.add(Proc(), name="overlay", before="render")
    p.add(Proc(), name="after_all", after="render")
    assert p.names()[-2:] == ["overlay", "after_all"]
    q = default_pipeline(with_render=True)
    q.add(Proc(), name="overlay", before="render")
    assert q.names()[-2:] == ["overlay", "render"]


# -- failures -------------------------------------------------------------------------

def test_unknown_anchor_fails_with_a_suggestion_and_the_known_names():
    p = default_pipeline()
    with pytest.raises(PipelineError) as e:
        p.add(Proc(), name="x", after="gaitt")
    msg = str(e.value)
    assert "unknown system or stage 'gaitt'" in msg
    assert "did you mean 'gait'?" in msg
    assert "steering, terrain" in msg
    assert p.names() == BUILT_IN  # nothing changed
    with pytest.raises(PipelineError, match="unknown system or stage 'nope'"):
        p.add(Proc(), name="x", before="nope")


def test_duplicate_names_fail():
    p = default_pipeline()
    with pytest.raises(PipelineError, match=r"duplicate system name 'gait' \(already added as a built-in stage\).*replace"):
        p.add(Proc(), name="gait")
    p.owner = "mod_a.py"
    p.add(Proc(), name="x")
    p.owner = None
    with pytest.raises(PipelineError, match=r"duplicate system name 'x' \(already added by mod mod_a.py\)"):
        p.add(Proc(), name="x", after="ik")
    assert p.names() == BUILT_IN + ["x"]


@pytest.mark.parametrize("after,before", [
    ("ik", "steering"),        # ik runs after steering
    ("body", "gait"),
    ("gait", "gait"),          # both ways at once
])
def test_impossible_orders_are_cycles(after, before):
    p = default_pipeline()
    with pytest.raises(PipelineError, match="cycle"):
        p.add(Proc(), name="x", after=after, before=before)
    assert p.names() == BUILT_IN


def test_cycle_through_added_systems():
    p = default_pipeline()
    p.add(Proc(), name="x", after="gait")
    with pytest.raises(PipelineError, match=r"cycle: 'y' cannot run after 'body' and before 'x'"):
        p.add(Proc(), name="y", after="body", before="x")


def test_self_anchor_fails():
    p = default_pipeline()
    with pytest.raises(PipelineError, match="relative to itself"):
        p.add(Proc(), name="x", after="x")


def test_not_a_processor_fails_clearly():
    p = Pipeline()
    with pytest.raises(PipelineError, match="not a processor"):
        p.add(object(), name="x")
    with pytest.raises(PipelineError, match=r"got the class Proc.*Proc\(\)"):
        p.add(Proc, name="x")

    class NoDt:
        def process(self):
            pass

    with pytest.raises(PipelineError, match="must accept one argument, the time step dt"):
        p.add(NoDt(), name="x")
    with pytest.raises(PipelineError, match="must be a system or stage name"):
        p.add(Proc(), name="x", after=3)
    assert p.names() == []


# -- replace / remove ---------------------------------------------------------------

def test_replace_keeps_the_slot_and_name_and_records_the_owner():
    p = default_pipeline()
    p.add(Proc(), name="x", after="gait")
    new = Proc()
    p.owner = "wave.py"
    old = p.replace("gait", new)
    p.owner = None
    assert p.names() == ["navigate", "steering", "climb_steering", "terrain", "grounding", "climb_grounding",
                         "gait", "x", "body", "climb_body", "ik"]
    assert p.get("gait") is new and old is not new
    assert p.owner_of("gait") == "wave.py"
    assert p.describe("gait") == "system 'gait' (mod wave.py)"
    assert p.describe("body") == "system 'body'"
    with pytest.raises(PipelineError, match="unknown system or stage 'gaitt'"):
        p.replace("gaitt", Proc())
    with pytest.raises(PipelineError, match="not a processor"):
        p.replace("gait", 42)


def test_remove_then_anchoring_to_it_is_unknown():
    p = default_pipeline()
    p.add(Proc(), name="x", after="gait")
    p.owner = "remover.py"
    p.remove("gait")
    p.owner = None
    assert p.names() == ["navigate", "steering", "climb_steering", "terrain", "grounding", "climb_grounding",
                         "x", "body", "climb_body", "ik"]
    with pytest.raises(PipelineError) as e:
        p.add(Proc(), name="y", after="gait")
    assert "unknown system or stage 'gait'" in str(e.value)
    assert "removed by mod remover.py" in str(e.value)
    with pytest.raises(PipelineError, match="unknown system or stage 'gait'"):
        p.remove("gait")
    # the name is free again
    p.add(Proc(), name="gait", before="body")
    assert p.names().index("gait") == p.names().index("body") - 1


def test_removed_render_is_not_treated_as_absent():
    p = default_pipeline(with_render=True)
    p.remove("render")
    with pytest.raises(PipelineError, match="unknown system or stage 'render'"):
        p.add(Proc(), name="x", before="render")


# -- esper --------------------------------------------------------------------------

@pytest.fixture
def world():
    with scratch_world("test-pipeline"):
        yield


def test_install_gives_esper_the_same_order(world):
    p = default_pipeline(with_render=True)
    p.add(Proc(), name="a", after="gait")
    p.add(Other(), name="b", before="steering")
    p.install()
    by_priority = sorted(esper._processors, key=lambda proc: -proc.priority)
    assert [stage.processor for stage in by_priority] == [proc for _, proc in p.items()]
    assert list(esper._processors) == p.installed()  # esper's run order
    assert [stage.name for stage in p.installed()] == p.names()
    prios = [proc.priority for proc in esper._processors]
    assert prios == sorted(prios, reverse=True) and len(set(prios)) == len(prios)


def test_install_again_leaves_no_stale_processor(world):
    p = Pipeline()
    p.add(Proc(), name="one")
    p.add(Proc(), name="two")  # the same class twice
    p.install()
    p.remove("one")
    p.install()
    assert [stage.processor for stage in esper._processors] == [p.get("two")]
