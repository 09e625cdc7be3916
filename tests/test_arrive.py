import numpy as np
import pytest

from arakne.systems.arrive import arrive, arrive_speed, wrap_angle


def one(pos, yaw, target, **kw):
    p = dict(move_speed=2.0, slow=3.0, stop=0.3, turn=np.pi, dt=1 / 60)
    p.update(kw)
    return arrive(np.array([pos], float), np.array([yaw], float), np.array([target], float),
                  np.array([True]), np.array([p["move_speed"]]), np.array([p["slow"]]),
                  np.array([p["stop"]]), np.array([p["turn"]]), p["dt"])


def test_speed_ramp_is_the_reports_squared_ratio():
    d = np.array([0.1, 0.3, 1.5, 3.0, 10.0])
    s = arrive_speed(d, np.full(5, 2.0), np.full(5, 3.0), np.full(5, 0.3))
    assert s[0] == 0.0
    assert s[1] == pytest.approx(2.0 * 0.09 / 9.0)
    assert s[2] == pytest.approx(2.0 * 2.25 / 9.0)
    assert s[3] == pytest.approx(2.0) and s[4] == pytest.approx(2.0)


def test_moves_along_facing_toward_a_target_ahead():
    xz, yaw, speed, arrived = one([0, 0, 0], 0.0, [0, 10])
    assert xz[0, 0] == pytest.approx(0.0) and xz[0, 1] == pytest.approx(2.0 / 60)
    assert speed[0] == pytest.approx(2.0) and not arrived[0]


def test_turn_is_limited_by_turn_speed_and_zero_turns_at_once():
    _, yaw, speed, _ = one([0, 0, 0], 0.0, [10, 0], turn=np.radians(90))
    assert yaw[0] == pytest.approx(np.radians(90) / 60)
    _, yaw, _, _ = one([0, 0, 0], 0.0, [10, 0], turn=0.0)
    assert yaw[0] == pytest.approx(np.pi / 2)


def test_target_behind_turns_in_place():
    xz, yaw, speed, _ = one([0, 0, 0], 0.0, [0, -10])
    assert speed[0] == 0.0 and np.allclose(xz, 0.0)


def test_stops_inside_stop_distance_and_reports_arrival():
    xz, _, speed, arrived = one([0, 0, 0], 0.0, [0, 0.2])
    assert speed[0] == 0.0 and arrived[0]


def test_reaches_target_and_never_exceeds_move_speed():
    pos, yaw = np.array([[0.0, 0, 0]]), np.array([0.0])
    for _ in range(3000):
        xz, y2, speed, arrived = one(pos[0], yaw[0], [7, -5])
        assert np.hypot(*(xz[0] - pos[0, [0, 2]])) <= 2.0 / 60 + 1e-12
        pos[0, [0, 2]] = xz[0]
        yaw = y2
        if arrived[0]:
            break
    assert arrived[0]
    assert np.hypot(pos[0, 0] - 7, pos[0, 2] + 5) < 0.3


def test_wrap_angle():
    assert wrap_angle(3 * np.pi) == pytest.approx(-np.pi)
    assert wrap_angle(0.5) == pytest.approx(0.5)


def test_the_compiled_arrive_gives_its_numpy_twins_bits():
    from arakne.systems.arrive import _arrive_numpy

    rng = np.random.default_rng(7)
    n = 4000
    pos = rng.uniform(-20, 20, (n, 3))
    target = np.where(rng.random((n, 1)) < 0.2, pos[:, [0, 2]] + rng.uniform(-0.3, 0.3, (n, 2)),
                      rng.uniform(-20, 20, (n, 2)))
    args = (pos, rng.uniform(-7, 7, n), target, rng.random(n) < 0.9, rng.uniform(0.5, 3, n),
            rng.uniform(0.0, 3, n), rng.uniform(0.0, 0.5, n), np.where(rng.random(n) < 0.2, 0.0, rng.uniform(0, 9, n)))
    final = rng.random(n) < 0.5
    for fin in (None, final):
        got = arrive(*args, 1 / 60, final=fin)
        want = tuple(np.empty_like(g) for g in got)
        _arrive_numpy(*args, 1 / 60, final if fin is not None else np.ones(n, bool), fin is not None, *want)
        for g, w in zip(got, want):
            assert g.tobytes() == w.tobytes()


def test_new_arrivals_tells_each_arrival_once_and_matches_its_numpy_twin():
    from arakne.systems.arrivals import ARRIVED_SLACK, _new_arrivals_numpy, new_arrivals

    rng = np.random.default_rng(11)
    n = 3000
    pos = rng.uniform(-5, 5, (n, 3))
    target = pos[:, [0, 2]] + rng.uniform(-0.6, 0.6, (n, 2))
    count = rng.integers(0, 4, n)
    args = (pos, target, rng.random(n) < 0.9, rng.uniform(0.0, 0.5, n), count,
            np.maximum(count - rng.integers(1, 3, n), 0), rng.random(n) < 0.3)
    told = rng.random(n) < 0.3
    told_target = np.where(rng.random((n, 1)) < 0.5, target, target + 1.0)
    got = [told.copy(), told_target.copy(), np.full(n, -1)]
    want = [told.copy(), told_target.copy(), np.full(n, -1)]
    k = new_arrivals(*args, *got)
    assert k == _new_arrivals_numpy(*args, *want) and k > 100
    for g, w in zip(got, want):
        assert g.tobytes() == w.tobytes()
    rows = got[2][:k]
    d = np.hypot(pos[rows, 0] - target[rows, 0], pos[rows, 2] - target[rows, 1])
    assert (d <= args[3][rows] + ARRIVED_SLACK).all() and args[2][rows].all()
    assert not (args[6][rows] & (count[rows] > 1)).any()  # a patrol never arrives
    assert not (told[rows] & (told_target[rows] == target[rows]).all(axis=1)).any()  # told once
    assert new_arrivals(*args, *got) == 0  # asked again: all told
