"""Add and remove spiders in a Crowd and a Route in place, with whole-array operations.

A spawn appends the rows of a one-spider Crowd built and settled on its own;
a despawn keeps the rows of the others.  Nobody else's state is rebuilt:
every array is concatenated or masked once, and the row references inside
the Crowd (``leg_start``, ``spider``, ``opp``, ``front``, ``back``) are
shifted or renumbered with it.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from arakne.components import Crowd, Route

#: Crowd leg arrays that hold leg rows (-1: none)
LEG_ROW_FIELDS = ("opp", "front", "back")


def _fields() -> tuple[tuple[str, ...], tuple[str, ...]]:
    names = [f.name for f in dataclasses.fields(Crowd)]
    first_leg = names.index("spider")
    return tuple(names[:first_leg]), tuple(names[first_leg:])


SPIDER_FIELDS, LEG_FIELDS = _fields()


def _pad(a: np.ndarray, axis: int, size: int) -> np.ndarray:
    """``a`` with zeros appended along ``axis`` up to ``size``."""
    if a.shape[axis] >= size:
        return a
    shape = list(a.shape)
    shape[axis] = size - a.shape[axis]
    return np.concatenate([a, np.zeros(shape, a.dtype)], axis=axis)


def _join(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rows of ``b`` after those of ``a``, trailing axes padded to the larger."""
    if a.ndim > 1:
        for ax in range(1, a.ndim):
            size = max(a.shape[ax], b.shape[ax])
            a, b = _pad(a, ax, size), _pad(b, ax, size)
    return np.concatenate([a, b.astype(a.dtype, copy=False)])


def append(crowd: Crowd, new: Crowd) -> None:
    """Append the spiders and legs of ``new`` to ``crowd`` (in place; ``new`` is used up).

    ``new`` must have the same navigation arrays (``ensure_nav_arrays``).
    """
    s0, l0 = crowd.n_spiders, crowd.n_legs
    new.leg_start = new.leg_start + l0
    new.spider = new.spider + s0
    for name in LEG_ROW_FIELDS:
        a = getattr(new, name)
        setattr(new, name, np.where(a >= 0, a + l0, -1))
    for name in SPIDER_FIELDS + LEG_FIELDS:
        setattr(crowd, name, _join(getattr(crowd, name), getattr(new, name)))
    if crowd.lengths.shape[1] + 1 != crowd.joints.shape[1]:  # one of them was padded
        k = max(crowd.lengths.shape[1], crowd.joints.shape[1] - 1)
        crowd.lengths = _pad(crowd.lengths, 1, k)
        crowd.joints = _pad(crowd.joints, 1, k + 1)


def keep(crowd: Crowd, spiders: np.ndarray) -> None:
    """Keep only the spiders where ``spiders`` (S,) bool is True, with their legs (in place)."""
    legs = spiders[crowd.spider]
    new_leg_row = np.cumsum(legs) - 1  # old leg row -> new (valid where kept)
    new_spider_row = np.cumsum(spiders) - 1
    for names, mask in ((SPIDER_FIELDS, spiders), (LEG_FIELDS, legs)):
        for name in names:
            a = getattr(crowd, name)
            if len(a) == 0 and len(mask):  # not sized yet (navigate sizes its arrays on its first frame)
                continue
            setattr(crowd, name, a[mask])
    crowd.leg_start = np.concatenate([[0], np.cumsum(crowd.leg_count)[:-1]]).astype(np.int64) \
        if crowd.n_spiders else np.zeros(0, np.int64)
    crowd.spider = new_spider_row[crowd.spider].astype(np.int64)
    for name in LEG_ROW_FIELDS:
        a = getattr(crowd, name)
        setattr(crowd, name, np.where(a >= 0, new_leg_row[np.maximum(a, 0)], -1).astype(np.int64))


def append_route(route: Route, new: Route) -> None:
    """Append the routes of ``new`` to ``route`` (in place)."""
    route.points = _join(route.points, new.points)
    route.count = np.concatenate([route.count, new.count])
    route.loop_from = np.concatenate([route.loop_from, new.loop_from])
    route.patrol = np.concatenate([route.patrol, new.patrol])


def keep_route(route: Route, spiders: np.ndarray) -> None:
    """Keep only the routes where ``spiders`` is True (in place)."""
    route.points = route.points[spiders]
    route.count = route.count[spiders]
    route.loop_from = route.loop_from[spiders]
    route.patrol = route.patrol[spiders]
