"""Whole-frame cost of the headless simulation for crowds of spiders.

Run: python benchmarks/frame_bench.py [--counts 1 10 100 1000]
"""

from __future__ import annotations

import argparse
import math
import time


from arakne.game.constants import DEFAULT_DT  # noqa: E402
from arakne.game.level import parse_level  # noqa: E402
from arakne.game.world import Simulation  # noqa: E402
from arakne.systems.common import bound_to  # noqa: E402


def crowd_level(n: int, terrain: str) -> dict:
    """n spiders of 4 pairs on a grid 3.2 m apart, all walking across the map."""
    side = math.ceil(math.sqrt(n))
    size = max(30.0, side * 3.2 + 16.0)
    spiders = []
    for i in range(n):
        x = -side * 1.6 + 3.2 * (i % side) + 1.6
        z = -side * 1.6 + 3.2 * (i // side) + 1.6
        lim = size / 2 - 1.0
        spiders.append({"position": [x, z], "heading": 0,
                        "target": [x, max(-lim, min(lim, z + size * 0.25))]})
    t = {"kind": terrain, "size": size, "resolution": 256 if terrain == "noise" else 2}
    if terrain == "noise":
        t["noise"] = {"amplitude": 1.2, "octaves": 5}
    return {"format": 1, "name": f"{n} spiders on {terrain}", "terrain": t, "spiders": spiders}


def measure(n: int, terrain: str, frames: int = 200, warmup: int = 30) -> dict:
    sim = Simulation(parse_level(crowd_level(n, terrain)))
    try:
        for _ in range(warmup):
            sim.step()
        stages = {name: 0.0 for name, _ in sim.pipeline.items()}
        with sim.world(), bound_to(sim.pipeline.home):  # as sim.step runs them, timed one by one
            t0 = time.perf_counter()
            for _ in range(frames):
                for name, proc in sim.pipeline.items():
                    s = time.perf_counter()
                    proc.process(DEFAULT_DT)
                    stages[name] += time.perf_counter() - s
            total = time.perf_counter() - t0
        assert sim.crowd.steps.sum() > 0, "the stages did not run"
    finally:
        sim.close()
    ms = 1000 * total / frames
    share = {k: v / total for k, v in stages.items()}
    return {"spiders": n, "legs": 8 * n, "terrain": terrain, "ms_per_frame": ms, "share": share}


def run(counts=(1, 10, 100, 1000), terrains=("plane", "noise")) -> list[dict]:
    rows = []
    for terrain in terrains:
        for n in counts:
            frames = 400 if n <= 10 else (200 if n <= 100 else 60)
            rows.append(measure(n, terrain, frames=frames))
    return rows


def format_table(rows: list[dict]) -> str:
    stages = list(rows[0]["share"]) if rows else []
    head = f"{'terrain':8} {'spiders':>7} {'legs':>6} {'ms/frame':>9}  " + " ".join(f"{s:>9}" for s in stages)
    lines = [head, "-" * len(head)]
    for r in rows:
        lines.append(f"{r['terrain']:8} {r['spiders']:>7} {r['legs']:>6} {r['ms_per_frame']:>9.3f}  "
                     + " ".join(f"{100 * r['share'][s]:>8.1f}%" for s in stages))
    return "\n".join(lines)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--counts", type=int, nargs="+", default=[1, 10, 100, 1000])
    a = ap.parse_args()
    print(format_table(run(tuple(a.counts))))
