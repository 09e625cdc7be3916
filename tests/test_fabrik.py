"""Tests of the batched FABRIK-with-pole kernel (systems/fabrik.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import unit

from arakne.systems import fabrik
from arakne.systems.tolerances import BONE_LENGTH_RTOL

SEGMENTS = np.array([0.6, 0.8, 0.9])
SEEDS = [0, 1, 2, 3, 4]


# ---------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------

def bone_lengths(joints):
    return np.linalg.norm(np.diff(joints, axis=-2), axis=-1)


def assert_lengths_kept(out, lengths):
    got = bone_lengths(out)
    bound = BONE_LENGTH_RTOL * np.maximum(lengths, 1.0)
    bad = np.abs(got - lengths) > bound
    assert not bad.any(), (
        f"{bad.sum()} bones off, worst {np.abs(got - lengths).max():.3g}")
    assert np.all(fabrik.chain_lengths_error(out, lengths) <= BONE_LENGTH_RTOL)


def chain_from_dirs(root, dirs, lengths):
    """Joints of a chain from a root, bone directions and lengths."""
    dirs = unit(dirs)
    steps = dirs * np.asarray(lengths)[..., None]
    return np.concatenate(
        [root[..., None, :], root[..., None, :] + np.cumsum(steps, axis=-2)],
        axis=-2)


def random_batch(rng, n, lengths, reach=(0.2, 0.9)):
    """Random warm starts (bone lengths kept), targets and poles."""
    lengths = np.broadcast_to(np.asarray(lengths, float), (n, len(lengths)))
    k = lengths.shape[1]
    roots = rng.uniform(-5, 5, size=(n, 3))
    dirs = rng.normal(size=(n, k, 3))
    joints = chain_from_dirs(roots, dirs, lengths)
    full = lengths.sum(axis=1)
    d = unit(rng.normal(size=(n, 3)))
    targets = roots + d * (rng.uniform(*reach, size=n) * full)[:, None]
    poles = roots + rng.normal(size=(n, 3)) * 2.0
    return joints, np.ascontiguousarray(lengths), targets, poles


def rotate(v, axis, angle):
    """Rodrigues rotation of v about the unit axis."""
    c, s = math.cos(angle), math.sin(angle)
    return v * c + np.cross(axis, v) * s + axis * np.dot(axis, v) * (1 - c)


def reference_solve(joints, lengths, target, pole, iterations, tolerance):
    """Straightforward one-chain transcription of the report's algorithm.

    Written independently of the kernel: plain vectors, and the pole step
    with an explicit signed angle and a Rodrigues rotation. Only for
    non-degenerate inputs.
    """
    p = [np.array(j, dtype=float) for j in joints]
    root = p[0].copy()
    full = float(np.sum(lengths))
    if np.linalg.norm(target - root) >= full:
        u = unit(target - root)
        for i, ln in enumerate(lengths):
            p[i + 1] = p[i] + u * ln
        return np.array(p)
    for _ in range(iterations):
        p[-1] = target.copy()
        for i in range(len(p) - 2, 0, -1):
            p[i] = p[i + 1] + unit(p[i] - p[i + 1]) * lengths[i]
        for i in range(1, len(p)):
            p[i] = p[i - 1] + unit(p[i] - p[i - 1]) * lengths[i - 1]
        if np.linalg.norm(p[-1] - target) < tolerance:
            break
    if pole is not None:
        for i in range(1, len(p) - 1):
            normal = unit(p[i + 1] - p[i - 1])
            a = p[i - 1]

            def project(x):
                return x - np.dot(x - a, normal) * normal

            pb = project(p[i]) - a
            pp = project(pole) - a
            if np.linalg.norm(pb) < 1e-9 or np.linalg.norm(pp) < 1e-9:
                continue
            angle = math.atan2(np.dot(normal, np.cross(pb, pp)),
                               np.dot(pb, pp))
            p[i] = a + rotate(p[i] - a, normal, angle)
    return np.array(p)


# ---------------------------------------------------------------------------
# invariants
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("k", [1, 2, 3, 5])
def test_bone_lengths_kept_and_root_fixed(seed, k):
    rng = np.random.default_rng(seed)
    n = 400
    lengths = rng.uniform(0.05, 2.0, size=(n, k))
    full = lengths.sum(axis=1)
    roots = rng.uniform(-50, 50, size=(n, 3))
    # warm starts that do NOT match the lengths, targets in and out of reach
    joints = roots[:, None, :] + rng.normal(size=(n, k + 1, 3)) * 2.0
    joints[:, 0] = roots
    targets = roots + unit(rng.normal(size=(n, 3))) * (
        rng.uniform(0.0, 1.5, size=n) * full)[:, None]
    poles = roots + rng.normal(size=(n, 3)) * 3.0
    iterations = rng.integers(0, 15, size=n)
    before = joints.copy()
    out = fabrik.solve(joints, lengths, targets, poles, iterations, 1e-3)
    assert out.shape == joints.shape and out.dtype == np.float64
    assert np.isfinite(out).all()
    assert_lengths_kept(out, lengths)
    assert np.array_equal(out[:, 0], roots)          # root never moves
    assert np.array_equal(joints, before)            # inputs untouched


@pytest.mark.parametrize("seed", SEEDS)
def test_reachable_targets_are_reached(seed):
    rng = np.random.default_rng(seed)
    joints, lengths, targets, poles = random_batch(rng, 2000, SEGMENTS)
    tol = 1e-3
    out = fabrik.solve(joints, lengths, targets, poles, iterations=200,
                       tolerance=tol)
    err = np.linalg.norm(out[:, -1] - targets, axis=1)
    assert err.max() < tol
    # with the game's budget of 10 iterations most chains converge too
    out10 = fabrik.solve(joints, lengths, targets, poles, 10, tol)
    err10 = np.linalg.norm(out10[:, -1] - targets, axis=1)
    assert (err10 < tol).mean() > 0.9
    assert_lengths_kept(out10, lengths)


def test_stops_as_soon_as_within_tolerance():
    rng = np.random.default_rng(7)
    joints, lengths, targets, poles = random_batch(rng, 300, SEGMENTS)
    loose = fabrik.solve(joints, lengths, targets, None, 50, 1e-1)
    tight = fabrik.solve(joints, lengths, targets, None, 50, 1e-9)
    err_loose = np.linalg.norm(loose[:, -1] - targets, axis=1)
    err_tight = np.linalg.norm(tight[:, -1] - targets, axis=1)
    assert err_loose.max() < 1e-1
    assert np.median(err_tight) < 1e-8
    # a loose tolerance stopped earlier on at least some chains
    assert (err_loose > 1e-6).sum() > 10


@pytest.mark.parametrize("seed", SEEDS)
def test_unreachable_gives_straight_chain_toward_target(seed):
    rng = np.random.default_rng(seed)
    n = 300
    joints, lengths, _, poles = random_batch(rng, n, SEGMENTS)
    roots = joints[:, 0]
    full = lengths.sum(axis=1)
    u = unit(rng.normal(size=(n, 3)))
    scale = rng.uniform(1.0, 4.0, size=n)
    scale[:20] = 1.0                                  # exactly at full length
    targets = roots + u * (scale * full)[:, None]
    # targets exactly at full length must count as out of reach
    targets[:20] = roots[:20] + u[:20] * full[:20, None]
    out = fabrik.solve(joints, lengths, targets, poles)
    dist = np.linalg.norm(targets - roots, axis=1)
    straight = dist >= full
    assert straight[20:].all()
    cum = np.cumsum(lengths, axis=1)
    expect = roots[:, None, :] + (targets - roots)[:, None, :] / \
        dist[:, None, None] * cum[:, :, None]
    np.testing.assert_allclose(out[straight, 1:], expect[straight],
                               rtol=0, atol=1e-12)
    tip_dist = np.linalg.norm(out[:, -1] - roots, axis=1)
    np.testing.assert_allclose(tip_dist[straight], full[straight], rtol=1e-12)
    assert_lengths_kept(out, lengths)


# ---------------------------------------------------------------------------
# algorithm and pole
# ---------------------------------------------------------------------------

@pytest.mark.slow
@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("k", [2, 3, 4])
def test_matches_reference_transcription(seed, k):
    rng = np.random.default_rng(100 + seed)
    n = 60
    lengths = rng.uniform(0.3, 1.2, size=(n, k))
    joints, lengths, targets, poles = random_batch(rng, n, lengths[0],
                                                   reach=(0.2, 1.3))
    iters = rng.integers(1, 12, size=n)
    out = fabrik.solve(joints, lengths, targets, poles, iters, 1e-3)
    for c in range(n):
        ref = reference_solve(joints[c], lengths[c], targets[c], poles[c],
                              iters[c], 1e-3)
        np.testing.assert_allclose(out[c], ref, rtol=0, atol=1e-9)
    out_np = fabrik.solve(joints, lengths, targets, None, iters, 1e-3)
    for c in range(n):
        ref = reference_solve(joints[c], lengths[c], targets[c], None,
                              iters[c], 1e-3)
        np.testing.assert_allclose(out_np[c], ref, rtol=0, atol=1e-9)


def side(point, a, b, pole):
    """Dot of the point's and the pole's offsets normal to the line a-b."""
    n = unit(b - a)
    off_p = (point - a) - np.sum((point - a) * n, -1, keepdims=True) * n
    off_q = (pole - a) - np.sum((pole - a) * n, -1, keepdims=True) * n
    return np.sum(off_p * off_q, -1), np.linalg.norm(off_p, axis=-1)


@pytest.mark.parametrize("seed", SEEDS)
def test_two_bone_knee_on_pole_side(seed):
    rng = np.random.default_rng(seed)
    n = 1000
    joints, lengths, targets, poles = random_batch(rng, n, [0.9, 1.1],
                                                   reach=(0.3, 0.95))
    out = fabrik.solve(joints, lengths, targets, poles, 50, 1e-6)
    dot, off = side(out[:, 1], out[:, 0], out[:, 2], poles)
    bent = off > 1e-6
    assert bent.mean() > 0.99
    assert (dot[bent] > 0).all()
    # the knee is exactly in the plane of root, tip and pole
    normal = np.cross(out[:, 2] - out[:, 0], poles - out[:, 0])
    np.testing.assert_allclose(
        np.sum(normal * (out[:, 1] - out[:, 0]), -1), 0, atol=1e-9)


@pytest.mark.parametrize("seed", SEEDS)
def test_three_bone_knees_toward_pole(seed):
    rng = np.random.default_rng(seed)
    n = 1000
    joints, lengths, targets, poles = random_batch(rng, n, SEGMENTS,
                                                   reach=(0.3, 0.9))
    out = fabrik.solve(joints, lengths, targets, poles, 10, 1e-3)
    # the last inner joint was turned last: its axis is final
    dot, off = side(out[:, 2], out[:, 1], out[:, 3], poles)
    bent = off > 1e-6
    assert (dot[bent] > 0).all()
    # and the knees are on the pole's side of the root-tip line
    dot1, _ = side(out[:, 1], out[:, 0], out[:, 3], poles)
    dot2, _ = side(out[:, 2], out[:, 0], out[:, 3], poles)
    assert ((dot1 > 0) | (dot2 > 0)).mean() > 0.99


def test_pole_flips_the_knee():
    lengths = np.array([[1.0, 1.0]])
    joints = np.array([[[0, 0, 0], [0.5, 0.8, 0], [1.0, 0.0, 0.0]]])
    target = np.array([[1.5, 0.0, 0.0]])
    up = fabrik.solve(joints, lengths, target, np.array([[0.7, 3.0, 0.0]]),
                      30, 1e-9)
    down = fabrik.solve(joints, lengths, target, np.array([[0.7, -3.0, 0.0]]),
                        30, 1e-9)
    side_z = fabrik.solve(joints, lengths, target, np.array([[0.7, 0, 2.0]]),
                          30, 1e-9)
    assert up[0, 1, 1] > 0.5 and down[0, 1, 1] < -0.5
    assert side_z[0, 1, 2] > 0.5 and abs(side_z[0, 1, 1]) < 1e-9
    for out in (up, down, side_z):
        np.testing.assert_allclose(out[0, 2], target[0], atol=1e-6)
        assert_lengths_kept(out, lengths)
    # mirror images of each other
    np.testing.assert_allclose(up[0, 1] * [1, -1, 1], down[0, 1], atol=1e-9)


# ---------------------------------------------------------------------------
# degenerate inputs
# ---------------------------------------------------------------------------

def _check_finite_kept(out, joints, lengths):
    assert np.isfinite(out).all()
    assert_lengths_kept(out, lengths)
    assert np.array_equal(out[:, 0], joints[:, 0])


@pytest.mark.parametrize("use_pole", [True, False])
def test_collapsed_chain_unfolds_and_reaches(use_pole):
    rng = np.random.default_rng(3)
    n = 200
    roots = rng.uniform(-3, 3, size=(n, 3))
    joints = np.repeat(roots[:, None, :], 4, axis=1)          # all on root
    lengths = np.tile(SEGMENTS, (n, 1))
    targets = roots + unit(rng.normal(size=(n, 3))) * \
        rng.uniform(0.3, 2.0, size=(n, 1))
    poles = roots + np.array([0.0, 2.0, 0.0]) if use_pole else None
    out = fabrik.solve(joints, lengths, targets, poles, 10, 1e-3)
    _check_finite_kept(out, joints, lengths)
    err = np.linalg.norm(out[:, -1] - targets, axis=1)
    assert (err < 1e-3).mean() > 0.95
    # deterministic, and bent (not folded on the root-target line)
    assert np.array_equal(out, fabrik.solve(joints, lengths, targets, poles,
                                            10, 1e-3))
    _, off = side(out[:, 1], out[:, 0], targets, targets + 1.0)
    assert (off > 1e-3).mean() > 0.95


def test_straight_warm_start_with_target_on_its_line():
    # FABRIK alone can never bend a chain lying on the root-target line
    lengths = np.array([[0.6, 0.8, 0.9]] * 3)
    joints = np.array([[[0, 0, 0], [0.6, 0, 0], [1.4, 0, 0], [2.3, 0, 0]]] * 3,
                      dtype=float)
    targets = np.array([[1.5, 0, 0], [-1.0, 0, 0], [0.4, 0, 0]])
    for poles in (None, np.array([[1.0, 1.0, 0.0]] * 3)):
        out = fabrik.solve(joints, lengths, targets, poles, 10, 1e-3)
        _check_finite_kept(out, joints, lengths)
        assert (np.linalg.norm(out[:, -1] - targets, axis=1) < 1e-3).all()


def test_target_on_root():
    joints = np.array([
        [[0, 0, 0], [0, 0.6, 0], [0.8, 0.6, 0], [0.8, -0.3, 0]],   # bent
        [[0, 0, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0]],              # collapsed
        [[0, 0, 0], [0.6, 0, 0], [1.4, 0, 0], [2.3, 0, 0]],        # straight
    ], dtype=float)
    lengths = np.tile(SEGMENTS, (3, 1))
    targets = np.zeros((3, 3))
    for poles in (None, np.array([[0, 1.0, 0]] * 3), np.zeros((3, 3))):
        out = fabrik.solve(joints, lengths, targets, poles, 10, 1e-3)
        _check_finite_kept(out, joints, lengths)
    # two equal bones folded back onto the root
    j2 = np.array([[[1, 1, 1], [1, 2, 1], [1, 3, 1]],
                   [[1, 1, 1], [1, 1, 1], [1, 1, 1]]], dtype=float)
    l2 = np.array([[1.0, 1.0], [1.0, 1.0]])
    out = fabrik.solve(j2, l2, j2[:, 0], None, 10, 1e-3)
    _check_finite_kept(out, j2, l2)
    np.testing.assert_allclose(out[:, 2], j2[:, 0], atol=1e-9)


def test_target_on_tip_and_on_joint():
    joints = np.array([[[0, 0, 0], [0, 0.6, 0], [0.8, 0.6, 0],
                        [0.8, -0.3, 0]]] * 2, dtype=float)
    lengths = np.tile(SEGMENTS, (2, 1))
    targets = np.array([joints[0, 3], joints[0, 1]])
    out = fabrik.solve(joints, lengths, targets, None, 10, 1e-3)
    _check_finite_kept(out, joints, lengths)
    np.testing.assert_allclose(out[0], joints[0], atol=1e-12)  # already there


def test_degenerate_poles():
    rng = np.random.default_rng(11)
    n = 50
    joints, lengths, targets, _ = random_batch(rng, n, SEGMENTS)
    roots = joints[:, 0]
    cases = [
        roots.copy(),                                  # pole on the root
        targets.copy(),                                # pole on the target
        roots + (targets - roots) * 3.0,               # collinear, beyond
        roots + (targets - roots) * 0.5,               # collinear, between
        joints[:, 1].copy(),                           # pole on a joint
    ]
    for poles in cases:
        out = fabrik.solve(joints, lengths, targets, poles, 10, 1e-3)
        _check_finite_kept(out, joints, lengths)
        free = fabrik.solve(joints, lengths, targets, None, 10, 1e-3)
        np.testing.assert_array_equal(out[:, -1], free[:, -1])  # tip kept
    # the pole on the axis of a 2-bone knee leaves the knee where it is
    j = np.array([[[0, 0, 0], [0.5, 0.8660254037844386, 0], [1, 0, 0]]])
    ln = np.array([[1.0, 1.0]])
    t = np.array([[1.0, 0, 0]])
    a = fabrik.solve(j, ln, t, None, 10, 1e-9)
    b = fabrik.solve(j, ln, t, np.array([[5.0, 0, 0]]), 10, 1e-9)
    np.testing.assert_array_equal(a, b)


def test_zero_iterations_and_zero_tolerance():
    rng = np.random.default_rng(5)
    n = 100
    joints = rng.normal(size=(n, 4, 3))
    lengths = np.tile(SEGMENTS, (n, 1))
    targets = joints[:, 0] + unit(rng.normal(size=(n, 3))) * 1.2
    out = fabrik.solve(joints, lengths, targets, None, 0, 1e-3)
    _check_finite_kept(out, joints, lengths)
    # iterations=0 is one forward pass: each joint pulled toward its parent
    expect = joints.copy()
    for i in range(3):
        expect[:, i + 1] = expect[:, i] + unit(
            joints[:, i + 1] - expect[:, i]) * SEGMENTS[i]
    np.testing.assert_allclose(out, expect, rtol=0, atol=1e-12)
    out = fabrik.solve(joints, lengths, targets, None, 10, 0.0)
    _check_finite_kept(out, joints, lengths)


def test_huge_and_tiny_scales():
    rng = np.random.default_rng(9)
    base = random_batch(rng, 100, SEGMENTS)
    for scale in (1e-6, 1e3):
        joints, lengths, targets, poles = (a * scale for a in base)
        out = fabrik.solve(joints, lengths, targets, poles, 30, 1e-3 * scale)
        _check_finite_kept(out, joints, lengths)
        # relative to the bone itself, whatever the unit
        rel = np.abs(bone_lengths(out) - lengths) / lengths
        assert rel.max() <= BONE_LENGTH_RTOL
        err = np.linalg.norm(out[:, -1] - targets, axis=1)
        assert (err < 1e-3 * scale).mean() > 0.95


def test_zero_length_chain_and_inner_zero_bone():
    joints = np.array([[[1, 2, 3], [4, 5, 6], [7, 8, 9]],
                       [[0, 0, 0], [0, 1, 0], [1, 1, 0]]], dtype=float)
    lengths = np.array([[0.0, 0.0], [0.0, 1.0]])
    targets = np.array([[5.0, 5, 5], [0.5, 0.5, 0]])
    out = fabrik.solve(joints, lengths, targets, np.array([[0, 9.0, 0]] * 2))
    _check_finite_kept(out, joints, lengths)
    assert np.array_equal(out[0], np.tile([1.0, 2, 3], (3, 1)))
    np.testing.assert_array_equal(out[1, 1], out[1, 0])
    # effectively one bone of length 1, target inside: tip toward the target
    np.testing.assert_allclose(out[1, 2], unit([0.5, 0.5, 0]), atol=1e-12)
    # one bone only: tip toward the target at the bone length
    j1 = np.array([[[0, 0, 0], [0, 2, 0]]], dtype=float)
    o1 = fabrik.solve(j1, [[2.0]], [[1.0, 0, 0]])
    np.testing.assert_allclose(o1[0, 1], [2.0, 0, 0])


# ---------------------------------------------------------------------------
# batching
# ---------------------------------------------------------------------------

def test_padding_rows_with_fewer_bones():
    rng = np.random.default_rng(21)
    n = 300
    k = 5
    counts = rng.integers(1, k + 1, size=n)
    counts[:3] = [1, 2, 5]
    lengths = rng.uniform(0.2, 1.0, size=(n, k))
    lengths[np.arange(k)[None, :] >= counts[:, None]] = 0.0
    roots = rng.normal(size=(n, 3))
    joints = chain_from_dirs(roots, rng.normal(size=(n, k, 3)), lengths)
    joints += rng.normal(size=joints.shape) * 0.05    # padding not on tip
    joints[:, 0] = roots
    full = lengths.sum(axis=1)
    targets = roots + unit(rng.normal(size=(n, 3))) * \
        (rng.uniform(0.2, 1.3, size=n) * full)[:, None]
    poles = roots + rng.normal(size=(n, 3))
    assert np.array_equal(fabrik.bone_counts(lengths), counts)
    out = fabrik.solve(joints, lengths, targets, poles, 10, 1e-3)
    _check_finite_kept(out, joints, lengths)
    for c in range(n):
        m = counts[c]
        # padded joints are exactly on the tip
        assert np.array_equal(out[c, m:], np.repeat(out[c, m:m + 1], k + 1 - m,
                                                    axis=0))
        alone = fabrik.solve(joints[c:c + 1, :m + 1], lengths[c:c + 1, :m],
                             targets[c:c + 1], poles[c:c + 1], 10, 1e-3)
        assert np.array_equal(out[c, :m + 1], alone[0])


def test_per_row_iterations_and_tolerance():
    rng = np.random.default_rng(31)
    n = 400
    joints, lengths, targets, poles = random_batch(rng, n, SEGMENTS)
    iters = rng.integers(0, 20, size=n)
    tols = rng.choice([1e-1, 1e-3, 1e-6], size=n)
    out = fabrik.solve(joints, lengths, targets, poles, iters, tols)
    _check_finite_kept(out, joints, lengths)
    for c in range(0, n, 7):
        alone = fabrik.solve(joints[c:c + 1], lengths[c:c + 1],
                             targets[c:c + 1], poles[c:c + 1],
                             int(iters[c]), float(tols[c]))
        assert np.array_equal(out[c], alone[0])
    one = fabrik.solve(joints, lengths, targets, poles, 1, 1e-9)
    many = fabrik.solve(joints, lengths, targets, poles, 30, 1e-9)
    e1 = np.linalg.norm(one[:, -1] - targets, axis=1)
    e30 = np.linalg.norm(many[:, -1] - targets, axis=1)
    assert np.median(e30) < np.median(e1)


def test_deterministic_and_batch_equals_alone():
    rng = np.random.default_rng(41)
    n = 1000                          # large enough for the parallel kernel
    joints, lengths, targets, poles = random_batch(rng, n, SEGMENTS,
                                                   reach=(0.0, 1.2))
    a = fabrik.solve(joints, lengths, targets, poles)
    b = fabrik.solve(joints.copy(), lengths.copy(), targets.copy(),
                     poles.copy())
    assert np.array_equal(a, b)
    for c in range(n):
        alone = fabrik.solve(joints[c:c + 1], lengths[c:c + 1],
                             targets[c:c + 1], poles[c:c + 1])
        assert np.array_equal(a[c], alone[0])
    # shuffling the batch does not change any chain's result
    perm = rng.permutation(n)
    s = fabrik.solve(joints[perm], lengths[perm], targets[perm], poles[perm])
    assert np.array_equal(s, a[perm])


def test_out_argument_and_in_place():
    rng = np.random.default_rng(51)
    joints, lengths, targets, poles = random_batch(rng, 500, SEGMENTS)
    ref = fabrik.solve(joints, lengths, targets, poles)
    buf = np.empty_like(joints)
    got = fabrik.solve(joints, lengths, targets, poles, out=buf)
    assert got is buf and np.array_equal(buf, ref)
    inplace = joints.copy()
    got = fabrik.solve(inplace, lengths, targets, poles, out=inplace)
    assert got is inplace and np.array_equal(inplace, ref)
    # lists and float32 are accepted as inputs
    small = fabrik.solve(joints[:2].astype(np.float32).tolist(),
                         lengths[:2].tolist(), targets[:2].tolist())
    assert small.shape == (2, 4, 3)
    # empty batch
    assert fabrik.solve(np.zeros((0, 4, 3)), np.zeros((0, 3)),
                        np.zeros((0, 3))).shape == (0, 4, 3)


@pytest.mark.parametrize("bad", [
    dict(lengths=np.array([[0.6, -0.8, 0.9]])),
    dict(targets=np.array([[np.nan, 0, 0]])),
    dict(joints=np.full((1, 4, 3), np.inf)),
    dict(poles=np.array([[0, np.nan, 0]])),
    dict(lengths=np.array([[0.6, 0.8]])),
    dict(targets=np.zeros((2, 3))),
    dict(joints=np.zeros((1, 4, 2))),
    dict(iterations=-1),
    dict(iterations=np.array([1, 2])),
    dict(tolerance=-1e-3),
    dict(tolerance=np.nan),
    dict(out=np.zeros((1, 4, 3), dtype=np.float32)),
    dict(out=np.zeros((1, 3, 3))),
])
def test_bad_input_raises(bad):
    args = dict(joints=np.zeros((1, 4, 3)), lengths=np.array([SEGMENTS]),
                targets=np.array([[1.0, 0, 0]]), poles=None, iterations=10,
                tolerance=1e-3, out=None)
    args.update(bad)
    with pytest.raises(ValueError):
        fabrik.solve(**args)


# ---------------------------------------------------------------------------
# solve_from_pole: the straight start pose, the solve and the misses in one pass
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("n", [7, fabrik.solve_chains.min_items + fabrik.BLOCK + 3])
def test_solve_from_pole_is_solve_from_the_straight_pose(n):
    """Bit for bit the solve of ik.pole_start's pose; roots and poles placed as frames.body_to_world."""
    from arakne.systems.frames import body_to_world
    from arakne.systems.ik import pole_start

    rng = np.random.default_rng(3)
    k = 4
    lengths = rng.uniform(0.2, 1.0, (n, k))
    nb = rng.integers(0, k + 1, n)
    lengths[np.arange(k)[None, :] >= nb[:, None]] = 0.0  # padding (a row of zeros: no bone)
    roots = rng.normal(0.0, 2.0, (n, 3))
    poles = roots + rng.normal(0.0, 1.0, (n, 3))
    poles[:3] = roots[:3]  # a pole on its root: the pose goes up
    targets = roots + rng.normal(0.0, 1.2, (n, 3))  # some out of reach
    iters = rng.integers(0, 12, n)
    tols = rng.choice([0.0, 1e-3, 0.1], n)
    start = pole_start(roots, poles, lengths)
    want = fabrik.solve(start, lengths, targets, poles, iters, tols)
    got, miss, bad = fabrik.solve_from_pole(roots, poles, lengths, targets, nb, iters, tols)
    assert np.array_equal(got, want) and not bad.any()
    assert np.array_equal(miss, np.linalg.norm(want[np.arange(n), nb] - targets, axis=1))
    # from the body frames: the roots and poles are body_to_world's, to the bit
    s = 5
    pos = rng.normal(0.0, 3.0, (s, 3))
    up = unit(rng.normal(0.0, 1.0, (s, 3)))
    fwd = unit(np.cross(up, rng.normal(0.0, 1.0, (s, 3))))
    owner = rng.integers(0, s, n)
    root_local, pole_local = rng.normal(0.0, 0.5, (n, 3)), rng.normal(0.0, 0.5, (n, 3))
    r_out, p_out = np.empty((n, 3)), np.empty((n, 3))
    got, miss, bad = fabrik.solve_from_pole(r_out, p_out, lengths, targets, nb, iters, tols,
                                            body=(pos, up, fwd, root_local, pole_local, owner))
    r_want = body_to_world(pos, up, fwd, root_local, owner)
    p_want = body_to_world(pos, up, fwd, root_local + pole_local, owner)
    assert np.array_equal(r_out, r_want) and np.array_equal(p_out, p_want)
    assert np.array_equal(got, fabrik.solve(pole_start(r_want, p_want, lengths), lengths, targets, p_want,
                                            iters, tols))


@pytest.mark.parametrize("n", [5, fabrik.LANES + 1, fabrik.solve_chains.min_items + fabrik.BLOCK + 7])
@pytest.mark.parametrize("k", [2, 3, 4])
def test_solve_from_pole_lanes_are_the_scalar_solve(n, k):
    """The chains solved side by side (SIMD lanes) give the scalar kernel's joints to the bit,
    awkward chains mixed in (handed to the scalar kernel), and most chains do take the lanes."""
    from arakne.systems.ik import pole_start

    rng = np.random.default_rng(11 + k)
    lengths = rng.uniform(0.3, 1.0, (n, k))
    full = lengths.sum(axis=1)
    roots = rng.normal(0.0, 2.0, (n, 3))
    way = unit(rng.normal(0.0, 1.0, (n, 3)))
    targets = roots + way * (full * rng.uniform(0.2, 0.95, n))[:, None]
    poles = roots + rng.normal(0.0, 1.0, (n, 3))
    iters = rng.integers(1, 12, n)
    tols = rng.choice([1e-3, 1e-3, 1e-3, 1e-6, 0.0], n)
    awkward = rng.random(n) < 0.3
    for c in np.flatnonzero(awkward):
        case = rng.integers(0, 8)
        if case == 0:
            poles[c] = roots[c] + (targets[c] - roots[c]) * 2.0  # pole on the axis: collinear start
        elif case == 1:
            targets[c] = roots[c]  # target on the root
        elif case == 2:
            lengths[c, -1] = 0.0  # padding
        elif case == 3:
            lengths[c, 0] = 0.0  # a zero-length bone: coincident joints
        elif case == 4:
            targets[c] = roots[c] + way[c] * full[c] * 1.5  # out of reach
        elif case == 5:
            poles[c] = roots[c]  # pole on the root: the start goes up
        elif case == 6:
            iters[c] = 0
        else:
            targets[c] = roots[c] + way[c] * full[c] * 0.05  # inside the inner radius: all iterations
    nb = fabrik.bone_counts(lengths)
    start = pole_start(roots, poles, lengths)
    want = fabrik.solve(start, lengths, targets, poles, iters, tols)
    got, miss, bad = fabrik.solve_from_pole(roots, poles, lengths, targets, nb, iters, tols)
    assert got.tobytes() == want.tobytes() and not bad.any()
    out = start.copy()
    redo = np.empty(n, np.bool_)
    fabrik.vec_range(np.arange(n), n, out, out, False, lengths, targets, poles, iters, tols,
                     np.zeros(n, np.bool_), redo)
    assert out[~redo].tobytes() == want[~redo].tobytes()
    assert (~redo[~awkward]).mean() >= 0.6  # (a few need more than LANE_ITERS iterations)


def test_solve_from_pole_flags_what_solve_refuses():
    n = 6
    roots = np.zeros((n, 3))
    poles = np.tile([0.0, 1.0, 0.0], (n, 1))
    lengths = np.ones((n, 2))
    targets = np.tile([1.0, 0.5, 0.0], (n, 1))
    iters, tols = np.full(n, 10), np.full(n, 1e-3)
    targets[1, 0] = np.nan
    poles[2, 2] = np.inf
    lengths[3, 1] = -1.0
    iters[4] = -1
    tols[5] = np.nan
    _, _, bad = fabrik.solve_from_pole(roots, poles, lengths, targets, np.full(n, 2), iters, tols)
    assert bad.tolist() == [False, True, True, True, True, True]


# ---------------------------------------------------------------------------
# the warm start: chains that barely moved start from last frame's joints
# ---------------------------------------------------------------------------

def planted_legs(rng, n, k=3, move=0.033):
    """Solved chains (a crowd's last frame), then this frame's roots moved by ``move`` (a walking
    body's frame at 2 m/s), the targets (the planted feet) and poles where they were."""
    from arakne.systems.ik import pole_start

    lengths = rng.uniform(0.5, 0.9, (n, k))
    full = lengths.sum(axis=1)
    roots = rng.normal(0.0, 3.0, (n, 3))
    out = unit(rng.normal(0.0, 1.0, (n, 3)) * [1.0, 0.2, 1.0])
    targets = roots + out * (0.7 * full)[:, None] - [0.0, 0.5, 0.0]
    poles = roots + out * 0.5 + [0.0, 1.5, 0.0]
    nb, iters, tols = np.full(n, k), np.full(n, 10), np.full(n, 1e-3)
    last, miss, _ = fabrik.solve_from_pole(roots, poles, lengths, targets, nb, iters, tols)
    assert (miss < tols).all()
    step = unit(rng.normal(0.0, 1.0, (n, 3)) * [1.0, 0.0, 1.0]) * move
    return last, roots + step, poles + step, lengths, targets, nb, iters, tols, pole_start


def test_a_warm_chain_is_a_solve_within_tolerance_with_its_knee_toward_the_pole():
    rng = np.random.default_rng(5)
    last, roots, poles, lengths, targets, nb, iters, tols, _ = planted_legs(rng, 500)
    warm, miss, bad = fabrik.solve_from_pole(roots, poles, lengths, targets, nb, iters, tols, prev=last)
    cold, _, _ = fabrik.solve_from_pole(roots, poles, lengths, targets, nb, iters, tols)
    assert not bad.any() and (miss < tols).all()
    assert np.array_equal(warm[:, 0], roots)
    assert_lengths_kept(warm, lengths)
    assert not np.array_equal(warm, cold)  # it did start from somewhere else
    # the pole step still turned every knee: the last inner joint toward the pole about its axis
    dot, off = side(warm[:, 2], warm[:, 1], warm[:, 3], poles)
    assert (dot[off > 1e-6] > 0).all()
    # and the pose is the cold one's within a few centimetres (the knee of a planted leg follows;
    # a chain of three bones has a family of poses in the pole's plane, each start finds its own)
    off = np.linalg.norm(warm - cold, axis=-1).max(axis=1)
    assert np.median(off) < 0.02 and off.max() < 0.1


def test_a_warm_start_stops_sooner_for_a_leg_that_barely_moved():
    """With one iteration, the warm chains are within tolerance where the cold ones are not."""
    rng = np.random.default_rng(6)
    last, roots, poles, lengths, targets, nb, iters, tols, _ = planted_legs(rng, 400)
    one = np.ones_like(iters)
    _, warm_miss, _ = fabrik.solve_from_pole(roots, poles, lengths, targets, nb, one, tols, prev=last)
    _, cold_miss, _ = fabrik.solve_from_pole(roots, poles, lengths, targets, nb, one, tols)
    assert (warm_miss < tols).mean() > 0.6
    assert (cold_miss < tols).mean() < 0.3
    # a leg that did not move at all: its pose is kept to the rounding, after one iteration
    kept, miss, _ = fabrik.solve_from_pole(last[:, 0].copy(), poles - (roots - last[:, 0]), lengths, targets, nb,
                                           one, tols, prev=last)
    assert (miss < tols).all() and np.abs(kept - last).max() < 1e-3


def test_a_chain_that_moved_a_lot_or_a_bad_last_pose_is_solved_cold():
    from arakne.systems import tolerances as tl

    rng = np.random.default_rng(7)
    n = 40
    last, roots, poles, lengths, targets, nb, iters, tols, _ = planted_legs(rng, n)
    full = lengths.sum(axis=1)
    prev = last.copy()
    case = np.arange(n) % 5
    far = unit(rng.normal(0.0, 1.0, (n, 3)))
    jump = case == 1  # the root jumped (a respawn, a rebuilt rig)
    prev[jump] -= (far * (1.5 * tl.WARM_ROOT_SHARE * full)[:, None])[jump][:, None, :]
    moved = case == 2  # the foot's target moved on (a swing)
    targets[moved] += (far * (1.5 * tl.WARM_TIP_SHARE * full)[:, None])[moved]
    stretched = case == 3  # last pose's bones not at their lengths (a mod wrote the joints)
    prev[stretched, 2] += 1e-3
    prev[case == 4, 1, 0] = np.nan
    warm, _, bad = fabrik.solve_from_pole(roots, poles, lengths, targets, nb, iters, tols, prev=prev)
    cold, _, _ = fabrik.solve_from_pole(roots, poles, lengths, targets, nb, iters, tols)
    same = (warm == cold).all(axis=(1, 2))
    assert not bad.any()
    assert same[case != 0].all()  # bit for bit the cold solve
    assert not same[case == 0].any()  # (these did start warm)


@pytest.mark.parametrize("n", [9, fabrik.solve_chains.min_items + fabrik.BLOCK + 5])
def test_warm_lanes_are_the_python_solve_and_deterministic(n):
    """The warm lanes give their Python transcription's joints and flags to the bit (what runs while
    the kernels compile), awkward chains mixed in; two solves give the same bytes."""
    from arakne.systems import fabrik_lanes

    rng = np.random.default_rng(8)
    last, roots, poles, lengths, targets, nb, iters, tols, pole_start = planted_legs(rng, n)
    awkward = rng.random(n) < 0.3
    for c in np.flatnonzero(awkward):
        case = rng.integers(0, 5)
        if case == 0:
            iters[c] = 1  # stops on its budget, not its tolerance
        elif case == 1:
            tols[c] = 0.0  # never converges: more than LANE_ITERS iterations
        elif case == 2:
            line = np.linspace(0, 1, lengths.shape[1] + 1)[1:, None]
            last[c, 1:] = last[c, 0] + (targets[c] - last[c, 0]) * line  # last pose on the root-target line
        elif case == 3:
            targets[c] = roots[c] + (targets[c] - roots[c]) * 0.02  # inside the fold
        else:
            poles[c] = roots[c]
    start = pole_start(roots, poles, lengths)
    out = start.copy()
    redo = np.empty(n, np.bool_)
    skip = np.zeros(n, np.bool_)
    fabrik.vec_range(np.arange(n), n, out, last, True, lengths, targets, poles, iters, tols, skip, redo)
    want = start.copy()
    ok = np.array([fabrik_lanes._warm_lane_as_python(c, want, last, lengths, targets, poles, iters, tols, skip)
                   for c in range(n)])
    assert np.array_equal(~redo, ok) and 0.5 < ok.mean() < 1.0
    assert out.tobytes() == want.tobytes()
    a = fabrik.solve_from_pole(roots, poles, lengths, targets, nb, iters, tols, prev=last)
    b = fabrik.solve_from_pole(roots, poles, lengths, targets, nb, iters, tols, prev=last)
    assert all(x.tobytes() == y.tobytes() for x, y in zip(a, b))
    # the flagged ones are the cold solve's, to the bit
    cold = fabrik.solve_from_pole(roots, poles, lengths, targets, nb, iters, tols)[0]
    assert a[0][redo].tobytes() == cold[redo].tobytes()
