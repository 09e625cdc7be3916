"""Wander: roaming NPC spiders that keep picking new random targets.

    arakne sim procedural --mod mods/wander.py --frames 3000
    arakne play playground --mod mods/wander.py

Adds the system ``wander`` right before ``navigate`` (which plans the way to
each new target; ``steering`` if there is no ``navigate``).  Whenever a spider gets
within ``RADIUS`` metres of its target, or has chased the same target for too
long (it may be stuck behind an obstacle: twice the time the walk should take,
plus ``GRACE`` seconds; or every ``PERIOD`` seconds if set), it gets a new target
drawn uniformly inside the terrain square (``MARGIN`` metres from the edge),
at least ``MIN_HOP`` metres away.  The draws come from one seeded generator
per spider (``numpy.random.default_rng([SEED, k])``, the k-th spider it met:
its crowd row at the start), so a run is the same every time and does not
change when other spiders are added; a spider despawned takes its generator
along (``crowd_resized``), one spawned gets a new one.
Set ``ARAKNE_WANDER_SEED`` in the environment to get another walk.

The mod takes over the level's waypoints: each new target becomes that
spider's only waypoint in the world's ``Route`` (so any steering stage follows it).  A target set from outside
(a click in ``play``) is followed until the spider gets there, then the
wandering goes on.  Per-frame work is batched numpy over the Crowd; the
Python loop runs only for the spiders that pick a target this frame.
"""

from __future__ import annotations

import os

import numpy as np
from arakne.systems.common import the_crowd, the_ground, the_route
from arakne.systems.waypoints import set_route

SEED = int(os.environ.get("ARAKNE_WANDER_SEED", "0") or 0)
RADIUS = 1.0
"""A spider this close to its target (m) picks the next one (the arrive
slow-down would otherwise creep the last metre for seconds)."""
PERIOD: float | None = None
"""Fixed seconds between new targets; None: give up after twice the walking
time at full speed plus GRACE."""
GRACE = 5.0
MARGIN = 3.0
"""Targets keep this far from the terrain's edge (m)."""
MIN_HOP = 4.0
"""A new target is at least this far from the spider (m), when it fits."""


class Wander:
    """Gives every spider a fresh random target on arrival or after ``period`` seconds."""

    name = "wander"

    def __init__(self, seed: int = SEED, *, radius: float = RADIUS, period: float | None = PERIOD,
                 margin: float = MARGIN, min_hop: float = MIN_HOP) -> None:
        self.seed = int(seed)
        self.radius = float(radius)
        self.period = None if period is None else float(period)
        self.margin, self.min_hop = float(margin), float(min_hop)
        self.picks = 0  # targets picked so far
        self._rngs: list[np.random.Generator] = []
        self._seeded = 0  # generators made so far: a spawned spider gets a fresh one, never a reused one
        self._clock = np.zeros(0)  # seconds on the current target, per spider
        self._patience = np.zeros(0)  # seconds allowed for the current target
        self._mine = np.zeros((0, 2))  # the target we last set, per spider

    def _grow(self, n: int) -> None:
        while len(self._rngs) < n:
            self._rngs.append(np.random.default_rng([self.seed, self._seeded]))
            self._seeded += 1
        if len(self._clock) < n:
            k = n - len(self._clock)
            self._clock = np.concatenate([self._clock, np.zeros(k)])
            self._patience = np.concatenate([self._patience, np.zeros(k)])
            self._mine = np.concatenate([self._mine, np.full((k, 2), np.nan)])  # nan: none yet

    def crowd_resized(self, crowd, keep, added: int) -> None:
        """Spiders went (``keep`` False) or came (``added``, at the end): the others keep their state."""
        if keep is None:
            return  # the new rows get theirs when the next frame grows the arrays
        self._grow(len(keep))
        rest = np.flatnonzero(keep)
        self._rngs = [self._rngs[i] for i in rest] + self._rngs[len(keep):]
        self._clock = np.concatenate([self._clock[:len(keep)][keep], self._clock[len(keep):]])
        self._patience = np.concatenate([self._patience[:len(keep)][keep], self._patience[len(keep):]])
        self._mine = np.concatenate([self._mine[:len(keep)][keep], self._mine[len(keep):]])

    def _draw(self, s: int, here: np.ndarray, half: float) -> np.ndarray:
        rng = self._rngs[s]
        best, best_d = here, -1.0
        for _ in range(16):  # a few tries for a far enough point; keep the farthest
            p = rng.uniform(-half, half, size=2)
            d = float(np.hypot(*(p - here)))
            if d >= self.min_hop:
                return p
            if d > best_d:
                best, best_d = p, d
        return best

    def _patience_for(self, dist, speed):
        if self.period is not None:
            return np.full(np.shape(dist), self.period)
        return 2.0 * np.asarray(dist) / np.maximum(speed, 0.1) + GRACE

    def process(self, dt: float) -> None:
        crowd = the_crowd()
        if crowd is None or crowd.n_spiders == 0:
            return
        n = crowd.n_spiders
        self._grow(n)
        clock, mine, patience = self._clock[:n], self._mine[:n], self._patience[:n]
        terrain, _ = the_ground()
        route = the_route()
        half = max(terrain.size / 2.0 - self.margin, 0.0)

        xz = crowd.pos[:, [0, 2]]
        dist = np.hypot(*(crowd.target - xz).T)
        # someone else (a click) set the target: follow it, with a fresh clock
        outside = ~np.isnan(mine[:, 0]) & np.any(crowd.target != mine, axis=1)
        clock[outside] = 0.0
        mine[outside] = crowd.target[outside]
        patience[outside] = self._patience_for(dist[outside], crowd.move_speed[outside])
        clock += dt
        due = np.isnan(mine[:, 0]) | (dist < self.radius) | (clock >= patience)

        for s in np.flatnonzero(due):  # only the spiders that pick now
            new = self._draw(int(s), xz[s], half)
            if route is not None:  # the new target becomes the spider's only waypoint
                set_route(route, crowd, int(s), new.reshape(1, 2))
            else:
                crowd.target[s] = new
                crowd.has_target[s] = True
                crowd.waypoint[s] = 0
            mine[s] = new
            clock[s] = 0.0
            patience[s] = self._patience_for(np.hypot(*(new - xz[s])), crowd.move_speed[s])
            self.picks += 1


def setup(pipeline) -> None:
    # before navigate, so a new target is planned in the frame it is picked
    anchor = "navigate" if "navigate" in pipeline else "steering" if "steering" in pipeline else None
    pipeline.add(Wander(), before=anchor)
