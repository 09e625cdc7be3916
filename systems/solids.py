"""Solid-geometry queries on the ground: signed distance, segment depth, rays.

Pure kernels (numpy / numba), batched, deterministic.  The ground is the union
of solids:

* the **terrain**: every point ``(x, y, z)`` with ``|x|, |z| <= size/2`` and
  ``y <= h(x, z)`` (the heightfield surface on the triangle split of
  ``docs/architecture.md``; vertical side walls under the square's border;
  unbounded below);
* each **obstacle** of :class:`components.Obstacles`: yaw-rotated boxes,
  ramps (the wedge: the box's footprint, rising along local +z from its
  bottom face to its top face), spheres and vertical cylinders.

Functions:

* :func:`signed_distance` -- distance to the union, negative inside, with the
  outward unit normal (the gradient) on request.  Outside the solids it is
  the exact Euclidean distance.  Inside it is ``-max_i depth_i``, the depth
  into the deepest single solid: the exact distance to the union's boundary
  unless solids overlap there (then a lower bound of it).  The sign is exact.
* :func:`segment_penetration` -- the deepest point of each segment (bone)
  in a solid: ``max_t max(0, -signed_distance(a + t (b - a)))``.  Exact for
  every obstacle; for the terrain within :data:`~systems.tolerances.
  TERRAIN_SEGMENT_TOL` below the exact value (never above it), and exact in
  sign (positive iff some point of the segment is strictly under the surface).
* :func:`box_penetration` -- the same for oriented boxes (spider bodies
  posed by their up and forward): exact for obstacles, within
  :data:`~systems.tolerances.BOX_TERRAIN_TOL` for the terrain.
* :func:`cast_rays` -- rays in any direction: nearest hit ``t``, the outward
  surface normal there and a hit mask.  A ray whose origin is inside a solid
  hits at ``t = 0`` with the normal of that solid's nearest surface (the
  signed-distance gradient); an origin on a surface counts as inside only if
  the ray goes into the solid.

The kernels live in one module per query family, and this module gathers
their entry points:

* ``systems.solid_shapes`` -- the distance to each single solid (each
  obstacle shape, the terrain);
* ``systems.solid_distance`` -- :func:`signed_distance`, :func:`surface_normal`,
  :func:`boxes_least_distance` and :func:`sd_union`;
* ``systems.solid_segments`` -- :func:`segment_penetration`,
  :func:`chain_penetration`, :func:`segment_depth` and :func:`overlaps_box`;
* ``systems.solid_boxes`` -- :func:`box_penetration` and :func:`box_frames`;
* ``systems.solid_rays`` -- :func:`cast_rays`.
"""

from __future__ import annotations

from arakne.systems.solid_boxes import GOLDEN_STEPS, box_frames, box_penetration
from arakne.systems.solid_distance import boxes_least_distance, sd_union, signed_distance, surface_normal
from arakne.systems.solid_rays import cast_rays
from arakne.systems.solid_segments import (
    QUICK_EXIT_VERTICES, chain_penetration, overlaps_box, segment_depth, segment_penetration, terrain_depth_max,
)
from arakne.systems.solid_shapes import sd_terrain

__all__ = ["box_frames", "box_penetration", "boxes_least_distance", "cast_rays", "chain_penetration",
           "overlaps_box", "sd_union", "segment_depth", "segment_penetration", "signed_distance", "surface_normal",
           "GOLDEN_STEPS", "QUICK_EXIT_VERTICES"]
