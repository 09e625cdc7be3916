"""Ground data: one change-detection scheme, and obstacle packing in linear memory."""

import resource

import numpy as np
import pytest

from arakne.components import Obstacles, Terrain
from arakne.systems.ground_data import (
    HASH_BYTES,
    MAX_GRID_ITEMS_PER_OBSTACLE,
    changed,
    ground_key,
    pack_obstacles,
)
from arakne.systems.raycast import cast_down


def box_set():
    return Obstacles(boxes=np.array([[0.0, 0.5, 0.0, 1.0, 0.5, 1.0, 0.0], [4.0, 1.0, 0.0, 1.0, 1.0, 1.0, 0.3]]))


def test_key_follows_content_and_version():
    a, b = box_set(), box_set()
    assert ground_key(a) == ground_key(b)  # equal data, equal keys (caches are shared)
    k = ground_key(a)
    a.boxes[1, 1] += 0.25  # in place, no bump
    assert ground_key(a) != k
    a.boxes[1, 1] -= 0.25
    assert ground_key(a) == k
    changed(a)
    assert a.version == 1 and ground_key(a) != k
    t = Terrain(heights=np.zeros((4, 4)))
    kt = ground_key(t)
    t.heights[2, 2] = 1.0
    assert ground_key(t) != kt
    assert ground_key(None) == ground_key(None)


def test_big_arrays_are_sampled_and_a_bump_is_always_seen():
    t = Terrain(heights=np.zeros((1024, 1024)))  # 8 MB > HASH_BYTES
    assert t.heights.nbytes > HASH_BYTES
    k = ground_key(t)
    t.heights[::7, ::7] = 1.0  # a broad edit shows in the sample
    assert ground_key(t) != k
    k = ground_key(t)
    changed(t)
    assert ground_key(t) != k


def test_rays_see_obstacles_edited_in_place():
    """The packing is kept per version: an edit in place is seen after ``changed``, a replaced array at once."""
    ob = box_set()
    o = np.array([[0.0, 5.0, 0.0]])
    assert cast_down(o, np.zeros((2, 2)), 40.0, ob)[0][0, 1] == 1.0
    assert pack_obstacles(ob) is pack_obstacles(ob)  # packed once, not per call
    ob.boxes[0, 1] = 2.0  # raised in place, then said
    changed(ob)
    assert cast_down(o, np.zeros((2, 2)), 40.0, ob)[0][0, 1] == 2.5
    ob.boxes = ob.boxes + [0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0]  # a new array: seen without a bump
    assert cast_down(o, np.zeros((2, 2)), 40.0, ob)[0][0, 1] == 3.5


def test_packing_ten_thousand_big_boxes_is_linear_in_memory():
    rng = np.random.default_rng(0)
    n = 10_000
    # each box covers most of the area: a fine grid would list every box in every cell
    boxes = np.column_stack([rng.uniform(-20, 20, (n, 3)), rng.uniform(10, 20, (n, 3)), rng.uniform(-3, 3, n)])
    ob = Obstacles(boxes=boxes)
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    po = pack_obstacles(ob)
    grown_mb = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before) / 1024
    n_cells = int(po.grid[4] * po.grid[5])
    assert len(po.items) <= MAX_GRID_ITEMS_PER_OBSTACLE * n
    assert po.start.nbytes + po.items.nbytes + po.data.nbytes < 8 * 1024 * 1024
    assert grown_mb < 100 and n_cells >= 1
    # still right: a down ray meets the highest box top over it (brute force)
    o = np.array([[0.3, 100.0, -0.7], [15.0, 100.0, 12.0]])
    p, hit, _ = cast_down(o, np.full((2, 2), -1e3), 40.0, ob)
    c, s = np.cos(boxes[:, 6]), np.sin(boxes[:, 6])
    for q, y in zip(o, p[:, 1]):
        dx, dz = q[0] - boxes[:, 0], q[2] - boxes[:, 2]
        inside = (np.abs(dx * c - dz * s) <= boxes[:, 3]) & (np.abs(dx * s + dz * c) <= boxes[:, 5])
        assert y == (boxes[inside, 1] + boxes[inside, 4]).max()


def test_ground_kernels_import_no_private_names_and_no_cycle():
    import ast
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent / "systems"
    deps = {}
    for f in root.glob("*.py"):
        tree = ast.parse(f.read_text())
        deps[f.stem] = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("arakne.systems."):
                other = node.module.split(".")[2]
                deps[f.stem].add(other)
                private = [a.name for a in node.names if a.name.startswith("_")]
                assert not private, f"systems/{f.name} imports private {private} from {other}"
    ground = ["ground_data", "ray_primitives", "terrain_gen", "raycast", "collide", "solids", "parallel", "ground_service",
              "fabrik"]

    def reach(m, seen=()):
        for d in deps.get(m, ()):
            assert d not in seen + (m,), f"import cycle through {m} -> {d}"
            reach(d, seen + (m,))

    for m in ground:
        reach(m)


def test_every_kernel_module_is_warmed_up():
    """A module with numba kernels missing from the warm-up would compile silently mid-game on a first run."""
    import pathlib

    from arakne.systems.warmup import KERNEL_MODULES

    root = pathlib.Path(__file__).resolve().parents[1] / "systems"
    with_kernels = {f"arakne.systems.{p.stem}" for p in root.glob("*.py") if "@njit" in p.read_text()
                    or "@numba.njit" in p.read_text()}
    assert with_kernels - set(KERNEL_MODULES) == set()


@pytest.mark.slow
def test_every_cached_kernel_is_reached_by_the_package():
    """A cached kernel that only tests call never gets a cache entry from the warm-up: the first-run notice would
    then print on every run until the tests happen to compile it (CI saw exactly that)."""
    import pathlib
    import re

    from arakne.game.warmup import _dispatchers

    root = pathlib.Path(__file__).resolve().parents[1] / "systems"
    text = "\n".join(p.read_text() for p in root.glob("*.py"))
    names = {d.__name__ for d in _dispatchers()}
    assert len(names) > 50
    unreached = sorted(n for n in names if len(re.findall(rf"\b{n}\b", text)) < 2)  # its def, then a use
    assert unreached == []


@pytest.mark.slow
def test_points_near_obstacles_is_the_test_against_every_box():
    """The grid lookup gives what testing each point against every obstacle's box (plus margin) gives."""
    from arakne.systems.ground_data import MAXX, MAXY, MAXZ, MINX, MINY, MINZ, pack_obstacles, points_near_obstacles

    rng = np.random.default_rng(2)
    for n_ob in (3, 40, 300):
        q = max(1, n_ob // 4)
        c = lambda m: np.column_stack([rng.uniform(-20, 20, m), rng.uniform(0, 3, m), rng.uniform(-20, 20, m)])
        ob = Obstacles(boxes=np.column_stack([c(q), rng.uniform(0.2, 2, (q, 3)), rng.uniform(-3, 3, q)]),
                       ramps=np.column_stack([c(q), rng.uniform(0.2, 2, (q, 3)), rng.uniform(-3, 3, q)]),
                       spheres=np.column_stack([c(q), rng.uniform(0.2, 2, q)]),
                       cylinders=np.column_stack([c(q), rng.uniform(0.2, 2, (q, 2))]))
        d = pack_obstacles(ob).data
        P = np.column_stack([rng.uniform(-25, 25, 20000), rng.uniform(-1, 6, 20000), rng.uniform(-25, 25, 20000)])
        P[:500] = np.column_stack([d[:, MAXX], d[:, MAXY], d[:, MINZ]])[rng.integers(0, len(d), 500)] + [0.3, 0.0, -0.3]
        P[500] = [np.nan, 1.0, 0.0]
        for margin in (0.3, np.array([0.3, 0.05, 0.3]), 0.0):
            lo = np.stack([d[:, MINX], d[:, MINY], d[:, MINZ]], axis=1) - margin
            hi = np.stack([d[:, MAXX], d[:, MAXY], d[:, MAXZ]], axis=1) + margin
            want = ((P[:, None, :] >= lo[None]) & (P[:, None, :] <= hi[None])).all(axis=2).any(axis=1)
            got = points_near_obstacles(P, ob, margin)
            assert np.array_equal(got, want)
            assert want.any() and not want.all()
