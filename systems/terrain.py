"""The ``terrain`` stage: rebuilds the heightfield when its settings change."""

from __future__ import annotations

import esper
import numpy as np

from arakne.components.ground import Terrain
from arakne.systems.common import DEFAULT_DT
from arakne.systems.terrain_gen import heightfield

__all__ = ["TerrainProcessor", "regenerate"]


def regenerate(terrain: Terrain) -> None:
    """Rebuild ``terrain.heights`` from its settings, bump ``version``, clear ``dirty``.

    A ``heightmap`` terrain gets its own grid (``terrain.grid``) back; one
    without a grid yet (switched to ``heightmap`` in the inspector) keeps the
    ground it has, which becomes its grid.
    """
    if terrain.kind == "heightmap":
        if terrain.grid is None:
            terrain.grid = np.array(terrain.heights, dtype=np.float64)
        terrain.heights = np.array(terrain.grid, dtype=np.float64)
        terrain.resolution = int(terrain.heights.shape[0])
    else:
        terrain.heights = heightfield(terrain.kind, terrain.size, terrain.resolution, terrain.seed,
                                      terrain.noise)
    terrain.version += 1
    terrain.dirty = False


class TerrainProcessor(esper.Processor):
    """Regenerates ``Terrain.heights`` of every ground entity whose ``dirty`` flag is set.

    After a rebuild ``version`` is incremented (consumers such as the renderer
    compare it to know when to re-upload the mesh) and ``dirty`` is cleared.
    """
    writes = ()
    """The Crowd arrays of ``health.WATCHED`` this stage may change (checked after it)."""

    def process(self, dt: float = DEFAULT_DT) -> None:
        for _ent, terrain in esper.get_component(Terrain):
            if terrain.dirty:
                regenerate(terrain)
