"""Whole-frame cost of the headless simulation for crowds of spiders.

Run: python benchmarks/frame_bench.py [--counts 1 10 100 1000]
"""

from __future__ import annotations

import argparse
import time


from arakne.game.constants import DEFAULT_DT  # noqa: E402
from arakne.game.level import parse_level  # noqa: E402
from arakne.game.world import Simulation  # noqa: E402
from arakne.levels.generated import crowd_level, posts_level  # noqa: E402
from arakne.systems.common import bound_to  # noqa: E402


def measure(n: int, terrain: str, frames: int = 200, warmup: int = 30, posts: int = 0) -> dict:
    """ms a frame of n spiders crossing ``terrain`` ("plane" or "noise"; with ``posts``: a plane among them)."""
    level = posts_level(n, posts) if posts else crowd_level(n, terrain)
    sim = Simulation(parse_level(level))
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
    return {"spiders": n, "legs": 8 * n, "terrain": f"{posts} posts" if posts else terrain, "ms_per_frame": ms,
            "share": share}


def frame_cost(n: int = 1000, terrain: str = "noise", frames: int = 40, warmup: int = 10) -> list[dict]:
    """ms/frame with the body level or tilted, the IK clearance pass off or on (issue 9's cost)."""
    from arakne.systems import ik

    rows = []
    real = ik.the_ground
    try:
        for tilt in (0.0, 1.0):
            for clear in (False, True):
                ik.the_ground = real if clear else (lambda: (None, None))
                sim = Simulation(parse_level(crowd_level(n, terrain, tilt)))
                try:
                    for _ in range(warmup):
                        sim.step()
                    t0 = time.perf_counter()
                    for _ in range(frames):
                        sim.step()
                    ms = 1000 * (time.perf_counter() - t0) / frames
                finally:
                    sim.close()
                rows.append({"spiders": n, "terrain": terrain, "tilt": tilt, "clearance": clear,
                             "ms_per_frame": ms})
    finally:
        ik.the_ground = real
    return rows


def format_cost(rows: list[dict]) -> str:
    base = rows[0]["ms_per_frame"]
    lines = [f"{'terrain':8} {'spiders':>7} {'tilt':>5} {'clearance':>9} {'ms/frame':>9} {'vs level, no clearance':>23}"]
    for r in rows:
        lines.append(f"{r['terrain']:8} {r['spiders']:>7} {r['tilt']:>5.1f} {str(r['clearance']):>9} "
                     f"{r['ms_per_frame']:>9.2f} {100 * (r['ms_per_frame'] / base - 1):>+22.1f}%")
    return "\n".join(lines)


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
    ap.add_argument("--cost", action="store_true", help="only the tilt / leg-clearance cost at 1000 spiders")
    ap.add_argument("--posts", type=int, default=0, help="only the spiders crossing a plane among this many posts")
    a = ap.parse_args()
    if a.cost:
        print(format_cost(frame_cost()))
    elif a.posts:
        print(format_table([measure(n, "plane", frames=100, posts=a.posts) for n in a.counts]))
    else:
        print(format_table(run(tuple(a.counts))))
