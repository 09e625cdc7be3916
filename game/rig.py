"""Pairs of legs on a spider of either kind: the pair layout (``legs.pairs``) or a ``legs.rig``.

``+``/``-`` in ``play``, ``Simulation.set_pairs`` and ``--pairs`` change the
number of pairs.  On a rig they add or remove the rearmost pair:

* **add**: the rearmost leg (the one whose root has the least z; the last of
  them in leg order on a tie) and its mirror across x = 0 are copied one
  spacing further back (root, rest and pole moved along -z by the distance
  between the two rearmost rows of roots, or by the leg's own root-to-rest
  reach when the rig has one row).  A rearmost leg on the centre line
  (a tail) is copied alone.  At most ``MAX_RIG_LEGS`` legs.
* **remove**: the rearmost leg and the leg mirroring it (if any) go; at
  least one leg stays.

A rig's number of pairs is ``ceil(legs / 2)``.
"""

from __future__ import annotations

import numpy as np

from arakne.game.constants import MAX_RIG_LEGS
from arakne.systems.layout import RIG_MIRROR_TOLERANCE, rig_neighbours

__all__ = ["leg_labels", "leg_pairs", "rig_add_pair", "rig_remove_pair", "with_pairs"]


def leg_pairs(spec) -> int:
    """Number of leg pairs of a spider spec (a rig's: its legs / 2, rounded up)."""
    rig = spec.legs.rig
    return int(spec.legs.pairs) if rig is None else (len(rig) + 1) // 2


def _rearmost(rig) -> tuple[int, list[int]]:
    roots = np.array([leg.root for leg in rig], dtype=np.float64)
    z = roots[:, 2]
    last = int(np.flatnonzero(z <= z.min() + 1e-12)[-1])
    opp, _, _ = rig_neighbours(roots)
    group = [last] if opp[last] < 0 else sorted([last, int(opp[last])])
    return last, group


def rig_add_pair(rig: list) -> list:
    """The rig with its rearmost pair copied one spacing further back (see the module docstring)."""
    if len(rig) >= MAX_RIG_LEGS:
        return list(rig)
    last, group = _rearmost(rig)
    roots = np.array([leg.root for leg in rig], dtype=np.float64)
    rows = np.unique(np.round(roots[:, 2] / RIG_MIRROR_TOLERANCE))
    if len(rows) >= 2:
        spacing = float(roots[:, 2][np.round(roots[:, 2] / RIG_MIRROR_TOLERANCE) == rows[1]].min()
                        - roots[last, 2])
    else:
        spacing = float(np.hypot(rig[last].rest[0] - rig[last].root[0], rig[last].rest[2] - rig[last].root[2]))
    spacing = max(spacing, 2.0 * RIG_MIRROR_TOLERANCE)
    if len(group) == 1 and abs(rig[last].root[0]) > RIG_MIRROR_TOLERANCE / 2.0:
        group = [last, -1]  # a lone side leg: add it and its mirror
    group = group[: MAX_RIG_LEGS - len(rig)]
    new = []
    for g in group:
        leg = rig[last] if g < 0 else rig[g]
        flip = -1.0 if g < 0 else 1.0

        def moved(p, flip=flip):
            return [round(flip * p[0], 6), p[1], round(p[2] - spacing, 6)]

        new.append(leg.model_copy(update={"root": moved(leg.root), "rest": moved(leg.rest),
                                          "pole": moved(leg.pole), "segments": list(leg.segments)}))
    return list(rig) + new


def rig_remove_pair(rig: list) -> list:
    """The rig without its rearmost leg and that leg's mirror (one leg at least stays)."""
    if len(rig) <= 1:
        return list(rig)
    _, group = _rearmost(rig)
    if len(group) >= len(rig):
        group = group[-1:]
    return [leg for i, leg in enumerate(rig) if i not in group]


def with_pairs(spec, pairs: int):
    """``spec`` with ``pairs`` pairs of legs: ``legs.pairs`` set, or the rig grown or cut at the back."""
    legs = spec.legs
    if legs.rig is None:
        return spec.model_copy(update={"legs": legs.model_copy(update={"pairs": int(pairs)})})
    rig = list(legs.rig)
    for _ in range(2 * MAX_RIG_LEGS):  # each turn changes the count; bounded in any case
        have = (len(rig) + 1) // 2
        if have == pairs:
            break
        grown = rig_add_pair(rig) if have < pairs else rig_remove_pair(rig)
        if len(grown) == len(rig):
            break
        rig = grown
    return spec.model_copy(update={"legs": legs.model_copy(update={"rig": rig})})


def leg_labels(roots_local) -> list[str]:
    """A name for each leg from its root in the body frame: side and place front to back (``L1``, ``R2``, ``C1``).

    L for a root left of x = 0 (+x), R right, C on the centre line (within
    half of ``RIG_MIRROR_TOLERANCE``), numbered front to back by root z on
    each side.  A pair layout gets L1, R1, L2, R2, ... in leg order.
    """
    roots = np.asarray(roots_local, dtype=np.float64).reshape(-1, 3)
    x, z = roots[:, 0], roots[:, 2]
    side = np.where(x > RIG_MIRROR_TOLERANCE / 2.0, "L", np.where(x < -RIG_MIRROR_TOLERANCE / 2.0, "R", "C"))
    out = [""] * len(roots)
    for s in ("L", "R", "C"):
        legs = np.flatnonzero(side == s)
        for k, i in enumerate(legs[np.lexsort((legs, -np.round(z[legs], 6)))]):
            out[i] = f"{s}{k + 1}"
    return out
