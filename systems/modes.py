"""Locomotion modes: which spiders (and legs) walk and which climb.

Every spider is in exactly one mode, set by ``mover.climb`` (``crowd.climb``):

* a **walker** stands on top surfaces; the stages ``steering``,
  ``grounding`` and ``body`` move it (their rows are :attr:`Modes.walkers`
  and :attr:`Modes.walker_legs`);
* a **climber** walks on any face; the stages ``climb_steering``,
  ``climb_grounding`` and ``climb_body`` move it (:attr:`Modes.climbers`,
  :attr:`Modes.climber_legs`).

``navigate``, ``terrain``, ``gait`` and ``ik`` treat every leg alike.  The
split is made once and kept until ``crowd.climb`` (or the crowd's leg
layout) changes: every stage of a frame sees the same row sets.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, slots=True)
class Modes:
    """The row sets of the two locomotion modes (ascending, disjoint, together every row).

    walkers, climbers : (w,), (c,) int64, spider rows
    walker_legs, climber_legs : (wl,), (cl,) int64, leg rows
    every_walker : bool, no climber at all (``walkers`` is every spider)
    """

    walkers: np.ndarray
    climbers: np.ndarray
    walker_legs: np.ndarray
    climber_legs: np.ndarray
    every_walker: bool


_cache: dict[int, tuple] = {}
"""id(crowd) -> (its climb array, its spider array, climb's bytes, Modes).  The arrays are held (not
the crowd): while held, no other crowd can have them, so an id reused by a new crowd never matches."""


def modes_of(crowd) -> Modes:
    """The :class:`Modes` of ``crowd``, computed again only when its ``climb`` or legs changed."""
    climb = crowd.climb
    hit = _cache.get(id(crowd))
    if hit is not None:
        climb_arr, spider_arr, key, modes = hit
        if climb_arr is climb and spider_arr is crowd.spider and key == climb.tobytes():
            return modes
    modes = split(climb, crowd.spider)
    if len(_cache) >= 16:  # crowds of closed simulations
        _cache.clear()
    _cache[id(crowd)] = (climb, crowd.spider, climb.tobytes(), modes)
    return modes


def split(climb: np.ndarray, spider: np.ndarray) -> Modes:
    """The row sets for per-spider flags ``climb`` (S,) and the legs' owners ``spider`` (L,)."""
    climb = np.asarray(climb, bool)
    climbers = np.flatnonzero(climb)
    walkers = np.flatnonzero(~climb)
    if climbers.size == 0:
        legs = np.arange(len(spider))
        return Modes(walkers, climbers, legs, np.zeros(0, np.int64), True)
    on = climb[spider]
    return Modes(walkers, climbers, np.flatnonzero(~on), np.flatnonzero(on), False)


def legs_of(crowd, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The leg rows of spiders ``rows`` (ascending), and each one's (start, count) in that list.

    Returns
    -------
    legs : (l,) int64, the legs of ``rows[0]``, then of ``rows[1]``, ...
    start, count : (m,) int64, spider ``rows[i]``'s legs are ``legs[start[i] : start[i] + count[i]]``
    """
    count = crowd.leg_count[rows]
    if len(rows) == crowd.n_spiders:  # every spider (rows is 0..s-1)
        return np.arange(crowd.n_legs), crowd.leg_start, count
    start = np.zeros(len(rows), np.int64)
    np.cumsum(count[:-1], out=start[1:])
    legs = np.repeat(crowd.leg_start[rows] - start, count) + np.arange(int(count.sum()))
    return legs, start, count
