"""Ground components: the terrain heightfield and the obstacle colliders."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(slots=True)
class NoiseSettings:
    """Parameters of the layered simplex noise (the report's NoiseTuner)."""

    amplitude: float = 1.0
    frequency: float = 0.08
    octaves: int = 4
    persistence: float = 0.5
    lacunarity: float = 2.0
    min_value: float = 0.0
    strength: float = 1.0
    offset: tuple[float, float] = (0.0, 0.0)


@dataclass(slots=True)
class Terrain:
    """The ground heightfield.

    heights : (resolution, resolution) float64, row = z, column = x, spanning
        the square [-size/2, size/2]^2.  A plane is a 2x2 field of zeros.
    version : bumped by the terrain stage each time ``heights`` is rebuilt
        (and by ``systems.ground_data.changed`` after an in-place edit); data
        derived from it is kept per version (docs/architecture.md, "Ground data changes").
    dirty : set True (after changing settings) to ask for a rebuild.
    grid : (R, R) float64 or None, the game's own heightfield of a
        ``heightmap`` terrain (what a rebuild restores); None otherwise.
    """

    kind: str = "plane"
    size: float = 40.0
    resolution: int = 128
    seed: int = 0
    noise: NoiseSettings = field(default_factory=NoiseSettings)
    heights: np.ndarray = field(default_factory=lambda: np.zeros((2, 2)))
    version: int = 0
    dirty: bool = True
    grid: np.ndarray | None = None


def _empty(width: int) -> np.ndarray:
    return np.zeros((0, width))


@dataclass(slots=True)
class Obstacles:
    """All obstacle colliders, as arrays per shape (all are walkable ground).

    boxes : (nb, 7) float64, rows [cx, cy, cz, hx, hy, hz, yaw] (half sizes, radians).
    ramps : (nr, 7) float64, same layout; the solid rises along local +z from
        the bottom face (at local z = -hz) to the top face (at local z = +hz).
    spheres : (ns, 4) float64, rows [cx, cy, cz, r].
    cylinders : (nc, 5) float64, rows [cx, cy, cz, r, half_height], axis +y.
    version : bumped by ``systems.ground_data.changed`` (call it after editing
        the arrays in place): the kernels' packed copy is rebuilt only when it
        changes or an array is replaced (docs/architecture.md, "Ground data changes").
    """

    boxes: np.ndarray = field(default_factory=lambda: _empty(7))
    ramps: np.ndarray = field(default_factory=lambda: _empty(7))
    spheres: np.ndarray = field(default_factory=lambda: _empty(4))
    cylinders: np.ndarray = field(default_factory=lambda: _empty(5))
    version: int = 0
