"""The waypoint routes of all spiders, as data any steering stage reads."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(slots=True)
class Route:
    """Waypoints of S spiders, on the crowd's entity (R = longest route).

    points (S,R,2): waypoints [x, z] in order; rows past ``count`` are unused.
    count (S,) int: waypoints in each route (0: no route, the spider stands).
    loop_from (S,) int: where a patrol starts again after the last waypoint.
    patrol (S,) bool: loop the route (from ``loop_from``) instead of stopping
        at its last waypoint.

    The spider's current waypoint is ``Crowd.waypoint`` and its target
    ``Crowd.target``; :func:`systems.waypoints.set_route` changes one route,
    :func:`systems.waypoints.next_waypoints` moves on after an arrival.
    """

    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 1, 2)))
    count: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    loop_from: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    patrol: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))

    @property
    def n_spiders(self) -> int:
        return len(self.count)
