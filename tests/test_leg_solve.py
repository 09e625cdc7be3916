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


def _finish_both_ways(monkeypatch, sim, frames):
    """Run ``sim``; each frame the fused call leaves, its compiled finish is also done in numpy steps on a copy.

    Returns the answers seen and the legs whose pose the clearance pass changed.
    """
    from types import SimpleNamespace

    real = ik.finish_legs
    seen = {"answers": [], "cleared": 0}

    def both(legs, work, g, stragglers, *rest):
        c = sim.crowd
        ref = copy.deepcopy(c)
        answer = leg_solve.STRAGGLERS if stragglers else leg_solve.IN_SOLID
        f = SimpleNamespace(work=tuple(a.copy() for a in work), every=np.arange(c.n_legs))
        ik.finish_legs_steps(ref, f, answer, sim.terrain, sim.obstacles)
        before = c.pole.copy()
        got = real(legs, work, g, stragglers, *rest)
        assert got == leg_solve.DONE
        for name in ("joints", "pole"):
            assert getattr(c, name).tobytes() == getattr(ref, name).tobytes(), (name, len(seen["answers"]))
        seen["answers"].append(answer)
        seen["cleared"] += int(np.count_nonzero(np.any(c.pole != before, axis=1)))
        return got

    monkeypatch.setattr(ik, "finish_legs", both)
    for _ in range(frames):
        sim.step()
    return seen


def test_the_compiled_finish_is_the_numpy_finish_on_the_playground(make_sim, monkeypatch):
    """``leg_solve.finish_legs`` gives the bits of ``ik.finish_legs_steps`` (stragglers, legs in solids)."""
    from arakne.game.level import load_level

    sim = make_sim(load_level("playground"))
    seen = _finish_both_ways(monkeypatch, sim, 670)  # (stragglers from frame 470 on, legs in solids from 358)
    answers = seen["answers"]
    assert answers.count(leg_solve.IN_SOLID) > 50 and leg_solve.STRAGGLERS in answers and seen["cleared"] > 20


def two_bone_standing(make_sim, segments=(1.4, 0.7)):
    return make_sim(level(spider((0, 0), heading=0, legs={"pairs": 3, "segments": list(segments)}))).crowd


def test_two_bone_legs_in_a_box_and_in_their_fold_are_cleared_as_the_steps_clear_them(make_sim, monkeypatch):
    """Two-bone candidates solved exactly on their pole's side, and a foot inside the fold (nearer the root
    than the bones' difference) opened: the compiled finish is the steps' finish."""
    c = two_bone_standing(make_sim)
    assert (c.nbones == 2).all()
    root = c.joints[2, 0]
    c.handle[2] = root + [0.1, -0.2, 0.1]  # inside the fold (0.7 m): the chain cannot reach it
    ob = box_on([c.joints[0, 1], c.joints[3, 1], c.handle[2]])
    got = answers(monkeypatch)
    same_as_steps(c, Terrain(dirty=False), ob)
    assert got == [leg_solve.STRAGGLERS]  # (the folded leg misses its handle: retried, then cleared)


@pytest.mark.parametrize("ground", [False, True])
def test_a_two_bone_handle_out_of_reach_is_solved_exactly_as_the_steps_do(make_sim, monkeypatch, ground):
    c = two_bone_standing(make_sim)
    c.handle[1] = c.joints[1, 0] + [0.0, -1.5 * c.reach[1], 0.2]  # out of reach
    c.handle[4] = c.joints[4, 0] + [0.02, -0.72, 0.0]  # folded tight
    got = answers(monkeypatch)
    terrain, ob = (Terrain(dirty=False), box_on([c.joints[3, 1]])) if ground else (None, None)
    same_as_steps(c, terrain, ob)
    assert got == [leg_solve.STRAGGLERS]


def test_a_straggler_from_a_pose_not_finite_raises_as_the_steps_do(make_sim):
    c = standing(make_sim)
    c.handle[1] = c.joints[1, 0] + [0.0, -1.5 * c.reach[1], 0.2]  # a straggler, retried from last frame's pose
    c.joints[1, 2, 0] = np.nan
    with pytest.raises(ValueError, match="finite"):
        ik.solve_legs(c)


@pytest.mark.parametrize("build", ["serial", "parallel"])
def test_each_build_of_the_finish_is_the_steps(make_sim, monkeypatch, build):
    """Stragglers and legs in solids (two-bone, one in its fold) through the serial and the parallel build."""
    twin = leg_solve._finish
    monkeypatch.setattr(twin, "pick", lambda items: getattr(twin, build))
    c = two_bone_standing(make_sim)
    c.handle[1] = c.joints[1, 0] + [0.0, -1.5 * c.reach[1], 0.2]
    c.handle[2] = c.joints[2, 0] + [0.1, -0.2, 0.1]
    ob = box_on([c.joints[0, 1], c.joints[3, 1], c.handle[2], c.joints[5, 1]])
    got = answers(monkeypatch)
    same_as_steps(c, Terrain(dirty=False), ob)
    assert got == [leg_solve.STRAGGLERS]


@pytest.mark.parametrize("pairs", [3, 4])
def test_handles_near_full_stretch_take_every_extra_round_as_the_steps_do(make_sim, monkeypatch, pairs):
    """FABRIK crawls near full stretch: the retries from last frame's pose and the extra rounds, to the bit."""
    c = two_bone_standing(make_sim) if pairs == 3 else standing(make_sim)
    full = c.lengths.sum(axis=1)
    down = np.array([0.3, -1.0, 0.2]) / np.linalg.norm([0.3, -1.0, 0.2])
    for leg, share in zip(range(c.n_legs), (0.99, 0.999, 0.9995, 0.9999, 0.99999, 0.995, 0.9998, 0.9993)):
        c.handle[leg] = c.joints[leg, 0] + down * share * full[leg]
    got = answers(monkeypatch)
    same_as_steps(c, Terrain(dirty=False), box_on([c.joints[1, 1]]))
    assert got == [leg_solve.STRAGGLERS]


@pytest.mark.parametrize("segments", [[1.4], [0.5, 0.4, 0.3, 0.2]])
def test_one_and_four_bone_legs_are_finished_as_the_steps_finish_them(make_sim, monkeypatch, segments):
    c = make_sim(level(spider((0, 0), legs={"pairs": 2, "segments": segments, "handle_distance": 0.5,
                                           "step_gap": 0.2}))).crowd
    ob = box_on([c.joints[0, 0] + [0.2, -0.2, 0.0], c.joints[1, 1]])
    c.handle[2] = c.joints[2, 0] + [0.0, -2.0, 0.0]  # out of reach
    got = answers(monkeypatch)
    same_as_steps(c, Terrain(dirty=False), ob)
    assert got == [leg_solve.STRAGGLERS] and (c.nbones == len(segments)).all()
