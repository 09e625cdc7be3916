"""Arakne as a library a game adopts (issue 24): one import, spawn/despawn by id, the game's own
ground (heightmap, set_heights, set_obstacles), events."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import esper
import numpy as np
import pytest

import arakne
from arakne.game.trace import frame_record
import judge

EVENTS = ("arakne_footfall", "arakne_arrived", "arakne_blocked", "arakne_unreachable")


class Recorder:
    """Every Arakne event, in order (held by the test: esper keeps handlers weakly)."""

    def __init__(self):
        self.events = []
        self.handlers = []
        for name in EVENTS:
            def handler(*args, _name=name):
                self.events.append((_name, esper.current_world, args[0].frame) + args)
            self.handlers.append(handler)
            esper.set_handler(name, handler)

    def close(self):
        for name, handler in zip(EVENTS, self.handlers):
            esper.remove_handler(name, handler)

    def of(self, name):
        return [e for e in self.events if e[0] == name]


@pytest.fixture
def recorder():
    r = Recorder()
    yield r
    r.close()


def hills(n=64, size=30.0):
    """A smooth heightfield (row = z, column = x) with 0.6 m of relief."""
    x = np.linspace(-size / 2, size / 2, n)
    X, Z = np.meshgrid(x, x)
    return 0.3 * np.sin(X / 3.0) * np.cos(Z / 4.0) + 0.3


def per_id(records):
    """{id: [one-spider records, frames in a row]} from whole-sim records."""
    out: dict[int, list] = {}
    for rec in records:
        for sp in rec["spiders"]:
            out.setdefault(sp["id"], []).append({"frame": rec["frame"], "spiders": [sp]})
    return out


def test_import_arakne_is_light():
    code = ("import sys, arakne; heavy = ('numba', 'pygame', 'OpenGL', 'imgui_bundle', 'matplotlib', 'scipy');"
            "print([m for m in sys.modules if m.split('.')[0] in heavy or m.startswith('arakne.systems')])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
    for name in ("Simulation", "load_level", "parse_level", "UserError", "Leg", "LegTarget", "Pole", "Body",
                 "Mover", "Terrain", "Obstacles"):
        assert getattr(arakne, name) is not None
    assert arakne.UserError is __import__("arakne.game.errors", fromlist=["UserError"]).UserError


def test_a_headless_walk_on_compiled_kernels_never_imports_scipy_and_a_games_own_dot_still_compiles():
    """numba looks for a BLAS in scipy.linalg (0.4 s) when it is imported and when its first kernel loads;
    no Arakne kernel uses BLAS, so a walk on the playground imports no scipy. A game's own kernel that
    calls ``np.dot`` afterwards still compiles (numba imports scipy then)."""
    code = ("import sys, numpy as np, arakne; sim = arakne.Simulation(arakne.load_level('playground'));"
            "sim.step(); sim.step(); seen = sorted(m for m in sys.modules if m.split('.')[0] == 'scipy');"
            "import numba; dot = numba.njit(lambda a, b: np.dot(a, b));"
            "print(seen, dot(np.arange(3.0), np.ones(3)), 'scipy.linalg' in sys.modules)")
    env = {**os.environ, "ARAKNE_JIT": "wait", "ARAKNE_NO_ENTRY_POINT_MODS": "1"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env).stdout
    assert out.split() == ["[]", "3.0", "True"]


def test_heightmap_from_npy_png_and_rows(tmp_path):
    from PIL import Image

    grid = hills(33)
    np.save(tmp_path / "ground.npy", grid)
    (tmp_path / "a.json").write_text(json.dumps(
        {"format": 1, "terrain": {"kind": "heightmap", "size": 30, "heights": "ground.npy"}}))
    level = arakne.load_level(tmp_path / "a.json")
    assert np.array_equal(level.terrain.grid, grid)
    png = (np.linspace(0, 1, 16 * 16).reshape(16, 16) * 65535).astype(np.uint16)
    Image.fromarray(png).save(tmp_path / "g16.png")
    Image.fromarray((png >> 8).astype(np.uint8)).save(tmp_path / "g8.png")
    for name, tol in (("g16.png", 1e-9), ("g8.png", 1 / 255)):
        (tmp_path / "b.json").write_text(json.dumps(
            {"format": 1, "terrain": {"kind": "heightmap", "size": 30, "heights": name, "height_scale": 2.0}}))
        got = arakne.load_level(tmp_path / "b.json").terrain.grid
        assert np.abs(got - png / 65535 * 2.0).max() <= 2.0 * tol
    inline = arakne.parse_level({"format": 1, "terrain": {"kind": "heightmap", "size": 30,
                                                          "heights": [[0, 1], [2, 3]]}})
    assert inline.terrain.grid.tolist() == [[0, 1], [2, 3]]
    arr = arakne.parse_level({"format": 1, "terrain": {"kind": "heightmap", "size": 30, "heights": grid}})
    sim = arakne.Simulation(arr)
    try:
        assert np.array_equal(sim.terrain.heights, grid)
    finally:
        sim.close()
    assert "heightmap" in json.dumps(arakne.level_schema()) and "height_scale" in json.dumps(arakne.level_schema())


@pytest.mark.parametrize("heights, path, words", [
    ([[0, 1], [2]], "terrain.heights[1]", "ragged"),
    ([[0, 1], [2, float("nan")]], "terrain.heights[1][1]", "finite"),
    ([[0]], "terrain.heights", "2..1024"),
    ("missing.npy", "terrain.heights", "no such file"),
    (None, "terrain.heights", "needs its heights"),
])
def test_a_bad_grid_is_one_error_naming_the_key(heights, path, words):
    terrain = {"kind": "heightmap", "size": 30}
    if heights is not None:
        terrain["heights"] = heights
    with pytest.raises(arakne.UserError) as err:
        arakne.parse_level({"format": 1, "terrain": terrain}, "lvl.json")
    assert err.value.path == path and words in str(err.value)
    assert "\n" not in str(err.value)


def test_the_cli_reports_a_bad_heightmap_file(tmp_path):
    (tmp_path / "bad.npy").write_bytes(b"not a numpy file")
    (tmp_path / "c.json").write_text(json.dumps(
        {"format": 1, "terrain": {"kind": "heightmap", "size": 30, "heights": "bad.npy"}}))
    run = subprocess.run([sys.executable, "-m", "arakne.game", "validate", str(tmp_path / "c.json")],
                         capture_output=True, text=True)
    assert run.returncode == 2
    assert run.stderr.count("\n") == 1 and "terrain.heights: cannot read the .npy" in run.stderr


@pytest.mark.slow
def test_spawn_walk_despawn_on_a_heightmap(tmp_path, recorder):
    """The issue's script: heightmap from .npy, three spawned, one despawned mid-walk, one more."""
    grid = hills()
    np.save(tmp_path / "g.npy", grid)
    (tmp_path / "lvl.json").write_text(json.dumps({"format": 1, "terrain": {
        "kind": "heightmap", "size": 30, "heights": "g.npy"}, "spiders": []}))
    sim = arakne.Simulation(arakne.load_level(tmp_path / "lvl.json"))
    try:
        quick = {"slow_distance": 1.0}
        a = sim.spawn({"position": [-5, -4], "target": [-5, 2], "mover": quick})
        b = sim.spawn({"position": [0, -4], "target": [0, 2], "mover": quick})
        c = sim.spawn({"position": [5, -4], "target": [5, 2], "mover": quick})
        assert (a, b, c) == (0, 1, 2) and sim.ids == [0, 1, 2]
        records = []
        for frame in range(480):
            if frame == 60:
                sim.despawn(b)
                d = sim.spawn({"position": [0, 6], "heading": 180, "target": [0, 1], "mover": quick})
                assert d == 3 and sim.ids == [0, 2, 3]
            sim.step()
            records.append(frame_record(sim))
            assert [sp["id"] for sp in records[-1]["spiders"]] == sim.ids
            assert sim.crowd.ids.tolist() == sim.ids
        with pytest.raises(arakne.UserError, match="despawned"):
            sim.set_target(b, (0, 0))
        tracks = per_id(records)
        terrain, obstacles = sim.terrain, sim.obstacles
        spec = sim.specs[0]
        for sid, recs in tracks.items():
            arr = judge.arrays(recs)
            fails = judge.chain_checks(arr, list(spec.legs.segments))
            fails += judge.feet_on_ground(arr, terrain, obstacles)  # judged against the grid itself
            fails += judge.feet_not_in_ground(arr, terrain, obstacles)
            fails += judge.speed(arr, spec.mover.move_speed, 1 / 60)
            assert not fails, (sid, fails)
        # one footfall per landing in the trace, at the landed foot
        landings = []
        for prev, rec in zip(records, records[1:]):
            before = {sp["id"]: sp for sp in prev["spiders"]}
            for sp in rec["spiders"]:
                old = before.get(sp["id"])
                if old is None:
                    continue
                for leg, (was, now) in enumerate(zip(old["stepping"], sp["stepping"])):
                    if was and not now:
                        landings.append((rec["frame"], sp["id"], leg, sp["handles"][leg]))
        falls = recorder.of("arakne_footfall")
        assert len(landings) > 50
        first = records[0]["frame"]  # a landing in the first frame has no trace frame before it
        counted = [e for e in falls if e[2] > first]
        assert len(counted) == len(landings)
        for (frame, sid, leg, hand), ev in zip(landings, counted):
            assert ev[2] == frame and ev[4:6] == (sid, leg) and np.allclose(ev[6], hand, atol=1e-6)
        assert all(ev[3] is sim for ev in falls)
        arrived = recorder.of("arakne_arrived")
        reached = [s for s in sim.ids if np.hypot(*(sim.crowd.target[sim.row_of(s)]
                                                   - sim.crowd.pos[sim.row_of(s), [0, 2]])) <= 0.31]
        assert sorted(e[4] for e in arrived) == sorted(reached) and len(reached) == 3
    finally:
        sim.close()


def test_a_bad_spawn_names_the_path_and_changes_nothing(make_sim):
    sim = make_sim({"format": 1, "terrain": {"kind": "plane", "size": 20}})
    sim.step()
    before = {k: np.copy(getattr(sim.crowd, k)) for k in ("pos", "handle", "ids", "joints")}
    with sim.world():
        n_ent = len(esper._entities)
    for bad, path in (({"position": [3, 0], "legs": {"pairs": 99}}, "legs.pairs"),
                      ({"position": [30, 0]}, "position"),
                      ({"positon": [0, 0]}, "positon"),
                      ("spider", "$")):
        with pytest.raises(arakne.UserError) as err:
            sim.spawn(bad)
        assert err.value.path == path and "\n" not in str(err.value)
    with pytest.raises(arakne.UserError):
        sim.spawn({}, entity=12345)
    with pytest.raises(arakne.UserError):
        sim.despawn(7)
    with pytest.raises(arakne.UserError):
        sim.set_obstacles([{"shape": "box", "center": [0, 0, 0]}])
    with pytest.raises(arakne.UserError):
        sim.set_heights([[0, 1], [1]])
    assert sim.ids == [0]
    for k, v in before.items():
        assert np.array_equal(getattr(sim.crowd, k), v)
    with sim.world():
        assert len(esper._entities) == n_ent


def test_spawn_on_the_games_entity_and_despawn_leaves_it():
    from dataclasses import dataclass

    @dataclass
    class Health:
        hp: int = 10

    esper.switch_world("lib-game")
    recorder = Recorder()  # esper keeps handlers per world: these are the game's
    try:
        monster = esper.create_entity(Health(7))
        sim = arakne.Simulation(arakne.parse_level({"format": 1, "terrain": {"kind": "plane", "size": 20},
                                                    "spiders": []}), context="lib-game")
        sid = sim.spawn({"position": [0, 0], "target": [0, 4]}, entity=monster)
        body = esper.component_for_entity(monster, arakne.Body)
        assert body.id == sid and esper.component_for_entity(monster, Health).hp == 7
        legs = [leg for _, leg in esper.get_component(arakne.Leg)]
        assert len(legs) == 8 and all(leg.spider == monster for leg in legs)
        for _ in range(60):
            esper.process(1 / 60)  # your loop steps it; the events come too
        assert body.position[2] > 0.2
        assert recorder.of("arakne_footfall") and all(e[1] == "lib-game" for e in recorder.events)
        other = sim.spawn({"position": [4, 0]})
        sim.despawn(sid)
        assert esper.entity_exists(monster) and esper.component_for_entity(monster, Health).hp == 7
        assert not esper.has_component(monster, arakne.Body) and not esper.has_component(monster, arakne.Mover)
        assert len(esper.get_component(arakne.Leg)) == 8 and sim.ids == [other]
        sim.close()
        assert esper.entity_exists(monster) and esper.get_component(arakne.Leg) == []
    finally:
        recorder.close()
        esper.switch_world("default")
        esper.delete_world("lib-game")


def test_a_lift_carries_a_standing_spider(make_sim):
    box = {"shape": "box", "center": [0, 0.25, 0], "size": [5, 0.5, 5]}
    sim = make_sim({"format": 1, "terrain": {"kind": "plane", "size": 20}, "obstacles": [box],
                    "spiders": [{"position": [0, 0]}]})
    for _ in range(20):
        sim.step()
    start = sim.crowd.pos[0, 1]
    records = []
    for f in range(100):
        top = 0.5 + 0.01 * (f + 1)
        sim.set_obstacles([{**box, "center": [0, top - 0.25, 0]}])
        sim.step()
        rec = frame_record(sim)
        records.append(rec)
        sp = rec["spiders"][0]
        for h, st in zip(sp["handles"], sp["stepping"]):
            if not st:
                assert -0.03 <= h[1] - top <= 0.03, (f, h, top)  # on the moving top, never inside
    assert sim.crowd.pos[0, 1] == pytest.approx(start + 1.0, abs=0.05)
    arr = judge.arrays(records)
    assert not judge.gait(arr) + judge.bone_lengths(arr, [0.6, 0.8, 0.9]) + judge.roots_fixed(arr)
    # planted feet move with the top, they do not slide on it
    h, st = arr["handles"], arr["stepping"]
    both = ~st[1:] & ~st[:-1]
    move = h[1:] - h[:-1] - np.array([0.0, 0.01, 0.0])
    assert np.where(both, np.linalg.norm(move, axis=2), 0).max() < 1e-3


def test_a_crater_under_a_standing_spider(make_sim):
    n, size = 65, 20.0
    sim = make_sim({"format": 1, "terrain": {"kind": "heightmap", "size": size, "heights": np.zeros((n, n))},
                    "spiders": [{"position": [0, 0]}]})
    for _ in range(20):
        sim.step()
    x = np.linspace(-size / 2, size / 2, n)
    X, Z = np.meshgrid(x, x)
    crater = -1.0 * np.clip(1.0 - np.hypot(X, Z) / 4.0, 0.0, None) ** 0.5  # 1 m deep, 4 m wide
    sim.set_heights(crater)
    assert sim.terrain.heights.min() == pytest.approx(-1.0)
    records = []
    for _ in range(60):
        sim.step()
        records.append(frame_record(sim))
    arr = judge.arrays(records)
    fails = judge.chain_checks(arr, [0.6, 0.8, 0.9])
    fails += judge.feet_on_ground(arr, sim.terrain, sim.obstacles)
    fails += judge.feet_not_in_ground(arr, sim.terrain, sim.obstacles)
    fails += judge.body_in_solids(arr, sim.terrain, sim.obstacles, sim.specs[0].body)
    assert not fails, fails
    settled = judge.height_along_up(arr)[29:]
    assert np.abs(settled - 0.6).max() <= 0.05
    assert arr["handles"][29, :, 1].mean() < -0.5 and arr["body"][29, 1] < -0.1  # down in the crater


def _tracks(sim, frames, at=None):
    """{id: [trace spider dicts]} over ``frames`` steps; ``at`` {frame: callable(sim)} runs before that step."""
    out: dict[int, list] = {}
    for f in range(frames):
        if at and f in at:
            at[f](sim)
        sim.step()
        for sp in frame_record(sim)["spiders"]:
            out.setdefault(sp["id"], []).append(sp)
    return out


def test_spawn_and_despawn_leave_the_others_walk_exactly_as_it_was(make_sim):
    """No rebuild of everyone else's state: the other spiders walk byte for byte as without the change."""
    level = {"format": 1, "terrain": {"kind": "noise", "size": 40, "resolution": 64},
             "obstacles": [{"shape": "box", "center": [-8, 0.5, 4], "size": [3, 1, 1]}],
             "spiders": [{"position": [-8, -4], "target": [-8, 10]}, {"position": [8, -4], "target": [8, 10]},
                         {"position": [0, -8], "target": [0, 8]}]}
    plain = _tracks(make_sim(level), 240)
    changed = _tracks(make_sim(level), 240, at={
        40: lambda s: s.spawn({"position": [14, 14], "target": [14, 6]}),
        80: lambda s: s.despawn(2),
        120: lambda s: s.despawn(3),
        130: lambda s: s.spawn({"position": [-14, 14]}),
    })
    assert set(changed) == {0, 1, 2, 3, 4}
    for sid in (0, 1):
        assert changed[sid] == plain[sid], sid
    assert changed[2] == plain[2][:80]


def test_blocked_and_unreachable_events(make_sim):
    sim = make_sim({"format": 1, "terrain": {"kind": "plane", "size": 30}, "obstacles": [
        {"shape": "box", "center": [0, 2, 4], "size": [10, 4, 0.5]},  # a wall across the way
        {"shape": "box", "center": [8, 2, 8], "size": [0.5, 4, 6]}, {"shape": "box", "center": [12, 2, 8],
                                                                     "size": [0.5, 4, 6]},
        {"shape": "box", "center": [10, 2, 5], "size": [4.5, 4, 0.5]},
        {"shape": "box", "center": [10, 2, 11], "size": [4.5, 4, 0.5]}],  # a closed room
        "spiders": [{"position": [0, 0], "target": [0, 8], "mover": {"navigate": False}},
                    {"position": [10, -4], "target": [10, 8]}]})
    rec = Recorder()
    try:
        for _ in range(240):
            sim.step()
    finally:
        rec.close()
    blocked = rec.of("arakne_blocked")
    assert blocked and blocked[0][4] == 0 and all(e[3] is sim for e in blocked)
    assert len(blocked) == len({e[2] for e in blocked})  # told when it becomes blocked, not every frame
    unreachable = rec.of("arakne_unreachable")
    assert [e[4] for e in unreachable] == [1] and unreachable[0][5] == (10.0, 8.0)
    assert bool(sim.crowd.unreachable[sim.row_of(1)])


def test_set_heights_rebuilds_the_walkable_maps_over_frames(make_sim):
    sim = make_sim({"format": 1, "terrain": {"kind": "plane", "size": 20},
                    "spiders": [{"position": [0, -5], "target": [0, 5]}]})
    for _ in range(5):
        sim.step()
    nav = sim.pipeline.get("navigate")
    assert nav.grids and not nav.rebuilding
    grid = np.zeros((41, 41))
    grid[18:23, :] = 3.0  # a ridge across the way
    sim.set_heights(grid)
    sim.step()
    assert nav.rebuilding or nav.build_work > 0
    for _ in range(200):
        sim.step()
    assert not nav.rebuilding and sim.terrain.kind == "heightmap"
    assert np.array_equal(sim.terrain.heights, grid)


def test_arakne_terrain_writes_what_a_heightmap_reads(tmp_path):
    grid = hills(40, 20.0)
    np.save(tmp_path / "g.npy", grid)
    (tmp_path / "h.json").write_text(json.dumps({"format": 1, "terrain": {
        "kind": "heightmap", "size": 20, "heights": "g.npy"}}))
    run = subprocess.run([sys.executable, "-m", "arakne.game", "terrain", str(tmp_path / "h.json"),
                          "--out", str(tmp_path / "out.npy")], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert np.abs(np.load(tmp_path / "out.npy") - grid).max() < 1e-6  # float32


def test_a_spawn_inside_an_obstacle_stands_on_its_top(make_sim):
    sim = make_sim({"format": 1, "terrain": {"kind": "plane", "size": 20}, "spiders": [],
                    "obstacles": [{"shape": "box", "center": [3, 0.4, 0], "size": [4, 0.8, 4]}]})
    sid = sim.spawn({"position": [3, 0]})
    row = sim.row_of(sid)
    c = sim.crowd
    assert c.pos[row, 1] == pytest.approx(0.8 + 0.6, abs=0.05)
    feet = c.handle[c.leg_start[row]: c.leg_start[row] + c.leg_count[row]]
    assert np.all(np.abs(feet[:, 1] - 0.8) <= 0.03)


def test_ids_address_the_right_spider_after_despawns(make_sim):
    sim = make_sim({"format": 1, "terrain": {"kind": "plane", "size": 30},
                    "spiders": [{"position": [-6, 0]}, {"position": [0, 0]}, {"position": [6, 0]}]})
    monster_world = sim.context
    with sim.world():
        mine = esper.create_entity()
    extra = sim.spawn({"position": [0, 8]}, entity=mine)
    sim.despawn(0)
    assert sim.ids == [1, 2, 3] and sim.row_of(3) == 2
    assert sim.set_pairs(3, 2) == 2  # a rebuild of every leg: the others keep theirs, ids stay
    c = sim.crowd
    assert c.leg_count.tolist() == [8, 8, 4] and sim.ids == [1, 2, 3]
    sim.set_target(2, (6, 5))
    assert c.target[sim.row_of(2)].tolist() == [6, 5] and bool(sim.crowd.has_target[sim.row_of(2)])
    with sim.world():
        body = esper.component_for_entity(mine, arakne.Body)
        assert esper.current_world == monster_world
        legs = [leg for _, leg in esper.get_component(arakne.Leg) if leg.spider == mine]
    assert body.id == extra and body.row == 2 and len(legs) == 4
    assert np.array_equal(legs[0].handle, sim.crowd.handle[legs[0].row])
    for _ in range(30):
        sim.step()
    assert sim.crowd.pos[sim.row_of(2), 2] > 0.3  # walked toward (6, 5)


def test_the_spider_cap_holds(make_sim, monkeypatch):
    from arakne.game import world

    monkeypatch.setattr(world, "MAX_SPIDERS", 2)
    sim = make_sim({"format": 1, "terrain": {"kind": "plane", "size": 30}})
    sim.spawn({"position": [5, 0]})
    with pytest.raises(arakne.UserError, match="most spiders"):
        sim.spawn({"position": [-5, 0]})
    assert sim.ids == [0, 1]


def test_a_handler_set_in_both_worlds_hears_each_event_once(make_sim):
    sim = make_sim({"format": 1, "terrain": {"kind": "plane", "size": 20},
                    "spiders": [{"position": [0, 0], "target": [0, 6]}]})
    heard = []

    def on_footfall(sim, sid, leg, position):
        heard.append((sim.frame, sid, leg))

    esper.set_handler("arakne_footfall", on_footfall)
    with sim.world():
        esper.set_handler("arakne_footfall", on_footfall)  # as a mod would, in the simulation's world
    try:
        landings, stepping = 0, sim.crowd.stepping.copy()
        for _ in range(90):
            sim.step()
            landings += int(np.sum(stepping & ~sim.crowd.stepping))
            stepping = sim.crowd.stepping.copy()
        assert landings > 5 and len(heard) == landings == len(set(heard))
    finally:
        esper.remove_handler("arakne_footfall", on_footfall)
        with sim.world():
            esper.remove_handler("arakne_footfall", on_footfall)


@pytest.mark.slow
def test_a_platform_moving_every_frame_still_gets_fresh_walkable_maps(make_sim):
    """``set_obstacles`` every frame (a moving platform): a rebuild under way finishes on the ground it
    started from and starts again on the newest; restarting it every frame, the maps never came."""
    box = {"shape": "box", "center": [4, 0.25, 0], "size": [2, 0.5, 2]}
    sim = make_sim({"format": 1, "terrain": {"kind": "plane", "size": 20}, "obstacles": [box],
                    "spiders": [{"position": [-5, -5], "target": [-5, 5]}]})
    for _ in range(5):
        sim.step()
    nav = sim.pipeline.get("navigate")
    (key, first), = nav.grids.items()
    seen = {id(first)}
    for f in range(400):
        sim.set_obstacles([{**box, "center": [4, 0.25, -5 + 0.025 * f]}])
        sim.step()
        seen.add(id(nav.grids[key]))
    assert len(seen) >= 3  # fresh maps kept coming while the platform moved
    assert nav.rebuilding  # and one is under way for where it is now
