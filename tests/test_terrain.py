"""Heightfield generation, exact height lookup, meshes and the terrain stage."""

import esper
import numpy as np
import opensimplex
import pytest
from helpers import scratch_world

from arakne.components import NoiseSettings, Obstacles, Terrain
from arakne.systems.terrain import TerrainProcessor
from arakne.systems.terrain_gen import (
    combine_meshes,
    grid_coords,
    height_at,
    heightfield,
    mesh,
    obstacle_meshes,
)


def noise(**kw):
    return NoiseSettings(**kw)


def roughness(h):
    """High-frequency energy: mean squared discrete Laplacian."""
    lap = h[1:-1, 2:] + h[1:-1, :-2] + h[2:, 1:-1] + h[:-2, 1:-1] - 4 * h[1:-1, 1:-1]
    return float(np.mean(lap**2))


# ---------------------------------------------------------------- generation


def test_plane_is_2x2_zeros():
    h = heightfield("plane", 40.0, 256, 3, noise())
    assert h.shape == (2, 2) and h.dtype == np.float64 and not h.any()


def test_unknown_kind():
    with pytest.raises(ValueError):
        heightfield("mountains", 40.0, 16, 0, noise())


def test_grid_coords():
    xs, zs = grid_coords(40.0, 5)
    assert np.array_equal(xs, [-20, -10, 0, 10, 20]) and np.array_equal(zs, xs)


def test_noise_shape_dtype_and_determinism():
    a = heightfield("noise", 40.0, 64, 7, noise())
    b = heightfield("noise", 40.0, 64, 7, noise())
    assert a.shape == (64, 64) and a.dtype == np.float64
    assert np.array_equal(a, b)
    assert np.isfinite(a).all() and (a >= 0).all()


def test_seed_changes_the_ground():
    a = heightfield("noise", 40.0, 64, 1, noise())
    b = heightfield("noise", 40.0, 64, 2, noise())
    assert np.abs(a - b).mean() > 0.05


def test_layout_matches_noise_tuner_formula():
    """row = z, column = x, NoiseTuner sum with offsets, min_value, strength, amplitude."""
    ns = noise(amplitude=1.5, frequency=0.11, octaves=3, persistence=0.4, lacunarity=2.3,
               min_value=0.3, strength=0.7, offset=(1.25, -3.5))
    R, size, seed = 9, 12.0, 5
    h = heightfield("noise", size, R, seed, ns)
    gen = opensimplex.OpenSimplex(seed)
    xs, zs = grid_coords(size, R)
    for i in (0, 3, 8):
        for j in (0, 5, 8):
            v, f, a = 0.0, ns.frequency, 1.0
            for _ in range(ns.octaves):
                v += (gen.noise2(xs[j] * f + ns.offset[0], zs[i] * f + ns.offset[1]) + 1) * 0.5 * a
                f *= ns.lacunarity
                a *= ns.persistence
            want = max(0.0, v - ns.min_value) * ns.strength * ns.amplitude
            assert h[i, j] == pytest.approx(want, abs=1e-12)


def test_offset_shifts_columns_with_one_octave():
    size, R, f = 40.0, 41, 0.1
    cell = size / (R - 1)
    a = heightfield("noise", size, R, 3, noise(octaves=1, frequency=f))
    b = heightfield("noise", size, R, 3, noise(octaves=1, frequency=f, offset=(2 * cell * f, 0.0)))
    assert np.allclose(b[:, :-2], a[:, 2:], atol=1e-12)  # x offset moves along columns
    c = heightfield("noise", size, R, 3, noise(octaves=1, frequency=f, offset=(0.0, 3 * cell * f)))
    assert np.allclose(c[:-3, :], a[3:, :], atol=1e-12)  # z offset moves along rows


def test_min_value_flattens():
    flat = []
    for mv in (0.0, 0.6, 0.9, 1.1):
        h = heightfield("noise", 40.0, 96, 4, noise(min_value=mv))
        flat.append(int(np.count_nonzero(h == 0.0)))
    assert flat[0] == 0
    assert flat[0] < flat[1] < flat[2] < flat[3]
    # where not flat the ground is lowered by exactly min_value
    a = heightfield("noise", 40.0, 96, 4, noise(min_value=0.0))
    b = heightfield("noise", 40.0, 96, 4, noise(min_value=0.9))
    keep = b > 0
    assert np.allclose(b[keep], a[keep] - 0.9)


def test_octaves_add_detail():
    r = [roughness(heightfield("noise", 40.0, 128, 11, noise(octaves=o, frequency=0.05))) for o in (1, 2, 3, 5)]
    assert r[0] < r[1] < r[2] < r[3]
    assert r[3] > 3 * r[0]


def test_amplitude_and_strength_scale():
    base = heightfield("noise", 40.0, 48, 9, noise())
    assert np.allclose(heightfield("noise", 40.0, 48, 9, noise(amplitude=2.5)), 2.5 * base)
    assert np.allclose(heightfield("noise", 40.0, 48, 9, noise(strength=0.3)), 0.3 * base)
    assert np.allclose(heightfield("noise", 40.0, 48, 9, noise(amplitude=2.0, strength=3.0)), 6.0 * base)
    assert not heightfield("noise", 40.0, 48, 9, noise(amplitude=0.0)).any()


def test_zero_octaves_flat_and_dict_settings():
    assert not heightfield("noise", 10.0, 8, 0, noise(octaves=0)).any()
    d = {"amplitude": 2.0, "octaves": 2}
    assert np.array_equal(heightfield("noise", 10.0, 8, 0, d), heightfield("noise", 10.0, 8, 0, noise(amplitude=2.0, octaves=2)))


# ---------------------------------------------------------------- height_at


def test_height_at_exact_at_vertices():
    rng = np.random.default_rng(0)
    R, size = 9, 8.0
    H = rng.normal(size=(R, R))
    xs, zs = grid_coords(size, R)
    X, Z = np.meshgrid(xs, zs)
    assert np.allclose(height_at(H, size, X.ravel(), Z.ravel()), H.ravel(), atol=1e-12)


def test_height_at_split_and_linear_on_triangles():
    R, size = 3, 2.0  # cell size 1, vertices at -1, 0, 1
    H = np.zeros((R, R))
    H[0, 1] = 1.0  # vertex (i=0, j=1): x = 0, z = -1
    # cell (0, 0): x in [-1, 0], z in [-1, 0]; diagonal (0,0)-(1,1) carries 0
    assert height_at(H, size, -0.5, -0.5) == pytest.approx(0.0)
    # triangle (i,j),(i+1,j+1),(i,j+1) is u >= v: h = u - v there
    for u, v in ((0.5, 0.25), (0.9, 0.1), (1.0, 0.0), (0.3, 0.3)):
        assert height_at(H, size, -1 + u, -1 + v) == pytest.approx(u - v)
    # the other triangle of the cell does not see vertex (0, 1)
    assert height_at(H, size, -0.8, -0.3) == pytest.approx(0.0)
    # affine on a triangle with random heights: the midpoint rule holds
    rng = np.random.default_rng(1)
    H = rng.normal(size=(R, R))
    p, q = np.array([-0.9, -0.95]), np.array([-0.1, -0.6])  # both in triangle u >= v of cell (0, 0)
    hp, hq, hm = height_at(H, size, [p[0], q[0], (p[0] + q[0]) / 2], [p[1], q[1], (p[1] + q[1]) / 2])
    assert hm == pytest.approx((hp + hq) / 2)


def test_height_at_clamps_and_broadcasts():
    rng = np.random.default_rng(2)
    H = rng.normal(size=(5, 5))
    assert height_at(H, 4.0, 10.0, -10.0) == pytest.approx(H[0, -1])
    assert height_at(H, 4.0, np.array([-9.0, 9.0]), 0.0).tolist() == pytest.approx([H[2, 0], H[2, 4]])
    assert height_at(H, 4.0, np.zeros((2, 3)), 0.0).shape == (2, 3)


# ---------------------------------------------------------------- meshes


def test_mesh_layout_winding_and_normals():
    rng = np.random.default_rng(3)
    R, size = 6, 10.0
    H = rng.normal(scale=0.5, size=(R, R))
    v, t, n = mesh(H, size)
    assert v.shape == (R * R, 3) and v.dtype == np.float32
    assert t.shape == (2 * (R - 1) ** 2, 3) and t.dtype == np.uint32
    assert n.shape == (R * R, 3) and n.dtype == np.float32
    xs, zs = grid_coords(size, R)
    assert np.allclose(v[2 * R + 3], [xs[3], H[2, 3], zs[2]])
    assert t[0].tolist() == [0, R + 1, 1] and t[1].tolist() == [0, R, R + 1]
    a, b, c = v[t[:, 0]], v[t[:, 1]], v[t[:, 2]]
    g = np.cross(b - a, c - a)
    assert (g[:, 1] > 0).all()  # counter-clockwise from above
    assert (n[:, 1] > 0).all() and np.allclose(np.linalg.norm(n, axis=1), 1, atol=1e-6)


def test_mesh_normals_of_a_tilted_plane():
    R, size = 5, 4.0
    xs, zs = grid_coords(size, R)
    H = 0.5 * xs[None, :] + 0.25 * zs[:, None] + np.zeros((R, R))
    _, _, n = mesh(H, size)
    want = np.array([-0.5, 1.0, -0.25]) / np.linalg.norm([-0.5, 1.0, -0.25])
    assert np.allclose(n, want, atol=1e-6)


def _signed_volume(v, t):
    a, b, c = v[t[:, 0]].astype(float), v[t[:, 1]].astype(float), v[t[:, 2]].astype(float)
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def test_obstacle_meshes_wound_outward_and_closed():
    ob = Obstacles(
        boxes=np.array([[1.0, 2.0, 3.0, 0.5, 0.7, 0.9, 0.4]]),
        ramps=np.array([[-2.0, 1.0, 0.0, 1.0, 0.5, 2.0, -0.7]]),
        spheres=np.array([[0.0, 1.0, -4.0, 1.2]]),
        cylinders=np.array([[4.0, 0.5, 4.0, 0.8, 1.5]]),
    )
    meshes = obstacle_meshes(ob)
    assert [m[3] for m in meshes] == ["box", "ramp", "sphere", "cylinder"]
    want = [8 * 0.5 * 0.7 * 0.9, 4 * 1.0 * 0.5 * 2.0, 4 / 3 * np.pi * 1.2**3, np.pi * 0.8**2 * 3.0]
    interior = [
        np.array([1.0, 2.0, 3.0]),
        np.array([-2.0, 1.0, 0.0]) + [np.sin(-0.7) * 2 / 3, -0.5 / 3, np.cos(-0.7) * 2 / 3],
        np.array([0.0, 1.0, -4.0]),
        np.array([4.0, 0.5, 4.0]),
    ]
    for (v, t, n, kind), vol, p in zip(meshes, want, interior):
        assert v.dtype == np.float32 and t.dtype == np.uint32 and n.shape == v.shape
        assert np.allclose(np.linalg.norm(n, axis=1), 1, atol=1e-5)
        assert _signed_volume(v, t) == pytest.approx(vol, rel=0.04), kind  # closed, outward
        a, b, c = v[t[:, 0]], v[t[:, 1]], v[t[:, 2]]
        g = np.cross(b - a, c - a)
        centroid = (a + b + c) / 3
        assert (np.einsum("ij,ij->i", g, centroid - p) > 0).all(), kind
    cv, ct, cn = combine_meshes(meshes)
    assert len(cv) == sum(len(m[0]) for m in meshes) and ct.max() == len(cv) - 1
    assert _signed_volume(cv, ct) == pytest.approx(sum(want), rel=0.04)


def test_ramp_mesh_top_is_the_collider_slope():
    ob = Obstacles(ramps=np.array([[0.0, 1.0, 0.0, 1.0, 1.0, 2.0, 0.0]]))
    (v, t, n, _), = obstacle_meshes(ob)
    # highest vertices at local z = +hz, lowest top edge at z = -hz on the bottom face
    assert np.isclose(v[:, 1].max(), 2.0) and np.isclose(v[:, 1].min(), 0.0)
    assert np.allclose(v[np.isclose(v[:, 1], 2.0)][:, 2], 2.0)


# ---------------------------------------------------------------- processor


@pytest.fixture
def world():
    with scratch_world("test_terrain"):
        yield


def test_terrain_processor_rebuilds_when_dirty(world):
    terrain = Terrain(kind="noise", size=20.0, resolution=32, seed=4, noise=NoiseSettings(octaves=3))
    esper.create_entity(terrain)
    esper.add_processor(TerrainProcessor())
    esper.process(1 / 60)
    assert terrain.heights.shape == (32, 32) and terrain.version == 1 and not terrain.dirty
    first = terrain.heights
    esper.process(1 / 60)
    assert terrain.version == 1 and terrain.heights is first  # untouched while clean
    terrain.noise.amplitude = 2.0
    terrain.dirty = True
    esper.process(1 / 60)
    assert terrain.version == 2 and not terrain.dirty
    assert np.allclose(terrain.heights, 2.0 * first)
    terrain.kind = "plane"
    terrain.dirty = True
    esper.process(1 / 60)
    assert terrain.heights.shape == (2, 2) and terrain.version == 3


def test_a_noise_heightfield_is_kept_on_disk_and_read_back_bit_for_bit(tmp_path, monkeypatch):
    """Reopening a noise level reads its field back (opensimplex, which imports numba, is not needed)."""
    from arakne.components.ground import NoiseSettings
    from arakne.systems import jit, terrain, terrain_gen

    monkeypatch.setattr(jit, "cache_dir", lambda: tmp_path)
    made = terrain._kept_heightfield("noise", 20.0, 24, 5, NoiseSettings(octaves=3))
    assert made.tobytes() == terrain_gen.heightfield("noise", 20.0, 24, 5, NoiseSettings(octaves=3)).tobytes()
    assert len(list((tmp_path / "terrain").glob("*.npy"))) == 1

    def no_noise(*args):
        raise AssertionError("computed again")

    monkeypatch.setattr(terrain, "heightfield", no_noise)
    again = terrain._kept_heightfield("noise", 20.0, 24, 5, NoiseSettings(octaves=3))
    assert again.tobytes() == made.tobytes() and again.flags.writeable
    with pytest.raises(AssertionError, match="computed again"):  # another setting: another field
        terrain._kept_heightfield("noise", 20.0, 24, 5, NoiseSettings(octaves=4))
    with pytest.raises(AssertionError, match="computed again"):
        terrain._kept_heightfield("noise", 20.0, 24, 6, {"octaves": 3})
    (next((tmp_path / "terrain").glob("*.npy"))).write_bytes(b"broken")  # a damaged file: made again
    monkeypatch.setattr(terrain, "heightfield", terrain_gen.heightfield)
    assert terrain._kept_heightfield("noise", 20.0, 24, 5, NoiseSettings(octaves=3)).tobytes() == made.tobytes()
