"""Stage ``ik``: place roots and poles on the body, solve every leg with FABRIK."""

from __future__ import annotations

import esper
import numpy as np

from systems.common import the_crowd
from systems.fabrik import solve
from systems.frames import body_to_world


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
    """One batched FABRIK call for every leg of every spider."""
    if crowd.n_legs == 0:
        return
    roots = body_to_world(crowd.pos, crowd.yaw, crowd.root_local, crowd.spider)
    crowd.pole[:] = body_to_world(crowd.pos, crowd.yaw, crowd.root_local + crowd.pole_local,
                                  crowd.spider)
    start = pole_start(roots, crowd.pole, crowd.lengths)
    crowd.joints[:] = solve(start, crowd.lengths, crowd.handle, crowd.pole,
                            crowd.iterations, crowd.tolerance)


class IKProcessor(esper.Processor):
    name = "ik"

    def process(self, dt: float) -> None:
        crowd = the_crowd()
        if crowd is not None:
            solve_legs(crowd)
