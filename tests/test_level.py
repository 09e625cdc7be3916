"""Level format 1: loading, strict validation, errors, schema, leg layout."""

from __future__ import annotations

import json
import math
import os

import numpy as np
import pytest

from helpers import level
from helpers import write_level as write
from arakne.game.errors import UserError
from arakne.game.level import (
    BoxSpec,
    Level,
    LegsSpec,
    SpiderSpec,
    check_level,
    level_schema,
    level_to_dict,
    load_level,
    parse_level,
    shipped_levels,
    validate_all,
    validate_data,
)
from arakne.systems.layout import pole_offsets, rest_layout

MINIMAL = {"format": 1, "terrain": {"kind": "plane"}}


def spider(**fields):
    """The minimal level with one spider of exactly these fields."""
    return level(size=None, spiders=[fields])


def first_error(data, file="x.json") -> UserError:
    with pytest.raises(UserError) as info:
        parse_level(data, file)
    return info.value


# --------------------------------------------------------------------------
# defaults and shipped levels
# --------------------------------------------------------------------------


def test_defaults_fill_in():
    lv = parse_level(MINIMAL)
    assert lv.name == "Untitled"
    assert lv.terrain.size == 40.0 and lv.terrain.resolution == 128 and lv.terrain.seed == 0
    assert lv.terrain.noise.octaves == 4 and lv.terrain.noise.offset == [0.0, 0.0]
    assert lv.obstacles == [] and lv.targets == [] and lv.patrol is False
    assert len(lv.spiders) == 1
    sp = lv.spiders[0]
    assert sp.position == [0.0, 0.0] and sp.heading == 0.0 and sp.target is None
    assert (sp.body.width, sp.body.length, sp.body.thickness, sp.body.default_height) == (1.0, 1.4, 0.3, 0.6)
    assert sp.legs.pairs == 4 and sp.legs.segments == [0.6, 0.8, 0.9]
    assert sp.legs.pole_delta == [0.5, 1.5, 0.0] and sp.legs.iterations == 10
    assert sp.mover.turn_speed == 180.0 and sp.mover.stop_distance <= sp.mover.slow_distance
    assert lv.source is None


def test_defaults_are_not_shared():
    a, b = parse_level(MINIMAL), parse_level(MINIMAL)
    a.spiders[0].legs.segments.append(1.0)
    assert b.spiders[0].legs.segments == [0.6, 0.8, 0.9]


def test_ints_accepted_as_floats():
    lv = parse_level(spider(position=[1, -2], heading=90))
    assert lv.spiders[0].position == [1.0, -2.0]
    assert all(isinstance(v, float) for v in lv.spiders[0].position)


def test_name_defaults_to_file_stem(tmp_path):
    path = write(tmp_path, json.dumps(MINIMAL), "my_hill.json")
    lv = load_level(path)
    assert lv.name == "my_hill"
    assert lv.source == str(path)


def test_shipped_levels_listed():
    names = shipped_levels()
    assert "playground" in names and "procedural" in names
    assert names == sorted(names)


@pytest.mark.parametrize("name", shipped_levels())
def test_every_shipped_level_validates(name):
    assert validate_all(name) == []
    lv = load_level(name)
    assert lv.source and lv.source.endswith(f"{name}.json")
    assert lv.spiders and lv.name


def test_shipped_level_contents():
    pg = load_level("playground")
    assert pg.terrain.kind == "plane" and pg.terrain.size == 40
    shapes = {o.shape for o in pg.obstacles}
    assert {"box", "ramp", "sphere", "cylinder"} <= shapes
    assert any(isinstance(o, BoxSpec) and math.isclose(o.center[1] + o.size[1] / 2, 0.35) for o in pg.obstacles)
    assert pg.targets
    pr = load_level("procedural")
    assert pr.terrain.kind == "noise"
    assert pr.patrol is True and pr.targets


def test_shipped_name_with_json_suffix():
    assert load_level("playground.json").name == load_level("playground").name


def test_existing_file_wins_over_shipped_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    write(tmp_path, json.dumps(level(size=None, name="Mine")), "playground")
    assert load_level("playground").name == "Mine"


def test_round_trip():
    lv = load_level("playground")
    data = level_to_dict(lv)
    json.dumps(data, allow_nan=False)
    assert "source" not in data
    again = parse_level(data)
    assert again.model_dump() == lv.model_dump()


# --------------------------------------------------------------------------
# error format and strictness
# --------------------------------------------------------------------------


def test_error_string_format_exact():
    err = first_error(level(terrain={"kind": "noise", "size": "40"}), "levels/x.json")
    assert str(err) == "levels/x.json: terrain.size: expected a number (got \"40\")"
    assert err.file == "levels/x.json" and err.path == "terrain.size" and err.got == "40"


def test_unknown_key_with_suggestion():
    err = first_error(spider(legs={"pairz": 3}), "levels/x.json")
    assert str(err) == "levels/x.json: spiders[0].legs.pairz: unknown key; did you mean 'pairs'? (got 3)"


def test_unknown_top_level_key_hides_implied_missing():
    errs = validate_data({"format": 1, "terain": {"kind": "plane"}}, "x.json")[1]
    assert [e.path for e in errs] == ["terain"]
    assert "did you mean 'terrain'?" in errs[0].message


def test_unknown_key_without_close_match_lists_keys():
    err = first_error(level(size=None, zzzzzz=1))
    assert err.path == "zzzzzz" and "terrain" in err.message


def test_source_is_not_a_json_key():
    err = first_error(level(size=None, source="elsewhere.json"))
    assert err.path == "source" and "unknown key" in err.message


@pytest.mark.parametrize(
    "data, path",
    [
        ({"terrain": {"kind": "plane"}}, "format"),
        ({"format": 1}, "terrain"),
        ({"format": 1, "terrain": {}}, "terrain.kind"),
        (level(size=None, obstacles=[{"center": [0, 0, 0]}]), "obstacles[0].shape"),
        (level(size=None, obstacles=[{"shape": "sphere", "center": [0, 0, 0]}]), "obstacles[0].radius"),
    ],
)
def test_missing_required_key(data, path):
    err = first_error(data)
    assert err.path == path
    assert err.message.startswith("missing required key")


@pytest.mark.parametrize(
    "data, path, message",
    [
        (level(terrain={"kind": "plane", "size": True}), "terrain.size", "expected a number"),
        (level(terrain={"kind": "plane", "size": None}), "terrain.size", "expected a number"),
        (level(terrain={"kind": "noise", "noise": {"octaves": 2.0}}), "terrain.noise.octaves", "expected an integer"),
        (level(terrain={"kind": "noise", "seed": "1"}), "terrain.seed", "expected an integer"),
        (spider(legs={"pairs": True}), "spiders[0].legs.pairs", "expected an integer"),
        (spider(legs={"segments": [0.6, "0.8", 0.9]}), "spiders[0].legs.segments[1]", "expected a number"),
        (level(size=None, patrol=1), "patrol", "expected true or false"),
        (level(size=None, name=3), "name", "expected a string"),
        (level(size=None, spiders={}), "spiders", "expected a list"),
        (level(terrain=[]), "terrain", "expected an object"),
        (level(size=None, obstacles=[3]), "obstacles[0]", "expected an object"),
        (spider(position=[1]), "spiders[0].position", "expected a list of 2 numbers"),
        (spider(position="a"), "spiders[0].position", "expected a list of 2 numbers"),
        (level(size=None, targets=[[1, 2, 3]]), "targets[0]", "expected a list of 2 numbers"),
        (level(size=None, obstacles=[{"shape": "box", "center": [0, 0], "size": [1, 1, 1]}]), "obstacles[0].center", "expected a list of 3 numbers"),
        (level(terrain={"kind": "plan"}), "terrain.kind", "expected 'plane', 'noise' or 'heightmap'; did you mean 'plane'?"),
        (level(size=None, obstacles=[{"shape": "boxx"}]), "obstacles[0].shape", "unknown shape; did you mean 'box'?"),
        (level(size=None, format=True), "format", "expected the integer 1"),
        (level(size=None, format=1.0), "format", "expected the integer 1"),
    ],
)
def test_wrong_types(data, path, message):
    err = first_error(data)
    assert err.path == path
    assert err.message == message


def test_bad_format_version():
    err = first_error(level(size=None, format=2))
    assert err.path == "format" and "format 1" in err.message and err.got == 2
    # a file of another version gives one error, not a cascade
    assert len(validate_data({"format": 2, "whatever": 1}, "x")[1]) == 1


@pytest.mark.parametrize(
    "data, path",
    [
        (level(terrain={"kind": "noise", "resolution": 1}), "terrain.resolution"),
        (level(terrain={"kind": "noise", "resolution": 2000}), "terrain.resolution"),
        (spider(legs={"pairs": 0}), "spiders[0].legs.pairs"),
        (spider(legs={"pairs": 100}), "spiders[0].legs.pairs"),
        (spider(legs={"iterations": 0}), "spiders[0].legs.iterations"),
        (spider(legs={"tolerance": 0}), "spiders[0].legs.tolerance"),
        (spider(legs={"segments": []}), "spiders[0].legs.segments"),
        (spider(legs={"segments": [0.3] * 9}), "spiders[0].legs.segments"),
        (spider(legs={"segments": [0.6, 0.8, -0.9]}), "spiders[0].legs.segments[2]"),
        (level(terrain={"kind": "noise", "noise": {"octaves": 0}}), "terrain.noise.octaves"),
        (level(terrain={"kind": "noise", "noise": {"octaves": 13}}), "terrain.noise.octaves"),
        (level(terrain={"kind": "plane", "size": 0}), "terrain.size"),
        (spider(body={"width": -1}), "spiders[0].body.width"),
        (spider(mover={"move_speed": -1}), "spiders[0].mover.move_speed"),
        (spider(mover={"slow_distance": 0}), "spiders[0].mover.slow_distance"),
        (spider(mover={"turn_speed": -5}), "spiders[0].mover.turn_speed"),
        (level(size=None, obstacles=[{"shape": "sphere", "center": [0, 0, 0], "radius": 0}]), "obstacles[0].radius"),
        (level(size=None, obstacles=[{"shape": "cylinder", "center": [0, 0, 0], "radius": 1, "height": 0}]), "obstacles[0].height"),
        (level(size=None, obstacles=[{"shape": "ramp", "center": [0, 0, 0], "size": [1, 0, 1]}]), "obstacles[0].size[1]"),
        (level(size=None, obstacles=[{"shape": "box", "center": [0, 1e9, 0], "size": [1, 1, 1]}]), "obstacles[0].center[1]"),
    ],
)
def test_out_of_range(data, path):
    err = first_error(data)
    assert err.path == path
    assert err.message.startswith(("must be", "expected"))
    assert "(got " in str(err)


def test_range_message_names_the_bounds():
    err = first_error(level(terrain={"kind": "noise", "resolution": 1}))
    assert err.message == "must be from 2 to 1024" and err.got == 1
    err = first_error(spider(legs={"pairs": 100}))
    assert err.message == "must be from 1 to 16"


@pytest.mark.parametrize("literal", ["NaN", "Infinity", "-Infinity"])
def test_nan_and_infinity_rejected(tmp_path, literal):
    text = '{"format": 1, "terrain": {"kind": "plane", "size": %s}}' % literal
    errs = validate_all(write(tmp_path, text))
    assert len(errs) == 1
    assert errs[0].path == "terrain.size"
    assert literal in errs[0].message and "finite" in errs[0].message
    with pytest.raises(UserError):
        load_level(write(tmp_path, text))


def test_overflowing_number_rejected(tmp_path):
    text = '{"format": 1, "terrain": {"kind": "plane"}, "targets": [[0, 1e999]]}'
    err = validate_all(write(tmp_path, text))[0]
    assert err.path == "targets[0][1]" and "finite" in err.message


def test_nan_anywhere_rejected(tmp_path):
    text = '{"format": 1, "terrain": {"kind": "plane"}, "spiders": [{"legs": {"segments": [0.6, NaN]}}]}'
    assert validate_all(write(tmp_path, text))[0].path == "spiders[0].legs.segments[1]"


def test_duplicate_key_rejected(tmp_path):
    text = '{"format": 1, "terrain": {"kind": "plane", "kind": "noise"}}'
    err = validate_all(write(tmp_path, text))[0]
    assert err.path == "terrain.kind" and "duplicate key" in err.message


def test_non_identifier_key_path_is_quoted():
    err = first_error(level(size=None, **{"my key": 1}))
    assert err.path == '["my key"]'


# --------------------------------------------------------------------------
# semantic checks
# --------------------------------------------------------------------------


def test_stop_distance_above_slow_distance():
    err = first_error(spider(mover={"slow_distance": 1.0, "stop_distance": 2.0}))
    assert err.path == "spiders[0].mover.stop_distance"
    assert "slow_distance" in err.message and err.got == 2.0


def test_stop_equal_to_slow_is_fine():
    parse_level(spider(mover={"slow_distance": 1.0, "stop_distance": 1.0}))


def test_spider_outside_terrain():
    err = first_error(spider(position=[25, 0]))
    assert err.path == "spiders[0].position" and "outside the terrain" in err.message
    parse_level(spider(position=[20, -20]))  # on the edge is inside


def test_targets_outside_terrain():
    err = first_error(level(size=None, targets=[[0, 0], [0, -21]]))
    assert err.path == "targets[1]"
    err = first_error(spider(target=[100, 0]))
    assert err.path == "spiders[0].target"


def test_unreachable_rest_pose():
    err = first_error(spider(legs={"handle_distance": 3.0}), "levels/x.json")
    assert err.path == "spiders[0].legs"
    assert "out of reach of the leg (chain length 2.30 m)" in err.message
    assert str(err).startswith("levels/x.json: spiders[0].legs: rest foot at ")


def test_rest_pose_without_room_for_a_step():
    # reachable, but not at the end of a step gap
    err = first_error(spider(legs={"handle_distance": 1.6, "step_gap": 1.5}))
    assert err.path == "spiders[0].legs" and "step gap" in err.message


def test_body_too_high_for_the_legs():
    errs = validate_data(spider(body={"default_height": 3.0}), "x")[1]
    assert errs[0].path == "spiders[0].body.default_height"
    assert "chain length" in errs[0].message


def test_validate_all_reports_every_problem():
    data = spider(position=[99, 0], mover={"slow_distance": 1.0, "stop_distance": 2.0})
    data["targets"] = [[0, 99]]
    paths = [e.path for e in validate_data(data, "x")[1]]
    assert paths == ["spiders[0].position", "spiders[0].mover.stop_distance", "targets[0]"]
    typed = validate_data(level(size=None, patrol=1, name=2, terrain={"kind": "x"}), "x")[1]
    assert {e.path for e in typed} == {"patrol", "name", "terrain.kind"}


def test_check_level_on_models_built_in_code():
    lv = Level(format=1, terrain={"kind": "plane", "size": 10}, spiders=[SpiderSpec(position=[8.0, 0.0])])
    with pytest.raises(UserError) as info:
        check_level(lv, "code")
    assert info.value.path == "spiders[0].position"
    assert check_level(parse_level(MINIMAL)) is not None


# --------------------------------------------------------------------------
# files
# --------------------------------------------------------------------------


def test_invalid_json_reports_line(tmp_path):
    path = write(tmp_path, '{\n  "format": 1,\n  "terrain": {"kind": "plane",}\n}\n')
    with pytest.raises(UserError) as info:
        load_level(path)
    text = str(info.value)
    assert text.startswith(f"{path}: invalid JSON at line 3, column ")
    assert "\n" not in text


def test_empty_file(tmp_path):
    err = validate_all(write(tmp_path, ""))[0]
    assert "empty" in err.message


def test_not_an_object(tmp_path):
    err = validate_all(write(tmp_path, "[1, 2]"))[0]
    assert err.path == "$" and "JSON object" in err.message


def test_missing_file_lists_shipped_levels(tmp_path):
    missing = tmp_path / "nope.json"
    with pytest.raises(UserError) as info:
        load_level(missing)
    err = info.value
    assert err.file == str(missing)
    assert "no such file or shipped level" in err.message
    assert "playground" in err.message and "procedural" in err.message
    assert validate_all("no_such_level_xyz")[0].message == err.message


def test_directory_is_not_a_level(tmp_path):
    err = validate_all(tmp_path)[0]
    assert "directory" in err.message


def test_not_utf8(tmp_path):
    path = tmp_path / "bin.json"
    path.write_bytes(b'{"format": 1, "name": "\xff"}')
    assert "UTF-8" in validate_all(path)[0].message


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0, reason="needs a non-root POSIX user")
def test_unreadable_file(tmp_path):
    path = write(tmp_path, json.dumps(MINIMAL))
    path.chmod(0)
    try:
        assert "cannot read" in validate_all(path)[0].message
    finally:
        path.chmod(0o644)


def test_deeply_nested_json(tmp_path):
    err = validate_all(write(tmp_path, "[" * 100000))[0]
    assert "invalid JSON" in err.message


def test_no_foreign_exceptions_escape(tmp_path):
    samples = ["{", "nul", '{"format": 1, "terrain": {"kind": "plane", "size": -Infinity}}',
               '{"format": "1"}', "1" * 5000, '{"format": 1, "terrain": {"kind": "noise", "noise": []}}',
               '{"format": 1, "terrain": {"kind": "plane"}, "obstacles": {"shape": "box"}}']
    for i, text in enumerate(samples):
        errs = validate_all(write(tmp_path, text, f"s{i}.json"))
        assert errs and all(isinstance(e, UserError) for e in errs), text
        assert all("\n" not in str(e) for e in errs)


# --------------------------------------------------------------------------
# schema
# --------------------------------------------------------------------------


def test_schema():
    schema = level_schema()
    assert isinstance(schema, dict)
    json.dumps(schema)
    assert "terrain" in schema["properties"]
    assert set(schema["required"]) == {"format", "terrain"}
    assert schema["additionalProperties"] is False
    assert "source" not in schema["properties"]
    assert schema["title"] and schema["description"]
    legs = schema["$defs"]["LegsSpec"]["properties"]
    assert legs["pairs"]["minimum"] == 1 and legs["pairs"]["maximum"] == 16


# --------------------------------------------------------------------------
# leg layout kernel
# --------------------------------------------------------------------------


def test_one_pair_sits_in_the_middle():
    roots, rests = rest_layout(1, 1.0, 1.4, 1.6, 0.25, 0.6)
    assert roots.shape == (2, 3) and rests.shape == (2, 3)
    np.testing.assert_allclose(roots, [[0.5, 0, 0], [-0.5, 0, 0]])
    # straight out to the sides, zig-zag +dz on the left (pair 0), -dz on the right
    np.testing.assert_allclose(rests, [[1.6, -0.6, 0.25], [-1.6, -0.6, -0.25]])


def test_pairs_evenly_spaced_front_to_back():
    roots, rests = rest_layout(4, 1.0, 1.5, 1.6, 0.0, 0.6)
    assert roots.shape == (8, 3)
    z_left = roots[0::2, 2]
    np.testing.assert_allclose(z_left, [0.75, 0.25, -0.25, -0.75])
    np.testing.assert_allclose(roots[1::2, 2], z_left)
    np.testing.assert_allclose(roots[0::2, 0], 0.5)
    np.testing.assert_allclose(roots[1::2, 0], -0.5)
    np.testing.assert_allclose(roots[:, 1], 0.0)
    # no zig-zag: every rest foot spans handle_distance - width/2 from its root, along the
    # root's direction from the body centre (the end legs reach as far as the middle ones)
    step = rests[:, [0, 2]] - roots[:, [0, 2]]
    np.testing.assert_allclose(np.hypot(step[:, 0], step[:, 1]), 1.1)
    np.testing.assert_allclose(rests[:, 1], -0.6)
    direction = roots[:, [0, 2]] / np.linalg.norm(roots[:, [0, 2]], axis=1, keepdims=True)
    np.testing.assert_allclose(step / 1.1, direction)
    assert (np.hypot(rests[:, 0], rests[:, 2]) >= 1.6 - 1e-12).all()


def test_zig_zag_signs_alternate():
    roots, flat = rest_layout(4, 1.0, 1.4, 1.6, 0.0, 0.6)
    _, zig = rest_layout(4, 1.0, 1.4, 1.6, 0.25, 0.6)
    shift = zig - flat
    np.testing.assert_allclose(np.linalg.norm(shift, axis=1), 0.25)
    np.testing.assert_allclose(np.sign(shift[0::2, 2]), [1, -1, 1, -1])  # left
    np.testing.assert_allclose(np.sign(shift[1::2, 2]), [-1, 1, -1, 1])  # right
    # across the leg: every foot is as far from its root as a side-middle foot
    np.testing.assert_allclose(np.sum(shift * (flat - roots), axis=1), 0.0, atol=1e-12)
    np.testing.assert_allclose(np.hypot(*(zig - roots)[:, [0, 2]].T), np.hypot(1.1, 0.25))
    _, one = rest_layout(1, 1.0, 1.4, 1.6, 0.25, 0.6)
    np.testing.assert_allclose(one[:, 2], [0.25, -0.25])  # a side-middle leg zig-zags along z


def test_zero_root_uses_the_x_axis():
    roots, rests = rest_layout(1, 0.0, 1.0, 2.0, 0.0, 0.5)
    np.testing.assert_allclose(roots, 0.0)
    np.testing.assert_allclose(rests, [[2.0, -0.5, 0.0], [-2.0, -0.5, 0.0]])


def test_rest_layout_rejects_bad_pairs():
    with pytest.raises(ValueError):
        rest_layout(0, 1.0, 1.4, 1.6, 0.25, 0.6)


def test_pole_offsets_stand_over_the_rest_feet():
    roots, feet = rest_layout(3, 1.0, 1.4, 1.6, 0.0, 0.6)
    off = pole_offsets(roots, feet, [0.5, 1.5, 0.2])
    assert off.shape == (6, 3)
    poles = roots + off
    out = (feet - roots)[:, [0, 2]]
    out /= np.linalg.norm(out, axis=1, keepdims=True)
    np.testing.assert_allclose(poles[:, [0, 2]], feet[:, [0, 2]] + 0.5 * out + [0.0, 0.2])  # beyond the foot
    np.testing.assert_allclose(poles[:, 1], feet[:, 1] + 1.5)  # 1.5 over it
    np.testing.assert_allclose(off[2], [1.6, 0.9, 0.2])  # a middle leg: straight out to the left
    np.testing.assert_allclose(off[0::2, 0], -off[1::2, 0])  # the poles of a pair mirror each other
    np.testing.assert_allclose(off[0::2, 1:], off[1::2, 1:])


def test_default_spider_rest_pose_is_reachable():
    legs = LegsSpec()
    roots, rests = rest_layout(legs.pairs, 1.0, 1.4, legs.handle_distance, legs.delta_z, 0.6)
    reach = np.linalg.norm(rests - roots, axis=1).max() + legs.step_gap
    assert reach <= 0.98 * sum(legs.segments)


def test_climbers_keep_the_report_layout_and_poles():
    roots, rests = rest_layout(4, 1.0, 1.5, 1.6, 0.0, 0.6, even_spans=False)
    np.testing.assert_allclose(np.hypot(rests[:, 0], rests[:, 2]), 1.6)  # a circle round the centre
    _, zig = rest_layout(4, 1.0, 1.5, 1.6, 0.25, 0.6, even_spans=False)
    np.testing.assert_allclose(zig[:, 2] - rests[:, 2], [0.25, -0.25, -0.25, 0.25] * 2)
    off = pole_offsets(roots, rests, [0.5, 1.5, 0.2], over_foot=False)
    np.testing.assert_allclose(off, [[0.5, 1.5, 0.2], [-0.5, 1.5, 0.2]] * 4)  # from the root


def test_height_from_defaults_to_planted_and_names_a_bad_value():
    assert parse_level(level(spiders=[{"position": [0, 0]}])).spiders[0].body.height_from == "planted"
    assert parse_level(level(spiders=[{"position": [0, 0], "body": {"height_from": "all"}}])) \
        .spiders[0].body.height_from == "all"
    err = str(first_error(level(spiders=[{"position": [0, 0], "body": {"height_from": "feet"}}])))
    assert "spiders[0].body.height_from" in err and "'planted' or 'all'" in err and "feet" in err
