"""Body-box overlap queries against obstacles and the terrain."""

import math

import numpy as np
import pytest

from helpers import obs
from arakne.systems.collide import boxes_collide, terrain_max_in_box
from arakne.systems.parallel import PARALLEL_WORK, ROW

PARALLEL_MIN = PARALLEL_WORK // ROW  # the box collisions' parallel batch
from arakne.systems.terrain_gen import grid_coords, height_at, heightfield

PLANE = np.zeros((2, 2))
SIZE = 40.0
CM = 0.01


def hits(centers, yaws, half, ob=None, heights=PLANE, size=SIZE):
    return boxes_collide(np.asarray(centers, float), np.asarray(yaws, float), np.asarray(half, float), heights, size, ob).tolist()


def local_to_world(c, yaw, p):
    cs, sn = math.cos(yaw), math.sin(yaw)
    x, y, z = p
    return [c[0] + x * cs + z * sn, c[1] + y, c[2] - x * sn + z * cs]


HALF = [0.5, 0.15, 0.7]  # a spider body: width 1, thickness 0.3, length 1.4


# ---------------------------------------------------------------- plane / terrain


@pytest.mark.slow
def test_plane_floor():
    assert hits([[0, 0.15 + CM, 0], [0, 0.15 - CM, 0], [0, 0.15, 0]], 0.0, HALF) == [False, True, False]
    # touching exactly is not a collision; off the terrain square there is no floor
    assert hits([[30.0, -5.0, 0.0]], 0.0, HALF) == [False]


def hill(R=65, size=20.0, peak=2.0, width=1.5):
    xs, zs = grid_coords(size, R)
    X, Z = np.meshgrid(xs, zs)
    return peak * np.exp(-(X**2 + Z**2) / (2 * width**2)), size


def test_terrain_hill():
    H, size = hill()
    top = H.max()
    # a body on top of the hill, the peak vertex strictly inside its footprint
    assert hits([[0, top + 0.15 + CM, 0], [0, top + 0.15 - CM, 0]], 0.3, HALF, heights=H, size=size) == [False, True]
    # beside the hill: the hill's flank under the footprint matters, not the centre height
    x = 2.5
    flank = terrain_max_in_box([[x, 0, 0]], 0.0, HALF, H, size)[0]
    assert flank > float(height_at(H, size, x, 0.0))
    assert hits([[x, flank + 0.15 + CM, 0], [x, flank + 0.15 - CM, 0]], 0.0, HALF, heights=H, size=size) == [False, True]


def test_spike_between_corners_is_found():
    """A single raised vertex inside the footprint, all corners and edges low."""
    R, size = 41, 40.0  # cell = 1 m
    H = np.zeros((R, R))
    H[20, 20] = 1.0  # at the origin
    assert hits([[0.1, 0.5 + 1.0 + CM, -0.2], [0.1, 0.5 + 1.0 - CM, -0.2]], 0.7, [1.5, 0.5, 1.5], heights=H, size=size) == [False, True]


def test_ridge_crossed_by_an_edge_is_found():
    """A ridge along a cell diagonal crossed only by a footprint edge (no vertex inside)."""
    R, size = 41, 40.0
    H = np.zeros((R, R))
    H[20, 20] = 1.0
    H[21, 21] = 1.0  # the diagonal (20,20)-(21,21) is a ridge at height 1
    # box centred off the ridge so that no grid vertex lies in its footprint, one edge crosses the ridge
    cx, cz = 0.5 + 0.2, 0.5 - 0.2  # footprint [0.45, 0.95] x [0.05, 0.55] (yaw 0): contains no vertex
    half = [0.25, 0.5, 0.25]
    hmax = terrain_max_in_box([[cx, 0.0, cz]], 0.0, half, H, size)[0]
    # the ridge height at the crossing of the edge x = 0.45 .. z = 0.45: u - v along the diagonal
    assert hmax == pytest.approx(1.0, abs=1e-9)  # corners reach only 0.9
    assert hits([[cx, hmax + 0.5 + CM, cz], [cx, hmax + 0.5 - CM, cz]], 0.0, half, heights=H, size=size) == [False, True]


def test_terrain_max_matches_dense_sampling():
    rng = np.random.default_rng(0)
    H = heightfield("noise", 20.0, 48, 3, None) * 4.0
    m = 60
    c = np.column_stack([rng.uniform(-12, 12, m), np.zeros(m), rng.uniform(-12, 12, m)])
    yaw = rng.uniform(-3, 3, m)
    half = np.column_stack([rng.uniform(0.1, 2.0, m), np.full(m, 0.2), rng.uniform(0.1, 2.0, m)])
    got = terrain_max_in_box(c, yaw, half, H, 20.0)
    u = np.linspace(-1, 1, 81)
    U, V = np.meshgrid(u, u)
    for k in range(m):
        lx, lz = U.ravel() * half[k, 0], V.ravel() * half[k, 2]
        cs, sn = math.cos(yaw[k]), math.sin(yaw[k])
        x = c[k, 0] + lx * cs + lz * sn
        z = c[k, 2] - lx * sn + lz * cs
        inside = (np.abs(x) <= 10) & (np.abs(z) <= 10)
        if not inside.any():
            assert got[k] == -np.inf
            continue
        dense = height_at(H, 20.0, x[inside], z[inside]).max()
        assert got[k] >= dense - 1e-9  # never below any sample (exact maximum)
        assert got[k] <= dense + 0.05  # and close to the dense estimate


# ---------------------------------------------------------------- obstacles


def test_box_box_with_yaw():
    yaw_o = 0.5
    ob = obs(boxes=[[0.0, 1.0, 0.0, 1.0, 1.0, 2.0, yaw_o]])
    # query box axis-aligned with the obstacle, beside its local +x face
    for sign in (1, -1):
        near = local_to_world([0, 1.0, 0], yaw_o, [sign * (1.0 + 0.5 + CM), 0, 0.3])
        into = local_to_world([0, 1.0, 0], yaw_o, [sign * (1.0 + 0.5 - CM), 0, 0.3])
        assert hits([near, into], yaw_o, HALF, ob) == [False, True]
    # above the top face
    assert hits([[0, 2.0 + 0.15 + CM, 0], [0, 2.0 + 0.15 - CM, 0]], 1.3, HALF, ob) == [False, True]
    # rotated 45 degrees relative: corner-to-face distance is the SAT-exact one
    yaw_q = yaw_o + math.pi / 4
    r = 0.5 * math.sqrt(2)  # corner reach of a 1x1 square footprint
    near = local_to_world([0, 1.0, 0], yaw_o, [0.0, 0, 2.0 + r + CM])
    into = local_to_world([0, 1.0, 0], yaw_o, [0.0, 0, 2.0 + r - CM])
    assert hits([near, into], yaw_q, [0.5, 0.15, 0.5], ob) == [False, True]


def test_box_sphere():
    ob = obs(spheres=[[0.0, 1.0, 0.0, 1.0]])
    # face contact along local x of a yawed box
    yaw = 0.8
    near = local_to_world([0, 1, 0], yaw, [-(1.0 + 0.5 + CM), 0, 0])
    into = local_to_world([0, 1, 0], yaw, [-(1.0 + 0.5 - CM), 0, 0])
    assert hits([near, into], yaw, HALF, ob) == [False, True]
    # edge/corner contact: the corner direction, not the AABB
    d = 1.0 + CM
    corner = np.array([0.5, 0.15, 0.7])
    cn = corner / np.linalg.norm(corner)
    c_near = (np.array([0, 1.0, 0]) + cn * d) + corner
    c_into = (np.array([0, 1.0, 0]) + cn * (1.0 - CM)) + corner
    assert hits([c_near, c_into], 0.0, HALF, ob) == [False, True]


def test_box_cylinder():
    ob = obs(cylinders=[[0.0, 1.0, 0.0, 0.5, 1.0]])
    yaw = -0.4
    near = local_to_world([0, 1, 0], yaw, [0, 0, 0.5 + 0.7 + CM])
    into = local_to_world([0, 1, 0], yaw, [0, 0, 0.5 + 0.7 - CM])
    assert hits([near, into], yaw, HALF, ob) == [False, True]
    # above the cap, and below the bottom of a floating cylinder
    assert hits([[0, 2.15 + CM, 0], [0, 2.15 - CM, 0]], 0.0, HALF, ob) == [False, True]
    ob2 = obs(cylinders=[[0.0, 3.0, 0.0, 0.5, 1.0]])
    assert hits([[0, 2 - 0.15 - CM, 0], [0, 2 - 0.15 + CM, 0]], 0.0, HALF, ob2) == [False, True]
    # corner of the box near the rim (circle vs rectangle, not vs circle)
    c = 0.5 / math.sqrt(2)
    assert hits([[c + 0.5 + CM, 1, c + 0.7 + CM]], 0.0, HALF, ob) == [False]
    assert hits([[c + 0.5 - CM, 1, c + 0.7 - CM]], 0.0, HALF, ob) == [True]


def test_box_ramp():
    cx, cy, cz, hx, hy, hz, yaw = 0.0, 1.0, 0.0, 2.0, 1.0, 2.0, 0.6
    ob = obs(ramps=[[cx, cy, cz, hx, hy, hz, yaw]])
    k = hy / hz
    # a box aligned with the ramp, moved from the ramp centre along the slope normal (the slope
    # plane y_l - k z_l = 0 passes through the centre): it clears the slope once the distance
    # exceeds the box's support along the normal
    nrm = np.array([0.0, 1.0, -k]) / math.sqrt(1 + k * k)
    q = np.array([0.5, 0.15, 0.7])
    reach = abs(nrm[1]) * q[1] + abs(nrm[2]) * q[2]  # support of the box along the normal
    for s, want in ((reach + CM, False), (reach - CM, True)):
        p_local = nrm * s
        assert hits([local_to_world([cx, cy, cz], yaw, p_local)], yaw, q, ob) == [want], (s, want)
    # beside the ramp's side face (local -x)
    near = local_to_world([cx, cy, cz], yaw, [-(hx + 0.5 + CM), -0.5, 0.0])
    into = local_to_world([cx, cy, cz], yaw, [-(hx + 0.5 - CM), -0.5, 0.0])
    assert hits([near, into], yaw, HALF, ob) == [False, True]
    # behind the high back face (local +z)
    near = local_to_world([cx, cy, cz], yaw, [0.0, 0.0, hz + 0.7 + CM])
    into = local_to_world([cx, cy, cz], yaw, [0.0, 0.0, hz + 0.7 - CM])
    assert hits([near, into], yaw, HALF, ob) == [False, True]
    # over the low end: the wedge is thin there (overlaps by 5 cm vertically)
    low = local_to_world([cx, cy, cz], yaw, [0.0, -hy + 0.15 + 0.05, -hz - 0.5])
    assert hits([low], yaw, HALF, ob) == [True]
    # inside the ramp's bounding box but above the slope: 1 cm clear of its highest point under the box
    zc = 0.7
    for dy, want in ((CM, False), (-CM, True)):
        above = local_to_world([cx, cy, cz], yaw, [0.0, 0.15 + k * (zc + 0.7) + dy, zc])
        assert hits([above], yaw, HALF, ob) == [want]


def _in_wedge(p_local, hx, hy, hz):
    x, y, z = p_local[..., 0], p_local[..., 1], p_local[..., 2]
    return (np.abs(x) <= hx) & (np.abs(z) <= hz) & (y >= -hy) & (y - (hy / hz) * z <= 0)


def test_box_ramp_against_sampling():
    rng = np.random.default_rng(4)
    hx, hy, hz, yaw_r = 1.5, 1.0, 2.0, 0.4
    ob = obs(ramps=[[0.0, 1.0, 0.0, hx, hy, hz, yaw_r]])
    m = 400
    c = np.column_stack([rng.uniform(-3.5, 3.5, m), rng.uniform(-0.5, 2.8, m), rng.uniform(-3.5, 3.5, m)])
    yaw = rng.uniform(-3, 3, m)
    half = np.column_stack([rng.uniform(0.1, 0.8, m), rng.uniform(0.05, 0.4, m), rng.uniform(0.1, 0.8, m)])
    got = boxes_collide(c, yaw, half, np.full((2, 2), -10.0), SIZE, ob)
    g = np.linspace(-1, 1, 9)
    G = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    cr, sr = math.cos(yaw_r), math.sin(yaw_r)
    for k in range(m):
        pl = G * half[k]
        cs, sn = math.cos(yaw[k]), math.sin(yaw[k])
        wx = c[k, 0] + pl[:, 0] * cs + pl[:, 2] * sn
        wy = c[k, 1] + pl[:, 1]
        wz = c[k, 2] - pl[:, 0] * sn + pl[:, 2] * cs
        dx, dy, dz = wx, wy - 1.0, wz
        lp = np.stack([dx * cr - dz * sr, dy, dx * sr + dz * cr], -1)
        inside = _in_wedge(lp, hx, hy, hz)
        if inside.any():
            assert got[k], k  # a sampled point of the box is inside the wedge
    assert 0.1 < got.mean() < 0.9


@pytest.mark.slow
def test_each_obstacle_kind_and_many_boxes():
    ob = obs(boxes=[[5, 0.5, 0, 0.5, 0.5, 0.5, 0]], ramps=[[-5, 0.5, 0, 0.5, 0.5, 0.5, 0]],
             spheres=[[0, 0.5, 5, 0.5]], cylinders=[[0, 0.5, -5, 0.5, 0.5]])
    c = [[5, 0.5, 0], [-5, 0.5, 0], [0, 0.5, 5], [0, 0.5, -5], [0, 0.5, 0]]
    assert hits(c, 0.0, [0.2, 0.2, 0.2], ob) == [True, True, True, True, False]
    # the parallel kernel agrees with the serial one
    rng = np.random.default_rng(1)
    m = PARALLEL_MIN + 100
    cc = np.column_stack([rng.uniform(-7, 7, m), rng.uniform(0.1, 1.5, m), rng.uniform(-7, 7, m)])
    yy = rng.uniform(-3, 3, m)
    many = boxes_collide(cc, yy, [0.3, 0.1, 0.4], PLANE, SIZE, ob)
    few = np.concatenate([boxes_collide(cc[i:i + 500], yy[i:i + 500], [0.3, 0.1, 0.4], PLANE, SIZE, ob) for i in range(0, m, 500)])
    assert np.array_equal(many, few) and 0 < many.sum() < m
    assert boxes_collide(np.zeros((0, 3)), np.zeros(0), np.zeros((0, 3)), PLANE, SIZE, None).shape == (0,)
