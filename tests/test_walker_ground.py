"""The fused grounding stage gives the bits of the chain of steps it replaced.

``grounding.ground_walkers`` is one compiled call (``systems.walker_ground``)
where ``grounding.ground_walkers_unfused`` chains ``cast_targets`` (the ride,
the rays, the room over a foothold, the searches of a cut-off target),
``recast_feet`` and the write of the targets.  Each frame of a run, the
crowd as the stage finds it is grounded both ways on copies and every array
compared byte for byte: on the playground (obstacles, feet by them, targets
cut off) and on a scene of a climber and walkers (only the walkers' legs are
grounded, the climber's rows left alone).
"""

from __future__ import annotations

import copy
import dataclasses

import numpy as np
from helpers import level, spider

from arakne.game.level import load_level
from arakne.systems import grounding
from arakne.systems.walker_ground import NEEDS_SEARCH


def _arrays(crowd) -> dict:
    return {f.name: getattr(crowd, f.name) for f in dataclasses.fields(crowd)
            if isinstance(getattr(crowd, f.name), np.ndarray)}


def _compare_every_frame(monkeypatch, sim, frames):
    """Run ``sim`` with each frame's grounding also done both ways on copies; the statuses and modes seen."""
    fused, unfused, seen = grounding.ground_walkers, grounding.ground_walkers_unfused, []
    status_of = grounding.ground_walker_legs

    def spy(*args):
        got = status_of(*args)
        seen.append((got[0], bool(args[2])))
        return got

    def both(crowd, terrain, obstacles, dt=None):
        a, b = copy.deepcopy(crowd), copy.deepcopy(crowd)
        fused(a, terrain, obstacles, dt)
        unfused(b, terrain, obstacles, dt)
        for name, x in _arrays(a).items():
            y = getattr(b, name)
            assert x.shape == y.shape and x.tobytes() == y.tobytes(), f"{name} differs (frame {len(seen)})"
        fused(crowd, terrain, obstacles, dt)

    monkeypatch.setattr(grounding, "ground_walker_legs", spy)
    monkeypatch.setattr(grounding, "ground_walkers", both)
    for _ in range(frames):
        sim.step()
    return seen


def test_the_fused_stage_is_the_chain_on_the_playground(make_sim, monkeypatch):
    sim = make_sim(load_level("playground"))
    seen = _compare_every_frame(monkeypatch, sim, 125)
    statuses = {s for s, _ in seen}
    assert statuses == {0, NEEDS_SEARCH}  # both ends: done in the kernel, and the searches between its halves


def test_the_fused_stage_leaves_the_climbers_legs(make_sim, monkeypatch):
    data = level(spider((0, -4), (0, 3.2), mover={"climb": True}), spider((3, -4), (3, 6)),
                 spider((-3, -4), (-2, 6)), size=40,
                 obstacles=[{"shape": "box", "center": [0, 1.5, 3], "size": [4, 3, 3]},
                            {"shape": "box", "center": [3.2, 0.15, 0], "size": [0.6, 0.3, 0.6]}])
    sim = make_sim(data)
    seen = _compare_every_frame(monkeypatch, sim, 90)
    assert seen and not any(every for _, every in seen)  # a climber among them: the walkers' rows only


def test_the_room_over_a_foothold_is_no_room():
    """The kernel's room test (``walker_ground._room_rows``) flags exactly the footholds ``no_room`` finds."""
    from arakne.components import Obstacles, Terrain
    from arakne.systems.foot_targets import foot_room, no_room
    from arakne.systems.footing import NEAR_SOLID, NEEDS_FIX
    from arakne.systems.ground_service import FLOOR, ground
    from arakne.systems.ik import LIFT
    from arakne.systems.terrain_gen import heightfield
    from arakne.systems.walker_ground import _room_rows

    rng = np.random.default_rng(3)
    terrain = Terrain(heights=heightfield("noise", 12.0, 25, 1, None), size=12.0)
    g0 = ground(terrain, None)
    xz = rng.uniform(-4, 4, (12, 2))
    bottom = g0.height(xz[:, 0], xz[:, 1]) + rng.uniform(0.0, 0.25, 12)  # slabs low over the ground
    boxes = np.column_stack([xz[:, 0], bottom + 0.15, xz[:, 1], np.full((12, 3), [0.4, 0.15, 0.4]),
                             rng.uniform(0, 3, 12)])
    obstacles = Obstacles(boxes=boxes, spheres=np.column_stack([rng.uniform(-4, 4, (4, 3)), np.full(4, 0.4)]))
    g = ground(terrain, obstacles)
    centres = np.concatenate([boxes[:, :3], obstacles.spheres[:, :3]])
    points = (centres[rng.integers(0, len(centres), 2000)] + rng.uniform(-0.7, 0.7, (2000, 3)))
    points[:, 1] = g.height(points[:, 0], points[:, 2]) + rng.uniform(-0.01, 0.05, 2000)  # footholds
    flags = np.where(rng.random(2000) < 0.9, NEAR_SOLID, 0).astype(np.int8)
    want = no_room(points, terrain, obstacles) & (flags == NEAR_SOLID)
    p = g.packed
    _room_rows(0, len(points), points, flags, g.heights, g.size, p.data, p.grid, p.start, p.items, FLOOR, LIFT,
               foot_room())
    got = (flags & NEEDS_FIX) != 0
    assert 50 < want.sum() < 1900  # both answers, many times
    assert np.array_equal(got, want)


def _search_both_ways(monkeypatch, sim, frames, build=None):
    """Run ``sim``; each frame that needs the searches also does them in numpy steps on copies, compared.

    ``build``: "serial" or "parallel" forces that build of the compiled searches.  Returns how many rows
    were flagged cut off and past a drop, and how many footholds the searches moved.
    """
    from arakne.systems import walker_ground
    from arakne.systems.foot_targets import search_targets
    from arakne.systems.footing import NEEDS_FIX, PAST_DROP

    real = grounding.search_walker_legs
    counts = {"fix": 0, "drop": 0, "moved": 0, "frames": 0}
    if build is not None:
        twin = walker_ground._search_finish
        monkeypatch.setattr(twin, "pick", lambda items: getattr(twin, build))

    def both(crowd, legs, every, g, found, grounding_params, ledges, lift, room):
        points, hit, origins, roots, flags = found
        ref = copy.deepcopy(crowd)
        p2, h2 = points.copy(), hit.copy()
        search_targets(ref, legs, g.terrain, g.obstacles, p2, h2, origins, roots, flags)
        walker_ground.finish_walker_legs(ref, legs, every, g, h2, p2, grounding_params.on_surface,
                                         grounding_params.foot_recast)
        before = points.copy()
        real(crowd, legs, every, g, found, grounding_params, ledges, lift, room)
        assert points.tobytes() == p2.tobytes() and hit.tobytes() == h2.tobytes()
        for name, x in _arrays(crowd).items():
            assert x.tobytes() == getattr(ref, name).tobytes(), f"{name} differs (frame {counts['frames']})"
        counts["frames"] += 1
        counts["fix"] += int(np.count_nonzero(flags & NEEDS_FIX))
        counts["drop"] += int(np.count_nonzero(flags & PAST_DROP))
        counts["moved"] += int(np.count_nonzero(np.any(points != before, axis=1)))

    monkeypatch.setattr(grounding, "search_walker_legs", both)
    for _ in range(frames):
        sim.step()
    return counts


def test_the_compiled_searches_are_the_numpy_searches_on_the_playground(make_sim, monkeypatch):
    """``walker_ground.search_walker_legs`` gives the bits of ``foot_targets.search_targets`` + the feet's finish."""
    sim = make_sim(load_level("playground"))
    counts = _search_both_ways(monkeypatch, sim, 200)

    assert counts["frames"] > 10 and counts["fix"] > 10 and counts["moved"] > 10  # (no drop there)


def test_the_compiled_searches_by_a_drop_and_a_wall_both_builds(make_sim, monkeypatch):
    """Walkers along a high top's edge and into a wall: cut-off footholds and drops, each build of the kernel."""
    boxes = [{"shape": "box", "center": [0, 1.0, 0], "size": [3, 2.0, 3]},  # a top 2 m high: a drop
             {"shape": "box", "center": [3, 1.0, 2], "size": [0.4, 2.0, 6]},  # a wall,
             {"shape": "box", "center": [-3, 0.1, 1], "size": [0.6, 0.2, 0.6]}]
    for build in ("serial", "parallel"):
        data = level(spider((0, 0), (0, 8), mover={"navigate": False}), spider((1.5, -2), (4, 2)),
                     spider((-3, -3), (-3, 5)), spider((-1, 0.5), (-6, 0.5), mover={"navigate": False}), size=20,
                     obstacles=boxes)
        sim = make_sim(data)
        with monkeypatch.context() as m:
            counts = _search_both_ways(m, sim, 160, build)

        assert counts["frames"] > 5 and counts["fix"] > 0 and counts["drop"] > 0 and counts["moved"] > 0, counts


def test_the_compiled_searches_on_made_up_footholds(make_sim, monkeypatch):
    """Every row flagged, footholds lowered past drops, last targets moved out of reach: both builds, the numpy bits.

    Among posts (a foot on a top beside its body), the searches' rarest branches: the straight-down try,
    a foot kept on a top, the last target out of reach and the pull nearer the body still.
    """
    from arakne.levels.generated import posts_level
    from arakne.systems import walker_ground
    from arakne.systems.foot_targets import foot_room, search_targets
    from arakne.systems.footing import NEEDS_FIX, PAST_DROP
    from arakne.systems.ground_service import ground
    from arakne.systems.ik import LIFT
    from arakne.systems.params import GROUNDING, LEDGES

    sim = make_sim(posts_level(9, 120, 1))
    for _ in range(40):
        sim.step()
    c = sim.crowd
    g = ground(sim.terrain, sim.obstacles)
    rows = np.arange(c.n_legs, dtype=np.int64)
    rng = np.random.default_rng(5)
    _, points, hit, origins, roots, flags = walker_ground.ground_walker_legs(
        c, rows, True, g, 1 / 60, GROUNDING.lead_steps, GROUNDING.max_lead_turn, GROUNDING.target_clear,
        LEDGES.drop_slack, GROUNDING.on_surface, GROUNDING.foot_recast, LIFT, foot_room())
    points, hit, origins, roots, flags = (a.copy() for a in (points, hit, origins, roots, flags))
    flags |= np.where(rng.random(len(rows)) < 0.5, NEEDS_FIX, 0).astype(np.int8)
    flags |= np.where(rng.random(len(rows)) < 0.5, PAST_DROP, 0).astype(np.int8)
    points[:, 1] -= np.where(rng.random(len(rows)) < 0.6, rng.uniform(0.5, 2.5, len(rows)), 0.0)
    c.target_pos[:] += np.where(rng.random((len(rows), 1)) < 0.4, rng.uniform(-2, 2, (len(rows), 3)), 0.0)
    high = rng.random(len(rows)) < 0.3  # feet high over any ground: no pull in finds a foothold within a step
    c.handle[high, 1] += 3.0
    c.step_from[high, 1] += 3.0
    want = copy.deepcopy(c)
    p2, h2 = points.copy(), hit.copy()
    search_targets(want, rows, sim.terrain, sim.obstacles, p2, h2, origins, roots, flags)
    walker_ground.finish_walker_legs(want, rows, True, g, h2, p2, GROUNDING.on_surface, GROUNDING.foot_recast)
    assert np.any(np.all(p2 == want.target_pos[rows], axis=1) & (points[:, 1] < p2[:, 1]))  # last targets kept
    twin = walker_ground._search_finish
    for build in (twin.serial, twin.parallel):
        got = copy.deepcopy(c)
        p, h = points.copy(), hit.copy()
        args = (got, rows, True, g, (p, h, origins, roots, flags), GROUNDING, LEDGES, LIFT, foot_room())
        with monkeypatch.context() as m:
            m.setattr(twin, "pick", lambda items, b=build: b)
            walker_ground.search_walker_legs(*args)
        assert p.tobytes() == p2.tobytes() and h.tobytes() == h2.tobytes()
        for name, x in _arrays(got).items():
            assert x.tobytes() == getattr(want, name).tobytes(), name
