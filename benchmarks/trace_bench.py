"""Trace cost: a frame with ``--trace`` against the same frame without, at 100 spiders.

Run: python benchmarks/trace_bench.py [--spiders 100]

Measured as ``arakne sim`` does it: the simulation step and the trace line
(encode + one unbuffered write to a file) are timed apart, frame by frame,
and the medians compared.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time

from arakne.levels.generated import crowd_level
from arakne.game.level import parse_level
from arakne.game.trace import TraceWriter
from arakne.game.world import Simulation


def legacy_line(sim) -> bytes:
    """The trace line as it was first encoded (json.dumps of per-spider lists): the baseline."""
    import json

    import numpy as np

    c = sim.crowd

    def r(a):
        return np.round(np.asarray(a, dtype=np.float64), 6).tolist()

    spiders = []
    for s in range(c.n_spiders):
        rows = slice(int(c.leg_start[s]), int(c.leg_start[s] + c.leg_count[s]))
        nb = c.nbones[rows]
        spiders.append({"body": r(c.pos[s]), "yaw": round(float(c.yaw[s]), 6), "up": r(c.up[s]),
                        "forward": r(c.forward[s]), "blocked": bool(c.blocked[s]), "target": r(c.target[s]),
                        "handles": r(c.handle[rows]), "stepping": c.stepping[rows].tolist(),
                        "joints": [r(j[: int(k) + 1]) for j, k in zip(c.joints[rows], nb)],
                        "targets": r(c.target_pos[rows])})
    rec = {"frame": sim.frame, "t": round(sim.t, 6), "spiders": spiders}
    return (json.dumps(rec, separators=(",", ":")) + "\n").encode()


def measure(n: int = 100, frames: int = 200, warmup: int = 30, terrain: str = "noise") -> dict:
    sim = Simulation(parse_level(crowd_level(n, terrain)))
    fd, path = tempfile.mkstemp(suffix=".jsonl")
    os.close(fd)
    try:
        with open(path, "wb", buffering=0) as f:
            writer = TraceWriter(f)
            for _ in range(warmup):
                sim.step()
                writer.write(sim)
            step, trace, legacy = [], [], []
            clock = time.perf_counter
            for _ in range(frames):
                t0 = clock()
                sim.step()
                t1 = clock()
                writer.write(sim)
                t2 = clock()
                if len(legacy) < 40:  # the old encoder, for the figure beside
                    legacy_line(sim)
                    legacy.append(clock() - t2)
                step.append(t1 - t0)
                trace.append(t2 - t1)
        size = os.path.getsize(path)
    finally:
        sim.close()
        os.unlink(path)
    sim_ms = 1000 * statistics.median(step)
    trace_ms = 1000 * statistics.median(trace)
    legacy_ms = 1000 * statistics.median(legacy)
    return {"spiders": n, "terrain": terrain, "sim_ms": sim_ms, "trace_ms": trace_ms,
            "ratio": (sim_ms + trace_ms) / sim_ms, "legacy_trace_ms": legacy_ms,
            "legacy_ratio": (sim_ms + legacy_ms) / sim_ms, "bytes_per_frame": size / (frames + warmup)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spiders", type=int, default=100)
    ap.add_argument("--frames", type=int, default=200)
    a = ap.parse_args(argv)
    r = measure(a.spiders, a.frames)
    print(f"{r['spiders']} spiders on {r['terrain']}: step {r['sim_ms']:.3f} ms, trace line "
          f"{r['trace_ms']:.3f} ms ({r['bytes_per_frame'] / 1024:.0f} KiB), traced / untraced "
          f"{r['ratio']:.2f} x (json.dumps of lists: {r['legacy_trace_ms']:.3f} ms, {r['legacy_ratio']:.2f} x)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
