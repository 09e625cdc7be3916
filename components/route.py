"""The waypoint routes of all spiders, as data any steering stage reads."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(slots=True)
class Route:
    """Waypoints of S spiders, on the crowd's entity (R = longest route of a spider's own).

    points (S,R,2): each spider's own waypoints [x, z] in order; rows past ``own`` are unused.
    count (S,) int: waypoints in each route (0: no route, the spider stands).
    loop_from (S,) int: where a patrol starts again after the last waypoint.
    patrol (S,) bool: loop the route (from ``loop_from``) instead of stopping
        at its last waypoint.
    own (S,) int: how many of a route's waypoints are the spider's own
        (``points[s, :own[s]]``); the rest, ``count - own`` of them, are the
        first of ``shared``.  Empty: every waypoint is the spider's own.
    shared (L,2): waypoints shared by every spider that follows them (the
        level's ``targets``), stored once however many spiders walk them.

    Waypoint ``i`` of spider ``s`` is ``points[s, i]`` for ``i < own[s]``, else
    ``shared[i - own[s]]`` (:func:`systems.waypoints.waypoint_at`).

    The spider's current waypoint is ``Crowd.waypoint`` and its target
    ``Crowd.target``; :func:`systems.waypoints.set_route` changes one route,
    :func:`systems.waypoints.next_waypoints` moves on after an arrival.
    """

    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 1, 2)))
    count: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    loop_from: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    patrol: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    own: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    shared: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))

    @property
    def n_spiders(self) -> int:
        return len(self.count)
