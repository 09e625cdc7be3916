"""Checks on the Crowd between systems: a mod's bad write is named where it happens.

Cheap enough to run after every system of every frame: one sum per array
(a sum is finite exactly when every entry is, for coordinates this small).
"""

from __future__ import annotations

import dataclasses
import math
from collections import Counter

import numpy as np

WATCHED = ("pos", "yaw", "handle", "joints", "target_pos")
"""Crowd arrays that must stay finite: the body pose, the feet and the chains."""


def nonfinite_field(crowd, names=WATCHED) -> str | None:
    """The first watched Crowd array (of ``names``) holding an inf or NaN, or None."""
    for name in names:
        a = getattr(crowd, name, None)
        if isinstance(a, np.ndarray) and a.size and not math.isfinite(float(a.sum())):
            return name
    return None


def crowd_problem(crowd) -> str | None:
    """Why the Crowd's arrays no longer line up (a mod rebound one), or None.

    Every spider array has ``n_spiders`` rows and every leg array ``n_legs``
    rows (the count most of them agree on).
    """
    names = [f.name for f in dataclasses.fields(crowd)]  # spider arrays first, legs from 'spider' on
    first_leg = names.index("spider")
    rows = [_rows(getattr(crowd, name, None)) for name in names]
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
