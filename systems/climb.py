"""Climbing spiders (``mover.climb``): the kernels of the climbing stages, for walking on any face.

The stages ``climb_steering``, ``climb_grounding`` and ``climb_body`` call
these on the climbers' rows only (:mod:`systems.modes`); the walker stages
never see a climber.  ``gait`` treats every leg alike, with the climbers'
own lift direction, stretch rule and swing guard from here:

* :func:`steer` moves the body along its own forward in the face's plane,
  heading over the faces toward the [x, z] target (up a wall when the target
  is behind it, down the far side when it is in front);
* :func:`ground` finds each leg's target with the corner, down and bent rays
  of :func:`systems.surface.footholds`; planted feet stay where they are;
* :func:`swing` lifts stepping feet along the body's up and keeps them out of
  solids;
* :func:`place` turns up toward the face under the feet (the planted-feet
  plane and the faces' normals, and a forward probe that starts rolling onto
  a face ahead; past a rim, the nearest surface's normal: it rolls round),
  keeps ``default_height`` along up over the mean foot, lifts the body out
  of any solid (an edge it wraps round), and holds a body that would pull a
  planted foot out of its leg's reach until that foot has stepped.
"""

from __future__ import annotations

import numpy as np

from arakne.systems.arrive import arrive_speed
from arakne.systems.frames import MAX_TURN, body_to_world, plane_normals, turn_toward
from arakne.systems import ground_service
from arakne.systems.surface import (body_clearance, box_surface_samples, face_heading, footholds,
                                    probe_normal, push_out, rotate_in_plane, transport)
from arakne.systems.modes import legs_of, modes_of
from arakne.systems.params import BODY, CLIMB, GROUNDING


def _yaw_of(forward: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    horiz = np.hypot(forward[:, 0], forward[:, 2]) > 1e-6
    return np.where(horiz, np.arctan2(forward[:, 0], forward[:, 2]), yaw)


# -- steering -----------------------------------------------------------------------------

def target_tops(crowd, rows: np.ndarray, terrain, obstacles) -> np.ndarray:
    """(m,) height of the topmost surface at each target's [x, z]: where the target is."""
    tgt = crowd.target[rows]
    o = np.stack([tgt[:, 0], np.full(len(rows), CLIMB.top_probe_y), tgt[:, 1]], axis=1)
    p, hit, _ = ground_service.ground(terrain, obstacles).down(o)
    return np.where(hit, p[:, 1], -np.inf)


def steer(crowd, rows: np.ndarray, dt: float, terrain=None, obstacles=None) -> np.ndarray:
    """Move climbing spiders ``rows`` along their forward over the faces; (m,) arrived.

    Upside down the spider walks straight on to the rim (the target lies on
    a face above).  It arrives only standing on a face level with the top
    surface at the target's [x, z].
    """
    pos, up, fwd = crowd.pos[rows], crowd.up[rows], crowd.forward[rows]
    tgt = crowd.target[rows]
    dxz = np.hypot(tgt[:, 0] - pos[:, 0], tgt[:, 1] - pos[:, 2])
    keep = up[:, 1] < CLIMB.ceiling_up_y
    heading = face_heading(pos, up, fwd, tgt, keep)
    ts = crowd.turn_speed[rows]
    max_turn = np.where(ts > 0.0, ts * dt, np.pi)
    onto = up[:, 1] > CLIMB.arrive_up_y
    dist = np.where(onto, dxz, np.maximum(dxz, crowd.slow_distance[rows]))
    speed = arrive_speed(dist, crowd.move_speed[rows], crowd.slow_distance[rows],
                         crowd.stop_distance[rows])
    active = crowd.has_target[rows]
    moving = active & (speed > 0.0)
    new_fwd, err = rotate_in_plane(fwd, heading, up, max_turn)
    new_fwd = np.where(moving[:, None], new_fwd, fwd)
    speed = np.where(moving, speed * np.maximum(np.cos(err), 0.0), 0.0)
    crowd.forward[rows] = new_fwd
    crowd.yaw[rows] = _yaw_of(new_fwd, crowd.yaw[rows])
    crowd.pos[rows] = pos + new_fwd * (speed * dt)[:, None]
    crowd.speed[rows] = speed
    arrived = active & onto & (dxz < crowd.stop_distance[rows])
    if terrain is not None and arrived.any():
        top = target_tops(crowd, rows, terrain, obstacles)
        level = pos[:, 1] - crowd.default_height[rows] - top
        arrived &= np.abs(level) < crowd.max_step_height[crowd.leg_start[rows]]
    return arrived


# -- grounding ------------------------------------------------------------------------------

def ground(crowd, legs: np.ndarray, terrain, obstacles, dt: float | None) -> None:
    """Targets of the climbing legs ``legs`` on any face (planted feet are left alone)."""
    if legs.size == 0:
        return
    sp = crowd.spider[legs]
    pos, up, fwd = crowd.pos, crowd.up, crowd.forward
    rest = body_to_world(pos, up, fwd, crowd.rest_local[legs], sp)
    if dt is not None and dt > 0.0:
        vel = (pos[sp] - crowd.last_pos[sp]) / dt
        vel -= np.sum(vel * up[sp], axis=1, keepdims=True) * up[sp]
        lead = vel * (GROUNDING.lead_steps * 2.0 * crowd.step_gap[legs] / np.maximum(crowd.leg_speed[legs], 1e-6))[:, None]
        cap = 0.25 * crowd.reach[legs]
        ln = np.linalg.norm(lead, axis=1)
        rest = rest + lead * (np.minimum(ln, cap) / np.maximum(ln, 1e-12))[:, None]
    roots = body_to_world(pos, up, fwd, crowd.root_local[legs], sp)
    h0 = crowd.default_height[sp]
    centre = pos[sp] - up[sp] * h0[:, None]
    back = centre - rest
    back -= np.sum(back * up[sp], axis=1, keepdims=True) * up[sp]
    across = np.linalg.norm(back, axis=1)
    inward = back / np.maximum(across, 1e-9)[:, None]
    rise = np.minimum(crowd.max_step_height[legs], h0)
    depth = crowd.max_step_height[legs]
    points, normals, hit = footholds(roots, rest, up[sp], inward, rise, depth, across, terrain, obstacles)
    # a foothold out of the leg's reach (found past a gap or round a far rim) is no target: a
    # foot landing there would be let go of at once
    hit &= np.linalg.norm(points - roots, axis=1) <= crowd.reach[legs]
    crowd.target_pos[legs[hit]] = points[hit]
    if dt is None:  # settling a new spider: the feet stand on their footholds
        crowd.handle[legs[hit]] = points[hit]
        crowd.ground_normal[legs[hit]] = normals[hit]


# -- gait -----------------------------------------------------------------------------------

def lift_directions(crowd) -> np.ndarray | None:
    """(L, 3) direction a stepping foot lifts along: the body's up for climbers, +y else."""
    if not crowd.climb.any():
        return None
    out = np.zeros((crowd.n_legs, 3))
    out[:, 1] = 1.0
    c = crowd.climb[crowd.spider]
    out[c] = crowd.up[crowd.spider[c]]
    return out


def stretched_lag(crowd, lag: np.ndarray) -> np.ndarray:
    """(L,) lag with the planted feet of climbers that are nearly out of reach made due a step.

    Round an edge a foot's new target can lie close to the old foothold
    (both on the rim) while the body has gone on down the far side: the lag
    alone would leave it behind until the leg is torn through the edge.
    """
    if not crowd.climb.any():
        return lag
    legs = np.flatnonzero(crowd.climb[crowd.spider] & ~crowd.stepping)
    roots = body_to_world(crowd.pos, crowd.up, crowd.forward, crowd.root_local[legs], crowd.spider[legs])
    far = np.linalg.norm(crowd.handle[legs] - roots, axis=1) > CLIMB.stretch * crowd.reach[legs]
    far &= lag[legs] > 0.02
    out = lag.copy()
    r = legs[far]
    out[r] = np.maximum(out[r], 1.01 * crowd.step_gap[r])
    return out


def swing(crowd, terrain, obstacles) -> None:
    """Keep the stepping feet of climbers out of every solid."""
    legs = np.flatnonzero(crowd.stepping & crowd.climb[crowd.spider])
    if legs.size:
        crowd.handle[legs] = push_out(crowd.handle[legs], CLIMB.swing_margin, terrain, obstacles)


# -- body -----------------------------------------------------------------------------------

_SAMPLES: dict[tuple, tuple] = {}


def _samples(size: np.ndarray) -> tuple:
    key = tuple(np.round(size.max(axis=0), 3))
    if key not in _SAMPLES:
        big = np.asarray(key)
        _SAMPLES[key] = (box_surface_samples(CLIMB.coarse_spacing, big), box_surface_samples(CLIMB.body_spacing, big))
    return _SAMPLES[key]


def _face_normals(crowd, terrain, obstacles, rows, legs, start):
    """(m, 3) mean outward normal of the faces under the planted feet of spiders ``rows``.

    ``legs``, ``start``: their legs and where each one's begin (:func:`systems.modes.legs_of`).
    """
    planted = ~crowd.stepping[legs]
    normals = np.zeros((len(legs), 3))
    if planted.any():
        _, n = ground_service.ground(terrain, obstacles).distance(crowd.handle[legs[planted]], with_normal=True)
        normals[planted] = n
    g = np.add.reduceat(normals, start)
    gn = np.linalg.norm(g, axis=1, keepdims=True)
    return np.where(gn > 1e-9, g / np.maximum(gn, 1e-300), crowd.up[rows])


def up_goal(crowd, rows, terrain, obstacles) -> np.ndarray:
    """(m, 3) the up climbing spiders ``rows`` turn toward.

    The planted-feet plane and the faces' own normals under those feet,
    averaged; then turned toward a face a forward probe meets ahead, the more
    the nearer it is (the front legs are already on it when the body gets there).
    """
    legs, start, count = legs_of(crowd, rows)
    plane, ok = plane_normals(crowd.handle[legs], ~crowd.stepping[legs], start, count, crowd.up[rows])
    faces = _face_normals(crowd, terrain, obstacles, rows, legs, start)
    goal = np.where(ok[:, None], plane + faces, faces)
    goal /= np.maximum(np.linalg.norm(goal, axis=1, keepdims=True), 1e-12)
    reach = np.maximum.reduceat(crowd.reach[legs], start)
    half_len = 0.5 * crowd.size[rows, 2]
    span = half_len + 0.5 * reach
    t, nf, hit = probe_normal(crowd.pos[rows], crowd.forward[rows], span, terrain, obstacles)
    ahead = hit & (np.sum(nf * crowd.up[rows], axis=1) < 0.95)
    if ahead.any():
        w = np.clip((span - t) / np.maximum(span - 0.5 * half_len, 1e-6), 0.0, 1.0)
        w = np.where(ahead, 0.5 * w, 0.0)
        goal = turn_toward(goal, np.where(ahead[:, None], nf, goal), w, max_angle=np.pi)
    return roll_round_rims(crowd, rows, goal, terrain, obstacles)


def roll_round_rims(crowd, rows, goal, terrain, obstacles) -> np.ndarray:
    """(m, 3) ``goal`` with the bodies that have walked out past a convex rim rolled round it.

    Past a rim (the top of a wall, a slab's edge met at any slant, a box's
    corner) the body's down ray meets nothing: its up then turns toward the
    normal of the nearest surface, which points from the rim to the body, so
    the body keeps default_height round the rim instead of walking on in
    the old face's plane out into the air.
    """
    pos, up = crowd.pos[rows], crowd.up[rows]
    _, _, under = probe_normal(pos, -up, CLIMB.roll_reach * crowd.default_height[rows], terrain, obstacles)
    off = np.flatnonzero(~under)
    if off.size:
        _, n = ground_service.ground(terrain, obstacles).distance(pos[off], with_normal=True)
        goal = goal.copy()
        goal[off] = n
    return goal


def place(crowd, rows: np.ndarray, terrain, obstacles, dt: float | None) -> None:
    """Orient climbing spiders ``rows``, set their height along up, keep them out of solids."""
    if rows.size == 0:
        return
    legs = modes_of(crowd).climber_legs
    goal = up_goal(crowd, rows, terrain, obstacles)
    up0 = crowd.up[rows]
    if dt is None:
        up = goal
    else:
        up = turn_toward(up0, goal, 1.0 - np.exp(-max(dt, 0.0) / BODY.up_time), MAX_TURN)
    fwd = transport(crowd.forward[rows], up)
    mine, start, count = legs_of(crowd, rows)
    feet = np.add.reduceat(crowd.handle[mine], start) / count[:, None]
    pos = crowd.pos[rows]
    h0 = crowd.default_height[rows]
    dh = h0 - np.sum((pos - feet) * up, axis=1)
    if dt is not None:  # back to default_height gently: a body lifted over an edge does not drop
        cap = CLIMB.height_rate * crowd.move_speed[rows] * dt
        dh = np.clip(dh, -cap, cap)
    pos = pos + dh[:, None] * up
    half = 0.5 * crowd.size[rows]
    coarse, fine = _samples(crowd.size)
    todo = np.arange(len(rows))
    for _ in range(CLIMB.guard_rounds):  # only the bodies still touching are tested again
        clr, nrm = body_clearance(pos[todo], up[todo], fwd[todo], half[todo], coarse, fine, CLIMB.body_margin,
                                  terrain, obstacles)
        low = clr < CLIMB.body_margin
        if not low.any():
            break
        todo, clr, nrm = todo[low], clr[low], nrm[low]
        u, f = up[todo], fwd[todo]
        # straight out, less any push back along forward (that would undo the walk); where
        # that leaves nothing (a face square ahead) out along up, unless the solid is above
        along = np.minimum(np.sum(nrm * f, axis=1), 0.0)
        way = nrm - along[:, None] * f
        wn = np.linalg.norm(way, axis=1)
        cos_up = np.sum(nrm * u, axis=1)
        square = wn < 0.3
        way = np.where(square[:, None], np.where((cos_up > -0.3)[:, None], u, nrm),
                       way / np.maximum(wn, 1e-12)[:, None])
        amount = (CLIMB.body_margin - clr) / np.maximum(np.sum(way * nrm, axis=1), 0.3)
        pos[todo] += way * amount[:, None]
    if dt is not None:  # never faster than move_speed: the walk along the face gives way first
        last = crowd.last_pos[rows]
        d = pos - last
        n = np.sum(d * up, axis=1)
        t = d - n[:, None] * up
        tn = np.linalg.norm(t, axis=1)
        vmax = crowd.move_speed[rows] * dt
        allowed = np.sqrt(np.maximum(vmax * vmax - n * n, 0.0))
        scale = np.where(tn > allowed, allowed / np.maximum(tn, 1e-12), 1.0)
        nn = np.clip(n, -vmax, vmax)
        pos = last + nn[:, None] * up + t * scale[:, None]
    clr, _ = body_clearance(pos, up, fwd, half, coarse, fine, CLIMB.body_margin, terrain, obstacles)
    free = clr > 0.0
    if dt is not None:
        wait = free & _lets_go(crowd, rows, legs, pos, up, fwd)
    else:
        wait = np.zeros(len(rows), bool)
    move = free & ~wait
    crowd.pos[rows] = np.where(move[:, None], pos, crowd.last_pos[rows])
    crowd.up[rows] = np.where(move[:, None], up, crowd.last_up[rows])
    crowd.forward[rows] = transport(np.where(move[:, None], fwd, crowd.forward[rows]), crowd.up[rows])
    crowd.yaw[rows] = _yaw_of(crowd.forward[rows], np.where(move, crowd.yaw[rows], crowd.last_yaw[rows]))
    blocked = ~free
    crowd.speed[rows[~move]] = 0.0
    crowd.blocked[rows] = blocked
    crowd.last_pos[rows] = crowd.pos[rows]
    crowd.last_yaw[rows] = crowd.yaw[rows]
    crowd.last_up[rows] = crowd.up[rows]


def _lets_go(crowd, rows, legs, pos, up, fwd) -> np.ndarray:
    """(m,) the new poses that would pull a planted foot out of its leg's reach.

    Such a body waits (keeps its last pose) for that foot to step: it never
    lets go.  A pose that brings an out-of-reach foot nearer is let through.
    """
    planted = legs[~crowd.stepping[legs]]
    if planted.size == 0:
        return np.zeros(len(rows), bool)
    owner = np.searchsorted(rows, crowd.spider[planted])
    local = crowd.root_local[planted]
    new = np.linalg.norm(crowd.handle[planted] - body_to_world(pos, up, fwd, local, owner), axis=1)
    far = np.flatnonzero(new > crowd.reach[planted] - CLIMB.reach_slack)
    out = np.zeros(len(rows), bool)
    if far.size == 0:
        return out
    last_fwd = transport(crowd.forward[rows], crowd.last_up[rows])
    old = np.linalg.norm(crowd.handle[planted[far]] - body_to_world(crowd.last_pos[rows], crowd.last_up[rows],
                                                                    last_fwd, local[far], owner[far]), axis=1)
    out[owner[far[new[far] > old]]] = True
    return out


_BODY_STATE = ("pos", "yaw", "up", "forward", "last_pos", "last_yaw", "last_up", "blocked",
               "blocked_frames", "speed")


def save_bodies(crowd, rows: np.ndarray) -> dict:
    """Copy the body state of spiders ``rows`` (``climb_steering``: the pose a move taken back returns to)."""
    return {k: getattr(crowd, k)[rows].copy() for k in _BODY_STATE}


def restore_bodies(crowd, rows: np.ndarray, saved: dict) -> None:
    for k, v in saved.items():
        getattr(crowd, k)[rows] = v
