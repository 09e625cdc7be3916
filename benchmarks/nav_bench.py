"""Navigation benchmark: walkable-map build and rebuild, plan time, avoidance cost.

Run: ``python -m arakne.benchmarks.nav_bench [--quick]``.  ``run()`` returns rows
as dicts.  The map is built at once (the first map of a level) and over frames
(a rebuild: ``NavGridBuild.step`` with ``WORK_PER_FRAME``), reporting the
frames it takes and the worst and median time one frame spends on it.  Plans go between seeded random pairs of walkable cells of walled
levels of 40 m and 100 m; the search is pyastar2d (what the planner uses),
measured beside a numba binary-heap A* with octile costs on the same maps.
Avoidance is the steering stage's ``keep_clear`` for 1 000 spiders walking
through each other, and the whole frame of 1 000 spiders with ``avoid`` on
and off.
"""

from __future__ import annotations

import argparse
import heapq
import math
import statistics
import time

import numpy as np
import pyastar2d
from numba import njit

from arakne.levels.generated import walled
from arakne.systems.navgrid import WORK_PER_FRAME, NavGridBuild, build_navgrid
from arakne.systems.pathplan import plan

HALF = np.array([0.5, 0.15, 0.7])


@njit(cache=True)
def numba_astar(w, sr, sc, gr, gc):
    """Reference A*: 8 neighbours, octile costs (mean of the two cells' weights), heapq."""
    n0, n1 = w.shape
    g = np.full(n0 * n1, np.inf)
    closed = np.zeros(n0 * n1, np.bool_)
    s, goal = sr * n1 + sc, gr * n1 + gc
    g[s] = 0.0
    h = [(0.0, s)]
    found = False
    while len(h):
        _, u = heapq.heappop(h)
        if closed[u]:
            continue
        if u == goal:
            found = True
            break
        closed[u] = True
        ur, uc = u // n1, u % n1
        for dr in range(-1, 2):
            for dc in range(-1, 2):
                r, c = ur + dr, uc + dc
                if (dr == 0 and dc == 0) or r < 0 or r >= n0 or c < 0 or c >= n1:
                    continue
                v = r * n1 + c
                if closed[v] or not np.isfinite(w[r, c]):
                    continue
                step = 0.5 * (w[r, c] + w[ur, uc]) * (1.4142135 if dr and dc else 1.0)
                if g[u] + step < g[v]:
                    g[v] = g[u] + step
                    a, b = abs(r - gr), abs(c - gc)
                    heapq.heappush(h, (g[v] + 0.41421356 * min(a, b) + max(a, b), v))
    return found


def _pairs(grid, count, seed=7):
    rng = np.random.default_rng(seed)
    lab = grid.label
    biggest = np.argmax(np.bincount(lab.ravel())[1:]) + 1
    cells = np.argwhere(lab == biggest)
    pick = cells[rng.integers(0, len(cells), (count, 2))]
    far = np.hypot(*(pick[:, 0] - pick[:, 1]).T) * grid.cell > 0.5 * grid.n * grid.cell
    return pick[far]


def plan_rows(size: float, count: int) -> list[dict]:
    ob = walled(size)
    heights = np.zeros((2, 2))
    build_navgrid(heights, 8.0, ob, HALF, 0.6, 1.0, 2.3, 1.8)  # warm the kernels
    builds = []
    for _ in range(3):
        t = time.perf_counter()
        grid = build_navgrid(heights, size, ob, HALF, 0.6, 1.0, 2.3, 1.8)
        builds.append(time.perf_counter() - t)
    build = min(builds)  # best of 3: a shared machine's time slices are 20 ms
    frames = []
    for _ in range(5):
        rebuild, ts = NavGridBuild(heights, size, ob, HALF, 0.6, 1.0, 2.3, 1.8), []
        while not rebuild.done:
            t = time.perf_counter()
            rebuild.step(WORK_PER_FRAME)
            ts.append(time.perf_counter() - t)
        frames.append(ts)
    per_frame = [min(f[k] for f in frames) for k in range(len(frames[0]))]  # best of 5, frame by frame
    pairs = _pairs(grid, count)
    numba_astar(grid.weights, 0, 0, 0, 0)
    plan(grid, grid.centre(pairs[0][0]), grid.centre(pairs[0][1]), 0.3)  # warm (numba cache)
    times = {"plan": [], "pyastar2d": [], "numba": []}
    for a, b in pairs:
        sa, sb = grid.centre(a), grid.centre(b)
        t = time.perf_counter()
        plan(grid, sa, sb, 0.3)
        times["plan"].append(time.perf_counter() - t)
        t = time.perf_counter()
        pyastar2d.astar_path(grid.weights, tuple(a), tuple(b), allow_diagonal=True)
        times["pyastar2d"].append(time.perf_counter() - t)
        t = time.perf_counter()
        numba_astar(grid.weights, a[0], a[1], b[0], b[1])
        times["numba"].append(time.perf_counter() - t)
    ms = {k: 1e3 * statistics.median(v) for k, v in times.items()}
    worst = 1e3 * max(times["plan"])
    return [{"name": f"walkable map {size:.0f} m ({grid.n}x{grid.n} cells of {grid.cell:.2f} m), at once",
             "value": build * 1e3, "unit": "ms"},
            {"name": f"  rebuild over frames {size:.0f} m: frames until ready", "value": len(per_frame),
             "unit": "frames"},
            {"name": f"  rebuild {size:.0f} m: worst frame (median {1e3 * statistics.median(per_frame):.1f} ms)",
             "value": 1e3 * max(per_frame), "unit": "ms"},
            {"name": f"plan {size:.0f} m, across the level (median of {len(pairs)}; worst {worst:.1f} ms)",
             "value": ms["plan"], "unit": "ms"},
            {"name": f"  search only: pyastar2d {size:.0f} m", "value": ms["pyastar2d"], "unit": "ms"},
            {"name": f"  search only: numba heap A* {size:.0f} m", "value": ms["numba"], "unit": "ms"}]


def crossing_level(n: int, avoid: bool) -> dict:
    """n spiders in two facing blocks that walk through each other."""
    side = math.ceil(math.sqrt(n / 2))
    size = side * 3.2 * 2 + 40.0
    spiders = []
    for i in range(n):
        block, k = divmod(i, n // 2 + n % 2)
        x = -side * 1.6 + 3.2 * (k % side)
        z = 4.0 + 3.2 * (k // side)
        z, tz, heading = (-z, z + 6.0, 0) if block == 0 else (z, -z - 6.0, 180)
        spiders.append({"position": [x + 1.6 * block, z], "heading": heading,
                        "target": [x + 1.6 * block, tz], "legs": {"pairs": 2},
                        "mover": {"avoid": avoid}})
    return {"format": 1, "name": f"{n} crossing", "terrain": {"kind": "plane", "size": size},
            "spiders": spiders}


def avoid_rows(n: int = 1000, frames: int = 60) -> list[dict]:
    from arakne.game.level import parse_level
    from arakne.game.world import Simulation
    from arakne.systems.avoid import keep_clear

    out = {}
    for avoid in (True, False):
        sim = Simulation(parse_level(crossing_level(n, avoid)))
        try:
            for _ in range(20):
                sim.step()
            t = time.perf_counter()
            for _ in range(frames):
                sim.step()
            out[avoid] = (time.perf_counter() - t) / frames * 1e3
            if avoid:
                c = sim.crowd
                want = c.pos[:, [0, 2]] + c.forward[:, [0, 2]] * 0.03
                keep_clear(c, want, 1 / 60)
                ts = []
                for _ in range(20):
                    t = time.perf_counter()
                    keep_clear(c, want, 1 / 60)
                    ts.append(time.perf_counter() - t)
                kernel = min(ts) * 1e3  # best of 20: a shared machine's time slices are 20 ms
        finally:
            sim.close()
    return [{"name": f"avoidance kernels, {n} spiders (keep_clear, best of 20)", "value": kernel,
             "unit": "ms"},
            {"name": f"whole frame, {n} spiders (2 pairs), avoid on", "value": out[True], "unit": "ms"},
            {"name": f"whole frame, {n} spiders (2 pairs), avoid off", "value": out[False], "unit": "ms"}]


def run(quick: bool = False) -> list[dict]:
    rows = []
    for size in (40.0, 100.0):
        rows += plan_rows(size, 12 if quick else 40)
    rows += avoid_rows(1000, 30 if quick else 60)
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args(argv)
    for r in run(a.quick):
        print(f"  {r['name']:64} {r['value']:>10.2f} {r['unit']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
