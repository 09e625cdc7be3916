"""Stage ``gait``: start the steps the rules allow, move the feet that are stepping."""

from __future__ import annotations

import esper
import numpy as np

from arakne.systems import climb, ground_service, rhythm
from arakne.systems.common import DEFAULT_DT, the_crowd, the_ground
from arakne.systems.footing import swing_clear
from arakne.systems.frames import level_directions
from arakne.systems.gait_frame import gait_frame
from arakne.systems.stepping import advance_steps, choose_steps, lags
from arakne.systems.params import GAIT

FLOOR = ground_service.FLOOR
"""A heightfield far below everything: the box test then sees only the obstacles (``Ground.solids``)."""
ESCAPE_DIRS = level_directions(GAIT.escape_directions)


def keep_swing_above_ground(crowd, terrain, obstacles) -> None:
    """Lift feet in the air that the arc would put inside the ground or an obstacle.

    The arc is a straight lift over the line from lift-off to landing, so over
    a platform edge or a bump it can dip into a solid; one batched down ray
    from above each swinging foot (never from above the hip) finds the surface
    under it, and the foot is kept on or over it.  A foot still inside a solid
    (a step's top higher than the hip, the side of a post) leaves it sideways
    (:func:`push_out_of_solids`).
    """
    rows = np.flatnonzero(crowd.stepping & ~crowd.climb[crowd.spider])  # climbers: climb.swing
    if rows.size == 0:
        return
    # one pass over the feet (systems.footing.swing_clear); only those near an obstacle's
    # bounds come back for the box test and the push out
    rows = rows[swing_clear(crowd, rows, terrain, obstacles, GAIT.surface_gap)]
    if rows.size == 0:
        return
    push_out_of_solids(crowd.handle, rows, terrain, obstacles, GAIT.surface_gap,
                       toward=crowd.target_pos - crowd.step_from)


def push_out_of_solids(points, rows, terrain, obstacles, gap, toward=None) -> None:
    """Put the ``points[rows]`` (in place) that are inside a solid ``gap`` outside it, sideways.

    A swinging foot inside a post or a box leaves it the shortest way across
    (``GAIT.escape_directions`` directions, steps of ``GAIT.escape_step`` up to
    ``GAIT.escape_max``, then halved to the surface): not through the nearest face,
    which for a solid standing on the ground can be its bottom, in the seam
    under it, nor back into a second solid that overlaps the first.  Ties go
    to the direction nearest ``toward`` (the way each foot is going; like ``points``).
    A point with no way out in reach is pushed out of its nearest face.
    """
    maybe = rows[point_in_solid(points[rows], terrain, obstacles)]  # cheap test first
    if maybe.size == 0:
        return
    sd, normal = ground_service.ground(terrain, obstacles).distance(points[maybe], with_normal=True)
    inside = sd < 0.0
    if not inside.any():
        return
    legs = maybe[inside]
    p = points[legs]
    m, k = len(legs), len(ESCAPE_DIRS)
    steps = np.arange(1, int(round(GAIT.escape_max / GAIT.escape_step)) + 1) * GAIT.escape_step
    tries = p[:, None, None, :] + steps[None, :, None, None] * ESCAPE_DIRS[None, None, :, :]  # (m, s, k, 3)
    d = ground_service.ground(terrain, obstacles).distance(tries.reshape(-1, 3)).reshape(m, len(steps), k)
    out = d >= gap
    found = out.any(axis=(1, 2))
    first = np.where(out.any(axis=2), np.arange(len(steps))[None, :], len(steps)).min(axis=1)  # (m,)
    rank = np.zeros((m, k))
    if toward is not None:
        rank = -(toward[legs] @ ESCAPE_DIRS.T)
    at = out[np.arange(m), np.minimum(first, len(steps) - 1)]  # (m, k): the directions out at that step
    pick = np.argmin(np.where(at, rank, np.inf), axis=1)
    lo = np.where(first > 0, steps[np.maximum(first - 1, 0)], 0.0)
    hi = steps[np.minimum(first, len(steps) - 1)]
    dirs = ESCAPE_DIRS[pick]
    for _ in range(GAIT.escape_refine):  # halve to the surface: the last step in, the next out
        mid = 0.5 * (lo + hi)
        ok = ground_service.ground(terrain, obstacles).distance(p + mid[:, None] * dirs) >= gap
        hi, lo = np.where(ok, mid, hi), np.where(ok, lo, mid)
    new = p + hi[:, None] * dirs
    nudge = normal[inside] * (gap - sd[inside])[:, None]
    points[legs] = np.where(found[:, None], new, p + nudge)


def point_in_solid(points, terrain, obstacles) -> np.ndarray:
    """(n,) True where a point is under the terrain or inside an obstacle (a conservative box test)."""
    g = ground_service.ground(terrain, obstacles)
    under = g.height(points[:, 0], points[:, 2]) > points[:, 1]
    probe = g.solids.boxes_collide(points, 0.0, np.full(3, 1e-4))
    return under | probe


def default_choice(crowd, lag: np.ndarray, hurry: np.ndarray | None = None) -> np.ndarray:
    """The built-in choice of the legs that start a step: on the rhythm (:func:`systems.rhythm.choose_rhythm`,
    which writes ``hurry``) for the spiders that walk on one, by :func:`choose_steps` for the others
    (climbers, ``gait.rhythm`` off)."""
    on = crowd.rhythm & ~crowd.climb
    if on.all():
        start = np.zeros(crowd.n_legs, dtype=bool)
    else:
        start = choose_steps(lag, crowd.step_gap, crowd.stepping, crowd.opp, crowd.front, crowd.back,
                             crowd.reach)
    if on.any():
        rhythm.choose_rhythm(crowd, lag, start, on, hurry)
    return start


def step_legs(crowd, dt: float, terrain=None, obstacles=None, choose=default_choice,
              gallop: bool | None = None) -> np.ndarray:
    """Decide and advance the steps of all legs; returns the legs that started.

    ``choose(crowd, lag) -> (L,) bool`` picks the legs that start (``lag`` is
    each handle's distance to its target); everything else (the rhythm, lift-off,
    the step count, the arc, keeping a swinging foot above the ground) is shared by
    every gait, the built-in one and a mod's (``mods/wave_gait.py``).  The
    gallop is the built-in choice's: with another ``choose`` (``gallop`` None or
    False) every spider walks.

    The built-in choice for a crowd without climbers is one compiled call
    (:func:`systems.gait_frame.gait_frame`, the same numbers as the kernels
    one by one, :func:`step_legs_each`); only the swinging feet by an
    obstacle come back here.
    """
    if crowd.n_legs == 0:
        return np.zeros(0, dtype=bool)
    if gallop is None:
        gallop = choose is default_choice
    if choose is default_choice:
        g = None if terrain is None else ground_service.ground(terrain, obstacles)
        start, rows, check, done = gait_frame(crowd, dt, g, gallop, GAIT.surface_gap)
        if done:
            if rows is not None and check:  # many swinging feet: the parallel build of the ground check
                rows = rows[swing_clear(crowd, rows, terrain, obstacles, GAIT.surface_gap)]
            if rows is not None and rows.size:
                push_out_of_solids(crowd.handle, rows, terrain, obstacles, GAIT.surface_gap,
                                   toward=crowd.target_pos - crowd.step_from)
            return start
    return step_legs_each(crowd, dt, terrain, obstacles, choose, gallop)


def step_legs_each(crowd, dt: float, terrain=None, obstacles=None, choose=default_choice,
                   gallop: bool = True) -> np.ndarray:
    """:func:`step_legs` kernel by kernel: a mod's choice, a crowd with climbers (and the fused call's reference)."""
    if crowd.n_legs == 0:
        return np.zeros(0, dtype=bool)
    on = crowd.rhythm & ~crowd.climb
    lag = lags(crowd.handle, crowd.target_pos)
    lag = climb.stretched_lag(crowd, lag)  # climbers: a foot left near out of reach steps
    rhythm.advance_rhythm(crowd, dt, lag, allow_gallop=gallop)
    hurry = np.zeros(crowd.n_spiders, dtype=bool)
    start = choose(crowd, lag, hurry) if choose is default_choice else choose(crowd, lag)
    if start.any():
        crowd.stepping |= start
        crowd.step_from[start] = crowd.handle[start]
        crowd.step_t[start] = 0.0
        crowd.steps += np.bincount(crowd.spider[start], minlength=crowd.n_spiders)
    advance_steps(crowd.handle, crowd.target_pos, crowd.step_from, crowd.step_t, crowd.stepping,
                  crowd.leg_speed, crowd.step_gap, crowd.step_height, crowd.reach, dt,
                  lift_dir=climb.lift_directions(crowd),
                  rhythm=rhythm.swing_rates(crowd, on, hurry) if on.any() else None)
    if terrain is not None:
        keep_swing_above_ground(crowd, terrain, obstacles)
        climb.swing(crowd, terrain, obstacles)
    return start


class GaitProcessor(esper.Processor):
    """The built-in gait; a gait of a mod subclasses it and overrides :meth:`choose` only."""
    writes = ("handle", "target_pos")
    """The Crowd arrays of ``health.WATCHED`` this stage may change (checked after it)."""

    name = "gait"

    def choose(self, crowd, lag: np.ndarray) -> np.ndarray:
        return default_choice(crowd, lag)

    def process(self, dt: float = DEFAULT_DT) -> None:
        crowd = the_crowd()
        if crowd is not None:
            builtin = type(self).choose is GaitProcessor.choose
            step_legs(crowd, dt, *the_ground(), choose=default_choice if builtin else self.choose, gallop=builtin)
