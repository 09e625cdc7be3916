"""Cost of the ``gait`` stage alone for a crowd (the rhythm, the choice of steps, the swings).

Run: python benchmarks/gait_bench.py [--spiders 1000] [--terrain plane|noise] [--frames 60] [--no-rhythm]

Every stage runs as in a frame; only ``gait`` is timed (ms a frame, wall clock and the process's
CPU time, the median of blocks of 10 frames; the CPU time is the steadier on a shared machine).
Every spider steps on the rhythm (``gait.rhythm: true``, the default); ``--no-rhythm`` gives them the
first version's gait, so the cost of the rhythm is seen in one checkout: alternate runs with and
without it.
"""

from __future__ import annotations

import argparse
import statistics
import time

from arakne.game.constants import DEFAULT_DT
from arakne.game.level import parse_level
from arakne.game.world import Simulation
from arakne.levels.generated import crowd_level
from arakne.systems.common import bound_to


def gait_ms(n: int = 1000, terrain: str = "plane", frames: int = 60, warmup: int = 20, block: int = 10,
            rhythm: bool = True) -> dict:
    """ms a frame of the gait stage for ``n`` spiders crossing ``terrain`` (median over blocks of frames);
    every spider with ``gait.rhythm`` set to ``rhythm``."""
    level = crowd_level(n, terrain)
    for spider in level["spiders"]:
        spider["gait"] = {"rhythm": rhythm}
    sim = Simulation(parse_level(level))
    try:
        for _ in range(warmup):
            sim.step()
        times, cpu_times, spent, cpu, whole = [], [], 0.0, 0.0, 0.0
        with sim.world(), bound_to(sim.pipeline.home):
            for f in range(frames):
                t0 = time.perf_counter()
                for name, proc in sim.pipeline.items():
                    s, c = time.perf_counter(), time.process_time()
                    proc.process(DEFAULT_DT)
                    if name == "gait":
                        spent += time.perf_counter() - s
                        cpu += time.process_time() - c
                whole += time.perf_counter() - t0
                if (f + 1) % block == 0:
                    times.append(1000 * spent / block)
                    cpu_times.append(1000 * cpu / block)
                    spent = cpu = 0.0
    finally:
        sim.close()
    return {"spiders": n, "terrain": terrain, "rhythm": rhythm, "gait_ms": statistics.median(times),
            "gait_cpu_ms": statistics.median(cpu_times), "frame_ms": 1000 * whole / frames}


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--spiders", type=int, default=1000)
    ap.add_argument("--terrain", default="plane")
    ap.add_argument("--frames", type=int, default=60)
    ap.add_argument("--no-rhythm", action="store_true", help="every spider with gait.rhythm false")
    a = ap.parse_args()
    r = gait_ms(a.spiders, a.terrain, a.frames, rhythm=not a.no_rhythm)
    print(f"{r['terrain']} {r['spiders']} spiders{'' if r['rhythm'] else ' (no rhythm)'}: gait {r['gait_ms']:.3f} ms a frame, {r['gait_cpu_ms']:.3f} ms of CPU "
          f"(whole frame {r['frame_ms']:.2f} ms)")
