"""FABRIK benchmark: Arakne's batched solver against ikpy and pyfabrik.

Every library solves the same problem: a 3-bone leg (bones 0.6, 0.8, 0.9 m,
root at the origin) from the same bent rest pose toward random reachable
targets (fixed seed), tolerance 1e-3 m. Arakne runs at most 10 iterations
with a pole above the leg (its game setting) and solves the whole batch in
one call; it is also timed without the pole. ikpy (a URDF chain of the same
bone lengths: yaw + pitch at the root, pitch at both knees, optimiser based)
and pyfabrik (plain-Python FABRIK on vectormath vectors, no iteration cap;
its ``Vector3`` needs a one-line NumPy 2 fix, applied while it runs) solve
one chain per call, so only a capped sample of chains is timed and the rate
extrapolated.

Run ``python benchmarks/fabrik_bench.py`` for a table, or call :func:`run`.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings

import numpy as np


from arakne.systems import fabrik  # noqa: E402

SEGMENTS = (0.6, 0.8, 0.9)
TOLERANCE = 1e-3
ITERATIONS = 10
#: rest pose joint angles of the ikpy chain: [origin, yaw, hip, knee, ankle,
#: tip]; the FABRIK rest pose is its forward kinematics.
REST_ANGLES = (0.0, 0.0, -0.5, 1.0, 0.8, 0.0)
POLE = (0.0, 1.5, 0.8)


def _ikpy_chain():
    from ikpy.chain import Chain
    from ikpy.link import OriginLink, URDFLink

    a, b, c = SEGMENTS
    links = [
        OriginLink(),
        URDFLink("yaw", [0, 0, 0], [0, 0, 0], rotation=[0, 1, 0]),
        URDFLink("hip", [0, 0, 0], [0, 0, 0], rotation=[1, 0, 0]),
        URDFLink("knee", [0, 0, a], [0, 0, 0], rotation=[1, 0, 0]),
        URDFLink("ankle", [0, 0, b], [0, 0, 0], rotation=[1, 0, 0]),
        URDFLink("tip", [0, 0, c], [0, 0, 0], joint_type="fixed"),
    ]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return Chain(links, active_links_mask=[False, True, True, True, True,
                                               False])


def rest_pose():
    """Rest joints (4, 3) of the leg, root at the origin, lengths exact."""
    # forward kinematics of REST_ANGLES, written out (same as ikpy's)
    yaw, hip, knee, ankle = REST_ANGLES[1:5]
    pts = [np.zeros(3)]
    pitch = 0.0
    for ang, ln in zip((hip, knee, ankle), SEGMENTS):
        pitch += ang
        # rotation about x by `pitch` applied to +z, then yaw about y
        d = np.array([0.0, -np.sin(pitch), np.cos(pitch)])
        d = np.array([d[0] * np.cos(yaw) + d[2] * np.sin(yaw), d[1],
                      -d[0] * np.sin(yaw) + d[2] * np.cos(yaw)])
        pts.append(pts[-1] + ln * d)
    return np.array(pts)


def random_targets(count, seed=0):
    """Reachable targets (count, 3): random direction, 0.3..0.95 of reach."""
    rng = np.random.default_rng(seed)
    d = rng.normal(size=(count, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return d * (rng.uniform(0.3, 0.95, size=(count, 1)) * sum(SEGMENTS))


def _best_time(fn, min_time=0.2, min_reps=3, max_reps=1000):
    best = float("inf")
    spent = 0.0
    reps = 0
    while reps < min_reps or (spent < min_time and reps < max_reps):
        t0 = time.perf_counter()
        fn()
        dt = time.perf_counter() - t0
        best = min(best, dt)
        spent += dt
        reps += 1
    return best


def bench_arakne(targets, use_pole=True, min_time=0.2):
    """(chain-solves/s, number of tips within tolerance) for one batch."""
    n = len(targets)
    joints = np.ascontiguousarray(np.broadcast_to(rest_pose(), (n, 4, 3)))
    lengths = np.ascontiguousarray(np.broadcast_to(SEGMENTS, (n, 3)))
    poles = (np.ascontiguousarray(np.broadcast_to(POLE, (n, 3)))
             if use_pole else None)
    out = np.empty_like(joints)

    def call():
        fabrik.solve(joints, lengths, targets, poles, ITERATIONS, TOLERANCE,
                     out=out)

    call()  # warm: JIT / cache load and first touch of the buffers
    best = _best_time(call, min_time=min_time)
    reached = int((np.linalg.norm(out[:, -1] - targets, axis=1)
                   < TOLERANCE).sum())
    return n / best, reached


def bench_ikpy(targets):
    """(solves/s, reached) of ikpy's inverse_kinematics, one call a chain."""
    chain = _ikpy_chain()
    q0 = np.array(REST_ANGLES)
    reached = 0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        chain.inverse_kinematics(targets[0], initial_position=q0)  # warm
        results = []
        t0 = time.perf_counter()
        for t in targets:
            results.append(chain.inverse_kinematics(t, initial_position=q0))
        dt = time.perf_counter() - t0
        for t, q in zip(targets, results):
            tip = chain.forward_kinematics(q)[:3, 3]
            reached += int(np.linalg.norm(tip - t) < TOLERANCE)
    return len(targets) / dt, reached


def _vectormath_numpy2_wrap(self, out_arr, context=None, return_scalar=False):
    """``Vector3.__array_wrap__`` fixed for NumPy 2.

    vectormath 0.2.2 (pyfabrik's vector type) expects ufuncs to hand it an
    output already viewed as ``Vector3``; NumPy 2 hands a plain ndarray, so
    ``a - b`` loses its ``.length`` and pyfabrik fails. This restores the
    library's intended behaviour without changing its arithmetic.
    """
    if out_arr.shape != (3,):
        return out_arr.view(np.ndarray)
    return out_arr.view(type(self))


def bench_pyfabrik(targets):
    """(solves/s, reached) of pyfabrik.Fabrik3D.move_to, one call a chain."""
    from pyfabrik import Fabrik3D
    from vectormath import Vector3

    saved = Vector3.__array_wrap__
    Vector3.__array_wrap__ = _vectormath_numpy2_wrap
    try:
        return _bench_pyfabrik(targets, Fabrik3D, Vector3)
    finally:
        Vector3.__array_wrap__ = saved


def _bench_pyfabrik(targets, Fabrik3D, Vector3):
    rest = rest_pose()
    solvers = [Fabrik3D([Vector3(*p) for p in rest], tolerance=TOLERANCE)
               for _ in targets]
    goals = [Vector3(*t) for t in targets]
    t0 = time.perf_counter()
    for s, g in zip(solvers, goals):
        s.move_to(g)
    dt = time.perf_counter() - t0
    reached = sum(int((s.joints[-1] - g).length < TOLERANCE)
                  for s, g in zip(solvers, goals))
    return len(targets) / dt, reached


def run(counts=(8, 1000, 10000, 100000), ikpy_sample=200,
        pyfabrik_sample=1000, seed=0, min_time=0.2):
    """Measure chain-solves per second for each batch size.

    Parameters
    ----------
    counts : sequence of int
        Batch sizes (number of chains).
    ikpy_sample, pyfabrik_sample : int
        At most this many chains are timed with ikpy / pyfabrik (0 skips
        the library); their per-chain rate is extrapolated to the batch.
    seed : int
        Seed of the random targets (per count: ``seed + count``).
    min_time : float
        Arakne's batch is solved repeatedly for at least this many seconds;
        the best time is kept.

    Returns
    -------
    list of dict
        One dict per count: ``count``, ``arakne_per_s``,
        ``arakne_nopole_per_s``, ``arakne_reached``, ``ikpy_per_s``,
        ``ikpy_sample``, ``ikpy_reached``, ``pyfabrik_per_s``,
        ``pyfabrik_sample``, ``pyfabrik_reached``, ``ratio_ikpy``,
        ``ratio_pyfabrik`` and ``threads``. The ikpy / pyfabrik entries are
        ``None`` when the library is missing or skipped.
    """
    import numba

    fabrik.warmup()
    rows = []
    for count in counts:
        targets = random_targets(count, seed + count)
        rate, reached = bench_arakne(targets, True, min_time)
        rate_np, _ = bench_arakne(targets, False, min_time)
        row = dict(count=int(count), arakne_per_s=rate,
                   arakne_nopole_per_s=rate_np, arakne_reached=reached,
                   ikpy_per_s=None, ikpy_sample=0, ikpy_reached=None,
                   pyfabrik_per_s=None, pyfabrik_sample=0,
                   pyfabrik_reached=None, ratio_ikpy=None,
                   ratio_pyfabrik=None, threads=numba.get_num_threads())
        m = min(count, ikpy_sample)
        if m > 0:
            try:
                r, ok = bench_ikpy(targets[:m])
            except ImportError:
                pass
            else:
                row.update(ikpy_per_s=r, ikpy_sample=m, ikpy_reached=ok,
                           ratio_ikpy=rate / r)
        m = min(count, pyfabrik_sample)
        if m > 0:
            try:
                r, ok = bench_pyfabrik(targets[:m])
            except ImportError:
                pass
            else:
                row.update(pyfabrik_per_s=r, pyfabrik_sample=m,
                           pyfabrik_reached=ok, ratio_pyfabrik=rate / r)
        rows.append(row)
    return rows


def _fmt(x, spec):
    return "-" if x is None else format(x, spec)


def format_table(rows):
    """The rows of :func:`run` as a text table."""
    head = (f"{'chains':>7} | {'arakne/s':>11} {'no pole/s':>11} "
            f"{'reached':>13} | {'ikpy/s':>8} {'reached':>9} {'x ikpy':>8} | "
            f"{'pyfabrik/s':>10} {'reached':>11} {'x pyfab':>8}")
    lines = [head, "-" * len(head)]
    for r in rows:
        ik_ok = ("-" if r["ikpy_reached"] is None
                 else f"{r['ikpy_reached']}/{r['ikpy_sample']}")
        pf_ok = ("-" if r["pyfabrik_reached"] is None
                 else f"{r['pyfabrik_reached']}/{r['pyfabrik_sample']}")
        lines.append(
            f"{r['count']:>7} | {r['arakne_per_s']:>11,.0f} "
            f"{r['arakne_nopole_per_s']:>11,.0f} "
            f"{str(r['arakne_reached']) + '/' + str(r['count']):>13} | "
            f"{_fmt(r['ikpy_per_s'], ',.0f'):>8} {ik_ok:>9} "
            f"{_fmt(r['ratio_ikpy'], ',.0f'):>8} | "
            f"{_fmt(r['pyfabrik_per_s'], ',.0f'):>10} {pf_ok:>11} "
            f"{_fmt(r['ratio_pyfabrik'], ',.0f'):>8}")
    return "\n".join(lines)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--counts", default="8,1000,10000,100000",
                   help="comma-separated batch sizes")
    p.add_argument("--ikpy-sample", type=int, default=200)
    p.add_argument("--pyfabrik-sample", type=int, default=1000)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    counts = [int(c) for c in args.counts.split(",") if c.strip()]
    rows = run(counts, args.ikpy_sample, args.pyfabrik_sample, args.seed)
    print(f"FABRIK, 3 bones {list(SEGMENTS)}, tolerance {TOLERANCE}, "
          f"Arakne max {ITERATIONS} iterations, numba threads "
          f"{rows[0]['threads'] if rows else '?'}; chain-solves per second")
    print(format_table(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
