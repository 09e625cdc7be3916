"""Leg-level components: one entity per leg carries all three."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(slots=True, frozen=True)
class Leg:
    """One IK leg of a spider (views into the Crowd).

    spider : entity id of the spider this leg belongs to.
    index : leg index in the spider, pair-major front to back (2k left, 2k+1 right).
    row : row of this leg in the Crowd's leg arrays.
    joints : (k+1, 3) float64, chain from root to tip, world space.
    lengths : (k,) float64, bone lengths root to tip.
    handle : (3,) float64, IK target of the foot (where the foot is).
    stepping : () bool, True from lift-off to landing.
    """

    spider: int
    index: int
    row: int
    joints: np.ndarray
    lengths: np.ndarray
    handle: np.ndarray
    stepping: np.ndarray

    @property
    def pair(self) -> int:
        return self.index // 2

    @property
    def side(self) -> int:
        """+1 for a left leg, -1 for a right leg."""
        return 1 if self.index % 2 == 0 else -1


@dataclass(slots=True, frozen=True)
class LegTarget:
    """Where the foot will land next: rides with the body, grounded by ray.

    position : (3,) float64, grounded target in world space.
    rest : (3,) float64, rest point in the body frame (zig-zag offset included).
    """

    position: np.ndarray
    rest: np.ndarray


@dataclass(slots=True, frozen=True)
class Pole:
    """Pole vector that bends the knee.

    position : (3,) float64, world space.
    offset : (3,) float64, from the leg root in the body frame (x left, y up, z forward).
    """

    position: np.ndarray
    offset: np.ndarray
