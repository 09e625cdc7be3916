"""Solid-geometry kernels: signed distance, segment penetration and general rays."""

import math

import numpy as np
import pytest
from numba import njit

from helpers import obs
from arakne.systems import solids
from arakne.systems.raycast import cast_down
from arakne.systems.solids import (
    box_frames,
    box_penetration,
    cast_rays,
    segment_penetration,
    signed_distance,
    surface_normal,
)
from arakne.systems.terrain_gen import height_at, heightfield
from arakne.systems.tolerances import BOX_TERRAIN_TOL, TERRAIN_SEGMENT_TOL



@njit(cache=True, nogil=True)
def _sd_linear(P, H, size, data, D, N):
    """Every point through ``sd_union`` (the loop over all obstacles): the reference for the grid search."""
    R = H.shape[0]
    for r in range(P.shape[0]):
        d, a, b, c = solids.sd_union(H, R, size, data, P[r, 0], P[r, 1], P[r, 2])
        D[r] = d
        N[r, 0] = a
        N[r, 1] = b
        N[r, 2] = c


@njit(cache=True, nogil=True)
def _segments_linear(A, B, H, size, data, tol, out):
    """Every segment through ``segment_depth`` (the loop over all obstacles): the reference for the grid search."""
    R = H.shape[0]
    for r in range(A.shape[0]):
        out[r] = solids.segment_depth(H, R, size, data, A[r, 0], A[r, 1], A[r, 2], B[r, 0], B[r, 1], B[r, 2], tol)


NONE = np.full((2, 2), -1e6)  # terrain far below: obstacles alone
PLANE = np.zeros((2, 2))
SIZE = 40.0


def to_world(c, yaw, local):
    """Body->world with yaw about +y (x' = x cos + z sin, z' = -x sin + z cos)."""
    local = np.atleast_2d(np.asarray(local, dtype=float))
    co, si = math.cos(yaw), math.sin(yaw)
    out = np.empty_like(local)
    out[:, 0] = local[:, 0] * co + local[:, 2] * si
    out[:, 1] = local[:, 1]
    out[:, 2] = -local[:, 0] * si + local[:, 2] * co
    return out + np.asarray(c, dtype=float)


def sd(points, ob, heights=NONE, size=SIZE):
    return signed_distance(np.asarray(points, float), heights, size, ob, with_normal=True)


# ---------------------------------------------------------------- signed distance per shape

YAW = 0.7
BOX = [1.0, 2.0, -1.0, 1.0, 0.5, 2.0, YAW]


def test_box_distances_and_normals_with_yaw():
    c, ob = BOX[:3], obs(boxes=[BOX])
    local = [[1.5, 0, 0], [0, 0, -2.25], [0, 1.5, 0],  # faces: 0.5, 0.25, 1.0 outside
             [1.3, 0.9, 0],  # edge: (0.3, 0.4) -> 0.5
             [2.0, 1.5, 3.0],  # corner: (1, 1, 1) -> sqrt 3
             [0.9, 0, 0], [0, -0.3, 1.0], [0, 0, 0]]  # inside: 0.1 to +x, 0.2 to -y, centre 0.5 to +-y
    d, n = sd(to_world(c, YAW, local), ob)
    assert d == pytest.approx([0.5, 0.25, 1.0, 0.5, math.sqrt(3), -0.1, -0.2, -0.5])
    want = [[1, 0, 0], [0, 0, -1], [0, 1, 0], [0.6, 0.8, 0], np.ones(3) / math.sqrt(3),
            [1, 0, 0], [0, -1, 0]]
    assert np.allclose(n[:7], to_world([0, 0, 0], YAW, want), atol=1e-12)
    assert abs(n[7, 1]) == pytest.approx(1.0)


def test_ramp_faces_edges_and_inside():
    cx, cy, cz, hx, hy, hz = 0.0, 1.0, 0.0, 1.0, 1.0, 2.0
    r = [cx, cy, cz, hx, hy, hz, YAW]
    ob = obs(ramps=[r])
    k = hy / hz
    up = np.array([0.0, 1.0, -k]) / math.sqrt(1 + k * k)  # slope normal (local)
    on_slope = np.array([0.0, 0.0, 0.0])  # the slope passes through the centre
    local = [on_slope + 0.3 * up,  # above the slope
             [0, 0, 2.5],  # behind the high (back) face, at mid height: 0.5
             [0, -1.4, 0],  # under the bottom: 0.4
             [1.2, -0.5, 1.0],  # beside a side face: 0.2
             [0, -1.3, -2.4],  # beyond the low edge (z=-2, y=-1): |(-0.4, -0.3)| = 0.5
             [0, 1.3, 2.4],  # beyond the top edge (z=2, y=1): (0.4, 0.3) -> 0.5
             [0, -0.9, 1.9],  # inside near the bottom-back corner: 0.1 to both
             [0, -0.2, 0.8]]  # inside: slope distance (0.4 - (-0.2))*... vs others
    d, n = sd(to_world(r[:3], YAW, local), ob)
    slope_in = (k * 0.8 - (-0.2)) / math.sqrt(1 + k * k)
    assert d[:7] == pytest.approx([0.3, 0.5, 0.4, 0.2, 0.5, 0.5, -0.1])
    assert d[7] == pytest.approx(-min(slope_in, 0.8, 1.2, 1.0))
    assert np.allclose(n[0], to_world([0, 0, 0], YAW, up)[0])
    assert np.allclose(n[1], to_world([0, 0, 0], YAW, [0, 0, 1])[0])
    assert np.allclose(n[2], [0, -1, 0]) and np.allclose(n[3], to_world([0, 0, 0], YAW, [1, 0, 0])[0])
    assert np.allclose(n[4], to_world([0, 0, 0], YAW, [0, -0.6, -0.8])[0])
    # a point above the slope but behind it is nearer the top edge than the plane
    d2, _ = sd(to_world(r[:3], YAW, [[0, 2.0, 2.0]]), ob)
    assert d2[0] == pytest.approx(1.0)


def test_sphere_and_cylinder():
    ob = obs(spheres=[[0.0, 1.0, 0.0, 0.5]], cylinders=[[5.0, 1.0, 0.0, 0.5, 1.0]])
    d, n = sd([[0, 2.0, 0], [0.3, 1.0, 0.0], [0, 1, 0],
               [5.0, 2.5, 0.0], [5.8, 1.2, 0.0], [5.8, 2.4, 0], [5.0, 1.1, 0.2], [5.0, 1.95, 0.0]], ob)
    assert d == pytest.approx([0.5, -0.2, -0.5, 0.5, 0.3, 0.5, -0.3, -0.05])
    assert np.allclose(n[0], [0, 1, 0]) and np.allclose(n[1], [1, 0, 0])
    assert np.allclose(n[3], [0, 1, 0]) and np.allclose(n[4], [1, 0, 0]) and np.allclose(n[5], [0.6, 0.8, 0])
    assert np.allclose(n[6], [0, 0, 1]) and np.allclose(n[7], [0, 1, 0])


def test_union_is_the_nearest_solid_and_the_deepest_inside():
    ob = obs(boxes=[[0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 0.0]], spheres=[[0.5, 0.0, 0.0, 1.0]])
    d, _ = sd([[3.0, 0, 0], [0.9, 0, 0], [-2.0, 0, 0]], ob)
    # 3.0: the sphere reaches 1.5 -> 1.5; 0.9 is 0.1 inside the box, 0.6 inside the sphere -> -0.6
    assert d == pytest.approx([1.5, -0.6, 1.0])


# ---------------------------------------------------------------- terrain


def brute_terrain_sd(H, size, P):
    """Independent exact distance: every surface triangle and the walls as triangles down to -100."""
    R = H.shape[0]
    xs = np.linspace(-size / 2, size / 2, R)
    V = np.stack(np.meshgrid(xs, xs), -1)  # V[i, j] = (x_j, z_i)
    tris = []
    for i in range(R - 1):
        for j in range(R - 1):
            p = lambda a, b: (V[a, b, 0], H[a, b], V[a, b, 1])
            tris.append((p(i, j), p(i + 1, j + 1), p(i, j + 1)))
            tris.append((p(i, j), p(i + 1, j), p(i + 1, j + 1)))
    low = -100.0
    for side in range(4):
        for q in range(R - 1):
            idx = [(0, q), (0, q + 1)] if side == 0 else [(R - 1, q), (R - 1, q + 1)] if side == 1 else \
                [(q, 0), (q + 1, 0)] if side == 2 else [(q, R - 1), (q + 1, R - 1)]
            (a, b), (c, e) = idx
            A = (V[a, b, 0], H[a, b], V[a, b, 1])
            B = (V[c, e, 0], H[c, e], V[c, e, 1])
            tris.append((A, B, (B[0], low, B[2])))
            tris.append((A, (B[0], low, B[2]), (A[0], low, A[2])))
    T = np.array(tris)  # (m, 3, 3)
    out = []
    for p in P:
        best = np.inf
        a, b, c = T[:, 0], T[:, 1], T[:, 2]
        nrm = np.cross(b - a, c - a)
        nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
        dist = np.einsum("ij,ij->i", p - a, nrm)
        proj = p - dist[:, None] * nrm
        inside = np.ones(len(T), bool)
        for u, v in ((a, b), (b, c), (c, a)):
            inside &= np.einsum("ij,ij->i", np.cross(v - u, proj - u), nrm) >= -1e-12
        best = np.abs(dist[inside]).min(initial=np.inf)
        for u, v in ((a, b), (b, c), (c, a)):
            e = v - u
            t = np.clip(np.einsum("ij,ij->i", p - u, e) / np.einsum("ij,ij->i", e, e), 0, 1)
            best = min(best, np.linalg.norm(p - (u + t[:, None] * e), axis=1).min())
        inside_solid = abs(p[0]) <= size / 2 and abs(p[2]) <= size / 2 and p[1] <= height_at(H, size, p[0], p[2])
        out.append(-best if inside_solid else best)
    return np.array(out)


def test_terrain_signed_distance_matches_brute_force():
    rng = np.random.default_rng(3)
    R, size = 7, 6.0
    H = rng.uniform(0.0, 2.0, (R, R))
    P = np.column_stack([rng.uniform(-4.5, 4.5, 300), rng.uniform(-1.0, 3.5, 300), rng.uniform(-4.5, 4.5, 300)])
    d, n = signed_distance(P, H, size, None, with_normal=True)
    want = brute_terrain_sd(H, size, P)
    assert np.allclose(d, want, atol=1e-9)
    assert (np.sign(d) == np.sign(want)).all() and (d < 0).any() and (d > 0).any()
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0)
    # the normal is the gradient: a small step along it changes d by the step
    step = 1e-4
    d2 = signed_distance(P + step * n, H, size, None)
    far = np.abs(d) > 0.05
    assert np.allclose((d2 - d)[far], step, atol=2e-6)


def _many_obstacles(rng, n, size):
    def centres(m):
        return np.column_stack([rng.uniform(-size / 2, size / 2, m), rng.uniform(0.0, 2.5, m),
                                rng.uniform(-size / 2, size / 2, m)])
    q = n // 4
    return obs(boxes=np.column_stack([centres(q), rng.uniform(0.2, 1.5, (q, 3)), rng.uniform(-3, 3, q)]),
               ramps=np.column_stack([centres(q), rng.uniform(0.2, 1.5, (q, 3)), rng.uniform(-3, 3, q)]),
               spheres=np.column_stack([centres(q), rng.uniform(0.2, 1.5, q)]),
               cylinders=np.column_stack([centres(q), rng.uniform(0.2, 1.5, (q, 2))]))


@pytest.mark.slow
@pytest.mark.parametrize("n_obstacles, terrain", [(40, "hills"), (160, "plane"), (400, "hills")])
def test_distance_from_the_grid_is_the_loop_over_every_obstacle(n_obstacles, terrain):
    """The search over the grid cells near a point gives bit for bit what the loop over all obstacles does:
    points anywhere (far off, high up, inside), on faces and corners, and between touching boxes."""
    from arakne.systems.ground_data import MAXX, MAXY, MINZ, pack_obstacles
    from arakne.systems.parallel import PARALLEL_WORK as PARALLEL_MIN

    rng = np.random.default_rng(n_obstacles)
    size = 30.0
    ob = _many_obstacles(rng, n_obstacles, size)
    # boxes face to face: points halfway are as near to each, and the first obstacle wins the tie;
    # the second pair's first box lies in later grid rows (larger z) than its second
    H = (heightfield("noise", size, 48, 2, {"amplitude": 1.5, "octaves": 3}) if terrain == "hills"
         else np.zeros((2, 2)))
    y = float(height_at(H, size, -8.0, 0.625)) + 1.2
    ob.boxes = np.concatenate([ob.boxes, [[0.0, 1.0, 0.0, 1.0, 1.0, 1.0, 0.0], [2.5, 1.0, 0.0, 1.0, 1.0, 1.0, 0.0],
                                          [-8.0, y, 2.25, 1.0, 1.0, 1.0, 0.0], [-8.0, y, -1.0, 1.0, 1.0, 1.0, 0.0]]])
    po = pack_obstacles(ob)
    m = 30000
    P = np.column_stack([rng.uniform(-0.7 * size, 0.7 * size, m), rng.uniform(-3.0, 15.0, m),
                         rng.uniform(-0.7 * size, 0.7 * size, m)])
    k = rng.integers(0, len(po.data), 4000)
    P[:2000] = np.column_stack([po.data[k[:2000], MAXX], po.data[k[:2000], MAXY], po.data[k[:2000], MINZ]])
    P[2000:4000] = po.data[k[2000:], 1:4] + rng.normal(0.0, 0.3, (2000, 3))
    P[4000:4100] = np.column_stack([np.full(100, 1.25), rng.uniform(0.2, 1.8, 100), rng.uniform(-0.9, 0.9, 100)])
    P[4100:4200] = np.column_stack([rng.uniform(-8.9, -7.1, 100), y + rng.uniform(-0.3, 0.9, 100), np.full(100, 0.625)])
    D0, N0 = np.empty(m), np.empty((m, 3))
    _sd_linear(P, H, size, po.data, D0, N0)
    for n in (PARALLEL_MIN - 1, m):  # the serial kernel and the parallel one
        D, N = solids.signed_distance(P[:n], H, size, ob, with_normal=True)
        assert np.array_equal(D, D0[:n]) and np.array_equal(N, N0[:n])
    assert (D0 < 0).any() and (D0 > 0).any()


def test_terrain_surface_normal_is_the_triangle_normal():
    R, size = 3, 2.0
    H = np.zeros((R, R))
    H[0, 1] = 1.0  # the triangle u >= v of cell (0, 0): h = u - v, normal (-1, 1, 1)/sqrt 3
    x, z = -0.5, -0.8
    p = np.array([[x, float(height_at(H, size, x, z)), z]])
    assert np.allclose(surface_normal(p, H, size, None), np.array([-1.0, 1.0, 1.0]) / math.sqrt(3))
    assert abs(signed_distance(p, H, size, None)[0]) < 1e-12


# ---------------------------------------------------------------- segment penetration


def sampled_depth(a, b, heights, size, ob, k=2001):
    t = np.linspace(0.0, 1.0, k)
    pts = a[:, None, :] + t[None, :, None] * (b - a)[:, None, :]
    d = signed_distance(pts.reshape(-1, 3), heights, size, ob).reshape(len(a), k)
    return np.maximum(-d, 0.0).max(axis=1)


def test_bone_through_a_bar_and_past_each_shape():
    ob = obs(boxes=[[0.0, 1.0, 0.0, 2.0, 0.05, 0.05, 0.0]],  # a thin bar along x, 10 cm square
             spheres=[[5.0, 1.0, 0.0, 0.5]], cylinders=[[-5.0, 1.0, 0.0, 0.5, 1.0]],
             ramps=[[0.0, 1.0, 5.0, 1.0, 1.0, 1.0, 0.0]])
    a = np.array([[0.3, 1.5, 0.0], [0.3, 1.5, 0.2], [5.3, 2.0, 0.0], [-5.0, 3.0, 0.2],
                  [0.0, 1.0, 3.0], [0.0, 2.5, 4.0]])
    b = np.array([[0.3, 0.5, 0.0], [0.3, 0.5, 0.2], [5.3, 0.0, 0.0], [-5.0, -1.0, 0.2],
                  [0.0, 1.0, 7.0], [0.0, 0.9, 6.5]])
    got = segment_penetration(a, b, NONE, SIZE, ob)
    assert got[:4] == pytest.approx([0.05, 0.0, 0.5 - 0.3, 0.3])
    # along the ramp's axis at mid height: deepest where the slope and the back face are equally near
    assert got[4] == pytest.approx(math.sqrt(2) - 1)
    want = sampled_depth(a, b, NONE, SIZE, ob)
    L = np.linalg.norm(b - a, axis=1)
    assert (got >= want - 1e-12).all() and (got <= want + L / 2000 + 1e-12).all()


@pytest.mark.slow
def test_segments_on_hills_with_obstacles_match_dense_sampling():
    rng = np.random.default_rng(5)
    size = 20.0
    H = heightfield("noise", size, 48, 4, {"amplitude": 3.0, "frequency": 0.15})
    ob = obs(boxes=[[1.0, 2.0, 1.0, 1.0, 0.6, 1.5, 0.4]], ramps=[[-3.0, 2.0, 2.0, 1.0, 1.0, 2.0, 1.1]],
             spheres=[[3.0, 2.5, -3.0, 1.0]], cylinders=[[-2.0, 2.0, -3.0, 0.6, 1.0]])
    n = 400
    a = np.column_stack([rng.uniform(-6, 6, n), rng.uniform(0.0, 4.0, n), rng.uniform(-6, 6, n)])
    b = a + rng.normal(0.0, 0.6, (n, 3))
    got = segment_penetration(a, b, H, size, ob)
    want = sampled_depth(a, b, H, size, ob)
    L = np.linalg.norm(b - a, axis=1)
    assert (got > 0).sum() > 40 and (got == 0).sum() > 40
    assert (got >= want - TERRAIN_SEGMENT_TOL - 1e-9).all()
    assert (got <= want + L / 2000 + 1e-9).all()
    assert ((got > 0) == (want > 0)).mean() > 0.99  # exact in sign; sampling may miss a grazing touch


def test_chain_depths_found_clear_at_once_are_the_walks_depths():
    """The quick exit (a bone above the height vertices under it, off every obstacle's bounds) is exact.

    Chains laid on hills (on the surface, a hair above or below it, lower, higher) with obstacles:
    every chain's depth is bit for bit the deepest of its bones by the full terrain walk and the
    obstacles (serial and parallel kernels).
    """
    from arakne.systems.parallel import PARALLEL_WORK as PARALLEL_MIN
    from arakne.systems.solids import terrain_depth_max, chain_penetration

    rng = np.random.default_rng(11)
    size = 20.0
    H = heightfield("noise", size, 48, 4, {"amplitude": 3.0, "frequency": 0.15})
    ob = obs(boxes=[[1.0, 2.0, 1.0, 1.0, 0.6, 1.5, 0.4]], spheres=[[3.0, 2.5, -3.0, 1.0]])
    lift = 1e-3
    for n in (60, PARALLEL_MIN):
        J = np.empty((n, 4, 3))
        J[:, 0, 0], J[:, 0, 2] = rng.uniform(-11, 11, n), rng.uniform(-11, 11, n)
        for i in range(1, 4):
            J[:, i] = J[:, i - 1] + rng.normal(0.0, 0.4, (n, 3))
        off = rng.choice([-0.05, -lift, -lift + 1e-12, -lift - 1e-12, 0.0, 0.02, 0.5], (n, 4))
        J[:, :, 1] = height_at(H, size, J[:, :, 0], J[:, :, 2]) + off
        nb = rng.integers(0, 4, n)
        got = chain_penetration(J, nb, H, size, ob, lift)
        want = np.zeros(n)
        for c in range(n):
            for i in range(nb[c]):
                a, b = J[c, i] + [0.0, lift, 0.0], J[c, i + 1] + [0.0, lift, 0.0]
                terrain = terrain_depth_max(H, H.shape[0], size, *a, *b, TERRAIN_SEGMENT_TOL)
                solid = segment_penetration(a, b, NONE, size, ob)[0]
                want[c] = max(want[c], max(terrain, solid))
        assert (got > 0).sum() > n // 10 and (got == 0).sum() > n // 10
        assert np.array_equal(got, want)


def test_segment_penetration_rejects_mismatched_shapes():
    with pytest.raises(ValueError):
        segment_penetration(np.zeros((3, 3)), np.zeros((2, 3)), PLANE, SIZE, None)


# ---------------------------------------------------------------- oriented boxes

BODY = np.array([0.5, 0.15, 0.7])  # half of width, thickness, length


def tilted_frames(m, rng, tilt=0.5):
    up = np.column_stack([rng.uniform(-tilt, tilt, m), np.ones(m), rng.uniform(-tilt, tilt, m)])
    yaw = rng.uniform(-math.pi, math.pi, m)
    fwd = np.column_stack([np.sin(yaw), np.zeros(m), np.cos(yaw)])
    return up, fwd


def sampled_box_depth(c, up, fwd, half, heights, size, ob, k=15):
    L, U, F = box_frames(up, fwd)
    g = np.linspace(-1.0, 1.0, k)
    a, b, w = (x.reshape(-1) for x in np.meshgrid(g, g, g, indexing="ij"))
    pts = (c[:, None] + (a[:, None] * half[0]) * L[:, None] + (b[:, None] * half[1]) * U[:, None]
           + (w[:, None] * half[2]) * F[:, None])
    d = signed_distance(pts.reshape(-1, 3), heights, size, ob).reshape(len(c), -1)
    cellhalf = 0.5 * np.linalg.norm(2 * half / (k - 1))
    return np.maximum(-d, 0.0).max(axis=1), cellhalf


def test_body_box_through_a_bar_and_against_a_sphere():
    ob = obs(boxes=[[0.0, 1.0, 0.0, 3.0, 0.05, 0.05, 0.0]], spheres=[[5.0, 1.0, 0.0, 0.5]])
    c = np.array([[0.0, 1.1, 0.0], [0.0, 1.21, 0.0], [5.0, 1.0, 0.8], [0.0, 1.0, 0.5]])
    up = np.tile([0.0, 1.0, 0.0], (4, 1))
    fwd = np.tile([0.0, 0.0, 1.0], (4, 1))
    got = box_penetration(c, up, fwd, BODY, NONE, SIZE, ob)
    # bar inside the box; bar just under it (box bottom 1.06 > bar top 1.05); sphere 0.4 deep
    # at the box's back face; bar along the box's back half (z from -0.2)
    assert got == pytest.approx([0.05, 0.0, 0.4, 0.05], abs=1e-6)
    # a box rolled 90 degrees about forward stands on edge: its half width is now vertical
    got = box_penetration([[0.0, 1.6, 0.0]], [[1.0, 0.0, 0.0]], [[0.0, 0.0, 1.0]], BODY, NONE, SIZE, ob)
    assert got[0] == pytest.approx(0.0) and box_penetration(
        [[0.0, 1.5, 0.0]], [[1.0, 0.0, 0.0]], [[0.0, 0.0, 1.0]], BODY, NONE, SIZE, ob)[0] == pytest.approx(0.05)


@pytest.mark.slow
def test_tilted_boxes_match_dense_sampling():
    rng = np.random.default_rng(11)
    size = 20.0
    H = heightfield("noise", size, 48, 4, {"amplitude": 3.0, "frequency": 0.15})
    ob = obs(boxes=[[1.0, 2.0, 1.0, 1.0, 0.6, 1.5, 0.4]], ramps=[[-3.0, 2.0, 2.0, 1.0, 1.0, 2.0, 1.1]],
             spheres=[[3.0, 2.5, -3.0, 1.0]], cylinders=[[-2.0, 2.0, -3.0, 0.6, 1.0]])
    m = 120
    c = np.column_stack([rng.uniform(-5, 5, m), rng.uniform(0.5, 3.5, m), rng.uniform(-5, 5, m)])
    up, fwd = tilted_frames(m, rng)
    got = box_penetration(c, up, fwd, BODY, H, size, ob)
    want, err = sampled_box_depth(c, up, fwd, BODY, H, size, ob)
    assert (got > 0.05).sum() > 20 and (got == 0).sum() > 10
    assert (got >= want - BOX_TERRAIN_TOL - 1e-9).all() and (got <= want + err + 1e-9).all()
    # obstacles alone are exact: a tighter grid only gets closer from below
    got = box_penetration(c, up, fwd, BODY, NONE, size, ob)
    want, err = sampled_box_depth(c, up, fwd, BODY, NONE, size, ob, k=21)
    assert (got >= want - 1e-6).all() and (got <= want + err + 1e-9).all()


# ---------------------------------------------------------------- rays


def ray(o, d, ob=None, heights=NONE, size=SIZE, max_t=100.0):
    t, n, hit = cast_rays(np.asarray(o, float).reshape(-1, 3), np.asarray(d, float).reshape(-1, 3), max_t,
                          heights, size, ob)
    return t, n, hit


def six_rays(c, yaw, half, far=5.0):
    """From each side of a shape towards its centre: (origins, directions, local axes)."""
    axes = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)
    o = to_world(c, yaw, axes * far)
    d = to_world([0, 0, 0], yaw, -axes)
    return o, d, to_world([0, 0, 0], yaw, axes)


@pytest.mark.slow
def test_rays_from_every_side_of_a_yawed_box():
    c, half = BOX[:3], np.array(BOX[3:6])
    o, d, axes = six_rays(c, YAW, half)
    t, n, hit = ray(o, d, obs(boxes=[BOX]))
    assert hit.all() and t == pytest.approx(5.0 - np.repeat(half, 2))
    assert np.allclose(n, axes)


def test_rays_from_every_side_of_a_ramp():
    r = [0.0, 1.0, 0.0, 1.0, 1.0, 2.0, YAW]
    o, d, axes = six_rays(r[:3], YAW, None)
    t, n, hit = ray(o, d, obs(ramps=[r]))
    k = 0.5
    slope = to_world([0, 0, 0], YAW, [0, 1, -k])[0] / math.sqrt(1 + k * k)
    # +x/-x sides at 1; from above through the centre: the slope at the centre height (y = 0 local);
    # from below the bottom at 1; from +z the back face at 2; from -z the slope at the centre
    assert hit.all() and t == pytest.approx([4.0, 4.0, 5.0, 4.0, 3.0, 5.0])
    assert np.allclose(n[[0, 1, 3, 4]], axes[[0, 1, 3, 4]]) and np.allclose(n[[2, 5]], slope)


def test_rays_from_every_side_of_a_sphere_and_a_cylinder():
    o, d, axes = six_rays([0, 1, 0], 0.3, None)
    t, n, hit = ray(o, d, obs(spheres=[[0.0, 1.0, 0.0, 0.5]]))
    assert hit.all() and t == pytest.approx(np.full(6, 4.5)) and np.allclose(n, axes)
    t, n, hit = ray(o, d, obs(cylinders=[[0.0, 1.0, 0.0, 0.5, 1.0]]))
    assert hit.all() and t == pytest.approx([4.5, 4.5, 4.0, 4.0, 4.5, 4.5]) and np.allclose(n, axes)
    # off-centre: a slanted ray onto the rim of the cap
    t, n, hit = ray([[0.4, 3.0, 0.0]], [[0.0, -1.0, 0.0]], obs(cylinders=[[0.0, 1.0, 0.0, 0.5, 1.0]]))
    assert t[0] == pytest.approx(1.0) and np.allclose(n[0], [0, 1, 0])


def test_rays_that_miss_and_max_t():
    ob = obs(boxes=[BOX], spheres=[[0.0, 1.0, 5.0, 0.5]])
    t, n, hit = ray([[0, 10, 5.0], [0, 10, 5.6], [0, 1, 20]], [[0, -1, 0], [0, -1, 0], [0, 0, 1]], ob)
    assert hit.tolist() == [True, False, False] and t[0] == pytest.approx(8.5)
    assert np.isinf(t[1:]).all() and (n[1:] == 0).all()
    t, _, hit = ray([[0, 10, 5.0]], [[0, -1, 0]], ob, max_t=8.0)
    assert not hit[0]


def test_ray_from_inside_hits_at_zero_with_the_nearest_face_normal():
    ob = obs(boxes=[BOX], spheres=[[6.0, 1.0, 0.0, 1.0]])
    inside = to_world(BOX[:3], YAW, [[0.8, 0.0, 0.0]])[0]
    t, n, hit = ray([inside, [6.0, 1.0, 0.7], [0.0, -0.5, 10.0]], [[0, 1, 0], [1, 0, 0], [0, 1, 0]], ob,
                    heights=PLANE)
    assert hit.all() and (t == 0).all()
    assert np.allclose(n[0], to_world([0, 0, 0], YAW, [1, 0, 0])[0])
    assert np.allclose(n[1], [0, 0, 1])
    assert np.allclose(n[2], [0, 1, 0])  # under the plane: its surface is the nearest


def test_ray_from_a_surface_going_out_passes_going_in_hits():
    ob = obs(boxes=[[0.0, 1.0, 0.0, 1.0, 1.0, 1.0, 0.0]])
    t, n, hit = ray([[0.0, 2.0, 0.0], [0.0, 2.0, 0.0], [5.0, 0.0, 0.0], [5.0, 0.0, 0.0]],
                    [[0, 1, 0], [0, -1, 0], [0, 1, 0], [1, -1, 0]], ob, heights=PLANE)
    assert hit.tolist() == [False, True, False, True]
    assert t[1] == 0.0 and t[3] == 0.0 and np.allclose(n[[1, 3]], [0, 1, 0])


def test_terrain_side_wall_and_slanted_hits():
    R, size = 5, 4.0
    H = np.full((R, R), 1.0)
    t, n, hit = ray([[-5.0, 0.5, 0.0], [0.0, 0.5, 5.0], [-3.0, 3.0, 0.0]],
                    [[1, 0, 0], [0, 0, -1], [1, -1, 0]], heights=H, size=size)
    # the walls at x = -2 and z = +2, 3 m away; the slanted ray passes over the wall (y = 2 there)
    # and meets the top (y = 1) at x = -1
    assert hit.all() and t == pytest.approx([3.0, 3.0, 2.0 * math.sqrt(2)])
    assert np.allclose(n, [[-1, 0, 0], [0, 0, 1], [0, 1, 0]])


def test_down_rays_agree_with_cast_down_on_hills_and_obstacles():
    from arakne.levels.generated import mixed_obstacles

    size = 40.0
    rng = np.random.default_rng(7)
    H = heightfield("noise", size, 96, 2, {"amplitude": 2.0})
    ob = mixed_obstacles(50, size)
    n = 4000
    x, z = rng.uniform(-19, 19, n), rng.uniform(-19, 19, n)
    o = np.column_stack([x, height_at(H, size, x, z) + rng.uniform(0.05, 4.0, n), z])
    o = o[signed_distance(o, H, size, ob) > 1e-6]  # origins outside every solid
    p, hit0, n0 = cast_down(o, H, size, ob)
    t, n1, hit1 = cast_rays(o, np.array([0.0, -1.0, 0.0]), 1e3, H, size, ob)
    assert hit0.all() and hit1.all() and len(o) > 3000
    assert np.allclose(o[:, 1] - t, p[:, 1], atol=1e-9)
    assert np.allclose(n1, n0, atol=1e-9)


@pytest.mark.slow
def test_rays_in_all_directions_stop_at_the_first_surface():
    size = 20.0
    rng = np.random.default_rng(8)
    H = heightfield("noise", size, 40, 3, {"amplitude": 2.5, "frequency": 0.2})
    ob = obs(boxes=[[1.0, 2.0, 1.0, 1.0, 0.6, 1.5, 0.4]], ramps=[[-3.0, 2.0, 2.0, 1.0, 1.0, 2.0, 1.1]],
             spheres=[[3.0, 2.5, -3.0, 1.0]], cylinders=[[-2.0, 2.0, -3.0, 0.6, 1.0]])
    m = 600
    o = np.column_stack([rng.uniform(-8, 8, m), rng.uniform(2.0, 5.0, m), rng.uniform(-8, 8, m)])
    o = o[signed_distance(o, H, size, ob) > 1e-3]
    d = rng.normal(size=(len(o), 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    t, n, hit = cast_rays(o, d, 30.0, H, size, ob)
    assert hit.sum() > len(o) // 3
    p = o[hit] + t[hit, None] * d[hit]
    dd = signed_distance(p, H, size, ob)
    assert np.abs(dd).max() < 1e-8  # on a surface
    assert np.allclose(np.linalg.norm(n[hit], axis=1), 1.0)
    assert (np.einsum("ij,ij->i", n[hit], d[hit]) <= 1e-12).all()  # entered: the normal faces the ray
    # nothing solid before the hit: the distance along the ray stays positive
    s = np.linspace(0.0, 1.0, 200)[:-1]
    before = o[hit][:, None] + (s[None, :, None] * t[hit, None, None]) * d[hit][:, None]
    assert (signed_distance(before.reshape(-1, 3), H, size, ob) > -1e-12).all()
    # misses: nothing within reach along the ray
    miss = ~hit
    s = np.linspace(0.0, 30.0, 600)
    along = o[miss][:, None] + s[None, :, None] * d[miss][:, None]
    assert (signed_distance(along.reshape(-1, 3), H, size, ob) > 0).all()


def test_serial_and_parallel_rays_agree():
    size = 20.0
    rng = np.random.default_rng(9)
    H = heightfield("noise", size, 32, 1, None)
    o = np.column_stack([rng.uniform(-9, 9, 300), np.full(300, 4.0), rng.uniform(-9, 9, 300)])
    d = rng.normal(size=(300, 3))
    t_par, n_par, _ = cast_rays(o, d, 50.0, H, size, None)
    serial = [cast_rays(o[i:i + 1], d[i:i + 1], 50.0, H, size, None) for i in range(300)]
    assert np.array_equal(t_par, np.concatenate([s[0] for s in serial]))
    assert np.array_equal(n_par, np.concatenate([s[1] for s in serial]))


@pytest.mark.parametrize("n_obstacles", [60, 400])
def test_least_distance_over_boxes_is_the_argmin_of_their_points(n_obstacles):
    """``boxes_least_distance`` is the per-box ``np.argmin`` of ``signed_distance`` over the posed samples."""
    from arakne.systems.solids import boxes_least_distance
    from arakne.systems.surface import box_surface_samples

    rng = np.random.default_rng(11)
    ob = _many_obstacles(rng, n_obstacles, 30.0)
    H = heightfield("noise", 30.0, 40, 4, {"amplitude": 1.2, "octaves": 3})
    unit, _ = box_surface_samples(0.1, np.array([0.9, 0.3, 1.2]))
    for s in (3, 200):  # serial and parallel
        pos = np.column_stack([rng.uniform(-14, 14, s), rng.uniform(0.0, 5.0, s), rng.uniform(-14, 14, s)])
        # and bodies low over the ground beside the obstacles: their samples reach solids the centre does not
        low = np.arange(s // 2)
        near = ob.boxes[rng.integers(0, len(ob.boxes), low.size)]
        pos[low, 0] = near[:, 0] + rng.choice([-1.0, 1.0], low.size) * (near[:, 3] + rng.uniform(0.2, 0.9, low.size))
        pos[low, 2] = near[:, 2] + rng.normal(0.0, 0.5, low.size)
        pos[low, 1] = height_at(H, 30.0, pos[low, 0], pos[low, 2]) + rng.uniform(0.1, 0.7, low.size)
        up = rng.normal(size=(s, 3))
        up /= np.linalg.norm(up, axis=1, keepdims=True)
        fwd = np.cross(up, rng.normal(size=(s, 3)))
        fwd /= np.linalg.norm(fwd, axis=1, keepdims=True)
        half = rng.uniform(0.1, 0.6, (s, 3))
        left = np.cross(up, fwd)
        local = unit[None] * half[:, None]
        world = pos[:, None] + local[:, :, 0:1] * left[:, None] + local[:, :, 1:2] * up[:, None] + local[:, :, 2:3] * fwd[:, None]
        d, n = signed_distance(world.reshape(-1, 3), H, 30.0, ob, with_normal=True)
        d, n = d.reshape(s, -1), n.reshape(s, -1, 3)
        worst = np.argmin(d, axis=1)
        got_d, got_n = boxes_least_distance(pos, up, fwd, half, unit, H, 30.0, ob)
        assert np.array_equal(got_d, d[np.arange(s), worst])
        assert np.array_equal(got_n, n[np.arange(s), worst])
        assert s < 100 or ((got_d < 0).any() and (got_d > 0).any())


@pytest.mark.slow
@pytest.mark.parametrize("n_obstacles", [40, 300])
def test_bone_depths_from_the_grid_are_the_loop_over_every_obstacle(n_obstacles):
    """Segment and chain depths, looking only at the obstacles the grid lists by each bone, are the loop's."""
    from arakne.systems.ground_data import pack_obstacles
    from arakne.systems.parallel import PARALLEL_WORK as PARALLEL_MIN
    from arakne.systems.solids import chain_penetration

    rng = np.random.default_rng(n_obstacles + 1)
    size = 30.0
    ob = _many_obstacles(rng, n_obstacles, size)
    H = heightfield("noise", size, 48, 3, {"amplitude": 1.0, "octaves": 3})
    po = pack_obstacles(ob)
    n = 6000
    roots = np.column_stack([rng.uniform(-16, 16, n), rng.uniform(0.0, 4.0, n), rng.uniform(-16, 16, n)])
    roots[:1500] = po.data[rng.integers(0, len(po.data), 1500), 1:4] + rng.normal(0.0, 0.8, (1500, 3))
    steps = rng.normal(0.0, 0.5, (n, 3, 3))
    joints = np.concatenate([roots[:, None], roots[:, None] + np.cumsum(steps, axis=1)], axis=1)  # (n, 4, 3)
    nb = rng.integers(1, 4, n)
    a, b = joints[:, :-1].reshape(-1, 3), joints[:, 1:].reshape(-1, 3)
    want = np.empty(len(a))
    _segments_linear(a, b, H, size, po.data, TERRAIN_SEGMENT_TOL, want)
    for m in (PARALLEL_MIN - 1, len(a)):  # serial and parallel
        assert np.array_equal(segment_penetration(a[:m], b[:m], H, size, ob), want[:m])
    assert (want > 0).any() and (want == 0).any()
    lift = 0.02
    al, bl = a + [0.0, lift, 0.0], b + [0.0, lift, 0.0]
    per_bone = np.empty(len(a))
    _segments_linear(al, bl, H, size, po.data, TERRAIN_SEGMENT_TOL, per_bone)
    per_bone = per_bone.reshape(n, 3)
    chain_want = np.max(np.where(np.arange(3)[None] < nb[:, None], per_bone, 0.0), axis=1)
    chain_want = np.maximum(chain_want, 0.0)
    for m in (50, n):  # serial and parallel
        assert np.array_equal(chain_penetration(joints[:m], nb[:m], H, size, ob, lift=lift), chain_want[:m])
