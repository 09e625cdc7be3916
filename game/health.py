"""Checks on the Crowd between systems: a mod's bad write is named where it happens.

Cheap enough to run after every system of every frame: one sum per array
(a sum is finite exactly when every entry is, for coordinates this small).
"""

from __future__ import annotations

import dataclasses
import math
from collections import Counter

import numpy as np

WATCHED = ("pos", "yaw", "handle", "joints", "target_pos", "target")
"""Crowd arrays that must stay finite: the body pose, the feet, the chains and the targets."""

EVERY = None
"""``names`` of :func:`nonfinite_field` for every float array of the Crowd (a mod's system is checked on all:
a setting it wrote, ``move_speed`` or ``step_gap``, reaches the kernels too)."""


_FIELDS: dict[type, tuple[str, ...]] = {}


def float_fields(crowd) -> tuple[str, ...]:
    """The names of the Crowd's float arrays, in field order (the field list is read once a class)."""
    names = _FIELDS.get(type(crowd))
    if names is None:
        names = _FIELDS[type(crowd)] = tuple(f.name for f in dataclasses.fields(crowd))
    return tuple(n for n in names if getattr(getattr(crowd, n, None), "dtype", None) is not None
                 and getattr(crowd, n).dtype.kind == "f")


def _finite_sum(a) -> bool:
    return not isinstance(a, np.ndarray) or a.dtype.kind != "f" or not a.size or math.isfinite(a.sum())


def nonfinite_field(crowd, names=WATCHED) -> str | None:
    """The first watched Crowd array (of ``names``; :data:`EVERY`: all float arrays) holding an inf or NaN.

    None when all are finite.  One sum an array: the sum of finite values this
    small is finite, one inf or NaN makes it so.  A sum that overflows (values
    near 1e308, which nothing here writes) is looked at entry by entry.
    """
    if names is EVERY:
        names = _FIELDS.get(type(crowd)) or float_fields(crowd) and _FIELDS[type(crowd)]
    for name in names:
        a = getattr(crowd, name, None)
        if not _finite_sum(a) and not np.isfinite(a).all():
            return name
    return None


def nonfinite_route(route) -> bool:
    """True when a route's waypoints hold an inf or NaN (a mod wrote them; steering copies them to targets)."""
    pts = getattr(route, "points", None)
    return isinstance(pts, np.ndarray) and pts.size > 0 and pts.dtype.kind == "f" \
        and not math.isfinite(float(pts.sum())) and not bool(np.isfinite(pts).all())


NAV_ARRAYS = ("path", "path_len", "path_next", "corner", "corner_final", "unreachable", "distance_walked",
              "walk_from")
"""Crowd arrays the navigate stage sizes on its first frame (empty before: a run that failed first)."""


def crowd_problem(crowd) -> str | None:
    """Why the Crowd's arrays no longer line up (a mod rebound one), or None.

    Every spider array has ``n_spiders`` rows and every leg array ``n_legs``
    rows (the count most of them agree on).
    """
    names = [f.name for f in dataclasses.fields(crowd)]  # spider arrays first, legs from 'spider' on
    first_leg = names.index("spider")
    rows = [_rows(getattr(crowd, name, None)) for name in names]
    if all(rows[names.index(n)] == 0 for n in NAV_ARRAYS if n in names):  # navigate never ran: not made yet
        names, rows = ([n for n in names if n not in NAV_ARRAYS],
                       [r for n, r in zip(names, rows) if n not in NAV_ARRAYS])
        first_leg = names.index("spider")
    spider_rows = Counter(rows[:first_leg]).most_common(1)[0][0]  # one rebound array is outvoted
    leg_rows = Counter(rows[first_leg:]).most_common(1)[0][0]
    for i, name in enumerate(names):
        want = spider_rows if i < first_leg else leg_rows
        got = rows[i]
        if got != want:
            return (f"crowd array {name!r} has {'no rows' if got is None else f'{got} rows'}, "
                    f"expected {want} (replaced by a mod? write into the arrays in place)")
    return None


def _rows(a) -> int | None:
    return len(a) if isinstance(a, np.ndarray) and a.ndim >= 1 else None


GROUND_ARRAYS = (("terrain", "heights"), ("obstacles", "boxes"), ("obstacles", "ramps"),
                 ("obstacles", "spheres"), ("obstacles", "cylinders"))


def nonfinite_ground(terrain, obstacles) -> str | None:
    """``terrain.heights`` or ``obstacles.boxes``... when it holds an inf or NaN (a mod or a caller wrote it)."""
    parts = {"terrain": terrain, "obstacles": obstacles}
    for part, name in GROUND_ARRAYS:
        a = getattr(parts[part], name, None)
        if isinstance(a, np.ndarray) and a.size and a.dtype.kind == "f" and not math.isfinite(float(a.sum())):
            if not np.isfinite(a).all():
                return f"{part}.{name}"
    return None
