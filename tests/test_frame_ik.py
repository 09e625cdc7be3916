"""The IK clearance pass: chains that hit a solid find another pose, still exact."""

import numpy as np
import pytest

from arakne.systems.params import IK
from arakne.components import Obstacles, Terrain
from arakne.systems import ik
from arakne.systems.fabrik import chain_lengths_error
from arakne.systems.solids import segment_penetration
from arakne.systems.tolerances import BONE_LENGTH_RTOL


def standing(make_sim, pairs=4):
    sim = make_sim({"format": 1, "terrain": {"kind": "plane", "size": 30},
                    "spiders": [{"position": [0, 0], "heading": 0, "legs": {"pairs": pairs}}]})
    return sim, sim.crowd


def box_on(points, half=0.12):
    """A small box around each point (one obstacle per point)."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    rows = np.concatenate([p, np.full((len(p), 3), half), np.zeros((len(p), 1))], axis=1)
    return Obstacles(boxes=rows)


def depth(c, joints, terrain, obstacles):
    return ik.chain_penetration(c, joints, np.arange(c.n_legs), terrain, obstacles)


@pytest.mark.slow
def test_chain_penetration_is_the_deepest_bone(make_sim):
    sim, c = standing(make_sim)
    ground = Terrain(dirty=False)
    knee = c.joints[0, 1].copy()
    ob = box_on([knee])
    d = depth(c, c.joints, ground, ob)
    bones = segment_penetration(c.joints[0, :-1], c.joints[0, 1:], ground.heights, ground.size, ob)
    assert bones.max() > 0.1  # the knee is at the box centre: 12 cm deep
    assert bones.max() - IK.surface_lift <= d[0] <= bones.max()  # measured a millimetre higher
    assert (d[1:] == 0.0).all()


def test_a_knee_in_a_box_bends_another_way_and_keeps_the_foot(make_sim):
    sim, c = standing(make_sim)
    ground = Terrain(dirty=False)
    ob = box_on([c.joints[0, 1], c.joints[3, 2]])  # leg 0's first knee, leg 3's second
    last = c.joints.copy()
    ik.solve_legs(c)  # without the ground: the plain pose
    plain, default_pole = c.joints.copy(), c.pole.copy()
    before = depth(c, plain, ground, ob)
    assert before[0] > 0.05 and before[3] > 0.05
    c.joints[:] = last  # the same last frame (the warm start's)
    ik.solve_legs(c, ground, ob)
    after = depth(c, c.joints, ground, ob)
    assert after.max() <= IK.clearance + 1e-9
    assert chain_lengths_error(c.joints, c.lengths).max() <= BONE_LENGTH_RTOL
    tips = c.joints[np.arange(c.n_legs), c.nbones]
    assert np.linalg.norm(tips - c.handle, axis=1).max() <= c.tolerance.max()
    assert np.array_equal(c.joints[[1, 2, 4, 5, 6, 7]], plain[[1, 2, 4, 5, 6, 7]])  # others untouched
    assert not np.allclose(c.pole[0], default_pole[0])  # the pole in use is the alternative's
    assert np.array_equal(c.pole[1], default_pole[1])


def test_alternatives_are_the_named_poses(make_sim):
    sim, c = standing(make_sim)
    rows = np.array([0, 1])
    roots = c.joints[rows, 0]
    alt = ik.alternative_poles(c, rows, roots)
    assert alt.shape == (7 + 8 + IK.ring - 2, 2, 3)
    assert (alt[0, :, 1] > c.pole[rows, 1]).all()  # knee higher
    assert alt[1, 0, 0] > c.pole[0, 0] and alt[1, 1, 0] < c.pole[1, 0]  # further out on each side
    # the knee the other way: the mirror image through the root -> foot line
    u = c.handle[rows] - roots
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    for k, pole in enumerate([c.pole[rows]] + list(alt[:7])):  # each pole and its mirror
        mid = 0.5 * (alt[7 + k] + pole)
        off = (mid - roots) - np.sum((mid - roots) * u, axis=1, keepdims=True) * u
        assert np.abs(off).max() < 1e-9
    # the ring: the plain pole turned round the root -> foot line (same distance from it)
    def dist(p):
        return np.linalg.norm((p - roots) - np.sum((p - roots) * u, axis=1, keepdims=True) * u, axis=1)
    for pole in alt[15:]:
        np.testing.assert_allclose(dist(pole), dist(c.pole[rows]), rtol=1e-9)


def test_nothing_to_clear_costs_no_resolve(make_sim, monkeypatch):
    sim, c = standing(make_sim)
    calls = []
    real = ik.solve_rows
    monkeypatch.setattr(ik, "solve_rows", lambda *a: calls.append(len(a[1])) or real(*a))
    monkeypatch.setattr(ik, "alternative_poles", lambda *a: calls.append("alternatives"))
    ik.solve_legs(c, Terrain(dirty=False), Obstacles())
    assert calls == []  # the stage's one fused call solved every leg (systems/leg_solve.py)
    ik.solve_legs_steps(c, Terrain(dirty=False), Obstacles())
    assert calls == [c.n_legs]  # in numpy steps: one solve for every leg, no alternatives
