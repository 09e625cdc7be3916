"""Stage ``ik``: place roots and poles on the body, solve every leg with FABRIK, keep legs out of solids."""

from __future__ import annotations

import operator

import esper
import numpy as np
from arakne.systems.common import DEFAULT_DT, the_crowd, the_ground
from arakne.systems.fabrik import solve, solve_from_pole
from arakne.systems.frames import body_to_world
from arakne.systems.ground_service import ground
from arakne.systems.leg_solve import DONE, LEG_ARRAYS, REFUSED, STRAGGLERS, finish_legs, scratch, solve_and_clear
from arakne.systems.params import IK

LIFT = np.array([0.0, IK.surface_lift, 0.0])
"""(3,) ``IK.surface_lift`` along +y: where bones and footholds are tested from."""


def pole_start(roots: np.ndarray, poles: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Initial chains laid straight from each root toward its pole.

    Starting every frame from this pose (instead of last frame's joints) makes
    the solve history-free: FABRIK pulls the tip onto the handle while the
    knee stays on the pole's side, and it converges within the level's
    iterations even for legs with a lot of slack, which a warm start from a
    folded pose does not.

    Parameters
    ----------
    roots, poles : (n, 3) float64
    lengths : (n, k) float64

    Returns
    -------
    joints : (n, k+1, 3) float64
    """
    d = poles - roots
    norm = np.linalg.norm(d, axis=1, keepdims=True)
    d = np.where(norm > 1e-9, d / np.maximum(norm, 1e-12), np.array([0.0, 1.0, 0.0]))
    cum = np.concatenate([np.zeros((len(d), 1)), np.cumsum(lengths, axis=1)], axis=1)
    return roots[:, None, :] + cum[:, :, None] * d[:, None, :]


def _every_leg(crowd, rows: np.ndarray) -> bool:
    """True when ``rows`` is every leg in order (then the crowd's arrays serve as they are)."""
    return rows.size == crowd.n_legs and bool((rows == np.arange(rows.size)).all())


def _misses(crowd, joints: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """Tip-to-handle distance of legs ``rows`` (``joints`` holds just those rows)."""
    tips = joints[np.arange(rows.size), crowd.nbones[rows]]
    return np.linalg.norm(tips - crowd.handle[rows], axis=1)


def _solve_rows(crowd, joints: np.ndarray, rows: np.ndarray, poles: np.ndarray) -> np.ndarray:
    return solve(joints, crowd.lengths[rows], crowd.handle[rows], poles,
                 crowd.iterations[rows], crowd.tolerance[rows])


def solve_rows(crowd, rows: np.ndarray, roots: np.ndarray, poles: np.ndarray, place: bool = False,
               warm: bool = False) -> np.ndarray:
    """Solve legs ``rows`` from the pole pose (or warm), with the straggler retries.

    The rare chains that miss their handle after ``iterations`` from the pole
    pose are retried from last frame's pose, and if still short (near full
    stretch, where FABRIK crawls) continued for up to ``IK.extra_rounds`` more
    rounds of iterations.  The pole pose, the solve and the misses are one
    kernel pass (:func:`~arakne.systems.fabrik.solve_from_pole`).

    Parameters
    ----------
    rows : (m,) int
    roots, poles : (m, 3) float64
        With ``place`` they are outputs (writeable C-contiguous float64): the
        legs' roots and poles placed from the body frames in the same pass
        (``body_to_world`` of ``root_local`` and ``root_local + pole_local``).
    place : bool
    warm : bool
        Legs that barely moved since last frame start from ``crowd.joints``
        (:func:`~arakne.systems.fabrik.solve_from_pole`'s ``prev``).

    Returns
    -------
    joints : (m, k+1, 3) float64
    """
    rows = np.asarray(rows)
    every = _every_leg(crowd, rows)

    def pick(a):  # the legs' rows of a crowd array (all of it, uncopied, for every leg in order)
        return a if every else a[rows]

    lengths, tol = pick(crowd.lengths), pick(crowd.tolerance)
    body = None
    if place:
        body = (crowd.pos, crowd.up, crowd.forward, pick(crowd.root_local), pick(crowd.pole_local),
                pick(crowd.spider))
    prev = None
    if warm and crowd.joints.shape[1:] == (lengths.shape[1] + 1, 3):
        prev = pick(crowd.joints)
    fresh, err, bad = solve_from_pole(roots, poles, lengths, pick(crowd.handle), pick(crowd.nbones),
                                      pick(crowd.iterations), tol, body=body, prev=prev)
    if bad.any():  # the checked solve (it raises on what it refuses)
        fresh = _solve_rows(crowd, pole_start(roots, poles, lengths), rows, poles)
        err = _misses(crowd, fresh, rows)
    return _stragglers(crowd, rows, roots, poles, fresh, err, tol)


def _stragglers(crowd, rows: np.ndarray, roots: np.ndarray, poles: np.ndarray, fresh: np.ndarray,
                err: np.ndarray, tol: np.ndarray) -> np.ndarray:
    """The retries of :func:`solve_rows` for the chains of ``fresh`` (legs ``rows``, ``tol`` their
    tolerances) missing by ``err``."""
    idx = np.flatnonzero(err > tol)
    if idx.size:  # rare: also try from last frame's pose (moved with the root), keep the closer
        r = rows[idx]
        warm = crowd.joints[r] + (roots[idx] - crowd.joints[r, 0])[:, None, :]
        again = _solve_rows(crowd, warm, r, poles[idx])
        e_again = _misses(crowd, again, r)
        better = e_again < err[idx]
        fresh[idx[better]] = again[better]
        idx = idx[np.minimum(err[idx], e_again) > crowd.tolerance[r]]
        for _ in range(IK.extra_rounds):  # near full stretch FABRIK crawls: more rounds
            if idx.size == 0:
                break
            fresh[idx] = _solve_rows(crowd, fresh[idx], rows[idx], poles[idx])
            idx = idx[_misses(crowd, fresh[idx], rows[idx]) > crowd.tolerance[rows[idx]]]
        idx = idx[crowd.nbones[rows[idx]] == 2]
        if idx.size:  # a two-bone chain folded tight (FABRIK crawls there too): solve it exactly
            exact = two_bone(roots[idx], crowd.handle[rows[idx]], poles[idx], crowd.lengths[rows[idx]],
                             fresh[idx])
            closer = _misses(crowd, exact, rows[idx]) < _misses(crowd, fresh[idx], rows[idx])
            fresh[idx[closer]] = exact[closer]
    return fresh


def two_bone(roots, handles, poles, lengths, joints, least=None):
    """Exact pose of two-bone chains: the knee on the pole's side of the root-handle line.

    The tip goes as near the handle as the bones allow (distance clamped to
    ``[|l0 - l1|, l0 + l1]``).  A pole on that line falls back to the knee's
    side in ``joints``.

    Parameters
    ----------
    roots, handles, poles : (m, 3) float64
    lengths : (m, k) float64
        Only the first two are used (the rest are zero).
    joints : (m, k+1, 3) float64
        The current poses (for a pole on the line).
    least : (m,) float64, optional
        A nearer root-tip distance than this is raised to it (a chain folded
        flat has one pose only, its knee straight behind the root).

    Returns
    -------
    joints : (m, k+1, 3) float64
    """
    l0, l1 = lengths[:, 0], lengths[:, 1]
    way = handles - roots
    d = np.linalg.norm(way, axis=1)
    u = np.where(d[:, None] > 1e-12, way / np.maximum(d, 1e-12)[:, None], np.array([0.0, -1.0, 0.0]))
    d = np.clip(d, np.abs(l0 - l1) if least is None else np.maximum(np.abs(l0 - l1), least), l0 + l1)
    along = (l0 * l0 - l1 * l1 + d * d) / (2.0 * np.maximum(d, 1e-12))
    high = np.sqrt(np.maximum(l0 * l0 - along * along, 0.0))
    w = np.cross(u, np.array([0.0, 1.0, 0.0]))  # last resort: any side across the line
    w = np.where(np.linalg.norm(w, axis=1, keepdims=True) > 1e-9, w, np.array([1.0, 0.0, 0.0]))
    for ref in (joints[:, 1], poles):  # the pole's side, else the knee's
        off = ref - roots
        off -= np.sum(off * u, axis=1, keepdims=True) * u
        n = np.linalg.norm(off, axis=1)
        w = np.where(n[:, None] > 1e-9, off / np.maximum(n, 1e-12)[:, None], w)
    w -= np.sum(w * u, axis=1, keepdims=True) * u
    w /= np.linalg.norm(w, axis=1, keepdims=True)
    out = joints.copy()
    out[:, 0] = roots
    out[:, 1] = roots + along[:, None] * u + high[:, None] * w
    out[:, 2:] = (roots + d[:, None] * u)[:, None, :]
    return out


def chain_penetration(crowd, joints: np.ndarray, rows: np.ndarray, terrain, obstacles) -> np.ndarray:
    """(m,) deepest any bone of legs ``rows`` goes into the terrain or an obstacle (m).

    Bones are measured ``IK.surface_lift`` higher: a foot stands exactly on the
    surface, and a bone that only touches it is then cheaply found clear
    (the depth is under-read by at most that lift).
    """
    rows = np.asarray(rows)
    nbones = crowd.nbones if _every_leg(crowd, rows) else crowd.nbones[rows]
    return ground(terrain, obstacles).chain_depth(joints, nbones, lift=IK.surface_lift)


def leg_side(crowd, rows: np.ndarray) -> np.ndarray:
    """(m,) +1 for a leg on the left (root x > 0; a root on the centre line: its rest foot's x >= 0), else -1.

    The legs of a pair-major layout: +1 for even indices, -1 for odd ones.
    """
    x = crowd.root_local[rows, 0]
    x = np.where(x == 0.0, crowd.rest_local[rows, 0], x)
    return np.where(x >= 0.0, 1.0, -1.0)


def alternative_poles(crowd, rows: np.ndarray, roots: np.ndarray) -> np.ndarray:
    """(a, m, 3) other poles to try for legs ``rows`` whose chain hits a solid.

    In the body frame, scaled by the leg's reach: the knee higher, higher and
    further out, the other way (the pole mirrored through the root-foot line),
    forward, back, out and low (under a bar), out and level far forward or back
    (the knee beyond a bar it stands under); then the plain pole and each of
    these mirrored through the root-foot line (the knee the other way); then
    the plain pole turned round that line in ``IK.ring`` steps (every plane of the knee).
    """
    sp = crowd.spider[rows]
    side = leg_side(crowd, rows)
    reach = crowd.reach[rows]
    base = crowd.pole_local[rows]
    z = np.zeros_like(reach)
    shifts = [np.stack([z, 0.6 * reach, z], 1),
              np.stack([0.5 * side * reach, 0.5 * reach, z], 1),
              np.stack([z, z, 0.6 * reach], 1),
              np.stack([z, z, -0.6 * reach], 1)]
    out = [body_to_world(crowd.pos, crowd.up, crowd.forward, crowd.root_local[rows] + base + d, sp)
           for d in shifts]
    for low in (np.stack([side * reach, -0.1 * reach, z], 1),
                np.stack([0.5 * side * reach, z, 0.8 * reach], 1),
                np.stack([0.5 * side * reach, z, -0.8 * reach], 1)):
        out.append(body_to_world(crowd.pos, crowd.up, crowd.forward, crowd.root_local[rows] + low, sp))
    # the knee the other way: each pole (the plain one too) mirrored through the root -> handle
    # line (a knee over a slab's edge when the plain side goes through it)
    poles = np.stack([crowd.pole[rows]] + out)
    u = crowd.handle[rows] - roots
    u /= np.maximum(np.linalg.norm(u, axis=1, keepdims=True), 1e-12)
    foot = roots + np.sum((poles - roots) * u, axis=2, keepdims=True) * u
    return np.concatenate([poles[1:], 2.0 * foot - poles, _ring(poles[0], foot[0], u)])


def _ring(pole: np.ndarray, foot: np.ndarray, u: np.ndarray) -> np.ndarray:
    """(IK.ring - 2, m, 3) ``pole`` turned round the line through ``foot`` along ``u`` (unit).

    The turns of 0 and 180 degrees are left out (the plain pole and its mirror).
    """
    off = pole - foot
    side = np.cross(u, off)
    turns = [k for k in range(1, IK.ring) if 2 * k != IK.ring]
    a = 2.0 * np.pi * np.array(turns, dtype=np.float64) / IK.ring
    return foot + np.cos(a)[:, None, None] * off + np.sin(a)[:, None, None] * side


def clear_legs(crowd, joints: np.ndarray, roots: np.ndarray, terrain, obstacles,
               depth: np.ndarray | None = None) -> np.ndarray:
    """Re-solve the legs whose bones go into a solid, with other poles; keep the clearest.

    A candidate only counts if its foot is on its handle as well as the
    plain solve's; among those the least deep wins (ties keep the plain
    solve, then the earlier alternative).  Bone lengths are exact in every
    candidate (each is a full FABRIK solve).  ``depth`` (n,) is
    :func:`chain_penetration` of ``joints`` for every leg when known.

    Returns
    -------
    rows : (m,) int
        The legs that were in a solid before this pass.
    """
    if depth is None:
        depth = chain_penetration(crowd, joints, np.arange(crowd.n_legs), terrain, obstacles)
    rows = np.flatnonzero(depth > IK.clearance)
    if rows.size == 0:
        return rows
    alt = alternative_poles(crowd, rows, roots[rows])
    a, m = alt.shape[:2]
    rr = np.tile(rows, a)
    cand = solve_rows(crowd, rr, np.tile(roots[rows], (a, 1)), alt.reshape(-1, 3))
    two = np.flatnonzero(crowd.nbones[rr] == 2)
    if two.size:  # a two-bone knee on each pole's side exactly (FABRIK folded tight ignores the pole)
        exact = two_bone(np.tile(roots[rows], (a, 1))[two], crowd.handle[rr[two]],
                         alt.reshape(-1, 3)[two], crowd.lengths[rr[two]], cand[two])
        closer = _misses(crowd, exact, rr[two]) <= _misses(crowd, cand[two], rr[two]) + 1e-6
        cand[two[closer]] = exact[closer]
    # a two-bone foot inside the fold (nearer the root than |l0 - l1|) cannot be reached: a
    # folded flat chain has one pose, so try the knee on each pole's side with the tip further out
    folded = np.zeros(a * m, dtype=bool)
    lens = crowd.lengths[rr]
    # (a crowd whose legs all have one bone has no second column: nothing is a fold there)
    inner = np.abs(lens[:, 0] - lens[:, 1]) if lens.shape[1] > 1 else np.zeros(len(rr))
    near = np.linalg.norm(crowd.handle[rr] - np.tile(roots[rows], (a, 1)), axis=1)
    fold = np.flatnonzero((crowd.nbones[rr] == 2) & (near < inner))
    if fold.size:
        least = inner[fold] + IK.fold_open * np.minimum(lens[fold, 0], lens[fold, 1])
        cand[fold] = two_bone(np.tile(roots[rows], (a, 1))[fold], crowd.handle[rr[fold]],
                              alt.reshape(-1, 3)[fold], lens[fold], cand[fold], least)
        folded[fold] = True
    d = chain_penetration(crowd, cand, rr, terrain, obstacles).reshape(a, m)
    miss = _misses(crowd, cand, rr).reshape(a, m)
    base_miss = _misses(crowd, joints[rows], rows)
    ok = (miss <= np.maximum(base_miss, crowd.tolerance[rows])[None, :] + 1e-6) | folded.reshape(a, m)
    score = np.where(ok, d, np.inf)
    best = np.argmin(score, axis=0)
    pick = score[best, np.arange(m)] < depth[rows] - 1e-9
    cand = cand.reshape(a, m, *cand.shape[1:])
    sel = rows[pick]
    joints[sel] = cand[best[pick], np.flatnonzero(pick)]
    crowd.pole[sel] = alt[best[pick], np.flatnonzero(pick)]
    return rows


class _Fused:
    """A crowd's arrays for :func:`~arakne.systems.leg_solve.solve_and_clear` and its scratch.

    Valid while every source is the same object (compared with ``is``); the
    arrays were checked once to be the kernel's types.
    """

    __slots__ = ("sources", "work", "every", "ground", "ground_args")

    def __init__(self, sources: tuple):
        self.sources = sources
        lengths = sources[6]
        self.work = scratch(*lengths.shape)
        self.every = np.arange(lengths.shape[0])
        self.ground = self.ground_args = None

    def ground_of(self, g) -> tuple:
        """The kernel's ground arguments of ``g`` (a ``ground_service.Ground``)."""
        if g is not self.ground:
            p = g.packed
            self.ground_args = (g.heights, g.top, g.size, p.data, p.grid, p.start, p.items)
            self.ground = g
        return self.ground_args


_FUSED: dict = {}
"""id of a Crowd -> its :class:`_Fused` (the sources are held: a reused id never matches them)."""

_GETTER = operator.attrgetter(*LEG_ARRAYS)


def _kernel_types(sources: tuple) -> bool:
    """Whether the crowd's arrays are the fused kernel's types (else the stage takes its numpy steps)."""
    pos, up, fwd, root_local, pole_local, spider, lengths, handle, nbones, iters, tol, pole, joints = sources
    if not all(isinstance(a, np.ndarray) and a.flags.c_contiguous and a.flags.writeable and a.flags.aligned
               for a in sources):
        return False
    if lengths.ndim != 2:
        return False
    n, k = lengths.shape
    shapes = ((pos, None, np.float64), (up, pos.shape, np.float64), (fwd, pos.shape, np.float64),
              (root_local, (n, 3), np.float64), (pole_local, (n, 3), np.float64), (spider, (n,), np.int64),
              (lengths, (n, k), np.float64), (handle, (n, 3), np.float64), (nbones, (n,), np.int64),
              (iters, (n,), np.int64), (tol, (n,), np.float64), (pole, (n, 3), np.float64),
              (joints, (n, k + 1, 3), np.float64))
    return pos.ndim == 2 and pos.shape[1] == 3 and all(
        a.dtype == dtype and (shape is None or a.shape == shape) for a, shape, dtype in shapes)


def _fused(crowd) -> _Fused | None:
    """The crowd's :class:`_Fused`, or None when its arrays are not the kernel's types."""
    sources = _GETTER(crowd)
    f = _FUSED.get(id(crowd))
    if f is not None and all(map(operator.is_, sources, f.sources)):
        return f
    if not _kernel_types(sources):
        return None
    if len(_FUSED) >= 16:  # crowds of closed simulations
        _FUSED.clear()
    f = _FUSED[id(crowd)] = _Fused(sources)
    return f


def solve_legs(crowd, terrain=None, obstacles=None) -> None:
    """One batched FABRIK call for every leg of every spider, then the clearance pass.

    With ``IK.warm_start``, the legs that barely moved since last frame start from
    their last pose (:func:`solve_rows`); the clearance pass's poses start cold.

    With a ground given, the chains that go more than ``IK.clearance`` into a
    solid are solved again with other poles (:func:`clear_legs`).

    One compiled call (:func:`~arakne.systems.leg_solve.solve_and_clear`)
    places, solves and measures every leg; a second one
    (:func:`~arakne.systems.leg_solve.finish_legs`) finishes the rare frames
    it leaves (a straggler, a chain in a solid) from its results, as
    :func:`finish_legs_steps` would; the numpy steps take over a crowd whose
    arrays are not the kernels' types or whose inputs they refuse
    (:func:`solve_legs_steps`, the same bits).
    """
    if crowd.n_legs == 0:
        return
    f = _fused(crowd)
    if f is None:
        solve_legs_steps(crowd, terrain, obstacles)
        return
    g = None if terrain is None else f.ground_of(ground(terrain, obstacles))
    answer = solve_and_clear(f.sources, f.work, g, IK.warm_start, IK.surface_lift, IK.clearance)
    if answer == DONE:
        return
    if answer == REFUSED:  # the checked solve says what is wrong
        solve_legs_steps(crowd, terrain, obstacles)
        return
    if _finish_types(crowd):  # the rest in one compiled call too
        done = finish_legs(f.sources, f.work, g, answer == STRAGGLERS, crowd.rest_local, crowd.reach,
                           IK.surface_lift, IK.clearance, IK.extra_rounds, IK.fold_open, IK.ring)
        if done != DONE:  # a retry's start or a candidate's pole it refuses: the checked steps say what
            solve_legs_steps(crowd, terrain, obstacles)
        return
    finish_legs_steps(crowd, f, answer, terrain, obstacles)


def _finish_types(crowd) -> bool:
    """Whether the arrays :func:`~arakne.systems.leg_solve.finish_legs` reads besides the fused call's are its types."""
    n = crowd.n_legs
    return all(isinstance(a, np.ndarray) and a.dtype == np.float64 and a.shape == shape and a.flags.c_contiguous
               and a.flags.aligned for a, shape in ((crowd.rest_local, (n, 3)), (crowd.reach, (n,))))


def finish_legs_steps(crowd, f, answer: int, terrain, obstacles) -> None:
    """The end of :func:`solve_legs` after an answer of STRAGGLERS or IN_SOLID, in numpy steps.

    ``f`` is the crowd's :class:`_Fused` (its scratch as the fused call left
    it): the straggler retries (:func:`_stragglers`), the clearance pass
    (:func:`clear_legs`), the joints written; the reference
    :func:`~arakne.systems.leg_solve.finish_legs` gives the bits of.
    """
    roots, joints, miss, _, depth = f.work
    if answer == STRAGGLERS:
        joints = _stragglers(crowd, f.every, roots, crowd.pole, joints, miss, crowd.tolerance)
        depth = None
    if terrain is not None:
        clear_legs(crowd, joints, roots, terrain, obstacles, depth)
    crowd.joints[:] = joints


def solve_legs_steps(crowd, terrain=None, obstacles=None) -> None:
    """:func:`solve_legs` in numpy steps (:func:`solve_rows`, :func:`clear_legs`) for any crowd."""
    n = crowd.n_legs
    if n == 0:
        return
    every = np.arange(n)
    roots = np.empty((n, 3))  # placed by solve_rows, with the poles
    pole = crowd.pole
    if not (pole.dtype == np.float64 and pole.flags.c_contiguous and pole.flags.writeable):
        pole = np.empty((n, 3))
    joints = solve_rows(crowd, every, roots, pole, True, IK.warm_start)
    if pole is not crowd.pole:
        crowd.pole[:] = pole
    if terrain is not None:
        clear_legs(crowd, joints, roots, terrain, obstacles)
    crowd.joints[:] = joints


class IKProcessor(esper.Processor):
    name = "ik"
    writes = ("joints",)
    """The Crowd arrays of ``health.WATCHED`` this stage may change (checked after it)."""

    def process(self, dt: float = DEFAULT_DT) -> None:
        crowd = the_crowd()
        if crowd is not None:
            solve_legs(crowd, *the_ground())
