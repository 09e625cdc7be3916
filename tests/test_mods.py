"""Mods: loading (files, modules, entry points), the CLI's failure lines, and the example mods."""

from __future__ import annotations

import atexit
import importlib.metadata
import io
import json
import math
import os
import textwrap
import uuid

import esper
import numpy as np
import pytest

import judge
from helpers import ctx, level, spider
from arakne.game import mods
from arakne.game.cli import main
from arakne.game.errors import UserError
from arakne.game.trace import frame_record

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
EXAMPLES = os.path.join(ROOT, "mods")


def example(name):
    return os.path.join(EXAMPLES, name + ".py")


@pytest.fixture
def level_file(tmp_path):
    path = tmp_path / "flat.json"
    path.write_text(json.dumps(level(spider((0, -6), (0, 10), legs={"pairs": 4}), size=40, name="Flat")))
    return str(path)


_REAL_ENTRY_POINTS = importlib.metadata.entry_points


def fake_entry_points(eps):
    """``importlib.metadata.entry_points`` with ``eps`` as the arakne.mods group
    (other groups, e.g. numba's, still come from the real one)."""
    def entry_points(**kw):
        if kw.get("group") == mods.ENTRY_POINT_GROUP:
            return importlib.metadata.EntryPoints(eps)
        return _REAL_ENTRY_POINTS(**kw)
    return entry_points


@pytest.fixture(autouse=True)
def no_installed_mods(monkeypatch):
    """Tests see only the entry points they patch in."""
    monkeypatch.setattr(importlib.metadata, "entry_points", fake_entry_points([]))
    monkeypatch.delenv(mods.ENV_DISABLE, raising=False)
    monkeypatch.setattr(atexit, "register", lambda fn, *a, **kw: fn)  # no stats report at exit


def write(tmp_path, name, source):
    path = tmp_path / name
    path.write_text(textwrap.dedent(source))
    return str(path)


def cli(capsys, *args):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def one_error_line(err):
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("error: "), err
    assert "Traceback" not in err
    return lines[0]


def load_sim(make_sim, refs, data=None, **kw):
    data = data or level(spider((0, -6), (0, 10), legs={"pairs": 4}), size=40, name="Flat")
    return make_sim(data, setups=mods.setups(mods.load(refs, entry_points=False)), **kw)


# -- a working mod -------------------------------------------------------------------

COUNTER = """
    import json
    import esper
    from arakne.components import Body, Leg

    LOG = {log!r}

    class Counter:
        name = "counter"

        def process(self, dt):
            with open(LOG, "a") as f:
                f.write(json.dumps({{"legs": len(esper.get_component(Leg)),
                                     "bodies": len(esper.get_component(Body)), "dt": dt}}) + "\\n")

    def setup(pipeline):
        pipeline.add(Counter(), after="gait")
"""


def test_mod_after_gait_is_listed_right_after_gait(tmp_path, capsys):
    mod = write(tmp_path, "counter.py", COUNTER.format(log=str(tmp_path / "log")))
    code, out, err = cli(capsys, "systems", "--mod", mod)
    assert code == 0, err
    assert out.split() == ["navigate", "steering", "climb_steering", "terrain", "grounding", "climb_grounding",
                           "gait", "counter", "body", "climb_body", "ik", "render"]


@pytest.mark.slow
def test_mod_runs_once_a_frame_and_sees_one_leg_per_leg(tmp_path, capsys, level_file):
    log = tmp_path / "log"
    mod = write(tmp_path, "counter.py", COUNTER.format(log=str(log)))
    code, out, err = cli(capsys, "sim", level_file, "--frames", 40, "--pairs", 3, "--mod", mod)
    assert code == 0, err
    rows = [json.loads(line) for line in log.read_text().splitlines()]
    assert len(rows) == 40
    assert all(r["legs"] == 6 and r["bodies"] == 1 for r in rows)
    assert all(abs(r["dt"] - 1 / 60) < 1e-12 for r in rows)


def test_dotted_module_name(tmp_path, capsys, monkeypatch):
    name = f"arakne_test_mod_{uuid.uuid4().hex[:8]}"
    write(tmp_path, name + ".py", COUNTER.format(log=str(tmp_path / "log")))
    monkeypatch.syspath_prepend(str(tmp_path))
    code, out, err = cli(capsys, "systems", "--mod", name)
    assert code == 0, err
    assert "counter" in out.split()


def test_the_same_mod_twice_loads_once(tmp_path):
    mod = write(tmp_path, "counter.py", COUNTER.format(log=str(tmp_path / "log")))
    loaded = mods.load([mod, mod, str(tmp_path / "." / "counter.py")], entry_points=False)
    assert len(loaded) == 1


def test_mods_set_up_in_order_and_own_their_systems(tmp_path, make_sim):
    a = write(tmp_path, "a.py", """
        class P:
            def process(self, dt): pass
        def setup(p):
            p.add(P(), name="a_sys", after="gait")
    """)
    b = write(tmp_path, "b.py", """
        class P:
            def process(self, dt): pass
        def setup(p):
            p.add(P(), name="b_sys", after="a_sys")
    """)
    sim = load_sim(make_sim, [a, b])
    names = sim.pipeline.names()
    assert names[names.index("gait") + 1: names.index("gait") + 3] == ["a_sys", "b_sys"]
    assert sim.pipeline.owner_of("a_sys") == a and sim.pipeline.owner_of("b_sys") == b
    assert sim.pipeline.owner_of("gait") is None


# -- every failure: exit 2, one line naming the mod and the cause ------------------------

FAILURES = {
    "syntax": ("def setup(p)\n    pass\n", "SyntaxError at syntax.py line 1"),
    "importerr": ("import arakne_no_such_dependency_zz\ndef setup(p): pass\n",
                  "does not import: ModuleNotFoundError: No module named 'arakne_no_such_dependency_zz'"),
    "raises_on_import": ("x = 1 / 0\ndef setup(p): pass\n", "does not import: ZeroDivisionError"),
    "nosetup": ("x = 1\n", "has no top-level setup(pipeline) function"),
    "badsetup": ("def setup():\n    pass\n", "must take one argument, the pipeline"),
    "raises": ("def setup(p):\n    raise ValueError('boom')\n", "setup failed: ValueError: boom (at raises.py:2)"),
    "exits": ("import sys\ndef setup(p):\n    sys.exit(3)\n", "setup failed: called exit(3)"),
    "anchor": ("class P:\n    def process(self, dt): pass\ndef setup(p):\n    p.add(P(), after='gaitt')\n",
               "unknown system or stage 'gaitt' (did you mean 'gait'?"),
    "cycle": ("class P:\n    def process(self, dt): pass\n"
              "def setup(p):\n    p.add(P(), name='x', after='ik', before='steering')\n", "cycle:"),
    "duplicate": ("class P:\n    def process(self, dt): pass\ndef setup(p):\n    p.add(P(), name='gait')\n",
                  "duplicate system name 'gait'"),
    "notproc": ("def setup(p):\n    p.add(object(), name='x')\n", "is not a processor"),
    "removed": ("class P:\n    def process(self, dt): pass\n"
                "def setup(p):\n    p.remove('gait')\n    p.add(P(), after='gait')\n",
                "unknown system or stage 'gait' (it was removed by mod"),
}


@pytest.mark.parametrize("command", ["systems", "sim"])
@pytest.mark.parametrize("case", sorted(FAILURES))
def test_mod_failure_is_one_line_and_exit_2(tmp_path, capsys, level_file, case, command):
    source, cause = FAILURES[case]
    mod = write(tmp_path, case + ".py", source)
    trace = tmp_path / "trace.jsonl"
    trace.write_text("old trace\n")
    args = ["systems"] if command == "systems" else ["sim", level_file, "--frames", 5, "--trace", trace]
    code, out, err = cli(capsys, *args, "--mod", mod)
    assert code == 2
    line = one_error_line(err)
    assert line.startswith(f"error: {mod}: mod "), line
    assert cause in line, line
    assert trace.read_text() == "old trace\n"  # a failing mod does not clobber a trace


def test_missing_file(tmp_path, capsys):
    mod = str(tmp_path / "nope.py")
    code, out, err = cli(capsys, "systems", "--mod", mod)
    assert code == 2
    assert one_error_line(err) == f"error: {mod}: mod file not found"


def test_missing_module(capsys):
    code, out, err = cli(capsys, "systems", "--mod", "arakne_no_such.mod_zz")
    assert code == 2
    line = one_error_line(err)
    assert line == "error: mod 'arakne_no_such.mod_zz': no such module (not a file and not importable)"


def test_folder_is_not_a_mod(tmp_path, capsys):
    code, out, err = cli(capsys, "systems", "--mod", str(tmp_path) + os.sep)
    assert code == 2
    assert "is a folder" in one_error_line(err)


def test_dotted_module_that_fails_to_import(tmp_path, capsys, monkeypatch):
    name = f"arakne_test_bad_{uuid.uuid4().hex[:8]}"
    write(tmp_path, name + ".py", "import arakne_no_such_dependency_zz\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    code, out, err = cli(capsys, "systems", "--mod", name)
    assert code == 2
    line = one_error_line(err)
    assert line.startswith(f"error: mod '{name}': does not import: ModuleNotFoundError"), line


# -- failures while running ----------------------------------------------------------------

BOOM = """
    class Boom:
        calls = 0

        def process(self, dt):
            Boom.calls += 1
            if Boom.calls == {at}:
                raise RuntimeError("kaput")

    def setup(pipeline):
        pipeline.add(Boom(), name="boom", after="body")
"""


def test_runtime_failure_stops_sim_naming_system_mod_and_frame(tmp_path, capsys, level_file):
    mod = write(tmp_path, "boom.py", BOOM.format(at=5))
    trace = tmp_path / "trace.jsonl"
    code, out, err = cli(capsys, "sim", level_file, "--frames", 20, "--trace", trace, "--mod", mod)
    assert code == 1
    line = one_error_line(err)
    assert line == f"error: system 'boom' (mod {mod}) failed at frame 5: RuntimeError: kaput (at boom.py:8)"
    frames = [json.loads(x)["frame"] for x in trace.read_text().splitlines()]
    assert frames == [1, 2, 3, 4]
    assert "4 frames" in out  # the summary is still printed


def test_runtime_failure_of_a_replaced_stage_names_the_mod(tmp_path, capsys, level_file):
    mod = write(tmp_path, "badgait.py", """
        class Bad:
            def process(self, dt):
                raise KeyError("leg")
        def setup(p):
            p.replace("gait", Bad())
    """)
    code, out, err = cli(capsys, "sim", level_file, "--frames", 3, "--mod", mod)
    assert code == 1
    assert one_error_line(err).startswith(f"error: system 'gait' (mod {mod}) failed at frame 1: KeyError: 'leg'")


def test_isolate_disables_the_failing_system_and_goes_on(tmp_path, make_sim):
    mod = write(tmp_path, "boom.py", BOOM.format(at=3))
    sim = load_sim(make_sim, [mod])
    z0 = sim.crowd.pos[0, 2]
    for _ in range(30):
        sim.step(1 / 60, isolate=True)
    assert sim.frame == 30
    assert list(sim.disabled) == ["boom"]
    assert "RuntimeError: kaput" in sim.disabled["boom"]
    assert sim.pipeline.owner_of("boom") == mod
    assert sim.crowd.pos[0, 2] > z0 + 0.2  # the built-in stages kept walking


# -- entry points --------------------------------------------------------------------------

def patch_entry_points(monkeypatch, tmp_path, specs):
    """specs: {entry-point name: (value, module source or None)}; returns module names."""
    monkeypatch.syspath_prepend(str(tmp_path))
    eps = []
    for name, (value, source) in specs.items():
        if source is not None:
            write(tmp_path, value.split(":")[0] + ".py", source)
        eps.append(importlib.metadata.EntryPoint(name=name, value=value, group=mods.ENTRY_POINT_GROUP))
    monkeypatch.setattr(importlib.metadata, "entry_points", fake_entry_points(eps))


def ep_source(system):
    return f"""
        class P:
            def process(self, dt): pass
        def setup(p):
            p.add(P(), name={system!r}, after="gait")
    """


@pytest.fixture
def two_entry_points(monkeypatch, tmp_path):
    tag = uuid.uuid4().hex[:8]
    patch_entry_points(monkeypatch, tmp_path, {
        "zeta": (f"ep_zeta_{tag}", ep_source("zeta_sys")),
        "alpha": (f"ep_alpha_{tag}:setup", ep_source("alpha_sys")),
    })


def test_entry_points_load_by_default_sorted_by_name(capsys, two_entry_points, tmp_path):
    mod = write(tmp_path, "mine.py", ep_source("mine_sys"))
    code, out, err = cli(capsys, "systems", "--mod", mod)
    assert code == 0, err
    names = out.split()
    # entry points set up first (alpha, then zeta), then --mod; each lands right after gait
    assert names[names.index("gait") + 1: names.index("gait") + 4] == ["mine_sys", "zeta_sys", "alpha_sys"]
    loaded = mods.load([], entry_points=True)
    assert [(m.name, m.origin) for m in loaded] == [("alpha", "entry point"), ("zeta", "entry point")]


def test_no_entry_points_flag(capsys, two_entry_points):
    code, out, err = cli(capsys, "systems", "--no-entry-points")
    assert code == 0 and "alpha_sys" not in out and "zeta_sys" not in out


@pytest.mark.parametrize("value,loaded", [("1", False), ("yes", False), ("0", True), ("", True)])
def test_no_entry_points_env(capsys, monkeypatch, two_entry_points, value, loaded):
    monkeypatch.setenv(mods.ENV_DISABLE, value)
    code, out, err = cli(capsys, "systems")
    assert code == 0
    assert ("alpha_sys" in out.split()) is loaded


def test_skip_mod(capsys, two_entry_points):
    code, out, err = cli(capsys, "systems", "--skip-mod", "zeta")
    assert code == 0 and err == ""
    assert "alpha_sys" in out.split() and "zeta_sys" not in out.split()


def test_skip_mod_unknown_name_warns(capsys, two_entry_points):
    code, out, err = cli(capsys, "systems", "--skip-mod", "zetta")
    assert code == 0
    assert err.strip() == "warning: --skip-mod zetta: no entry-point mod by that name (installed: alpha, zeta)"


def test_broken_entry_point_says_how_to_skip_it(capsys, monkeypatch, tmp_path):
    tag = uuid.uuid4().hex[:8]
    patch_entry_points(monkeypatch, tmp_path, {
        "broken": (f"ep_broken_{tag}", "import arakne_no_such_dependency_zz\n"),
        "nosetup": (f"ep_nosetup_{tag}", "x = 1\n"),
        "fails": (f"ep_fails_{tag}", "def setup(p):\n    p.add(None)\n"),
    })
    code, out, err = cli(capsys, "systems")
    assert code == 2
    line = one_error_line(err)
    assert line.startswith(f"error: mod 'broken' (entry point ep_broken_{tag}): does not import: "
                           "ModuleNotFoundError"), line
    assert line.endswith("(skip it with --skip-mod broken or --no-entry-points)")
    # every mod is imported before any setup runs
    code, out, err = cli(capsys, "systems", "--skip-mod", "broken")
    assert code == 2 and "mod 'nosetup'" in one_error_line(err) and "has no top-level setup" in err
    code, out, err = cli(capsys, "systems", "--skip-mod", "broken", "--skip-mod", "nosetup")
    line = one_error_line(err)
    assert code == 2 and line.startswith(f"error: mod 'fails' (entry point ep_fails_{tag}): setup: ")
    assert "is not a processor" in line
    code, out, err = cli(capsys, "systems", "--skip-mod", "broken", "--skip-mod", "fails",
                         "--skip-mod", "nosetup")
    assert code == 0, err
    code, out, err = cli(capsys, "systems", "--no-entry-points")
    assert code == 0, err


def test_load_one_rejects_an_empty_name():
    with pytest.raises(UserError, match="expected a dotted module name"):
        mods.load_one("  ")


# -- the example mods ------------------------------------------------------------------------

def walk_checks(sim, recs):
    return judge.all_walk_checks(recs, ctx(sim))


def test_examples_are_listed_where_they_say(capsys):
    code, out, err = cli(capsys, "systems", *sum((["--mod", example(m)] for m in
                                                   ("footprints", "wander", "wave_gait", "stats")), []))
    assert code == 0, err
    assert out.split() == ["wander", "navigate", "steering", "climb_steering", "terrain", "grounding",
                           "climb_grounding", "gait", "footprints", "body", "climb_body", "ik", "stats", "render"]


@pytest.mark.slow
def test_footprints_mark_every_landing_fade_and_cap(make_sim):
    from arakne.components import Leg

    sim = load_sim(make_sim, [example("footprints")])
    fp = sim.pipeline.get("footprints")
    fp.life = 2.0  # marks made from now on last 2 s
    Footprint = fp.component
    landings, stepping = 0, sim.crowd.stepping.copy()
    recs = []
    for _ in range(300):
        sim.step(1 / 60)
        landings += int(np.sum(stepping & ~sim.crowd.stepping))
        stepping = sim.crowd.stepping.copy()
        recs.append(json.loads(json.dumps(frame_record(sim))))
    assert walk_checks(sim, recs) == []
    assert fp.made == landings > 20
    with sim.world():
        marks = esper.get_component(Footprint)
        assert 0 < len(marks) < landings  # the old ones expired
        for _, m in marks:
            assert 0 <= m.age < m.life == 2.0 and 0 < m.alpha <= 1
            assert abs(m.position[1]) < 1e-6  # on the flat ground
            assert 0 <= m.leg < 8 and esper.entity_exists(m.spider)
        pos, alpha = fp.marks()
        assert pos.shape == (len(marks), 3) and np.all(np.diff(alpha) >= -1e-12)  # oldest first
        assert len(esper.get_component(Leg)) == 8  # legs untouched
    fp.cap = 5
    sim.step(1 / 60)
    with sim.world():
        assert len(esper.get_component(Footprint)) == 5
        assert sorted(m.serial for _, m in esper.get_component(Footprint)) == list(range(fp.made - 5, fp.made))


def test_footprints_survive_a_leg_rebuild(make_sim):
    sim = load_sim(make_sim, [example("footprints")])
    for _ in range(60):
        sim.step(1 / 60)
    sim.set_pairs(0, 3)
    for _ in range(120):
        sim.step(1 / 60)
    assert sim.pipeline.get("footprints").made > 10 and not sim.disabled


@pytest.mark.slow
def test_wander_keeps_picking_targets_inside_the_terrain(make_sim):
    data = level(spider((0, -6), (0, 3), legs={"pairs": 4}), size=40, name="Flat")
    sim = load_sim(make_sim, [example("wander")], data)
    targets = []
    for _ in range(1500):
        sim.step(1 / 60)
        targets.append(sim.crowd.target[0].copy())
    targets = np.array(targets)
    changes = np.flatnonzero(np.any(np.diff(targets, axis=0) != 0, axis=1))
    wander = sim.pipeline.get("wander")
    assert wander.picks >= 3 and len(changes) == wander.picks - 1
    half = 20 - 3.0
    assert np.all(np.abs(targets) <= half + 1e-9)
    # the steering stage keeps the mod's target as its only waypoint
    from arakne.systems.waypoints import route_points

    assert route_points(sim.route, 0).tolist() == [sim.crowd.target[0].tolist()]


@pytest.mark.slow
def test_wander_retargets_on_arrival_and_is_deterministic(make_sim):
    def run():
        sim = load_sim(make_sim, [example("wander")])
        out = []
        for _ in range(900):
            sim.step(1 / 60)
            out.append((sim.crowd.target[0].copy(), sim.crowd.pos[0, [0, 2]].copy()))
        return out

    a, b = run(), run()
    assert all(np.array_equal(x[0], y[0]) and np.array_equal(x[1], y[1]) for x, y in zip(a, b))
    targets = np.array([t for t, _ in a])
    xz = np.array([p for _, p in a])
    changes = np.flatnonzero(np.any(np.diff(targets, axis=0) != 0, axis=1))
    assert len(changes) >= 1
    for i in changes:  # at frame i the spider was within RADIUS of the old target
        assert np.hypot(*(targets[i] - xz[i])) < 1.0 + 1e-6


def test_wander_follows_a_click_then_wanders_on(make_sim):
    sim = load_sim(make_sim, [example("wander")])
    sim.step(1 / 60)
    sim.set_target(0, (4.0, 4.0))
    for _ in range(30):
        sim.step(1 / 60)
    assert tuple(sim.crowd.target[0]) == (4.0, 4.0)  # the click is followed
    for _ in range(900):
        sim.step(1 / 60)
        if tuple(sim.crowd.target[0]) != (4.0, 4.0):
            break
    assert tuple(sim.crowd.target[0]) != (4.0, 4.0)
    assert math.hypot(*(sim.crowd.pos[0, [0, 2]] - (4.0, 4.0))) < 1.1


@pytest.mark.slow
@pytest.mark.parametrize("pairs", [2, 3, 4, 6])
def test_wave_gait_keeps_the_invariant_and_walks(make_sim, pairs):
    from arakne.systems.stepping import gait_violations

    data = level(spider((0, -6), (-6, 8), 90, legs={"pairs": pairs}), size=40, name="Flat")
    sim = load_sim(make_sim, [example("wave_gait")], data)
    assert type(sim.pipeline.get("gait")).__name__ == "WaveGait"
    c = sim.crowd
    recs, starts = [], {0: [], 1: []}
    before = c.stepping.copy()
    for _ in range(900):
        sim.step(1 / 60)
        c = sim.crowd
        assert not gait_violations(c.stepping, c.opp, c.front).any()
        side_up = np.bincount(c.index[c.stepping] % 2, minlength=2)
        assert side_up.max() <= 1  # one leg per side in the air
        for r in np.flatnonzero(c.stepping & ~before):
            starts[int(c.index[r] % 2)].append(int(c.index[r] // 2))
        before = c.stepping.copy()
        recs.append(json.loads(json.dumps(frame_record(sim))))
    assert walk_checks(sim, recs) == []
    assert math.hypot(*(c.target[0] - c.pos[0, [0, 2]])) < 0.6  # it got there
    # the ripple runs back to front: each next step on a side is the pair in front (wrapping)
    for side in (0, 1):
        seq = starts[side][4:]
        forward = sum((b - a) % pairs == pairs - 1 for a, b in zip(seq, seq[1:]))
        assert len(seq) > 10 and forward >= 0.8 * (len(seq) - 1), seq


def test_wave_gait_after_a_leg_rebuild(make_sim):
    from arakne.systems.stepping import gait_violations

    sim = load_sim(make_sim, [example("wave_gait")])
    for _ in range(60):
        sim.step(1 / 60)
    sim.set_pairs(0, 5)
    for _ in range(300):
        sim.step(1 / 60)
        c = sim.crowd
        assert not gait_violations(c.stepping, c.opp, c.front).any()
    assert not sim.disabled


@pytest.mark.slow
def test_stats_collect_and_report(make_sim, tmp_path, monkeypatch):
    sim = load_sim(make_sim, [example("stats")])
    stats = sim.pipeline.get("stats")
    for i in range(300):
        sim.step(1 / 60)
        if i == 0:  # the mod starts counting after its first frame (frame 1 counts as still)
            steps0 = int(sim.crowd.steps[0])
    info = stats.summary()
    s = info["spiders"][0]
    assert info["frames"] == 300 and abs(info["seconds"] - 5.0) < 1e-9
    assert s["steps"] == int(sim.crowd.steps[0]) - steps0 > 10
    assert 2.0 < s["distance"] < 2.0 * 5.0 + 1e-6  # at most move_speed * time
    assert 0 < s["top_speed"] <= 2.0 + 1e-6
    assert 0 < s["legs_in_air"] <= 4 and s["worst_foot_lag"] > 0.3
    monkeypatch.setenv("ARAKNE_STATS_JSON", str(tmp_path / "stats.json"))
    sim.close()  # the report works after the world is gone (it runs at exit)
    buf = io.StringIO()
    stats.report(buf)
    text = buf.getvalue()
    assert text.startswith("stats: 300 frames, 5.00 s\nstats:   spider 0: walked ")
    assert json.loads((tmp_path / "stats.json").read_text()) == info
    stats.report(buf)
    assert buf.getvalue() == text  # once only


@pytest.mark.slow
def test_all_examples_together_in_sim(capsys, tmp_path, level_file):
    args = sum((["--mod", example(m)] for m in ("footprints", "wander", "wave_gait", "stats")), [])
    code, out, err = cli(capsys, "sim", level_file, "--frames", 700, "--json",
                         "--trace", tmp_path / "t.jsonl", *args)
    assert code == 0, err
    summary = json.loads(out)  # stdout is still pure JSON; stats go to stderr
    assert summary["frames"] == 700 and summary["spiders"][0]["finite"]
    recs = [json.loads(x) for x in (tmp_path / "t.jsonl").read_text().splitlines()]
    assert len(recs) == 700 and judge.gait(judge.arrays(recs)) == []


REPLACED_STEERING = '''
import numpy as np
from arakne.systems.common import the_crowd, the_route
from arakne.systems.waypoints import next_waypoints


class Hop:
    """A steering of its own: jumps a tenth of the way each frame, same waypoints."""

    name = "steering"

    def process(self, dt):
        crowd = the_crowd()
        xz = crowd.pos[:, [0, 2]]
        new = xz + 0.1 * (crowd.target - xz) * crowd.has_target[:, None]
        crowd.pos[:, 0], crowd.pos[:, 2] = new[:, 0], new[:, 1]
        arrived = crowd.has_target & (np.hypot(*(crowd.target - new).T) < crowd.stop_distance)
        next_waypoints(the_route(), crowd.waypoint, crowd.target, arrived)


def setup(pipeline):
    pipeline.replace("steering", Hop())
'''


@pytest.mark.slow
def test_a_replaced_steering_keeps_the_level_waypoints_and_set_target_works(tmp_path, make_sim):
    path = tmp_path / "hop.py"
    path.write_text(REPLACED_STEERING)
    data = {"format": 1, "terrain": {"kind": "plane", "size": 30},
            "targets": [[0, 4], [4, 4], [4, 0]], "patrol": True,
            "spiders": [{"position": [0, 0], "heading": 0}]}
    sim = make_sim(data, setups=mods.setups(mods.load([str(path)], entry_points=False)))
    assert type(sim.pipeline.get("steering")).__name__ == "Hop"
    seen = []
    for _ in range(400):
        sim.step(1 / 60)
        seen.append(tuple(sim.crowd.target[0]))
    order = [t for i, t in enumerate(seen) if i == 0 or t != seen[i - 1]]
    assert order[:4] == [(0.0, 4.0), (4.0, 4.0), (4.0, 0.0), (0.0, 4.0)]  # a patrol: loops to the first
    sim.set_target(0, (-3.0, 2.0))
    for _ in range(120):
        sim.step(1 / 60)
    assert tuple(sim.crowd.target[0]) == (-3.0, 2.0) and sim.crowd.waypoint[0] == 0
    assert np.hypot(*(sim.crowd.pos[0, [0, 2]] - [-3.0, 2.0])) < 0.5


def test_wave_gait_shares_the_built_in_step_start(make_sim, monkeypatch):
    """Only the choice is the mod's: lift-off, counting and the swing's ground check are shared."""
    import arakne.systems.gait as gait

    calls = []
    real = gait.keep_swing_above_ground
    monkeypatch.setattr(gait, "keep_swing_above_ground", lambda *a: (calls.append(1), real(*a)))
    data = level(spider((0, -6), (-6, 8), 90, legs={"pairs": 4}), size=40, name="Flat")
    sim = load_sim(make_sim, [example("wave_gait")], data)
    wave = sim.pipeline.get("gait")
    assert isinstance(wave, gait.GaitProcessor) and type(wave).process is gait.GaitProcessor.process
    for _ in range(120):
        sim.step(1 / 60)
    assert len(calls) == 120 and int(sim.crowd.steps[0]) > 0
