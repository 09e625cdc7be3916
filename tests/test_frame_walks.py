"""The body follows the surface and no part of a leg goes into a solid (issue 9).

Every walk is judged from its trace, as an outside tool would: the frame
rules (up against the planted-feet plane, turn per frame, height along up,
orthonormal frame), the walk rules, and bones and feet against the solids.
"""

import judge
import numpy as np
import pytest
from helpers import ctx, level, run_records, spider

SEGMENTS = {2: [1.0, 1.3], 3: [0.6, 0.8, 0.9], 4: [0.5, 0.6, 0.6, 0.6]}
RAMP_17 = [{"shape": "ramp", "center": [0, 0.9, 0], "size": [8, 1.8, 5.9]},  # atan(1.8/5.9) = 17 deg
           {"shape": "box", "center": [0, 0.9, 5.45], "size": [8, 1.8, 5]}]
SOLIDS = {
    "bar": [{"shape": "box", "center": [0, 0.85, 0], "size": [6, 0.3, 0.4]}],
    "wall": [{"shape": "box", "center": [0, 1.5, 0], "size": [8, 3, 0.4]}],
    "stairs": [{"shape": "box", "center": [0, 0.1 + 0.1 * i, -2 + 0.8 * i], "size": [4, 0.2 + 0.2 * i, 0.8]}
               for i in range(5)],
    "yawed boxes": [{"shape": "box", "center": [0.8, 0.2, -2], "size": [1.2, 0.4, 1.2], "yaw": 30},
                    {"shape": "box", "center": [-1, 0.3, 1], "size": [1.5, 0.6, 0.8], "yaw": 45},
                    {"shape": "box", "center": [0.5, 0.15, 3], "size": [2, 0.3, 0.6], "yaw": -20}],
    "spheres": [{"shape": "sphere", "center": [0.6, 0.0, -2], "radius": 0.6},
                {"shape": "sphere", "center": [-0.7, 0.2, 1], "radius": 0.5},
                {"shape": "sphere", "center": [0.2, -0.3, 3.5], "radius": 0.8}],
    "cylinders": [{"shape": "cylinder", "center": [0.7, 0.25, -2], "radius": 0.4, "height": 0.5},
                  {"shape": "cylinder", "center": [-0.8, 0.4, 1], "radius": 0.3, "height": 0.8},
                  {"shape": "cylinder", "center": [0.3, 0.15, 3.5], "radius": 0.8, "height": 0.3}],
}


HILLS = {"kind": "noise", "size": 40, "resolution": 96, "seed": 3, "noise": {"amplitude": 1.5}}


def creature(pairs=4, bones=3, tilt=1.0, pos=(0, -7), target=(0, 6), **more):
    """A spider of ``pairs`` pairs of ``bones`` bones (:data:`SEGMENTS`) and body tilt ``tilt``."""
    return spider(pos, target, legs={"pairs": pairs, "segments": SEGMENTS[bones]}, body={"tilt": tilt}, **more)


def playground_level(pairs, bones):
    from arakne.game.level import load_level

    lv = load_level("playground")
    sp = lv.spiders[0]
    legs = sp.legs.model_copy(update={"pairs": pairs, "segments": SEGMENTS[bones]})
    return lv.model_copy(update={"spiders": [sp.model_copy(update={"legs": legs})]})


def judge_all(sim, recs, tilt=1.0):
    return (judge.all_walk_checks(recs, ctx(sim), skip_height=True)  # bones, feet and body in solids too
            + judge.frame_checks(recs, tilt=tilt, default_height=sim.specs[0].body.default_height))


@pytest.mark.slow
@pytest.mark.parametrize("pairs,bones", [(1, 3), (2, 2), (8, 4)])
def test_up_follows_a_17_degree_ramp(make_sim, pairs, bones):
    sim = make_sim(level(creature(pairs, bones), obstacles=RAMP_17))
    recs = run_records(sim, 700)
    assert judge_all(sim, recs) == []
    a = judge.arrays(recs)
    on_slope = np.abs(a["body"][:, 2]) < 1.5
    tilt = judge._angles(a["up"][on_slope], np.array([0.0, 1.0, 0.0]))
    assert np.median(tilt) == pytest.approx(17.0, abs=1.5)  # it really leans with the ramp
    assert a["forward"][on_slope, 1].mean() > 0.2  # and pitches nose-up going up
    assert a["body"][-1, 2] > 5.0


@pytest.mark.slow
@pytest.mark.parametrize("pairs,bones", [(3, 4), (6, 2)])
def test_up_follows_noise_hills(make_sim, pairs, bones):
    sim = make_sim(level(creature(pairs, bones, pos=(-8, -8), target=(8, 8)), terrain=HILLS))
    recs = run_records(sim, 1100)
    assert judge_all(sim, recs) == []
    assert np.hypot(*(sim.crowd.pos[0, [0, 2]] - 8)) < 0.6


@pytest.mark.slow
@pytest.mark.parametrize("pairs,bones", [(1, 2), (4, 3)])
def test_playground_keeps_every_frame_rule(make_sim, pairs, bones):
    sim = make_sim(playground_level(pairs, bones))
    recs = run_records(sim, 600)
    assert judge_all(sim, recs) == []


@pytest.mark.slow
def test_tilt_zero_stays_exactly_level_on_the_ramp(make_sim):
    sim = make_sim(level(creature(tilt=0.0), obstacles=RAMP_17))
    recs = run_records(sim, 600)
    assert judge_all(sim, recs, tilt=0.0) == []
    a = judge.arrays(recs)
    assert np.array_equal(a["up"], np.tile([0.0, 1.0, 0.0], (len(a["up"]), 1)))
    assert np.allclose(a["forward"], np.stack([np.sin(a["yaw"]), 0 * a["yaw"], np.cos(a["yaw"])], 1),
                       atol=1e-6)


@pytest.mark.slow
def test_half_tilt_leans_half_way(make_sim):
    sim = make_sim(level(creature(tilt=0.5), obstacles=RAMP_17))
    recs = run_records(sim, 700)
    a = judge.arrays(recs)
    on_slope = np.abs(a["body"][:, 2]) < 1.5
    tilt = judge._angles(a["up"][on_slope], np.array([0.0, 1.0, 0.0]))
    assert np.median(tilt) == pytest.approx(8.5, abs=1.0)
    assert judge.up_turn_rate(a) == [] and judge.frame_orthonormal(a) == []


@pytest.mark.slow
@pytest.mark.parametrize("name", list(SOLIDS))
def test_no_bone_or_foot_goes_into_a_solid(make_sim, name):
    sim = make_sim(level(creature(pos=(0, -6), target=(0, 7)), obstacles=SOLIDS[name]))
    recs = run_records(sim, 600)
    a = judge.arrays(recs)
    fails = judge.solid_checks(recs, sim.terrain, sim.obstacles) + judge.feet_not_in_ground(
        a, sim.terrain, sim.obstacles) + judge.gait(a) + judge.bone_lengths(a, SEGMENTS[3])
    fails += judge.feet_on_handles(a, SEGMENTS[3]) + judge.planted_slide(a) + judge.roots_fixed(a)
    fails += judge.frame_orthonormal(a) + judge.up_turn_rate(a)
    assert fails == []
    if name != "wall":
        assert a["body"][-1, 2] > 4.0 and judge.all_walk_checks(recs, ctx(sim), skip_height=True) == []


@pytest.mark.slow
def test_wall_targets_stand_in_front_of_it(make_sim):
    """Walking straight into a wall: no target (nor foot) is ever in or behind its footprint.

    The spider is blocked at the wall for most of the walk; grounding runs before the body
    stage, so in each refused frame the targets were first cast from the refused pose (its
    front roots in the wall) and are cast again from the restored one.
    """
    from arakne.systems.solids import signed_distance

    sim = make_sim(level(creature(pos=(0, -6), target=(0, 7), mover={"navigate": False}), obstacles=SOLIDS["wall"]))
    c = sim.crowd
    worst, blocked = 0.0, 0
    for _ in range(400):
        sim.step()
        worst = min(worst, signed_distance(c.target_pos, sim.terrain.heights, sim.terrain.size,
                                           sim.obstacles).min())
        assert (c.target_pos[:, 2] < -0.2 + 1e-6).all()  # never in (or behind) the wall's footprint
        assert (c.handle[:, 2] < -0.2 + 1e-6).all()
        blocked += int(c.blocked[0])
    assert worst > -0.01 and c.blocked[0] and blocked > 100


@pytest.mark.slow
def test_a_refused_move_recasts_only_the_blocked_spiders(make_sim, monkeypatch):
    """Two spiders, one walking into the wall: only its targets are cast again, in one batch."""
    from arakne.systems import body, foot_targets

    sim = make_sim(level(creature(pos=(0, -6), target=(0, 7), mover={"navigate": False}),
                         creature(pos=(8, -6), target=(8, 7), mover={"navigate": False}), obstacles=SOLIDS["wall"]))
    calls = []
    real = foot_targets.recast_refused
    monkeypatch.setattr(body, "recast_refused",
                        lambda crowd, spiders, *a: calls.append(spiders.tolist()) or real(crowd, spiders, *a))
    for _ in range(250):
        sim.step()
    assert sim.crowd.blocked.tolist() == [True, False]
    assert calls and all(c == [0] for c in calls)  # one call a refused frame, for spider 0 alone


@pytest.mark.slow
def test_feet_lead_with_the_body_velocity(make_sim):
    """Walking straight at full speed, the planted feet stand around their rest points, not behind."""
    from arakne.systems.frames import world_to_body

    sim = make_sim(level(creature(pos=(0, -20), target=(0, 25)), size=60))
    c = sim.crowd
    lag = []
    for f in range(400):
        sim.step()
        if f > 120:
            local = world_to_body(c.pos, c.up, c.forward, c.handle, c.spider)
            lag.append((local[:, 2] - c.rest_local[:, 2])[~c.stepping].mean())
    assert abs(np.mean(lag)) < 0.15  # without the lead the feet trail by about a step gap


def test_a_fast_turn_on_the_spot_leaves_no_foot_behind(make_sim):
    data = level(creature(pos=(0, 0), target=(0, -0.5), mover={"turn_speed": 0}))
    data["spiders"][0]["heading"] = 0
    sim = make_sim(data)  # the target is behind it: it turns 180 degrees at once, on the spot
    c = sim.crowd
    worst = []
    for f in range(90):
        sim.step()
        worst.append(np.linalg.norm(c.handle - c.target_pos, axis=1).max())
    assert worst[-1] < 0.6  # every foot caught up with its target
    assert max(worst[30:]) < 1.0


@pytest.mark.slow
@pytest.mark.parametrize("pairs,bones", [(1, 3), (2, 3), (3, 3), (1, 2), (2, 4)])
def test_few_legs_walk_like_a_creature(make_sim, pairs, bones):
    """1 to 3 pairs, walking and turning: knees up, first bones sloping, feet either side, body supported."""
    sim = make_sim(level(creature(pairs, bones, pos=(0, -6), target=(4, 5))))
    recs = run_records(sim, 480)
    assert judge.pose_checks(recs) == []
    assert judge_all(sim, recs) == []
    a = judge.arrays(recs)
    assert np.hypot(*(a["body"][-1, [0, 2]] - [4, 5])) < 1.0  # it got there (11.7 m, slowing at the end)


@pytest.mark.parametrize("pairs", [1, 2, 3])
def test_few_legs_stand_like_a_creature(make_sim, pairs):
    sim = make_sim(level(creature(pairs, 3, pos=(0, -6), target=(0, -6))))  # its target is where it stands
    recs = run_records(sim, 60)
    assert judge.pose_checks(recs, max_first_bone_deg=45.0) == []
    a = judge.arrays(recs)
    assert not a["stepping"][-1].any()
    local = judge._body_local(a, a["joints"])[-1]
    slope = np.degrees(np.arctan2(local[:, 1, 1] - local[:, 0, 1],
                                  np.hypot(*(local[:, 1] - local[:, 0])[:, [0, 2]].T)))
    assert slope.min() > 20.0  # the knees are up, not flat: a spider's stance
