"""Stage ``ik``: place roots and poles on the body, solve every leg with FABRIK."""

from __future__ import annotations

import esper
import numpy as np

from arakne.systems.common import the_crowd
from arakne.systems.fabrik import solve
from arakne.systems.frames import body_to_world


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


def _misses(crowd, joints: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """Tip-to-handle distance of legs ``rows`` (``joints`` holds just those rows)."""
    tips = joints[np.arange(rows.size), crowd.nbones[rows]]
    return np.linalg.norm(tips - crowd.handle[rows], axis=1)


def _solve_rows(crowd, joints: np.ndarray, rows: np.ndarray) -> np.ndarray:
    return solve(joints, crowd.lengths[rows], crowd.handle[rows], crowd.pole[rows],
                 crowd.iterations[rows], crowd.tolerance[rows])


def solve_legs(crowd) -> None:
    """One batched FABRIK call for every leg of every spider.

    The rare chains that miss their handle after ``iterations`` from the pole
    pose are retried from last frame's pose, and if still short (near full
    stretch, where FABRIK crawls) continued for up to ``EXTRA_ROUNDS`` more
    rounds of iterations.
    """
    n = crowd.n_legs
    if n == 0:
        return
    every = np.arange(n)
    roots = body_to_world(crowd.pos, crowd.up, crowd.forward, crowd.root_local, crowd.spider)
    crowd.pole[:] = body_to_world(crowd.pos, crowd.up, crowd.forward, crowd.root_local + crowd.pole_local,
                                  crowd.spider)
    fresh = _solve_rows(crowd, pole_start(roots, crowd.pole, crowd.lengths), every)
    err = _misses(crowd, fresh, every)
    rows = np.flatnonzero(err > crowd.tolerance)
    if rows.size:  # rare: also try from last frame's pose (moved with the root), keep the closer
        warm = crowd.joints[rows] + (roots[rows] - crowd.joints[rows, 0])[:, None, :]
        again = _solve_rows(crowd, warm, rows)
        e_again = _misses(crowd, again, rows)
        better = e_again < err[rows]
        fresh[rows[better]] = again[better]
        rows = rows[np.minimum(err[rows], e_again) > crowd.tolerance[rows]]
        for _ in range(EXTRA_ROUNDS):  # near full stretch FABRIK crawls: more rounds
            if rows.size == 0:
                break
            fresh[rows] = _solve_rows(crowd, fresh[rows], rows)
            rows = rows[_misses(crowd, fresh[rows], rows) > crowd.tolerance[rows]]
    crowd.joints[:] = fresh


class IKProcessor(esper.Processor):
    name = "ik"

    def process(self, dt: float) -> None:
        crowd = the_crowd()
        if crowd is not None:
            solve_legs(crowd)
