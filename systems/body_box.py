"""The body box as yaw-only boxes for the collision kernel: one numba pass over the bodies.

Pure kernel (no esper).  A tilted body box is cut into ``nx x nz`` pieces
(across x along z), each replaced by the smallest yaw-turned box around it;
the whole body's enclosing yaw box comes from the same pass.  Written as one
loop over spiders because the numpy form (cross products, three einsums on
(s, p, 3) arrays) cost more in temporaries than in arithmetic.
"""

from __future__ import annotations

import math

import numpy as np
from arakne.systems.jit import njit


@njit(cache=True, nogil=True)
def _pieces(up, forward, yaw, size, nx, nz, rows, pieces, offsets, ph, whole, tilted):
    axes = np.empty((3, 3))
    yx = np.zeros((3, 3))
    m = np.empty((3, 3))
    half = np.empty(3)
    piece = np.empty(3)
    cover = np.empty(3)
    for r in range(rows.shape[0]):
        i = rows[r]
        ux, uy, uz = up[i, 0], up[i, 1], up[i, 2]
        fx, fy, fz = forward[i, 0], forward[i, 1], forward[i, 2]
        axes[0, 0] = uy * fz - uz * fy  # left = up x forward
        axes[0, 1] = uz * fx - ux * fz
        axes[0, 2] = ux * fy - uy * fx
        axes[1, 0], axes[1, 1], axes[1, 2] = ux, uy, uz
        axes[2, 0], axes[2, 1], axes[2, 2] = fx, fy, fz
        c = math.cos(yaw[i])
        sn = math.sin(yaw[i])
        yx[0, 0], yx[0, 1], yx[0, 2] = c, 0.0, -sn
        yx[1, 0], yx[1, 1], yx[1, 2] = 0.0, 1.0, 0.0
        yx[2, 0], yx[2, 1], yx[2, 2] = sn, 0.0, c
        for a in range(3):
            for b in range(3):
                m[a, b] = abs(yx[a, 0] * axes[b, 0] + yx[a, 1] * axes[b, 1] + yx[a, 2] * axes[b, 2])
        for d in range(3):
            half[d] = size[i, d] * 0.5
        piece[0] = half[0] / nx
        piece[1] = half[1]
        piece[2] = half[2] / nz
        for a in range(3):
            whole[i, a] = m[a, 0] * half[0] + m[a, 1] * half[1] + m[a, 2] * half[2]
            cover[a] = m[a, 0] * piece[0] + m[a, 1] * piece[1] + m[a, 2] * piece[2]
        t = abs(uy - 1.0) > 0.0
        tilted[i] = t
        if not pieces:
            continue
        for ix in range(nx):
            gx = (2 * ix + 1) / nx - 1.0
            for iz in range(nz):
                gz = (2 * iz + 1) / nz - 1.0
                p = ix * nz + iz
                if t:
                    l0 = gx * half[0]
                    l2 = gz * half[2]
                    for d in range(3):
                        offsets[i, p, d] = l0 * axes[0, d] + 0.0 * axes[1, d] + l2 * axes[2, d]
                        ph[i, p, d] = cover[d]
                else:
                    for d in range(3):
                        offsets[i, p, d] = 0.0
                        ph[i, p, d] = half[d]


yaw_boxes = _pieces
"""The kernel of :func:`body_boxes` (for other modules' kernels): ``yaw_boxes(up, forward, yaw, size, nx, nz,
rows, pieces, offsets, half, whole, tilted)`` sets ``whole`` and ``tilted`` of bodies ``rows`` (and their pieces
when ``pieces``)."""


def body_boxes(up, forward, yaw, size, slices=(2, 4), rows=None):
    """Yaw boxes covering each body box: its pieces and one around it all.

    Parameters
    ----------
    up, forward : (s, 3) float64, unit, orthogonal
    yaw : (s,) float64
    size : (s, 3) float64, full body size in the body frame (x across, y up, z along)
    slices : (nx, nz), pieces across and along
    rows : (m,) int, optional
        The bodies whose pieces are wanted (all by default); the pieces of the
        others are left unset (``whole`` and ``tilted`` are set for every body).

    Returns
    -------
    offsets : (s, p, 3) float64, world offsets of the piece centres (0 for a level body)
    half : (s, p, 3) float64, half sizes of the piece boxes (a level body: its own half size)
    whole : (s, 3) float64, half sizes of the yaw box round the whole body
    tilted : (s,) bool
    """
    s = len(up)
    nx, nz = int(slices[0]), int(slices[1])
    offsets = np.empty((s, nx * nz, 3))
    half = np.empty((s, nx * nz, 3))
    whole = np.empty((s, 3))
    tilted = np.empty(s, np.bool_)
    boxes = (offsets, half, whole, tilted)
    _pieces(np.ascontiguousarray(up, dtype=np.float64), np.ascontiguousarray(forward, dtype=np.float64),
            np.ascontiguousarray(yaw, dtype=np.float64), np.ascontiguousarray(size, dtype=np.float64), nx, nz,
            np.arange(s), rows is None, offsets, half, whole, tilted)
    if rows is not None:
        fill_pieces(boxes, up, forward, yaw, size, rows, slices)
    return boxes


def fill_pieces(boxes, up, forward, yaw, size, rows, slices=(2, 4)) -> None:
    """Set the pieces of bodies ``rows`` in ``boxes`` (what :func:`body_boxes` returned with ``rows=()``)."""
    offsets, half, whole, tilted = boxes
    if len(rows):
        _pieces(np.ascontiguousarray(up, dtype=np.float64), np.ascontiguousarray(forward, dtype=np.float64),
                np.ascontiguousarray(yaw, dtype=np.float64), np.ascontiguousarray(size, dtype=np.float64),
                int(slices[0]), int(slices[1]), np.asarray(rows, dtype=np.int64), True, offsets, half, whole,
                tilted)
