"""Stage ``steering``: arrive toward each spider's target, then the next waypoint."""

from __future__ import annotations

import esper
import numpy as np

from arakne.systems.arrive import arrive
from arakne.systems.avoid import keep_clear
from arakne.systems.common import DEFAULT_DT, the_crowd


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
        planned = len(crowd.corner) == crowd.n_spiders  # the navigate stage ran
        new_xz, new_yaw, speed, arrived = arrive(
            crowd.pos, crowd.yaw, crowd.corner if planned else crowd.target, crowd.has_target,
            crowd.move_speed, crowd.slow_distance, crowd.stop_distance, crowd.turn_speed, dt,
            final=crowd.corner_final if planned else None)
        if crowd.avoid.any():
            aim = crowd.corner if planned else crowd.target
            new_xz, crowded = keep_clear(crowd, new_xz, dt, aim, crowd.corner_final if planned else None)
            arrived |= crowded  # others stand on the target: this is as near as it gets
        crowd.pos[:, 0] = new_xz[:, 0]
        crowd.pos[:, 2] = new_xz[:, 1]
        crowd.yaw[:] = new_yaw
        crowd.forward[:, 0], crowd.forward[:, 1], crowd.forward[:, 2] = np.sin(new_yaw), 0.0, np.cos(new_yaw)
        crowd.speed[:] = speed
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
