"""Down rays (feet grounding) and arbitrary rays (picking) against terrain and obstacles."""

import math

import numpy as np
import pytest

from helpers import obs
from arakne.components import Obstacles
from arakne.systems.ground_data import changed
from arakne.systems.parallel import PARALLEL_WORK, ROW
from arakne.systems.raycast import cast_down, cast_rays

PARALLEL_MIN = PARALLEL_WORK // ROW  # the down rays' parallel batch
from arakne.systems.terrain_gen import height_at, heightfield

PLANE = np.zeros((2, 2))
SIZE = 40.0


def down(points, heights=PLANE, size=SIZE, ob=None):
    p, hit, n = cast_down(np.asarray(points, float), heights, size, ob)
    return p, hit, n


def world_of_local(cx, cz, yaw, xl, zl):
    c, s = math.cos(yaw), math.sin(yaw)
    return cx + xl * c + zl * s, cz - xl * s + zl * c


# ---------------------------------------------------------------- terrain floor


def test_plane_and_miss_outside():
    p, hit, n = down([[1.0, 3.0, 2.0], [30.0, 3.0, 0.0], [0.0, -5.0, 0.0], [20.0, 1.0, -20.0]])
    assert hit.tolist() == [True, False, True, True]
    assert p[0].tolist() == [1.0, 0.0, 2.0]
    assert p[1].tolist() == [30.0, 3.0, 0.0]  # miss: point = origin
    assert p[2].tolist() == [0.0, 0.0, 0.0]  # origin below the floor still hits its surface
    assert np.allclose(n[[0, 2, 3]], [0, 1, 0])


def test_terrain_height_and_triangle_normal():
    R, size = 3, 2.0
    H = np.zeros((R, R))
    H[0, 1] = 1.0  # only triangle u >= v of cell (0, 0) rises: h = u - v
    p, hit, n = down([[-0.5, 5.0, -0.8], [-0.8, 5.0, -0.3]], H, size)
    assert hit.all()
    assert p[:, 1] == pytest.approx([0.5 - 0.2, 0.0])
    # h = (x + 1) - (z + 1) on that triangle: gradient (1, -1) -> normal (-1, 1, 1)/sqrt(3)
    assert np.allclose(n[0], np.array([-1.0, 1.0, 1.0]) / math.sqrt(3))
    rng = np.random.default_rng(0)
    Hn = heightfield("noise", 40.0, 128, 2, None)
    o = np.column_stack([rng.uniform(-20, 20, 500), np.full(500, -100.0), rng.uniform(-20, 20, 500)])
    p, hit, n = down(o, Hn, 40.0)
    assert hit.all() and np.allclose(p[:, 1], height_at(Hn, 40.0, o[:, 0], o[:, 2]))
    assert (n[:, 1] > 0).all() and np.allclose(np.linalg.norm(n, axis=1), 1)


# ---------------------------------------------------------------- shapes


def test_box_top_with_yaw():
    yaw = 0.6
    ob = obs(boxes=[[2.0, 1.0, 3.0, 1.0, 0.5, 2.0, yaw]])
    inside = [world_of_local(2, 3, yaw, 0.95, 1.9), world_of_local(2, 3, yaw, -0.9, -1.95)]
    outside = [world_of_local(2, 3, yaw, 1.05, 0.0), world_of_local(2, 3, yaw, 0.0, 2.05)]
    o = [[x, 4.0, z] for x, z in inside + outside]
    p, hit, n = down(o, ob=ob)
    assert hit.all()
    assert p[:, 1] == pytest.approx([1.5, 1.5, 0.0, 0.0])
    assert np.allclose(n, [0, 1, 0])


def test_ramp_slope_height_and_normal():
    cx, cy, cz, hx, hy, hz, yaw = 1.0, 1.0, -2.0, 1.5, 1.0, 2.5, 0.9
    ob = obs(ramps=[[cx, cy, cz, hx, hy, hz, yaw]])
    zls = [-2.5, -1.0, 0.0, 1.3, 2.49]
    o = []
    for zl in zls:
        x, z = world_of_local(cx, cz, yaw, 0.7, zl)
        o.append([x, 5.0, z])
    p, hit, n = down(o, ob=ob)
    want = [(cy - hy) + (zl + hz) / (2 * hz) * 2 * hy for zl in zls]
    assert hit.all() and p[:, 1] == pytest.approx(want)
    k = hy / hz
    up = np.array([-k * math.sin(yaw), 1.0, -k * math.cos(yaw)]) / math.sqrt(1 + k * k)
    assert np.allclose(n[1:], up)
    # the slope normal leans away from the rising direction (local +z)
    fwd = np.array([math.sin(yaw), 0.0, math.cos(yaw)])
    assert np.dot(up, fwd) < 0


def test_sphere_top_and_radial_normal():
    ob = obs(spheres=[[0.0, 2.0, 0.0, 1.0]])
    p, hit, n = down([[0.0, 5.0, 0.0], [0.6, 5.0, 0.0], [0.0, 5.0, 1.01]], ob=ob)
    assert hit.all()
    assert p[:, 1] == pytest.approx([3.0, 2.8, 0.0])
    assert np.allclose(n[0], [0, 1, 0]) and np.allclose(n[1], [0.6, 0.8, 0.0])


def test_cylinder_cap():
    ob = obs(cylinders=[[3.0, 1.0, 3.0, 0.5, 0.75]])
    p, hit, n = down([[3.0, 5.0, 3.0], [3.45, 5.0, 3.0], [3.0, 5.0, 3.55]], ob=ob)
    assert p[:, 1] == pytest.approx([1.75, 1.75, 0.0]) and np.allclose(n, [0, 1, 0])


def test_origin_inside_obstacle_is_ignored():
    ob = obs(boxes=[[0.0, 1.0, 0.0, 1.0, 1.0, 1.0, 0.0]], spheres=[[5.0, 1.0, 0.0, 1.0]],
             cylinders=[[-5.0, 1.0, 0.0, 1.0, 1.0]], ramps=[[0.0, 1.0, 5.0, 1.0, 1.0, 1.0, 0.0]])
    p, hit, _ = down([[0.0, 1.5, 0.0], [5.0, 1.5, 0.0], [-5.0, 1.5, 0.0], [0.0, 1.0, 5.5]], ob=ob)
    assert hit.all() and p[:, 1] == pytest.approx([0.0] * 4)
    # just above the top surface it is hit
    p, _, _ = down([[0.0, 2.0, 0.0], [5.0, 2.0, 0.0], [-5.0, 2.0001, 0.0], [0.0, 1.5, 5.5]], ob=ob)
    assert p[:, 1] == pytest.approx([2.0, 2.0, 2.0, 1.5])


def test_floating_obstacle_above_origin_not_hit():
    ob = obs(boxes=[[0.0, 3.0, 0.0, 1.0, 0.5, 1.0, 0.0]], spheres=[[4.0, 3.0, 0.0, 0.5]])
    p, hit, _ = down([[0.0, 1.0, 0.0], [4.0, 1.0, 0.0], [0.0, 4.0, 0.0]], ob=ob)
    assert hit.all() and p[:, 1] == pytest.approx([0.0, 0.0, 3.5])


def test_terrain_floor_when_origin_below_and_highest_hit_wins():
    R = 5
    H = np.full((R, R), 2.0)
    # a box whose top (1.0) is under the floor surface (2.0): the floor wins
    ob = obs(boxes=[[0.0, 0.5, 0.0, 1.0, 0.5, 1.0, 0.0]], cylinders=[[5.0, 2.5, 0.0, 1.0, 0.5]])
    p, hit, _ = down([[0.0, -3.0, 0.0], [0.0, 5.0, 0.0], [5.0, 5.0, 0.0], [5.0, 2.5, 0.0]], H, SIZE, ob)
    assert hit.all() and p[:, 1] == pytest.approx([2.0, 2.0, 3.0, 2.0])


def test_obstacle_outside_the_terrain_square():
    ob = obs(boxes=[[30.0, 1.0, 0.0, 1.0, 1.0, 1.0, 0.0]])
    p, hit, _ = down([[30.0, 5.0, 0.0], [30.0, 1.0, 0.0], [33.0, 5.0, 0.0]], ob=ob)
    assert hit.tolist() == [True, False, False] and p[0, 1] == 2.0


def reference_down(o, H, size, ob):
    """Slow obvious reference of cast_down's y."""
    half = size / 2
    ys = []
    for x, y, z in o:
        best = -np.inf
        if -half <= x <= half and -half <= z <= half:
            best = float(height_at(H, size, x, z))
        for kind, rows in (("box", ob.boxes), ("ramp", ob.ramps)):
            for cx, cy, cz, hx, hy, hz, yaw in rows:
                c, s = math.cos(yaw), math.sin(yaw)
                xl = (x - cx) * c - (z - cz) * s
                zl = (x - cx) * s + (z - cz) * c
                if abs(xl) <= hx and abs(zl) <= hz:
                    top = cy + hy if kind == "box" else (cy - hy) + (zl + hz) / (2 * hz) * 2 * hy
                    if top <= y:
                        best = max(best, top)
        for cx, cy, cz, r in ob.spheres:
            d2 = (x - cx) ** 2 + (z - cz) ** 2
            if d2 <= r * r and cy + math.sqrt(r * r - d2) <= y:
                best = max(best, cy + math.sqrt(r * r - d2))
        for cx, cy, cz, r, hh in ob.cylinders:
            if (x - cx) ** 2 + (z - cz) ** 2 <= r * r and cy + hh <= y:
                best = max(best, cy + hh)
        ys.append(best)
    return np.array(ys)


def random_obstacles(rng, n_each=12, spread=18.0):
    def centers(n):
        return np.column_stack([rng.uniform(-spread, spread, n), rng.uniform(-0.5, 3.0, n), rng.uniform(-spread, spread, n)])

    boxes = np.column_stack([centers(n_each), rng.uniform(0.2, 2.0, (n_each, 3)), rng.uniform(-3, 3, n_each)])
    ramps = np.column_stack([centers(n_each), rng.uniform(0.2, 2.0, (n_each, 3)), rng.uniform(-3, 3, n_each)])
    spheres = np.column_stack([centers(n_each), rng.uniform(0.2, 2.0, n_each)])
    cylinders = np.column_stack([centers(n_each), rng.uniform(0.2, 2.0, (n_each, 2))])
    return Obstacles(boxes=boxes, ramps=ramps, spheres=spheres, cylinders=cylinders)


def test_matches_reference_serial_and_parallel():
    rng = np.random.default_rng(5)
    H = heightfield("noise", 40.0, 64, 1, None)
    ob = random_obstacles(rng)
    n = PARALLEL_MIN + 500
    o = np.column_stack([rng.uniform(-24, 24, n), rng.uniform(-1, 6, n), rng.uniform(-24, 24, n)])
    p, hit, nrm = cast_down(o, H, 40.0, ob)
    ref = reference_down(o[:600], H, 40.0, ob)
    got = np.where(hit[:600], p[:600, 1], -np.inf)
    assert np.allclose(got, ref)
    p1, hit1, n1 = cast_down(o[:600], H, 40.0, ob)  # serial kernel
    assert np.array_equal(p1, p[:600]) and np.array_equal(hit1, hit[:600]) and np.array_equal(n1, nrm[:600])
    assert (p[hit, 1] <= np.maximum(o[hit, 1], height_at(H, 40.0, o[hit, 0], o[hit, 2])) + 1e-12).all()
    assert np.allclose(np.linalg.norm(nrm, axis=1), 1)


def test_empty_and_single_origin():
    p, hit, n = cast_down(np.zeros((0, 3)), PLANE, SIZE, None)
    assert p.shape == (0, 3) and hit.shape == (0,) and n.shape == (0, 3)
    p, hit, n = cast_down(np.array([1.0, 2.0, 3.0]), PLANE, SIZE, Obstacles())
    assert p.shape == (1, 3) and hit[0]


def test_obstacle_edit_is_seen():
    ob = obs(boxes=[[0.0, 1.0, 0.0, 1.0, 1.0, 1.0, 0.0]])
    assert down([[0, 5, 0]], ob=ob)[0][0, 1] == 2.0
    ob.boxes[0, 1] = 2.0  # edited in place and said (ground_data.changed): seen
    changed(ob)
    assert down([[0, 5, 0]], ob=ob)[0][0, 1] == 3.0


# ---------------------------------------------------------------- arbitrary rays


def test_cast_rays_vertical_matches_cast_down():
    rng = np.random.default_rng(7)
    H = heightfield("noise", 40.0, 64, 3, None)
    ob = random_obstacles(rng)
    n = 400
    o = np.column_stack([rng.uniform(-19.9, 19.9, n), np.full(n, 50.0), rng.uniform(-19.9, 19.9, n)])
    t, hit, pts = cast_rays(o, np.tile([0.0, -2.0, 0.0], (n, 1)), H, 40.0, ob, 100.0)
    p, hit_d, _ = cast_down(o, H, 40.0, ob)
    assert hit.all() and hit_d.all()
    assert np.allclose(pts, p, atol=1e-9) and np.allclose(t, 50.0 - p[:, 1])


def test_cast_rays_terrain_hit_is_first_crossing():
    rng = np.random.default_rng(8)
    H = heightfield("noise", 40.0, 96, 5, None) * 3.0
    n = 300
    o = np.column_stack([rng.uniform(-30, 30, n), rng.uniform(4.0, 15.0, n), rng.uniform(-30, 30, n)])
    aim = np.column_stack([rng.uniform(-18, 18, n), np.zeros(n), rng.uniform(-18, 18, n)])
    d = aim - o
    t, hit, pts = cast_rays(o, d, H, 40.0, None, 200.0)
    assert hit.all()  # every ray aims at the ground inside the square
    hp = height_at(H, 40.0, pts[:, 0], pts[:, 2])
    # on the surface, or on the side wall of the square (entering below its border)
    wall = np.isclose(np.maximum(np.abs(pts[:, 0]), np.abs(pts[:, 2])), 20.0) & (pts[:, 1] < hp)
    assert wall.sum() < n // 4
    assert np.allclose(pts[~wall, 1], hp[~wall], atol=1e-9)
    u = d / np.linalg.norm(d, axis=1, keepdims=True)
    assert np.allclose(pts, o + t[:, None] * u)
    # no earlier crossing: sampled points before the hit are above the ground
    for s in np.linspace(0.0, 0.999, 200):
        q = o + (t * s)[:, None] * u
        inside = (np.abs(q[:, 0]) <= 20) & (np.abs(q[:, 2]) <= 20)
        hq = height_at(H, 40.0, q[:, 0], q[:, 2])
        assert (q[inside, 1] >= hq[inside] - 1e-9).all()


def test_cast_rays_shapes_exact():
    ob = obs(boxes=[[0.0, 1.0, 10.0, 1.0, 1.0, 1.0, math.pi / 4]], spheres=[[0.0, 1.0, -10.0, 1.0]],
             cylinders=[[10.0, 1.0, 0.0, 1.0, 1.0]], ramps=[[-10.0, 1.0, -0.5, 1.0, 1.0, 2.0, 0.0]])
    o = np.array([[0.0, 1.0, 0.0]] * 4 + [[-10.0, 5.0, 1.0]])
    d = np.array([[0, 0, 1], [0, 0, -1], [1, 0, 0], [-1, 0, 0], [0, -1, 0]], float)
    t, hit, p = cast_rays(o, d, PLANE, SIZE, ob, 100.0)
    assert hit.all()
    assert t == pytest.approx([10 - math.sqrt(2), 9.0, 9.0, 9.0, 5.0 - 1.75])
    # miss beyond max_dist, miss into the sky
    t, hit, p = cast_rays(np.array([[0.0, 1.0, 0.0], [0.0, 1.0, 0.0]]),
                          np.array([[0, 0, 1], [0, 1, 0]], float), PLANE, SIZE, ob, 5.0)
    assert not hit.any() and np.isinf(t).all() and np.allclose(p, [[0, 1, 0], [0, 1, 0]])
    # an origin inside an obstacle hits at once (the one rule of systems.solid_rays), wherever it points
    t, hit, p = cast_rays(np.array([[0.0, 1.0, 10.0]] * 2), np.array([[0, 1, 0], [1, 0, 0]], float), PLANE, SIZE,
                          ob, 5.0)
    assert hit.all() and (t == 0.0).all() and np.array_equal(p, [[0, 1, 10]] * 2)


def test_cast_rays_ramp_slope_and_solid_floor():
    ob = obs(ramps=[[0.0, 1.0, 0.0, 1.0, 1.0, 2.0, 0.0]])  # y = 0.5 * (z + 2) on top
    # horizontal ray at y = 1.5 going +z meets the slope at z = 1
    t, hit, p = cast_rays(np.array([[0.0, 1.5, -5.0]]), np.array([[0.0, 0.0, 1.0]]), PLANE, SIZE, ob, 50.0)
    assert hit[0] and p[0] == pytest.approx([0.0, 1.5, 1.0])
    # a ray starting under the terrain surface hits at once; one entering the side of the square too
    H = np.full((3, 3), 1.0)
    t, hit, p = cast_rays(np.array([[0.0, 0.5, 0.0], [-30.0, 0.5, 0.0]]), np.array([[0, 1.0, 0], [1.0, 0, 0]]), H, SIZE, None, 50.0)
    assert hit.all() and t == pytest.approx([0.0, 10.0])


def test_cast_rays_picking_from_a_camera():
    H = heightfield("noise", 40.0, 128, 1, None)
    cam = np.array([[0.0, 25.0, -35.0]])
    target = np.array([[3.0, float(height_at(H, 40.0, 3.0, 4.0)), 4.0]])
    t, hit, p = cast_rays(cam, target - cam, H, 40.0, None, 500.0)
    assert hit[0] and np.allclose(p[0], target[0], atol=1e-6)
