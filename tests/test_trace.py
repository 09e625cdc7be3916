"""The trace file: strict JSON lines from the real state, byte-identical runs, killed runs."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from arakne.game.cli import main
from arakne.game.trace import TraceWriter, dumps, frame_line, frame_record, summary
from arakne.systems.navigate import path_ahead
from helpers import ENV

MIXED = {"format": 1, "terrain": {"kind": "noise", "size": 30, "resolution": 64},
         "spiders": [
             {"position": [0, 0], "target": [0, 6]},
             {"position": [4, 0], "target": [4, 6], "legs": {"pairs": 3, "segments": [0.6, 0.9], "handle_distance": 1.2}},
             {"position": [-4, 0], "target": [-4, 6],
              "body": {"width": 0.6, "length": 0.9, "thickness": 0.2, "default_height": 0.4},
              "legs": {"pairs": 2, "segments": [0.4, 0.5, 0.5, 0.4], "handle_distance": 1.1}},
         ]}


def _strict(line: str):
    """json.loads that refuses NaN/Infinity (which are not JSON)."""
    def bad(name):
        raise ValueError(f"not JSON: {name}")
    return json.loads(line, parse_constant=bad)


def _slow_record(sim) -> dict:
    """The trace record built the plain way (per-leg lists), to check the fast encoder."""
    c = sim.crowd

    def r(a):
        return np.round(np.asarray(a, dtype=np.float64), 6).tolist()

    spiders = []
    for s in range(c.n_spiders):
        rows = range(int(c.leg_start[s]), int(c.leg_start[s] + c.leg_count[s]))
        spiders.append({
            "id": int(c.ids[s]), "body": r(c.pos[s]), "yaw": round(float(c.yaw[s]), 6), "up": r(c.up[s]),
            "forward": r(c.forward[s]), "blocked": bool(c.blocked[s]), "target": r(c.target[s]),
            "handles": [r(c.handle[i]) for i in rows],
            "stepping": [bool(c.stepping[i]) for i in rows],
            "joints": [r(c.joints[i, : int(c.nbones[i]) + 1]) for i in rows],
            "targets": [r(c.target_pos[i]) for i in rows],
            "gait": ("walk", "gallop")[int(c.gait[s])],
            "path": [r(p) for p in path_ahead(c, s)],
        })
    return {"frame": sim.frame, "t": round(sim.t, 6), "spiders": spiders}


def test_fast_line_holds_what_the_plain_encoding_holds(make_sim):
    sim = make_sim(MIXED)
    for _ in range(40):
        sim.step()
        line = frame_line(sim)
        assert line.endswith(b"\n") and line.count(b"\n") == 1
        rec = _strict(line.decode())
        slow = _slow_record(sim)
        # same keys, same order, same rounded numbers
        assert list(rec) == list(slow) and list(rec["spiders"][0]) == list(slow["spiders"][0])
        assert rec == slow
    assert [len(s["joints"][0]) for s in rec["spiders"]] == [4, 3, 5]


def test_not_finite_numbers_are_null_in_trace_and_summary(make_sim):
    sim = make_sim(MIXED)
    start = sim.crowd.pos.copy()
    sim.step()
    sim.crowd.pos[1, 0] = np.nan
    sim.crowd.joints[0, 1, 2] = np.inf
    sim.crowd.yaw[2] = -np.inf
    rec = _strict(frame_line(sim).decode())
    assert rec["spiders"][1]["body"][0] is None
    assert rec["spiders"][0]["joints"][0][1][2] is None
    assert rec["spiders"][2]["yaw"] is None
    info = _strict(dumps(summary(sim, 1, 1 / 60, float("nan"), start, float("inf"))))
    assert info["ms_per_frame"] is None and info["trace_ms_per_frame"] is None
    assert info["spiders"][1]["end"][0] is None and info["spiders"][1]["finite"] is False
    assert info["spiders"][1]["distance_to_target"] is None
    assert info["spiders"][0]["finite"] is False and info["spiders"][2]["finite"] is True


def test_frame_record_is_the_line(make_sim):
    sim = make_sim(MIXED)
    sim.step()
    assert frame_record(sim) == json.loads(frame_line(sim))


def test_writer_takes_text_and_binary_streams(make_sim, tmp_path):
    sim = make_sim(MIXED)
    sim.step()
    with open(tmp_path / "a.jsonl", "w") as f:
        TraceWriter(f).write(sim)
    with open(tmp_path / "b.jsonl", "wb", buffering=0) as f:
        TraceWriter(f).write(sim)
    assert (tmp_path / "a.jsonl").read_bytes() == (tmp_path / "b.jsonl").read_bytes()


def test_mixed_crowd_on_hills_two_runs_byte_identical(tmp_path, capsys):
    lv = tmp_path / "mixed.json"
    lv.write_text(json.dumps(MIXED))
    a, b = tmp_path / "a.jsonl", tmp_path / "b.jsonl"
    for out in (a, b):
        assert main(["sim", str(lv), "--frames", "120", "--trace", str(out), "--json"]) == 0
        info = json.loads(capsys.readouterr().out)
        assert info["ms_per_frame"] > 0 and info["trace_ms_per_frame"] > 0
    assert a.read_bytes() == b.read_bytes()
    assert len(a.read_bytes().splitlines()) == 120


def test_summary_has_no_trace_cost_without_a_trace(tmp_path, capsys):
    lv = tmp_path / "mixed.json"
    lv.write_text(json.dumps(MIXED))
    assert main(["sim", str(lv), "--frames", "5", "--json"]) == 0
    assert "trace_ms_per_frame" not in json.loads(capsys.readouterr().out)


@pytest.mark.slow
@pytest.mark.skipif(sys.platform == "win32", reason="SIGTERM")
def test_sigterm_keeps_every_finished_line(tmp_path):
    lv = tmp_path / "mixed.json"
    lv.write_text(json.dumps(MIXED))
    out = tmp_path / "t.jsonl"
    p = subprocess.Popen([sys.executable, "-m", "arakne.game", "sim", str(lv), "--frames", "100000",
                          "--trace", str(out)], env=ENV, stdout=subprocess.DEVNULL,
                         stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            if out.exists() and out.stat().st_size > 200_000:
                break
            time.sleep(0.05)
        p.send_signal(signal.SIGTERM)
        p.wait(30)
    finally:
        if p.poll() is None:
            p.kill()
    data = out.read_bytes()
    assert p.returncode in (128 + signal.SIGTERM, -signal.SIGTERM) and len(data) > 200_000
    assert data.endswith(b"\n")  # every line that was started was finished
    frames = [_strict(x)["frame"] for x in data.decode().splitlines()]
    assert frames == list(range(1, len(frames) + 1))
    assert os.path.getsize(out) == len(data)
