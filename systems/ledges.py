"""Ledges: a drop deeper than ``max_step_height`` is an edge, like a wall.

A walker (``mover.climb`` false) never steps down more than its
``max_step_height`` and never walks its body off a top: pure helpers the
``grounding`` and ``body`` stages call (no esper).

* :func:`keep_targets_on_top` moves each foot target that lies more than
  ``max_step_height`` below where that foot stands now back toward the body
  until it is on the top again (or keeps its last target, which was).
* :func:`over_drop` tells which bodies have their centre over a drop, so the
  body stage restores and flags them ``blocked`` as it does at a wall.
"""

from __future__ import annotations

import numpy as np

from arakne.systems.frames import body_to_world
from arakne.systems.ground_service import ground
from arakne.systems.params import LEDGES


def foot_ref_y(crowd) -> np.ndarray:
    """(L,) height each foot stands at now: the planted handle, or where a step started."""
    return np.where(crowd.stepping, crowd.step_from[:, 1], crowd.handle[:, 1])


def keep_targets_on_top(crowd, points, hit, origins, terrain, obstacles, ref=None, rows=None,
                        keeps=LEDGES.pull_in) -> None:
    """Pull the foot targets ``points`` (r,3, in place) of legs ``rows`` that lie past a drop back onto the top.

    A target more than ``max_step_height`` below the foot's current height
    (:func:`foot_ref_y`) is re-cast at ``keeps`` fractions of the way from
    the body centre to it (same ray height); the first try within a step is
    taken.  With none, the leg keeps its last target (never past a drop),
    or, if the body has gone on out of that one's reach, a point nearer the
    body still (``LEDGES.last_pull_in``, down to under its centre, which is on the top).
    (Not the foot's own point: the body stage takes a planted foot standing
    exactly on its target for one that landed this frame.)
    Climbing spiders' legs are left alone (they go over edges on any face).

    Parameters
    ----------
    points : (r, 3) float64, the grounded targets (written in place)
    hit : (r,) bool, which targets were found (set True for the ones replaced)
    origins : (r, 3) float64, where their rays started
    ref : (r,) float64, optional, the height each foot stands at (default :func:`foot_ref_y`)
    rows : (r,) int, optional, the legs (default every leg)
    keeps : fractions tried (default ``LEDGES.pull_in``)
    """
    rows = np.arange(crowd.n_legs) if rows is None else np.asarray(rows)
    walker = ~crowd.climb[crowd.spider[rows]]
    own = ref is None
    ref = foot_ref_y(crowd)[rows] if own else ref
    limit = crowd.max_step_height[rows] + LEDGES.drop_slack
    bad = np.flatnonzero(walker & hit & (ref - points[:, 1] > limit))
    if bad.size and own:
        bad = bad[~_off_the_top(crowd, rows[bad], ref[bad], limit[bad], points[bad, 1], terrain, obstacles)]
    if bad.size == 0:
        return
    centre = crowd.pos[crowd.spider[rows[bad]]]
    o = origins[bad]
    left = np.arange(bad.size)
    left = _pull_in(crowd, points, terrain, obstacles, bad, left, centre, o, ref, limit, keeps)
    if left.size == 0:
        return
    legs = rows[bad[left]]
    last = crowd.target_pos[legs]  # the last target (it was on the top) ...
    roots = body_to_world(crowd.pos, crowd.up, crowd.forward, crowd.root_local[legs], crowd.spider[legs])
    far = np.linalg.norm(last - roots, axis=1) > crowd.reach[legs]
    points[bad[left]] = last
    hit[bad[left]] = True
    if far.any():  # ... unless the body has gone on out of its reach: then nearer the body still
        _pull_in(crowd, points, terrain, obstacles, bad, left[far], centre, o, ref, limit, LEDGES.last_pull_in)


def _pull_in(crowd, points, terrain, obstacles, bad, left, centre, o, ref, limit, keeps) -> np.ndarray:
    """Re-cast targets ``bad[left]`` at ``keeps`` fractions of the way from the body centre; the ones left."""
    for keep in keeps:
        tries = o[left].copy()
        tries[:, [0, 2]] = centre[left][:, [0, 2]] + (o[left][:, [0, 2]] - centre[left][:, [0, 2]]) * keep
        p, h, _ = ground(terrain, obstacles).down(tries)
        k = bad[left]
        ok = h & (np.abs(ref[k] - p[:, 1]) <= limit[k])
        points[bad[left[ok]]] = p[ok]
        left = left[~ok]
        if left.size == 0:
            break
    return left


def _off_the_top(crowd, legs, ref, limit, target_y, terrain, obstacles) -> np.ndarray:
    """(m,) which of ``legs`` stand on a top their body is not on, with a target within a step of the body's ground.

    A foot that stepped onto a post or a box beside the body would otherwise
    call all the ground round that top a drop and keep its target up there
    while the body walks on, until the foot is far out of reach.  Such a foot
    stands higher than ``LEDGES.beside_top`` of the body's height under its centre
    (a body on the top stands a whole ``default_height`` over it: at the top's
    edge, where a ray down from the centre can miss the top, this holds), the
    ground under the body's centre is more than a step below the foot (not
    the ramp the body walks down, the foot higher up it) and within a step
    of the target.
    """
    sp = crowd.spider[legs]
    y = crowd.pos[sp, 1]
    beside = ref > y - LEDGES.beside_top * crowd.default_height[sp]
    if not beside.any():
        return beside
    o = crowd.pos[sp[beside]].copy()
    o[:, 1] = ref[beside] + limit[beside]
    body_ground = ground_under(o, terrain, obstacles)
    r, lim = ref[beside], limit[beside]
    beside[beside] = (r - body_ground > lim) & (np.abs(body_ground - target_y[beside]) <= lim)
    return beside


def settle_feet_on_top(crowd, ground_y, terrain, obstacles) -> None:
    """Put a new walker's feet on the top it was placed on (``ground_y`` (s,), its spawn ground).

    Spawning grounds each foot straight down from where it rests; a foot
    resting past the top's edge would find the ground a drop below.  Such
    feet are pulled in onto the top (as :func:`keep_targets_on_top` does),
    and their handle, step start and target set there.
    """
    ref = np.asarray(ground_y, dtype=np.float64)[crowd.spider]
    low = ~crowd.climb[crowd.spider] & (ref - crowd.handle[:, 1] > crowd.max_step_height + LEDGES.drop_slack)
    if not low.any():
        return
    points = crowd.handle.copy()
    origins = points.copy()
    origins[:, 1] = ref + crowd.max_step_height
    keep_targets_on_top(crowd, points, np.ones(len(points), bool), origins, terrain, obstacles, ref=ref,
                        keeps=LEDGES.settle_pull_in)
    rows = np.flatnonzero(low)
    crowd.handle[rows] = points[rows]
    crowd.step_from[rows] = points[rows]
    crowd.target_pos[rows] = points[rows]


def ground_under(xz_y, terrain, obstacles) -> np.ndarray:
    """(n,) height of the first surface under each point (n,3); -inf where there is none."""
    p, h, _ = ground(terrain, obstacles).down(xz_y)
    return np.where(h, p[:, 1], -np.inf)


def over_drop(crowd, feet_y, terrain, obstacles, pos=None, rows=None) -> np.ndarray:
    """(s,) which walkers have their body centre over a drop deeper than a step below their feet.

    The ground under the centre is found by a ray from ``max_step_height``
    over the mean foot height ``feet_y`` (s,); a centre over ground more
    than ``max_step_height`` below the feet (or over nothing) is over a drop.
    With ``rows`` (m,) only those spiders are tested (``feet_y`` and ``pos``
    are still per spider) and the result is (m,).
    """
    pos = crowd.pos if pos is None else pos
    step = crowd.max_step_height[crowd.leg_start]
    climb = crowd.climb
    if rows is not None:
        pos, step, feet_y, climb = pos[rows], step[rows], np.asarray(feet_y)[rows], climb[rows]
    o = pos.copy()
    o[:, 1] = feet_y + step
    below = ground_under(o, terrain, obstacles)
    return ~climb & (feet_y - below > step + LEDGES.drop_slack)
