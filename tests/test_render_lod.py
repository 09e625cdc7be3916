"""Terrain LOD chunks and the shadow-receiver test of the renderer (pure numpy, no OpenGL)."""

from collections import Counter

import numpy as np

from arakne.game.render import geometry as g
from arakne.systems.terrain_gen import mesh


def _border(tris):
    c = Counter(tuple(sorted(e)) for a, b, d in tris for e in ((a, b), (b, d), (d, a)))
    return {e for e, k in c.items() if k == 1}


def _area(v, tris):
    p = v[np.asarray(tris, np.int64)][:, :, [0, 2]].astype(np.float64)
    u, w = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    return 0.5 * (u[:, 0] * w[:, 1] - u[:, 1] * w[:, 0])


def test_coarse_chunks_keep_the_fine_border_and_cover_the_same_ground():
    R = 58  # 57 cells: chunks of 16, 16, 16 and 9 (not whole blocks: no coarse version)
    H = np.random.default_rng(3).random((R, R)) * 0.3
    v, t, _ = mesh(H, 20.0)
    order, first, count, _, _ = g.chunk_order(t, v, R, cells=16)
    for block in (2, 4):
        coarse = g.chunk_lod(v, R, cells=16, block=block)
        assert len(coarse) == len(first)
        for k, c in enumerate(coarse):
            if k % 4 == 3 or k >= 12:
                assert c is None
                continue
            fine = order[first[k]:first[k] + count[k]].reshape(-1, 3)
            assert _border(c) == _border(fine)  # no cracks against any neighbour
            a, f = _area(v, c), _area(v, fine)
            assert np.all(a * f[0] > 0) and np.all(f * f[0] > 0)  # wound as the fine mesh: facing up
            assert np.isclose(a.sum(), f.sum())  # no gap, no overlap
            assert len(c) < len(fine) * (0.6 if block == 2 else 0.25)


def test_ground_outside_every_casters_footprint_is_not_in_shadow():
    light = np.eye(4)
    light[:3, :3] *= 0.1  # a 10 m box seen straight down its z axis
    table = g.shadow_cover(light, np.array([[2.0, 3.0, 0.0]]), np.array([[0.5, 0.5, 0.5]]), margin=0.01)
    lo = np.array([[1.0, 2.0, -1.0], [4.0, 4.0, -1.0], [-9.0, -9.0, -1.0], [2.4, 3.4, -1.0]])
    hi = lo + np.array([0.2, 0.2, 2.0])
    assert g.boxes_in_shadow(light, table, lo, hi).tolist() == [False, False, False, True]
    rows = g.spheres(np.array([[2.0, 3.0, 0.0]]), np.array([0.5]), (1, 1, 1, 0))
    c, h = g.instance_boxes(rows)
    assert np.allclose(c, [[2, 3, 0]]) and np.all(h >= 0.5 - 1e-6)


def test_tiles_split_each_chunk_and_coarse_blocks_follow_them():
    R = 58
    H = np.random.default_rng(4).random((R, R)) * 0.3
    v, t, _ = mesh(H, 20.0)
    order, first, count, _, _ = g.chunk_order(t, v, R, cells=16)
    t_order, t_first, t_count, lo, hi, chunk = g.tile_order(t, v, R, cells=16, tile=4)
    assert np.all(np.diff(chunk) >= 0) and np.array_equal(t_first[1:], t_first[:-1] + t_count[:-1])
    for k in range(len(first)):
        tiles = np.flatnonzero(chunk == k)
        a, b = t_first[tiles[0]], t_first[tiles[-1]] + t_count[tiles[-1]]
        fine = order[first[k]:first[k] + count[k]].reshape(-1, 3)
        assert sorted(map(tuple, t_order[a:b].reshape(-1, 3))) == sorted(map(tuple, fine))
        coarse = g.chunk_lod(v, R, cells=16, block=4, blocks=True)[k]
        if coarse is not None:  # one block per tile, in the tiles' order, inside its tile's box
            tris, per_block = coarse
            assert len(per_block) == len(tiles) and per_block.sum() == len(tris)
            at = np.concatenate([[0], np.cumsum(per_block)])
            for j, tile in enumerate(tiles):
                p = v[tris[at[j]:at[j + 1]].ravel()]
                assert np.all(p >= lo[tile] - 1e-6) and np.all(p <= hi[tile] + 1e-6)


def test_an_obstacle_is_shadowed_only_by_another_box_over_it_in_the_suns_view():
    light = np.eye(4)
    light[:3, :3] *= 0.1
    centre = np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 0.0], [3.5, 0.2, 5.0]])
    half = np.full((3, 3), 0.4)
    spider_c, spider_h = np.array([[-5.0, -5.0, 0.0]]), np.array([[0.3, 0.3, 0.3]])
    # 0 alone (its own footprint does not count), 1 and 2 overlap in x, y (z is along the sun)
    assert g.shadowed_by_others(light, centre, half, spider_c, spider_h, margin=0.01).tolist() == [False, True, True]
    spider_c[0] = [0.5, 0.5, 3.0]
    assert g.shadowed_by_others(light, centre, half, spider_c, spider_h).tolist() == [True, True, True]
    assert g.shadowed_by_others(light, np.zeros((0, 3)), np.zeros((0, 3)), spider_c, spider_h).shape == (0,)
