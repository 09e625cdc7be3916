"""Ground kernels benchmark: terrain regeneration, down rays, box queries, solids.

Run: ``python -m benchmarks.ground_bench``.  ``run()`` returns the rows as dicts.
Figures are warm (kernels compiled or loaded from the numba cache first) and
the median of several repeats; ``best`` is the fastest repeat.
"""

from __future__ import annotations

import math
import statistics
import time

import numba
import numpy as np

from arakne.components import NoiseSettings
from arakne.levels.generated import mixed_obstacles
from arakne.systems.collide import boxes_collide
from arakne.systems import solids
from arakne.systems.raycast import cast_down, cast_rays
from arakne.systems.terrain_gen import height_at, heightfield


def _timeit(fn, repeats):
    fn()  # warm
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return statistics.median(ts), min(ts)


def run(repeats: int = 15) -> list[dict]:
    rows = []
    size = 40.0

    # terrain regeneration: 256 x 256, 5 octaves
    ns = NoiseSettings(octaves=5)
    med, best = _timeit(lambda: heightfield("noise", size, 256, 1, ns), repeats)
    rows.append({"name": "terrain regen 256x256, 5 octaves", "value": med * 1e3, "best": best * 1e3, "unit": "ms"})

    H = heightfield("noise", size, 128, 1, NoiseSettings())
    ob = mixed_obstacles(50, size)
    rng = np.random.default_rng(1)

    # down rays: 1,000,000 origins 1 m above the ground (like foot targets + max_step_height)
    n = 1_000_000
    x = rng.uniform(-0.5 * size, 0.5 * size, n)
    z = rng.uniform(-0.5 * size, 0.5 * size, n)
    o = np.column_stack([x, height_at(H, size, x, z) + rng.uniform(0.0, 3.0, n), z])
    med, best = _timeit(lambda: cast_down(o, H, size, ob), repeats)
    rows.append({"name": "cast_down 1M rays, 128x128 + 50 obstacles", "value": n / med, "best": n / best, "unit": "rays/s"})

    # small batch (one frame of a few spiders): per-call latency
    o64 = o[:64].copy()
    med, best = _timeit(lambda: cast_down(o64, H, size, ob), repeats * 20)
    rows.append({"name": "cast_down 64 rays (per call)", "value": med * 1e6, "best": best * 1e6, "unit": "us"})

    # box queries: spider bodies (1 x 0.3 x 1.4 m) near the ground
    m = 200_000
    bx = rng.uniform(-0.5 * size, 0.5 * size, m)
    bz = rng.uniform(-0.5 * size, 0.5 * size, m)
    c = np.column_stack([bx, height_at(H, size, bx, bz) + rng.uniform(0.0, 1.5, m), bz])
    yaw = rng.uniform(-math.pi, math.pi, m)
    half = np.array([0.5, 0.15, 0.7])
    med, best = _timeit(lambda: boxes_collide(c, yaw, half, H, size, ob), max(3, repeats // 3))
    frac = float(boxes_collide(c, yaw, half, H, size, ob).mean())
    rows.append({"name": f"boxes_collide 200k bodies ({frac:.0%} colliding)", "value": m / med, "best": m / best, "unit": "boxes/s"})

    # picking rays (camera -> ground), arbitrary directions
    k = 10_000
    cam = np.tile([0.0, 25.0, -35.0], (k, 1))
    aim = np.column_stack([rng.uniform(-20, 20, k), np.zeros(k), rng.uniform(-20, 20, k)])
    med, best = _timeit(lambda: cast_rays(cam, aim - cam, H, size, ob, 500.0), max(3, repeats // 3))
    rows.append({"name": "cast_rays 10k camera rays", "value": k / med, "best": k / best, "unit": "rays/s"})
    rows += solid_rows(H, size, ob, rng, repeats)
    return rows


def leg_bones(H, size, n_legs, rng):
    """Bones of n_legs three-bone legs standing on the ground: (a, b) each (3 n_legs, 3)."""
    x = rng.uniform(-0.45 * size, 0.45 * size, n_legs)
    z = rng.uniform(-0.45 * size, 0.45 * size, n_legs)
    ang = rng.uniform(-math.pi, math.pi, n_legs)
    out = np.column_stack([np.sin(ang), np.zeros(n_legs), np.cos(ang)])
    root = np.column_stack([x, height_at(H, size, x, z) + 0.6, z])
    knee = root + 0.5 * out + [0.0, 0.35, 0.0]
    ankle = root + 1.1 * out + [0.0, 0.2, 0.0]
    fx, fz = root[:, 0] + 1.6 * out[:, 0], root[:, 2] + 1.6 * out[:, 2]
    foot = np.column_stack([fx, height_at(H, size, fx, fz), fz])
    joints = np.stack([root, knee, ankle, foot], axis=1)
    return joints[:, :-1].reshape(-1, 3), joints[:, 1:].reshape(-1, 3)


def solid_rows(H, size, ob, rng, repeats) -> list[dict]:
    """systems.solids: general rays, bone penetration, signed distance, body boxes."""
    rows = []
    k = 100_000
    x, z = rng.uniform(-0.45 * size, 0.45 * size, k), rng.uniform(-0.45 * size, 0.45 * size, k)
    o = np.column_stack([x, height_at(H, size, x, z) + rng.uniform(0.3, 3.0, k), z])
    d = rng.normal(size=(k, 3))
    med, best = _timeit(lambda: solids.cast_rays(o, d, 10.0, H, size, ob), max(3, repeats // 3))
    frac = float(solids.cast_rays(o, d, 10.0, H, size, ob)[2].mean())
    rows.append({"name": f"solids.cast_rays 100k rays, any direction ({frac:.0%} hit)", "value": k / med,
                 "best": k / best, "unit": "rays/s"})
    a, b = leg_bones(H, size, 8000 // 3 + 1, rng)
    a, b = a[:8000], b[:8000]
    med, best = _timeit(lambda: solids.segment_penetration(a, b, H, size, ob), repeats)
    frac = float((solids.segment_penetration(a, b, H, size, ob) > 0).mean())
    rows.append({"name": f"segment_penetration 8000 bones ({frac:.0%} in a solid)", "value": len(a) / med,
                 "best": len(a) / best, "unit": "bones/s"})
    med, best = _timeit(lambda: solids.signed_distance(a, H, size, ob, with_normal=True), repeats)
    rows.append({"name": "signed_distance 8000 points + normals", "value": len(a) / med, "best": len(a) / best,
                 "unit": "points/s"})
    m = 1000
    bx, bz = rng.uniform(-0.45 * size, 0.45 * size, m), rng.uniform(-0.45 * size, 0.45 * size, m)
    c = np.column_stack([bx, height_at(H, size, bx, bz) + 0.6, bz])
    up = np.column_stack([rng.uniform(-0.2, 0.2, m), np.ones(m), rng.uniform(-0.2, 0.2, m)])
    yaw = rng.uniform(-math.pi, math.pi, m)
    fwd = np.column_stack([np.sin(yaw), np.zeros(m), np.cos(yaw)])
    half = np.array([0.5, 0.15, 0.7])
    med, best = _timeit(lambda: solids.box_penetration(c, up, fwd, half, H, size, ob), max(3, repeats // 3))
    frac = float((solids.box_penetration(c, up, fwd, half, H, size, ob) > 0).mean())
    rows.append({"name": f"box_penetration 1000 tilted bodies ({frac:.0%} in a solid)", "value": m / med,
                 "best": m / best, "unit": "boxes/s"})
    return rows


def _fmt(v: float) -> str:
    return f"{v:,.0f}" if v >= 1000 else f"{v:.3g}"


def main() -> None:
    rows = run()
    print(f"numba {numba.__version__}, {numba.get_num_threads()} threads ({numba.threading_layer()})")
    w = max(len(r["name"]) for r in rows)
    print(f"{'benchmark':<{w}}  {'median':>14}  {'best':>14}  unit")
    for r in rows:
        print(f"{r['name']:<{w}}  {_fmt(r['value']):>14}  {_fmt(r['best']):>14}  {r['unit']}")


if __name__ == "__main__":
    main()
