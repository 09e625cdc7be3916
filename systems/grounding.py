"""Stage ``grounding``: one batched down-ray query for every leg target and planted foot."""

from __future__ import annotations

import esper
import numpy as np

from arakne.systems.common import DEFAULT_DT, ray_origins_y, the_crowd, the_ground
from arakne.systems.frames import body_to_world
from arakne.systems.raycast import cast_down


def ground_legs(crowd, terrain, obstacles) -> None:
    """Ride the leg targets with the body and put them (and planted feet) on the ground.

    Targets follow the body frame and are cast down from ``max_step_height``
    over the body's ground level; planted handles are re-cast in place (only
    their height changes) so a foot follows ground that changes under it.
    Past the edge of the terrain square the ground goes on at the height of
    the nearest edge point, so a target there still rides with the body (a
    foot stays within reach of its root); a miss keeps the last valid point.
    """
    n = crowd.n_legs
    if n == 0:
        return
    ride = body_to_world(crowd.pos, crowd.yaw, crowd.rest_local, crowd.spider)
    planted = ~crowd.stepping
    origins = np.concatenate([ride, crowd.handle[planted]])
    origins[:n, 1] = ray_origins_y(crowd, ride[:, 1])
    origins[n:, 1] = ray_origins_y(crowd, crowd.handle[planted, 1], np.flatnonzero(planted))
    points, hit, _ = cast_down(origins, terrain.heights, terrain.size, obstacles)
    if not hit.all():
        _beyond_edge(origins, points, hit, terrain, obstacles)
    t_hit = hit[:n]
    crowd.target_pos[t_hit] = points[:n][t_hit]
    rows = np.flatnonzero(planted)[hit[n:]]
    crowd.handle[rows, 1] = points[n:][hit[n:], 1]


def _beyond_edge(origins, points, hit, terrain, obstacles) -> None:
    """Re-cast the rays that missed (outside the square) from the nearest edge point, in place."""
    miss = np.flatnonzero(~hit)
    half = terrain.size / 2.0
    edge = origins[miss].copy()
    edge[:, [0, 2]] = np.clip(edge[:, [0, 2]], -half, half)
    again, found, _ = cast_down(edge, terrain.heights, terrain.size, obstacles)
    points[miss, 1] = np.where(found, again[:, 1], points[miss, 1])
    points[miss, 0], points[miss, 2] = origins[miss, 0], origins[miss, 2]
    hit[miss] = found


class GroundingProcessor(esper.Processor):
    name = "grounding"

    def process(self, dt: float = DEFAULT_DT) -> None:
        crowd = the_crowd()
        if crowd is None:
            return
        terrain, obstacles = the_ground()
        ground_legs(crowd, terrain, obstacles)
