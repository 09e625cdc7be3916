"""The ik stage's fused call (systems/leg_solve.py) is its numpy steps, bit for bit, on every branch."""

import copy
import dataclasses

import numpy as np
import pytest
from helpers import level, spider

from arakne.components import Obstacles, Terrain
from arakne.systems import ik, leg_solve

BOX = [{"shape": "box", "center": [0.6, 0.2, 0.0], "size": [1.2, 0.4, 1.2], "yaw": 30}]


def box_on(points, half=0.12):
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    return Obstacles(boxes=np.concatenate([p, np.full((len(p), 3), half), np.zeros((len(p), 1))], axis=1))


def standing(make_sim, pairs=4):
    return make_sim(level(spider((0, 0), heading=0, legs={"pairs": pairs}))).crowd


def answers(monkeypatch):
    """The fused call's answers, recorded."""
    got = []
    real = ik.solve_and_clear

    def spy(*a, **k):
        got.append(real(*a, **k))
        return got[-1]

    monkeypatch.setattr(ik, "solve_and_clear", spy)
    return got


def same_as_steps(c, terrain=None, obstacles=None):
    """Solve ``c`` fused and a copy of it in numpy steps: the same joints and poles, to the bit."""
    steps = copy.deepcopy(c)
    ik.solve_legs(c, terrain, obstacles)
    ik.solve_legs_steps(steps, terrain, obstacles)
    for name in ("joints", "pole"):
        assert getattr(c, name).tobytes() == getattr(steps, name).tobytes(), name


@pytest.mark.parametrize("warm", [False, True])
def test_a_clear_frame_is_one_call_and_the_steps_bits(make_sim, monkeypatch, warm):
    monkeypatch.setattr(ik, "IK", dataclasses.replace(ik.IK, warm_start=warm))
    c = standing(make_sim)
    got = answers(monkeypatch)
    c.handle[2] += [0.05, 0.0, -0.04]  # a leg that moved: the others start warm (with the switch on)
    cleared = []
    monkeypatch.setattr(ik, "clear_legs", lambda *a, **k: cleared.append(1))
    monkeypatch.setattr(ik, "solve_rows", lambda *a, **k: cleared.append(2))
    before = c.joints.copy()
    ik.solve_legs(c, Terrain(dirty=False), Obstacles())
    assert got == [leg_solve.DONE] and cleared == []  # no retry, no clearance pass, nothing in Python
    assert not np.array_equal(c.joints, before)
    monkeypatch.undo()
    monkeypatch.setattr(ik, "IK", dataclasses.replace(ik.IK, warm_start=warm))
    c.joints[:] = before
    same_as_steps(c, Terrain(dirty=False), Obstacles())


@pytest.mark.parametrize("warm", [False, True])
def test_a_knee_in_a_box_is_cleared_as_the_steps_clear_it(make_sim, monkeypatch, warm):
    monkeypatch.setattr(ik, "IK", dataclasses.replace(ik.IK, warm_start=warm))
    c = standing(make_sim)
    ob = box_on([c.joints[0, 1], c.joints[3, 2]])
    plain = copy.deepcopy(c)
    ik.solve_legs(plain)  # without the ground: the plain pose
    got = answers(monkeypatch)
    same_as_steps(c, Terrain(dirty=False), ob)
    assert got == [leg_solve.IN_SOLID]
    assert not np.array_equal(c.joints[0], plain.joints[0]) and not np.array_equal(c.pole[0], plain.pole[0])


@pytest.mark.parametrize("ground", [False, True])
def test_a_handle_out_of_reach_takes_the_retries_as_the_steps_do(make_sim, monkeypatch, ground):
    c = standing(make_sim)
    root = c.joints[1, 0]
    c.handle[1] = root + [0.0, -1.5 * c.reach[1], 0.2]  # out of reach: the tip misses
    c.handle[5] += [0.0, -0.01, 0.0]  # another leg moved
    got = answers(monkeypatch)
    terrain, ob = (Terrain(dirty=False), box_on([c.joints[3, 2]])) if ground else (None, None)
    same_as_steps(c, terrain, ob)
    assert got == [leg_solve.STRAGGLERS]


def test_a_walk_past_a_box_is_the_steps_walk(make_sim, monkeypatch):
    """Frame after frame (legs stepping, the warm start on): the fused stage and the steps agree."""
    monkeypatch.setattr(ik, "IK", dataclasses.replace(ik.IK, warm_start=True))
    sim = make_sim(level(spider((0, -6), (3, 5), legs={"pairs": 4}), obstacles=BOX))
    got = answers(monkeypatch)
    real = ik.solve_legs
    checked = []

    def both(c, terrain=None, obstacles=None):
        steps = copy.deepcopy(c)
        real(c, terrain, obstacles)
        ik.solve_legs_steps(steps, terrain, obstacles)
        checked.append(c.joints.tobytes() == steps.joints.tobytes() and c.pole.tobytes() == steps.pole.tobytes())

    monkeypatch.setattr(ik, "solve_legs", both)
    stepping = 0
    for _ in range(120):
        sim.step()
        stepping += int(sim.crowd.stepping.any())
    assert len(checked) >= 120 and all(checked)
    assert stepping > 30 and leg_solve.DONE in got


def test_refused_inputs_raise_as_the_checked_solve_does(make_sim):
    c = standing(make_sim)
    c.handle[3, 1] = np.nan
    with pytest.raises(ValueError, match="finite"):
        ik.solve_legs(c)
    c = standing(make_sim)
    c.nbones[2] = c.lengths.shape[1] + 1
    with pytest.raises(ValueError, match="nbones"):
        ik.solve_legs(c)


def test_a_crowd_of_other_types_takes_the_steps(make_sim, monkeypatch):
    """An array the kernel was not compiled for (here a Fortran-ordered handle) is no new build: the steps."""
    c = standing(make_sim)
    c.handle = np.asfortranarray(c.handle + 0.01)
    got = answers(monkeypatch)
    same_as_steps(c, Terrain(dirty=False), Obstacles())
    assert got == []
    c.handle = np.ascontiguousarray(c.handle)  # the kernel's types again: the cache follows the new array
    same_as_steps(c, Terrain(dirty=False), Obstacles())
    assert got == [leg_solve.DONE]
