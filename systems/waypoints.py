"""Waypoint routes: start one, and move on to the next waypoint after an arrival.

Pure numpy on the :class:`~components.Route` and :class:`~components.Crowd`
arrays; the built-in ``steering`` stage and any steering a mod puts in its
place call :func:`next_waypoints`, so the level's routes survive a replaced
stage.  The level's waypoints are stored once (``Route.shared``), however many
spiders walk them: 16 384 spiders on 100 000 waypoints hold 1.6 MB, not 26 GB.
"""

from __future__ import annotations

import numpy as np
from arakne.components import Crowd, Route


def empty_route(n_spiders: int, shared=None) -> Route:
    """A Route for ``n_spiders`` spiders, none of them with waypoints; ``shared`` (L, 2): the level's."""
    sh = np.zeros((0, 2)) if shared is None else np.array(shared, dtype=np.float64).reshape(-1, 2)
    return Route(points=np.zeros((n_spiders, 1, 2)), count=np.zeros(n_spiders, np.int64),
                 loop_from=np.zeros(n_spiders, np.int64), patrol=np.zeros(n_spiders, bool),
                 own=np.zeros(n_spiders, np.int64), shared=sh)


def own_counts(route: Route) -> np.ndarray:
    """(S,) int64: how many waypoints of each route are the spider's own (all, when ``own`` is not kept)."""
    own = getattr(route, "own", None)
    if own is None or len(own) != route.n_spiders:
        return route.count
    return own


def set_route(route: Route, crowd: Crowd, s: int, points, loop_from: int = 0, *, shared: bool = False) -> None:
    """Give spider ``s`` the waypoints ``points`` ((n, 2) [x, z]) and send it to the first.

    With ``shared`` the route goes on with every waypoint of ``route.shared``
    after ``points`` (stored once for all).  An empty route leaves the spider
    without one (its target stays).  ``route.points`` grows when this spider's
    own points are the most so far.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(getattr(route, "own", ())) != route.n_spiders:  # a Route made without ``own``
        route.own = route.count.copy()
    if len(pts) > route.points.shape[1]:
        grown = np.zeros((route.n_spiders, len(pts), 2))
        grown[:, : route.points.shape[1]] = route.points
        route.points = grown
    route.points[s, : len(pts)] = pts
    n_shared = len(route.shared) if shared else 0
    route.own[s] = len(pts)
    route.count[s] = len(pts) + n_shared
    route.loop_from[s] = int(loop_from)
    if route.count[s]:
        crowd.target[s] = waypoint_at(route, np.array([s]), np.array([0]))[0]
        crowd.has_target[s] = True
        crowd.waypoint[s] = 0


def waypoint_at(route: Route, rows: np.ndarray, index: np.ndarray) -> np.ndarray:
    """(m, 2) waypoint ``index[i]`` of spider ``rows[i]`` (own points first, then the shared ones)."""
    rows = np.asarray(rows, np.int64)
    index = np.asarray(index, np.int64)
    own = own_counts(route)[rows]
    mine = index < own
    out = np.empty((len(rows), 2))
    out[mine] = route.points[rows[mine], index[mine]]
    if not mine.all():
        out[~mine] = route.shared[index[~mine] - own[~mine]]
    return out


def route_points(route: Route | None, s: int) -> np.ndarray:
    """Spider ``s``'s waypoints, (n, 2) [x, z] (empty without a route)."""
    if route is None or s >= route.n_spiders:
        return np.zeros((0, 2))
    own = int(own_counts(route)[s])
    count = int(route.count[s])
    mine = route.points[s, : min(own, count)]
    if count <= own:
        return mine
    return np.concatenate([mine, route.shared[: count - own]])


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
    target[rows] = waypoint_at(route, rows, nxt)


def append_routes(route: Route, new: Route) -> None:
    """Append the routes of ``new`` (its spiders sharing ``route.shared``) to ``route``, in place."""
    own_old, own_new = own_counts(route), own_counts(new)
    width = max(route.points.shape[1], new.points.shape[1])
    pad = lambda a: np.concatenate([a, np.zeros((len(a), width - a.shape[1], 2))], axis=1)  # noqa: E731
    route.points = np.concatenate([pad(route.points), pad(new.points)])
    route.count = np.concatenate([route.count, new.count])
    route.loop_from = np.concatenate([route.loop_from, new.loop_from])
    route.patrol = np.concatenate([route.patrol, new.patrol])
    route.own = np.concatenate([own_old, own_new]).astype(np.int64)


def keep_routes(route: Route, spiders: np.ndarray) -> None:
    """Keep only the routes where ``spiders`` (S,) bool is True, in place (the shared points stay)."""
    own = own_counts(route)[spiders]
    route.points = route.points[spiders]
    route.count = route.count[spiders]
    route.loop_from = route.loop_from[spiders]
    route.patrol = route.patrol[spiders]
    route.own = own.astype(np.int64)
