"""The ground as one service: built once per ground version, one query API.

:func:`ground` gives the :class:`Ground` of a terrain and an obstacle set:
the heightfield as the kernels read it, the packed obstacles and their xz grid
(``ground_data.pack_obstacles``), and every query the stages, the climbing
code and the renderer's picking ask of the ground, each a thin call of its
kernel family:

==========================  =====================================================
:meth:`Ground.distance`     signed distance (negative inside), with the normal
:meth:`Ground.segment_depth`  deepest point of each segment in a solid
:meth:`Ground.chain_depth`  the same over each chain's bones
:meth:`Ground.box_depth`    deepest point of each oriented box in a solid
:meth:`Ground.least_distance`  least distance over points fixed to boxes
:meth:`Ground.rays`         rays in any direction (``systems.solid_rays``: an origin
                            inside a solid hits at t = 0)
:meth:`Ground.pick`         the same rays with their hit points (picking, the camera)
:meth:`Ground.down`         vertical rays (``systems.raycast.cast_down``)
:meth:`Ground.boxes_collide`  yaw-rotated boxes against the ground
:meth:`Ground.height`       the terrain's height under points (``terrain_gen.height_at``)
:meth:`Ground.near`         which points are near an obstacle's bounds (a cheap pre-test)
:attr:`Ground.solids`       the same obstacles over a floor far below: queries of
                            the obstacles alone (a slope is no wall; :func:`solids`
                            without a terrain)
==========================  =====================================================

The fused kernels (``systems.footing``) read :attr:`Ground.heights`,
:attr:`Ground.size` and :attr:`Ground.packed` directly.

A :class:`Ground` is rebuilt when the terrain's or the obstacles' ``version``
changes (the terrain stage bumps it; code that edits arrays in place calls
``ground_data.changed``) or one of their arrays is replaced; nothing is hashed
per query.  :meth:`Ground.derived` keeps other data built from the ground (a
k-d tree of the solids' corners) for as long as the ground is the same.
"""

from __future__ import annotations

import numpy as np

from arakne.systems.ground_data import as_heights, pack_obstacles

__all__ = ["FLOOR", "Ground", "ground", "solids", "derived"]


FLOOR = np.full((2, 2), -1e6)
"""The heights of :attr:`Ground.solids`: a floor no query reaches."""


def _stamp(terrain, obstacles) -> tuple:
    t = (id(terrain), int(getattr(terrain, "version", 0)), id(getattr(terrain, "heights", None)),
         float(terrain.size))
    if obstacles is None:
        return t + (None,)
    arrays = tuple(getattr(obstacles, k, None) for k in ("boxes", "ramps", "spheres", "cylinders"))
    return t + (id(obstacles), int(getattr(obstacles, "version", 0))) + tuple(id(a) for a in arrays)


class Ground:
    """One version of the ground (see the module docstring); build it with :func:`ground`."""

    def __init__(self, terrain, obstacles, heights=None):
        self.terrain = terrain
        self.obstacles = obstacles
        self.heights = as_heights(terrain.heights if heights is None else heights)
        self.size = float(terrain.size)
        self.packed = pack_obstacles(obstacles)
        self._derived: dict = {}
        # the stamp holds ids: keep the objects (and their arrays) alive so no id is reused
        self._keep = (terrain, getattr(terrain, "heights", None), obstacles,
                      tuple(getattr(obstacles, k, None) for k in ("boxes", "ramps", "spheres", "cylinders")))

    @classmethod
    def of(cls, heights, size, obstacles=None) -> "Ground":
        """A ground of raw arrays, not kept (a one-off job such as a walkable map's build).

        ``heights`` (R, R) spanning the square of side ``size``; ``obstacles``
        a :class:`components.Obstacles`, a ``PackedObstacles`` or None.
        """
        return cls(_Heights(heights, float(size)), obstacles)

    def derived(self, name, build):
        """``build(self)`` once for this ground version, under ``name``."""
        if name not in self._derived:
            self._derived[name] = build(self)
        return self._derived[name]

    @property
    def solids(self) -> "Ground":
        """This ground's obstacles over :data:`FLOOR` (the same square): the obstacles alone."""
        return self.derived("solids", lambda g: Ground(g.terrain, g.obstacles, FLOOR))

    # ------------------------------------------------------------------ queries

    def distance(self, points, with_normal=False):
        """``solids.signed_distance``: (n,) distances [and (n, 3) outward normals]."""
        from arakne.systems.solid_distance import signed_distance

        return signed_distance(points, self.heights, self.size, self.packed, with_normal=with_normal)

    def segment_depth(self, a, b, **kw):
        """``solids.segment_penetration``: (n,) depth of each segment a -> b."""
        from arakne.systems.solid_segments import segment_penetration

        return segment_penetration(a, b, self.heights, self.size, self.packed, **kw)

    def chain_depth(self, joints, nbones, **kw):
        """``solids.chain_penetration``: (n,) depth of each chain's bones."""
        from arakne.systems.solid_segments import chain_penetration

        return chain_penetration(joints, nbones, self.heights, self.size, self.packed, **kw)

    def box_depth(self, centers, up, forward, half, **kw):
        """``solids.box_penetration``: (m,) depth of each oriented box."""
        from arakne.systems.solid_boxes import box_penetration

        return box_penetration(centers, up, forward, half, self.heights, self.size, self.packed, **kw)

    def least_distance(self, pos, up, forward, half, unit_samples):
        """``solids.boxes_least_distance``: (s,) least distance per box and (s, 3) the normal there."""
        from arakne.systems.solid_distance import boxes_least_distance

        return boxes_least_distance(pos, up, forward, half, unit_samples, self.heights, self.size, self.packed)

    def rays(self, origins, dirs, max_t):
        """``solid_rays.cast_rays``: ``(t, normal, hit)`` of rays in any direction."""
        from arakne.systems.solid_rays import cast_rays

        return cast_rays(origins, dirs, max_t, self.heights, self.size, self.packed)

    def pick(self, origins, dirs, max_dist=1e9):
        """``raycast.cast_rays`` (the same rays, with the hit points): ``(t, hit, points)``."""
        from arakne.systems.raycast import cast_rays

        return cast_rays(origins, dirs, self.heights, self.size, self.packed, max_dist)

    def down(self, origins):
        """``raycast.cast_down``: ``(points, hit, normals)`` of vertical rays."""
        from arakne.systems.raycast import cast_down

        return cast_down(origins, self.heights, self.size, self.packed)

    def boxes_collide(self, centers, yaws, half):
        """``collide.boxes_collide``: (m,) which boxes overlap the ground."""
        from arakne.systems.collide import boxes_collide

        return boxes_collide(centers, yaws, half, self.heights, self.size, self.packed)

    def height(self, x, z):
        """``terrain_gen.height_at``: (n,) the terrain's height at ``x``, ``z`` (clamped into the square)."""
        from arakne.systems.terrain_gen import height_at

        return height_at(self.heights, self.size, x, z)

    def near(self, points, margin):
        """``ground_data.points_near_obstacles``: (n,) which points are within ``margin`` of an obstacle's bounds."""
        from arakne.systems.ground_data import points_near_obstacles

        return points_near_obstacles(points, self.packed, margin)


_GROUNDS: dict = {}


_LAST: dict = {}
"""(id of the terrain, id of the obstacles) -> (the Ground last returned for them, what its stamp was made of).

A stage asks for the ground a dozen times a frame; while neither object nor any
of their arrays was replaced and no version moved, that Ground is the answer
without a stamp (the Ground holds both objects: their ids are not reused).
"""


def _parts(terrain, obstacles) -> tuple:
    """What :func:`_stamp` is made of, as the objects themselves (compared with ``is`` and ``==``)."""
    t = (getattr(terrain, "version", 0), getattr(terrain, "heights", None), terrain.size)
    if obstacles is None:
        return t
    return t + (getattr(obstacles, "version", 0), getattr(obstacles, "boxes", None), getattr(obstacles, "ramps", None),
                getattr(obstacles, "spheres", None), getattr(obstacles, "cylinders", None))


def ground(terrain, obstacles) -> Ground:
    """The :class:`Ground` of ``terrain`` and ``obstacles`` (built once per their versions)."""
    last = _LAST.get((id(terrain), id(obstacles)))
    if last is not None:
        g, parts = last
        if (getattr(terrain, "version", 0) == parts[0] and getattr(terrain, "heights", None) is parts[1]
                and terrain.size == parts[2]
                and (obstacles is None
                     or (getattr(obstacles, "version", 0) == parts[3]
                         and getattr(obstacles, "boxes", None) is parts[4]
                         and getattr(obstacles, "ramps", None) is parts[5]
                         and getattr(obstacles, "spheres", None) is parts[6]
                         and getattr(obstacles, "cylinders", None) is parts[7]))):
            return g
    stamp = _stamp(terrain, obstacles)
    g = _GROUNDS.get(stamp)
    if g is None:
        if len(_GROUNDS) >= 8:
            _GROUNDS.pop(next(iter(_GROUNDS)))
        g = _GROUNDS[stamp] = Ground(terrain, obstacles)
    if len(_LAST) >= 8:
        _LAST.clear()
    _LAST[(id(terrain), id(obstacles))] = (g, _parts(terrain, obstacles))
    return g


class _Heights:
    """A terrain's heights and square alone (:meth:`Ground.of`)."""

    version = 0

    def __init__(self, heights, size):
        self.heights = heights
        self.size = size


class _NoTerrain:
    heights = np.zeros((2, 2))
    size = 1.0
    version = 0


_NO_TERRAIN = _NoTerrain()


def solids(obstacles) -> Ground:
    """The :attr:`Ground.solids` of an obstacle set alone (no terrain at all), built once per its version."""
    return ground(_NO_TERRAIN, obstacles).solids


def derived(obstacles, name, build):
    """``build(obstacles)`` once per version of an obstacle set (no terrain needed)."""
    return ground(_NO_TERRAIN, obstacles).derived(name, lambda g: build(g.obstacles))
