"""Climbing spiders (mover.climb): walls, edges, corners and undersides, on every shape."""

import numpy as np
import pytest

import judge
from helpers import ctx, level, run_records, spider
from arakne.components import Obstacles
from arakne.systems.surface import body_clearance, box_surface_samples, face_heading, footholds

FLAT = np.zeros((2, 2))


class Ground:
    def __init__(self, obstacles, heights=FLAT, size=30.0):
        self.heights, self.size, self.obstacles = heights, size, obstacles


def block_obstacles():
    from arakne.game.world import obstacles_from_specs
    from arakne.game.level import parse_level

    lv = parse_level({"format": 1, "terrain": {"kind": "plane", "size": 30},
                      "obstacles": [{"shape": "box", "center": [0, 1.5, 3], "size": [4, 3, 3]}]})
    return obstacles_from_specs(lv.obstacles)


def climber(target, pos=(0, -4)):
    return spider(pos, target, mover={"climb": True})


# -- kernels ----------------------------------------------------------------------------------

def _one(root, rest, up, inward, across=1.5):
    g = Ground(block_obstacles())
    p, n, hit = footholds(np.array([root], float), np.array([rest], float), np.array([up], float),
                          np.array([inward], float), np.array([0.6]), np.array([1.0]), np.array([across]),
                          g, g.obstacles)
    return p[0], n[0], hit[0]


def test_corner_ray_puts_a_foot_on_the_wall_ahead():
    # on the floor facing the block's wall (z = 1.5): the rest point lies inside the wall
    p, n, hit = _one(root=[0, 0.6, 0.9], rest=[0, 0, 2.2], up=[0, 1, 0], inward=[0, 0, -1])
    assert hit and p[2] == pytest.approx(1.5) and 0.0 < p[1] < 3.0
    assert n == pytest.approx([0, 0, -1])


def test_down_ray_finds_the_wall_under_a_climbing_spider():
    # on the wall (up = -z), rest point on the wall plane
    p, n, hit = _one(root=[0, 1.5, 0.9], rest=[0.8, 2.0, 1.5], up=[0, 0, -1], inward=[-0.6, -0.8, 0])
    assert hit and p == pytest.approx([0.8, 2.0, 1.5]) and n == pytest.approx([0, 0, -1])


def test_bent_ray_wraps_round_the_top_edge():
    # near the top of the wall: the rest point is over the top (y 3.5), the down ray passes over it
    p, n, hit = _one(root=[0, 3.3, 0.9], rest=[0, 3.5, 1.5], up=[0, 0, -1], inward=[0, -1, 0])
    assert hit and p[1] == pytest.approx(3.0) and 1.5 < p[2] < 4.5
    assert n == pytest.approx([0, 1, 0])


def test_a_rest_point_out_past_a_corner_takes_the_nearest_surface_point():
    # on the wall (up = -z) beside its vertical edge x = 2: every ray passes the block by
    p, n, hit = _one(root=[1.6, 1.5, 0.9], rest=[2.5, 2.0, 1.5], up=[0, 0, -1], inward=[0, -1, 0])
    assert hit and p == pytest.approx([2.0, 2.0, 1.5])


def test_face_heading_climbs_a_wall_and_goes_down_the_far_side():
    fwd = np.array([[0, 1.0, 0]])
    up_wall = np.array([[0, 0, -1.0]])  # near face of a wall, target beyond it
    h = face_heading(np.array([[0, 1.0, -0.6]]), up_wall, fwd, np.array([[0, 5.0]]), np.array([False]))
    assert h[0] == pytest.approx([0, 1, 0])
    up_far = np.array([[0, 0, 1.0]])  # far face, target in front of it
    h = face_heading(np.array([[0, 1.0, 0.6]]), up_far, fwd, np.array([[0, 5.0]]), np.array([False]))
    assert h[0] == pytest.approx([0, -1, 0])
    up_ceiling = np.array([[0, -1.0, 0]])  # upside down: keeps forward when asked to
    f = np.array([[0, 0, -1.0]])
    h = face_heading(np.array([[0, 2.0, 0]]), up_ceiling, f, np.array([[0, 5.0]]), np.array([True]))
    assert h[0] == pytest.approx([0, 0, -1])


def test_body_clearance_sees_an_edge_between_coarse_samples():
    g = Ground(block_obstacles())
    coarse, fine = box_surface_samples(0.35, np.array([1.0, 0.3, 1.4])), box_surface_samples(0.1, np.array([1.0, 0.3, 1.4]))
    half = np.array([[0.5, 0.15, 0.7]])
    # body lying flat just over the block top's edge, bottom 5 cm over it: clear
    clr, _ = body_clearance(np.array([[0, 3.2, 1.5]]), np.array([[0, 1.0, 0]]), np.array([[0, 0, 1.0]]),
                            half, coarse, fine, 0.03, g, g.obstacles)
    assert clr[0] == pytest.approx(0.05, abs=1e-6)
    # 2 cm lower its bottom cuts the top face
    clr, n = body_clearance(np.array([[0, 3.13, 1.5]]), np.array([[0, 1.0, 0]]), np.array([[0, 0, 1.0]]),
                            half, coarse, fine, 0.03, g, g.obstacles)
    assert clr[0] < 0 and n[0] == pytest.approx([0, 1, 0])


# -- scenarios --------------------------------------------------------------------------------

@pytest.mark.slow
def test_climbs_onto_a_3m_block_and_arrives_on_top(make_sim):
    sim = make_sim(level(climber((0, 3.2)), obstacles=[{"shape": "box", "center": [0, 1.5, 3], "size": [4, 3, 3]}]))
    recs = run_records(sim, 1100)
    a = judge.arrays(recs)
    assert judge.climb_checks(recs, ctx(sim)) == []
    assert a["up"][:, 1].min() < 0.3  # up turned onto the wall
    assert a["body"][-1, 1] > 3.0 + 0.5  # on top, default height over it
    assert np.hypot(*(a["body"][-1, [0, 2]] - [0, 3.2])) < 0.31
    assert sim.crowd.waypoint[0] == 0 and not a["blocked"].any()


@pytest.mark.slow
@pytest.mark.parametrize("yaw", [0, 30])
def test_goes_over_a_wall_spanning_the_level(make_sim, yaw):
    wall = {"shape": "box", "center": [0, 1.25, 0], "size": [30, 2.5, 0.5], "yaw": yaw}
    sim = make_sim(level(climber((0, 6), (0, -5)), obstacles=[wall]))
    recs = run_records(sim, 800)
    a = judge.arrays(recs)
    assert judge.climb_checks(recs, ctx(sim)) == []
    assert a["up"][:, 1].min() < 0.3
    assert a["body"][:, 1].max() > 2.5 + 0.4  # over the top
    assert a["body"][-1, 2] > 5.0 and a["body"][-1, 1] == pytest.approx(0.6, abs=0.05)  # back on the ground


@pytest.mark.slow
def test_up_a_pillar_under_the_slab_round_its_rim_onto_its_top(make_sim):
    obstacles = [{"shape": "box", "center": [0, 1.25, 0], "size": [1.2, 2.5, 1.2]},
                 {"shape": "box", "center": [0, 2.75, 0], "size": [4, 0.5, 4]}]
    sim = make_sim(level(climber((0, 0.8), (0, -6)), obstacles=obstacles))
    recs = run_records(sim, 1100)
    a = judge.arrays(recs)
    assert judge.climb_checks(recs, ctx(sim)) == []
    assert a["up"][:, 1].min() < -0.5  # upside down under the slab
    assert a["body"][-1, 1] > 3.0 + 0.5
    assert np.hypot(*(a["body"][-1, [0, 2]] - [0, 0.8])) < 0.35


# -- every shape: wall, edge, corner and ceiling transitions ------------------------------------

PILLAR = {"shape": "box", "center": [0, 1.25, 0], "size": [1.2, 2.5, 1.2]}
SHAPES = {
    # name: (obstacles, target, start, frames, lowest up.y wanted, top y the body ends over)
    "box with yaw: corner, wall, edge": (
        [{"shape": "box", "center": [0, 1.5, 3], "size": [4, 3, 3], "yaw": 30}], (0, 3.2), (0, -4), 800, 0.3, 3.0),
    "box turned 45: up its vertical corner edge, onto its top": (
        [{"shape": "box", "center": [0, 1.5, 3], "size": [4, 3, 3], "yaw": 45}], (0, 3.2), (0, -4), 800, 0.3, 3.0),
    "cylinder side: corner, wall, edge onto its top": (
        [{"shape": "cylinder", "center": [0, 1.5, 2.5], "radius": 1.5, "height": 3}], (0, 2.5), (0, -4), 800, 0.3, 3.0),
    "sphere: up its side and down the far side": (
        [{"shape": "sphere", "center": [0, 0.5, 2], "radius": 2.0}], (0, 6), (0, -4), 700, 0.7, None),
    "ramp into a wall: concave corner ramp to wall, edge onto the top": (
        [{"shape": "ramp", "center": [0, 1.5, 1.0], "size": [4, 3.0, 0.8]},
         {"shape": "box", "center": [0, 1.5, 3], "size": [4, 3, 3.2]}], (0, 3.5), (0, -4), 800, 0.3, 3.0),
    "cylinder slab: pillar, underside, rim": (
        [PILLAR, {"shape": "cylinder", "center": [0, 2.75, 0], "radius": 2.2, "height": 0.5}], (0, 0.8), (0, -6),
        1100, -0.5, 3.0),
    "sphere cap on a post: underside of the sphere, round onto its top": (
        [{"shape": "cylinder", "center": [0, 1.0, 0], "radius": 0.6, "height": 2.0},
         {"shape": "sphere", "center": [0, 3.2, 0], "radius": 1.6}], (0, 0.5), (0, -6), 1100, -0.5, 4.5),
}


@pytest.mark.slow
@pytest.mark.parametrize("name", list(SHAPES))
def test_climbs_every_shape(make_sim, name):
    obstacles, target, start, frames, low, top = SHAPES[name]
    sim = make_sim(level(climber(target, start), obstacles=obstacles))
    recs = run_records(sim, frames)
    a = judge.arrays(recs)
    assert judge.climb_checks(recs, ctx(sim)) == []
    assert a["up"][:, 1].min() < low
    assert not a["blocked"].any()
    if top is not None:
        assert a["body"][-1, 1] > top + 0.3
        assert np.hypot(*(a["body"][-1, [0, 2]] - target)) < 0.45
    else:
        assert a["body"][-1, 2] > target[1] - 1.0 and a["body"][-1, 1] == pytest.approx(0.6, abs=0.05)


@pytest.mark.slow
def test_climbs_over_hills(make_sim):
    terrain = {"kind": "noise", "size": 30, "resolution": 96, "seed": 3,
               "noise": {"amplitude": 3.0, "frequency": 0.12}}
    sim = make_sim(level(climber((0, 8), (0, -8)), terrain=terrain))
    recs = run_records(sim, 800)
    a = judge.arrays(recs)
    assert judge.climb_checks(recs, ctx(sim)) == []
    assert np.hypot(*(a["body"][-1, [0, 2]] - [0, 8])) < 0.8


@pytest.mark.slow
@pytest.mark.parametrize("pillar_yaw, slab_yaw", [(20, 20), (0, 20), (35, 35), (45, 45)])
def test_yawed_slab_rim(make_sim, pillar_yaw, slab_yaw):
    # the rim is met at a slant, near the slab's corner: the body rolls round it onto the top
    obstacles = [dict(PILLAR, yaw=pillar_yaw),
                 {"shape": "box", "center": [0, 2.75, 0], "size": [4, 0.5, 4], "yaw": slab_yaw}]
    sim = make_sim(level(climber((0, 0.8), (0, -6)), obstacles=obstacles))
    recs = run_records(sim, 1100)
    a = judge.arrays(recs)
    assert judge.climb_checks(recs, ctx(sim)) == []
    assert a["up"][:, 1].min() < -0.5  # upside down under the slab
    assert not a["blocked"].any()
    assert a["body"][-1, 1] > 3.0 + 0.5  # on top, default height over it
    assert np.hypot(*(a["body"][-1, [0, 2]] - [0, 0.8])) < 0.45
