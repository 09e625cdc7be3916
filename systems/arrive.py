"""Arrive steering kernel: seek with the report's squared-distance slow-down.

One compiled pass over all spiders (no esper, no pygame); its numpy twin is
the stand-in while the kernels run as Python, the same numbers bit for bit.
"""

from __future__ import annotations

import numpy as np

from arakne.systems.jit import njit


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Wrap angles to [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


def arrive_speed(dist: np.ndarray, move_speed: np.ndarray, slow_distance: np.ndarray,
                 stop_distance: np.ndarray) -> np.ndarray:
    """Speed of the report's MoveAgent for a distance to the target.

    Zero inside ``stop_distance``; ``move_speed * d^2 / slow^2`` inside
    ``slow_distance``; ``move_speed`` beyond.

    Parameters
    ----------
    dist, move_speed, slow_distance, stop_distance : (s,) float64

    Returns
    -------
    speed : (s,) float64
    """
    d2 = dist * dist
    slow2 = np.maximum(slow_distance * slow_distance, 1e-12)
    ramp = move_speed * np.minimum(d2 / slow2, 1.0)
    return np.where(d2 < stop_distance * stop_distance, 0.0, ramp)


def arrive(pos: np.ndarray, yaw: np.ndarray, target: np.ndarray, active: np.ndarray,
           move_speed: np.ndarray, slow_distance: np.ndarray, stop_distance: np.ndarray,
           turn_speed: np.ndarray, dt: float, final: np.ndarray | None = None,
           facing: np.ndarray | None = None):
    """One arrive step for s spiders: turn toward the target, move along the facing.

    The turn is limited to ``turn_speed * dt`` (``turn_speed == 0`` turns at
    once).  The speed along the facing is the arrive speed scaled by the cosine
    of the remaining heading error (clipped at 0), so a spider turns on the spot
    toward a target behind it instead of walking away; it is never faster than
    ``move_speed``.

    Parameters
    ----------
    pos : (s, 3) float64
        Body positions (only x and z are used).
    yaw : (s,) float64
        Headings in radians.
    target : (s, 2) float64
        Targets [x, z].
    active : (s,) bool
        Spiders that have a target; the others stand still.
    move_speed, slow_distance, stop_distance, turn_speed : (s,) float64
    dt : float
        Time step in seconds.
    final : (s,) bool, optional
        Whether ``target`` is the last point of the way.  Where it is not (a
        corner of a planned path) the spider keeps ``move_speed``: arrive
        slows and stops for the final target only.
    facing : (s,) float64, optional
        Radians between the body's forward and the way it travels
        (``mover.facing``): the body turns so that its forward is ``facing``
        off the way to the target (pi/2: it walks to its left) and moves
        along ``yaw + facing``; 0 (the default) walks forward.

    Returns
    -------
    new_xz : (s, 2) float64
    new_yaw : (s,) float64
        The body's heading (that of travel minus ``facing``).
    speed : (s,) float64
        Speed along the facing this step.
    arrived : (s,) bool
        Active spiders inside ``stop_distance`` of their target.
    """
    n = len(pos)
    new_xz, new_yaw, speed, arrived = np.empty((n, 2)), np.empty(n), np.empty(n), np.empty(n, np.bool_)
    turned = facing is not None and bool(np.any(facing != 0.0))
    if turned:  # steer the heading of travel; the body's yaw is facing behind it
        yaw = wrap_angle(yaw + facing)
    if n:
        f64 = np.ascontiguousarray
        has_final = final is not None
        arrive_rows(f64(pos, np.float64), f64(yaw, np.float64), f64(target, np.float64), f64(active, np.bool_),
                f64(move_speed, np.float64), f64(slow_distance, np.float64), f64(stop_distance, np.float64),
                f64(turn_speed, np.float64), float(dt), f64(final, np.bool_) if has_final else np.ones(n, np.bool_),
                has_final, new_xz, new_yaw, speed, arrived)
    if turned:
        new_yaw = wrap_angle(new_yaw - facing)
    return new_xz, new_yaw, speed, arrived


def _arrive_numpy(pos, yaw, target, active, move_speed, slow_distance, stop_distance, turn_speed, dt, final,
                  has_final, new_xz_out, new_yaw_out, speed_out, arrived_out) -> None:
    """:func:`arrive_rows` in numpy (the kernel's stand-in while kernels run as Python)."""
    xz = pos[:, [0, 2]]
    delta = target - xz
    dist = np.hypot(delta[:, 0], delta[:, 1])
    speed = arrive_speed(dist, move_speed, slow_distance, stop_distance)
    arrived = active & (dist < stop_distance)
    if has_final:
        speed = np.where(final, speed, move_speed)
        arrived &= final
    moving = active & (speed > 0.0) & (dist > 1e-9)

    desired = np.arctan2(delta[:, 0], delta[:, 1])
    err = wrap_angle(desired - yaw)
    max_turn = np.where(turn_speed > 0.0, turn_speed * dt, np.inf)
    turn = np.clip(err, -max_turn, max_turn)
    new_yaw = np.where(moving, wrap_angle(yaw + turn), yaw)

    align = np.maximum(np.cos(wrap_angle(desired - new_yaw)), 0.0)
    speed = np.where(moving, speed * align, 0.0)
    step = np.minimum(speed * dt, np.maximum(dist - 0.0, 0.0))
    forward = np.stack([np.sin(new_yaw), np.cos(new_yaw)], axis=1)
    new_xz_out[:] = xz + forward * step[:, None]
    new_yaw_out[:] = new_yaw
    speed_out[:] = speed
    arrived_out[:] = arrived


@njit(cache=True, nogil=True)
def wrap_one(a):
    return (a + np.pi) % (2.0 * np.pi) - np.pi


@njit(cache=True, nogil=True, python=_arrive_numpy)
def arrive_rows(pos, yaw, target, active, move_speed, slow_distance, stop_distance, turn_speed, dt, final, has_final,
            new_xz, new_yaw, speed_out, arrived):
    """:func:`arrive` into the last four arrays, spider by spider, with numpy's operations in numpy's order."""
    for i in range(pos.shape[0]):
        x, z = pos[i, 0], pos[i, 2]
        dx, dz = target[i, 0] - x, target[i, 1] - z
        dist = np.hypot(dx, dz)
        d2 = dist * dist
        slow2 = max(slow_distance[i] * slow_distance[i], 1e-12)
        speed = 0.0 if d2 < stop_distance[i] * stop_distance[i] else move_speed[i] * min(d2 / slow2, 1.0)
        at = active[i] and dist < stop_distance[i]
        if has_final:
            if not final[i]:
                speed = move_speed[i]
            at = at and final[i]
        moving = active[i] and speed > 0.0 and dist > 1e-9
        desired = np.arctan2(dx, dz)
        err = wrap_one(desired - yaw[i])
        max_turn = turn_speed[i] * dt if turn_speed[i] > 0.0 else np.inf
        turn = min(max(err, -max_turn), max_turn)
        heading = wrap_one(yaw[i] + turn) if moving else yaw[i]
        align = max(np.cos(wrap_one(desired - heading)), 0.0)
        speed = speed * align if moving else 0.0
        step = min(speed * dt, max(dist - 0.0, 0.0))
        new_xz[i, 0] = x + np.sin(heading) * step
        new_xz[i, 1] = z + np.cos(heading) * step
        new_yaw[i] = heading
        speed_out[i] = speed
        arrived[i] = at
