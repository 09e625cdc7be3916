"""Stage ``gait``: start the steps the rules allow, move the feet that are stepping."""

from __future__ import annotations

import esper
import numpy as np

from systems.common import the_crowd
from systems.stepping import advance_steps, choose_steps


def step_legs(crowd, dt: float) -> np.ndarray:
    """Decide and advance the steps of all legs; returns the legs that started."""
    if crowd.n_legs == 0:
        return np.zeros(0, dtype=bool)
    lag = np.linalg.norm(crowd.handle - crowd.target_pos, axis=1)
    start = choose_steps(lag, crowd.step_gap, crowd.stepping, crowd.opp, crowd.front, crowd.back)
    if start.any():
        crowd.stepping |= start
        crowd.step_from[start] = crowd.handle[start]
        crowd.step_t[start] = 0.0
        np.add.at(crowd.steps, crowd.spider[start], 1)
    reach = crowd.lengths.sum(axis=1)
    advance_steps(crowd.handle, crowd.target_pos, crowd.step_from, crowd.step_t, crowd.stepping,
                  crowd.leg_speed, crowd.step_gap, crowd.step_height, reach, dt)
    return start


class GaitProcessor(esper.Processor):
    name = "gait"

    def process(self, dt: float) -> None:
        crowd = the_crowd()
        if crowd is not None:
            step_legs(crowd, dt)
