"""One kernel body, two builds (systems/parallel.py), and the ground service built once per version."""

from __future__ import annotations

import importlib

import numpy as np

from arakne.components import Obstacles, Terrain
from arakne.systems.parallel import PARALLEL_WORK, Twin, parallel_for


def _twins():
    from arakne.systems.warmup import KERNEL_MODULES

    for name in KERNEL_MODULES:
        mod = importlib.import_module(name)
        for value in vars(mod).values():
            if isinstance(value, Twin) and value.__module__ == mod.__name__:
                yield value


def test_every_twin_has_a_serial_and_a_parallel_build_with_their_own_cache_files():
    """numba's cache key ignores the compile options: the two builds must not share an entry."""
    twins = list(_twins())
    assert len(twins) == 22  # the 16 serial/parallel pairs, less the picking rays (now the solids' ray kernel),
    # and the box depths (parallel only before), and the body stage's fused walker kernel, the grounding
    # stage's three (walker_ground: the stage, its end after the numpy searches, and the searches with the
    # end), and the ik stage's two (leg_solve: the frame, and the end of a frame with stragglers or a chain
    # in a solid)
    paths = set()
    for t in twins:
        assert t.parallel.targetoptions.get("parallel") and not t.serial.targetoptions.get("parallel")
        assert t.serial.py_func.__code__ is t.parallel.py_func.__code__  # one body
        a = t.serial._cache._cache_file._index_path
        b = t.parallel._cache._cache_file._index_path
        assert a != b
        paths |= {a, b}
    assert len(paths) == 2 * len(twins)


def test_one_threshold_rule():
    assert parallel_for(PARALLEL_WORK) and not parallel_for(PARALLEL_WORK - 1)
    t = next(iter(_twins()))
    assert t.pick(t.min_items) is t.parallel and t.pick(t.min_items - 1) is t.serial


def test_the_two_builds_give_the_same_bits():
    """The parallel build of a ray kernel is the serial one, bit for bit (here the rays in any direction)."""
    from arakne.systems import solid_rays
    from arakne.systems.ground_data import pack_obstacles
    from arakne.systems.terrain_gen import heightfield

    rng = np.random.default_rng(3)
    H = heightfield("noise", 20.0, 33, 1, {"amplitude": 2.0})
    ob = Obstacles(boxes=np.column_stack([rng.uniform(-8, 8, (6, 3)), rng.uniform(0.3, 1.5, (6, 3)),
                                          rng.uniform(-3, 3, 6)]))
    po = pack_obstacles(ob)
    n = solid_rays._rays.min_items + 77
    O = rng.uniform(-10, 10, (n, 3))
    D = rng.normal(0, 1, (n, 3))
    M = np.full(n, 30.0)
    outs = []
    for build in (solid_rays._rays.serial, solid_rays._rays.parallel):
        T, N, hit = np.empty(n), np.empty((n, 3)), np.empty(n, np.bool_)
        build(O, D, M, H, 20.0, po.data, T, N, hit)
        outs.append((T, N, hit))
    assert all(np.array_equal(a, b) for a, b in zip(*outs))
    assert outs[0][2].any() and not outs[0][2].all()


def test_the_ground_is_built_once_per_version():
    from arakne.systems.ground_data import changed
    from arakne.systems.ground_service import ground

    t = Terrain(heights=np.zeros((5, 5)), size=10.0)
    ob = Obstacles(boxes=np.array([[0.0, 0.5, 0.0, 0.5, 0.5, 0.5, 0.0]]))
    g = ground(t, ob)
    assert ground(t, ob) is g
    assert g.down(np.array([[0.0, 5.0, 0.0]]))[0][0, 1] == 1.0
    ob.boxes[0, 1] = 1.5
    changed(ob)
    g2 = ground(t, ob)
    assert g2 is not g and g2.down(np.array([[0.0, 5.0, 0.0]]))[0][0, 1] == 2.0
    t.heights = np.full((5, 5), 3.0)  # a new array: a new ground
    assert ground(t, ob) is not g2 and ground(t, ob).down(np.array([[4.0, 5.0, 4.0]]))[0][0, 1] == 3.0
    built = []
    assert g2.derived("x", lambda gg: built.append(1) or 7) == 7 and g2.derived("x", lambda gg: 8) == 7
    assert built == [1]


def test_picking_rays_use_the_one_inside_rule():
    """raycast.cast_rays (picking, the camera) is the solids' ray kernel: an origin inside a box hits at 0."""
    from arakne.systems import raycast, solids

    ob = Obstacles(boxes=np.array([[0.0, 1.0, 0.0, 1.0, 1.0, 1.0, 0.0]]))
    H = np.zeros((2, 2))
    o = np.array([[0.0, 1.0, 0.0], [3.0, 1.0, 0.0], [3.0, 5.0, 0.0]])
    d = np.array([[1.0, 0.0, 0.0], [-2.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    t, hit, p = raycast.cast_rays(o, d, H, 10.0, ob)
    t2, _, hit2 = solids.cast_rays(o, d, 1e9, H, 10.0, ob)
    assert np.array_equal(t, t2) and np.array_equal(hit, hit2)
    assert t[0] == 0.0 and t[1] == 2.0 and t[2] == 5.0
    assert np.array_equal(p, [[0.0, 1.0, 0.0], [1.0, 1.0, 0.0], [3.0, 0.0, 0.0]])


GROUND_KERNELS = {"cast_down", "cast_rays", "boxes_collide", "signed_distance", "surface_normal",
                  "segment_penetration", "chain_penetration", "box_penetration", "boxes_least_distance",
                  "pack_obstacles", "points_near_obstacles", "terrain_max_in_box"}
"""The batched entry points of the ground kernels (raycast, collide, solids, ground_data)."""
KERNEL_HOMES = {"ground_service", "ground_data", "raycast", "collide", "solids", "solid_shapes", "solid_distance",
                "solid_segments", "solid_boxes", "solid_rays", "ray_primitives", "terrain_gen", "warmup"}
"""The modules that may call them: the service, the kernels themselves and the warm-up."""


def test_only_the_ground_service_calls_the_ground_kernels():
    """Every stage, navigation, the spawn and the renderer ask ``ground_service.ground``, never a kernel."""
    import ast
    import pathlib

    root = pathlib.Path(__file__).resolve().parents[1]
    found = []
    for path in sorted([*root.joinpath("systems").glob("*.py"), *root.joinpath("game").rglob("*.py"),
                        *root.joinpath("mods").glob("*.py")]):
        if path.parent.name == "systems" and path.stem in KERNEL_HOMES:
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("arakne.systems"):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) \
                    and node.value.id in {"raycast", "collide", "solids", "ground_data"}:
                names = [node.attr]
            found += [f"{path.relative_to(root)}:{node.lineno} {n}" for n in names if n in GROUND_KERNELS]
    assert found == []
