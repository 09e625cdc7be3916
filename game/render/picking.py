"""Mouse picking: the ray through a pixel, cast at the terrain and the obstacles.

Pure math plus the ground service's rays (:meth:`systems.ground_service.Ground.pick`; no OpenGL).
"""

from __future__ import annotations

import numpy as np

from arakne.game.render.camera import unproject_ray

__all__ = ["pick_ray", "pick_ground"]


def pick_ray(view_proj: np.ndarray, px: float, py: float, width: int, height: int):
    """``(origin, unit direction)`` of the ray from the camera through pixel (px, py)."""
    return unproject_ray(view_proj, px, py, width, height)


def pick_ground(view_proj: np.ndarray, px: float, py: float, width: int, height: int,
                terrain, obstacles, max_dist: float = 1000.0):
    """The ground point (3,) under pixel (px, py), or None when the ray meets only sky."""
    from arakne.systems.ground_service import ground

    origin, direction = pick_ray(view_proj, px, py, width, height)
    if not (np.isfinite(origin).all() and np.isfinite(direction).all()):
        return None
    _t, hit, points = ground(terrain, obstacles).pick(origin[None], direction[None], max_dist)
    if not bool(hit[0]):
        return None
    return points[0].copy()
