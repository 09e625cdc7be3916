"""What the live plots show: the last seconds of one spider's walk, and the measures behind them.

Pure numpy (no window), shared with ``arakne plot``: the same body height
and tilt are computed from the live Crowd and from a recorded trace.
"""

from __future__ import annotations

import numpy as np

__all__ = ["History", "height_over_ground", "tilt_degrees"]


def tilt_degrees(up) -> np.ndarray:
    """Angle of the body's up from +y, degrees.

    Parameters
    ----------
    up : (..., 3) float64
        Unit up vectors of the body frame.

    Returns
    -------
    (...,) float64
    """
    up = np.asarray(up, dtype=np.float64)
    return np.degrees(np.arccos(np.clip(up[..., 1], -1.0, 1.0)))


def height_over_ground(body, up, targets) -> float:
    """Height of the body centre along ``up`` over the mean of its legs' grounded step targets.

    The targets are the ground points the feet step to (ray-cast every
    frame), so this is the body's height over the ground around it: it dips
    when the body ducks and rises when it climbs over something.

    Parameters
    ----------
    body : (3,) float64
    up : (3,) float64
    targets : (n, 3) float64
        The grounded step targets of one spider's legs.
    """
    base = np.asarray(targets, dtype=np.float64).mean(axis=0)
    return float(np.dot(np.asarray(body, np.float64) - base, np.asarray(up, np.float64)))


class History:
    """Ring buffers of the last ``seconds`` of sim time for one spider: the plots' data.

    ``push`` once per simulation step; ``series`` returns them oldest first.
    A change of the spider followed or of its leg count starts over.
    """

    def __init__(self, seconds: float = 6.0, dt: float = 1.0 / 60.0):
        self.capacity = max(2, round(seconds / dt))
        self.spider = -1
        self.legs = 0
        self.stages: tuple[str, ...] = ()
        self.clear()

    def clear(self) -> None:
        n = self.capacity
        self.n = 0
        self.head = 0
        self.t = np.zeros(n)
        self.height = np.zeros(n)
        self.tilt = np.zeros(n)
        self.speed = np.zeros(n)
        self.swing = np.zeros((n, max(self.legs, 1)), dtype=bool)
        self.gait = np.zeros(n, dtype=np.int64)  # the gait in use (systems.rhythm.GAITS)
        self.stage_ms = np.zeros((n, max(len(self.stages), 1)))

    def push(self, sim, spider: int) -> None:
        c = sim.crowd
        if not c.n_spiders:
            return
        legs = int(c.leg_count[spider])
        stages = tuple(sim.pipeline.names())
        if spider != self.spider or legs != self.legs or stages != self.stages:
            self.spider, self.legs, self.stages = spider, legs, stages
            self.clear()
        r = slice(int(c.leg_start[spider]), int(c.leg_start[spider]) + legs)
        i = self.head
        self.t[i] = sim.t
        self.height[i] = height_over_ground(c.pos[spider], c.up[spider], c.target_pos[r])
        self.tilt[i] = float(tilt_degrees(c.up[spider]))
        self.speed[i] = float(c.speed[spider])
        self.swing[i] = c.stepping[r]
        self.gait[i] = int(c.gait[spider]) if spider < len(c.gait) else 0
        self.stage_ms[i] = [1000.0 * sim.stage_seconds.get(name, 0.0) for name in stages]
        self.head = (i + 1) % self.capacity
        self.n = min(self.n + 1, self.capacity)

    def series(self, name: str) -> np.ndarray:
        """One buffer (``t``, ``height``, ``tilt``, ``speed``, ``swing``, ``gait``, ``stage_ms``), oldest first."""
        a = getattr(self, name)
        if self.n < self.capacity:
            return a[: self.n]
        return np.roll(a, -self.head, axis=0)
