"""Stages ``steering`` (walkers) and ``climb_steering`` (climbers): toward each target, then the next waypoint."""

from __future__ import annotations

import esper
import numpy as np

from arakne.systems import climb
from arakne.systems.arrive import arrive
from arakne.systems.avoid import avoid_velocities, body_radius, keep_apart, keep_clear
from arakne.systems.common import DEFAULT_DT, the_crowd, the_ground, the_route
from arakne.systems.waypoints import next_waypoints
from arakne.systems.frames import forward_on
from arakne.systems.modes import modes_of
from arakne.systems.params import STEERING
from arakne.systems.walker_steer import SERIAL_MOST, moves_on, steer_walkers


def clear_climbers(crowd, climbers: np.ndarray, before: dict, dt: float) -> None:
    """Climbers keep clear of the other spiders too (after :func:`systems.climb.steer` moved them).

    On level ground a climber's move is bent round the others like a
    walker's; anywhere, a move that would bring two bodies into contact is
    taken back (a climber then keeps its whole pose of the frame before,
    ``before`` as saved by :func:`systems.climb.save_bodies`), so a climber
    never walks into a walker, nor a walker into a climber that has just moved.
    """
    old = crowd.last_pos[:, [0, 2]]
    new = crowd.pos[:, [0, 2]]
    radius = body_radius(crowd.size)
    ground = np.zeros(crowd.n_spiders, bool)
    ground[climbers] = crowd.avoid[climbers] & (crowd.up[climbers, 1] > STEERING.ground_up_y)
    if ground.any():
        vel = avoid_velocities(old, (new - old) / dt, radius, crowd.move_speed, ground)
        new = np.where(ground[:, None], old + vel * dt, new)
    moved, held = keep_apart(old, new, radius)
    go = ground & ~held
    crowd.pos[go, 0], crowd.pos[go, 2] = moved[go, 0], moved[go, 1]
    walkers = held & ~crowd.climb
    crowd.pos[walkers, 0], crowd.pos[walkers, 2] = old[walkers, 0], old[walkers, 1]
    crowd.speed[walkers] = 0.0
    back = held[climbers]
    if back.any():
        climb.restore_bodies(crowd, climbers[back], {k: v[back] for k, v in before.items()})
        crowd.speed[climbers[back]] = 0.0


def steer_unfused(crowd, modes, dt: float, half: float) -> np.ndarray:
    """The ``steering`` stage's steps one array at a time (:func:`systems.walker_steer.steer_walkers` fuses them).

    Moves the walkers (``modes.walkers``) in ``crowd``; returns (s,) bool, the
    walkers that arrived (at their final target, or stopped by a crowd there).
    The stage takes this way for crowds whose avoidance runs in parallel.
    """
    w = slice(None) if modes.every_walker else modes.walkers
    planned = len(crowd.corner) == crowd.n_spiders  # the navigate stage ran
    # every spider's wanted move: the avoidance below bends the walkers' round all of them
    new_xz, new_yaw, speed, arrived = arrive(
        crowd.pos, crowd.yaw, crowd.corner if planned else crowd.target, crowd.has_target,
        crowd.move_speed, crowd.slow_distance, crowd.stop_distance, crowd.turn_speed, dt,
        final=crowd.corner_final if planned else None,
        facing=crowd.facing if len(crowd.facing) == crowd.n_spiders else None)
    if crowd.avoid.any():
        aim = crowd.corner if planned else crowd.target
        new_xz, crowded = keep_clear(crowd, new_xz, dt, aim, crowd.corner_final if planned else None)
        arrived |= crowded  # others stand on the target: this is as near as it gets
    crowd.pos[w, 0] = np.clip(new_xz[w, 0], -half, half)
    crowd.pos[w, 2] = np.clip(new_xz[w, 1], -half, half)
    crowd.yaw[w] = new_yaw[w]
    crowd.forward[w] = forward_on(crowd.up[w], new_yaw[w], crowd.forward[w])  # the heading, in the body plane
    crowd.speed[w] = speed[w]
    if not modes.every_walker:
        arrived[modes.climbers] = False
    return arrived


def steer_fused(crowd, dt: float, half: float) -> tuple[np.ndarray, int]:
    """:func:`steer_unfused` in one compiled call (:func:`systems.walker_steer.steer_walkers`); and how many arrived.

    For crowds of at most :data:`systems.walker_steer.SERIAL_MOST` spiders.
    """
    n = crowd.n_spiders
    planned = len(crowd.corner) == n  # the navigate stage ran
    facing = crowd.facing
    has_facing = len(facing) == n
    return steer_walkers(crowd.pos, crowd.yaw, crowd.corner if planned else crowd.target, crowd.has_target,
                         crowd.move_speed, crowd.slow_distance, crowd.stop_distance, crowd.turn_speed, float(dt),
                         crowd.corner_final if planned else crowd.has_target, planned,
                         facing if has_facing else crowd.yaw, has_facing, crowd.avoid, crowd.size, crowd.up,
                         crowd.forward, crowd.speed, crowd.climb, half)


class SteeringProcessor(esper.Processor):
    """Moves every walker toward its target (xz and yaw only; ``body`` sets y).

    Rows: the walkers (:attr:`systems.modes.Modes.walkers`); climbers are
    left to ``climb_steering``.  The avoidance sees every spider: a climber
    enters it as the walk straight at its target it would take (the others
    keep clear of that), its own move is ``climb_steering``'s.

    The frame is one compiled call (:func:`steer_fused`); a crowd whose
    avoidance runs in parallel takes the same steps one by one
    (:func:`steer_unfused`), with the same bits.

    The waypoints are data, the world's :class:`~components.Route` (filled
    from the level), so a steering stage a mod puts in this one's place reads
    the same routes with :func:`systems.waypoints.next_waypoints`.
    """
    writes = ("pos", "yaw", "target")  # target: next_waypoints
    """The Crowd arrays of ``health.WATCHED`` this stage may change (checked after it)."""

    name = "steering"

    def process(self, dt: float = DEFAULT_DT) -> None:
        crowd = the_crowd()
        if crowd is None or crowd.n_spiders == 0:
            return
        modes = modes_of(crowd)
        if modes.walkers.size == 0:
            return
        n = crowd.n_spiders
        half = the_ground()[0].size / 2.0  # the body never leaves the terrain square
        if n > SERIAL_MOST:  # the avoidance runs in parallel: the steps one by one
            arrived = steer_unfused(crowd, modes, dt, half)
        else:
            arrived, count = steer_fused(crowd, dt, half)
            if not count:
                return
        route = the_route()
        if route is not None and moves_on(arrived, crowd.waypoint, route.count, route.patrol):
            next_waypoints(route, crowd.waypoint, crowd.target, arrived)


class ClimbSteeringProcessor(esper.Processor):
    """Moves every climber over the faces toward its target (:func:`systems.climb.steer`).

    Rows: the climbers (:attr:`systems.modes.Modes.climbers`).  Then, with
    avoidance on, :func:`clear_climbers`: a climber on level ground is bent
    round the others, and any move of this frame (a walker's too) that would
    bring a body into contact with another is taken back.
    """
    writes = ("pos", "yaw", "target")  # target: next_waypoints
    """The Crowd arrays of ``health.WATCHED`` this stage may change (checked after it)."""

    name = "climb_steering"
    idle = False
    """True after a frame in which there was no climber to move (the world skips its check)."""

    def process(self, dt: float = DEFAULT_DT) -> None:
        crowd = the_crowd()
        self.idle = crowd is None or crowd.n_spiders == 0 or modes_of(crowd).climbers.size == 0
        if self.idle:
            return
        climbers = modes_of(crowd).climbers
        before = climb.save_bodies(crowd, climbers)  # the pose a climber keeps if its move is taken back
        arrived = np.zeros(crowd.n_spiders, bool)
        arrived[climbers] = climb.steer(crowd, climbers, dt, *the_ground())
        if crowd.avoid.any() and crowd.n_spiders > 1:
            clear_climbers(crowd, climbers, before, dt)
        route = the_route()
        if route is not None and arrived.any():
            next_waypoints(route, crowd.waypoint, crowd.target, arrived)
