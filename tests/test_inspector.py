"""The inspector's panel model, headless: keys and ranges from the level schema, live binding, refusals."""

from __future__ import annotations

import math

import numpy as np
import pytest
from arakne.game.inspector.history import History, height_over_ground, tilt_degrees
from arakne.game.inspector.model import Inspector, Rejected, params_of
from arakne.game.level import (
    BodySpec,
    LegsSpec,
    MoverSpec,
    NoiseSpec,
    level_problems,
    level_to_dict,
    load_level,
    parse_level,
)
from arakne.game.world import Simulation


@pytest.fixture
def sim():
    s = Simulation(load_level("playground"))
    yield s
    s.close()


@pytest.fixture
def hills():
    s = Simulation(load_level("procedural"))
    yield s
    s.close()


def rows(sim, s=0):
    c = sim.crowd
    return slice(int(c.leg_start[s]), int(c.leg_start[s] + c.leg_count[s]))


def test_every_level_key_of_body_legs_mover_and_noise_is_listed():
    from arakne.game.level.models import RigLegSpec

    for name, spec in (("body", BodySpec), ("legs", LegsSpec), ("mover", MoverSpec), ("noise", NoiseSpec),
                       ("rig", RigLegSpec)):
        # a rig is edited leg by leg, in a section of its own
        assert [p.key for p in params_of(name)] == [k for k in spec.model_fields if (name, k) != ("legs", "rig")]
    assert [p.key for p in params_of("terrain")] == ["kind", "seed", "resolution"]


def test_ranges_come_from_the_schema():
    m = {p.path: p for name in ("body", "legs", "mover", "terrain", "noise") for p in params_of(name)}
    assert (m["legs.pairs"].lo, m["legs.pairs"].hi, m["legs.pairs"].kind) == (1, 16, "int")
    assert (m["noise.octaves"].lo, m["noise.octaves"].hi) == (1, 12)
    assert (m["terrain.resolution"].lo, m["terrain.resolution"].hi) == (2, 1024)
    assert (m["body.tilt"].lo, m["body.tilt"].hi) == (0.0, 1.0)
    assert (m["noise.persistence"].lo, m["noise.persistence"].hi) == (0.0, 1.0)
    assert m["legs.step_gap"].lo > 0.0  # gt=0: exclusive, so the smallest value is just above 0
    assert m["legs.segments"].kind == "list" and (m["legs.segments"].min_len, m["legs.segments"].max_len) == (1, 8)
    assert m["legs.pole_delta"].kind == "vector" and m["legs.pole_delta"].min_len == 3
    assert m["mover.climb"].kind == "bool" and m["terrain.kind"].choices == ("plane", "noise", "heightmap")
    for p in m.values():  # the slider's span always lies inside the schema's range
        if p.kind in ("float", "int") and p.key != "seed":
            lo, hi = p.slider_span(p.soft_lo)
            assert p.lo <= lo <= hi <= p.hi


def test_per_leg_settings_apply_in_place(sim):
    m = Inspector(sim)
    assert m.set("legs.step_height", 0.8) == 0.8
    assert np.all(sim.crowd.step_height[rows(sim)] == 0.8)
    m.set("legs.leg_speed", 9.0)
    m.set("legs.iterations", 20)
    assert np.all(sim.crowd.leg_speed[rows(sim)] == 9.0) and np.all(sim.crowd.iterations[rows(sim)] == 20)
    m.set("mover.turn_speed", 90.0)
    assert math.isclose(float(sim.crowd.turn_speed[0]), math.radians(90.0))
    m.set("mover.move_speed", 1.0)
    m.set("body.tilt", 0.0)
    assert float(sim.crowd.move_speed[0]) == 1.0 and float(sim.crowd.tilt[0]) == 0.0
    assert sim.specs[0].legs.step_height == 0.8  # what a save writes


def test_a_higher_step_height_lifts_the_feet_higher(sim):
    def apex(frames):
        best = 0.0
        for _ in range(frames):
            sim.step()
            r = rows(sim)
            lift = (sim.crowd.handle[r, 1] - sim.crowd.target_pos[r, 1])[sim.crowd.stepping[r]]
            best = max(best, float(lift.max(initial=0.0)))
        return best

    low = apex(120)
    Inspector(sim).set("legs.step_height", 0.9)
    high = apex(120)
    assert low < 0.45 and high > 0.7


def test_pairs_and_segments_rebuild_the_legs_and_keep_the_body(sim):
    m = Inspector(sim)
    for _ in range(30):
        sim.step()
    pos = sim.crowd.pos.copy()
    m.set("legs.pairs", 3)
    assert int(sim.crowd.leg_count[0]) == 6
    np.testing.assert_allclose(sim.crowd.pos[:, [0, 2]], pos[:, [0, 2]])
    m.set("legs.segments", [0.5, 0.6, 0.7, 0.5])
    assert np.all(sim.crowd.nbones == 4)
    for _ in range(10):
        sim.step()
    r = rows(sim)
    bones = np.linalg.norm(np.diff(sim.crowd.joints[r], axis=1), axis=2)
    np.testing.assert_allclose(bones, np.tile([0.5, 0.6, 0.7, 0.5], (6, 1)), rtol=1e-3)
    assert m.set("legs.pairs", 99) == 16  # clamped to the schema's range
    assert int(sim.crowd.leg_count[0]) == 32


def test_bad_values_never_reach_the_simulation(sim):
    m = Inspector(sim)
    for bad in (float("nan"), float("inf"), "1", True, None):
        with pytest.raises(Rejected):
            m.set("legs.step_gap", bad)
    # out of the schema's range: clamped
    assert m.set("body.tilt", 7.0) == 1.0
    assert m.set("mover.move_speed", -3.0) == 0.0
    # past what the level checks allow: stopped at the limit, and the panel says why
    gap = m.set("legs.step_gap", 50.0)
    assert 0.5 < gap < 50.0 and "limit" in m.message
    stop = m.set("mover.stop_distance", 100.0)
    assert stop <= sim.specs[0].mover.slow_distance + 1e-9
    with pytest.raises(Rejected):
        m.set("legs.segments", [])
    with pytest.raises(Rejected):
        m.set("terrain.kind", "lava")
    assert level_problems(m.tuned_level(), "") == []


def test_random_edits_always_leave_a_valid_level(sim):
    rng = np.random.default_rng(3)
    m = Inspector(sim)
    params = [p for name in ("body", "legs", "mover") for p in m.sections[name]]
    for _ in range(150):
        p = params[rng.integers(len(params))]
        if p.kind == "bool":
            value = bool(rng.integers(2))
        elif p.kind == "choice":  # body.height_from
            value = p.choices[rng.integers(len(p.choices))]
        elif p.kind in ("vector", "list"):
            n = p.min_len if p.kind == "vector" else int(rng.integers(1, 5))
            value = list(rng.uniform(p.soft_lo * 1.5 - 0.5, p.soft_hi * 1.5, n))
        else:
            value = float(rng.uniform(p.soft_lo - 1.0, p.soft_hi * 1.5))
        try:
            m.set(p, value)
        except Rejected:
            pass
        assert level_problems(m.tuned_level(), "") == []
    parse_level(level_to_dict(m.tuned_level()))  # strict: a level validate accepts
    for _ in range(5):
        sim.step()
    assert np.isfinite(sim.crowd.joints).all()


def test_noise_keys_regenerate_the_terrain(hills):
    m = Inspector(hills)
    before, version = hills.terrain.heights.copy(), hills.terrain.version
    assert m.set("noise.amplitude", 3.0) == 3.0
    assert m.set("noise.octaves", 40) == 12
    assert hills.terrain.version > version and not np.array_equal(before, hills.terrain.heights)
    from arakne.systems.terrain_gen import height_at

    c = hills.crowd  # the spiders stand on the new ground at once (no step needed)
    ground = height_at(hills.terrain.heights, hills.terrain.size, c.pos[:, 0], c.pos[:, 2])
    assert np.all(c.pos[:, 1] > ground)
    assert hills.terrain.noise.octaves == 12 and hills.terrain.noise.amplitude == 3.0
    m.set("terrain.resolution", 64)
    m.set("noise.offset", [5.0, -3.0])
    hills.step()
    assert hills.terrain.heights.shape == (64, 64)
    t = m.tuned_level().terrain
    assert (t.resolution, t.noise.octaves, t.noise.offset) == (64, 12, [5.0, -3.0])


def test_pipeline_systems_can_be_switched_off_and_on(sim):
    m = Inspector(sim)
    names = [n for n, _, _ in m.systems()]
    assert names == sim.pipeline.names() and all(owner == "arakne" for _, owner, _ in m.systems())
    m.set_enabled("steering", False)
    start = sim.crowd.pos.copy()
    for _ in range(20):
        sim.step()
    np.testing.assert_allclose(sim.crowd.pos[:, [0, 2]], start[:, [0, 2]])  # nobody walks
    assert ("steering", "arakne", False) in m.systems()
    m.set_enabled("steering", True)
    for _ in range(20):
        sim.step()
    assert np.linalg.norm(sim.crowd.pos[0, [0, 2]] - start[0, [0, 2]]) > 0.1
    with pytest.raises(KeyError):
        m.set_enabled("no-such-system", False)


def test_the_plots_history_follows_the_selected_spider():
    sim = Simulation(load_level("colony"))
    try:
        h = History(seconds=0.5)
        for _ in range(40):
            sim.step()
            h.push(sim, 2)
        assert h.n == h.capacity == 30 and h.legs == int(sim.crowd.leg_count[2])
        t = h.series("t")
        assert np.all(np.diff(t) > 0) and math.isclose(t[-1], sim.t)
        assert h.series("swing").shape == (30, h.legs)
        assert np.all(h.series("height") > 0) and np.all(h.series("stage_ms") >= 0)
        h.push(sim, 3)  # another spider: starts over
        assert h.n == 1 and h.spider == 3
    finally:
        sim.close()


def test_tilt_and_height_measures():
    assert tilt_degrees([0.0, 1.0, 0.0]) == 0.0
    assert math.isclose(float(tilt_degrees([math.sin(0.3), math.cos(0.3), 0.0])), math.degrees(0.3))
    assert height_over_ground([0, 1.5, 0], [0, 1, 0], [[1, 0.5, 0], [-1, 0.5, 0]]) == 1.0


def test_noise_too_steep_to_walk_stops_at_the_levels_limit(hills):
    """A slider can ask for cliffs a level file may not: it stops where the level check would refuse."""
    from arakne.game.level.checks import MAX_STEEPNESS, steepness

    m = Inspector(hills)
    got = m.set("noise.amplitude", 1000.0)
    assert got < 1000.0 and "stopped at the limit" in m.message and "steepness" in m.message
    assert steepness(m.tuned_level().terrain) <= MAX_STEEPNESS
    assert steepness(hills.level.terrain) <= MAX_STEEPNESS
