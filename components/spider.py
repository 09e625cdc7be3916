"""Spider-level components: the body and its mover.

Both are handles into the batched store (:class:`~components.CrowdStore`):
each field is a view into the current Crowd's row of the spider, looked up
by its stable id, so the components stay valid while spiders come and go
(the rows move, the ids do not).  Write in place (``body.position[:] = p``,
``body.yaw[...] = a``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from arakne.components.crowd import CrowdStore


@dataclass(slots=True, frozen=True, eq=False)
class Body:
    """The spider's body: pose, size and collision state (views into the Crowd).

    id : int, the spider's stable id (``Simulation.ids``).
    row : int, its current row in the Crowd's spider arrays.
    position : (3,) float64, centre of the body box in world space.
    yaw : () float64, radians about +y: the heading of ``forward``.
    up, forward : (3,) float64, the body frame in world space (unit, orthogonal;
        left = up x forward).  Level ground: up = +y, forward = (sin yaw, 0, cos yaw).
    tilt : () float64, 0..1, how far up follows the plane of the planted feet.
    size : (3,) float64, collision box [width, thickness, length] in body frame.
    default_height : () float64, wanted height of the centre over the mean foot.
    blocked : () bool, True when the last move was refused by an obstacle.
    """

    store: CrowdStore
    id: int

    @property
    def row(self) -> int:
        return self.store.row(self.id)

    @property
    def position(self) -> np.ndarray:
        return self.store.crowd.pos[self.row]

    @property
    def yaw(self) -> np.ndarray:
        return self.store.crowd.yaw[self.row, ...]

    @property
    def up(self) -> np.ndarray:
        return self.store.crowd.up[self.row]

    @property
    def forward(self) -> np.ndarray:
        return self.store.crowd.forward[self.row]

    @property
    def tilt(self) -> np.ndarray:
        return self.store.crowd.tilt[self.row, ...]

    @property
    def size(self) -> np.ndarray:
        return self.store.crowd.size[self.row]

    @property
    def default_height(self) -> np.ndarray:
        return self.store.crowd.default_height[self.row, ...]

    @property
    def blocked(self) -> np.ndarray:
        return self.store.crowd.blocked[self.row, ...]

    @property
    def left(self) -> np.ndarray:
        """Unit left vector in world space (up x forward)."""
        return np.cross(self.up, self.forward)


@dataclass(slots=True, frozen=True, eq=False)
class Mover:
    """Arrive steering state of one spider (views into the Crowd).

    id : int, the spider's stable id; row : its current Crowd row.
    target : (2,) float64, the [x, z] the spider walks to.
    has_target : () bool, False once the last waypoint was reached (no patrol).
    speed : () float64, current speed along the facing (m/s).
    move_speed, slow_distance, stop_distance : () float64, metres and m/s.
    turn_speed : () float64, rad/s; 0 turns at once.
    navigate, avoid, climb : () bool, plan round obstacles, keep clear of other
        spiders, walk on any face.
    """

    store: CrowdStore
    id: int

    @property
    def row(self) -> int:
        return self.store.row(self.id)

    def _field(self, name: str) -> np.ndarray:
        return getattr(self.store.crowd, name)[self.row, ...]

    target = property(lambda self: self._field("target"))
    has_target = property(lambda self: self._field("has_target"))
    speed = property(lambda self: self._field("speed"))
    move_speed = property(lambda self: self._field("move_speed"))
    slow_distance = property(lambda self: self._field("slow_distance"))
    stop_distance = property(lambda self: self._field("stop_distance"))
    turn_speed = property(lambda self: self._field("turn_speed"))
    navigate = property(lambda self: self._field("navigate"))
    avoid = property(lambda self: self._field("avoid"))
    climb = property(lambda self: self._field("climb"))
