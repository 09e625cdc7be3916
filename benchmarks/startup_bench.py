"""Start-up and small crowds: how long a new user and a game with a few spiders wait.

    python -m arakne.benchmarks.startup_bench [--before CHECKOUT] [--repeats N] [--no-cold]

Every figure is taken in a fresh process of the build measured, so one build's
modules and caches never help the other's:

- cold start: ``arakne sim playground --frames 60 --json`` with ``NUMBA_CACHE_DIR``
  pointing at an empty folder, so every kernel that run needs is compiled;
- warm import: ``import arakne`` and the modules a game needs (Simulation, levels);
- warm first step: that import, ``Simulation(playground)`` and its first step, in one process;
- ``arakne sim playground --frames 600``: the command's wall time;
- a frame of 1, 3, 10 and 100 spiders walking on a plane, and of the playground's one
  spider: the mean wall time of ``Simulation.step`` after 30 frames of warm-up.

With ``before`` (a checkout of an earlier build with its own venv in ``.venv``)
each measurement is taken for both builds side by side, alternating this build
and the one before (A B A B ...), and each figure is the median of its runs.
:func:`run` keeps the two rows of the whole table (first frame of ``arakne sim``
cold and warm, this build only).
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import statistics
import subprocess
import sys
import tempfile
import time

CROWDS = (1, 3, 10, 100)
#: frames timed for a crowd of n spiders (after WARMUP frames)
FRAMES = {1: 600, 3: 600, 10: 400, 100: 200}
WARMUP = 30
PYCACHE = os.path.join(tempfile.gettempdir(), "arakne-startup-bench-pycache")
"""Where the measured processes keep their bytecode (``PYTHONPYCACHEPREFIX``): warm means that too,
also where the environment says ``PYTHONDONTWRITEBYTECODE``."""
COLD = "cold start: arakne sim playground --frames 60 --json, empty numba cache"
#: row name -> the goal of issue 23 (seconds or ms, at most)
GOALS = {"warm first step (import + Simulation(playground) + step)": 0.5,
         "arakne sim playground --frames 600, wall": 1.0,
         "frame, 1 spider on a plane": 0.25, "frame, 10 spiders on a plane": 0.35,
         "frame, 100 spiders on a plane": 1.2, "frame, the playground's one spider": 0.4, COLD: 30.0}

_FIRST_STEP = """
import json, sys, time
t0 = time.perf_counter()
import arakne
from arakne.game.level import load_level, parse_level
from arakne.game.world import Simulation
t1 = time.perf_counter()
sim = Simulation(load_level("playground"))
t2 = time.perf_counter()
sim.step()
t3 = time.perf_counter()
sim.close()
print(json.dumps({"import": t1 - t0, "simulation": t2 - t1, "first_step": t3 - t2, "total": t3 - t0}))
"""

_FRAME = """
import json, sys, time
from arakne.game.level import load_level, parse_level
from arakne.game.world import Simulation
arg, frames, warmup = json.loads(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
sim = Simulation(load_level(arg) if isinstance(arg, str) else parse_level(arg))
for _ in range(warmup):
    sim.step()
t = time.perf_counter()
for _ in range(frames):
    sim.step()
ms = 1000 * (time.perf_counter() - t) / frames
sim.close()
print(json.dumps({"ms_per_frame": ms}))
"""


class Build:
    """A build to measure: its Python (a venv with arakne installed from the checkout) and a label."""

    def __init__(self, python: str, label: str, root: str | None = None):
        self.python, self.label, self.root = python, label, root

    @classmethod
    def this(cls) -> "Build":
        root = pathlib.Path(__file__).resolve().parents[1]
        return cls(sys.executable, commit_of(root) or "this build", str(root))

    @classmethod
    def checkout(cls, path: str) -> "Build":
        """The build of checkout ``path``, run by ``path/.venv/bin/python``."""
        python = pathlib.Path(path, ".venv", "bin", "python")
        if not python.exists():
            raise FileNotFoundError(f"{path} has no .venv/bin/python (a checkout with its own venv)")
        return cls(str(python), commit_of(pathlib.Path(path)) or pathlib.Path(path).name, str(path))

    def env(self, **extra) -> dict:
        env = {k: v for k, v in os.environ.items()
               if k not in ("PYTHONPATH", "NUMBA_CACHE_DIR", "ARAKNE_CACHE_DIR", "ARAKNE_JIT",
                            "PYTHONDONTWRITEBYTECODE")}
        # warm figures are of a user's second run: the kernels cached (:meth:`prepare`, the default
        # ARAKNE_JIT), and compiled bytecode (written under PYCACHE, not in the checkouts)
        return {**env, "ARAKNE_NO_ENTRY_POINT_MODS": "1", "SDL_VIDEODRIVER": "offscreen",
                "PYTHONPYCACHEPREFIX": PYCACHE, **extra}

    def prepare(self) -> None:
        """Compile and cache the build's kernels as its first run leaves them (its warm-up, in the process)."""
        self.run(["-m", "arakne.game.warmup"], ARAKNE_JIT="wait")

    def run(self, args: list[str], **env) -> tuple[float, str]:
        """Run ``python ARGS`` in a scratch folder: (wall seconds, stdout)."""
        with tempfile.TemporaryDirectory() as cwd:
            t = time.perf_counter()
            r = subprocess.run([self.python, *args], env=self.env(**env), cwd=cwd, capture_output=True, text=True)
            wall = time.perf_counter() - t
        if r.returncode != 0:
            raise RuntimeError(f"{self.label}: {' '.join(args[:3])} failed ({r.returncode}): {r.stderr[-400:]}")
        return wall, r.stdout


def commit_of(root: pathlib.Path) -> str | None:
    """The short commit of a git checkout, or None."""
    try:
        r = subprocess.run(["git", "-C", str(root), "rev-parse", "--short", "HEAD"], capture_output=True, text=True)
    except OSError:
        return None
    return r.stdout.strip() if r.returncode == 0 and r.stdout.strip() else None


def _sim(build: Build, frames: int, *more: str, **env) -> float:
    return build.run(["-m", "arakne.game", "sim", "playground", "--frames", str(frames), *more], **env)[0]


def cold_first_frame(build: Build, frames: int = 1, *more: str) -> float:
    """Seconds of ``arakne sim playground --frames FRAMES`` on an empty numba cache, as a new user runs it.

    A build that walks on the kernels as Python while it compiles them in a
    process behind (``ARAKNE_JIT`` unset) leaves that compiler running: it is
    ended here, so it does not load the machine for the next figures.
    """
    with tempfile.TemporaryDirectory() as cache:
        try:
            return _sim(build, frames, *more, NUMBA_CACHE_DIR=cache, ARAKNE_JIT="auto")
        finally:
            from arakne.game.warmup import end_compilers

            end_compilers(cache)


def first_step(build: Build) -> dict:
    """Seconds to import, build the playground's Simulation and take its first step, in one process."""
    return json.loads(build.run(["-c", _FIRST_STEP])[1])


def frame_ms(build: Build, level, frames: int, warmup: int = WARMUP) -> float:
    """ms a frame of ``level`` (a level dict, or a shipped level's name) in a process of ``build``."""
    out = build.run(["-c", _FRAME, json.dumps(level), str(frames), str(warmup)])[1]
    return json.loads(out)["ms_per_frame"]


def measurements(quick: bool = False):
    """(row names, unit, function of a build giving one value a row) for the section but its cold row."""
    from arakne.levels.generated import crowd_level

    def startup(b):
        t = first_step(b)
        return [t["import"], t["total"]]

    rows = [(["warm import (arakne, Simulation, levels)",
              "warm first step (import + Simulation(playground) + step)"], "s", startup),
            (["arakne sim playground --frames 600, wall"], "s", lambda b: [_sim(b, 600)])]
    for n in CROWDS:
        level = crowd_level(n, "plane")
        frames = FRAMES[n] // (2 if quick else 1)
        rows.append(([f"frame, {n} spider{'s' if n > 1 else ''} on a plane"], "ms",
                     lambda b, level=level, frames=frames: [frame_ms(b, level, frames)]))
    rows.append((["frame, the playground's one spider"], "ms", lambda b: [frame_ms(b, "playground", 600)]))
    return rows


def compare(before: str | None = None, repeats: int = 2, cold: bool = True, quick: bool = False,
            log=None) -> dict:
    """The start-up and small-crowd section: this build beside ``before`` (a checkout), A B A B.

    Returns ``{"builds": [labels], "rows": [{"name", "unit", "values": [this, before]}]}``
    (``values`` has one entry without ``before``).
    """
    builds = [Build.this()] + ([Build.checkout(before)] if before else [])
    rows = []
    for b in builds:  # every kernel compiled and cached before the warm figures (and built ahead of time,
        b.prepare()  # where the build does), and the bytecode of every module a warm figure imports
        _sim(b, 1)

    def measure(names, unit, fn, times):
        runs = [[] for _ in builds]
        for _ in range(times):
            for i, b in enumerate(builds):  # alternate: A B A B
                runs[i].append(fn(b))
        for k, name in enumerate(names):
            row = {"name": name, "unit": unit, "values": [statistics.median(r[k] for r in runs[i])
                                                          for i in range(len(builds))]}
            rows.append(row)
            if log:
                print("  " + format_row(row), file=log, flush=True)

    for names, unit, fn in measurements(quick):
        measure(names, unit, fn, repeats)
    if cold:  # last: it takes minutes and loads the machine for the measurements after it
        measure([COLD], "s", lambda b: [cold_first_frame(b, 60, "--json")], 1)
    return {"builds": [b.label for b in builds], "rows": rows}


def format_row(row: dict) -> str:
    vals = row["values"]
    text = f"{row['name']:60} " + "  ".join(f"{v:>9.3f} {row['unit']:2}" for v in vals)
    if len(vals) == 2 and vals[1]:
        text += f"   {vals[0] / vals[1]:.2f} x the build before"
    return text


def markdown(section: dict) -> str:
    """The section as a markdown table, one column a build (and their ratio)."""
    builds = section["builds"]
    head = "| measure | goal | this build (" + builds[0] + ")" + "".join(
        f" | the build before ({b})" for b in builds[1:]) + (" | this / before |" if len(builds) > 1 else " |")
    lines = [head, "|---" * (len(builds) + 2 + (len(builds) > 1)) + "|"]

    def fig(v, unit):
        return f"{v:,.0f} {unit}" if v >= 100 else f"{v:.3f} {unit}" if v < 1 else f"{v:.2f} {unit}"

    for r in section["rows"]:
        goal = GOALS.get(r["name"])
        cells = [fig(v, r["unit"]) for v in r["values"]]
        ratio = [f"{r['values'][0] / r['values'][1]:.2f} x"] if len(cells) > 1 and r["values"][1] else []
        lines.append("| " + " | ".join([r["name"], "" if goal is None else f"≤ {fig(goal, r['unit'])}",
                                         *cells, *ratio]) + " |")
    return "\n".join(lines)


def run(repeats: int = 3, cold: bool = True) -> list[dict]:
    """The whole table's start-up rows: ``arakne sim`` to its first frame, cold and warm (this build)."""
    build = Build.this()
    rows = []
    if cold:
        times = [cold_first_frame(build) for _ in range(max(1, repeats // 2))]
        rows.append({"name": "arakne sim first frame, cold (empty numba cache)", "value": statistics.median(times),
                     "unit": "s"})
    build.prepare()  # make sure the normal cache is filled
    _sim(build, 1)
    warm = [_sim(build, 1) for _ in range(repeats)]
    return rows + [{"name": "arakne sim first frame, warm", "value": statistics.median(warm), "unit": "s"}]


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--before", metavar="CHECKOUT", help="a checkout of the build before, with its own .venv")
    ap.add_argument("--repeats", type=int, default=2, help="runs of each build per row (default 2)")
    ap.add_argument("--no-cold", action="store_true", help="leave out the cold first frame (minutes)")
    a = ap.parse_args()
    section = compare(a.before, a.repeats, cold=not a.no_cold, log=sys.stdout)
    print()
    print(markdown(section))
