"""Arakne benchmarks: one command, one table.

    python benchmarks/run.py [--quick] [--markdown FILE] [--before CHECKOUT]

FABRIK against ikpy and pyfabrik, whole-frame cost of crowds on a plane and
on hills (with each stage's share) up to 10 000 spiders, the trace's cost,
ground kernels, start-up and small crowds (beside the build before, with
``--before``), and the play loop's frame rate (1 spider to the 1 000-spider
swarm), then the goals, each beside its earlier figure.  ``--markdown FILE``
writes the same figures as a page (docs/benchmarks.md) with one dated column.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time


#: (name, unit, goal, comparison, figure before or None).  The "before" figures are the
#: README table's of 19 Dec 2026 (this machine, 2 cores, that evening about 2.2 x slower
#: than on 14 Dec); the trace row's before figure is measured in the same run (the old encoder).
GOALS = [
    ("100 spiders (800 legs) on a plane", "ms", 5.0, "<=", 3.65),
    ("1000 spiders on a plane", "ms", 16.7, "<=", 13.9),
    ("10 000 spiders on a plane", "ms", 16.7, "<=", 94.4),
    ("1000 -> 10 000 spiders cost", "x", 10.0, "<=", 6.1),
    ("100 spiders / 1 spider", "x", 10.0, "<=", 2.28),
    ("traced / untraced frame, 100 spiders", "x", 2.0, "<=", None),
    ("play loop, colony (12 spiders)", "fps", 60.0, ">=", 19.0),
    ("play loop, 100 spiders", "fps", 30.0, ">=", 8.9),
    ("play loop, swarm (1000 spiders)", "fps", 10.0, ">=", 8.4),
    ("FABRIK solves/s at 10 000 chains", "/s", 2e6, ">=", 2.8e6),
    ("FABRIK speed-up over ikpy at 10 000 chains", "x", 3000.0, ">=", 1.08e5),
    ("terrain regeneration 256x256, 5 octaves", "ms", 10.0, "<=", 16.5),
    ("down-rays/s, heightfield + 50 obstacles", "/s", 1e7, ">=", 7.3e6),
    ("arakne sim first frame, warm", "s", 1.5, "<=", 2.80),
    ("plan across a walled 40 m level (median)", "ms", 5.0, "<=", 2.87),
    ("avoidance kernels at 1000 spiders", "ms", 2.0, "<=", 1.61),
]
RENDER_LEVELS = ("playground", "procedural", "colony", "crowd:100", "swarm")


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
    ap.add_argument("--markdown", metavar="FILE", help="also write the figures as a markdown page to FILE")
    ap.add_argument("--before", metavar="CHECKOUT",
                    help="a checkout of an earlier build with its own .venv: start-up and small crowds beside it")
    a = ap.parse_args(argv)
    started = time.gmtime()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None

    from arakne.benchmarks import (climb_bench, fabrik_bench, frame_bench, ground_bench, nav_bench,
                                   render_bench, startup_bench)

    print(f"machine: {machine()}\n")
    counts = (8, 1000, 10000) if a.quick else (8, 1000, 10000, 100000)
    print("FABRIK chain-solves per second (3 bones, tolerance 1e-3, <= 10 iterations)", flush=True)
    fab = fabrik_bench.run(counts=counts)
    print(fabrik_bench.format_table(fab), "\n", flush=True)

    print("Whole frame, headless, 4 pairs a spider (share of each stage)", flush=True)
    frames = frame_bench.run(counts=(1, 10, 100, 1000) if a.quick else (1, 10, 100, 1000, 4000))
    big = [] if a.quick else [frame_bench.measure(10000, "plane", frames=30, warmup=10)]
    big.append(frame_bench.measure(100, "plane", frames=60 if a.quick else 200, posts=300))  # a forest
    print(frame_bench.format_table(frames + big), "\n", flush=True)

    print("Trace (--trace): the step and the line timed apart, medians", flush=True)
    from arakne.benchmarks import trace_bench

    tr = trace_bench.measure(100, frames=100 if a.quick else 200)
    print(f"  100 spiders on hills: step {tr['sim_ms']:.3f} ms, line {tr['trace_ms']:.3f} ms "
          f"-> {tr['ratio']:.2f} x; the old encoder (json.dumps of lists) {tr['legacy_trace_ms']:.3f} ms "
          f"-> {tr['legacy_ratio']:.2f} x\n", flush=True)

    print("The game's API between steps (medians)", flush=True)
    from arakne.benchmarks import api_bench

    api = api_bench.measure(1000, repeats=5 if a.quick else 9)
    print(api_bench.format_row(api), "\n", flush=True)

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

    print("Navigation (walkable map, plans, avoidance)", flush=True)
    nav = nav_bench.run(quick=a.quick)
    for r in nav:
        print(f"  {r['name']:60} {r['value']:>14,.2f} {r['unit']}")
    print(flush=True)

    print("Start-up and small crowds" + (", this build beside the build before (A B A B)" if a.before else ""),
          flush=True)
    section = startup_bench.compare(a.before, repeats=2 if a.quick else 3, quick=a.quick, log=sys.stdout)
    start = startup_bench.run(repeats=2 if a.quick else 3, cold=False)
    for r in start:
        print(f"  {r['name']:60} {r['value']:>8.2f} {r['unit']}")
    print()

    print("Play loop (one step + the full draw a frame, 1280x720, offscreen, uncapped)", flush=True)
    play = {}
    try:
        for r in render_bench.run(RENDER_LEVELS, frames=100 if a.quick else 300):
            if "error" in r:
                print(f"  {r['level']:22} not measured: {r['error']}")
                continue
            play[r["level"]] = r
            print(f"  {r['level']:22} {r['fps']:7.1f} fps  {r['ms_per_frame']:8.2f} ms/frame "
                  f"(CPU {r['cpu_ms_per_frame']:7.1f} ms)  {r['drawn']:>4}/{r['spiders']:<4} drawn  {r['renderer']}")
    except Exception as exc:  # noqa: BLE001 - no GL here is not a benchmark failure
        print(f"  not measured: {exc}")
    print()

    def frame_ms(n, terrain="plane"):
        return next((r["ms_per_frame"] for r in frames + big if r["spiders"] == n and r["terrain"] == terrain),
                    None)

    def fps(name):
        return play[name]["fps"] if name in play else None

    fab10k = next((r for r in fab if r.get("count") == 10000), None)
    regen = next((r["value"] for r in ground if "regen" in r["name"]), None)
    rays = next((r["value"] for r in ground if r["name"].startswith("cast_down 1M")), None)
    got = [frame_ms(100), frame_ms(1000), frame_ms(10000),
           (frame_ms(10000) / frame_ms(1000)) if frame_ms(10000) and frame_ms(1000) else None,
           (frame_ms(100) / frame_ms(1)) if frame_ms(100) and frame_ms(1) else None,
           tr["ratio"], fps("Colony"), fps("100 spiders on noise"), fps("Swarm"),
           fab10k and fab10k.get("arakne_per_s"), fab10k and fab10k.get("ratio_ikpy"),
           regen, rays, next(r["value"] for r in start if r["name"].endswith("warm")),
           next((r["value"] for r in nav if r["name"].startswith("plan 40")), None),
           next((r["value"] for r in nav if r["name"].startswith("avoidance kernels")), None)]
    before = [g[4] for g in GOALS]
    before[5] = tr["legacy_ratio"]  # measured in this run
    baseline = play.get("Playground")
    print("Goals (before: the figure recorded before this table's last change; * measured in this run)")
    if baseline:
        print(f"  1-spider baseline in this run: play loop {baseline['fps']:.1f} fps on the playground, "
              f"headless frame {frame_ms(1):.3f} ms")
    for i, ((name, unit, goal, op, _), value) in enumerate(zip(GOALS, got)):
        b = before[i]
        was = "" if b is None else f"{b:,.4g}{'*' if i == 5 else ''}"
        if value is None:
            print(f"  {name:44} {'not measured':>14}      goal {op} {goal:<8,.4g} before {was}")
            continue
        ok = value <= goal if op == "<=" else value >= goal
        print(f"  {name:44} {value:>14,.2f} {unit:4} goal {op} {goal:<8,.4g} before {was:>9}  "
              f"{'met' if ok else 'MISSED'}")
    if a.markdown:
        page = markdown_page(started=started, load=load, quick=a.quick, goals=list(zip(GOALS, got)),
                             section=section, frames=frames + big, climbs=climbs, fab=fab, trace=tr,
                             api=api, ground=ground, nav=nav, play=play)
        with open(a.markdown, "w", encoding="utf-8") as f:
            f.write(page)
        print(f"\nwrote {a.markdown}")
    return 0


def _num(v: float, unit: str = "") -> str:
    """A figure as the page shows it: three significant digits, thousands apart."""
    if v is None:
        return "not measured"
    text = f"{v:,.0f}" if abs(v) >= 1000 else f"{v:.3g}" if abs(v) >= 1 else f"{v:.3f}"
    return f"{text} {unit}".strip()


def markdown_page(*, started, load, quick, goals, section, frames, climbs, fab, trace, ground, nav, play,
                  api=None) -> str:
    """docs/benchmarks.md: every figure of this run, one dated column (earlier figures: CHANGELOG.md)."""
    from arakne.benchmarks import startup_bench

    day = time.strftime("%d %b %Y", started).lstrip("0")
    cmd = "arakne bench" + (" --quick" if quick else "") + " --markdown docs/benchmarks.md" + (
        " --before CHECKOUT" if len(section["builds"]) > 1 else "")
    out = ["# Benchmarks", "",
           f"Written by `{cmd}` on {day} ({time.strftime('%H:%M', started)} UTC), on {machine()}, no GPU"
           + (f"; load average {load:.1f} when it started" if load is not None else "") + ".",
           "Every figure is this build's, measured in this one run; the machine is shared, so compare",
           "figures within a run, and the side-by-side ones (the same run, alternating) above all.",
           "Earlier builds' figures are in [CHANGELOG.md](../CHANGELOG.md).", "",
           "## Goals", "", f"| goal | target | {day} | |", "|---|---|---|---|"]
    for (name, unit, goal, op, _), value in goals:
        ok = "" if value is None else "met" if (value <= goal if op == "<=" else value >= goal) else "missed"
        out.append(f"| {name} | {op.replace('<=', '≤').replace('>=', '≥')} {_num(goal, unit)} "
                   f"| {_num(value, unit)} | {ok} |")
    out += ["", "## Start-up and small crowds", "",
            "Each figure in a fresh process of its build: the cold start with `NUMBA_CACHE_DIR` at an "
            "empty folder; a frame is the mean wall time of `Simulation.step` after 30 frames.",
            "" if len(section["builds"]) == 1 else
            "The two builds ran alternately (this, before, this, before); each figure is the median of its runs.",
            "", startup_bench.markdown(section), ""]
    stages = list(frames[0]["share"]) if frames else []
    out += ["## Whole frame, headless, by crowd (4 pairs a spider; each stage's share)", "",
            "| terrain | spiders | ms a frame | " + " | ".join(stages) + " |",
            "|---|---|---|" + "---|" * len(stages)]
    for r in frames:
        out.append(f"| {r['terrain']} | {r['spiders']:,} | {_num(r['ms_per_frame'])} | "
                   + " | ".join(f"{100 * r['share'][s]:.0f} %" for s in stages) + " |")
    out += ["", "## Climbing (each spider up its own 3 m block, over its edge, onto its top)", "",
            "| spiders | ms a frame |", "|---|---|"]
    out += [f"| {r['spiders']} | {_num(r['ms_per_frame'])} |" for r in climbs]
    out += ["", "## FABRIK (3 bones, tolerance 1e-3, at most 10 iterations)", "",
            "| chains | solves/s | × ikpy | × pyfabrik |", "|---|---|---|---|"]
    out += [f"| {r['count']:,} | {_num(r['arakne_per_s'])} | {_num(r.get('ratio_ikpy'))} "
            f"| {_num(r.get('ratio_pyfabrik'))} |" for r in fab]
    out += ["", "## Trace, ground kernels, navigation", "", "| measure | value |", "|---|---|",
            f"| 100 spiders on hills: step, the trace line, their ratio | {_num(trace['sim_ms'], 'ms')}, "
            f"{_num(trace['trace_ms'], 'ms')}, {trace['ratio']:.2f} × |"]
    out += [f"| {r['name']} | {_num(r['value'], r['unit'])} |" for r in ground + nav]
    if api:
        out += ["", f"## The game's API between steps ({api['spiders']:,} spiders of 4 pairs on noise, medians)", "",
                "| frame | spawn | despawn | set_obstacles | set_heights |", "|---|---|---|---|---|",
                "| " + " | ".join(_num(api[k], "ms") for k in ("frame", "spawn", "despawn", "set_obstacles",
                                                            "set_heights")) + " |"]
    out += ["", "## Play loop (one step and the full draw a frame, 1280x720, offscreen, software GL)", ""]
    if play:
        out += ["| level | fps | ms a frame | CPU ms a frame |", "|---|---|---|---|"]
        out += [f"| {name} | {r['fps']:.1f} | {_num(r['ms_per_frame'])} | {_num(r['cpu_ms_per_frame'])} |"
                for name, r in play.items()]
    else:
        out.append("Not measured in this run (no OpenGL).")
    return "\n".join(out) + "\n"


if __name__ == "__main__":
    sys.exit(main())
