"""Body-frame to world-frame transforms, batched over all legs."""

from __future__ import annotations

import numpy as np


def body_to_world(pos: np.ndarray, yaw: np.ndarray, local: np.ndarray,
                  owner: np.ndarray | None = None) -> np.ndarray:
    """Place body-frame points in the world.

    Body frame: x left, y up, z forward; yaw turns about +y and yaw 0 faces +z.

    Parameters
    ----------
    pos : (s, 3) float64
        Body positions.
    yaw : (s,) float64
        Body headings (radians).
    local : (n, 3) float64
        Points in the frame of their body.
    owner : (n,) int, optional
        Row in ``pos``/``yaw`` of each point's body; defaults to ``arange(n)``
        (then s == n).

    Returns
    -------
    world : (n, 3) float64
    """
    if owner is not None:
        pos = pos[owner]
        yaw = yaw[owner]
    c, s = np.cos(yaw), np.sin(yaw)
    out = np.empty_like(local, dtype=np.float64)
    out[:, 0] = pos[:, 0] + local[:, 0] * c + local[:, 2] * s
    out[:, 1] = pos[:, 1] + local[:, 1]
    out[:, 2] = pos[:, 2] - local[:, 0] * s + local[:, 2] * c
    return out


def world_to_body(pos: np.ndarray, yaw: np.ndarray, world: np.ndarray,
                  owner: np.ndarray | None = None) -> np.ndarray:
    """Inverse of :func:`body_to_world` (same shapes)."""
    if owner is not None:
        pos = pos[owner]
        yaw = yaw[owner]
    c, s = np.cos(yaw), np.sin(yaw)
    d = world - pos
    out = np.empty_like(d)
    out[:, 0] = d[:, 0] * c - d[:, 2] * s
    out[:, 1] = d[:, 1]
    out[:, 2] = d[:, 0] * s + d[:, 2] * c
    return out
