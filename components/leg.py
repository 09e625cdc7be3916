"""Leg-level components: one entity per leg carries all three.

Handles into the batched store like :class:`~components.Body`: a leg is
found by its spider's stable id and its index, so its views stay valid while
other spiders come and go.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from arakne.components.crowd import CrowdStore


@dataclass(slots=True, frozen=True, eq=False)
class Leg:
    """One IK leg of a spider (views into the Crowd).

    store : the batched store; id : the spider's stable id.
    spider : entity id of the spider this leg belongs to.
    index : leg index in the spider, pair-major front to back (2k left, 2k+1 right).
    row : row of this leg in the Crowd's leg arrays (changes as spiders come and go).
    joints : (k+1, 3) float64, chain from root to tip, world space.
    lengths : (k,) float64, bone lengths root to tip.
    handle : (3,) float64, IK target of the foot (where the foot is).
    stepping : () bool, True from lift-off to landing.
    """

    store: CrowdStore
    id: int
    spider: int
    index: int

    @property
    def row(self) -> int:
        return self.store.leg_row(self.id, self.index)

    @property
    def joints(self) -> np.ndarray:
        c, r = self.store.crowd, self.row
        return c.joints[r, : int(c.nbones[r]) + 1]

    @property
    def lengths(self) -> np.ndarray:
        c, r = self.store.crowd, self.row
        return c.lengths[r, : int(c.nbones[r])]

    @property
    def handle(self) -> np.ndarray:
        return self.store.crowd.handle[self.row]

    @property
    def stepping(self) -> np.ndarray:
        return self.store.crowd.stepping[self.row, ...]

    @property
    def pair(self) -> int:
        return self.index // 2

    @property
    def side(self) -> int:
        """+1 for a left leg, -1 for a right leg."""
        return 1 if self.index % 2 == 0 else -1


@dataclass(slots=True, frozen=True, eq=False)
class LegTarget:
    """Where the foot will land next: rides with the body, grounded by ray.

    position : (3,) float64, grounded target in world space.
    rest : (3,) float64, rest point in the body frame (zig-zag offset included).
    """

    store: CrowdStore
    id: int
    index: int

    @property
    def position(self) -> np.ndarray:
        return self.store.crowd.target_pos[self.store.leg_row(self.id, self.index)]

    @property
    def rest(self) -> np.ndarray:
        return self.store.crowd.rest_local[self.store.leg_row(self.id, self.index)]


@dataclass(slots=True, frozen=True, eq=False)
class Pole:
    """Pole vector that bends the knee.

    position : (3,) float64, world space.
    offset : (3,) float64, from the leg root in the body frame (x left, y up, z forward).
    """

    store: CrowdStore
    id: int
    index: int

    @property
    def position(self) -> np.ndarray:
        return self.store.crowd.pole[self.store.leg_row(self.id, self.index)]

    @property
    def offset(self) -> np.ndarray:
        return self.store.crowd.pole_local[self.store.leg_row(self.id, self.index)]
