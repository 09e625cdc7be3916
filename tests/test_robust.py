"""Round three of "no crash, no hang, no traceback": each reproduction of the report, and its neighbours.

Cases that crashed the process (a segfault in a kernel) or hung it run in a
child process, so a regression fails the test instead of ending the suite.
"""

from __future__ import annotations

import errno
import json
import math
import os
import re
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from helpers import ENV, FLAT, ROOT
from helpers import run_cli as run
from helpers import write_level as write

from arakne.game.errors import UserError

NAN_TARGET_MOD = ("import numpy as np\nfrom arakne.systems.common import the_crowd\n\n"
                  "class P:\n    name = 'bad'\n    def process(self, dt):\n"
                  "        the_crowd().{field} = np.nan\n\n"
                  "def setup(pipeline):\n    pipeline.add(P(), before='navigate')\n")


def child(*argv, env=None, timeout=240, **kw):
    """``arakne ARGV`` in a child process (the console script's code path)."""
    return subprocess.run([sys.executable, "-m", "arakne.game", *argv], capture_output=True, text=True,
                          env=dict(ENV, **(env or {})), cwd=kw.pop("cwd", ROOT), timeout=timeout, **kw)


def python(code: str, env=None, timeout=240):
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True,
                          env=dict(ENV, **(env or {})), cwd=ROOT, timeout=timeout)


def error_lines(err: str) -> list[str]:
    lines = [ln for ln in err.strip().splitlines() if ln]
    assert "Traceback" not in err, err
    return lines


# -- nothing non-finite reaches a kernel ----------------------------------------------

@pytest.mark.parametrize("field", ["target[0, 0]", "move_speed[0]", "step_gap[0]", "size[0, 0]"])
def test_a_mod_writing_nan_ends_the_run_naming_it(tmp_path, field):
    """target[0, 0] = nan segfaulted in pathplan.straight_clear_many; any float a mod writes is checked."""
    mod = tmp_path / "nan_mod.py"
    mod.write_text(NAN_TARGET_MOD.format(field=field))
    r = child("sim", write(tmp_path, FLAT), "--frames", "5", "--json", "--mod", str(mod))
    assert r.returncode == 1, (r.returncode, r.stderr)
    lines = error_lines(r.stderr)
    name = field.split("[")[0]
    assert len(lines) == 1 and f"system 'bad' (mod {mod}) failed at frame 1" in lines[0], r.stderr
    assert f"wrote inf or NaN into crowd.{name}" in lines[0]
    assert json.loads(r.stdout)["frames"] == 0  # the summary is printed


def test_a_nan_writer_under_isolation_is_disabled_and_nothing_runs_on_its_values(tmp_path):
    """play and render isolate mods: the writer is disabled, no built-in stage runs on the NaN it left."""
    mod = tmp_path / "nan_mod.py"
    mod.write_text(NAN_TARGET_MOD.format(field="target[0, 0]"))
    r = python(f"""
        from arakne.game import mods
        from arakne.game.level import parse_level
        from arakne.game.world import Simulation
        sim = Simulation(parse_level({FLAT!r}), setups=mods.setups(mods.load([{str(mod)!r}], entry_points=False)))
        for _ in range(5):
            sim.step(1 / 60, isolate=True)
        print(sorted(sim.disabled), sim.frame)
        from arakne.game.world import SystemFailure
        plain = Simulation(parse_level({FLAT!r}), setups=mods.setups(mods.load([{str(mod)!r}], entry_points=False)))
        for _ in range(3):
            try:
                plain.step()
            except SystemFailure as exc:
                print(exc)
        from arakne.game.errors import UserError
        plain.pipeline.remove("bad")
        clean = Simulation(parse_level({FLAT!r}))
        clean.crowd.move_speed[0] = float("inf")  # written between steps
        try:
            clean.step()
        except UserError as exc:
            print(exc)
        clean.crowd.move_speed[0] = 1.0
        clean.step()
        print(clean.frame)
    """)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0].split() == ["['bad']", "5"]
    assert lines[1] == "system 'bad' failed at frame 1: FloatingPointError: wrote inf or NaN into crowd.target"
    assert lines[2:4] == ["system 'navigate' failed at frame 1: FloatingPointError: not run: the crowd holds "
                          "inf or NaN (crowd.target) an earlier system wrote"] * 2
    assert lines[4:] == ["step: crowd.move_speed holds inf or NaN, written between steps (by no system); "
                         "nothing ran", "1"]


def test_nonfinite_checks_name_the_field():
    from arakne.game.health import EVERY, float_fields, nonfinite_field
    from arakne.game.level import parse_level
    from arakne.game.world import Simulation

    with Simulation(parse_level(FLAT)) as sim:
        c = sim.crowd
        assert nonfinite_field(c, EVERY) is None and "target" in float_fields(c)
        c.slow_distance[0] = np.inf
        assert nonfinite_field(c) is None  # not a watched pose array
        assert nonfinite_field(c, EVERY) == "slow_distance"
        c.slow_distance[0] = 3.0
        c.target[0, 1] = np.nan
        assert nonfinite_field(c) == "target"



def test_the_finite_check_sees_every_kind_of_bad_value_and_a_rebound_array():
    from arakne.game.health import nonfinite_field
    from arakne.game.level import parse_level
    from arakne.game.world import Simulation
    from arakne.systems.finite import first_nonfinite, padded

    arrays = [np.zeros(3), np.full((2, 3), 1e308), np.ones(5)]
    assert first_nonfinite(padded(arrays)) == -1  # huge but finite (a sum of them would overflow)
    for bad in (np.inf, -np.inf, np.nan):
        arrays[2][4] = bad
        assert first_nonfinite(padded(arrays)) == 2
    assert first_nonfinite(padded([np.zeros(2)] * 20 + [arrays[2]])) == 20  # the long tuple
    with Simulation(parse_level(FLAT)) as sim:
        c = sim.crowd
        assert nonfinite_field(c, ("pos", "handle")) is None  # the tuple is made and kept
        c.handle[-1, 2] = np.nan  # a write in place is seen through it
        assert nonfinite_field(c, ("pos", "handle")) == "handle"
        c.handle[-1, 2] = 0.0
        assert nonfinite_field(c, ("pos", "handle")) is None
        c.pos = np.full_like(c.pos, np.inf)  # a rebound array: the tuple is made again
        assert nonfinite_field(c, ("pos", "handle")) == "pos"
        c.pos = np.zeros((c.n_spiders, 6))[:, ::2]  # not C-contiguous: checked through a copy
        c.pos[0, 0] = np.nan
        assert nonfinite_field(c, ("pos", "handle")) == "pos"


# -- the Python API is as strict as the level file --------------------------------------

@pytest.fixture
def sim(make_sim):
    return make_sim({**FLAT, "targets": [[3, 3], [-3, 3]]})


def state(sim):
    c = sim.crowd
    return (c.pos.copy(), c.target.copy(), c.handle.copy(), c.leg_count.copy(), sim.frame,
            sim.route.count.copy())


def same(a, b):
    return all(np.array_equal(x, y) for x, y in zip(a, b))


@pytest.mark.parametrize("dt", [math.nan, math.inf, -math.inf, None, 0, 0.0, -1, -1e-9, 0.5, "0.1", True,
                                [1 / 60], np.float64(np.nan), 1 + 2j])
def test_step_refuses_a_bad_dt_and_stays_usable(sim, dt):
    before = state(sim)
    with pytest.raises(UserError, match=r"^step: dt: "):
        sim.step(dt)
    assert same(before, state(sim)) and not sim.disabled
    sim.step()
    sim.step(np.float32(1 / 60))
    assert sim.frame == 2 and np.isfinite(sim.crowd.pos).all()


@pytest.mark.parametrize("args, where", [((-1, 3), "id"), ((1, 3), "id"), ((0, 0), "pairs"), ((0, 99), "pairs"),
                                         ((0, "3"), "pairs"), ((0, 3.0), "pairs"), ((0, True), "pairs"),
                                         ((0, None), "pairs"), ((True, 3), "id"), ((0.0, 3), "id")])
def test_set_pairs_refuses_and_later_calls_work(sim, args, where):
    before = state(sim)
    with pytest.raises(UserError, match=rf"^set_pairs: {where}: "):
        sim.set_pairs(*args)
    assert same(before, state(sim))
    assert sim.set_pairs(0, 3) == 3 and sim.crowd.leg_count[0] == 6
    assert sim.set_pairs(np.int64(0), np.int32(16)) == 16
    sim.step()


@pytest.mark.parametrize("xz", [(math.nan, 1), (math.inf, 1), (1e300, 0), (16, 0), (1, 2, 3), "12", None, 5,
                                {"x": 1}, [None, 1], ["1", "2"]])
def test_set_target_refuses_and_stays_usable(sim, xz):
    before = state(sim)
    with pytest.raises(UserError, match=r"^set_target: xz: "):
        sim.set_target(0, xz)
    assert same(before, state(sim))
    sim.set_target(0, np.array([2.0, -2.0]))
    sim.step()
    assert sim.crowd.target[0].tolist() == [2.0, -2.0]


def test_set_target_index_and_place_and_spec(sim):
    for s in (-1, 1, 2**70, "0", None, 0.5):
        with pytest.raises(UserError, match=r"^set_target: id: "):
            sim.set_target(s, (1, 1))
    for poses in ([(math.nan, 0, 0)], [(0, 0, math.inf)], [(0, 0)], [(0, 0, 0), (1, 1, 0)], [], None, "abc",
                  [(20, 0, 0)], [("0", 0, 0)]):
        before = state(sim)
        with pytest.raises(UserError, match=r"^place: poses"):
            sim.place(poses)
        assert same(before, state(sim))
    sim.place([(1.0, 1.0, 0.5)])
    sp = sim.specs[0]
    bad = [None, "spec", sp.model_construct(**{**sp.__dict__, "heading": math.nan}),
           sp.model_copy(update={"legs": sp.legs.model_copy(update={"step_gap": -1.0})}),
           sp.model_copy(update={"legs": sp.legs.model_copy(update={"pairs": 99})}),
           sp.model_copy(update={"legs": sp.legs.model_copy(update={"handle_distance": 50.0})}),
           sp.model_copy(update={"mover": sp.mover.model_copy(update={"stop_distance": 9.0})})]
    for spec in bad:
        before = state(sim)
        with pytest.raises(UserError, match=r"^set_spec: spec"):
            sim.set_spec(0, spec)
        assert same(before, state(sim)) and sim.specs[0] is sp
    assert sim.set_spec(0, sp.model_copy(update={"legs": sp.legs.model_copy(update={"pairs": 2})})) is True
    sim.step()
    assert sim.crowd.leg_count[0] == 4 and np.isfinite(sim.crowd.joints).all()


def test_simulation_arguments_are_checked(make_sim):
    from arakne.game.level import parse_level
    from arakne.game.world import Simulation

    level = parse_level(FLAT)
    for kw, where in (({"pairs": 99}, "pairs"), ({"pairs": 0}, "pairs"), ({"pairs": "4"}, "pairs"),
                      ({"target": (math.nan, 0)}, "target"), ({"target": (100, 0)}, "target"),
                      ({"setups": [5]}, "setups[0]"), ({"setups": 5}, "setups"), ({"context": ""}, "context"),
                      ({"context": 3}, "context")):
        with pytest.raises(UserError, match=rf"^Simulation: {re.escape(where)}: "):
            Simulation(level, **kw)
    for lv in (None, FLAT, "playground"):
        with pytest.raises(UserError, match=r"^Simulation: level: "):
            Simulation(lv)
    sim = make_sim(level, pairs=16)
    assert sim.crowd.leg_count.tolist() == [32]  # the cap holds on every path: 16 pairs, not 99


def test_calls_on_a_closed_simulation_raise(sim):
    from arakne.game.world import Simulation

    sim.close()
    sim.close()  # twice is fine
    for call in (lambda: sim.step(), lambda: sim.set_target(0, (1, 1)), lambda: sim.set_pairs(0, 3),
                 lambda: sim.set_spec(0, sim.specs[0]), lambda: sim.place([(0, 0, 0)])):
        with pytest.raises(UserError, match="is closed; make a new Simulation"):
            call()
    with pytest.raises(RuntimeError):  # what it always raised
        sim.step()
    assert isinstance(sim, Simulation)


def test_a_level_that_holds_itself_is_one_error():
    from arakne.game.level import parse_level, validate_data

    data = {"format": 1, "terrain": {"kind": "plane"}}
    data["terrain"]["noise"] = data["terrain"]
    with pytest.raises(UserError, match=r"^\$: nested too deeply \(or holds itself\)"):
        parse_level(data)
    loop = [1]
    loop.append(loop)
    assert validate_data({"format": 1, "terrain": {"kind": "plane"}, "targets": loop})[0] is None


# -- remove of a stage others depend on -------------------------------------------------

def test_removing_navigate_fails_at_setup_naming_who_needs_it(tmp_path, capsys):
    mod = tmp_path / "no_nav.py"
    mod.write_text("def setup(p):\n    p.remove('navigate')\n")
    code, out, err = run(["sim", write(tmp_path, FLAT), "--frames", "3", "--mod", str(mod)], capsys)
    lines = error_lines(err)
    assert code == 2 and out == "" and len(lines) == 1
    assert "stage 'navigate' (removed by mod" in lines[0] and "'steering' depends on it" in lines[0]


def test_removing_navigate_and_steering_or_replacing_navigate_runs(tmp_path, capsys):
    both = tmp_path / "both.py"
    both.write_text("def setup(p):\n    p.remove('navigate')\n    p.remove('steering')\n")
    own = tmp_path / "own.py"
    own.write_text("class N:\n    def process(self, dt): pass\n\ndef setup(p):\n    p.replace('navigate', N())\n")
    for mod in (both, own):
        code, out, err = run(["sim", write(tmp_path, FLAT), "--frames", "3", "--json", "--mod", str(mod)],
                             capsys)
        assert code == 0 and "Traceback" not in err, err
        assert json.loads(out)["frames"] == 3


def test_pipeline_needs_in_python(make_sim):
    from arakne.game.world import Simulation
    from arakne.game.level import parse_level

    with pytest.raises(UserError, match="'steering' depends on it"):
        Simulation(parse_level(FLAT), setups=[lambda p: p.remove("navigate")])


# -- text of any script, any output encoding --------------------------------------------

NAMES = ["Café", "蜘蛛の巣", "Паук", "عنكبوت", "🕷 web"]


@pytest.mark.parametrize("name", NAMES)
def test_level_names_of_any_script_in_the_summary(tmp_path, capsys, name):
    path = write(tmp_path, {**FLAT, "name": name})
    code, out, err = run(["sim", path, "--frames", "2", "--json"], capsys)
    assert code == 0 and json.loads(out)["level"] == name, err
    trace = tmp_path / "t.jsonl"
    code, out, err = run(["sim", path, "--frames", "2", "--trace", str(trace)], capsys)
    assert code == 0 and out.startswith(name) and "Traceback" not in err
    assert trace.read_bytes().count(b"\n") == 2


@pytest.mark.slow  # child processes, several seconds
def test_ascii_output_escapes_names_and_keeps_json_valid(tmp_path):
    path = write(tmp_path, FLAT, name="cafè.json")
    mod = tmp_path / "módulo_ñ.py"
    mod.write_text("def setup(p):\n    raise ValueError('no ñ')\n", encoding="utf-8")
    env = {"PYTHONIOENCODING": "ascii"}
    r = child("sim", path, "--frames", "2", "--json", env=env)
    assert r.returncode == 0 and json.loads(r.stdout)["level"] == "cafè", r.stderr
    assert r.stdout.isascii()
    r = child("sim", path, "--frames", "2", env=env)
    assert r.returncode == 0 and r.stdout.startswith("caf\\xe8: 2 frames"), r.stderr
    r = child("sim", path, "--frames", "2", "--mod", str(mod), env=env)
    lines = error_lines(r.stderr)
    assert r.returncode == 2 and len(lines) == 1 and "m\\xf3dulo_\\xf1.py" in lines[0], r.stderr


@pytest.mark.slow  # child processes, several seconds
def test_closed_or_full_stdout_is_one_line_and_status_2(tmp_path):
    path = write(tmp_path, FLAT)
    for how in ("closed", "full"):
        for flags in (["--json"], []):
            if how == "closed":
                r = subprocess.run(f'"{sys.executable}" -m arakne.game sim "{path}" --frames 2 {" ".join(flags)} >&-',
                                   shell=True, capture_output=True, text=True, env=ENV, cwd=ROOT, timeout=240)
                # with stdout closed, capture_output gave the child a pipe first: the shell closes it
            else:
                with open("/dev/full", "w") as full:
                    r = subprocess.run([sys.executable, "-m", "arakne.game", "sim", path, "--frames", "2", *flags],
                                       stdout=full, stderr=subprocess.PIPE, text=True, env=ENV, cwd=ROOT,
                                       timeout=240)
            lines = error_lines(r.stderr)
            assert r.returncode == 2 and len(lines) == 1, (how, flags, r.stderr)
            assert lines[0].startswith("error: cannot write to standard output"), lines


# -- plot of odd traces ---------------------------------------------------------------

@pytest.fixture(scope="module")
def trace_lines(tmp_path_factory):
    from arakne.game.level import parse_level
    from arakne.game.trace import frame_line
    from arakne.game.world import Simulation

    with Simulation(parse_level(FLAT)) as sim:
        out = []
        for _ in range(12):
            sim.step()
            out.append(frame_line(sim).decode())
    return out


def _plot(tmp_path, capsys, text):
    pytest.importorskip("matplotlib")
    trace = tmp_path / "t.jsonl"
    trace.write_text(text)
    png = tmp_path / "p.png"
    code, out, err = run(["plot", str(trace), "--out", str(png)], capsys)
    assert "Traceback" not in err
    return code, out, err, png


def test_plot_reads_nulls_and_skips_malformed_frames(tmp_path, capsys, trace_lines):
    recs = [json.loads(x) for x in trace_lines]
    recs[2]["spiders"][0]["body"][1] = None  # the documented spelling of a non-finite number
    recs[3]["spiders"][0]["up"] = [None, None, None]
    recs[4]["t"] = None
    recs[5]["spiders"][0]["body"] = "x"
    recs[6]["spiders"][0]["stepping"] = [1, 2]
    recs[7]["spiders"][0]["targets"] = [[1]]
    recs[8]["spiders"] = [5]
    recs[9]["t"] = 10 ** 400
    code, out, err, png = _plot(tmp_path, capsys, "".join(json.dumps(r) + "\n" for r in recs))
    assert code == 0 and png.exists() and out.startswith(f"wrote {png}")
    warnings = err.strip().splitlines()
    assert len(warnings) == 1 and warnings[0].startswith("warning: spider 1: left out 6 malformed frames")


def test_plot_of_a_trace_cut_short_skips_its_last_line(tmp_path, capsys, trace_lines):
    code, out, err, png = _plot(tmp_path, capsys, "".join(trace_lines) + trace_lines[0][:40])
    assert code == 0 and png.exists() and "12 frames" in out
    assert err.startswith("warning: ") and "line 13: left out, cut short" in err


def test_plot_of_only_nulls_draws_and_only_garbage_is_one_line(tmp_path, capsys, trace_lines):
    recs = [json.loads(x) for x in trace_lines]
    for r in recs:
        r["spiders"][0]["body"] = [None, None, None]
    code, out, err, png = _plot(tmp_path, capsys, "".join(json.dumps(r) + "\n" for r in recs))
    assert code == 0 and png.exists()
    code, out, err, png = _plot(tmp_path, capsys, '{"t": 0, "spiders": [{"body": 1}]}\n')
    assert code == 0 and "no readable frames" not in out and "left out 1 malformed frame" in err
    code, out, err, png = _plot(tmp_path, capsys, '{"t": 0, "spiders": 3}\n')
    assert code == 2 and error_lines(err)[0].startswith("error: ")


# -- a trace on a disk that fills up ------------------------------------------------------

class FillingFile:
    """A raw binary file that takes ``room`` bytes, then a part of a write, then fails with ENOSPC."""

    def __init__(self, path, room):
        self.f = open(path, "wb", buffering=0)
        self.room = room

    def write(self, data):
        if self.room <= 0:
            raise OSError(errno.ENOSPC, "No space left on device")
        n = min(len(data), self.room)
        self.room -= n
        return self.f.write(bytes(data[:n]))

    def flush(self):
        pass

    def tell(self):
        return self.f.tell()

    def fileno(self):
        return self.f.fileno()

    def close(self):
        self.f.close()


def test_a_full_disk_leaves_only_whole_trace_lines(tmp_path, make_sim):
    from arakne.game.trace import TraceWriter, frame_line

    sim = make_sim(FLAT)
    sim.step()
    size = len(frame_line(sim))
    path = tmp_path / "t.jsonl"
    stream = FillingFile(path, room=int(2.5 * size))
    writer = TraceWriter(stream)
    written = 0
    with pytest.raises(OSError):
        for _ in range(5):
            writer.write(sim)
            written += 1
            sim.step()
    stream.close()
    data = path.read_bytes()
    assert written == 2 and data.endswith(b"\n") and data.count(b"\n") == 2
    assert all(json.loads(x)["frame"] for x in data.splitlines())


# -- memory and time bounded by what the level declares -----------------------------------

def test_the_disc_filter_is_scipys_row_by_row():
    from scipy import ndimage

    from arakne.systems.tops import _disc_filter

    rng = np.random.default_rng(3)
    for shape, k in (((40, 50), 17), ((30, 30), 25), ((20, 60), 40), ((9, 70), 33)):
        a = rng.normal(size=shape)
        a[rng.random(shape) < 0.3] = -np.inf
        disc = np.hypot(*np.mgrid[-k:k + 1, -k:k + 1]) <= k
        ref = ndimage.maximum_filter(a, footprint=disc, mode="constant", cval=-np.inf)
        assert np.array_equal(_disc_filter(a, k, ndimage.maximum_filter1d, np.maximum, -np.inf), ref)
        ref = ndimage.minimum_filter(-a, footprint=disc, mode="constant", cval=np.inf)
        assert np.array_equal(_disc_filter(-a, k, ndimage.minimum_filter1d, np.minimum, np.inf), ref)


def _limited(gb):
    def limit():
        import resource

        resource.setrlimit(resource.RLIMIT_AS, (int(gb * 2**30), int(gb * 2**30)))
    return limit


def test_a_body_as_large_as_the_terrain_stays_in_memory(tmp_path):
    """40 m on 40 m on a 40 m terrain: tops.exits' maximum_filter grew past 6 GB."""
    level = {"format": 1, "terrain": {"kind": "plane", "size": 40},
             "obstacles": [{"shape": "box", "center": [0, 0.5, 0], "size": [2, 1, 2]}],
             "spiders": [{"position": [0, 0], "body": {"width": 40, "length": 40},
                          "legs": {"handle_distance": 21, "segments": [5, 5, 5, 5]}}],
             "targets": [[5, 5]]}
    r = subprocess.run([sys.executable, "-m", "arakne.game", "sim", write(tmp_path, level), "--frames", "10",
                        "--json"], capture_output=True, text=True, env=ENV, cwd=ROOT, timeout=240,
                       preexec_fn=_limited(3.0))
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["frames"] == 10


def test_spiders_share_the_level_waypoints(make_sim):
    """16 384 spiders x 100 000 waypoints asked for a 24 GiB route; the waypoints are stored once."""
    rng = np.random.default_rng(0)
    targets = rng.uniform(-14, 14, (100_000, 2)).round(3).tolist()
    spiders = [{"position": [-10 + 2 * i, -10]} for i in range(10)] + [{"position": [0, 8], "target": [1, 1]}]
    sim = make_sim({"format": 1, "terrain": {"kind": "plane", "size": 30}, "spiders": spiders,
                    "targets": targets, "patrol": True})
    r = sim.route
    assert r.points.nbytes <= 11 * 2 * 8 and r.shared.shape == (100_000, 2)
    assert sim.crowd.target[0].tolist() == targets[0] and sim.crowd.target[10].tolist() == [1, 1]
    from arakne.systems.waypoints import next_waypoints, route_points

    assert route_points(r, 10).shape == (100_001, 2) and route_points(r, 10)[1].tolist() == targets[0]
    c = sim.crowd
    arrived = np.ones(c.n_spiders, bool)
    next_waypoints(r, c.waypoint, c.target, arrived)
    assert c.target[0].tolist() == targets[1] and c.target[10].tolist() == targets[0]
    c.waypoint[:] = r.count - 1  # the last waypoint: a patrol goes on at loop_from
    next_waypoints(r, c.waypoint, c.target, arrived)
    assert c.target[0].tolist() == targets[0] and c.target[10].tolist() == targets[0]
    assert c.waypoint[10] == 1
    sim.step()


def test_a_huge_level_file_is_refused_before_it_is_read(tmp_path, capsys):
    from arakne.game.level.reading import MAX_LEVEL_BYTES

    big = tmp_path / "big.json"
    with open(big, "wb") as f:
        f.truncate(MAX_LEVEL_BYTES + 1)  # sparse: no disk used
    big_gb = tmp_path / "huge.json"
    with open(big_gb, "wb") as f:
        f.truncate(2**30)
    for path in (big, big_gb):
        code, out, err = run(["validate", str(path)], capsys)
        lines = error_lines(err)
        assert code == 2 and len(lines) == 1 and "a level file may be at most 64 MiB" in lines[0]


@pytest.mark.parametrize("noise", [{"amplitude": 20, "frequency": 1}, {"amplitude": 1e4, "frequency": 100},
                                   {"amplitude": 8, "frequency": 0.5}, {"amplitude": 2, "strength": 5,
                                                                        "frequency": 0.5}])
def test_cliff_noise_is_refused_with_the_reason(tmp_path, capsys, noise):
    level = {"format": 1, "terrain": {"kind": "noise", "size": 40, "noise": noise}}
    code, out, err = run(["validate", write(tmp_path, level)], capsys)
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1 and "terrain.noise: the ground would be cliffs everywhere" in lines[0]


def test_every_shipped_and_test_hill_is_walkable_ground():
    from arakne.game.level import load_level, shipped_levels
    from arakne.game.level.checks import MAX_STEEPNESS, steepness
    from arakne.game.level.models import TerrainSpec

    for name in shipped_levels():
        assert steepness(load_level(name).terrain) < MAX_STEEPNESS / 2
    hills = TerrainSpec(kind="noise", noise={"amplitude": 3.0, "frequency": 0.15})
    assert steepness(hills) < MAX_STEEPNESS / 2
    assert steepness(TerrainSpec(kind="plane")) == 0.0


# -- a run always ends -----------------------------------------------------------------

def test_a_mod_thread_does_not_keep_the_run_alive(tmp_path):
    mod = tmp_path / "thread_mod.py"
    mod.write_text("import threading, time\n\ndef setup(p):\n"
                   "    threading.Thread(target=time.sleep, args=(3600,), name='forever').start()\n")
    r = child("sim", write(tmp_path, FLAT), "--frames", "3", "--json", "--mod", str(mod), timeout=120)
    assert r.returncode == 0 and json.loads(r.stdout)["frames"] == 3
    assert r.stderr.strip() == ("warning: 1 thread left running by a mod (forever); exiting without waiting "
                                "for them")


# -- a read-only install ---------------------------------------------------------------

@pytest.mark.slow  # child processes, several seconds
def test_a_read_only_install_without_a_writable_home_caches_opensimplex_in_one_line(tmp_path):
    """numba's "cannot cache function" at opensimplex's import: no folder of numba's own rules is writable.

    Root writes anywhere, so each folder numba tries is made impossible: the
    install's ``__pycache__`` is a file (a copy of opensimplex put first on the
    path), the home cache lies under a file, and so does ``NUMBA_CACHE_DIR``.
    Arakne's own kernels have their cache folder of their own (systems/jit.py).
    """
    import shutil

    import opensimplex

    site = tmp_path / "site"
    pkg = site / "opensimplex"
    shutil.copytree(os.path.dirname(opensimplex.__file__), pkg,
                    ignore=shutil.ignore_patterns("__pycache__"))
    (pkg / "__pycache__").write_text("")  # the read-only install: no cache beside the sources
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    env = {"PYTHONPATH": str(site), "XDG_CACHE_HOME": str(blocker / "cache"), "HOME": str(blocker / "home"),
           "TMPDIR": str(tmp), "ARAKNE_CACHE_DIR": str(tmp / "arakne")}
    probe = """
        import opensimplex
        print(opensimplex.__file__)
    """
    r = python(probe, env=env)  # what the report saw, without Arakne
    assert r.returncode != 0 and "cannot cache function" in r.stderr and str(site) in r.stderr
    r = python("""
        from arakne.systems.terrain_gen import _opensimplex, _simplex
        print(_opensimplex().__file__)
        print(round(float(_simplex(3).noise2(0.25, 0.5)), 6))
    """, env=env)
    assert r.returncode == 0 and r.stdout.startswith(str(pkg)), r.stderr
    lines = error_lines(r.stderr)
    folder = tmp / f"arakne-numba-{os.getuid()}"
    assert lines == ["arakne: numba cannot cache opensimplex's kernels (a read-only install, no writable home); "
                     f"caching them in {folder}"], r.stderr
    assert any(folder.rglob("*.nbi"))
    env["NUMBA_CACHE_DIR"] = str(blocker / "numba")
    r = python("""
        from arakne.systems.terrain_gen import _simplex
        print(_simplex(3).noise2(0.25, 0.5))
    """, env=env)
    assert r.returncode == 0, r.stderr
    assert error_lines(r.stderr) == [f"arakne: NUMBA_CACHE_DIR '{blocker / 'numba'}' cannot be written; "
                                     f"caching them in {folder}"]


def test_a_file_name_that_is_not_utf8_names_the_level(tmp_path, capsys):
    """A Latin-1 ``caf\\xe9.json``: its name holds a surrogate that orjson and pydantic refuse."""
    path = os.path.join(os.fsdecode(tmp_path), os.fsdecode(b"caf\xe9.json"))
    with open(path, "w") as f:
        json.dump(FLAT, f)
    trace = tmp_path / "t.jsonl"
    code, out, err = run(["sim", path, "--frames", "2", "--json", "--trace", str(trace)], capsys)
    assert code == 0 and json.loads(out)["level"] == "caf\\xe9", err
    assert trace.read_bytes().count(b"\n") == 2


def test_sigterm_with_a_mod_thread_left_ends_the_run(tmp_path):
    import signal
    import time

    mod = tmp_path / "thread_mod.py"
    marker = tmp_path / "running"
    mod.write_text("import threading, time\n\nclass P:\n    def process(self, dt):\n"
                   f"        open({str(marker)!r}, 'w').close()\n\n"
                   "def setup(p):\n    p.add(P(), name='mark')\n"
                   "    threading.Thread(target=time.sleep, args=(3600,), name='forever').start()\n")
    p = subprocess.Popen([sys.executable, "-m", "arakne.game", "sim", write(tmp_path, FLAT), "--frames", "100000",
                          "--mod", str(mod)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV,
                         cwd=ROOT)
    deadline = time.monotonic() + 180
    while not marker.exists() and time.monotonic() < deadline and p.poll() is None:
        time.sleep(0.2)  # the run is stepping
    p.send_signal(signal.SIGTERM)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 128 + signal.SIGTERM and "Traceback" not in err
    assert err.strip().splitlines() == ["error: terminated (SIGTERM)",
                                        "warning: 1 thread left running by a mod (forever); exiting without "
                                        "waiting for them"]


def test_a_level_made_past_the_checks_is_refused_before_any_kernel(make_sim):
    from arakne.game.level import parse_level
    from arakne.game.world import Simulation

    lv = parse_level(FLAT)
    sp = lv.spiders[0]
    body = sp.body.model_construct(**{**sp.body.__dict__, "width": math.inf})
    for bad, where in ((lv.model_copy(update={"spiders": [sp.model_construct(**{**sp.__dict__,
                                                                                "position": [math.nan, 0]})]}),
                        "spiders[].position"),
                       (lv.model_copy(update={"spiders": [sp.model_copy(update={"body": body})]}), "spiders[0]"),
                       (lv.model_copy(update={"targets": [[1, "x"]]}), "level"),
                       (lv.model_copy(update={"targets": [[100, 0]]}), "targets")):
        with pytest.raises(UserError, match=rf"^Simulation: level(\.{re.escape(where)})?: "):
            Simulation(bad)
    assert make_sim(lv).crowd.n_spiders == 1


@pytest.mark.parametrize("write, where", [("terrain.heights[1, 1] = np.inf", "terrain.heights"),
                                          ("obstacles.boxes[0, 1] = np.nan", "obstacles.boxes")])
def test_a_mod_writing_nan_into_the_ground_is_named(tmp_path, write, where):
    mod = tmp_path / "ground_mod.py"
    mod.write_text("import numpy as np\nfrom arakne.systems.common import the_ground\n\n"
                   "class P:\n    name = 'digger'\n    def process(self, dt):\n"
                   f"        terrain, obstacles = the_ground()\n        {write}\n\n"
                   "def setup(pipeline):\n    pipeline.add(P(), after='steering')\n")
    level = {**FLAT, "obstacles": [{"shape": "box", "center": [3, 0.2, 3], "size": [1, 0.4, 1]}]}
    r = child("sim", write_level(tmp_path, level), "--frames", "5", "--mod", str(mod))
    lines = error_lines(r.stderr)
    assert r.returncode == 1 and len(lines) == 1, r.stderr
    assert f"system 'digger' (mod {mod}) failed at frame 1: FloatingPointError: wrote inf or NaN into {where}" \
        in lines[0]
    assert "spider 0:" in r.stdout  # the summary


def write_level(tmp_path, data):
    return write(tmp_path, data)


def test_plot_to_a_full_stdout_is_one_line(tmp_path, trace_lines):
    pytest.importorskip("matplotlib")
    trace = tmp_path / "t.jsonl"
    trace.write_text("".join(trace_lines))
    with open("/dev/full", "w") as full:
        r = subprocess.run([sys.executable, "-m", "arakne.game", "plot", str(trace), "--out", str(tmp_path / "p.png")],
                           stdout=full, stderr=subprocess.PIPE, text=True, env=ENV, cwd=ROOT, timeout=240)
    lines = error_lines(r.stderr)
    assert r.returncode == 2 and lines == ["error: cannot write to standard output: No space left on device"]


def test_despawn_after_a_leg_rebuild_before_any_step(make_sim):
    """Found by the fuzz: a rebuild leaves navigate's arrays unsized until its next frame; despawn masked them."""
    from arakne.game.world import Simulation

    sim = make_sim({**FLAT, "spiders": [{"position": [0, 0]}, {"position": [3, 3]}, {"position": [-3, 3]}]})
    if not callable(getattr(Simulation, "despawn", None)):
        pytest.skip("no despawn on this build")
    sim.set_pairs(sim.ids[1], 2)
    sim.despawn(sim.ids[0])
    sim.step()
    assert sim.crowd.n_spiders == 2 and sim.crowd.leg_count.tolist() == [4, 8]
