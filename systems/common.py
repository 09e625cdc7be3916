"""Small esper look-ups shared by the built-in processors."""

from __future__ import annotations

import esper
import numpy as np
from arakne.components import Crowd, Obstacles, Route, Terrain


def the_crowd() -> Crowd | None:
    """The world's batched spider/leg store (one per world), or None."""
    for _, crowd in esper.get_component(Crowd):
        return crowd
    return None


def the_route() -> Route | None:
    """The world's waypoint routes (on the crowd's entity), or None."""
    for _, route in esper.get_component(Route):
        return route
    return None


def the_ground() -> tuple[Terrain, Obstacles]:
    """The ground entity's terrain and obstacles (a flat plane if there is none)."""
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
