"""The command line as a user runs it: outputs, traces, and one-line errors."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from helpers import FLAT, write_level
from helpers import run_cli as run


@pytest.mark.slow
def test_sim_json_summary(tmp_path, capsys):
    code, out, err = run(["sim", write_level(tmp_path, FLAT), "--frames", "1200", "--json"], capsys)
    assert code == 0, err
    info = json.loads(out)
    assert info["frames"] == 1200 and info["dt"] == pytest.approx(1 / 60, abs=1e-6)
    assert info["ms_per_frame"] > 0
    s = info["spiders"][0]
    for key in ("legs", "start", "end", "target", "reached_target", "distance_to_target", "steps",
                "blocked_frames", "finite"):
        assert key in s
    assert s["legs"] == 8 and s["finite"] and s["steps"] > 0 and s["target"] == [0, 5]
    assert s["reached_target"] and s["distance_to_target"] <= 0.31


def test_sim_target_and_pairs_override(tmp_path, capsys):
    code, out, _ = run(["sim", write_level(tmp_path, FLAT), "--frames", "60", "--json", "--pairs", "3",
                        "--target", "4,-2"], capsys)
    s = json.loads(out)["spiders"][0]
    assert code == 0 and s["legs"] == 6 and s["target"] == [4, -2]


def test_trace_lines_are_the_state_after_each_frame(tmp_path, capsys):
    trace = tmp_path / "t.jsonl"
    code, _, err = run(["sim", write_level(tmp_path, FLAT), "--frames", "30", "--trace", str(trace)], capsys)
    assert code == 0, err
    lines = trace.read_text().splitlines()
    assert len(lines) == 30
    first, last = json.loads(lines[0]), json.loads(lines[-1])
    assert first["frame"] == 1 and first["t"] == pytest.approx(1 / 60, abs=1e-6)
    assert last["frame"] == 30
    sp = last["spiders"][0]
    assert set(sp) >= {"body", "yaw", "blocked", "target", "handles", "stepping", "joints"}
    assert len(sp["handles"]) == 8 and len(sp["stepping"]) == 8
    assert np.array(sp["joints"]).shape == (8, 4, 3)
    # the tip of each reachable leg sits on its handle
    j, h = np.array(sp["joints"]), np.array(sp["handles"])
    assert np.linalg.norm(j[:, -1] - h, axis=1).max() < 0.01


def test_same_level_same_frames_byte_identical_trace(tmp_path, capsys):
    lv = write_level(tmp_path, FLAT)
    a, b = tmp_path / "a.jsonl", tmp_path / "b.jsonl"
    assert run(["sim", lv, "--frames", "200", "--trace", str(a)], capsys)[0] == 0
    assert run(["sim", lv, "--frames", "200", "--trace", str(b)], capsys)[0] == 0
    assert a.read_bytes() == b.read_bytes()


def test_shipped_levels_load_by_name(capsys):
    code, out, _ = run(["validate", "playground", "procedural", "colony", "maze"], capsys)
    assert code == 0 and out.count("ok") == 4


def test_schema_is_json_schema(capsys):
    code, out, _ = run(["schema"], capsys)
    schema = json.loads(out)
    assert code == 0 and "terrain" in schema["properties"] and "format" in schema["required"]


def test_systems_prints_the_stage_order(capsys):
    code, out, _ = run(["systems", "--no-entry-points"], capsys)
    assert out.split() == ["navigate", "steering", "climb_steering", "terrain", "grounding", "climb_grounding",
                           "gait", "body", "climb_body", "ik", "render"]


def test_terrain_export(tmp_path, capsys):
    lv = write_level(tmp_path, {"format": 1, "terrain": {"kind": "noise", "size": 20, "resolution": 33}})
    out = tmp_path / "h.npy"
    code, _, err = run(["terrain", lv, "--out", str(out)], capsys)
    h = np.load(out)
    assert code == 0, err
    assert h.shape == (33, 33) and h.dtype == np.float32 and np.ptp(h) > 0.05
    plane = write_level(tmp_path, {"format": 1, "terrain": {"kind": "plane", "size": 20, "resolution": 16}}, "p.json")
    run(["terrain", plane, "--out", str(out)], capsys)
    assert np.load(out).shape == (16, 16) and not np.load(out).any()


def test_terrain_export_rows_are_z_columns_are_x(tmp_path, capsys):
    from arakne.game.level import parse_level
    from arakne.game.world import terrain_from_spec
    from arakne.systems.terrain_gen import height_at, heightfield

    data = {"format": 1, "terrain": {"kind": "noise", "size": 20, "resolution": 21, "seed": 4}}
    out = tmp_path / "h.npy"
    run(["terrain", write_level(tmp_path, data), "--out", str(out)], capsys)
    h = np.load(out)
    t = terrain_from_spec(parse_level(data).terrain)
    field = heightfield(t.kind, t.size, t.resolution, t.seed, t.noise)
    # row 15 is z = -10 + 15, column 3 is x = -10 + 3
    assert h[15, 3] == pytest.approx(height_at(field, 20.0, np.array([-7.0]), np.array([5.0]))[0], abs=1e-5)


BAD_LEVELS = [
    ("missing.json", None, "no such file"),
    ("bad.json", '{"format": 1, "terrain": {"kind": "plane",}}', "invalid JSON"),
    ("nan.json", '{"format": 1, "terrain": {"kind": "plane", "size": NaN}}', "terrain.size"),
    ("key.json", '{"format": 1, "terrain": {"kind": "plane"}, "spiderz": []}', "did you mean 'spiders'"),
    ("range.json", '{"format": 1, "terrain": {"kind": "noise", "resolution": 5000}}', "terrain.resolution"),
    ("stop.json", '{"format": 1, "terrain": {"kind": "plane"}, "spiders": [{"mover": {"stop_distance": 5, "slow_distance": 1}}]}', "stop_distance"),
]


@pytest.mark.parametrize("name,text,needle", BAD_LEVELS)
def test_bad_level_is_one_error_line_exit_2(tmp_path, capsys, name, text, needle):
    path = str(tmp_path / name) if text is None else write_level(tmp_path, text, name)
    for cmd in (["sim", path], ["validate", path], ["terrain", path, "--out", str(tmp_path / "x.npy")]):
        code, out, err = run(cmd, capsys)
        lines = err.strip().splitlines()
        assert code == 2
        assert len(lines) == 1 and lines[0].startswith("error: ") and name in lines[0]
        assert needle in lines[0]
        assert "Traceback" not in err


@pytest.mark.parametrize("argv,needle", [
    (["sim", "playground", "--frames", "0"], "--frames"),
    (["sim", "playground", "--frames", "ten"], "--frames"),
    (["sim", "playground", "--dt", "-1"], "--dt"),
    (["sim", "playground", "--dt", "nan"], "--dt"),
    (["sim", "playground", "--target", "3"], "--target"),
    (["sim", "playground", "--target", "999,0"], "--target"),
    (["sim", "playground", "--pairs", "40"], "--pairs"),
    (["sim", "playground", "--trace", "/no/such/dir/t.jsonl"], "--trace"),
    (["sim", "playground", "--wat"], "unrecognized"),
    (["render", "playground", "--out", "x.bmp"], "--out"),
    (["terrain", "playground", "--out", "x.txt"], "--out"),
    (["nosuchcommand"], "invalid choice"),
    ([], "required"),
])
def test_bad_cli_values_are_one_error_line_exit_2(capsys, argv, needle):
    code, out, err = run(argv, capsys)
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("error: ") and needle in lines[0]


@pytest.mark.slow
def test_console_script_runs_headless_without_opengl(tmp_path):
    script = ("import sys; from arakne.game.cli import main; code = main(['sim', 'playground', '--frames', '5']);"
              "assert 'OpenGL' not in sys.modules and 'pygame' not in sys.modules, 'GL imported';"
              "sys.exit(code)")
    res = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         env={**os.environ, "ARAKNE_NO_ENTRY_POINT_MODS": "1"})
    assert res.returncode == 0, res.stderr
