"""No traceback on any input: each case feeds the input and asserts one clean line and the exit code."""

import json
import os
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from helpers import ENV, FLAT, ROOT, write_level
from helpers import run_cli as run


def one_error(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("error: ") and "Traceback" not in err, err
    return lines[0]


def cli(*argv, **kw):
    """The installed console script's code path in a child process (for stdout, signals, devices)."""
    return subprocess.run([sys.executable, "-m", "arakne.game", *argv], capture_output=True, text=True,
                          env=ENV, cwd=kw.pop("cwd", ROOT), timeout=kw.pop("timeout", 240), **kw)


# -- level files ----------------------------------------------------------------

@pytest.mark.parametrize("command", ["validate", "sim"])
def test_deeply_nested_json(tmp_path, capsys, command):
    path = write_level(tmp_path, "[" * 990 + "]" * 990)
    code, _, err = run([command, path], capsys)
    line = one_error(err)  # the depth reached depends on the caller's stack
    assert code == 2 and ("a level must be a JSON object" in line or "nested too deeply" in line)


def test_deep_nesting_inside_a_level(tmp_path, capsys):
    path = write_level(tmp_path, '{"format": 1, "terrain": {"kind": "plane"}, "spiders": ['
                 + "[" * 900 + "]" * 900 + "]}")
    code, _, err = run(["sim", path], capsys)
    line = one_error(err)
    assert code == 2 and ("spiders[0]" in line or "nested too deeply" in line)


def test_level_path_too_long(capsys):
    code, _, err = run(["sim", "a" * 300 + ".json"], capsys)
    assert code == 2 and "File name too long" in one_error(err)


def test_ansi_escapes_in_a_level_name_are_not_printed_raw(tmp_path, capsys):
    level = dict(FLAT, name="\x1b[31mRED\x1b[0m")
    code, out, err = run(["sim", write_level(tmp_path, level), "--frames", "2"], capsys)
    assert code == 0, err
    assert "\x1b" not in out and "\\x1b[31mRED" in out
    code, out, err = run(["sim", write_level(tmp_path, level), "--frames", "2", "--json"], capsys)
    assert json.loads(out)["level"] == "\x1b[31mRED\x1b[0m"  # JSON keeps it, escaped
    assert "\x1b" not in out


def test_escapes_in_an_error_value_are_not_printed_raw(tmp_path, capsys):
    code, _, err = run(["sim", write_level(tmp_path, dict(FLAT, name=5, format="\x1b[2J"))], capsys)
    assert code == 2 and "\x1b" not in err


def test_many_bad_obstacles_print_twenty_lines_and_a_count(tmp_path, capsys):
    box = {"shape": "box", "center": [0, 0, 0], "size": [-1, 1, 1]}
    path = write_level(tmp_path, dict(FLAT, obstacles=[box] * 2000))
    code, _, err = run(["validate", path], capsys)
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 21
    assert lines[-1].endswith("... and 1980 more errors")
    code, _, err = run(["sim", path], capsys)
    assert code == 2 and "obstacles[0].size[0]" in one_error(err)


def test_out_of_reach_rest_foot_names_the_key(tmp_path, capsys):
    level = dict(FLAT, spiders=[{"legs": {"handle_distance": 50}}])
    code, _, err = run(["validate", write_level(tmp_path, level)], capsys)
    assert code == 2 and "handle_distance" in one_error(err)


# -- option values ------------------------------------------------------------------

@pytest.mark.parametrize("value", [" 5", "5_0", "+5", "5.0", "", "٥"])
def test_frames_must_be_plain_digits(tmp_path, capsys, value):
    code, _, err = run(["sim", write_level(tmp_path, FLAT), "--frames", value], capsys)
    assert code == 2 and "--frames: expected a whole number" in one_error(err)


def test_negative_target_with_a_space(tmp_path, capsys):
    code, out, err = run(["sim", write_level(tmp_path, FLAT), "--frames", "2", "--target", "-5,3", "--json"],
                         capsys)
    assert code == 0, err
    assert json.loads(out)["spiders"][0]["target"] == [-5.0, 3.0]


def test_empty_trace_name_is_an_error(tmp_path, capsys):
    code, _, err = run(["sim", write_level(tmp_path, FLAT), "--frames", "2", "--trace", ""], capsys)
    assert code == 2 and "--trace: expected a file name" in one_error(err)


def test_trace_onto_the_level_file_is_refused(tmp_path, capsys):
    path = write_level(tmp_path, FLAT)
    before = open(path).read()
    code, _, err = run(["sim", path, "--frames", "2", "--trace", path], capsys)
    assert code == 2 and "is the level file itself" in one_error(err)
    assert open(path).read() == before
    code, _, err = run(["sim", path, "--frames", "2", "--trace", str(tmp_path / "." / "lv.json")], capsys)
    assert code == 2 and open(path).read() == before


def test_trace_into_a_fifo_nobody_reads_does_not_block(tmp_path, capsys):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    code, _, err = run(["sim", write_level(tmp_path, FLAT), "--frames", "2", "--trace", str(fifo)], capsys)
    assert code == 2 and "a FIFO that nobody reads" in one_error(err)


def test_every_option_has_a_help_line_with_its_default():
    from arakne.game.cli import build_parser

    parser = build_parser()
    subs = next(a for a in parser._actions if a.dest == "command").choices
    for name, sub in subs.items():
        for action in sub._actions:
            if action.dest == "help" or not action.option_strings:
                continue
            text = action.help or ""
            assert text, f"{name} {action.option_strings[0]} has no help"
            assert "default" in text or "required" in text, f"{name} {action.option_strings[0]}: {text}"


def test_readme_command_table_matches_the_cli():
    from arakne.game.cli import build_parser

    parser = build_parser()
    subs = next(a for a in parser._actions if a.dest == "command").choices
    readme = (ROOT / "README.md").read_text()
    section = readme.split("## Command line", 1)[1].split("\n## ", 1)[0]
    table = [line for line in section.splitlines() if line.startswith("| `arakne ")]
    named = {line.split("`")[1].split()[1] for line in table}
    assert named == set(subs), (named, set(subs))
    for line in table:
        cell = line.split("`")[1]
        sub = subs[cell.split()[1]]
        known = {s for a in sub._actions for s in a.option_strings} - {"-h", "--help"}
        named = set(re.findall(r"--[a-z][a-z-]*", cell))  # the description may name other commands' flags
        assert named <= known, f"README names {named - known} for {cell.split()[1]}"
        shown = known - {"--no-entry-points", "--skip-mod"}  # the mod flags are listed below the table
        assert shown <= set(re.findall(r"--[a-z][a-z-]*", cell)), f"{cell.split()[1]}: {shown}"
    assert "--no-entry-points" in section and "--skip-mod" in section


# -- write errors ---------------------------------------------------------------------

@pytest.mark.slow
def test_trace_to_a_full_device(tmp_path):
    r = cli("sim", write_level(tmp_path, FLAT), "--frames", "3", "--trace", "/dev/full")
    assert r.returncode == 2 and "No space left on device" in one_error(r.stderr)


@pytest.mark.slow
@pytest.mark.parametrize("argv", [["sim", "FLAT", "--frames", "2", "--json"], ["schema"],
                                  ["systems"], ["validate", "playground"]])
def test_stdout_to_a_full_device(tmp_path, argv):
    argv = [write_level(tmp_path, FLAT) if a == "FLAT" else a for a in argv]
    with open("/dev/full", "w") as full:
        r = subprocess.run([sys.executable, "-m", "arakne.game", *argv], stdout=full, stderr=subprocess.PIPE,
                           text=True, env=ENV, cwd=ROOT, timeout=240)
    assert r.returncode == 2
    assert "cannot write to standard output: No space left on device" in one_error(r.stderr)


def test_terrain_out_to_bad_places(tmp_path, capsys):
    level = write_level(tmp_path, FLAT)
    (tmp_path / "folder.npy").mkdir()
    for out, why in [(str(tmp_path / "missing" / "h.npy"), "folder does not exist"),
                     (str(tmp_path / "folder.npy"), "is a directory"),
                     ("/proc/h.npy", "cannot write")]:
        code, _, err = run(["terrain", level, "--out", out], capsys)
        assert code == 2 and why in one_error(err), (out, err)


def test_terrain_out_read_only(tmp_path, capsys, monkeypatch):
    import builtins

    real = builtins.open

    def no_write(path, mode="r", *a, **k):  # a read-only folder, even when the tests run as root
        if str(path).endswith("h.npy") and "w" in mode:
            raise PermissionError(13, "Permission denied", str(path))
        return real(path, mode, *a, **k)

    monkeypatch.setattr(builtins, "open", no_write)
    code, _, err = run(["terrain", write_level(tmp_path, FLAT), "--out", str(tmp_path / "h.npy")], capsys)
    assert code == 2 and "--out: cannot write: Permission denied" in one_error(err)


def test_render_out_is_a_directory(tmp_path, capsys):
    (tmp_path / "pic.png").mkdir()
    code, _, err = run(["render", write_level(tmp_path, FLAT), "--out", str(tmp_path / "pic.png")], capsys)
    assert code == 2 and "is a directory" in one_error(err)


# -- failing mods ----------------------------------------------------------------------

MODS = {
    "exit": "import sys\n\nclass P:\n    def process(self, dt):\n        sys.exit(0)\n",
    "base": "class Boom(BaseException):\n    pass\n\nclass P:\n    def process(self, dt):\n        raise Boom('x')\n",
    "str": ("class Weird(Exception):\n    def __str__(self):\n        raise ValueError('no')\n\n"
            "class P:\n    def process(self, dt):\n        raise Weird()\n"),
    "nan": ("import numpy as np\nfrom arakne.systems.common import the_crowd\n\n"
            "class P:\n    def process(self, dt):\n        the_crowd().pos[0, 0] = np.inf\n"),
    "rebind": ("import numpy as np\nfrom arakne.systems.common import the_crowd\n\n"
               "class P:\n    def process(self, dt):\n        c = the_crowd()\n"
               "        c.steps = np.zeros(0, np.int64)\n        c.pos[0, 1] = np.nan\n"),
}
SETUP = "\n\ndef setup(pipeline):\n    pipeline.add(P(), name='bad', after='steering')\n"


@pytest.mark.parametrize("kind, expect", [("exit", "called exit(0)"), ("base", "Boom: x"),
                                          ("str", "Weird: <Weird whose message cannot be printed>"),
                                          ("nan", "FloatingPointError: wrote inf or NaN into crowd.pos")])
def test_failing_mod_ends_the_sim_with_status_1_and_a_summary(tmp_path, capsys, kind, expect):
    mod = tmp_path / f"{kind}_mod.py"
    mod.write_text(MODS[kind] + SETUP)
    code, out, err = run(["sim", write_level(tmp_path, FLAT), "--frames", "5", "--json", "--mod", str(mod)],
                         capsys)
    line = one_error(err)
    assert code == 1
    assert f"system 'bad' (mod {mod}) failed at frame 1" in line and expect in line, line
    info = json.loads(out)  # strict JSON: no Infinity/NaN
    assert "Infinity" not in out and "NaN" not in out
    assert info["frames"] == 0 and info["spiders"][0]["finite"] == (kind != "nan")


def test_mod_that_rebinds_a_crowd_array(tmp_path, capsys):
    mod = tmp_path / "rebind_mod.py"
    mod.write_text(MODS["rebind"] + SETUP)
    code, out, err = run(["sim", write_level(tmp_path, FLAT), "--frames", "5", "--mod", str(mod)], capsys)
    lines = err.strip().splitlines()
    assert code == 1 and out == "" and "Traceback" not in err
    assert len(lines) == 2 and all(line.startswith("error: ") for line in lines)
    assert "crowd array 'steps' has 0 rows, expected 1" in lines[1]


def test_nan_blames_only_the_writer_under_isolation(make_sim, tmp_path):
    from arakne.game import mods

    mod = tmp_path / "nan_mod.py"
    mod.write_text(MODS["nan"] + SETUP)
    sim = make_sim(FLAT, setups=mods.setups(mods.load([str(mod)], entry_points=False)))
    for _ in range(3):
        sim.step(1 / 60, isolate=True)
    assert list(sim.disabled) == ["bad"]


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["exit", "nan"])
def test_failing_mod_in_render_is_named(tmp_path, capsys, kind):
    pytest.importorskip("OpenGL")
    mod = tmp_path / f"{kind}_mod.py"
    mod.write_text(MODS[kind] + SETUP)
    out = tmp_path / "pic.png"
    code, _, err = run(["render", write_level(tmp_path, FLAT), "--out", str(out), "--frames", "3",
                        "--size", "64x64", "--mod", str(mod)], capsys)
    assert "Traceback" not in err
    assert f"system 'bad' (mod {mod}) was disabled" in err
    assert code == 0 and out.exists()



BREAK_STEERING = ("import numpy as np\nfrom arakne.systems.common import the_crowd\n\n"
                  "class P:\n    def process(self, dt):\n        the_crowd().target = np.zeros((0, 2))\n"
                  "\n\ndef setup(pipeline):\n    pipeline.add(P(), name='breaker', before='navigate')\n")


def test_failing_builtin_stage_in_render_is_one_line_and_status_1(tmp_path, capsys):
    """A mod breaks the crowd so that a built-in stage raises: no traceback."""
    pytest.importorskip("OpenGL")
    mod = tmp_path / "breaker_mod.py"
    mod.write_text(BREAK_STEERING)
    out = tmp_path / "pic.png"
    code, _, err = run(["render", write_level(tmp_path, FLAT), "--out", str(out), "--frames", "3",
                        "--size", "64x64", "--mod", str(mod)], capsys)
    assert "Traceback" not in err
    line = one_error(err)
    assert code == 1 and re.search(r"system '(navigate|steering)' failed at frame \d", line), line
    assert "(mod" not in line.split(":")[1]  # a built-in stage, not the mod, is named


# -- signals ---------------------------------------------------------------------------

@pytest.mark.slow
def test_sigterm_ends_like_ctrl_c(tmp_path):
    trace = tmp_path / "t.jsonl"
    p = subprocess.Popen([sys.executable, "-m", "arakne.game", "sim", write_level(tmp_path, FLAT),
                          "--frames", "10000000", "--trace", str(trace)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV, cwd=ROOT)
    deadline = time.monotonic() + 200
    while time.monotonic() < deadline and (not trace.exists() or trace.stat().st_size < 20_000):
        time.sleep(0.2)
    p.send_signal(signal.SIGTERM)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 128 + signal.SIGTERM
    assert one_error(err) == "error: terminated (SIGTERM)"
    text = trace.read_text()
    assert text.endswith("\n")
    frames = [json.loads(line)["frame"] for line in text.splitlines()]
    assert frames == list(range(1, len(frames) + 1))


def test_docs_stand_alone():
    """The project's docs point at no file outside the repository (no DESIGN.md, no "the report")."""
    import pathlib

    pages = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    for page in pages:
        text = page.read_text()
        assert "DESIGN" not in text and "the report" not in text.lower(), page.name
        for link in re.findall(r"\]\(([^)#]+)\)", text):
            if "://" not in link:
                assert (page.parent / link).exists(), f"{page.name} links to a missing {link}"
        for ref in re.findall(r"`((?:docs|game|systems|components|mods|levels|benchmarks)/[\w./-]+)`", text):
            assert pathlib.Path(ROOT, ref.rstrip("/")).exists() or "*" in ref, f"{page.name}: {ref}"


def test_every_array_is_checked_after_a_stage_that_does_not_declare_what_it_writes(make_sim):
    """Built-in stages declare ``writes`` and only those arrays are checked after them;
    a subclass of one (user code, not a mod) that leaves NaN in the chains is still caught there."""
    from arakne.game.world import SystemFailure
    from arakne.systems.common import the_crowd
    from arakne.systems.steering import SteeringProcessor

    class Sloppy(SteeringProcessor):  # inherits writes = ("pos", "yaw"), but writes the joints
        def process(self, dt):
            super().process(dt)
            the_crowd().joints[0, 1, 0] = np.nan

    sim = make_sim(FLAT)
    sim.pipeline.replace("steering", Sloppy())
    with pytest.raises(SystemFailure) as err:
        sim.step()
    assert err.value.name == "steering" and "crowd.joints" in str(err.value)


def test_a_signal_during_a_kernel_ends_the_run_and_blames_no_system(make_sim):
    """SIGTERM (or Ctrl+C) whose handler raises while a numba kernel runs surfaces as a SystemError
    caused by the interrupt: the run ends as interrupted, no system is named as failing."""
    from arakne.game.cli import Terminated

    class Interrupted:  # what CPython makes of it: SystemError from the handler's exception
        def process(self, dt):
            try:
                raise Terminated()
            except Terminated as sig:
                raise SystemError("CPUDispatcher(<function k>) returned a result with an exception set") from sig

    sim = make_sim(FLAT)
    sim.pipeline.add(Interrupted(), name="kernel", after="body")
    with pytest.raises(Terminated):
        sim.step()
    with pytest.raises(Terminated):
        sim.step(isolate=True)
    assert "kernel" not in sim.disabled
