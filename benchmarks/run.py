"""Arakne benchmarks: one command, one table.

    python benchmarks/run.py [--quick]

FABRIK against ikpy and pyfabrik, whole-frame cost of crowds on a plane and
on hills (with each stage's share), ground kernels, and start-up time.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys


GOALS = [
    ("100 spiders (800 legs) on a plane", "ms", 5.0, "<="),
    ("1000 spiders on a plane", "ms", 16.7, "<="),
    ("100 spiders / 1 spider", "x", 10.0, "<="),
    ("FABRIK solves/s at 10 000 chains", "/s", 2e6, ">="),
    ("FABRIK speed-up over ikpy at 10 000 chains", "x", 3000.0, ">="),
    ("terrain regeneration 256x256, 5 octaves", "ms", 10.0, "<="),
    ("down-rays/s, heightfield + 50 obstacles", "/s", 1e7, ">="),
    ("arakne sim first frame, warm", "s", 1.5, "<="),
]


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, {platform.system()}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="fewer sizes and repeats")
    a = ap.parse_args(argv)

    from arakne.benchmarks import climb_bench, fabrik_bench, frame_bench, ground_bench, render_bench, startup_bench

    print(f"machine: {machine()}\n")
    counts = (8, 1000, 10000) if a.quick else (8, 1000, 10000, 100000)
    print("FABRIK chain-solves per second (3 bones, tolerance 1e-3, <= 10 iterations)", flush=True)
    fab = fabrik_bench.run(counts=counts)
    print(fabrik_bench.format_table(fab), "\n", flush=True)

    print("Whole frame, headless, 4 pairs a spider (share of each stage)", flush=True)
    frames = frame_bench.run(counts=(1, 10, 100) if a.quick else (1, 10, 100, 1000))
    print(frame_bench.format_table(frames), "\n", flush=True)

    print("Body tilt and leg clearance, 1000 spiders on hills", flush=True)
    print(frame_bench.format_cost(frame_bench.frame_cost(frames=20 if a.quick else 40)), "\n", flush=True)

    print("Climbing: each spider walks up a 3 m block, over its edge, onto its top (frames 30-230)",
          flush=True)
    climbs = climb_bench.run(counts=(1, 100) if a.quick else (1, 10, 100))
    print(climb_bench.format_table(climbs), "\n", flush=True)

    print("Ground kernels", flush=True)
    ground = ground_bench.run(repeats=5 if a.quick else 15)
    for r in ground:
        print(f"  {r['name']:60} {r['value']:>14,.3f} {r['unit']}")
    print(flush=True)

    print("Start-up", flush=True)
    start = startup_bench.run(repeats=2 if a.quick else 3)
    for r in start:
        print(f"  {r['name']:60} {r['value']:>8.2f} {r['unit']}")
    print()

    print("Play loop (1280x720, offscreen, uncapped)", flush=True)
    try:
        for r in render_bench.run(frames=150 if a.quick else 300):
            if "error" in r:
                print(f"  {r['level']:12} not measured: {r['error']}")
            else:
                print(f"  {r['level']:12} {r['fps']:8.1f} fps  {r['ms_per_frame']:7.2f} ms/frame  {r['renderer']}")
    except Exception as exc:  # noqa: BLE001 - no GL here is not a benchmark failure
        print(f"  not measured: {exc}")
    print()

    def frame_ms(n, terrain="plane"):
        return next((r["ms_per_frame"] for r in frames if r["spiders"] == n and r["terrain"] == terrain), None)

    fab10k = next((r for r in fab if r.get("count") == 10000), None)
    regen = next((r["value"] for r in ground if "regen" in r["name"]), None)
    rays = next((r["value"] for r in ground if r["name"].startswith("cast_down 1M")), None)
    got = [frame_ms(100), frame_ms(1000),
           (frame_ms(100) / frame_ms(1)) if frame_ms(100) and frame_ms(1) else None,
           fab10k and fab10k.get("arakne_per_s"), fab10k and fab10k.get("ratio_ikpy"),
           regen, rays, start[1]["value"]]
    print("Goals")
    for (name, unit, goal, op), value in zip(GOALS, got):
        if value is None:
            print(f"  {name:48} not measured")
            continue
        ok = value <= goal if op == "<=" else value >= goal
        print(f"  {name:48} {value:>14,.2f} {unit:3} goal {op} {goal:,.4g}  {'met' if ok else 'MISSED'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
