"""Wave gait: legs step in a ripple from back to front, one leg per side at a time.

    arakne sim playground --mod mods/wave_gait.py
    arakne play playground --mod mods/wave_gait.py

Replaces the ``gait`` stage (same name, same slot: after ``grounding``, before
``body``).  (The built-in gait has a wave of its own on its rhythm, the level
key ``gait.order: "wave"``; this mod is the example of a gait of one's own: it
steps on lags, not on the rhythm, and never gallops.)  The built-in gait lets any leg step whose neighbours are planted;
this one is the slow, stable metachronal "wave" of many-legged animals:

* on each side only one leg is in the air at a time;
* each side has a turn pointer running back to front (hind pair first, then
  the pair in front, ..., the front pair, then the hind pair again); the two
  sides are half a cycle apart;
* a leg starts a step when it is the first leg from the pointer, in that
  order, that lags its target by more than its ``step_gap`` (the leg whose
  turn it is already by ``EAGER`` x ``step_gap``), no leg on its side is in the
  air and its opposite leg is planted.  If both legs of a pair would start
  together, the one lagging more goes (ties: the left one).

So the gait invariant always holds: no pair and no same-side neighbours are
in the air together.  Only the choice is this mod's: ``WaveGait`` subclasses
the built-in ``GaitProcessor`` and overrides ``choose``, so lift-off, the step
count, the arc (speed-up when a foot lags) and keeping a swinging foot above
the ground are the built-in ones (``arakne.systems.gait.step_legs``).
Everything is batched numpy over all legs of all spiders (no per-leg loop).
"""

from __future__ import annotations

import numpy as np
from arakne.systems.gait import GaitProcessor

EAGER = 0.6
"""The leg whose turn it is may start at this fraction of its step gap."""


class WaveGait(GaitProcessor):
    """Drop-in replacement of the ``gait`` stage (see the module docstring)."""

    name = "gait"

    def __init__(self, eager: float = EAGER) -> None:
        self.eager = float(eager)
        self._crowd = None
        self._ptr = np.zeros(0, dtype=np.int64)  # per (spider, side): pair index whose turn it is

    def _reset(self, crowd) -> None:
        pairs = crowd.leg_count // 2
        ptr = np.empty(2 * crowd.n_spiders, dtype=np.int64)
        ptr[0::2] = pairs - 1  # left side starts at the hind pair
        ptr[1::2] = (pairs - 1 - pairs // 2) % np.maximum(pairs, 1)  # right: half a cycle later
        self._ptr = ptr
        self._crowd, self._n = crowd, crowd.n_legs

    def choose(self, crowd, lag: np.ndarray) -> np.ndarray:
        """The legs that start a step this frame (and advance the pointers)."""
        if crowd is not self._crowd or crowd.n_legs != self._n:
            self._reset(crowd)  # first frame, or play's +/- rebuilt the legs
        stepping, opp = crowd.stepping, crowd.opp
        side = crowd.index % 2
        pair = crowd.index // 2
        group = 2 * crowd.spider + side  # one group per side of each spider
        pairs = (crowd.leg_count // 2)[crowd.spider]
        order = (self._ptr[group] - pair) % pairs  # 0 = its turn, 1 = next, ...

        busy = np.zeros(len(self._ptr), dtype=bool)
        busy[group[stepping]] = True
        gap = np.maximum(crowd.step_gap, 1e-9)
        want = ~stepping & (lag > gap * np.where(order == 0, self.eager, 1.0)) & ~busy[group]

        big = np.iinfo(np.int64).max
        first = np.full(len(self._ptr), big, dtype=np.int64)
        np.minimum.at(first, group, np.where(want, order, big))
        start = want & (order == first[group]) & ~stepping[opp]
        # both legs of a pair at once: the one lagging more goes, ties to the left
        rel = lag / gap
        clash = start & start[opp]
        start &= ~(clash & ((rel < rel[opp]) | ((rel == rel[opp]) & (side == 1))))

        rows = np.flatnonzero(start)
        self._ptr[group[rows]] = (pair[rows] - 1) % pairs[rows]  # next one forward, wraps to the back
        return start


def setup(pipeline) -> None:
    pipeline.replace("gait", WaveGait())
