"""The IK's warm start (issue 23, ``IK.warm_start``, off by default): legs that barely moved
start from last frame's pose.

Judged from the trace as every walk is: the frame and walk rules hold and two runs give the
same bytes; the poses are the cold walk's but for the knees of planted legs, which drift over
a stance (why it is off: docs/algorithms.md).
"""

import dataclasses
import json

import judge
import numpy as np
import pytest
from helpers import ctx, level, run_records, spider

from arakne.systems import fabrik, ik

BOX = [{"shape": "box", "center": [0.6, 0.2, 0.0], "size": [1.2, 0.4, 1.2], "yaw": 30}]


def walker():
    return level(spider((0, -6), (3, 5), legs={"pairs": 4}), obstacles=BOX)


def turned(joints, nbones, angle):
    """Each chain turned by ``angle`` about its root -> tip line (its root, tip and bones kept)."""
    root = joints[:, :1]
    axis = joints[np.arange(len(joints)), nbones][:, None] - root
    axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
    v = joints - root
    along = np.sum(v * axis, -1, keepdims=True) * axis
    return root + along + np.cos(angle) * (v - along) + np.sin(angle) * np.cross(axis, v)


def switch(monkeypatch, on):
    monkeypatch.setattr(ik, "IK", dataclasses.replace(ik.IK, warm_start=on))


def test_warm_walks_keep_every_rule_and_two_runs_give_the_same_bytes(make_sim, monkeypatch):
    switch(monkeypatch, True)
    runs = []
    for _ in range(2):
        sim = make_sim(walker())
        recs = run_records(sim, 420)
        runs.append(json.dumps(recs).encode())
    assert runs[0] == runs[1]
    assert judge.all_walk_checks(recs, ctx(sim), skip_height=True) == []
    assert judge.frame_checks(recs, default_height=sim.specs[0].body.default_height) == []


def test_planted_legs_start_warm_and_only_their_knees_move(make_sim, monkeypatch):
    """The stage hands last frame's joints to the kernel; the walk is the cold walk's (the same
    steps, the same feet, the same body) but for the knees of planted legs, which drift from the
    history-free pose over a stance and are back on it once the foot lifts."""
    seen = []
    real, real_steps = ik.solve_and_clear, ik.solve_from_pole

    def spy(legs, work, ground, warm, *a, **k):  # the stage's fused call (its joints: last frame's)
        seen.append(warm)
        return real(legs, work, ground, warm, *a, **k)

    def spy_steps(*a, prev=None, **k):  # the numpy steps (a frame the fused call leaves them)
        seen.append(prev is not None)
        return real_steps(*a, prev=prev, **k)

    monkeypatch.setattr(ik, "solve_and_clear", spy)
    monkeypatch.setattr(ik, "solve_from_pole", spy_steps)
    switch(monkeypatch, True)
    warm = run_records(make_sim(walker()), 300)
    assert sum(seen) >= 300  # every frame's solve (the clearance pass's other poses start cold)
    seen.clear()
    switch(monkeypatch, False)
    plain = run_records(make_sim(walker()), 300)
    assert not any(seen)
    a, b = judge.arrays(warm), judge.arrays(plain)
    for key in ("handles", "stepping", "body", "up"):
        assert np.array_equal(a[key], b[key]), key
    diff = np.linalg.norm(a["joints"] - b["joints"], axis=-1)  # (frames, legs, joints)
    assert np.array_equal(diff[:, :, 0], np.zeros_like(diff[:, :, 0]))  # the roots
    assert diff[a["stepping"]].max() == 0.0  # swinging legs start cold
    assert 0.01 < diff.max() < 0.5  # the knees of planted legs drift (what the switch is off for)
    assert diff[:, :, -1].max() < 2e-3  # the feet stay within the tolerance of their handles


def test_the_stage_solves_a_still_leg_to_its_tolerance_and_keeps_its_knee_up(make_sim, monkeypatch):
    """A standing spider: every frame starts warm from the last and stays put (to the tolerance)."""
    switch(monkeypatch, True)
    sim = make_sim(level(spider((0, 0), (0, 0), legs={"pairs": 3})))
    recs = run_records(sim, 90)
    assert judge.pose_checks(recs, max_first_bone_deg=45.0) == []
    c = sim.crowd
    before = c.joints.copy()
    ik.solve_legs(c, sim.terrain, sim.obstacles)
    tips = c.joints[np.arange(c.n_legs), c.nbones]
    assert np.linalg.norm(tips - c.handle, axis=1).max() < c.tolerance.max()
    assert fabrik.chain_lengths_error(c.joints, c.lengths).max() <= 1e-9
    assert np.abs(c.joints - before).max() < 1e-3


def test_the_warm_start_is_off_by_default():
    assert ik.IK.warm_start is False


@pytest.mark.parametrize("on", [True, False])
def test_the_switch_off_is_the_cold_solve_bit_for_bit(make_sim, monkeypatch, on):
    """With ``IK.warm_start`` off the stage is the history-free solve: last frame's joints do not count."""
    switch(monkeypatch, on)
    sim = make_sim(walker())
    run_records(sim, 40)
    c = sim.crowd
    last = c.joints.copy()
    ik.solve_legs(c)
    one = c.joints.copy()
    c.joints[:] = turned(last, c.nbones, 0.2)  # another last frame: the roots, feet and bones kept
    ik.solve_legs(c)
    assert np.array_equal(c.joints, one) == (not on)
