"""footing's fused kernels against the numpy chains they replaced (the reference, kept here).

``footing.ride_and_cast`` fuses, in one pass over the legs, what grounding
did with numpy: the rest points led by the body's move (``led_rest``), ridden
with the body frame, the ray origins over them, and the down ray with its
edge rule and one refinement along the body's down (``cast_along_down``).
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from arakne.components import Obstacles
from arakne.systems import footing
from arakne.systems.raycast import cast_down
from arakne.systems.terrain_gen import heightfield

LEAD_STEPS, MAX_LEAD_TURN = 1.0, 0.6


# ---------------------------------------------------------------- the numpy chains (grounding's, before footing)


def step_time(crowd) -> np.ndarray:
    """(L,) rough duration of one step: two gaps at the leg's speed."""
    return 2.0 * crowd.step_gap / np.maximum(crowd.leg_speed, 1e-6)


def led_rest(crowd, vel, turn_rate, lead_time=None, turn_bounds=None):
    """(L,3) body-frame rest points turned by the lead of the turn, (L,3) world lead of the motion.

    ``lead_time`` (S,): where > 0, the lead lasts at most that long (the rhythm's); ``turn_bounds``
    (S, 2): the turn's lead is kept within them too.
    """
    sp = crowd.spider
    lead_t = LEAD_STEPS * step_time(crowd)
    if lead_time is not None:
        lead_t = np.where(lead_time[sp] > 0.0, np.minimum(lead_t, lead_time[sp]), lead_t)
    lead = vel[sp] * lead_t[:, None]
    cap = 0.25 * crowd.reach
    ln = np.linalg.norm(lead, axis=1)
    lead *= (np.minimum(ln, cap) / np.maximum(ln, 1e-12))[:, None]
    turn = np.clip(turn_rate[sp] * lead_t, -MAX_LEAD_TURN, MAX_LEAD_TURN)
    if turn_bounds is not None:
        turn = np.clip(turn, turn_bounds[sp, 0], turn_bounds[sp, 1])
    c, s = np.cos(turn), np.sin(turn)  # about the body's up: x' = x c + z s, z' = -x s + z c
    local = crowd.rest_local
    out = local.copy()
    out[:, 0] = local[:, 0] * c + local[:, 2] * s
    out[:, 2] = -local[:, 0] * s + local[:, 2] * c
    return out, lead


def cast_vertical(origins, terrain, obstacles):
    """``cast_down``; past the square's edge the ground goes on at the edge's height."""
    points, hit, normals = cast_down(origins, terrain.heights, terrain.size, obstacles)
    miss = np.flatnonzero(~hit)
    if miss.size:
        half = terrain.size / 2.0
        edge = origins[miss].copy()
        edge[:, [0, 2]] = np.clip(edge[:, [0, 2]], -half, half)
        again, found, _ = cast_down(edge, terrain.heights, terrain.size, obstacles)
        points[miss, 1] = np.where(found, again[:, 1], points[miss, 1])
        points[miss, 0], points[miss, 2] = origins[miss, 0], origins[miss, 2]
        hit[miss] = found
    return points, hit


def cast_along_down(origins, down, terrain, obstacles):
    """Footholds for rays from ``origins`` along ``down``: a vertical ray, then one under where it meets."""
    points, hit = cast_vertical(origins, terrain, obstacles)
    tilted = np.flatnonzero(hit & ((down[:, 0] != 0.0) | (down[:, 2] != 0.0)))
    if tilted.size:
        d = down[tilted]
        o = origins[tilted]
        t = (o[:, 1] - points[tilted, 1]) / np.maximum(-d[:, 1], 0.2)
        spot = o + d * t[:, None]
        spot[:, 1] = o[:, 1]
        p, h, _ = cast_down(spot, terrain.heights, terrain.size, obstacles)
        points[tilted[h]] = p[h]
    return points, hit


def reference(crowd, terrain, obstacles, vel, turn_rate, lead_time=None, turn_bounds=None):
    """(origins, roots, points, hit) of every leg by the numpy chain."""
    sp = crowd.spider
    up, fwd, pos = crowd.up[sp], crowd.forward[sp], crowd.pos[sp]
    left = np.cross(up, fwd)
    if vel is None:
        local, lead = crowd.rest_local, np.zeros_like(crowd.rest_local)
    else:
        local, lead = led_rest(crowd, vel, turn_rate, lead_time, turn_bounds)

    def ride(p):
        return pos + (left * p[:, 0:1] + up * p[:, 1:2] + fwd * p[:, 2:3])

    rise = np.minimum(crowd.max_step_height, crowd.default_height[sp])
    origins = (ride(local) + lead) + up * rise[:, None]
    points, hit = cast_along_down(origins, -up, terrain, obstacles)
    return origins, ride(crowd.root_local), points, hit


# ---------------------------------------------------------------- random crowds on random ground


def _crowd(rng, s, legs):
    n = s * legs
    up = rng.normal(0.0, 0.25, (s, 3)) + [0.0, 1.0, 0.0]
    up[rng.random(s) < 0.3] = [0.0, 1.0, 0.0]  # level bodies: one vertical ray
    up /= np.linalg.norm(up, axis=1, keepdims=True)
    f = rng.normal(0.0, 1.0, (s, 3))
    f -= np.sum(f * up, axis=1, keepdims=True) * up
    f /= np.linalg.norm(f, axis=1, keepdims=True)
    pos = np.column_stack([rng.uniform(-13.0, 13.0, s), rng.uniform(0.5, 3.0, s), rng.uniform(-13.0, 13.0, s)])
    rest = np.column_stack([rng.uniform(-1.0, 1.0, n), rng.uniform(-0.6, -0.2, n), rng.uniform(-1.0, 1.0, n)])
    return SimpleNamespace(
        spider=np.repeat(np.arange(s), legs), pos=pos, up=up, forward=f, rest_local=rest,
        root_local=rest * [0.3, 0.0, 0.3], step_gap=rng.uniform(0.05, 0.3, n), leg_speed=rng.uniform(0.5, 3.0, n),
        reach=rng.uniform(0.5, 1.5, n), max_step_height=rng.uniform(0.1, 0.5, n),
        default_height=rng.uniform(0.2, 0.8, s), climb=np.zeros(s, bool), stepping=rng.random(n) < 0.5,
        handle=pos[np.repeat(np.arange(s), legs)] + rest, step_from=pos[np.repeat(np.arange(s), legs)] + rest)


def _ground(rng):
    size = 24.0  # the bodies reach past its edge: the edge rule is tried too
    H = heightfield("noise", size, 33, int(rng.integers(0, 99)), {"amplitude": 1.5, "octaves": 3})
    k = 6
    c = np.column_stack([rng.uniform(-12, 12, k), rng.uniform(0.0, 1.5, k), rng.uniform(-12, 12, k)])
    ob = Obstacles(boxes=np.column_stack([c, rng.uniform(0.3, 1.2, (k, 3)), rng.uniform(-3, 3, k)]),
                   spheres=np.column_stack([c[:, [2, 1, 0]], rng.uniform(0.3, 1.0, k)]))
    return SimpleNamespace(heights=H, size=size), ob


def _fused(crowd, terrain, ob, vel, turn_rate, lead_time=None, turn_bounds=None):
    rows = np.arange(len(crowd.spider))
    points, hit, origins, roots, _ = footing.ride_and_cast(
        crowd, rows, terrain, ob, vel, turn_rate, LEAD_STEPS, MAX_LEAD_TURN, np.zeros(3), np.array([0.0, 0.2, 0.0]),
        0.05, 0.1, lead_time=lead_time, turn_bounds=turn_bounds)
    return origins, roots, points, hit


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("lead", [True, False, "rhythm"])
def test_ride_and_cast_is_the_numpy_chain(seed, lead):
    """Origins, roots, footholds and hits of the fused kernel are the numpy chain's (to rounding).

    ``"rhythm"``: some bodies lead for at most their own time and turn within bounds (the rhythm's).
    """
    rng = np.random.default_rng(seed)
    crowd = _crowd(rng, 60, 4)
    terrain, ob = _ground(rng)
    vel = turn_rate = lead_time = turn_bounds = None
    if lead:
        vel = np.column_stack([rng.normal(0, 1.5, 60), np.zeros(60), rng.normal(0, 1.5, 60)])
        turn_rate = rng.normal(0.0, 2.0, 60)
        turn_rate[:10] = 0.0
    if lead == "rhythm":
        lead_time = np.where(rng.random(60) < 0.7, rng.uniform(0.01, 0.3, 60), 0.0)
        left = rng.normal(0.0, 0.3, 60)
        turn_bounds = np.column_stack([np.minimum(left, 0.0), np.maximum(left, 0.0)])
        turn_bounds[:5] = [-np.inf, np.inf]
    want = reference(crowd, terrain, ob, vel, turn_rate, lead_time, turn_bounds)
    got = _fused(crowd, terrain, ob, vel, turn_rate, lead_time, turn_bounds)
    if lead == "rhythm":  # the bounds change the origins (the test sees them)
        plain = reference(crowd, terrain, ob, vel, turn_rate)
        assert not np.allclose(plain[0], want[0], rtol=0, atol=1e-6)
    for w, g in zip(want[:3], got[:3]):
        np.testing.assert_allclose(g, w, rtol=0, atol=1e-9)
    assert np.array_equal(got[3], want[3])
    assert want[3].all() and len(np.unique(want[2][:, 1].round(6))) > 100  # varied ground, all found


def test_the_comparison_sees_a_perturbed_kernel():
    """The test above can fail: a kernel leading 0.1 % further is caught."""
    rng = np.random.default_rng(5)
    crowd = _crowd(rng, 40, 4)
    terrain, ob = _ground(rng)
    vel = np.column_stack([rng.normal(0, 1.5, 40), np.zeros(40), rng.normal(0, 1.5, 40)])
    turn = rng.normal(0.0, 2.0, 40)
    want = reference(crowd, terrain, ob, vel, turn)
    got = footing.ride_and_cast(crowd, np.arange(160), terrain, ob, vel, turn, LEAD_STEPS * 1.001, MAX_LEAD_TURN,
                                np.zeros(3), np.array([0.0, 0.2, 0.0]), 0.05, 0.1)
    assert not np.allclose(got[2], want[0], rtol=0, atol=1e-9)  # the origins moved
    assert not np.allclose(got[0], want[2], rtol=0, atol=1e-9)  # and so did the footholds
