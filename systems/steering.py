"""Stage ``steering``: arrive toward each spider's target, then the next waypoint."""

from __future__ import annotations

import esper
import numpy as np

from arakne.systems import climb
from arakne.systems.arrive import arrive
from arakne.systems.common import DEFAULT_DT, the_crowd, the_ground
from arakne.systems.frames import forward_on


class SteeringProcessor(esper.Processor):
    """Moves every body toward its target (xz and yaw only; ``body`` sets y).

    ``routes`` maps a spider row to its list of waypoints and ``patrol`` loops
    them; the simulation fills both from the level.
    """

    name = "steering"

    def __init__(self) -> None:
        self.routes: dict[int, list[tuple[float, float]]] = {}
        self.loop_from: dict[int, int] = {}
        self.patrol = False

    def process(self, dt: float = DEFAULT_DT) -> None:
        crowd = the_crowd()
        if crowd is None or crowd.n_spiders == 0:
            return
        climbers = np.flatnonzero(crowd.climb)  # climbing spiders: systems.climb steers them
        saved = climb.save_bodies(crowd, climbers) if climbers.size else None
        new_xz, new_yaw, speed, arrived = arrive(
            crowd.pos, crowd.yaw, crowd.target, crowd.has_target, crowd.move_speed,
            crowd.slow_distance, crowd.stop_distance, crowd.turn_speed, dt)
        crowd.pos[:, 0] = new_xz[:, 0]
        crowd.pos[:, 2] = new_xz[:, 1]
        crowd.yaw[:] = new_yaw
        crowd.forward[:] = forward_on(crowd.up, new_yaw, crowd.forward)  # the heading, in the body plane
        crowd.speed[:] = speed
        if saved is not None:
            climb.restore_bodies(crowd, climbers, saved)
            arrived = arrived.copy()
            arrived[climbers] = climb.steer(crowd, climbers, dt, *the_ground())
        for s in np.flatnonzero(arrived):  # rare: only on arrival
            self._next_waypoint(crowd, int(s))

    def _next_waypoint(self, crowd, s: int) -> None:
        route = self.routes.get(s, [])
        nxt = int(crowd.waypoint[s]) + 1
        if nxt >= len(route):
            if not self.patrol or len(route) <= 1:
                return  # stay at the last target (has_target stays True: it holds position)
            nxt = self.loop_from.get(s, 0)
        crowd.waypoint[s] = nxt
        crowd.target[s] = route[nxt]
