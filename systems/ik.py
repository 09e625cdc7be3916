"""Stage ``ik``: place roots and poles on the body, solve every leg with FABRIK."""

from __future__ import annotations

import esper
import numpy as np

from systems.common import the_crowd
from systems.fabrik import solve
from systems.frames import body_to_world


EXTRA_ROUNDS = 8
"""At most this many further rounds of ``iterations`` for a chain that still misses."""


def pole_start(roots: np.ndarray, poles: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Initial chains laid straight from each root toward its pole.

    Starting every frame from this pose (instead of last frame's joints) makes
    the solve history-free: FABRIK pulls the tip onto the handle while the
    knee stays on the pole's side, and it converges within the level's
    iterations even for legs with a lot of slack, which a warm start from a
    folded pose does not.

    Parameters
    ----------
    roots, poles : (n, 3) float64
    lengths : (n, k) float64

    Returns
    -------
    joints : (n, k+1, 3) float64
    """
    d = poles - roots
    norm = np.linalg.norm(d, axis=1, keepdims=True)
    d = np.where(norm > 1e-9, d / np.maximum(norm, 1e-12), np.array([0.0, 1.0, 0.0]))
    cum = np.concatenate([np.zeros((len(d), 1)), np.cumsum(lengths, axis=1)], axis=1)
    return roots[:, None, :] + cum[:, :, None] * d[:, None, :]


def solve_legs(crowd) -> None:
    """One batched FABRIK call for every leg of every spider.

    The rare chains that miss their handle after ``iterations`` from the pole
    pose are retried from last frame's pose, and if still short (near full
    stretch, where FABRIK crawls) continued for up to ``EXTRA_ROUNDS`` more rounds of iterations.
    """
    if crowd.n_legs == 0:
        return
    roots = body_to_world(crowd.pos, crowd.yaw, crowd.root_local, crowd.spider)
    crowd.pole[:] = body_to_world(crowd.pos, crowd.yaw, crowd.root_local + crowd.pole_local,
                                  crowd.spider)
    start = pole_start(roots, crowd.pole, crowd.lengths)
    fresh = solve(start, crowd.lengths, crowd.handle, crowd.pole, crowd.iterations, crowd.tolerance)
    tips = np.take_along_axis(fresh, crowd.nbones[:, None, None].repeat(3, axis=2), axis=1)[:, 0]
    miss = np.linalg.norm(tips - crowd.handle, axis=1) > crowd.tolerance
    rows = np.flatnonzero(miss)
    if rows.size:  # rare: also try from last frame's pose (moved with the root), keep the closer
        warm = crowd.joints[rows] + (roots[rows] - crowd.joints[rows, 0])[:, None, :]
        again = solve(warm, crowd.lengths[rows], crowd.handle[rows], crowd.pole[rows],
                      crowd.iterations[rows], crowd.tolerance[rows])
        nb = crowd.nbones[rows]
        e_fresh = np.linalg.norm(fresh[rows, nb] - crowd.handle[rows], axis=1)
        e_again = np.linalg.norm(again[np.arange(rows.size), nb] - crowd.handle[rows], axis=1)
        better = e_again < e_fresh
        fresh[rows[better]] = again[better]
        r2 = rows[np.minimum(e_fresh, e_again) > crowd.tolerance[rows]]
        for _ in range(EXTRA_ROUNDS):  # near full stretch FABRIK crawls: more rounds
            if r2.size == 0:
                break
            fresh[r2] = solve(fresh[r2], crowd.lengths[r2], crowd.handle[r2], crowd.pole[r2],
                              crowd.iterations[r2], crowd.tolerance[r2])
            err = np.linalg.norm(fresh[r2, crowd.nbones[r2]] - crowd.handle[r2], axis=1)
            r2 = r2[err > crowd.tolerance[r2]]
    crowd.joints[:] = fresh


class IKProcessor(esper.Processor):
    name = "ik"

    def process(self, dt: float) -> None:
        crowd = the_crowd()
        if crowd is not None:
            solve_legs(crowd)
