"""Waypoint routes: start one, and move on to the next waypoint after an arrival.

Pure numpy on the :class:`~components.Route` and :class:`~components.Crowd`
arrays; the built-in ``steering`` stage and any steering a mod puts in its
place call :func:`next_waypoints`, so the level's routes survive a replaced
stage.
"""

from __future__ import annotations

import numpy as np
from arakne.components import Crowd, Route


def empty_route(n_spiders: int) -> Route:
    """A Route for ``n_spiders`` spiders, none of them with waypoints."""
    return Route(points=np.zeros((n_spiders, 1, 2)), count=np.zeros(n_spiders, np.int64),
                 loop_from=np.zeros(n_spiders, np.int64), patrol=np.zeros(n_spiders, bool))


def set_route(route: Route, crowd: Crowd, s: int, points, loop_from: int = 0) -> None:
    """Give spider ``s`` the waypoints ``points`` ((n, 2) [x, z]) and send it to the first.

    An empty ``points`` leaves the spider without a route (its target stays).
    ``route.points`` grows when this route is the longest so far.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(pts) > route.points.shape[1]:
        grown = np.zeros((route.n_spiders, len(pts), 2))
        grown[:, : route.points.shape[1]] = route.points
        route.points = grown
    route.points[s, : len(pts)] = pts
    route.count[s] = len(pts)
    route.loop_from[s] = int(loop_from)
    if len(pts):
        crowd.target[s] = pts[0]
        crowd.has_target[s] = True
        crowd.waypoint[s] = 0


def route_points(route: Route | None, s: int) -> np.ndarray:
    """Spider ``s``'s waypoints, (n, 2) [x, z] (empty without a route)."""
    if route is None or s >= route.n_spiders:
        return np.zeros((0, 2))
    return route.points[s, : int(route.count[s])]


def next_waypoints(route: Route, waypoint: np.ndarray, target: np.ndarray, arrived: np.ndarray) -> None:
    """Send every spider that ``arrived`` to its next waypoint, in place.

    After the last waypoint a spider stays there (its target holds it in
    place), unless its route is a patrol of more than one waypoint: then it
    goes on at ``loop_from``.

    Parameters
    ----------
    route : Route
    waypoint : (s,) int64
        Index of each spider's current waypoint (``Crowd.waypoint``).
    target : (s, 2) float64
        Each spider's target (``Crowd.target``).
    arrived : (s,) bool
        Spiders at their target this frame.
    """
    rows = np.flatnonzero(arrived[: route.n_spiders])
    if rows.size == 0:
        return
    count = route.count[rows]
    nxt = waypoint[rows] + 1
    end = nxt >= count
    loop = end & route.patrol[rows] & (count > 1)
    nxt = np.where(loop, route.loop_from[rows], nxt)
    go = ~end | loop
    rows, nxt = rows[go], nxt[go]
    waypoint[rows] = nxt
    target[rows] = route.points[rows, nxt]
