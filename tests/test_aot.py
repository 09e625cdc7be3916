"""The ahead-of-time kernels: exact argument checks, a switch to numba's JIT on anything else, the same bits.

The guards are tested on their own with stand-in functions; the built
extension in subprocesses (a process on it must not import numba).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from arakne.systems import aot

from helpers import ROOT  # noqa: E402

F8_2C = ["array", "<f8", 2, "C", True, True]
F8_1C = ["array", "<f8", 1, "C", True, True]
B_1C = ["array", "|b1", 1, "C", True, True]


def _kernel(a, b, scale):
    return "python"


def _made(specs_list):
    calls = []

    def export(k):
        def fn(*args):
            calls.append((k, args))
            return k
        return fn

    exports = [(export(f"export{k}"), specs) for k, specs in enumerate(specs_list)]
    fallback_calls = []

    def fallback(*args):
        fallback_calls.append(args)
        return "fallback"

    guard = aot._guard(_kernel, exports, fallback)
    return guard, calls, fallback_calls


def test_a_guard_calls_the_export_whose_types_match_and_falls_back_on_any_other():
    guard, calls, fell = _made([[F8_2C, B_1C, ["scalar", "<f8"]], [F8_1C, B_1C, ["scalar", "<i8"]]])
    a, b = np.zeros((3, 2)), np.zeros(3, bool)
    assert guard(a, b, 0.5) == "export0"
    assert guard(a, b, np.float64(2.0)) == "export0"  # a numpy float64 is typed float64 too
    assert guard(np.zeros(3), b, 2) == "export1"
    assert guard(a, scale=1.0, b=b) == "export0"  # keywords, as the kernel's own parameters
    bad = [
        (a.astype(np.float32), b, 0.5),  # another dtype
        (np.asfortranarray(np.zeros((3, 2))), b, 0.5),  # F order for a C signature
        (np.zeros((3, 4))[:, ::2], b, 0.5),  # strided
        (a, b.astype(np.int8), 0.5),
        (a, b, 1),  # an int where the signature has a float
        (a, b, True),
        (np.zeros(3), b, 2.0),
        (a.tolist(), b, 0.5),
        (np.zeros((3, 2, 1)), b, 0.5),
    ]
    for args in bad:
        assert guard(*args) == "fallback", args
    ro = np.zeros((3, 2))
    ro.flags.writeable = False
    assert guard(ro, b, 0.5) == "fallback"  # numba types a read-only array apart
    assert len(fell) == len(bad) + 1


def test_a_repeat_call_checks_arrays_by_identity_and_a_new_array_in_full():
    guard, calls, fell = _made([[F8_2C, B_1C, ["scalar", "<f8"]]])
    a, b = np.zeros((3, 2)), np.zeros(3, bool)
    for _ in range(3):
        assert guard(a, b, 0.5) == "export0"
    assert guard(a, b, 7) == "fallback"  # scalars are checked on every call
    assert guard(a.astype(np.float32), b, 0.5) == "fallback"  # another object: checked in full
    assert guard(a, b, 0.5) == "export0"
    assert len(calls) == 4 and len(fell) == 2


def test_tuples_of_arrays_are_checked_element_by_element():
    guard, _, fell = _made([[["unituple", 2, F8_1C], B_1C, ["scalar", "<f8"]]])
    b = np.zeros(3, bool)
    assert guard((np.zeros(2), np.zeros(5)), b, 0.5) == "export0"
    assert guard((np.zeros(2), np.zeros(5, np.float32)), b, 0.5) == "fallback"
    assert guard((np.zeros(2),) * 3, b, 0.5) == "fallback"
    assert guard([np.zeros(2), np.zeros(5)], b, 0.5) == "fallback"


def test_a_parallel_stand_in_hands_over_once_its_batches_took_their_time():
    guard, calls, fell = _made([[F8_2C, B_1C, ["scalar", "<f8"]]])
    a, b = np.zeros((3, 2)), np.zeros(3, bool)
    timed = aot._timed(guard, lambda *args: "fallback", 0.0)
    assert [timed(a, b, 0.5) for _ in range(3)] == ["export0"] + ["fallback"] * 2
    timed = aot._timed(guard, lambda *args: "fallback", 60.0)
    assert [timed(a, b, 0.5) for _ in range(3)] == ["export0"] * 3


def test_an_argument_type_a_guard_cannot_check_leaves_the_signature_out():
    numba = pytest.importorskip("numba")
    from numba.core import types

    assert aot._arg_spec(types.float64[:, ::1]) == F8_2C
    assert aot._arg_spec(types.Array(types.float64, 2, "A", readonly=True)) == ["array", "<f8", 2, "A", False, True]
    assert aot._arg_spec(types.UniTuple(types.float64[::1], 3)) == ["unituple", 3, F8_1C]
    assert aot._arg_spec(types.int64) == ["scalar", "<i8"]
    assert aot._arg_spec(types.boolean) == ["bool"]
    assert aot._arg_spec(types.unicode_type) is None
    assert aot._arg_spec(types.Omitted(1.0)) is None
    assert numba is not None


def _env(**extra):
    env = {k: v for k, v in os.environ.items() if k not in ("ARAKNE_CACHE_DIR", "NUMBA_CACHE_DIR", "ARAKNE_JIT")}
    env.update(extra)
    return env


def _run(code: str, **env):
    out = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], env=_env(**env), capture_output=True,
                         text=True, timeout=900, cwd=ROOT)
    assert out.returncode == 0, out.stderr[-3000:]
    return out.stdout


@pytest.mark.slow
def test_a_small_extension_runs_without_numba_and_a_wrong_array_switches_to_the_jit(tmp_path):
    """Two kernels built ahead of time in a cache of the test's own: called right, numba is never imported;
    called with an array of another dtype, the process switches to numba's JIT and answers the same."""
    cache = str(tmp_path / "cache")
    _run("""
        import numpy as np
        from arakne.systems import jit, aot, arrivals, finite
        arrivals.warmup()
        finite.warmup()
        jit.mark_complete()
        kernels = [(d, o) for f, o, d in jit.compiled_kernels if f.__module__ in
                   ("arakne.systems.arrivals", "arakne.systems.finite")]
        print(aot.build(jit.cache_dir(), kernels))
    """, ARAKNE_CACHE_DIR=cache, ARAKNE_JIT="wait")
    probe = """
        import sys, json
        import numpy as np
        from arakne.systems import jit, aot, arrivals, finite
        S = 4
        def args(pos):
            return (pos, np.zeros((S, 2)), np.ones(S, bool), np.full(S, 0.5), np.ones(S, np.int64),
                    np.zeros(S, np.int64), np.zeros(S, bool), np.zeros(S, bool), np.zeros((S, 2)),
                    np.zeros(S, np.int64))
        pos = np.zeros((S, 3)); pos[1, 0] = 5.0
        a = args(pos)
        n = arrivals.new_arrivals(*a)
        t = finite.first_nonfinite(finite.padded([np.zeros(3), np.array([0.0, np.nan])]))
        out = {"mode": jit.mode(), "numba": "numba" in sys.modules, "n": int(n), "rows": a[-1][:n].tolist(),
               "told": a[7].tolist(), "bad": int(t)}
        b = args(pos.astype(np.float32))
        out["n32"] = int(arrivals.new_arrivals(*b))
        out["rows32"] = b[-1][:out["n32"]].tolist()
        out["after"] = jit.mode()
        out["numba_after"] = "numba" in sys.modules
        out["misses"] = aot.misses()
        print(json.dumps(out))
    """
    got = json.loads(_run(probe, ARAKNE_CACHE_DIR=cache).strip().splitlines()[-1])
    assert got["mode"] == "aot" and got["numba"] is False
    assert got["n"] == 3 and got["rows"] == [0, 2, 3] and got["told"] == [True, False, True, True]
    assert got["bad"] == 1
    assert got["after"] == "compiled" and got["numba_after"] is True
    assert got["n32"] == 3 and got["rows32"] == [0, 2, 3]
    assert len(got["misses"]) == 1 and "new_arrivals" in got["misses"][0] and "float32" in got["misses"][0]


_TRACE = """
    import json, sys
    from arakne.game.level import load_level
    from arakne.game.trace import frame_record
    from arakne.game.world import Simulation
    from arakne.systems import jit, aot
    out = []
    with Simulation(load_level(sys.argv[1])) as sim:
        for _ in range(int(sys.argv[2])):
            sim.step()
            out.append(json.dumps(frame_record(sim)))
    print(json.dumps({"mode": jit.mode(), "numba": "numba" in sys.modules, "misses": aot.misses()}))
    print("\\n".join(out))
"""


@pytest.mark.slow
@pytest.mark.parametrize("level,frames", [("playground", 400), ("maze", 120), ("colony", 60), ("menagerie", 60),
                                          ("tower", 120)])
def test_the_shipped_levels_walk_on_the_extension_without_numba_and_trace_as_the_jit(level, frames):
    """The warm-up's ahead-of-time build covers the shipped levels: a run on it never leaves it, imports
    no numba (on a level without noise terrain) and traces bit for bit as a run on numba's JIT."""
    _run("from arakne.game.warmup import warm_all; warm_all()", ARAKNE_JIT="wait")  # loads; builds if missing

    def trace(mode):
        out = subprocess.run([sys.executable, "-c", textwrap.dedent(_TRACE), level, str(frames)],
                             env=_env(ARAKNE_JIT=mode), capture_output=True, text=True, timeout=900, cwd=ROOT)
        assert out.returncode == 0, out.stderr[-3000:]
        head, *lines = out.stdout.strip().splitlines()
        return json.loads(head), lines

    info, ahead = trace("auto")
    jit_info, jitted = trace("wait")
    assert info["mode"] == "aot" and info["misses"] == [], info
    if level in ("playground", "maze", "tower"):  # no noise terrain (opensimplex imports numba itself)
        assert info["numba"] is False, info
    assert jit_info["mode"] == "compiled"
    assert ahead == jitted


def test_an_extension_built_elsewhere_or_half_built_is_not_loaded(tmp_path):
    """A spec of another Python, platform or CPU (a cache folder shared between machines), of another
    format, or none at all (a build under way): no extension, the JIT serves."""
    folder = tmp_path / aot.FOLDER
    folder.mkdir()
    assert aot.load(tmp_path) is None  # nothing built
    good = {"format": aot.FORMAT, "key": aot._key(), "libraries": [], "kernels": [], "guards": {}}
    (folder / aot.SPEC).write_text(json.dumps(good))
    assert aot.load(tmp_path) is not None  # an empty but valid build loads
    for change in ({"key": aot._key() + " another cpu"}, {"format": aot.FORMAT + 1}, {"libraries": ["missing"]}):
        (folder / aot.SPEC).write_text(json.dumps({**good, **change}))
        assert aot.load(tmp_path) is None, change
    (folder / aot.SPEC).write_text("{not json")
    assert aot.load(tmp_path) is None
