"""Arakne: procedural locomotion for legged creatures in esper games.

The code lives in the checkout's top-level folders and installs under this one
name: ``arakne.components``, ``arakne.systems``, ``arakne.game``,
``arakne.levels``, ``arakne.mods``, ``arakne.benchmarks``.
"""

__version__ = "0.2.0"

import os as _os

# numba's parallel kernels run on OpenMP threads, which by default spin while
# they wait for work.  On a machine whose cores are busy (other processes, or a
# software OpenGL rasteriser in the same process) the spinning threads steal
# the time the working ones need: measured on 2 shared cores, a frame of 100 or
# 1 000 spiders took about twice the wall time and three times the CPU time.
# Passive waiting (threads sleep when idle) is read once, when the OpenMP
# runtime starts, so it is set before any kernel runs; a user's own setting wins.
_os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

#: the public names (DESIGN §8), imported on first use so that ``import arakne``
#: stays light (no numba kernels, pygame, OpenGL or plotting until a name is used)
_PUBLIC = {
    "Simulation": "arakne.game.world",
    "SystemFailure": "arakne.game.world",
    "Pipeline": "arakne.game.pipeline",
    "load_level": "arakne.game.level",
    "parse_level": "arakne.game.level",
    "validate_all": "arakne.game.level",
    "level_schema": "arakne.game.level",
    "Level": "arakne.game.level",
    "SpiderSpec": "arakne.game.level",
    "UserError": "arakne.game.errors",
    "SimulationClosed": "arakne.game.api_checks",
    "EVENTS": "arakne.game.events",
    "Body": "arakne.components",
    "Mover": "arakne.components",
    "Leg": "arakne.components",
    "LegTarget": "arakne.components",
    "Pole": "arakne.components",
    "Terrain": "arakne.components",
    "Obstacles": "arakne.components",
    "NoiseSettings": "arakne.components",
    "Crowd": "arakne.components",
    "CrowdStore": "arakne.components",
    "Route": "arakne.components",
    "Owner": "arakne.components",
    "DEFAULT_DT": "arakne.game.constants",
    "MAX_SPIDERS": "arakne.game.constants",
}

__all__ = ["__version__", *_PUBLIC]


def __getattr__(name: str):
    module = _PUBLIC.get(name)
    if module is None:
        raise AttributeError(f"module 'arakne' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # once found, a plain attribute
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_PUBLIC))
