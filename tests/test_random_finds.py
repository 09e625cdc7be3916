"""Regressions for faults found on random levels (issue 9): small hand-made levels.

Each test rebuilds the cause of one fault the random-level runs showed.
"""

import numpy as np
import pytest

from arakne.systems.params import IK

SPHERE = {"shape": "sphere", "center": [0.0, 0.77, 0.0], "radius": 0.99}


def sphere_level(pos=(2.6, 0.0), segments=(0.4, 0.5, 0.6, 0.7)):
    return {"format": 1, "terrain": {"kind": "plane", "size": 20}, "obstacles": [SPHERE],
            "spiders": [{"position": list(pos), "heading": 0, "target": list(pos),
                         "legs": {"pairs": 5, "segments": list(segments)}}]}


@pytest.mark.slow
def test_a_planted_foot_on_a_spheres_low_side_stays_put(make_sim):
    """walk_118: a planted foot low on a sphere's side jumped 0.60 m in one frame.

    The planted-foot re-cast started from a raised origin (up to a step
    height over the foot) and landed on whatever surface was under that
    origin: the sphere's top, or the ground under the bulge.  A planted foot
    is re-cast only within a small window of where it stands.
    """
    from arakne.systems.grounding import ground_legs
    from arakne.systems.solids import signed_distance

    sim = make_sim(sphere_level())
    c = sim.crowd
    c.stepping[:] = False
    angle = np.radians(-12.0)  # below the equator, on the side facing the spider
    foot = np.array(SPHERE["center"]) + SPHERE["radius"] * np.array([np.cos(angle), np.sin(angle), 0.0])
    sd = signed_distance(foot[None], sim.terrain.heights, sim.terrain.size, sim.obstacles)
    assert abs(sd[0]) < 1e-6
    c.handle[0] = foot
    ground = c.handle[1].copy()
    c.handle[1, 1] = ground[1] + 0.02  # a foot a little over the plane still follows it down
    ground_legs(c, sim.terrain, sim.obstacles, 1 / 60)
    np.testing.assert_allclose(c.handle[0], foot, atol=1e-9)
    assert abs(c.handle[1, 1] - ground[1]) < 1e-6


def seam_level():
    """A thick box floating 3 cm over the plane, a spider beside it (legs reaching under it)."""
    box = {"shape": "box", "center": [0.0, 0.53, 0.0], "size": [4.0, 1.0, 4.0]}
    return {"format": 1, "terrain": {"kind": "plane", "size": 20}, "obstacles": [box],
            "spiders": [{"position": [-2.7, 0.0], "heading": 0, "target": [-2.7, 0.0],
                         "legs": {"pairs": 4, "segments": [0.5, 0.6, 0.6, 0.6]}}]}


@pytest.mark.slow
def test_no_foothold_in_the_seam_under_a_solid(make_sim):
    """walk_121: a foot stood in the thin gap between the ground and a box on it.

    The foothold passed the test (the point itself is not in the box) but
    any leg reaches it only through the box (bone 7 cm inside): a foothold
    needs room over it, else it is pulled back in front of the solid.
    """
    from arakne.systems.grounding import cast_targets
    from arakne.systems.solids import segment_penetration

    sim = make_sim(seam_level())
    c, t = sim.crowd, sim.terrain
    points, hit, _ = cast_targets(c, np.arange(c.n_legs), t, sim.obstacles)
    assert hit.all()
    over = segment_penetration(points + [0, 1e-3, 0], points + [0, 0.2, 0], t.heights, t.size, sim.obstacles)
    assert over.max() <= 1e-3
    for _ in range(120):
        sim.step()
    depth = ik_depth(c, t, sim.obstacles)
    assert depth.max() <= 0.02


def ik_depth(c, t, obstacles):
    from arakne.systems.solids import chain_penetration

    return chain_penetration(c.joints, c.nbones, t.heights, t.size, obstacles, 1e-3)


def test_a_knee_clears_a_floating_slab_over_the_foot(make_sim):
    """walk_109: a stance leg went 11.7 cm into a floating slab's edge.

    The slab's bottom is 10 cm under the leg's root, its edge 10 cm out from
    it, and the foot stands on the ground under it: the plain knee and the
    named alternatives all cut the edge; a knee plane turned round the
    root-foot line (or a mirrored alternative) clears it.
    """
    from arakne.systems import ik
    from arakne.systems.fabrik import chain_lengths_error
    from arakne.systems.frames import body_to_world

    level = {"format": 1, "terrain": {"kind": "plane", "size": 20}, "obstacles": [],
             "spiders": [{"position": [0, 0], "heading": 0, "target": [0, 0],
                          "legs": {"pairs": 4, "segments": [0.6, 0.8, 0.9]}}]}
    sim0 = make_sim(level)
    sim0.step()
    c = sim0.crowd
    root = body_to_world(c.pos, c.up, c.forward, c.root_local, c.spider)[0]
    handles = c.handle.copy()
    side = np.sign(handles[0, 0] - root[0])
    edge, far, bottom = root[0] + side * 0.1, handles[0, 0] + side * 1.5, root[1] - 0.1
    level["obstacles"] = [{"shape": "box", "center": [(edge + far) / 2, bottom + 0.25, handles[0, 2]],
                           "size": [abs(far - edge), 0.5, 3.0]}]
    sim = make_sim(level)
    c = sim.crowd
    c.handle[:] = handles
    c.stepping[:] = False
    ik.solve_legs(c, sim.terrain, sim.obstacles)
    depth = ik.chain_penetration(c, c.joints, np.arange(c.n_legs), sim.terrain, sim.obstacles)
    assert depth[0] <= IK.clearance
    assert np.linalg.norm(c.joints[0, c.nbones[0]] - handles[0]) <= c.tolerance[0]
    assert chain_lengths_error(c.joints, c.lengths).max() <= 1e-9


def test_a_two_bone_leg_folded_tight_reaches_its_handle(make_sim):
    """level_58 (climbers, bones [1.0, 1.1]): a foot 13 cm from its root missed its handle by 2.5 cm.

    FABRIK crawls near full fold as it does near full stretch; a two-bone
    chain that still misses is solved exactly (its bones keep their lengths).
    """
    from arakne.systems import ik
    from arakne.systems.fabrik import chain_lengths_error
    from arakne.systems.frames import body_to_world

    level = {"format": 1, "terrain": {"kind": "plane", "size": 20},
             "spiders": [{"position": [0, 0], "heading": 0, "target": [0, 0],
                          "legs": {"pairs": 2, "segments": [1.0, 1.1]}}]}
    sim = make_sim(level)
    c = sim.crowd
    roots = body_to_world(c.pos, c.up, c.forward, c.root_local, c.spider)
    inner = 1.1 - 1.0
    for k, rd in enumerate((0.105, 0.13, 0.2, 2.099)):
        way = np.array([np.cos(k), -0.4, np.sin(k)])
        c.handle[k] = roots[k] + rd * way / np.linalg.norm(way)
    ik.solve_legs(c)
    miss = np.linalg.norm(c.joints[np.arange(c.n_legs), c.nbones] - c.handle, axis=1)
    assert np.linalg.norm(c.handle - roots, axis=1).min() > inner
    assert miss.max() <= c.tolerance.max()
    assert chain_lengths_error(c.joints, c.lengths).max() <= 1e-9


def test_a_two_bone_leg_folded_flat_keeps_its_knee_out_of_a_wall(make_sim):
    """level_73 (climber, bones [1.0, 1.1]): a swinging foot 4.5 cm from its root (inside the fold).

    Folded flat a two-bone chain has one pose (the knee straight behind the
    root), here through a thin wall (18.6 cm); the foot cannot be reached
    anyway, so the clearance pass opens the fold with the knee on another side.
    """
    from arakne.systems import ik
    from arakne.systems.fabrik import chain_lengths_error
    from arakne.systems.frames import body_to_world

    level = {"format": 1, "terrain": {"kind": "plane", "size": 20},
             "spiders": [{"position": [0, 0], "heading": 0, "target": [0, 0],
                          "legs": {"pairs": 2, "segments": [1.0, 1.1]}}]}
    c = make_sim(level).crowd
    roots = body_to_world(c.pos, c.up, c.forward, c.root_local, c.spider)
    handles = c.handle.copy()
    handles[0] = roots[0] + [0.02, -0.03, 0.03]
    c.handle[:] = handles
    ik.solve_legs(c)
    knee = c.joints[0, 1].copy()
    mid = roots[0] + 0.5 * (knee - roots[0])  # a thin wall across the flat fold's upper bone
    way = (knee - roots[0]) / np.linalg.norm(knee - roots[0])
    yaw = np.degrees(np.arctan2(way[0], way[2]))
    level["obstacles"] = [{"shape": "box", "center": mid.tolist(), "size": [1.0, 1.0, 0.3], "yaw": float(yaw)}]
    sim = make_sim(level)
    c = sim.crowd
    c.handle[:] = handles
    ik.solve_legs(c, sim.terrain, sim.obstacles)
    depth = ik.chain_penetration(c, c.joints, np.arange(c.n_legs), sim.terrain, sim.obstacles)
    assert depth[0] <= IK.clearance
    assert chain_lengths_error(c.joints, c.lengths).max() <= 1e-9


def test_a_climbers_target_out_of_reach_is_not_taken(make_sim, monkeypatch):
    """level_73 (climber): a foot landed on a foothold 2.77 m from its root (reach 2.1 m).

    The face search found a foothold past a gap; the step landed there and
    the planted foot was at once 67 cm out of reach.  Such a foothold is no
    target: the leg keeps its last one.
    """
    from arakne.systems import climb
    from arakne.systems.frames import body_to_world

    level = {"format": 1, "terrain": {"kind": "plane", "size": 20},
             "spiders": [{"position": [0, 0], "heading": 0, "target": [0, 5], "mover": {"climb": True},
                          "legs": {"pairs": 3, "segments": [1.0, 1.1]}}]}
    sim = make_sim(level)
    c = sim.crowd
    legs = np.arange(c.n_legs)
    before = c.target_pos.copy()
    real = climb.footholds

    def far(roots, *a):
        points, normals, hit = real(roots, *a)
        points[0] = roots[0] + [0.0, 0.0, 1.3 * c.reach[0]]  # leg 0: a foothold past a gap
        return points, normals, hit

    monkeypatch.setattr(climb, "footholds", far)
    climb.ground(c, legs, sim.terrain, sim.obstacles, 1 / 60)
    roots = body_to_world(c.pos, c.up, c.forward, c.root_local, c.spider)
    assert np.array_equal(c.target_pos[0], before[0])
    assert (np.linalg.norm(c.target_pos - roots, axis=1) <= c.reach).all()


def test_a_target_out_of_reach_past_a_sphere_is_pulled_in(make_sim):
    """level_53: a walker on a big sphere's side stretched a leg 6 cm into the sphere.

    Its target lay on the ground past the sphere's bulge, 26 cm out of the
    leg's reach: the leg, stretched straight at it, went along that line
    into the sphere (and stepped again every few frames).  A target out of
    reach whose line from the root touches a solid is pulled in.
    """
    from arakne.systems.frames import body_to_world
    from arakne.systems.grounding import cast_targets
    from arakne.systems.solids import segment_penetration

    sphere = {"shape": "sphere", "center": [0.0, -0.1, 0.0], "radius": 1.607}
    level = {"format": 1, "terrain": {"kind": "plane", "size": 20}, "obstacles": [sphere],
             "spiders": [{"position": [-1.17, 0.8], "heading": 0, "target": [-1.17, 0.8],
                          "legs": {"pairs": 4, "segments": [0.4, 0.5, 0.6, 0.7]}}]}
    sim = make_sim(level)
    c, t = sim.crowd, sim.terrain
    c.pos[0] = c.last_pos[0] = [-1.1632, 1.5338, 0.7986]  # the pose it stood in on the sphere's side
    c.up[0] = [-0.315695, 0.911921, 0.262178]
    c.forward[0] = [0.562701, -0.042550, 0.825565]
    c.up[0] /= np.linalg.norm(c.up[0])
    c.forward[0] -= np.dot(c.forward[0], c.up[0]) * c.up[0]
    c.forward[0] /= np.linalg.norm(c.forward[0])
    points, hit, _ = cast_targets(c, np.arange(c.n_legs), t, sim.obstacles)
    roots = body_to_world(c.pos, c.up, c.forward, c.root_local, c.spider)
    far = np.linalg.norm(points - roots, axis=1) > c.reach
    deep = segment_penetration(roots, points + [0, 1e-3, 0], t.heights, t.size, sim.obstacles)
    assert hit.all()
    assert not (far & (deep > 0.0)).any()
