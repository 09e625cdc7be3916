"""Creatures of any build (``legs.rig``) and travel off the body's forward (``mover.facing``)."""

from __future__ import annotations

import copy
import json
import math

import numpy as np
import pytest
from helpers import run_cli, run_records, write_level
from judge import all_walk_checks, arrays, bone_lengths, gait_over, lift_offs, planted_slide, roots_fixed

from arakne.game.errors import UserError
from arakne.game.level import load_level, parse_level
from arakne.systems.layout import rig_neighbours

DT = 1 / 60
MENAGERIE = load_level("menagerie")
NAMES = ["ant", "crab", "centipede", "quadruped", "biped"]  # the menagerie's spiders, in order


def menagerie_data() -> dict:
    return json.loads(json.dumps(MENAGERIE.model_dump(mode="json")))


def one_creature(name: str, **mover) -> dict:
    """A level of the menagerie's hills with that one creature on it, walking to its own target."""
    data = menagerie_data()
    sp = data["spiders"][NAMES.index(name)]
    sp["mover"].update(mover)
    data["spiders"] = [sp]
    return data


def leg(root, rest, segments, pole) -> dict:
    return {"root": list(root), "rest": list(rest), "segments": list(segments), "pole": list(pole)}


def side_leg(x, z, segments=(0.5, 0.5, 0.5), h=0.5) -> dict:
    s = 1.0 if x > 0 else -1.0
    return leg([x, 0, z], [x + s * 0.7, -h, z], segments, [x + s * 0.5, 0.7, z])


def rig_level(rig, **legs) -> dict:
    return {"format": 1, "terrain": {"kind": "plane", "size": 30},
            "spiders": [{"position": [0, -8], "target": [0, 8], "body": {"default_height": 0.5},
                         "legs": {"rig": rig, **legs}}]}


# -- pairs and neighbours from the layout ----------------------------------------------

def test_neighbours_of_a_pair_layout_rig_are_the_pair_major_ones():
    roots = np.array([[s * 0.4, 0.0, 0.6 - 0.4 * k] for k in range(4) for s in (1, -1)])
    opp, front, back = rig_neighbours(roots)
    i = np.arange(8)
    assert opp.tolist() == (i ^ 1).tolist()
    assert front.tolist() == np.where(i >= 2, i - 2, -1).tolist()
    assert back.tolist() == np.where(i + 2 < 8, i + 2, -1).tolist()


def test_neighbours_of_odd_and_asymmetric_builds():
    # 3 legs on the left, 2 on the right (only the front ones mirror), a tail on the centre line,
    # listed in no particular order
    roots = np.array([[0.4, 0, -0.5], [-0.4, 0, 0.5], [0.0, 0, -1.0], [0.4, 0, 0.5], [0.4, 0, 0.0],
                      [-0.5, 0, -0.2]])
    opp, front, back = rig_neighbours(roots)
    assert opp.tolist() == [-1, 3, -1, 1, -1, -1]
    assert front.tolist() == [4, -1, -1, -1, 3, 1]  # left: 3 (front), 4, 0; right: 1, 5; centre: 2
    assert back.tolist() == [-1, 5, -1, 4, 0, -1]
    one = rig_neighbours([[0.3, 0, 0]])
    assert [a.tolist() for a in one] == [[-1], [-1], [-1]]


def test_menagerie_builds_get_their_own_neighbours(make_sim):
    sim = make_sim(MENAGERIE)
    c = sim.crowd
    assert c.leg_count.tolist() == [6, 8, 32, 4, 2]
    for s, sp in enumerate(sim.specs):
        r = slice(int(c.leg_start[s]), int(c.leg_start[s] + c.leg_count[s]))
        opp, front, back = rig_neighbours([lg.root for lg in sp.legs.rig])
        for got, want in ((c.opp[r], opp), (c.front[r], front), (c.back[r], back)):
            assert (got - r.start).tolist() == np.where(want >= 0, want, -1 - r.start).tolist()
        assert c.nbones[r].tolist() == [len(lg.segments) for lg in sp.legs.rig]
        assert np.allclose(c.root_local[r], [lg.root for lg in sp.legs.rig])
        assert np.allclose(c.root_local[r] + c.pole_local[r], [lg.pole for lg in sp.legs.rig])
    assert math.isclose(c.facing[1], math.pi / 2)


def test_a_pair_spider_after_an_odd_rig_keeps_its_pairs(make_sim):
    rig = [side_leg(0.4, 0.4), side_leg(-0.4, 0.4), side_leg(0.4, -0.4)]
    data = rig_level(rig)
    data["spiders"].append({"position": [5, -8], "legs": {"pairs": 2}})
    c = make_sim(parse_level(data)).crowd
    assert c.leg_start.tolist() == [0, 3]
    assert c.opp[3:].tolist() == [4, 3, 6, 5] and c.front[3:].tolist() == [-1, -1, 3, 4]
    assert c.opp[:3].tolist() == [1, 0, -1] and c.front[:3].tolist() == [-1, -1, 0]


# -- level checks ------------------------------------------------------------------------

@pytest.mark.parametrize("change, path", [
    (lambda rig: rig[3].update(segments=[]), "spiders[0].legs.rig[3].segments"),
    (lambda rig: rig[3].update(segments=[0.4, -1.0]), "spiders[0].legs.rig[3].segments[1]"),
    (lambda rig: rig[2].update(root=[0.1, 0.2]), "spiders[0].legs.rig[2].root"),
    (lambda rig: rig[1].pop("pole"), "spiders[0].legs.rig[1].pole"),
    (lambda rig: rig[1].update(rots=[0, 0, 0]), "spiders[0].legs.rig[1].rots"),
    (lambda rig: rig[4].update(rest=[3.0, -0.35, 0.0]), "spiders[0].legs.rig[4]"),
    (lambda rig: rig.extend(copy.deepcopy(rig) * 6), "spiders[0].legs.rig"),
    (lambda rig: rig.clear(), "spiders[0].legs.rig"),
])
def test_a_bad_rig_is_one_error_line_naming_its_path(tmp_path, capsys, change, path):
    data = menagerie_data()
    change(data["spiders"][0]["legs"]["rig"])
    code, out, err = run_cli(["validate", write_level(tmp_path, data)], capsys)
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and f": {path}: " in lines[0], err


def test_facing_is_in_degrees_within_a_turn(capsys, tmp_path):
    data = menagerie_data()
    data["spiders"][1]["mover"]["facing"] = 270
    code, _, err = run_cli(["validate", write_level(tmp_path, data)], capsys)
    assert code == 2 and "spiders[1].mover.facing: must be from -180 to 180 (got 270)" in err


def test_schema_shows_the_rig_and_facing(capsys):
    code, out, _ = run_cli(["schema"], capsys)
    defs = json.loads(out)["$defs"]
    assert code == 0
    assert set(defs["RigLegSpec"]["required"]) == {"root", "rest", "segments", "pole"}
    rig = defs["LegsSpec"]["properties"]["rig"]["anyOf"][0]
    assert rig["minItems"] == 1 and rig["maxItems"] == 32
    assert defs["MoverSpec"]["properties"]["facing"]["maximum"] == 180


def test_spawn_takes_a_rig_and_names_a_bad_one(make_sim):
    sim = make_sim(parse_level({"format": 1, "terrain": {"kind": "plane", "size": 30}, "spiders": []}))
    sp = menagerie_data()["spiders"][3]
    sid = sim.spawn(sp)
    assert sim.crowd.leg_count[sim.row_of(sid)] == 4
    sim.step(DT)
    bad = copy.deepcopy(sp)
    bad["legs"]["rig"][2]["segments"] = "long"
    with pytest.raises(UserError) as err:
        sim.spawn(bad)
    assert "legs.rig[2].segments" in str(err.value)


# -- facing --------------------------------------------------------------------------------

def test_arrive_turns_the_body_facing_off_the_way_it_travels():
    from arakne.systems.arrive import arrive

    pos = np.zeros((3, 3))
    target = np.array([[5.0, 0.0], [5.0, 0.0], [0.0, -5.0]])
    facing = np.radians([90.0, -90.0, 180.0])
    one = np.ones(3)
    yaw = np.zeros(3)
    for _ in range(30):
        before = pos[:, [0, 2]].copy()
        xz, yaw, speed, _ = arrive(pos, yaw, target, np.ones(3, bool), 2 * one, 3 * one, 0.1 * one,
                                   0 * one, DT, facing=facing)  # turn at once
        pos[:, 0], pos[:, 2] = xz[:, 0], xz[:, 1]
    # toward +x (heading 90 deg): forward 90 deg behind it is yaw 0, 90 deg ahead is yaw 180;
    # toward -z (heading 180 deg) with facing 180: backwards, yaw 0
    assert np.allclose(np.abs(np.degrees(yaw)), [0.0, 180.0, 0.0], atol=1e-9)
    move = pos[:, [0, 2]] - before
    assert np.allclose(move / np.linalg.norm(move, axis=1, keepdims=True),
                       target / np.linalg.norm(target, axis=1, keepdims=True))
    assert np.all(speed > 1.0)
    xz0, yaw0, _, _ = arrive(pos, yaw, target, np.ones(3, bool), 2 * one, 3 * one, 0.1 * one,
                             np.radians(180.0) * one, DT)
    xz1, yaw1, _, _ = arrive(pos, yaw, target, np.ones(3, bool), 2 * one, 3 * one, 0.1 * one,
                             np.radians(180.0) * one, DT, facing=np.zeros(3))
    assert np.array_equal(xz0, xz1) and np.array_equal(yaw0, yaw1)  # facing 0 is the plain walk, bit for bit


# -- + and - on a rig ------------------------------------------------------------------------

def test_plus_and_minus_on_a_rig_add_and_take_the_rearmost_pair(make_sim):
    sim = make_sim(MENAGERIE)
    ant = sim.ids[0]
    rig = sim.specs[0].legs.rig
    assert sim.set_pairs(ant, 4) == 4
    new = sim.specs[0].legs.rig
    assert len(new) == 8 and new[:6] == rig
    assert new[6].root == [0.15, 0.0, -0.6] and new[7].root == [-0.15, 0.0, -0.6]  # one spacing (0.3 m) back
    assert new[6].rest[2] == pytest.approx(rig[4].rest[2] - 0.3) and new[7].segments == rig[5].segments
    assert sim.crowd.leg_count[0] == 8
    assert sim.set_pairs(ant, 2) == 2 and sim.specs[0].legs.rig == rig[:4]
    assert sim.set_pairs(sim.ids[4], 1) == 1 and len(sim.specs[4].legs.rig) == 2
    odd = make_sim(parse_level(rig_level([side_leg(0.4, 0.4), side_leg(-0.4, 0.4), side_leg(0.4, -0.4)])))
    assert odd.set_pairs(odd.ids[0], 3) == 3  # the lone rear leg is copied with its mirror
    roots = [lg.root for lg in odd.specs[0].legs.rig]
    assert roots[3:] == [[0.4, 0.0, -1.2], [-0.4, 0.0, -1.2]]
    assert odd.set_pairs(odd.ids[0], 1) == 1 and [lg.root for lg in odd.specs[0].legs.rig] == roots[:2]
    for _ in range(3):
        odd.step(DT)


def test_pairs_override_grows_every_rig(make_sim):
    sim = make_sim(MENAGERIE, pairs=5)
    assert sim.crowd.leg_count.tolist() == [10, 10, 10, 10, 10]


# -- the inspector edits a rig per leg --------------------------------------------------------

def test_the_inspector_edits_one_leg_of_a_rig(make_sim):
    from arakne.game.inspector.model import Inspector, Rejected

    sim = make_sim(MENAGERIE)
    ins = Inspector(sim)
    assert [p.key for p in ins.sections["rig"]] == ["root", "rest", "segments", "pole"]
    assert "rig" not in [p.key for p in ins.sections["legs"]]
    assert ins.rig_legs(3) == 4 and ins.rig_legs(0) == 6
    ins.set("rig.pole", [0.38, -0.4, -1.9], 3, 0)  # the front left knee now bends back
    r = int(sim.crowd.leg_start[3])
    assert np.allclose(sim.crowd.root_local[r] + sim.crowd.pole_local[r], [0.38, -0.4, -1.9])
    ins.set("rig.segments", [0.6, 0.6, 0.2], 3, 1)  # one leg of three bones among legs of two
    assert sim.crowd.nbones[r:r + 4].tolist() == [2, 3, 2, 2]
    got = ins.set("rig.rest", [3.0, -0.85, 0.75], 3, 0)  # out of reach: stopped at the limit
    assert got[0] < 1.0 and ins.message.startswith("legs.rig[0].rest: stopped at the limit")
    with pytest.raises(Rejected):
        ins.value("rig.root", 3, 9)
    saved = ins.tuned_level()
    assert saved.spiders[3].legs.rig[1].segments == [0.6, 0.6, 0.2]
    for _ in range(3):
        sim.step(DT)


# -- walks -------------------------------------------------------------------------------------

def test_an_asymmetric_rig_of_mixed_bones_keeps_its_own_gait_and_bones(make_sim):
    """Three legs left, two right (one of two bones), a tail: every rule that holds leg by leg."""
    rig = [side_leg(0.4, 0.5), side_leg(-0.4, 0.5), side_leg(0.4, 0.0, (0.8, 0.8)), side_leg(0.4, -0.5),
           side_leg(-0.45, -0.3), leg([0.0, 0.0, -0.7], [0.0, -0.5, -1.3], [0.5, 0.5, 0.5], [0.0, 0.7, -1.0])]
    sim = make_sim(parse_level(rig_level(rig, step_gap=0.3)))
    recs = run_records(sim, 240)
    sp = recs[-1]["spiders"][0]
    assert [len(j) for j in sp["joints"]] == [4, 4, 3, 4, 4, 4]
    assert np.hypot(sp["body"][0], sp["body"][2] + 8) > 3.0  # it walked
    opp, front, _ = rig_neighbours([lg["root"] for lg in rig])
    three = [i for i in range(6) if i != 2]
    a = arrays([{"spiders": [{**s, "joints": [s["joints"][i] for i in three],
                              "handles": [s["handles"][i] for i in three],
                              "stepping": [s["stepping"][i] for i in three]}]} for s in
                (r["spiders"][0] for r in recs)])
    assert bone_lengths(a, [0.5, 0.5, 0.5]) == [] and roots_fixed(a) == []
    full = {"stepping": np.array([r["spiders"][0]["stepping"] for r in recs]),
            "handles": np.array([r["spiders"][0]["handles"] for r in recs])}
    assert gait_over(full, opp, front) == [] and planted_slide(full) == []
    assert full["stepping"].any(axis=0).all()  # every leg steps
    knee = np.array([r["spiders"][0]["joints"][2] for r in recs])
    assert np.allclose(np.linalg.norm(np.diff(knee, axis=1), axis=2), 0.8, rtol=1e-3)


@pytest.mark.slow
@pytest.mark.parametrize("name", NAMES)
def test_every_creature_walks_to_its_target_on_hills(make_sim, name):
    sim = make_sim(parse_level(one_creature(name)))
    target = np.array(sim.specs[0].target)
    recs, frames = [], 0
    while frames < 60 * 40:
        recs += run_records(sim, 60)
        frames += 60
        if np.hypot(*(sim.crowd.pos[0, [0, 2]] - target)) < sim.specs[0].mover.stop_distance + 0.05:
            break
    dist = float(np.hypot(*(sim.crowd.pos[0, [0, 2]] - target)))
    assert dist < sim.specs[0].mover.stop_distance + 0.05, f"{name} stopped {dist:.2f} m from its target"
    fails = all_walk_checks(recs, {"spec": sim.specs[0], "terrain": sim.terrain, "obstacles": sim.obstacles})
    assert fails == [], f"{name}: {fails}"
    a = arrays(recs)
    assert a["stepping"].any(axis=0).all(), f"{name}: a leg never stepped"
    assert not a["blocked"].any()


def test_the_centipedes_gait_is_a_wave_from_front_to_back(make_sim):
    """On its hills, each leg of the menagerie's centipede lifts a share of its cycle after the leg in
    front of it on its side (its own neighbours from the rig), never with it and never half a cycle off
    (the alternating walk)."""
    sim = make_sim(parse_level(one_creature("centipede")))
    assert sim.specs[0].gait.order == "wave"
    a = arrays(run_records(sim, 480))
    opp, front, _ = rig_neighbours([lg.root for lg in sim.specs[0].legs.rig])
    assert gait_over(a, opp, front) == []
    lifts = lift_offs(a)[120:]
    lags = []
    for j in np.flatnonzero(front >= 0):
        tj, tf = np.flatnonzero(lifts[:, j]), np.flatnonzero(lifts[:, front[j]])
        assert len(tj) >= 3 and len(tf) >= 2, f"leg {j} barely stepped"
        period = np.median(np.diff(tj))
        lags.append(np.median([(t - tf[tf < t][-1]) / period for t in tj if (tf < t).any()]))
    lags = np.array(lags)
    assert ((lags > 0.1) & (lags < 0.46)).all(), np.round(lags, 2)


@pytest.mark.slow
def test_the_crab_walks_sideways_within_10_degrees(make_sim):
    sim = make_sim(parse_level(one_creature("crab")))
    recs = run_records(sim, 60 * 12)
    a = arrays(recs)
    step = np.diff(a["body"][:, [0, 2]], axis=0)
    moving = np.hypot(step[:, 0], step[:, 1]) > 0.2 * DT  # at 0.2 m/s or more
    travel = np.arctan2(step[:, 0], step[:, 1])
    off = np.degrees((travel - a["yaw"][1:] + np.pi) % (2 * np.pi) - np.pi)  # travel heading - body heading
    assert moving.sum() > 300
    assert np.abs(off[moving] - 90.0).max() <= 10.0, np.abs(off[moving] - 90.0).max()


def test_despawning_a_rig_keeps_the_others_neighbours(make_sim):
    data = menagerie_data()
    sim = make_sim(parse_level({"format": 1, "terrain": {"kind": "plane", "size": 40}, "spiders": []}))
    odd = rig_level([side_leg(0.4, 0.4), side_leg(-0.4, 0.4), side_leg(0.4, -0.4)])["spiders"][0]
    ids = [sim.spawn(dict(odd, position=[-8, 0])), sim.spawn(dict(data["spiders"][1], position=[0, 0])),
           sim.spawn({"position": [8, 0], "legs": {"pairs": 2}})]
    sim.step(DT)
    sim.despawn(ids[0])
    c = sim.crowd
    assert c.leg_count.tolist() == [8, 4] and c.leg_start.tolist() == [0, 8]
    assert c.opp.tolist() == (np.arange(12) ^ 1).tolist()
    assert c.front[8:].tolist() == [-1, -1, 8, 9] and c.front[:8].tolist() == [-1, -1, 0, 1, 2, 3, 4, 5]
    for _ in range(3):
        sim.step(DT)


@pytest.mark.slow
def test_crabs_crossing_keep_apart_and_sideways(make_sim):
    """Two crabs walking sideways at each other: the avoidance bends their ways, the bodies stay 90 degrees off."""
    from judge import bodies_apart

    crab = menagerie_data()["spiders"][1]
    data = one_creature("crab")
    data["spiders"] = [dict(crab, position=[0.0, -6.0], target=[0.3, 6.0]),
                       dict(crab, position=[0.3, 6.0], target=[0.0, -6.0], heading=180)]
    sim = make_sim(parse_level(data))
    goals = np.array([sp["target"] for sp in data["spiders"]])
    recs = []
    while len(recs) < 60 * 40 and np.hypot(*(sim.crowd.pos[:, [0, 2]] - goals).T).max() > 0.4:
        recs += run_records(sim, 60)
    b = sim.specs[0].body
    assert bodies_apart(recs, [[b.width, b.thickness, b.length]] * 2) == []
    for s in range(2):
        a = arrays(recs, s)
        step = np.diff(a["body"][:, [0, 2]], axis=0)
        moving = np.hypot(step[:, 0], step[:, 1]) > 0.2 * DT
        off = np.degrees((np.arctan2(step[:, 0], step[:, 1]) - a["yaw"][1:] + np.pi) % (2 * np.pi) - np.pi)
        assert np.median(np.abs(off[moving] - 90.0)) < 10.0
        assert np.hypot(*(a["body"][-1, [0, 2]] - goals[s])) < 0.4


def test_a_one_legged_rig_hops_along(make_sim):
    """The fewest legs a rig has: one, on the centre line, with no pair and no neighbour."""
    sim = make_sim(parse_level(rig_level([leg([0, 0, 0], [0, -0.5, 0.1], [0.5, 0.5], [0, -0.2, 1.0])],
                                         step_gap=0.3)))
    recs = run_records(sim, 180)
    a = arrays(recs)
    assert a["stepping"].any() and np.isfinite(a["joints"]).all()
    assert bone_lengths(a, [0.5, 0.5]) == [] and roots_fixed(a) == [] and planted_slide(a) == []
    assert a["body"][-1, 2] > -7.0  # it moved toward its target


@pytest.mark.slow
def test_the_crab_goes_round_a_wall_sideways(make_sim):
    """The planned way round a wall is walked sideways too, with every walk rule holding."""
    crab = menagerie_data()["spiders"][1]
    sim = make_sim(parse_level({"format": 1, "terrain": {"kind": "plane", "size": 30},
                                "obstacles": [{"shape": "box", "center": [0, 1.0, 0], "size": [6, 2, 0.5]}],
                                "spiders": [dict(crab, position=[0.5, -6], target=[0, 6])]}))
    recs = []
    while len(recs) < 60 * 40 and np.hypot(*(sim.crowd.pos[0, [0, 2]] - [0, 6])) > 0.4:
        recs += run_records(sim, 60)
    assert len(recs[0]["spiders"][0]["path"]) >= 2  # a way round, not straight through
    a = arrays(recs)
    assert np.hypot(*(a["body"][-1, [0, 2]] - [0, 6])) <= 0.4 and not a["blocked"].any()
    step = np.diff(a["body"][:, [0, 2]], axis=0)
    moving = np.hypot(step[:, 0], step[:, 1]) > 0.2 * DT
    off = np.degrees((np.arctan2(step[:, 0], step[:, 1]) - a["yaw"][1:] + np.pi) % (2 * np.pi) - np.pi)
    assert np.abs(off[moving] - 90.0).max() <= 10.0
    assert all_walk_checks(recs, {"spec": sim.specs[0], "terrain": sim.terrain, "obstacles": sim.obstacles}) == []


def test_legs_are_named_by_side_and_place():
    from arakne.game.rig import leg_labels

    assert leg_labels([[0.5, 0, 0.6], [-0.5, 0, 0.6], [0.5, 0, 0.0], [-0.5, 0, 0.0]]) == ["L1", "R1", "L2", "R2"]
    assert leg_labels([[0.4, 0, -0.5], [-0.4, 0, 0.5], [0.0, 0, -1.0], [0.4, 0, 0.5]]) == ["L2", "R1", "C1", "L1"]


def test_a_sideways_walker_keeps_room_for_the_feet_on_its_travelling_side(make_sim):
    from arakne.systems.navigate import stand_room

    data = one_creature("crab")
    data["spiders"].append(dict(data["spiders"][0], position=[6.0, -10.0], mover={"facing": 0}))
    sim = make_sim(parse_level(data))
    rest = sim.crowd.rest_local[:8]
    side, ahead = np.abs(rest[:, 0]).max(), np.abs(rest[:, 2]).max()
    assert side - ahead > 0.4  # the crab's feet reach further sideways than forward
    assert stand_room(sim.crowd, 0) - stand_room(sim.crowd, 1) == pytest.approx(side - ahead)
