"""What the game's API calls cost at a crowd's size: spawn, despawn, set_obstacles, set_heights.

    python -m arakne.benchmarks.api_bench [N]

Each is timed between steps of a running simulation of N spiders (default
1 000) on noise, beside the cost of one frame there; medians of several calls.
"""

from __future__ import annotations

import statistics
import sys
import time

import numpy as np

from arakne.benchmarks.frame_bench import crowd_level


def measure(n: int = 1000, repeats: int = 9, warmup: int = 10) -> dict:
    """Median ms of one frame, one spawn, one despawn, one set_obstacles, one set_heights at ``n`` spiders."""
    from arakne.game.level import parse_level
    from arakne.game.world import Simulation

    level = crowd_level(n, "noise")
    level["obstacles"] = [{"shape": "box", "center": [0, 0.5, 30], "size": [2, 1, 2]}]
    sim = Simulation(parse_level(level))
    try:
        for _ in range(warmup):
            sim.step()
        size = float(sim.terrain.size)
        half = size / 2 - 2
        rng = np.random.default_rng(0)
        out = {"frame": [], "spawn": [], "despawn": [], "set_obstacles": [], "set_heights": []}
        heights = sim.terrain.heights
        for i in range(repeats):
            t = time.perf_counter()
            sim.step()
            out["frame"].append(time.perf_counter() - t)
            x, z = rng.uniform(-half, half, 2)
            t = time.perf_counter()
            sid = sim.spawn({"position": [float(x), float(z)]})
            out["spawn"].append(time.perf_counter() - t)
            sim.step()
            t = time.perf_counter()
            sim.despawn(sim.ids[len(sim.ids) // 2] if i % 2 else sid)
            out["despawn"].append(time.perf_counter() - t)
            t = time.perf_counter()
            sim.set_obstacles([{"shape": "box", "center": [0, 0.5 + 0.01 * i, 30], "size": [2, 1, 2]}])
            out["set_obstacles"].append(time.perf_counter() - t)
            grid = heights - 0.001 * (i + 1)
            t = time.perf_counter()
            sim.set_heights(grid)
            out["set_heights"].append(time.perf_counter() - t)
            sim.step()
    finally:
        sim.close()
    return {"spiders": n, **{k: 1000 * statistics.median(v) for k, v in out.items()}}


def format_row(r: dict) -> str:
    return (f"  {r['spiders']} spiders: frame {r['frame']:.2f} ms; spawn {r['spawn']:.2f} ms, "
            f"despawn {r['despawn']:.2f} ms, set_obstacles {r['set_obstacles']:.2f} ms, "
            f"set_heights {r['set_heights']:.2f} ms")


if __name__ == "__main__":
    print(format_row(measure(int(sys.argv[1]) if len(sys.argv) > 1 else 1000)))
