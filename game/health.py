"""Checks on the Crowd between systems: a mod's bad write is named where it happens.

Cheap enough to run after every system of every frame: one compiled pass over
the arrays checked (:func:`systems.finite.first_nonfinite`, a tuple of them in
one call), built once and reused while the crowd holds the same arrays.
"""

from __future__ import annotations

import dataclasses
import operator
from collections import Counter

import numpy as np
from arakne.systems import finite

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


def _is_float_array(a) -> bool:
    return isinstance(a, np.ndarray) and a.dtype.kind == "f"


class _Check:
    """The padded tuples of one list of arrays to check, valid while every source is the same object."""

    __slots__ = ("get", "sources", "labels", "offsets", "tuples", "single")

    def __init__(self, get, sources: tuple, labels: tuple):
        self.get, self.sources = get, sources
        kept = [(label, a) for label, a in zip(labels, sources) if _is_float_array(a) and a.size]
        self.labels = tuple(label for label, _ in kept)
        arrays = [a for _, a in kept]
        self.offsets = _chunks(len(arrays))
        self.tuples = [finite.padded(arrays[i:j]) for i, j in zip(self.offsets, self.offsets[1:] + [len(arrays)])]
        self.single = self.tuples[0] if len(self.tuples) == 1 else None

    def first_bad(self):
        """The label of the first array holding an inf or NaN, or None."""
        if self.single is not None:
            k = finite.first_nonfinite(self.single)
            return None if k < 0 else self.labels[k]
        for start, arrays in zip(self.offsets, self.tuples):
            k = finite.first_nonfinite(arrays)
            if k >= 0:
                return self.labels[start + k]
        return None


def _chunks(n: int) -> list[int]:
    """Where each call's arrays start, for ``n`` arrays: long tuples, then short ones for a few left over.

    Each array of a tuple costs its unboxing in the call, padding included:
    59 arrays go as 48 + 8 + 3 (64 unboxed), not 48 + 11 padded to 48 (96).
    """
    starts, i = [], 0
    while i < n:
        starts.append(i)
        left = n - i
        i += finite.LONG if left > 3 * finite.SHORT else finite.SHORT
    return starts


_checks: dict = {}
"""(id of the owner, key) -> _Check.  Its sources are held: an id reused by a new crowd never matches them."""


def _as_tuple(get):
    def sources(owner) -> tuple:
        got = get(owner)
        return got if isinstance(got, tuple) else (got,)

    return sources


def _first_bad(owner, key, get, labels):
    """The label (of ``labels``) of the first array ``get(owner)`` (a tuple) gives that holds an inf or NaN, or None."""
    check = _checks.get((id(owner), key))
    if check is not None:
        sources = check.get(owner)
        if len(sources) == len(check.sources) and all(map(operator.is_, sources, check.sources)):
            return check.first_bad()
    sources = get(owner)
    # a contiguous array is checked through a view of it; another through a copy made now
    if any(_is_float_array(a) and not (a.flags.c_contiguous and a.dtype == np.float64) for a in sources):
        return _Check(get, sources, labels).first_bad()
    if len(_checks) >= 64:  # crowds of closed simulations
        _checks.clear()
    check = _checks[(id(owner), key)] = _Check(get, sources, labels)
    return check.first_bad()


def _getter(names: tuple):
    def get(obj):
        return tuple(getattr(obj, n, None) for n in names)

    return _as_tuple(operator.attrgetter(*names)) if names else (lambda obj: ()), get


_getters: dict = {}


def _every(crowd) -> tuple:
    """The names of every float array of ``crowd`` (what :data:`EVERY` means for it)."""
    return _FIELDS.get(type(crowd)) or float_fields(crowd) and _FIELDS[type(crowd)]


def _crowd_get(crowd, names: tuple):
    """(getter of ``names`` from ``crowd``, whether the crowd has them all); a name it lacks is not checked."""
    getters = _getters.get(names)
    if getters is None:
        getters = _getters[names] = _getter(names)
    fast, slow = getters
    try:
        fast(crowd)
    except AttributeError:
        return slow, False
    return fast, True


def nonfinite_field(crowd, names=WATCHED) -> str | None:
    """The first watched Crowd array (of ``names``; :data:`EVERY`: all float arrays) holding an inf or NaN.

    None when all are finite.  One compiled call for all of them (a call per
    :data:`systems.finite.LONG` arrays) on a tuple made once while the crowd
    keeps the same arrays.
    """
    if names is not EVERY and not isinstance(names, tuple):
        names = tuple(names)
    check = _checks.get((id(crowd), names))
    if check is not None:  # the common case: the same names, the same arrays as last time
        try:
            sources = check.get(crowd)
        except AttributeError:
            sources = ()
        if len(sources) == len(check.sources) and all(map(operator.is_, sources, check.sources)):
            return check.first_bad()
    key = names
    names = tuple(_every(crowd) if names is EVERY else names)
    get, complete = _crowd_get(crowd, names)
    return _first_bad(crowd, key if complete else ("missing", key), get, names)


def _route_points(route) -> tuple:
    return (getattr(route, "points", None),)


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


def _ground_arrays(parts) -> tuple:
    terrain, obstacles = parts
    return tuple(getattr(terrain if part == "terrain" else obstacles, name, None) for part, name in GROUND_ARRAYS)


_GROUND_LABELS = tuple(f"{part}.{name}" for part, name in GROUND_ARRAYS)


def nonfinite_anywhere(crowd, terrain, obstacles, route) -> str | None:
    """Where an inf or NaN is among every float array of the crowd, the ground's arrays and the route's waypoints.

    ``crowd.NAME``, ``terrain.heights`` (or ``obstacles.boxes``...) or ``the
    route's waypoints``, the first in that order; None when all are finite.
    What :func:`nonfinite_field` with :data:`EVERY` finds, and the same for
    the ground and the route, in one search: one compiled call for
    up to :data:`systems.finite.LONG` arrays, on a tuple made once while the
    crowd, the ground and the route keep the same arrays.
    """
    names = _every(crowd)
    fast, complete = _crowd_get(crowd, names)
    parts = (terrain, obstacles)

    def get(c) -> tuple:  # holds the ground and the route: their ids in the key stay theirs
        return fast(c) + _ground_arrays(parts) + _route_points(route)

    labels = _labels.get(names)
    if labels is None:
        labels = _labels[names] = tuple(f"crowd.{n}" for n in names) + _GROUND_LABELS + ("the route's waypoints",)
    return _first_bad(crowd, ("anywhere", not complete, id(terrain), id(obstacles), id(route)), get, labels)


_labels: dict = {}
