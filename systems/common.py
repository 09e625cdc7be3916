"""Small esper look-ups shared by the built-in processors.

A processor finds its data through :func:`the_crowd` and :func:`the_ground`.
While a :class:`~arakne.game.pipeline.Pipeline` runs one of its systems it
binds them to *its* simulation's entities (:func:`bound_to`), so two
simulations sharing one esper world each drive their own spiders; unbound
(a processor you call yourself) they return the first of the world.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass

import esper
import numpy as np
from arakne.components import Crowd, Obstacles, Route, Terrain

DEFAULT_DT = 1.0 / 60.0
"""The fixed time step (s) a processor uses when called without one,
e.g. by a plain ``esper.process()``."""


@dataclass(frozen=True, slots=True)
class Home:
    """The entities one simulation's systems work on: its Crowd and its ground."""

    crowd_entity: int
    ground_entity: int


_home: ContextVar[Home | None] = ContextVar("arakne_home", default=None)


@contextmanager
def bound_to(home: Home | None) -> Iterator[None]:
    """Within the block, :func:`the_crowd`/:func:`the_ground` read ``home``'s entities."""
    token = _home.set(home)
    try:
        yield
    finally:
        _home.reset(token)


def _on_crowd_entity(kind):
    """The running simulation's ``kind`` component on its crowd's entity (else the world's first), or None."""
    home = _home.get()
    if home is not None:
        return esper.try_component(home.crowd_entity, kind)
    for _, found in esper.get_component(kind):
        return found
    return None


def the_crowd() -> Crowd | None:
    """The batched spider/leg store of the running simulation (or the world's first), or None."""
    return _on_crowd_entity(Crowd)


def the_route() -> Route | None:
    """The waypoint routes of the running simulation (on its crowd's entity), or None."""
    return _on_crowd_entity(Route)


def the_ground() -> tuple[Terrain, Obstacles]:
    """The ground's terrain and obstacles (a flat plane if there is none)."""
    home = _home.get()
    if home is not None:
        found = esper.try_components(home.ground_entity, Terrain, Obstacles)
        if found is not None:
            return found
    else:
        for _, (terrain, obstacles) in esper.get_components(Terrain, Obstacles):
            return terrain, obstacles
    return Terrain(dirty=False), Obstacles()


def ray_origins_y(crowd: Crowd, ref_y, legs=None, rise=None):
    """Height a down ray starts from: ``rise`` over ``ref_y``, never above the hip.

    ``rise`` defaults to each leg's ``max_step_height``.  Capping at the root
    (body centre) height keeps a foot from being placed on a bar the body
    ducks under; the terrain is a floor, so a ray starting below it still
    finds it.
    """
    rows = slice(None) if legs is None else legs
    hip = crowd.pos[crowd.spider[rows], 1]
    return np.minimum(ref_y + (crowd.max_step_height[rows] if rise is None else rise), hip)
