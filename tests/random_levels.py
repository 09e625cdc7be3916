"""Random cluttered levels judged by the frame rules (docs/algorithms.md): one line a level, then a summary.

Not a test (its levels are not tuned to pass): a tool to find faults, whose
finds become small hand-made tests (``test_random_finds.py``, ``test_posts.py``).

    SDL_VIDEODRIVER=offscreen python tests/random_levels.py --seeds 0:40 --frames 400 [--save DIR]

Each level: a plane or noise terrain 20 m square, 3-13 obstacles of every
shape (boxes up to 2.5 m, posts, spheres half sunk, ramps), three walkers of
2-6 pairs with 3-4 bones, each sent to a random point.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))

import judge  # noqa: E402
from helpers import ctx, run_records  # noqa: E402

from arakne.game.level import parse_level  # noqa: E402
from arakne.game.world import Simulation  # noqa: E402


def random_level(seed: int) -> dict:
    """The random level of ``seed``."""
    rng = np.random.default_rng(seed)
    t = {"kind": "plane", "size": 20.0}
    if rng.random() >= 0.5:
        t = {"kind": "noise", "size": 20.0, "resolution": 64, "seed": int(seed),
             "noise": {"amplitude": float(rng.uniform(0.3, 1.5)), "octaves": 4}}
    obstacles = []
    for _ in range(int(rng.integers(3, 14))):
        x, z = (float(v) for v in rng.uniform(-7, 7, 2))
        kind = rng.integers(0, 4)
        if kind == 0:
            sx, sy, sz = (float(v) for v in rng.uniform(0.2, 2.5, 3))
            obstacles.append({"shape": "box", "center": [x, sy / 2 + float(rng.uniform(-0.1, 0.6)), z],
                              "size": [sx, sy, sz], "yaw": float(rng.uniform(0, 90))})
        elif kind == 1:
            r, h = float(rng.uniform(0.1, 0.6)), float(rng.uniform(0.2, 2.0))
            obstacles.append({"shape": "cylinder", "center": [x, h / 2, z], "radius": r, "height": h})
        elif kind == 2:
            r = float(rng.uniform(0.2, 1.2))
            obstacles.append({"shape": "sphere", "center": [x, float(rng.uniform(-0.3, 1.0)) * r, z], "radius": r})
        else:
            sx, sy, sz = float(rng.uniform(1, 3)), float(rng.uniform(0.2, 1.0)), float(rng.uniform(1.5, 4))
            obstacles.append({"shape": "ramp", "center": [x, sy / 2, z], "size": [sx, sy, sz],
                              "yaw": float(rng.uniform(0, 360))})
    spiders = []
    for _ in range(3):
        p, q = rng.uniform(-8, 8, 2), rng.uniform(-8, 8, 2)
        pairs, bones = int(rng.integers(2, 7)), int(rng.integers(3, 5))
        segments = [float(v) for v in rng.uniform(0.45, 0.8, bones)]
        reach = 0.9 * sum(segments) - 0.6  # the rest foot leaves room for a step gap
        spiders.append({"position": [float(p[0]), float(p[1])], "target": [float(q[0]), float(q[1])],
                        "legs": {"pairs": pairs, "segments": segments,
                                 "handle_distance": float(np.sqrt(max(reach ** 2 - 0.36, 0.09)))}})
    return {"format": 1, "name": f"random {seed}", "terrain": t, "obstacles": obstacles, "spiders": spiders}


def judge_level(data: dict, frames: int) -> list[str]:
    """Every walker rule for every spider of the level, over ``frames`` frames; the failures."""
    sim = Simulation(parse_level(data))
    try:
        recs = run_records(sim, frames)
        fails = []
        for s, spec in enumerate(sim.specs):
            found = judge.all_walk_checks(recs, ctx(sim, s), s, skip_height=True)
            found += judge.planted_feet_in_reach(judge.arrays(recs, s), list(spec.legs.segments), tol=0.02)
            fails += [f"spider {s}: {f}" for f in found]
        return fails
    finally:
        sim.close()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0:20", help="A:B, the seeds A..B-1 (default 0:20)")
    ap.add_argument("--frames", type=int, default=400)
    ap.add_argument("--save", type=pathlib.Path, help="write each failing level to DIR/random_SEED.json")
    args = ap.parse_args(argv)
    a, b = (int(v) for v in args.seeds.split(":"))
    failing = 0
    for seed in range(a, b):
        data = random_level(seed)
        fails = judge_level(data, args.frames)
        print(seed, "OK" if not fails else "; ".join(fails), flush=True)
        if fails:
            failing += 1
            if args.save:
                args.save.mkdir(parents=True, exist_ok=True)
                (args.save / f"random_{seed}.json").write_text(json.dumps(data))
    print(f"{failing} of {b - a} levels broke a rule")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
