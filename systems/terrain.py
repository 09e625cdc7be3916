"""The ``terrain`` stage: rebuilds the heightfield when its settings change."""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import hashlib
import importlib.util
import os
import pathlib

import esper
import numpy as np

from arakne.components.ground import Terrain
from arakne.systems import jit
from arakne.systems.common import DEFAULT_DT
from arakne.systems.terrain_gen import heightfield

__all__ = ["TerrainProcessor", "regenerate", "KEPT_FIELDS"]

KEPT_FIELDS = 64
"""Noise heightfields kept on disk (the least recently made go first)."""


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
        terrain.heights = _kept_heightfield(terrain.kind, terrain.size, terrain.resolution, terrain.seed,
                                            terrain.noise)
    terrain.version += 1
    terrain.dirty = False


@functools.lru_cache(maxsize=1)
def _opensimplex_digest() -> bytes:
    """opensimplex's sources, read (not imported: it imports numba and compiles)."""
    spec = importlib.util.find_spec("opensimplex")
    h = hashlib.sha256()
    if spec is not None and spec.origin:
        for path in sorted(pathlib.Path(spec.origin).parent.glob("*.py")):
            with contextlib.suppress(OSError):
                h.update(path.name.encode() + b"\0" + path.read_bytes())
    return h.digest()


def _kept_heightfield(kind, size, resolution, seed, noise) -> np.ndarray:
    """``terrain_gen.heightfield``, kept on disk next to the kernels' cache for a noise terrain.

    The noise is opensimplex's, whose import compiles or loads its numba
    kernels (about 0.3 s); a level opened again reads its field back, the
    same bits.  The key is every setting and opensimplex's sources.
    """
    folder = jit.cache_dir()
    if kind != "noise" or folder is None:
        return heightfield(kind, size, resolution, seed, noise)
    if dataclasses.is_dataclass(noise):
        settings = dataclasses.asdict(noise)
    elif noise is None or isinstance(noise, dict):
        settings = dict(noise or {})
    else:  # anything else with the attributes: not kept
        return heightfield(kind, size, resolution, seed, noise)
    key = repr((kind, float(size), int(resolution), int(seed), sorted(settings.items()))).encode()
    name = hashlib.sha256(key + _opensimplex_digest()).hexdigest()[:24] + ".npy"
    path = folder / "terrain" / name
    try:
        heights = np.load(path, allow_pickle=False)
    except (OSError, ValueError):
        heights = None
    if heights is not None and heights.dtype == np.float64 and heights.shape == (int(resolution),) * 2:
        with contextlib.suppress(OSError):
            os.utime(path)
        return heights
    heights = heightfield(kind, size, resolution, seed, noise)
    with contextlib.suppress(OSError):
        path.parent.mkdir(exist_ok=True)
        partial = path.with_name(f".{name}.{os.getpid()}.npy")
        np.save(partial, heights, allow_pickle=False)
        os.replace(partial, path)
        kept = sorted(path.parent.glob("*.npy"), key=lambda p: p.stat().st_mtime)
        for old in kept[:-KEPT_FIELDS]:
            old.unlink()
    return heights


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
