"""The kernels' cache and the first run: never stale, and a first run that walks at once.

These tests run Arakne in subprocesses with cache folders of their own.
"""

from __future__ import annotations

import json
import os
import pathlib
import shutil
import subprocess
import sys
import textwrap

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _env(**extra):
    env = {k: v for k, v in os.environ.items() if k not in ("ARAKNE_CACHE_DIR", "NUMBA_CACHE_DIR", "ARAKNE_JIT")}
    env.update(extra)
    return env


def _stop_compiler(cache_root: pathlib.Path) -> None:
    """End a background compiler a test started (it would take the CPU from the rest of the suite)."""
    from arakne.game.warmup import end_compilers

    end_compilers(cache_root)


@pytest.mark.slow
def test_an_edit_of_an_inlined_helper_is_compiled_on_the_next_run(tmp_path):
    """``terrain_gen.height_at`` inlines ``ground_data.tri_height`` (another file): editing the helper alone
    must change the next run's answer (numba keys its cache on the kernel's own file only)."""
    pkg = tmp_path / "arakne"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    shutil.copytree(ROOT / "systems", pkg / "systems", ignore=shutil.ignore_patterns("__pycache__"))
    probe = textwrap.dedent("""
        import numpy as np
        from arakne.systems.terrain_gen import height_at
        print(float(height_at(np.array([[0.0, 1.0], [2.0, 3.0]]), 2.0, 0.3, 0.4)))
    """)
    env = _env(PYTHONPATH=str(tmp_path), ARAKNE_JIT="wait")

    def run() -> float:
        out = subprocess.run([sys.executable, "-c", probe], env=env, cwd=tmp_path, capture_output=True,
                             text=True, timeout=300)
        assert out.returncode == 0, out.stderr
        return float(out.stdout.strip().splitlines()[-1])

    before = run()
    assert run() == before  # cached, same answer
    helper = pkg / "systems" / "ground_data.py"
    text = helper.read_text()
    start = text.index("def tri_height(")
    line = text.index("    h00 = H[i, j]\n", start) + len("    h00 = H[i, j]")
    helper.write_text(text[:line] + " + 1.0" + text[line:])  # the helper's arithmetic, nothing else
    after = run()
    assert after != before and after > before
    assert len(list((pkg / "systems" / "__pycache__").glob("numba-*"))) == 2  # a folder per source digest


@pytest.mark.slow
def test_python_kernels_and_compiled_ones_trace_the_same_and_a_switch_half_way_changes_nothing():
    """A first run steps on the kernels as Python, then swaps in the compiled ones: bit for bit one walk."""
    script = textwrap.dedent("""
        import json, sys
        from arakne.systems import jit
        from arakne.game.level import parse_level
        from arakne.game.world import Simulation
        from arakne.game.trace import frame_record
        level = parse_level({"format": 1, "terrain": {"kind": "noise", "size": 20, "resolution": 48},
            "obstacles": [{"shape": "box", "center": [1.0, 0.2, 3.0], "size": [1.0, 0.4, 1.0]}],
            "spiders": [{"position": [0, 0], "target": [2, 6]}, {"position": [3, 0], "target": [0, 6],
                         "mover": {"climb": True}}, {"position": [-3, 0], "target": [-3, 6]}]})
        sim = Simulation(level)
        out = []
        for frame in range(40):
            if frame == int(sys.argv[1]):
                jit.use_compiled()
            sim.step()
            out.append(json.dumps(frame_record(sim)))
        print(jit.mode())
        print("\\n".join(out))
    """)

    def run(switch_at: int, mode: str):
        out = subprocess.run([sys.executable, "-c", script, str(switch_at)], env=_env(ARAKNE_JIT=mode),
                             capture_output=True, text=True, timeout=600, cwd=ROOT)
        assert out.returncode == 0, out.stderr
        lines = out.stdout.strip().splitlines()
        return lines[0], lines[1:]

    mode_c, compiled = run(-1, "wait")
    mode_p, python = run(-1, "python")
    mode_s, switched = run(15, "python")
    assert (mode_c, mode_p, mode_s) == ("compiled", "python", "compiled")
    assert python == compiled
    assert switched == compiled


@pytest.mark.slow
def test_a_cold_first_run_walks_at_once_and_compiles_behind(tmp_path):
    """An empty cache: ``sim`` prints one line, steps on Python kernels and starts one compiler behind it."""
    cache = tmp_path / "cache"
    level = tmp_path / "flat.json"
    level.write_text(json.dumps({"format": 1, "terrain": {"kind": "plane", "size": 20},
                                 "spiders": [{"position": [0, 0], "target": [0, 4]}]}))
    try:
        out = subprocess.run([sys.executable, "-m", "arakne.game", "sim", str(level), "--frames", "20", "--json"],
                             env=_env(ARAKNE_CACHE_DIR=str(cache)), capture_output=True, text=True,
                             timeout=300, cwd=tmp_path)
        assert out.returncode == 0, out.stderr
        summary = json.loads(out.stdout)
        assert summary["frames"] == 20 and summary["spiders"][0]["finite"]
        notes = [line for line in out.stderr.splitlines() if line.startswith("arakne:")]
        assert len(notes) == 1 and "background" in notes[0], out.stderr
        locks = list(cache.rglob("compiling.pid"))
        assert len(locks) == 1  # one compiler, named in its lock
    finally:
        _stop_compiler(cache)


def test_no_writable_cache_folder_runs_uncached_and_says_so(tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    probe = ("from arakne.systems import jit; import sys; "
             "print(jit.cache_dir(), jit.mode()); print(jit.cache_note(), file=sys.stderr)")
    out = subprocess.run([sys.executable, "-c", probe], env=_env(ARAKNE_CACHE_DIR=str(blocker / "cache")),
                         capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["None", "compiled"]
    assert out.stderr.count("\n") == 1 and "ARAKNE_CACHE_DIR" in out.stderr


@pytest.mark.slow
def test_a_game_on_a_cold_cache_is_told_once_why_its_first_frames_are_slow(tmp_path):
    """No CLI in front: the first Simulation of a process prints the background line, the next ones nothing."""
    cache = tmp_path / "cache"
    script = ("import arakne\n"
              "level = arakne.parse_level({'format': 1, 'terrain': {'kind': 'plane', 'size': 10}, 'spiders': []})\n"
              "for _ in range(2):\n"
              "    arakne.Simulation(level).close()\n"
              "print('ok')\n")
    try:
        out = subprocess.run([sys.executable, "-c", script], env=_env(ARAKNE_CACHE_DIR=str(cache)),
                             capture_output=True, text=True, timeout=300, cwd=tmp_path)
        assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr
        notes = [line for line in out.stderr.splitlines() if line.startswith("arakne:")]
        assert len(notes) == 1 and "background" in notes[0] and "plain Python" in notes[0], out.stderr
    finally:
        _stop_compiler(cache)


def test_after_the_warm_up_the_shipped_levels_need_no_other_compiled_kernel():
    """The warm-up compiles every kernel as the shipped levels call it: a kernel called with another
    type (a read-only broadcast view, a Fortran-ordered copy) is another build, compiled at a level's
    first frames (seconds of stall, after a first run that said every kernel was ready)."""
    from arakne.game import warmup
    from arakne.game.level import load_level
    from arakne.game.world import Simulation

    warmup.warm_all()
    built = {id(d): len(d.signatures) for d in warmup._dispatchers()}
    for name in ("playground", "maze", "colony", "tower", "menagerie"):
        sim = Simulation(load_level(name))
        for _ in range(30):
            sim.step()
        sim.close()
        more = [f"{d.py_func.__module__}.{d.py_func.__qualname__}{d.signatures[built[id(d)]:]}"
                for d in warmup._dispatchers() if len(d.signatures) > built[id(d)]]
        assert more == [], name
