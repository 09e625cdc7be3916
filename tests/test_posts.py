"""Among thin posts, many side by side: no foot stays behind on a post's top, none is inside a post (the frame rules).

The level is the bench's forest (``arakne.levels.generated.posts_level``): 9 spiders on a
plane among 120 posts 1.2 m high and 0.25 m thick, so posts often touch or
overlap; the default max_step_height (1 m) lets feet land on their tops.
"""

import numpy as np
import pytest

import judge
from helpers import run_records
from arakne.levels.generated import posts_level
from arakne.components import Obstacles
from arakne.systems.gait import push_out_of_solids
from arakne.systems.ledges import keep_targets_on_top
from arakne.systems.solids import signed_distance

PLANE = np.zeros((2, 2))


class Ground:
    def __init__(self, size=20.0):
        self.heights, self.size = PLANE, size


def cylinders(*rows):
    ob = Obstacles()
    ob.cylinders = np.array(rows, dtype=np.float64).reshape(-1, 5)  # x, y, z, radius, half height
    return ob


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 4, 5])
def test_in_a_forest_of_posts_no_foot_is_inside_or_left_behind(make_sim, seed):
    """Seed 1 had a foot stay on a post's top while its body walked 0.75 m away (the ground round the top
    counted as a drop); seeds 4 and 5 had swinging feet 5-20 cm inside two posts side by side, or pushed
    into the seam under one; seed 5 also spawned a foot under a post."""
    sim = make_sim(posts_level(9, 120, seed))
    recs = run_records(sim, 300)
    lengths = list(sim.specs[0].legs.segments)
    for s in range(9):
        a = judge.arrays(recs, s)
        assert judge.feet_not_in_ground(a, sim.terrain, sim.obstacles) == [], (s, seed)
        if seed == 1:  # the foot left on a post's top (0.75 m out of reach); 10 cm is a foot left behind.
            # (Seed 5 spawns a spider astride a post cluster: its body rolls 30 degrees over the
            # tops and some footholds on the ground below are out of any leg's reach.)
            assert judge.planted_feet_in_reach(a, lengths, tol=0.1) == [], (s, seed)
    for s in range(9):  # as spawned: no foot in the seam under a post, so no bone through one
        a = judge.arrays(recs[:1], s)
        assert judge.bones_in_solids(a, sim.terrain, sim.obstacles) == [], ("spawned", s, seed)


def test_a_foot_on_a_top_beside_the_body_may_step_down_to_the_bodys_ground(make_sim):
    """The drop rule is the body's: a foot that stepped onto a post by a body on the ground is not held up there."""
    sim = make_sim({"format": 1, "terrain": {"kind": "plane", "size": 20},
                    "obstacles": [{"shape": "cylinder", "center": [1.6, 0.6, 0.0], "radius": 0.25, "height": 1.2},
                                  {"shape": "box", "center": [-5.0, 0.6, 0.0], "size": [3.0, 1.2, 3.0]}],
                    "spiders": [{"position": [0, 0]}, {"position": [-5, 0]}]})
    c = sim.crowd
    on_post, on_box = np.flatnonzero(c.spider == 0)[0], np.flatnonzero(c.spider == 1)[0]
    c.handle[on_post] = [1.6, 1.2, 0.0]  # a foot on the post's top; its body on the ground
    c.handle[on_box, 1] = 1.2  # and one on the box the other body stands on
    rows = np.array([on_post, on_box])
    points = np.array([[2.2, 0.0, -0.4], [-6.9, 0.0, -0.4]])  # both targets on the ground, 1.2 m down
    origins = points + [0.0, 1.2, 0.0]
    hit = np.ones(2, bool)
    before = c.target_pos[rows].copy()
    keep_targets_on_top(c, points, hit, origins, sim.terrain, sim.obstacles, rows=rows)
    assert np.array_equal(points[0], [2.2, 0.0, -0.4])  # steps down: the body is not on that top
    assert points[1, 1] == pytest.approx(1.2) or np.array_equal(points[1], before[1])  # kept on the box


def test_a_foot_in_two_overlapping_posts_leaves_both():
    ob = cylinders([0.0, 0.6, 0.0, 0.25, 0.6], [0.3, 0.6, 0.1, 0.25, 0.6])
    g = Ground()
    p = np.array([[0.15, 0.3, 0.05], [0.05, 0.3, 0.0], [0.28, 0.5, 0.1]])
    assert (signed_distance(p, g.heights, g.size, ob) < -0.05).all()
    push_out_of_solids(p, np.arange(3), g, ob, 1e-3)
    d = signed_distance(p, g.heights, g.size, ob)
    assert (d >= 1e-3 - 1e-9).all() and (d < 0.01).all()  # out, and on the surface (not flung away)
    assert np.allclose(p[:, 1], [0.3, 0.3, 0.5])  # sideways


def test_a_foot_low_in_a_post_leaves_it_sideways_not_into_the_seam_under_it():
    """The nearest face of a post standing on the ground is its bottom: out of it the foot would be under the post."""
    ob = cylinders([0.0, 0.6, 0.0, 0.25, 0.6])
    g = Ground()
    p = np.array([[0.05, 0.02, 0.0]])
    toward = np.array([[1.0, 0.0, 0.0]])
    push_out_of_solids(p, np.arange(1), g, ob, 1e-3, toward=toward)
    assert p[0, 1] == pytest.approx(0.02)
    assert np.hypot(p[0, 0], p[0, 2]) == pytest.approx(0.251, abs=0.002)
    assert p[0, 0] > 0.2  # out on the side the foot is going
