"""Gaits by speed (issue 25): the duty factor falls with speed, a gallop above a speed and back,
every frame rule at 0.5..10 m/s on a plane and on hills at any turn rate, the wave order, the rhythm
kept over a 10-minute soak, the gait keys."""

from __future__ import annotations

import functools
import json

import judge
import numpy as np
import pytest
from helpers import ctx, level, run_cli, run_records, spider, write_level

SPEEDS = (0.5, 2.0, 5.0, 10.0)
HILLS = {"kind": "noise", "size": 400, "resolution": 256, "seed": 3, "noise": {"amplitude": 1.5}}
FRAMES = 600


def _sim(data):
    from arakne.game.level import parse_level
    from arakne.game.world import Simulation

    return Simulation(parse_level(data))


@functools.lru_cache(maxsize=None)
def straight_run(ground: str, v: float):
    """10 s of one default spider at ``v`` m/s, straight ahead; (records, judge context)."""
    sp = spider((0, -190), (0, 190), mover={"move_speed": v})
    data = level(sp, size=400) if ground == "plane" else level(sp, terrain=HILLS)
    sim = _sim(data)
    try:
        return run_records(sim, FRAMES), ctx(sim)
    finally:
        sim.close()


def _duty(ground, v):
    recs, _ = straight_run(ground, v)
    return float(judge.duty_factor(judge.arrays(recs), skip=60).mean())


@pytest.mark.slow
@pytest.mark.parametrize("ground", ["plane", "hills"])
def test_the_duty_factor_falls_as_the_speed_rises(ground):
    duty = [_duty(ground, v) for v in SPEEDS]
    assert duty[0] >= 0.65, duty
    assert duty[-1] <= 0.5, duty
    assert all(a > b for a, b in zip(duty, duty[1:])), duty


@pytest.mark.slow
@pytest.mark.parametrize("ground", ["plane", "hills"])
@pytest.mark.parametrize("v", SPEEDS)
def test_every_rule_holds_at_speed(ground, v):
    recs, c = straight_run(ground, v)
    a = judge.arrays(recs)
    assert judge.all_walk_checks(recs, c) == []
    assert judge.planted_feet_in_reach(a, list(c["spec"].legs.segments)) == []
    travelled = np.linalg.norm(a["body"][-1, [0, 2]] - a["body"][0, [0, 2]])
    assert travelled > 0.8 * v * FRAMES / 60  # it really went at that speed
    assert set(a["gait"].tolist()) == ({"gallop"} if v > 4.5 else {"walk"})


@pytest.mark.slow
@pytest.mark.parametrize("turn", [0.0, 90.0, 720.0])
@pytest.mark.parametrize("v", [2.0, 10.0])
def test_every_rule_holds_round_corners_at_any_turn_rate(turn, v):
    """A zig-zag of waypoints on hills: turns at once (turn_speed 0) to slow ones, at walking and full speed."""
    pts = [[0, -150], [30, -120], [-30, -90], [30, -60], [0, -30]]
    sp = spider((0, -180), mover={"move_speed": v, "turn_speed": turn})
    sim = _sim(level(sp, terrain=HILLS, targets=pts))
    try:
        recs = run_records(sim, 900)
        a = judge.arrays(recs)
        assert judge.all_walk_checks(recs, ctx(sim)) == []
        assert judge.planted_feet_in_reach(a, list(sim.specs[0].legs.segments)) == []
    finally:
        sim.close()


def _set_speed(sim, v):
    spec = sim.specs[0]
    sim.set_spec(0, spec.model_copy(update={"mover": spec.mover.model_copy(update={"move_speed": v})}))


RAMP = ((2.0, 60), (3.0, 15), (4.0, 15), (5.0, 15), (6.0, 15), (7.0, 15), (8.0, 60), (7.0, 15), (6.0, 15),
        (5.0, 15), (4.0, 15), (3.0, 15), (2.0, 60))
"""(move_speed, frames): 2 -> 8 -> 2 m/s at 4 m/s^2, as an animal speeds up and slows down."""


def test_the_gait_changes_to_a_gallop_and_back_without_a_stumble(make_sim):
    sim = make_sim(level(spider((0, -190), (0, 190), mover={"move_speed": 2.0}), size=400))
    recs = []
    for v, frames in RAMP:
        _set_speed(sim, v)
        recs += run_records(sim, frames)
    a = judge.arrays(recs)
    g = a["gait"]
    up = np.flatnonzero(g == "gallop")
    assert g[59] == "walk" and g[-1] == "walk" and len(up)
    speed = np.repeat([v for v, _ in RAMP], [f for _, f in RAMP])
    assert speed[up[0]] == 5.0  # the first speed over gallop_speed (4.5)
    assert speed[up[-1] + 1] == 3.0  # and back at the first under walk_speed (3.5)
    changes = np.flatnonzero(g[1:] != g[:-1]) + 1
    assert len(changes) == 2  # one change each way: no flicker
    seg = list(sim.specs[0].legs.segments)
    assert judge.chain_checks(a, seg) == []
    assert judge.planted_feet_in_reach(a, seg) == []
    assert judge.step_lifts(a, sim.specs[0].legs.step_height) == []
    # no stumble: no foot left far behind its target at the changes (lag under the reach's rule)
    lag = np.linalg.norm(a["handles"] - np.array([r["spiders"][0]["targets"] for r in recs]), axis=2)
    assert lag.max() < 0.75 * sum(seg)


def test_the_gallop_keeps_a_pair_planted_and_pairs_together(make_sim):
    sim = make_sim(level(spider((0, -190), (0, 190), mover={"move_speed": 10.0}, legs={"pairs": 3}), size=400))
    recs = run_records(sim, 240)
    a = judge.arrays(recs)
    assert set(a["gait"].tolist()) == {"gallop"}
    assert judge.gait(a) == []
    st = a["stepping"]
    assert (st[:, 0::2] == st[:, 1::2]).all()
    assert not st.all(axis=1).any()


def test_the_gait_checker_sees_a_walk_breaking_the_gallop_rule():
    st = np.zeros((3, 4), bool)
    st[1, 0] = st[1, 1] = True  # a pair up together: right in a gallop, wrong in a walk
    a = {"stepping": st, "gait": np.array(["gallop", "gallop", "gallop"])}
    assert judge.gait(a) == []
    a["gait"] = np.array(["walk", "walk", "walk"])
    assert judge.gait(a) != []
    st[2, 0] = True  # one leg of a pair up alone in a gallop
    a = {"stepping": st, "gait": np.array(["gallop"] * 3)}
    assert any("not together" in f for f in judge.gait(a))


def _front_lags(a, skip=120):
    """For each leg with a leg in front on its side: the phase (share of its own cycle) by which it
    lifts after the last lift of the leg in front; the median over its lifts."""
    lifts = judge.lift_offs(a)[skip:]
    legs = lifts.shape[1]
    out = {}
    for j in range(2, legs):
        tj, tf = np.flatnonzero(lifts[:, j]), np.flatnonzero(lifts[:, j - 2])
        if len(tj) < 4 or len(tf) < 2:
            out[j] = None
            continue
        period = np.median(np.diff(tj))
        lag = [(t - tf[tf < t][-1]) / period for t in tj if (tf < t).any()]
        out[j] = float(np.median(lag))
    return out


@pytest.mark.parametrize("pairs", [8, 16])
def test_the_wave_order_lifts_each_leg_after_the_one_in_front(make_sim, pairs):
    sim = make_sim(level(spider((0, -60), (0, 60), legs={"pairs": pairs}, gait={"order": "wave"}), size=150))
    recs = run_records(sim, 420)
    a = judge.arrays(recs)
    assert judge.gait(a) == []
    lags = _front_lags(a)
    assert all(v is not None and 0.2 < v < 0.46 for v in lags.values()), lags  # after it, not half a cycle


def test_the_alternate_order_is_half_a_cycle(make_sim):
    sim = make_sim(level(spider((0, -60), (0, 60), legs={"pairs": 8}), size=150))
    a = judge.arrays(run_records(sim, 420))
    assert judge.gait(a) == []
    lags = _front_lags(a)
    assert all(v is not None and abs(v - 0.5) < 0.06 for v in lags.values()), lags


def _rhythm(stepping):
    """The rhythm of a stretch of frames: (legs,) duty factors and (legs,) each leg's lift phase
    relative to leg 0's, as a share of leg 0's cycle."""
    duty = 1.0 - stepping.mean(axis=0)
    lifts = np.zeros_like(stepping)
    lifts[1:] = stepping[1:] & ~stepping[:-1]
    t0 = np.flatnonzero(lifts[:, 0])
    period = np.median(np.diff(t0))
    phase = []
    for j in range(stepping.shape[1]):
        tj = np.flatnonzero(lifts[:, j])
        d = [((t - t0[t0 <= t][-1]) / period) % 1.0 for t in tj if (t0 <= t).any()]
        ang = np.angle(np.mean(np.exp(2j * np.pi * np.array(d)))) / (2 * np.pi) % 1.0  # circular mean
        phase.append(ang)
    return duty, np.array(phase), period


@pytest.mark.slow
def test_a_ten_minute_soak_at_changing_speeds_keeps_the_rhythm(make_sim):
    """Speeds change every 15 s (2, 5, 10, 2, 0.5, 7 m/s, over and over) for 10 minutes of sim time on a long
    plane; the rhythm at 2 m/s in minute 10 matches the one in minute 1, and the gait invariant of the gait
    in use holds at every frame."""
    from arakne.systems.rhythm import GALLOP

    schedule = (2.0, 5.0, 10.0, 2.0, 0.5, 7.0)
    sim = make_sim(level(spider((0, -1900), mover={"move_speed": 2.0}), size=4000,
                         targets=[[0, 1900], [0, -1900]], patrol=True))
    c = sim.crowd
    dt, frames = 1 / 60, 36000
    opp, front = c.opp, c.front
    has_front = front >= 0
    windows = {1: [], 10: []}
    gaits = set()
    for f in range(frames):
        t = f * dt
        if f % 900 == 0:
            _set_speed(sim, schedule[(f // 900) % len(schedule)])
        sim.step(dt)
        st = c.stepping
        if c.gait[0] == GALLOP:
            gaits.add("gallop")
            assert (st == st[opp]).all(), f"frame {f}: a galloping pair apart"
            assert not st.all(), f"frame {f}: every leg up in a gallop"
        else:
            gaits.add("walk")
            assert not (st & st[opp]).any(), f"frame {f}: a pair up together in a walk"
            assert not (st[has_front] & st[front[has_front]]).any(), f"frame {f}: neighbours up in a walk"
        if 50.0 <= t < 60.0:
            windows[1].append(st.copy())
        elif 590.0 <= t < 600.0:
            windows[10].append(st.copy())
    assert gaits == {"walk", "gallop"}
    d1, p1, t1 = _rhythm(np.array(windows[1]))
    d10, p10, t10 = _rhythm(np.array(windows[10]))
    assert abs(t1 - t10) <= 1.0, (t1, t10)  # the cycle, in frames
    assert np.abs(d1 - d10).max() < 0.03, (d1, d10)
    diff = np.abs((p1 - p10 + 0.5) % 1.0 - 0.5)
    assert diff.max() < 0.05, (p1, p10)
    assert np.isfinite(c.pos).all()


def test_gait_keys_are_in_the_schema(capsys):
    code, out, _ = run_cli(["schema"], capsys)
    assert code == 0
    schema = json.loads(out)
    text = json.dumps(schema)
    for key in ("duty_slow", "duty_fall", "stride_speed", "max_stride", "gallop_speed", "walk_speed", "order",
                "rhythm"):
        assert f'"{key}"' in text


@pytest.mark.parametrize("gait, path", [
    ({"walk_speed": 5.0, "gallop_speed": 4.0}, "spiders[0].gait.walk_speed"),
    ({"order": "trot"}, "spiders[0].gait.order"),
    ({"duty_slow": 1.2}, "spiders[0].gait.duty_slow"),
    ({"max_stride": 0.0}, "spiders[0].gait.max_stride"),
    ({"pace": 1}, "spiders[0].gait"),
])
def test_a_bad_gait_key_is_one_error_line_naming_it(tmp_path, capsys, gait, path):
    lv = write_level(tmp_path, level(spider(gait=gait)))
    code, out, err = run_cli(["validate", lv], capsys)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:") and path in lines[0], err


def test_a_rhythm_off_spider_walks_the_first_versions_gait(make_sim):
    sim = make_sim(level(spider((0, -60), (0, 60), mover={"move_speed": 8.0}, gait={"rhythm": False}), size=150))
    a = judge.arrays(run_records(sim, 200))
    assert set(a["gait"].tolist()) == {"walk"}
    assert judge.gait(a) == []
    assert sim.crowd.duty[0] == 0.0


def test_the_duty_law_and_the_stride_follow_the_speed(make_sim):
    from arakne.systems.rhythm import advance_rhythm

    sim = make_sim(level(spider(), size=30))
    c = sim.crowd
    got = []
    for v in SPEEDS:
        c.speed[:] = v
        c.stepping[:] = False
        advance_rhythm(c, 1 / 60)
        got.append((float(c.duty[0]), float(c.stance[0]), float(c.step_rate[0]), int(c.gait[0])))
    duty, stance, rate, gait = map(np.array, zip(*got))
    assert np.all(np.diff(duty) < 0) and np.all(np.diff(stance) > 0) and np.all(np.diff(rate) > 0)
    stride = np.array(SPEEDS) / rate
    assert np.all(np.diff(stride) > 0)  # stride and step rate both grow
    assert gait.tolist() == [0, 0, 1, 1]
    # a swing never faster than leg_speed relative to the body: stance / swing time <= leg_speed
    swing = (1 - duty) / rate
    assert np.all(stance / swing <= 6.0 + 1e-9)


def _row_of_spiders(n):
    """``n`` identical spiders side by side, 4 m apart, all walking 16 m straight ahead."""
    return level(*[spider((4.0 * i - 2.0 * (n - 1), -8), (4.0 * i - 2.0 * (n - 1), 8)) for i in range(n)],
                 size=40)


def test_a_crowd_does_not_step_in_step(make_sim):
    """Identical spiders walking side by side start at their own phases (by id): no two lift the same legs
    at the same frames; the gait invariant holds from frame 0; the same level gives the same walk; a spider
    spawned later gets a phase of its own too."""
    n = 6
    sims = [make_sim(_row_of_spiders(n)) for _ in range(2)]
    phases = sims[0].crowd.phase.copy()
    assert len(np.unique(np.round(phases, 6))) == n
    gaps = np.abs((phases[:, None] - phases[None, :] + 0.5) % 1.0 - 0.5)[~np.eye(n, dtype=bool)]
    assert gaps.min() > 0.05  # spread round the cycle, not bunched
    runs = [run_records(sim, 150) for sim in sims]
    assert runs[0] == runs[1]  # deterministic
    steps = [judge.arrays(runs[0], s)["stepping"] for s in range(n)]
    for s in range(n):
        assert judge.gait(judge.arrays(runs[0], s)) == [], s
        assert steps[s][:, :].any(axis=0).all(), s  # every leg stepped
    for i in range(n):
        for j in range(i + 1, n):
            same = (steps[i] == steps[j]).all(axis=1).mean()
            assert same < 0.8, (i, j, same)  # not in step (the old common phase: 1.0)
    sid = sims[0].spawn({"position": [0, 12]})
    assert sims[0].crowd.phase[-1] not in phases and sid == n
