"""Stages ``grounding`` (walkers) and ``climb_grounding`` (climbers): put leg targets on a surface.

``grounding`` covers the walkers' legs only (:attr:`systems.modes.Modes.walker_legs`);
``climb_grounding`` the climbers' (:func:`systems.climb.ground`, any face).
For a walker:

Targets ride with the body frame, led by the body's velocity (and turn) so
feet land ahead instead of lagging, and are found by a ray along the body's
down direction from the body side.  A target whose way from the leg root is
cut by a solid (a wall, a hill steeper than the leg can see over) is pulled
back in front of that solid, so no target lies inside or behind it, and a
target the leg could only reach through a solid (past a drop, beyond a
crest) is pulled nearer the body.
Planted handles are re-cast vertically in place (only their height changes)
so a foot follows ground that changes under it; a foot already on a surface
only within ``GROUNDING.foot_recast`` of where it stands, so it never jumps onto another
surface over it (the top of a sphere whose side it stands on).  Past the edge of the
terrain square the ground goes on at the height of the nearest edge point, so
a target there still rides with the body (a foot stays within reach of its
root); a miss keeps the last point.
"""

from __future__ import annotations

from types import SimpleNamespace

import esper
import numpy as np

from arakne.systems import climb
from arakne.systems.arrive import wrap_angle
from arakne.systems.common import DEFAULT_DT, the_crowd, the_ground
from arakne.systems.foot_targets import cast_targets, foot_room, no_room
from arakne.systems.footing import recast_feet
from arakne.systems.ground_service import ground
from arakne.systems.ik import LIFT
from arakne.systems.modes import modes_of
from arakne.systems.params import GROUNDING, LEDGES
from arakne.systems.walker_ground import ground_walker_legs, search_walker_legs


def ground_walkers(crowd, terrain, obstacles, dt: float | None = None) -> None:
    """Ride the walkers' leg targets with the body frame and ground them (and their planted feet).

    One compiled call (:func:`systems.walker_ground.ground_walker_legs`); a
    foothold cut off by a solid or past a drop takes a second one
    (:func:`systems.walker_ground.search_walker_legs`: the searches of
    :func:`systems.foot_targets.search_targets`, then the feet).
    """
    modes = modes_of(crowd)
    legs = modes.walker_legs
    if legs.size == 0:
        return
    g = ground(terrain, obstacles)
    every = modes.every_walker
    status, points, hit, origins, roots, flags = ground_walker_legs(
        crowd, legs, every, g, dt, GROUNDING.lead_steps, GROUNDING.max_lead_turn, GROUNDING.target_clear,
        LEDGES.drop_slack, GROUNDING.on_surface, GROUNDING.foot_recast, LIFT, _foot_room())
    if status:
        # the targets are cast from the feet as they stand; the feet's re-cast comes after (as in
        # ground_walkers_unfused): a foot on a surface looks only a small window over itself
        search_walker_legs(crowd, legs, every, g, (points, hit, origins, roots, flags), GROUNDING, LEDGES, LIFT,
                           _foot_room())


_room: list = [None, None]


def _foot_room() -> np.ndarray:
    """:func:`systems.foot_targets.foot_room`, made once per ``GROUNDING`` object."""
    if _room[0] is not GROUNDING:
        _room[0], _room[1] = GROUNDING, foot_room()
    return _room[1]


def ground_walkers_unfused(crowd, terrain, obstacles, dt: float | None = None) -> None:
    """:func:`ground_walkers` as a chain of its steps (the reference its fused call gives the bits of)."""
    modes = modes_of(crowd)
    legs = modes.walker_legs
    if legs.size == 0:
        return
    points, hit, _ = cast_targets(crowd, legs, terrain, obstacles, dt)
    # a foot on a surface looks only a small window over itself: it stays put (no jump onto a
    # surface over it); any other (spawned, or its ground gone) from up to a step over itself,
    # never from inside what the foot stands on (a hip lower than a step's top)
    _recast_walker_feet(crowd, modes, terrain, obstacles)
    if modes.every_walker:
        np.copyto(crowd.target_pos, points, where=hit[:, None])
    else:
        crowd.target_pos[legs[hit]] = points[hit]


def _recast_walker_feet(crowd, modes, terrain, obstacles) -> None:
    """:func:`systems.footing.recast_feet` on the walkers' planted feet only.

    That kernel passes over the stepping legs; the climbers' legs are handed
    to it as stepping, so their rows are not touched.
    """
    if modes.every_walker:
        recast_feet(crowd, terrain, obstacles, GROUNDING.on_surface, GROUNDING.foot_recast)
        return
    skip = crowd.stepping.copy()
    skip[modes.climber_legs] = True
    view = SimpleNamespace(spider=crowd.spider, stepping=skip, handle=crowd.handle,
                           ground_normal=crowd.ground_normal, max_step_height=crowd.max_step_height,
                           pos=crowd.pos)
    recast_feet(view, terrain, obstacles, GROUNDING.on_surface, GROUNDING.foot_recast)


def ground_climbers(crowd, terrain, obstacles, dt: float | None = None) -> None:
    """The climbers' leg targets on any face (:func:`systems.climb.ground`; planted feet stay)."""
    legs = modes_of(crowd).climber_legs
    if legs.size:
        climb.ground(crowd, legs, terrain, obstacles, dt)


def ground_legs(crowd, terrain, obstacles, dt: float | None = None) -> None:
    """Both modes' grounding, walkers then climbers (what settling a fresh crowd uses)."""
    if crowd.n_legs == 0:
        return
    ground_walkers(crowd, terrain, obstacles, dt)
    ground_climbers(crowd, terrain, obstacles, dt)


def settle_feet_in_the_open(crowd, terrain, obstacles) -> None:
    """Put the planted feet of fresh legs that stand in a solid's seam on their targets (in place).

    A spawned foot is cast down from where it rests; under a post or a box
    that ray starts inside the solid and finds the ground under it, a
    foothold only reachable through the solid.  Its target was moved in
    front of the solid (:func:`cast_targets`); the foot stands there instead.
    """
    rows = np.flatnonzero(~crowd.stepping & ~crowd.climb[crowd.spider])
    if rows.size == 0:
        return
    rows = rows[no_room(crowd.handle[rows], terrain, obstacles)]
    crowd.handle[rows] = crowd.target_pos[rows]
    crowd.step_from[rows] = crowd.target_pos[rows]


class GroundingProcessor(esper.Processor):
    """Grounds the walkers' leg targets and planted feet (rows: :attr:`systems.modes.Modes.walker_legs`)."""
    writes = ("handle", "target_pos")
    """The Crowd arrays of ``health.WATCHED`` this stage may change (checked after it)."""
    name = "grounding"

    def process(self, dt: float = DEFAULT_DT) -> None:
        crowd = the_crowd()
        if crowd is None:
            return
        terrain, obstacles = the_ground()
        ground_walkers(crowd, terrain, obstacles, dt)


class ClimbGroundingProcessor(esper.Processor):
    """Finds the climbers' leg targets on any face (rows: :attr:`systems.modes.Modes.climber_legs`)."""
    writes = ("handle", "target_pos")
    """The Crowd arrays of ``health.WATCHED`` this stage may change (checked after it)."""
    idle = False
    """True after a frame in which there was no climber to move (the world skips its check)."""
    name = "climb_grounding"

    def process(self, dt: float = DEFAULT_DT) -> None:
        crowd = the_crowd()
        self.idle = crowd is None or modes_of(crowd).climber_legs.size == 0
        if self.idle:
            return
        terrain, obstacles = the_ground()
        ground_climbers(crowd, terrain, obstacles, dt)
