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
