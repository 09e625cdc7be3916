"""Whole-frame cost of climbing spiders: each walks up its own 3 m block, over its edge, onto its top.

Run: python benchmarks/climb_bench.py [--counts 1 10 100]
"""

from __future__ import annotations

import argparse
import math
import time

from arakne.game.level import parse_level
from arakne.game.world import Simulation

SPACING = 7.0
"""Metres between spiders (each has its block 2.5 m ahead)."""


def climb_level(n: int) -> dict:
    """n climbing spiders on a grid, each facing a 3 m block with its target on the top."""
    side = math.ceil(math.sqrt(n))
    size = side * SPACING + 10.0
    spiders, obstacles = [], []
    for i in range(n):
        x = (i % side - (side - 1) / 2) * SPACING
        z = (i // side - (side - 1) / 2) * SPACING - 2.0
        obstacles.append({"shape": "box", "center": [x, 1.5, z + 4.0], "size": [3.0, 3.0, 3.0]})
        spiders.append({"position": [x, z], "heading": 0, "target": [x, z + 4.0], "mover": {"climb": True}})
    return {"format": 1, "name": f"{n} climbing spiders", "terrain": {"kind": "plane", "size": size},
            "obstacles": obstacles, "spiders": spiders}


def measure(n: int, frames: int = 200, warmup: int = 30) -> dict:
    """Frames ``warmup .. warmup + frames``: the spiders reach the wall, climb and wrap onto the top."""
    sim = Simulation(parse_level(climb_level(n)))
    try:
        for _ in range(warmup):
            sim.step()
        t0 = time.perf_counter()
        low = 1.0
        for _ in range(frames):
            sim.step(1 / 60)
            low = min(low, float(sim.crowd.up[:, 1].min()))
        total = time.perf_counter() - t0
    finally:
        sim.close()
    return {"spiders": n, "legs": 8 * n, "ms_per_frame": 1000 * total / frames, "lowest_up_y": low}


def run(counts=(1, 10, 100)) -> list[dict]:
    return [measure(n, frames=200 if n <= 100 else 60) for n in counts]


def format_table(rows: list[dict]) -> str:
    head = f"{'spiders':>7} {'legs':>6} {'ms/frame':>9} {'lowest up.y':>12}"
    lines = [head, "-" * len(head)]
    for r in rows:
        lines.append(f"{r['spiders']:>7} {r['legs']:>6} {r['ms_per_frame']:>9.3f} {r['lowest_up_y']:>12.2f}")
    return "\n".join(lines)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--counts", type=int, nargs="+", default=[1, 10, 100])
    a = ap.parse_args()
    print(format_table(run(tuple(a.counts))))
