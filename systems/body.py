"""Stage ``body``: keep the body's height over its feet, duck or climb past obstacles.

The report's avoidance: try the height over the mean foot; if the body box
collides there, search downward, then upward, in ``AVOID_STEP`` increments for
free space; if there is none, put the body back to its last valid pose and
flag it ``blocked`` (which stops the mover).
"""

from __future__ import annotations

import esper
import numpy as np

from arakne.systems.collide import boxes_collide
from arakne.systems.common import DEFAULT_DT, the_crowd, the_ground

AVOID_STEP = 0.15
"""Vertical search increment of the avoidance (m), as in the report."""
MAX_SEARCH = 64
"""Most heights tried each way (down, up); a longer span is searched in coarser steps,
so huge legs cannot make a frame try ~10^5 heights a spider."""
MIN_CLEARANCE = 0.05
"""Lowest the body goes: its bottom this far over the mean foot height (m)."""


def mean_feet_height(crowd) -> np.ndarray:
    """(s,) mean handle height of each spider's legs (rows are contiguous per spider)."""
    return np.add.reduceat(crowd.handle[:, 1], crowd.leg_start) / crowd.leg_count


def search_heights(candidate: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                   step: float = AVOID_STEP) -> tuple[np.ndarray, np.ndarray]:
    """Heights to try, in the report's order: down from the candidate, then up.

    Parameters
    ----------
    candidate, lower, upper : (m,) float64

    Returns
    -------
    heights : (m, j) float64
        Column 0 is the candidate, then ``candidate - step*k`` while >= lower,
        then ``candidate + step*k`` while <= upper; j <= 1 + 2 * MAX_SEARCH
        (a spider whose span needs more takes a longer step).
    valid : (m, j) bool
        Which entries are inside the bounds.
    """
    span = np.maximum(np.maximum(candidate - lower, upper - candidate), 0.0)
    steps = np.maximum(step, span / MAX_SEARCH)[:, None]  # each spider's own, coarser for huge legs
    k = np.arange(1, int(np.floor(np.max(span / steps[:, 0], initial=0.0) + 1e-9)) + 1)
    down = candidate[:, None] - steps * k[None, :]
    up = candidate[:, None] + steps * k[None, :]
    heights = np.concatenate([candidate[:, None], down, up], axis=1)
    valid = np.concatenate([np.ones((len(candidate), 1), bool),
                            down >= lower[:, None] - 1e-9, up <= upper[:, None] + 1e-9], axis=1)
    return heights, valid


def place_bodies(crowd, terrain, obstacles) -> None:
    """Set each body's height; restore and flag the ones that cannot move."""
    s = crowd.n_spiders
    if s == 0:
        return
    feet = mean_feet_height(crowd)
    candidate = feet + crowd.default_height
    half = crowd.size * 0.5
    reach = np.maximum.reduceat(crowd.reach, crowd.leg_start)
    lower = feet + half[:, 1] + MIN_CLEARANCE
    upper = np.minimum(candidate + crowd.max_step_height[crowd.leg_start],
                       feet + 0.9 * reach)
    lower = np.minimum(lower, candidate)
    upper = np.maximum(upper, candidate)

    centers = crowd.pos.copy()
    centers[:, 1] = candidate
    hits = boxes_collide(centers, crowd.yaw, half, terrain.heights, terrain.size, obstacles)
    height = candidate.copy()
    free = ~hits
    rows = np.flatnonzero(hits)
    if rows.size:
        heights, valid = search_heights(candidate[rows], lower[rows], upper[rows])
        j = heights.shape[1]
        c = np.repeat(crowd.pos[rows], j, axis=0)
        c[:, 1] = heights.ravel()
        hit_grid = boxes_collide(c, np.repeat(crowd.yaw[rows], j), np.repeat(half[rows], j, axis=0),
                                 terrain.heights, terrain.size, obstacles).reshape(len(rows), j)
        ok = valid & ~hit_grid
        found = ok.any(axis=1)
        first = np.argmax(ok, axis=1)
        height[rows] = np.where(found, heights[np.arange(len(rows)), first], candidate[rows])
        free[rows] = found
    crowd.pos[free, 1] = height[free]
    blocked = ~free
    crowd.pos[blocked] = crowd.last_pos[blocked]
    crowd.yaw[blocked] = crowd.last_yaw[blocked]
    crowd.up[blocked] = crowd.last_up[blocked]
    crowd.forward[blocked, 0], crowd.forward[blocked, 2] = np.sin(crowd.yaw[blocked]), np.cos(crowd.yaw[blocked])
    crowd.speed[blocked] = 0.0
    crowd.last_pos[free] = crowd.pos[free]
    crowd.last_yaw[free] = crowd.yaw[free]
    crowd.last_up[free] = crowd.up[free]
    crowd.blocked[:] = blocked
    crowd.blocked_frames += blocked


class BodyProcessor(esper.Processor):
    name = "body"

    def process(self, dt: float = DEFAULT_DT) -> None:
        crowd = the_crowd()
        if crowd is None:
            return
        terrain, obstacles = the_ground()
        place_bodies(crowd, terrain, obstacles)
