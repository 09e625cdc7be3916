"""Regressions for faults found on random levels (issue 9): small hand-made levels.

Each test rebuilds the cause of one fault the random-level runs showed.
"""

import numpy as np

SPHERE = {"shape": "sphere", "center": [0.0, 0.77, 0.0], "radius": 0.99}


def sphere_level(pos=(2.6, 0.0), segments=(0.4, 0.5, 0.6, 0.7)):
    return {"format": 1, "terrain": {"kind": "plane", "size": 20}, "obstacles": [SPHERE],
            "spiders": [{"position": list(pos), "heading": 0, "target": list(pos),
                         "legs": {"pairs": 5, "segments": list(segments)}}]}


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
