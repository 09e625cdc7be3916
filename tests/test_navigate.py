"""Navigation: the walkable map, the planner, replanning, avoidance, and walks round walls."""

import json

import numpy as np
import pytest

import judge
from helpers import ctx, level, run_records, spider, walk
from arakne.components import Obstacles
from arakne.systems.avoid import avoid_velocities, body_radius, keep_apart
from arakne.systems.navgrid import build_navgrid, step_ok
from arakne.systems.pathplan import plan

HALF = np.array([0.5, 0.15, 0.7])  # the default body
FLAT = np.zeros((2, 2))


def boxes(*rows):
    """Obstacles from [cx, cy, cz, sx, sy, sz] rows (full sizes, yaw 0)."""
    b = np.array([[r[0], r[1], r[2], r[3] / 2, r[4] / 2, r[5] / 2, 0.0] for r in rows]).reshape(-1, 7)
    return Obstacles(boxes=b)


def grid_for(obstacles, size=20.0, default_height=0.6, max_step=1.0, feet=1.8, cell=0.25):
    return build_navgrid(FLAT, size, obstacles, HALF, default_height, max_step, 2.3, feet, cell=cell)


def at(grid, x, z):
    return grid.walkable[grid.cell_of((x, z))]


def wall(x, z, sx, sz, h=3.0):
    return {"shape": "box", "center": [x, h / 2, z], "size": [sx, h, sz]}


def path_length(start, corners):
    pts = np.vstack([start, corners])
    return float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())


# -- the walkable map -----------------------------------------------------------


def test_step_height_limits_where_it_may_walk():
    ground = np.zeros((6, 6))
    ground[:, 3:] = 0.5  # a 0.5 m step between columns 2 and 3
    ok = np.ones((6, 6), bool)
    assert step_ok(ground, ok, 0.6).all()
    low = step_ok(ground, ok, 0.4)
    assert not low[:, 2:4].any() and low[:, :2].all() and low[:, 4:].all()


def test_a_box_it_can_step_onto_is_walkable_one_too_high_is_not():
    g = grid_for(boxes([0, 0.2, 0, 4, 0.4, 4], [6, 0.5, 0, 3, 1.0, 3], [-6, 0.6, 0, 3, 1.2, 3]))
    assert at(g, 0, 0) and g.ground[g.cell_of((0, 0))] == pytest.approx(0.4)  # on top of the low box
    # a 1 m box (over default_height, within max_step_height): the body bumps into it and
    # rises, its feet find the top, as the walker does
    assert at(g, 6, 0) and g.ground[g.cell_of((6, 0))] == pytest.approx(1.0)
    assert not at(g, -6, 0)  # 1.2 m: higher than a step
    # a spider with a shorter step does not climb the 1 m box
    short = grid_for(boxes([6, 0.5, 0, 3, 1.0, 3]), max_step=0.9)
    assert not at(short, 6, 0)
    # a body that stands higher reaches a 1 m top with its feet directly
    tall = grid_for(boxes([6, 0.5, 0, 3, 1.0, 3]), default_height=1.2, max_step=1.1)
    assert at(tall, 6, 0) and tall.ground[tall.cell_of((6, 0))] == pytest.approx(1.0)


def test_a_bar_overhead_is_not_taken_for_a_step():
    """A top within a step's height but with air under it is something to duck under, not stand on."""
    g = grid_for(boxes([0, 0.85, 0, 6, 0.3, 0.4], [5, 0.5, 5, 3, 0.8, 3]))  # the bar from 0.7 to 1 m; a slab from 0.1 to 0.9 m
    assert at(g, 0, 0) and g.ground[g.cell_of((0, 0))] == 0.0
    assert g.ground[g.cell_of((5, 5))] == 0.0


def test_a_long_ramp_up_to_a_high_platform_is_walkable_all_the_way():
    """A 1.8 m platform reached by a 17 degree ramp (24 cells long): every cell of the way is found."""
    ramp = np.array([[0, 0.9, 0, 4, 0.9, 2.95, 0.0]])
    g = grid_for(Obstacles(boxes=boxes([0, 0.9, 5.45, 8, 1.8, 5]).boxes, ramps=ramp), size=30.0)
    for z in (-2.5, 0.0, 2.5, 5.0):
        assert at(g, 0, z), z
    assert g.ground[g.cell_of((0, 5.0))] == pytest.approx(1.8)


def test_it_ducks_under_a_bar_but_not_under_a_low_shelf():
    bar = grid_for(boxes([0, 0.85, 0, 6, 0.3, 0.4]))  # bottom 0.7: the body ducks (top 0.75 normally)
    assert at(bar, 0, 0)
    shelf = grid_for(boxes([0, 1.15, 0, 6, 1.7, 0.4]))  # from 0.3 to 2 m: no room under, too high over
    assert not at(shelf, 0, 0) and at(shelf, 0, 2.0)


def test_edges_of_the_square_and_room_near_walls():
    g = grid_for(Obstacles(), size=20.0)
    assert at(g, 0, 0) and at(g, 9.0, 0)
    assert not at(g, 9.9, 0) and not at(g, 0, -9.9)  # the body would leave the square
    w = grid_for(boxes([0, 1.5, 0, 8, 3, 0.5]))
    assert not at(w, 0, 0.5) and at(w, 0, 1.5)  # a 0.5 m half-width body fits 1 m from the face
    assert w.weights[w.cell_of((0, 1.5))] > w.weights[w.cell_of((0, 4.5))] == 1.0  # near walls cost more


# -- the planner ------------------------------------------------------------------


def test_open_ground_is_one_straight_leg():
    g = grid_for(Obstacles())
    corners, unreachable = plan(g, (-5.0, -5.0), (6.0, 4.0), 0.3)
    assert not unreachable and corners.tolist() == [[6.0, 4.0]]


def test_shortest_way_goes_round_the_nearer_end_of_a_wall():
    g = grid_for(boxes([-2, 1.5, 0, 12, 3, 0.5]))  # wall from x = -8 to 4: the +x end is nearer
    start, goal = np.array([0.0, -4.0]), np.array([0.0, 4.0])
    corners, unreachable = plan(g, start, goal, 0.3)
    assert not unreachable and corners[-1].tolist() == [0.0, 4.0]
    assert 2 <= len(corners) <= 5 and corners[:, 0].max() > 4.0  # round the +x end
    # no shorter than straight lines via the wall end, and not much longer (clearance kept)
    bound = 2 * np.hypot(4.0, 4.0)
    assert bound < path_length(start, corners) < 1.25 * bound + 2.0
    # every leg of the path stays on walkable cells
    pts = np.vstack([start, corners])
    for a, b in zip(pts[:-1], pts[1:]):
        for t in np.linspace(0, 1, 50):
            assert at(g, *(a + t * (b - a)))


def test_no_way_into_a_closed_ring_gives_the_nearest_reachable_point():
    ring = boxes([0, 1.5, 3, 6.5, 3, 0.5], [0, 1.5, -3, 6.5, 3, 0.5],
                 [3, 1.5, 0, 0.5, 3, 6.5], [-3, 1.5, 0, 0.5, 3, 6.5])
    g = grid_for(ring)
    corners, unreachable = plan(g, (0.0, -8.0), (0.0, 0.0), 0.3)
    assert unreachable
    end = corners[-1]
    assert 3.25 < np.hypot(*end) < 5.5 and end[1] < -3.25  # outside the ring, on the near side
    # a target on a box too high to climb is unreachable too
    high = grid_for(boxes([0, 1.0, 0, 3, 2.0, 3]))
    corners, unreachable = plan(high, (0.0, -8.0), (0.0, 0.0), 0.3)
    assert unreachable and np.hypot(*corners[-1]) > 1.5


# -- avoidance kernels ----------------------------------------------------------


def test_head_on_walkers_both_turn_right():
    xz = np.array([[-2.0, 0.0], [2.0, 0.0]])  # meeting in half a second
    vel = np.array([[2.0, 0.0], [-2.0, 0.0]])
    out = avoid_velocities(xz, vel, np.full(2, 0.86), np.full(2, 2.0), np.ones(2, bool))
    # right of +x (y up, yaw 0 faces +z) is +z; right of -x is -z
    assert out[0, 1] > 0.1 and out[1, 1] < -0.1
    assert (np.hypot(*out.T) <= 2.0 + 1e-9).all()
    far = avoid_velocities(xz * 10, vel, np.full(2, 0.86), np.full(2, 2.0), np.ones(2, bool))
    assert np.allclose(far, vel)  # nobody near: nothing changes


def test_keep_apart_never_lets_discs_into_contact():
    rng = np.random.default_rng(4)
    old = rng.uniform(-10, 10, (300, 2))
    r = np.full(300, 0.3)
    d = np.linalg.norm(old[:, None] - old[None], axis=2) + np.eye(300) * 9
    old = old[(d.min(axis=1) > 0.6)]  # start apart
    r = r[: len(old)]
    new = old + rng.normal(0, 0.3, old.shape)
    out, held = keep_apart(old, new, r)
    dn = np.linalg.norm(out[:, None] - out[None], axis=2) + np.eye(len(old)) * 9
    assert dn.min() >= 0.6 - 1e-12 and held.any() and not held.all()
    assert np.array_equal(out[~held], new[~held]) and np.array_equal(out[held], old[held])


def test_body_radius_holds_the_box_at_any_yaw():
    assert body_radius(np.array([[1.0, 0.3, 1.4]]))[0] == pytest.approx(np.hypot(0.5, 0.7))


# -- walks ----------------------------------------------------------------------




def assert_arrives(sim, recs, info, s=0):
    c = sim.crowd
    assert info[s]["distance_to_target"] <= c.stop_distance[s] + 0.25, info[s]
    assert info[s]["blocked_frames"] <= 30 and not info[s]["unreachable"]
    assert judge.body_out_of_solids(recs, s, c.size[s], sim.terrain, sim.obstacles) == []
    assert judge.all_walk_checks(recs, ctx(sim, s)) == []


@pytest.mark.slow
@pytest.mark.parametrize("name,obstacles,start,goal,frames", [
    ("round a 12 m wall", [wall(1, 0, 12, 0.5)], (0, -6), (0, 6), 1300),
    ("out of a U trap", [wall(0, 3, 8, 0.5), wall(-4, 0, 0.5, 6.5), wall(4, 0, 0.5, 6.5)],
     (0, 0), (0, 10), 1500),
    ("through a gap", [wall(-10.5, 0, 17, 0.5), wall(10.5, 0, 17, 0.5)], (-6, -6), (6, 6), 1300),
])
def test_goes_round_what_it_cannot_pass(make_sim, name, obstacles, start, goal, frames):
    sim, recs, info = walk(make_sim, level(spider(start, goal), obstacles=obstacles, size=40), frames)
    assert_arrives(sim, recs, info)
    assert info[0]["distance_walked"] > np.hypot(*np.subtract(goal, start))  # it took a detour
    assert recs[-1]["spiders"][0]["path"][-1] == list(map(float, goal))


@pytest.mark.slow
def test_through_a_gap_narrower_than_its_feet_no_foot_target_enters_a_wall(make_sim):
    """A 2.6 m gap in a 1 m thick wall: the feet (3.2 m apart at rest) are pulled in, never into the wall."""
    from arakne.systems.solids import signed_distance

    walls = [wall(-8.8, 0, 15, 1.0, h=2.0), wall(8.8, 0, 15, 1.0, h=2.0)]
    sim, recs, info = walk(make_sim, level(spider((-6, -6), (6, 6)), obstacles=walls, size=30), 1300)
    assert_arrives(sim, recs, info)
    a = judge.arrays(recs)
    cross = int(np.argmin(np.abs(a["body"][:, 2])))
    assert abs(a["body"][cross, 0]) < 0.8  # it went through the gap
    h = a["handles"].reshape(-1, 3)
    assert signed_distance(h, sim.terrain.heights, sim.terrain.size, sim.obstacles).min() > -0.005


@pytest.mark.slow
def test_walled_in_target_stops_outside_and_says_so(make_sim):
    ring = [wall(10, 7, 6.5, 0.5), wall(10, 13, 6.5, 0.5), wall(7, 10, 0.5, 6.5), wall(13, 10, 0.5, 6.5)]
    sim, recs, info = walk(make_sim, level(spider((-5, 0), (10, 10)), obstacles=ring, size=40), 1500)
    assert info[0]["unreachable"] is True and not info[0]["reached_target"]
    # outside the ring (walls 3 m from the target), front feet kept off the wall: its end legs
    # reach 1.74 m ahead of the body centre
    assert 3.5 <= info[0]["distance_to_target"] <= 5.3
    a = judge.arrays(recs)
    assert np.abs(a["body"][-60:, [0, 2]] - a["body"][-1, [0, 2]]).max() < 1e-6  # not moving
    end = a["body"][-1]
    assert not (7 < end[0] < 13 and 7 < end[2] < 13)  # outside the walls
    last = recs[-1]["spiders"][0]["path"]
    assert len(last) == 1 and np.hypot(*np.subtract(last[0], end[[0, 2]])) <= 0.35
    assert judge.body_out_of_solids(recs, 0, sim.crowd.size[0], sim.terrain, sim.obstacles) == []
    assert judge.all_walk_checks(recs, ctx(sim)) == []


@pytest.mark.slow
def test_four_spiders_crossing_all_arrive_and_never_overlap(make_sim):
    spiders = [spider((-8, 0), (8, 0), 90), spider((8, 0), (-8, 0), -90),
               spider((0, -8), (0, 8)), spider((0, 8), (0, -8), 180)]
    sim, recs, info = walk(make_sim, level(*spiders, size=40), 1300)
    assert judge.bodies_apart(recs, sim.crowd.size) == []
    for s in range(4):
        assert info[s]["distance_to_target"] <= sim.crowd.stop_distance[s] + 0.25, info[s]
        assert judge.gait(judge.arrays(recs, s)) == [] and judge.speed(judge.arrays(recs, s), 2.0, 1 / 60) == []


@pytest.mark.slow
def test_two_lanes_head_on_do_not_deadlock(make_sim):
    spiders = [spider((-8, 0), (8, 0), 90), spider((8, 0), (-8, 0), -90),
               spider((-8, 3), (8, 3), 90), spider((8, 3), (-8, 3), -90)]
    sim, recs, info = walk(make_sim, level(*spiders, size=40), 1300)
    assert judge.bodies_apart(recs, sim.crowd.size) == []
    assert all(i["distance_to_target"] <= 0.55 for i in info), info


@pytest.mark.slow
def test_it_plans_onto_a_box_higher_than_its_body_but_within_a_step(make_sim):
    """A 0.8 m box (default_height 0.6, max_step_height 1): the target on top is reached."""
    box = {"shape": "box", "center": [0, 0.4, 0], "size": [4, 0.8, 4]}
    sim, recs, info = walk(make_sim, level(spider((0, -7), (0, 0.5)), obstacles=[box], size=40), 900)
    assert info[0]["distance_to_target"] <= sim.crowd.stop_distance[0] + 0.25, info[0]
    assert info[0]["blocked_frames"] <= 30 and not info[0]["unreachable"]
    # the body box posed as the body is (pitched nose-up over the edge; body.tilt 1), never in the box at all
    assert judge.body_in_solids(judge.arrays(recs), sim.terrain, sim.obstacles, sim.specs[0].body, tol=0.0) == []
    # the body rises over the box's edge (as it ducks under a bar): its height is checked on top
    assert judge.all_walk_checks(recs, ctx(sim), skip_height=True) == []
    a = judge.arrays(recs)
    assert judge.body_height({k: v[-60:] for k, v in a.items()}, 0.6) == []
    assert (a["handles"][-1, :, 1] == pytest.approx(0.8)) and a["body"][-1, 1] == pytest.approx(1.4, abs=0.05)


@pytest.mark.slow
def test_without_navigate_it_still_stops_blocked_at_a_wall(make_sim):
    data = level(spider((0, -6), (0, 6), mover={"navigate": False}), obstacles=[wall(0, 0, 12, 0.5)], size=40)
    _, recs, info = walk(make_sim, data, 400)
    a = judge.arrays(recs)
    assert a["blocked"][-50:].all() and info[0]["blocked"]
    assert all(r["spiders"][0]["path"] == [] for r in recs)
    assert a["body"][:, 2].max() < -0.25 - 0.7 + 1e-6


# -- replanning -----------------------------------------------------------------


def until_rebuilt(sim, nav, most=60):
    """Step until the navigate stage's rebuild is over; the work each frame spent on it."""
    work = []
    while nav.rebuilding:
        assert len(work) < most, "the rebuild takes too many frames"
        sim.step()
        work.append(nav.build_work)
    return work


def same_grid(a, b):
    return all(np.array_equal(getattr(a, f), getattr(b, f)) for f in ("ground", "walkable", "weights", "label", "room"))


def test_replans_on_a_new_target_new_obstacles_and_new_terrain(make_sim):
    from arakne.systems.navgrid import WORK_PER_FRAME

    sim = make_sim(level(spider((0, -6), (0, 6)), obstacles=[wall(1, 0, 12, 0.5)], size=40))
    nav = sim.pipeline.get("navigate")
    sim.step()
    first = sim.crowd.path[0, : sim.crowd.path_len[0]].copy()
    assert first[-1].tolist() == [0.0, 6.0] and len(first) >= 2
    sim.set_target(0, (-3.0, -9.0))  # behind it, open ground: one straight leg
    sim.step()
    assert sim.crowd.path[0, : sim.crowd.path_len[0]].tolist() == [[-3.0, -9.0]]
    # a new wall across that way: the obstacles changed, so the map is rebuilt over a few
    # frames (the old one is planned on meanwhile), then it plans again
    ob = sim.obstacles
    ob.boxes = np.vstack([ob.boxes, [-2, 1.5, -7.5, 8, 1.5, 0.25, 0.0]])
    ob.version += 1
    sim.step()
    assert nav.rebuilding and 0 < nav.build_work <= WORK_PER_FRAME
    assert sim.crowd.path[0, : sim.crowd.path_len[0]].tolist() == [[-3.0, -9.0]]
    work = until_rebuilt(sim, nav)
    assert len(work) >= 2 and max(work) <= WORK_PER_FRAME
    assert sim.crowd.path_len[0] >= 2 and sim.crowd.path[0, sim.crowd.path_len[0] - 1].tolist() == [-3.0, -9.0]
    # the map built over frames is the one a build from scratch gives
    (key, grid), = nav.grids.items()
    fresh = build_navgrid(sim.terrain.heights, sim.terrain.size, ob, np.asarray(key[0]) / 2, *key[1:])
    assert same_grid(grid, fresh)
    grids = dict(nav.grids)
    sim.terrain.seed += 1
    sim.terrain.dirty = True
    sim.step()  # navigate ran on the old terrain; the terrain stage rebuilt it
    sim.step()
    assert nav.rebuilding
    until_rebuilt(sim, nav)
    assert nav.grids and all(g is not grids.get(k) for k, g in nav.grids.items())


def test_a_spider_given_more_legs_plans_on_its_old_map_while_its_own_is_built(make_sim):
    from arakne.systems.navgrid import WORK_PER_FRAME

    sim = make_sim(level(spider((0, -6), (0, 6)), obstacles=[wall(1, 0, 12, 0.5)], size=40))
    nav = sim.pipeline.get("navigate")
    sim.step()
    (old,) = nav.grids
    sim.set_pairs(0, 1)  # one pair: its feet stand closer in (more pairs keep the outermost)
    sim.step()
    assert not nav.grids.keys() - {old} and nav.rebuilding and nav.build_work <= WORK_PER_FRAME
    assert sim.crowd.path_len[0] >= 2  # still going round, on the old map
    until_rebuilt(sim, nav)
    assert len(nav.grids) == 2 and sim.crowd.path[0, sim.crowd.path_len[0] - 1].tolist() == [0.0, 6.0]


def test_new_ground_as_r_in_play_makes_is_mapped_over_frames(make_sim):
    """A noise terrain regenerated with another seed: no frame does more than its share, the
    spider keeps its plan meanwhile, and the new map is the one a build from scratch gives."""
    from arakne.systems.navgrid import WORK_PER_FRAME

    data = level(spider((0, -6), (0, 6)), obstacles=[wall(1, 0, 12, 0.5)], size=30)
    data["terrain"] = {"kind": "noise", "size": 30, "resolution": 96, "seed": 3,
                       "noise": {"amplitude": 1.5, "frequency": 0.08, "min_value": 0.5}}
    sim = make_sim(data)
    nav = sim.pipeline.get("navigate")
    sim.step()
    plan = sim.crowd.path[0, : sim.crowd.path_len[0]].copy()
    sim.terrain.seed = 99
    sim.terrain.dirty = True  # what R does
    sim.step()  # the terrain stage regenerates it after navigate
    sim.step()
    assert nav.rebuilding and 0 < nav.build_work <= WORK_PER_FRAME
    assert np.array_equal(sim.crowd.path[0, : sim.crowd.path_len[0]], plan)  # the old plan, meanwhile
    work = until_rebuilt(sim, nav)
    assert max(work) <= WORK_PER_FRAME and len(work) >= 3
    (key, grid), = nav.grids.items()
    fresh = build_navgrid(sim.terrain.heights, sim.terrain.size, sim.obstacles, np.asarray(key[0]) / 2, *key[1:])
    assert same_grid(grid, fresh)


def test_a_map_built_over_frames_equals_one_built_at_once():
    """Ducking, ramps climbed cell by cell, ledges, rough ground: small slices give the same map."""
    from arakne.systems.navgrid import NavGridBuild

    rng = np.random.default_rng(3)
    rough = np.cumsum(np.cumsum(rng.normal(0, 0.02, (48, 48)), 0), 1)
    ramp = np.array([[0, 0.9, 0, 4, 0.9, 2.95, 0.3]])
    ob = Obstacles(boxes=boxes([0, 0.9, 5.45, 8, 1.8, 5], [5, 0.85, -6, 6, 0.3, 0.4], [-6, 0.3, -5, 3, 0.6, 3]).boxes,
                   ramps=ramp, spheres=np.array([[-5, 0.0, 5, 1.5]]))
    for heights in (FLAT, rough):
        whole = build_navgrid(heights, 24.0, ob, HALF, 0.6, 1.0, 2.3, 1.8)
        build = NavGridBuild(heights, 24.0, ob, HALF, 0.6, 1.0, 2.3, 1.8)
        work = []
        while not build.done:
            work.append(build.step(700))
            assert build.passes <= 1
        assert max(work) <= 700 and build.frames > 40
        assert same_grid(build.grid, whole)


def test_a_100_m_map_is_ready_within_a_second_of_frames():
    from arakne.levels.generated import walled
    from arakne.systems.navgrid import WORK_PER_FRAME, NavGridBuild

    build = NavGridBuild(FLAT, 100.0, walled(100.0), HALF, 0.6, 1.0, 2.3, 1.8)
    while not build.done:
        assert build.step() <= WORK_PER_FRAME and build.passes <= 1
    assert build.frames <= 60 and build.grid.n == 320


def test_room_is_the_exact_distance_to_the_nearest_unwalkable_cell():
    from scipy import ndimage

    from arakne.systems.navgrid import room

    rng = np.random.default_rng(5)
    for p in (0.02, 0.5, 0.97):
        walkable = rng.random((37, 53)) > p
        assert np.array_equal(room(walkable, 0.25), ndimage.distance_transform_edt(walkable) * 0.25)


def test_a_rebuild_in_a_run_is_deterministic(make_sim):
    data = level(spider((0, -6), (0, 6)), obstacles=[wall(1, 0, 12, 0.5)], size=40)

    def run():
        sim = make_sim(data)
        out = run_records(sim, 10)
        ob = sim.obstacles
        ob.boxes = np.vstack([ob.boxes, [6, 1.5, 0, 0.25, 1.5, 4, 0.0]])  # closes the +x way round
        ob.version += 1
        return [json.dumps(r) for r in out + run_records(sim, 80)]

    assert run() == run()


def test_a_spider_kept_blocked_plans_another_way(make_sim):
    from arakne.systems.params import NAVIGATE

    REPLAN_BLOCKED = NAVIGATE.replan_blocked

    sim = make_sim(level(spider((0, -6), (0, 6)), size=40))
    sim.step()
    nav = sim.pipeline.get("navigate")
    assert sim.crowd.path[0, : sim.crowd.path_len[0]].tolist() == [[0.0, 6.0]]
    with sim.world():
        for _ in range(REPLAN_BLOCKED):  # as if something the map does not know stopped it
            sim.crowd.blocked[0] = True
            nav.process(1 / 60)
    grid = next(iter(nav.grids.values()))
    assert np.isinf(grid.weights[grid.cell_of(sim.crowd.pos[0, [0, 2]] + [0, 1.0])])
    assert sim.crowd.path_len[0] >= 2  # round the marked patch


@pytest.mark.slow
def test_plans_are_spread_over_frames_and_runs_are_deterministic(make_sim):
    from arakne.systems.params import NAVIGATE

    PLANS_PER_FRAME = NAVIGATE.plans_per_frame

    spiders = [spider((-15 + 2.5 * i, -10), (-15 + 2.5 * i, 10)) for i in range(PLANS_PER_FRAME + 3)]
    data = level(*spiders, obstacles=[wall(0, 0, 36, 0.5)], size=40)
    sim = make_sim(data)
    sim.step()
    assert (sim.crowd.path_len > 0).sum() == PLANS_PER_FRAME
    sim.step()
    assert (sim.crowd.path_len > 0).all()
    a = [json.dumps(r) for r in run_records(make_sim(data), 120)]
    b = [json.dumps(r) for r in run_records(make_sim(data), 120)]
    assert a == b


@pytest.mark.slow
def test_a_crowd_sent_to_one_point_fills_round_it_and_goes_on(make_sim):
    import math

    spiders = [{"position": [10 * math.sin(a), 10 * math.cos(a)], "heading": math.degrees(a) + 180}
               for a in np.linspace(0, 2 * math.pi, 9)[:-1]]
    sim = make_sim({"format": 1, "terrain": {"kind": "plane", "size": 50}, "spiders": spiders,
                    "targets": [[0, 0], [0, 20]]})
    recs = run_records(sim, 1500)
    assert (sim.crowd.waypoint == 1).all()  # nobody pushes for ever at the shared first point
    assert judge.bodies_apart(recs, sim.crowd.size) == []


def test_components_and_sliding_maximum_match_scipy():
    """The map's own 8-connected labelling and square maximum filter (kept off scipy at start-up)
    number and fill exactly as scipy.ndimage does."""
    from scipy import ndimage

    from arakne.systems.navgrid import label8, max_filter

    rng = np.random.default_rng(5)
    for shape, p in (((40, 40), 0.55), ((17, 63), 0.4), ((1, 9), 0.5), ((30, 30), 1.0), ((8, 8), 0.0)):
        mask = rng.random(shape) < p
        want, _ = ndimage.label(mask, structure=np.ones((3, 3), bool))
        assert np.array_equal(label8(mask), want)
        a = rng.normal(size=shape)
        for k in (0, 1, 3, 20):
            assert np.array_equal(max_filter(a, k), ndimage.maximum_filter(a, size=2 * k + 1, mode="nearest"))


def test_shape_figures_of_some_spiders_are_theirs(make_sim):
    """Navigation builds the map keys of the spiders that plan only; they equal the whole crowd's rows."""
    from arakne.game.level import load_level
    from arakne.systems.navigate import shape_figures

    crowd = make_sim(load_level("colony")).crowd  # one to six pairs, two to four bones
    every = shape_figures(crowd)
    rows = np.array([11, 0, 4, 5, 9])
    assert np.array_equal(shape_figures(crowd, rows), every[rows])
    assert len(np.unique(every, axis=0)) > 3


def test_kept_shapes_follow_a_body_resized_in_place(make_sim):
    """The figures navigation keeps between frames are worked out again when a body changes in place."""
    from arakne.game.level import load_level
    from arakne.systems.navigate import shape_figures

    sim = make_sim(load_level("colony"))
    crowd, nav = sim.crowd, sim.pipeline.get("navigate")
    figures, kinds = nav._shapes(crowd)
    assert np.array_equal(figures, shape_figures(crowd))
    assert all((kinds[a] == kinds[b]) == np.array_equal(figures[a], figures[b])
               for a in range(12) for b in range(12))
    crowd.size[3] *= 1.5  # as the inspector does: the same array, new values
    again, kinds2 = nav._shapes(crowd)
    assert np.array_equal(again, shape_figures(crowd))
    assert not np.array_equal(again[3], figures[3])
    assert all(kinds2[3] != kinds2[s] for s in range(12) if s != 3)


def test_parallel_steering_equals_the_serial_kernel():
    """From a parallel batch of spiders the avoidance runs on every core: the same velocities, bit for bit."""
    from arakne.systems import avoid

    rng = np.random.default_rng(1)
    n = avoid._steer.min_items + 904
    xz = rng.uniform(-60, 60, (n, 2))
    vel = rng.normal(size=(n, 2))
    r = rng.uniform(0.3, 0.8, n)
    ms = np.full(n, 1.5)
    act = rng.random(n) < 0.9
    cell = 2 * r.max() + avoid.MARGIN + 2 * 1.5 * avoid.HORIZON
    serial, parallel = np.empty_like(vel), np.empty_like(vel)
    avoid._steer.serial(xz, vel, r, ms, act, cell, serial)
    avoid._steer.parallel(xz, vel, r, ms, act, cell, parallel)
    assert np.array_equal(serial, parallel)
    assert np.array_equal(avoid_velocities(xz, vel, r, ms, act), parallel)
    assert not np.array_equal(parallel, vel)  # the crowd does steer


def test_nearest_reachable_is_the_whole_maps_nearest_cell():
    """The growing-square search gives the argmin over every good cell (first of equals, row-major)."""
    from arakne.systems.navgrid import NavGrid
    from arakne.systems.pathplan import nearest_reachable
    from scipy import ndimage

    rng = np.random.default_rng(7)
    checked = 0
    for _ in range(60):
        n = int(rng.integers(4, 70))
        cell = float(rng.choice([0.25, 0.5, 1.05]))
        walk = rng.random((n, n)) < rng.uniform(0.05, 0.9)
        label, _ = ndimage.label(walk, structure=np.ones((3, 3)))
        room = ndimage.distance_transform_edt(walk) * cell
        x0, z0 = rng.uniform(-20, 20, 2)
        grid = NavGrid(x0=x0, z0=z0, cell=cell, n=n, ground=np.zeros((n, n)), walkable=walk,
                       weights=np.where(walk, 1.0, np.inf).astype(np.float32), label=label.astype(np.int32),
                       room=room)
        cells = np.argwhere(walk)
        if len(cells) == 0:
            continue
        for _ in range(10):
            start = tuple(int(v) for v in cells[rng.integers(len(cells))])
            # off the map, inside it, and on half-cells (ties between centres)
            goal = np.array([x0, z0]) + rng.integers(-6, 2 * n + 6, 2) * cell / 2
            if rng.random() < 0.3:
                goal = goal + rng.uniform(-200, 200, 2)
            want = float(rng.choice([0.0, 0.6, 2.0]))
            mine = label == label[start]
            roomy = mine & (room >= want)
            rows, cols = np.nonzero(roomy if roomy.any() else mine)
            d2 = (x0 + cols * cell - goal[0]) ** 2 + (z0 + rows * cell - goal[1]) ** 2
            k = int(np.argmin(d2))
            assert nearest_reachable(grid, start, goal, want) == (int(rows[k]), int(cols[k]))
            checked += 1
    assert checked > 300


def _two_pass_steering():
    """The avoidance kernel as it was before its one-pass form (two walks over the neighbour cells)."""
    import math

    from numba import njit

    from arakne.systems.avoid import HORIZON, MARGIN, RIGHT_BIAS, STRENGTH, neighbour_grid

    @njit
    def steer(xz, vel, radius, max_speed, active, cell, out):
        cx, cz, nx_, nz_, start, order = neighbour_grid(xz, cell)
        for i in range(xz.shape[0]):
            vx, vz = vel[i, 0], vel[i, 1]
            if not active[i]:
                out[i, 0], out[i, 1] = vx, vz
                continue
            sp = math.hypot(vx, vz)
            fx, fz = (vx / sp, vz / sp) if sp > 1e-9 else (0.0, 0.0)
            rx, rz = -fz, fx
            ax = az = 0.0
            for gx in range(max(cx[i] - 1, 0), min(cx[i] + 2, nx_)):
                for gz in range(max(cz[i] - 1, 0), min(cz[i] + 2, nz_)):
                    k = gx * nz_ + gz
                    for a in range(start[k], start[k + 1]):
                        j = order[a]
                        if j == i:
                            continue
                        px, pz = xz[i, 0] - xz[j, 0], xz[i, 1] - xz[j, 1]
                        wx, wz = vx - vel[j, 0], vz - vel[j, 1]
                        reach = radius[i] + radius[j] + MARGIN
                        w2 = wx * wx + wz * wz
                        t = 0.0
                        if w2 > 1e-12:
                            t = min(max(-(px * wx + pz * wz) / w2, 0.0), HORIZON)
                        qx, qz = px + wx * t, pz + wz * t
                        if qx * qx + qz * qz > reach * reach * (1.0 + 1e-9):
                            continue
                        d = math.hypot(qx, qz)
                        if d >= reach:
                            continue
                        urgency = (reach - d) / reach * (1.0 - 0.5 * t / HORIZON)
                        if d > 1e-6:
                            ux, uz = qx / d, qz / d
                        elif sp > 1e-9:
                            ux, uz = rx, rz
                        else:
                            dd = math.hypot(px, pz)
                            ux, uz = (px / dd, pz / dd) if dd > 1e-9 else (1.0, 0.0)
                        bias = RIGHT_BIAS * max(0.0, 1.0 - d / (0.5 * reach))
                        ax += urgency * ((1.0 - bias) * ux + bias * rx)
                        az += urgency * ((1.0 - bias) * uz + bias * rz)
            nx = vx + STRENGTH * max_speed[i] * ax
            nz = vz + STRENGTH * max_speed[i] * az
            for gx in range(max(cx[i] - 1, 0), min(cx[i] + 2, nx_)):
                for gz in range(max(cz[i] - 1, 0), min(cz[i] + 2, nz_)):
                    k = gx * nz_ + gz
                    for a in range(start[k], start[k + 1]):
                        j = order[a]
                        if j == i:
                            continue
                        px, pz = xz[i, 0] - xz[j, 0], xz[i, 1] - xz[j, 1]
                        touch = radius[i] + radius[j] + MARGIN
                        if px * px + pz * pz > touch * touch * (1.0 + 1e-9):
                            continue
                        dd = math.hypot(px, pz)
                        if dd >= touch or dd < 1e-9:
                            continue
                        ex, ez = px / dd, pz / dd
                        into = nx * ex + nz * ez
                        if into < 0.0:
                            nx -= into * ex
                            nz -= into * ez
                            if math.hypot(nx, nz) < 0.25 * sp:
                                tx, tz = ez, -ex
                                if tx * rx + tz * rz < 0.0:
                                    tx, tz = -tx, -tz
                                nx += 0.5 * sp * tx
                                nz += 0.5 * sp * tz
            m = math.hypot(nx, nz)
            if m > max_speed[i]:
                nx *= max_speed[i] / m
                nz *= max_speed[i] / m
            out[i, 0], out[i, 1] = nx, nz

    return steer


@pytest.mark.slow
def test_one_pass_steering_is_the_two_pass_rule_bit_for_bit():
    """Passing over far neighbours early and collecting contacts in the first pass changes no velocity:
    sparse and packed crowds, standing and walking, more contacts than the scratch holds."""
    from arakne.systems import avoid

    reference = _two_pass_steering()
    rng = np.random.default_rng(4)
    overflowed = False
    for trial in range(60):
        n = int(rng.integers(2, 400))
        spread = float(rng.choice([0.6, 3.0, 30.0]))
        xz = rng.uniform(-spread, spread, (n, 2))
        if trial % 5 == 0:
            xz[1] = xz[0]  # two on the same spot
        vel = rng.normal(0.0, float(rng.choice([0.0, 0.3, 2.0])), (n, 2))
        r = rng.uniform(0.1, 1.0, n)
        ms = rng.uniform(0.2, 2.5, n)
        act = rng.random(n) < 0.9
        cell = max(2.0 * float(r.max()) + avoid.MARGIN + 2.0 * float(ms.max()) * avoid.HORIZON, 1e-3)
        want = np.empty((n, 2))
        reference(xz, vel, r, ms, act, cell, want)
        assert np.array_equal(avoid.avoid_velocities(xz, vel, r, ms, act), want)
        d = np.hypot(*(xz[:, None, :] - xz[None, :, :]).transpose(2, 0, 1))
        touching = (d <= (r[:, None] + r[None, :] + avoid.MARGIN)).sum(axis=1) - 1
        overflowed |= bool((touching > avoid.CONTACTS).any())
    assert overflowed  # the second-pass fallback was taken too


def test_the_world_watch_sees_what_the_world_key_sees():
    """The navigate stage's cheap check says "changed" exactly when :func:`world_key` changes, edits in place too."""
    from arakne.components import Terrain
    from arakne.systems.navigate import WorldWatch, world_key

    terrain = Terrain(heights=np.zeros((4, 4)), size=20.0)
    ob = boxes([0, 1, 0, 2, 2, 2], [4, 1, 0, 1, 2, 1])
    watch = WorldWatch()
    keys = [world_key(terrain, ob)]
    steps = [
        ("first", lambda: None),
        ("nothing", lambda: None),
        ("a box raised in place, no version bump", lambda: ob.boxes.__setitem__((1, 1), 1.5)),
        ("nothing", lambda: None),
        ("the version bumped", lambda: setattr(ob, "version", ob.version + 1)),
        ("the same boxes in a new array", lambda: setattr(ob, "boxes", ob.boxes.copy())),
        ("a sphere added", lambda: setattr(ob, "spheres", np.array([[3.0, 0.0, 3.0, 1.0]]))),
        ("the sphere grown in place", lambda: ob.spheres.__setitem__((0, 3), 2.0)),
        ("boxes as float32", lambda: setattr(ob, "boxes", ob.boxes.astype(np.float32))),
        ("nothing", lambda: None),
        ("a float32 box moved in place", lambda: ob.boxes.__setitem__((0, 0), 0.5)),
        ("float64 again", lambda: setattr(ob, "boxes", ob.boxes.astype(np.float64))),
        ("the terrain rebuilt", lambda: setattr(terrain, "version", terrain.version + 1)),
        ("a -0.0 for a 0.0", lambda: ob.boxes.__setitem__((0, 2), -0.0)),
        ("nothing", lambda: None),
    ]
    got, want = [], []
    for label, edit in steps:
        edit()
        key = world_key(terrain, ob)
        want.append((label, label == "first" or key != keys[-1]))
        keys.append(key)
        got.append((label, watch.changed(terrain, ob)))
    assert got == want
    assert [changed for _, changed in got] == [True, False, True, False, True, False, True, True, False, False, True,
                                               False, True, True, False]


def test_frame_and_follow_is_frame_start_then_follow_paths():
    """The navigate stage's one call gives the bits of its two kernels (and follows nothing when some want a plan)."""
    from arakne.systems.pathplan import follow_paths, frame_and_follow, frame_start

    rng = np.random.default_rng(4)
    n, k = 40, 5
    for trial in range(6):
        pos = rng.uniform(-5, 5, (n, 3))
        state = dict(walk_from=rng.uniform(-5, 5, (n, 2)), distance_walked=rng.uniform(0, 9, n),
                     blocked_run=rng.integers(0, 40, n), path_len=rng.integers(0, k + 1, n),
                     unreachable=rng.random(n) < 0.2, path_next=rng.integers(0, 2, n),
                     corner=np.zeros((n, 2)), corner_final=np.zeros(n, bool))
        path = rng.uniform(-5, 5, (n, k, 2))
        path[:, 0] = pos[:, [0, 2]] + rng.normal(0, 0.3, (n, 2))  # some first corners within reach
        target = rng.uniform(-5, 5, (n, 2))
        goal = target.copy()
        if trial % 2:  # some targets moved: those spiders want a plan
            goal[rng.random(n) < 0.1] += 1.0
        planned = rng.random(n) < (0.9 if trial % 2 else 1.01)
        blocked, navigate, climb = rng.random(n) < 0.3, rng.random(n) < 0.9, rng.random(n) < 0.1
        has_target = rng.random(n) < 0.95 if trial % 2 else np.zeros(n, bool)
        a = {key: v.copy() for key, v in state.items()}
        b = {key: v.copy() for key, v in state.items()}
        fa, fb = [np.empty(n, bool) for _ in range(3)], [np.empty(n, bool) for _ in range(3)]
        want = frame_start(pos, a["walk_from"], a["distance_walked"], blocked, a["blocked_run"], navigate, climb,
                           has_target, goal, target, planned, 30, a["path_len"], a["unreachable"], *fa)
        if want == 0:
            follow_paths(path, a["path_len"], a["path_next"], np.ascontiguousarray(pos[:, [0, 2]]), target, 0.4,
                         a["corner"], a["corner_final"])
        got = frame_and_follow(pos, b["walk_from"], b["distance_walked"], blocked, b["blocked_run"], navigate, climb,
                               has_target, goal, target, planned, 30, b["path_len"], b["unreachable"], *fb, path,
                               b["path_next"], 0.4, b["corner"], b["corner_final"])
        assert got == want and (want == 0) == (trial % 2 == 0)
        assert all(np.array_equal(a[key], b[key]) for key in state) and all(map(np.array_equal, fa, fb))
        if want == 0:
            assert a["corner_final"].any() and (a["path_next"] != state["path_next"]).any()  # corners were passed
