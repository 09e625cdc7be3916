import numpy as np

from arakne.systems.stepping import advance_steps, choose_steps, gait_violations


def tables(pairs):
    n = 2 * pairs
    rows = np.arange(n)
    opp = rows ^ 1
    front = np.where(rows >= 2, rows - 2, -1)
    back = np.where(rows + 2 < n, rows + 2, -1)
    return opp, front, back


def test_opposite_leg_in_air_forbids_a_step():
    opp, front, back = tables(1)
    start = choose_steps(np.array([1.0, 1.0]), np.full(2, 0.5), np.array([True, False]), opp, front, back)
    assert not start.any()


def test_leg_behind_in_air_forbids_the_front_leg():
    opp, front, back = tables(2)
    stepping = np.array([False, False, True, False])  # leg 2 (behind leg 0) is up
    start = choose_steps(np.array([1.0, 0.0, 0.0, 0.0]), np.full(4, 0.5), stepping, opp, front, back)
    assert not start[0]


def test_leg_in_front_in_air_forbids_the_back_leg():
    opp, front, back = tables(2)
    stepping = np.array([True, False, False, False])
    start = choose_steps(np.array([0, 0, 1.0, 0]), np.full(4, 0.5), stepping, opp, front, back)
    assert not start[2]


def test_simultaneous_wishes_never_break_the_invariant():
    rng = np.random.default_rng(3)
    for pairs in (1, 2, 3, 4, 6, 8):
        opp, front, back = tables(pairs)
        n = 2 * pairs
        for _ in range(300):
            stepping = rng.random(n) < 0.2
            stepping &= ~gait_violations(stepping, opp, front)
            stepping &= ~gait_violations(stepping, opp, front)
            if gait_violations(stepping, opp, front).any():
                continue
            start = choose_steps(rng.random(n) * 2, np.full(n, 0.5), stepping, opp, front, back)
            assert not gait_violations(stepping | start, opp, front).any()


def test_the_most_lagging_leg_wins_a_conflict():
    opp, front, back = tables(1)
    start = choose_steps(np.array([0.8, 1.2]), np.full(2, 0.5), np.zeros(2, bool), opp, front, back)
    assert start.tolist() == [False, True]


def test_zig_zag_first_steps_form_a_legal_alternating_set():
    opp, front, back = tables(4)
    lag = np.array([0.6, 0.1, 0.1, 0.6, 0.6, 0.1, 0.1, 0.6])
    start = choose_steps(lag, np.full(8, 0.5), np.zeros(8, bool), opp, front, back)
    assert start.tolist() == [True, False, False, True, True, False, False, True]


def test_step_lifts_and_lands_on_a_moving_target():
    handle = np.array([[0.0, 0.0, 0.0]])
    target = np.array([[0.0, 0.0, 0.6]])
    step_from = handle.copy()
    t = np.zeros(1)
    stepping = np.array([True])
    peak = 0.0
    frames = 0
    while stepping[0]:
        target[0, 2] += 2.0 / 60
        advance_steps(handle, target, step_from, t, stepping, np.array([6.0]), np.array([0.5]),
                      np.array([0.3]), np.array([2.3]), 1 / 60)
        peak = max(peak, handle[0, 1])
        frames += 1
        assert frames < 100
    assert np.allclose(handle, target)
    assert peak >= 0.9 * 0.3
    assert frames >= 2


def test_a_far_lagging_foot_finishes_in_two_frames():
    handle = np.zeros((1, 3))
    target = np.array([[0.0, 0.0, 5.0]])
    step_from = handle.copy()
    t, stepping = np.zeros(1), np.array([True])
    advance_steps(handle, target, step_from, t, stepping, np.array([6.0]), np.array([0.5]),
                  np.array([0.3]), np.array([2.3]), 1 / 60)
    assert stepping[0] and handle[0, 1] >= 0.3 - 1e-9  # mid-air at the top of the arc
    advance_steps(handle, target, step_from, t, stepping, np.array([6.0]), np.array([0.5]),
                  np.array([0.3]), np.array([2.3]), 1 / 60)
    assert not stepping[0] and np.allclose(handle, target)
