"""The legs' IK of one frame, fused: one compiled call over every leg.

Pure kernel (no esper).  :func:`solve_and_clear` does, for every leg, what
the ``ik`` stage's numpy steps did one array at a time: its root and pole
placed from the body frame, the FABRIK solve from the pole pose (or warm)
with the tip's miss (the kernel of :func:`systems.fabrik.solve_from_pole`),
and the depth of its bones in the ground's solids (the kernel of
:func:`systems.solid_segments.chain_penetration`).  When every leg's inputs
are sound, every tip is on its handle and no chain is in a solid, which is
the common frame, the solved joints are the crowd's and the stage is done;
otherwise the call says which and leaves the solve's results for the caller
to finish with the numpy steps (a straggler's retries, the clearance pass).

Every number is the unfused steps' own, bit for bit: the same kernels on the
same rows (each chain's result depends on its own inputs only).
"""

from __future__ import annotations

import numpy as np

from arakne.systems.fabrik_lanes import pole_range
from arakne.systems.fabrik_passes import BLOCK
from arakne.systems.ground_data import WIDTH
from arakne.systems.jit import prange
from arakne.systems.parallel import CHAIN, twin
from arakne.systems.solid_segments import CHAIN_BLOCK, chains_range
from arakne.systems.tolerances import TERRAIN_SEGMENT_TOL

__all__ = ["DONE", "REFUSED", "STRAGGLERS", "IN_SOLID", "LEG_ARRAYS", "NO_GROUND", "scratch", "solve_and_clear",
           "warmup"]

#: :func:`solve_and_clear`'s answers: the crowd's joints are this frame's ...
DONE = 0
#: ... a leg's inputs are refused (out of range or not finite): nothing is the crowd's yet (the checked
#: solve says what is wrong)
REFUSED = 1
#: ... a tip misses its handle by more than its tolerance (the straggler retries are the caller's)
STRAGGLERS = 2
#: ... a chain goes deeper than the clearance into a solid (the clearance pass is the caller's)
IN_SOLID = 3

#: the Crowd arrays :func:`solve_and_clear` reads (and writes: ``pole``, ``joints``), in its order
LEG_ARRAYS = ("pos", "up", "forward", "root_local", "pole_local", "spider", "lengths", "handle", "nbones",
              "iterations", "tolerance", "pole", "joints")


#: the ground arguments of a solve with no ground (never read; the types of a ground's, an empty
#: ``ground_data.PackedObstacles``)
NO_GROUND = (np.zeros((2, 2)), 0.0, 1.0, np.zeros((0, WIDTH)), np.array([0.0, 0.0, 1.0, 1.0, 0.0, 0.0]),
             np.zeros(1, np.int64), np.zeros(0, np.int64))


@twin(cost=CHAIN)
def _solve_clear(pos, up, fwd, root_local, pole_local, owner, lengths, handle, nbones, iters, tols, pole, joints,
                 warm, on_ground, lift, clearance, H, top, size, data, grid, start, items, seg_tol,
                 roots, out, miss, bad, depth):  # pragma: no cover - compiled
    """:func:`solve_and_clear` on the crowd's arrays and the scratch (its answer, one of DONE .. IN_SOLID)."""
    n = out.shape[0]
    k = lengths.shape[1]
    s = pos.shape[0]
    for c in range(n):  # rows the kernels would read out of bounds
        if nbones[c] < 0 or nbones[c] > k or owner[c] < 0 or owner[c] >= s:
            return REFUSED
    for b in prange((n + BLOCK - 1) // BLOCK):
        pole_range(b * BLOCK, min(n, (b + 1) * BLOCK), True, pos, up, fwd, root_local, pole_local, owner,
                    roots, pole, lengths, handle, nbones, iters, tols, out, miss, bad, joints, warm)
    for c in range(n):
        if bad[c]:
            return REFUSED
    for c in range(n):
        if miss[c] > tols[c]:
            return STRAGGLERS
    if on_ground:
        for b in prange((n + CHAIN_BLOCK - 1) // CHAIN_BLOCK):
            chains_range(out, nbones, lift, H, top, size, data, grid, start, items, seg_tol, depth,
                          b * CHAIN_BLOCK, min(n, (b + 1) * CHAIN_BLOCK))
        for c in range(n):
            if depth[c] > clearance:
                return IN_SOLID
    for c in range(n):
        for j in range(k + 1):
            for d in range(3):
                joints[c, j, d] = out[c, j, d]
    return DONE


def scratch(n: int, k: int) -> tuple:
    """The working arrays of :func:`solve_and_clear` for ``n`` legs of ``k`` bones at most.

    Returns
    -------
    roots : (n, 3) float64
    out : (n, k+1, 3) float64
    miss : (n,) float64
    bad : (n,) bool
    depth : (n,) float64
    """
    return np.empty((n, 3)), np.empty((n, k + 1, 3)), np.empty(n), np.empty(n, np.bool_), np.empty(n)


def solve_and_clear(legs: tuple, work: tuple, ground: tuple, warm: bool, lift: float, clearance: float,
                    tol: float = TERRAIN_SEGMENT_TOL) -> int:
    """Place, solve and measure every leg in one pass; the joints are the crowd's when nothing is left to do.

    Parameters
    ----------
    legs : tuple of arrays, in :data:`LEG_ARRAYS` order
        ``pos``, ``up``, ``forward`` (s, 3) float64, the body frames;
        ``root_local``, ``pole_local`` (n, 3) float64, body-frame points;
        ``spider`` (n,) int64, each leg's body row; ``lengths`` (n, k)
        float64; ``handle`` (n, 3) float64, the targets; ``nbones`` (n,)
        int64; ``iterations`` (n,) int64; ``tolerance`` (n,) float64;
        ``pole`` (n, 3) float64, out: the poles placed from the body frames;
        ``joints`` (n, k+1, 3) float64, last frame's (the warm start's) in,
        this frame's out when the answer is :data:`DONE`.  All C-contiguous.
    work : tuple
        :func:`scratch` ``(n, k)``: out, the roots, the solved joints, each
        tip's miss, each leg's refusal and each chain's depth (the last only
        once the solve is done and every tip is on its handle).
    ground : tuple or None
        ``(heights (R, R) float64, heights.max(), size, data, grid, start,
        items)`` (``ground_data.PackedObstacles``' arrays), or None: no
        depth is measured.
    warm : bool
        Legs that barely moved start from ``joints`` (``IK.warm_start``).
    lift : float
        Bones are tested this much higher (m).
    clearance : float
        A chain deeper than this into a solid is :data:`IN_SOLID` (m).
    tol : float
        Terrain accuracy of the depth (``solid_segments.chain_penetration``).

    Returns
    -------
    answer : int
        :data:`DONE`, :data:`REFUSED`, :data:`STRAGGLERS` or :data:`IN_SOLID`.
    """
    n = legs[6].shape[0]
    on = ground is not None
    return _solve_clear(n, *legs, bool(warm) and legs[6].shape[1] >= 2, on, float(lift), float(clearance),
                        *(ground if on else NO_GROUND), float(tol), *work)


def warmup() -> None:
    """Compile (or load) the kernel, serial and parallel, with and without a ground, warm and cold."""
    from arakne.systems.ground_data import sample_obstacles
    from arakne.systems.ground_service import Ground

    g = Ground.of(np.zeros((3, 3)), 4.0, sample_obstacles())
    p = g.packed
    for n in (1, _solve_clear.min_items):
        fwd = np.zeros((1, 3))
        fwd[0, 2] = 1.0
        up = np.zeros((1, 3))
        up[0, 1] = 1.0
        legs = (np.zeros((1, 3)), up, fwd, np.zeros((n, 3)), np.tile([[0.3, 0.5, 0.0]], (n, 1)),
                np.zeros(n, np.int64), np.full((n, 2), 0.5), np.tile([[0.6, -0.2, 0.0]], (n, 1)),
                np.full(n, 2, np.int64), np.full(n, 10, np.int64), np.full(n, 1e-3), np.empty((n, 3)),
                np.zeros((n, 3, 3)))
        work = scratch(n, 2)
        for ground, warm in ((None, False), ((g.heights, g.top, g.size, p.data, p.grid, p.start, p.items), True)):
            solve_and_clear(legs, work, ground, warm, 1e-3, 0.01)
