"""The body-frame kernels: plane fit, frame construction, transforms, smoothing."""

import numpy as np
import pytest
from helpers import unit
from arakne.systems.frames import (
    MAX_TURN,
    Y,
    angle_between,
    blend_up,
    body_to_world,
    forward_on,
    level_frame,
    line_normals,
    plane_normals,
    rotation,
    turn_toward,
    world_to_body,
)


def random_ups(rng, n, max_deg=60):
    tilt = np.radians(rng.uniform(0, max_deg, n))
    az = rng.uniform(0, 2 * np.pi, n)
    return np.stack([np.sin(tilt) * np.sin(az), np.cos(tilt), np.sin(tilt) * np.cos(az)], 1)


def groups_on_planes(rng, normals, counts):
    pts = []
    for n, k in zip(normals, counts):
        a = unit(np.cross(n, [1.0, 0.0, 0.0]))
        b = np.cross(n, a)
        uv = rng.uniform(-2, 2, (k, 2))
        pts.append(rng.uniform(-5, 5, 3) + uv[:, :1] * a + uv[:, 1:] * b)
    start = np.concatenate([[0], np.cumsum(counts)[:-1]])
    return np.concatenate(pts), start, np.asarray(counts)


def test_plane_fit_recovers_the_normal_for_any_leg_count():
    rng = np.random.default_rng(1)
    counts = [3, 4, 6, 8, 12, 16, 32]
    normals = random_ups(rng, len(counts))
    pts, start, count = groups_on_planes(rng, normals, counts)
    got, ok = plane_normals(pts, np.ones(len(pts), bool), start, count, np.tile(Y, (len(counts), 1)))
    assert ok.all()
    assert np.degrees(angle_between(got, normals)).max() < 1e-6  # and on the reference's side


def test_plane_fit_uses_only_the_planted_feet_and_refuses_lines():
    rng = np.random.default_rng(2)
    n = random_ups(rng, 1)
    pts, start, count = groups_on_planes(rng, n, [8])
    use = np.ones(8, bool)
    use[:3] = False
    pts[:3] += [0.0, 3.0, 0.0]  # lifted feet far off the plane: ignored
    got, ok = plane_normals(pts, use, start, count, np.array([Y]))
    assert ok[0] and np.degrees(angle_between(got, n))[0] < 1e-6
    line = np.array([[0, 0, 0], [0, 0, 1], [0, 0, 2.0], [0, 0.0, 3.0]])
    ref = np.array([[0.0, 0.8, 0.6]])
    got, ok = plane_normals(line, np.ones(4, bool), np.array([0]), np.array([4]), ref)
    assert not ok[0] and np.array_equal(got, ref)  # no plane: keep the reference
    got, ok = plane_normals(pts, use & (np.arange(8) < 5), start, count, ref)
    assert not ok[0]  # two planted feet are not a plane


def test_two_feet_give_the_plane_through_them_nearest_the_ground():
    feet = np.array([[1.0, 0.3, 0.0], [-1.0, -0.3, 0.0]])  # a sideways slope
    ground = np.tile(unit(np.array([0.3, 1.0, 0.2])), (2, 1))
    got, ok = line_normals(feet, np.ones(2, bool), np.array([0]), np.array([2]), ground, np.array([Y]))
    assert ok[0]
    line = unit(feet[0] - feet[1])
    assert abs(np.dot(got[0], line)) < 1e-12 and got[0, 1] > 0
    assert got[0, 2] > 0  # keeps the ground's pitch


def test_frame_is_orthonormal_right_handed_and_keeps_the_heading():
    rng = np.random.default_rng(3)
    up = random_ups(rng, 200, max_deg=75)
    yaw = rng.uniform(-np.pi, np.pi, 200)
    fwd = forward_on(up, yaw)
    assert np.allclose(np.linalg.norm(fwd, axis=1), 1.0, atol=1e-12)
    assert np.abs(np.sum(up * fwd, axis=1)).max() < 1e-12
    heading = np.arctan2(fwd[:, 0], fwd[:, 2])
    assert np.abs((heading - yaw + np.pi) % (2 * np.pi) - np.pi).max() < 1e-12
    rot = rotation(up, fwd)
    assert np.allclose(np.einsum("sji,sjk->sik", rot, rot), np.eye(3), atol=1e-12)
    assert np.allclose(np.linalg.det(rot), 1.0)
    assert np.allclose(rot[:, :, 0], np.cross(up, fwd))  # left = up x forward


def test_walls_get_a_forward_in_their_plane():
    up = np.array([[0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])  # two walls
    fwd = forward_on(up, np.array([0.0, 0.5]), previous=np.array([[0.0, 1.0, 0.0], [0.0, 1.0, 0.1]]))
    assert np.abs(np.sum(up * fwd, axis=1)).max() < 1e-12
    assert np.allclose(np.linalg.norm(fwd, axis=1), 1.0)
    assert fwd[0, 1] == pytest.approx(1.0)  # forward can point straight up a wall


def test_level_frame_is_exactly_the_yaw_convention():
    yaw = np.array([0.0, 0.7, -2.0])
    up, fwd = level_frame(yaw)
    assert np.array_equal(up, np.tile(Y, (3, 1)))
    assert np.array_equal(forward_on(up, yaw), fwd)
    local = np.array([[0.5, 0.2, 0.7], [-0.5, -0.6, 0.1], [0.0, 1.0, -1.0]])
    pos = np.array([[1.0, 2.0, 3.0], [0.0, 0.0, 0.0], [-4.0, 1.0, 2.0]])
    w = body_to_world(pos, up, fwd, local)
    c, s = np.cos(yaw), np.sin(yaw)
    old = np.stack([pos[:, 0] + local[:, 0] * c + local[:, 2] * s, pos[:, 1] + local[:, 1],
                    pos[:, 2] - local[:, 0] * s + local[:, 2] * c], 1)
    assert np.allclose(w, old, atol=1e-15)


def test_world_to_body_inverts_body_to_world_with_owners():
    rng = np.random.default_rng(4)
    up = random_ups(rng, 3)
    fwd = forward_on(up, rng.uniform(-3, 3, 3))
    pos = rng.normal(size=(3, 3))
    owner = np.array([0, 0, 1, 2, 2, 2])
    local = rng.normal(size=(6, 3))
    w = body_to_world(pos, up, fwd, local, owner)
    assert np.allclose(world_to_body(pos, up, fwd, w, owner), local, atol=1e-12)
    assert np.allclose(np.linalg.norm(w - pos[owner], axis=1), np.linalg.norm(local, axis=1))


def test_tilt_zero_is_exactly_up_and_values_between_blend():
    target = unit(np.array([[0.5, 1.0, 0.0], [0.0, 1.0, -0.4], [0.2, 0.9, 0.3]]))
    assert np.array_equal(blend_up(target, np.zeros(3)), np.tile(Y, (3, 1)))
    assert np.allclose(blend_up(target, np.ones(3)), target)
    half = blend_up(target, np.full(3, 0.5))
    ys = np.tile(Y, (3, 1))
    assert np.allclose(angle_between(half, ys), 0.5 * angle_between(target, ys))
    assert np.allclose(angle_between(half, target), 0.5 * angle_between(target, ys))


def test_smoothing_caps_the_turn_and_settles():
    up = np.tile(Y, (1, 1))
    goal = unit(np.array([[0.0, 1.0, 1.0]]))  # 45 degrees away
    turns = []
    for _ in range(60):
        new = turn_toward(up, goal, 0.13)
        turns.append(float(angle_between(new, up)[0]))
        up = new
    assert max(turns) <= MAX_TURN + 1e-12 and MAX_TURN < np.radians(4.0)
    assert np.degrees(angle_between(up, goal)[0]) < 0.1
    assert np.allclose(np.linalg.norm(up, axis=1), 1.0)


def test_smoothing_does_not_shiver_with_a_jumping_plane():
    """Each lift-off and landing moves the fitted plane a few degrees at once (every few frames)."""
    rng = np.random.default_rng(5)
    base = unit(np.array([0.2, 1.0, 0.1]))
    up = base[None].copy()
    goals, out = [], []
    noisy = base[None]
    for f in range(600):
        if f % 6 == 0:
            noisy = unit(base + rng.normal(0, 0.03, 3))[None]  # a few degrees, piecewise constant
        up = turn_toward(up, noisy, 1.0 - np.exp(-(1 / 60) / 0.12))
        goals.append(noisy[0])
        out.append(up[0])
    goals, out = np.array(goals), np.array(out)
    jump = np.degrees(angle_between(goals[1:], goals[:-1])).max()
    step = np.degrees(angle_between(out[1:], out[:-1]))
    assert step.max() < 0.2 * jump  # the body turns a fraction of each jump a frame
    assert np.degrees(angle_between(out, np.tile(base, (600, 1)))).mean() < 1.5


def test_group_eigh_matches_lapack_on_the_scatter_of_each_group():
    from arakne.systems.frames import group_eigh

    rng = np.random.default_rng(7)
    count = rng.integers(2, 12, size=300)
    start = np.concatenate([[0], np.cumsum(count)[:-1]])
    pts = rng.normal(size=(count.sum(), 3)) * rng.uniform(0.01, 2.0, size=3)
    use = rng.random(count.sum()) > 0.25
    m, vals, vecs = group_eigh(pts, use, start, count)
    for g in range(300):
        p = pts[start[g]:start[g] + count[g]][use[start[g]:start[g] + count[g]]]
        assert m[g] == len(p)
        d = p - p.mean(axis=0) if len(p) else np.zeros((0, 3))
        scatter = d.T @ d
        ev = np.linalg.eigvalsh(scatter)
        np.testing.assert_allclose(vals[g], ev, atol=1e-12)
        np.testing.assert_allclose(vecs[g] @ np.diag(vals[g]) @ vecs[g].T, scatter, atol=1e-12)
        np.testing.assert_allclose(vecs[g].T @ vecs[g], np.eye(3), atol=1e-12)


def test_parallel_frame_kernels_give_the_serial_results_bit_for_bit():
    """From a parallel batch of bodies the feet-plane fit and the frame turn run on every core: same bits."""
    from arakne.systems import frames

    rng = np.random.default_rng(11)
    s = frames._orient.min_items + 517
    count = rng.integers(0, 9, s)
    start = np.concatenate([[0], np.cumsum(count)[:-1]])
    pts = rng.normal(0.0, 1.0, (int(count.sum()), 3))
    use = rng.random(len(pts)) < 0.8
    par = frames._group_eigh.parallel(pts, use, start, count)
    ser = frames._group_eigh.serial(pts, use, start, count)
    assert all(np.array_equal(a, b) for a, b in zip(par, ser))
    unit = rng.normal(0.0, 1.0, (3, s, 3))
    unit /= np.linalg.norm(unit, axis=2, keepdims=True)
    normal, up, fwd = unit
    ok = rng.random(s) < 0.9
    tilt = rng.choice([0.0, 0.5, 1.0], s)
    yaw = rng.uniform(-3.0, 3.0, s)
    for snap in (False, True):
        outs = [(np.empty((s, 3)), np.empty((s, 3))) for _ in range(2)]
        frames._orient.parallel(normal, ok, tilt, up, yaw, fwd, 0.2, frames.MAX_TURN, snap, *outs[0])
        frames._orient.serial(normal, ok, tilt, up, yaw, fwd, 0.2, frames.MAX_TURN, snap, *outs[1])
        assert np.array_equal(outs[0][0], outs[1][0]) and np.array_equal(outs[0][1], outs[1][1])
        assert not np.allclose(outs[0][0], up)  # the bodies did turn


def test_the_compiled_forward_on_gives_its_numpy_twins_bits():
    from arakne.systems.frames import _forward_on_numpy

    rng = np.random.default_rng(5)
    n = 3000
    up = rng.normal(size=(n, 3))
    up[: n // 3, 1] = np.abs(up[: n // 3, 1]) + 1.0  # level ground, slopes, walls and ceilings
    up /= np.linalg.norm(up, axis=1, keepdims=True)
    yaw = rng.uniform(-7, 7, n)
    previous = rng.normal(size=(n, 3))
    for prev in (None, previous):
        want = np.empty_like(up)
        _forward_on_numpy(up, yaw, up if prev is None else prev, prev is not None, want)
        assert forward_on(up, yaw, prev).tobytes() == want.tobytes()
