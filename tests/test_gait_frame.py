"""The gait stage's fused call (systems/gait_frame.py) gives the bits of its kernels called one by one."""

from __future__ import annotations

import copy
import dataclasses

import numpy as np
from helpers import box, level, spider

from arakne.systems import gait


def _copy(crowd):
    """The crowd with every array its own copy."""
    c = copy.copy(crowd)
    for f in dataclasses.fields(crowd):
        v = getattr(crowd, f.name)
        if isinstance(v, np.ndarray):
            setattr(c, f.name, v.copy())
    return c


def _same(a, b) -> list[str]:
    """The array fields of two crowds that differ in a bit (shape, dtype or value)."""
    bad = []
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray) and (x.dtype != y.dtype or x.shape != y.shape or x.tobytes() != y.tobytes()):
            bad.append(f.name)
    return bad


class _Compare:
    """Wraps ``gait.step_legs``: each frame the fused call on the crowd, the kernels one by one on a copy."""

    def __init__(self, monkeypatch):
        self.frames = self.pushed = self.galloping = self.off_beat_starts = 0
        self.fused = gait.step_legs
        self.push = gait.push_out_of_solids
        monkeypatch.setattr(gait, "step_legs", self)
        monkeypatch.setattr(gait, "push_out_of_solids", self._push)

    def _push(self, *args, **kw):
        self.pushed += 1
        return self.push(*args, **kw)

    def __call__(self, crowd, dt, terrain=None, obstacles=None, choose=gait.default_choice, gallop=None):
        ref = _copy(crowd)
        want = gait.step_legs_each(ref, dt, terrain, obstacles, choose, True if gallop is None else gallop)
        pushed = self.pushed
        got = self.fused(crowd, dt, terrain, obstacles, choose, gallop)
        self.pushed = pushed + (self.pushed > pushed)  # frames with a foot pushed out by the fused call
        assert got.tobytes() == want.tobytes(), f"frame {self.frames}: the starts differ"
        assert _same(crowd, ref) == [], f"frame {self.frames}"
        self.frames += 1
        self.galloping += bool((crowd.gait == 1).any())
        self.off_beat_starts += bool((got & ~crowd.rhythm[crowd.spider]).any())
        return got


def test_the_fused_gait_gives_the_kernels_bits_among_posts(monkeypatch, make_sim):
    """A gallop, a wave, a spider off the rhythm and a walker, over low steps and among posts."""
    steps = [box([0.0, 0.075, z], [12.0, 0.15, 0.8]) for z in (-5.0, -1.0, 3.0)]
    posts = [{"shape": "cylinder", "center": [x, 0.3, 7.0], "radius": 0.2, "height": 0.6} for x in (-2.0, 0.0, 2.0)]
    sim = make_sim(level(
        spider((-3.0, -10.0), (-3.0, 12.0), mover={"move_speed": 6.0}),
        spider((-1.0, -10.0), (-1.0, 12.0), gait={"order": "wave"}),
        spider((1.0, -10.0), (1.0, 12.0), gait={"rhythm": False}),
        spider((3.0, -10.0), (3.0, 12.0), legs={"pairs": 3}),
        size=40, obstacles=steps + posts))
    check = _Compare(monkeypatch)
    for _ in range(240):
        sim.step(1 / 60)
    assert check.frames == 240
    # the branches the fusion must get right were all taken
    assert check.pushed > 0 and check.galloping > 0 and check.off_beat_starts > 0


def test_the_fused_gait_leaves_a_big_swing_check_to_its_parallel_build(make_sim):
    from arakne.levels.generated import crowd_level
    from arakne.systems.parallel import ROW, parallel_for

    sim = make_sim(crowd_level(256, "plane"))
    sim.step(1 / 60)
    crowd = sim.crowd
    crowd.stepping[:] = True  # every foot in the air: the ground check runs on 2 048 feet
    assert parallel_for(crowd.n_legs, ROW)
    ref = _copy(crowd)
    terrain, obstacles = sim.terrain, sim.obstacles
    got = gait.step_legs(crowd, 1 / 60, terrain, obstacles)
    want = gait.step_legs_each(ref, 1 / 60, terrain, obstacles)
    assert got.tobytes() == want.tobytes()
    assert _same(crowd, ref) == []


def test_the_fused_gait_keeps_a_gallops_pair_together(make_sim):
    """A galloping pair in the air, one foot's target moved far: both still take the larger step."""
    sim = make_sim(level(spider((0.0, -15.0), (0.0, 15.0), mover={"move_speed": 6.0}), size=40))
    crowd = sim.crowd
    for _ in range(300):
        sim.step(1 / 60)
        up = np.flatnonzero(crowd.stepping & (crowd.step_t > 0.0))
        if crowd.gait[0] == 1 and up.size and crowd.stepping[crowd.opp[up[0]]]:
            break
    else:
        raise AssertionError("no galloping pair in the air")
    r = up[0]
    o = crowd.opp[r]
    assert crowd.step_t[r] == crowd.step_t[o]
    crowd.target_pos[r, 0] += 3.0  # far off (past lag_extreme step gaps): its step alone would be the larger
    ref = _copy(crowd)
    got = gait.step_legs(crowd, 1 / 60, sim.terrain, sim.obstacles)
    want = gait.step_legs_each(ref, 1 / 60, sim.terrain, sim.obstacles)
    assert got.tobytes() == want.tobytes() and _same(crowd, ref) == []
    assert crowd.step_t[r] == crowd.step_t[o]  # the pair together (the gallop's rule of the swing)
