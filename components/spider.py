"""Spider-level components: the body and its mover."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(slots=True, frozen=True)
class Body:
    """The spider's body: pose, size and collision state (views into the Crowd).

    position : (3,) float64, centre of the body box in world space.
    yaw : () float64, radians about +y: the heading of ``forward``.
    up, forward : (3,) float64, the body frame in world space (unit, orthogonal;
        left = up x forward).  Level ground: up = +y, forward = (sin yaw, 0, cos yaw).
    tilt : () float64, 0..1, how far up follows the plane of the planted feet.
    size : (3,) float64, collision box [width, thickness, length] in body frame.
    default_height : () float64, wanted height of the centre over the mean foot.
    blocked : () bool, True when the last move was refused by an obstacle.
    """

    position: np.ndarray
    yaw: np.ndarray
    up: np.ndarray
    forward: np.ndarray
    tilt: np.ndarray
    size: np.ndarray
    default_height: np.ndarray
    blocked: np.ndarray
    row: int

    @property
    def left(self) -> np.ndarray:
        """Unit left vector in world space (up x forward)."""
        return np.cross(self.up, self.forward)


@dataclass(slots=True, frozen=True)
class Mover:
    """Arrive steering state of one spider (views into the Crowd).

    target : (2,) float64, the [x, z] the spider walks to.
    has_target : () bool, False once the last waypoint was reached (no patrol).
    speed : () float64, current speed along the facing (m/s).
    move_speed, slow_distance, stop_distance : () float64, metres and m/s.
    turn_speed : () float64, rad/s; 0 turns at once.
    navigate, avoid, climb : () bool, plan round obstacles, keep clear of other
        spiders, walk on any face.
    """

    target: np.ndarray
    has_target: np.ndarray
    speed: np.ndarray
    move_speed: np.ndarray
    slow_distance: np.ndarray
    stop_distance: np.ndarray
    turn_speed: np.ndarray
    navigate: np.ndarray
    avoid: np.ndarray
    climb: np.ndarray
    row: int
