"""Judge a walk from its trace records, as an outside tool would.

Each check returns a list of human-readable failures (empty = pass), so tests
can assert on them and print what went wrong.
"""

from __future__ import annotations

import numpy as np

from arakne.systems.frames import world_to_body
from arakne.systems.raycast import cast_down


def arrays(records, s=0):
    """Stack one spider's trace into arrays (frames first)."""
    sp = [r["spiders"][s] for r in records]
    return {
        "body": np.array([x["body"] for x in sp]),
        "yaw": np.array([x["yaw"] for x in sp]),
        "up": np.array([x["up"] for x in sp]),
        "forward": np.array([x["forward"] for x in sp]),
        "blocked": np.array([x["blocked"] for x in sp]),
        "handles": np.array([x["handles"] for x in sp]),
        "stepping": np.array([x["stepping"] for x in sp]),
        "joints": np.array([x["joints"] for x in sp]),
        "target": np.array([x["target"] for x in sp]),
    }


def gait(a):
    st = a["stepping"]
    bad = []
    n = st.shape[1]
    for i in range(n):
        o = i ^ 1
        if o > i and np.any(st[:, i] & st[:, o]):
            bad.append(f"legs {i} and {o} (a pair) in the air together at frames "
                       f"{np.flatnonzero(st[:, i] & st[:, o])[:5].tolist()}")
        if i >= 2 and np.any(st[:, i] & st[:, i - 2]):
            bad.append(f"legs {i} and {i-2} (same side) in the air together at frames "
                       f"{np.flatnonzero(st[:, i] & st[:, i - 2])[:5].tolist()}")
    return bad


def planted_slide(a, limit=1e-3):
    h, st = a["handles"], a["stepping"]
    both = ~st[1:] & ~st[:-1]
    move = np.linalg.norm(h[1:] - h[:-1], axis=2)
    worst = np.where(both, move, 0.0).max(initial=0.0)
    return [] if worst < limit else [f"a planted foot moved {worst*1000:.2f} mm in one frame"]


def bone_lengths(a, lengths, rtol=1e-3):
    j = a["joints"]
    got = np.linalg.norm(np.diff(j, axis=2), axis=3)
    err = np.abs(got - np.asarray(lengths)) / np.asarray(lengths)
    return [] if err.max() <= rtol else [f"bone length off by {err.max()*100:.3f} %"]


def roots_fixed(a, tol=1e-3):
    roots = a["joints"][:, :, 0]
    f, n = roots.shape[:2]
    local = world_to_body(np.repeat(a["body"], n, axis=0), np.repeat(a["up"], n, axis=0),
                          np.repeat(a["forward"], n, axis=0), roots.reshape(-1, 3)).reshape(f, n, 3)
    dev = np.linalg.norm(local - local[0], axis=2).max()
    return [] if dev <= tol else [f"leg root moved {dev*1000:.2f} mm relative to the body"]


def feet_on_handles(a, lengths, tol=0.01):
    j, h = a["joints"], a["handles"]
    rd = np.linalg.norm(h - j[:, :, 0], axis=2)
    inner = max(0.0, 2 * max(lengths) - sum(lengths))  # a chain cannot fold closer than this
    reach = (rd < sum(lengths) - 1e-6) & (rd > inner + 1e-6)
    err = np.linalg.norm(j[:, :, -1] - h, axis=2)
    worst = np.where(reach, err, 0.0).max()
    return [] if worst <= tol else [f"a reachable foot is {worst*100:.2f} cm from its handle"]


def feet_on_ground(a, terrain, obstacles, tol=0.03):
    h, st = a["handles"], a["stepping"]
    pts = h[~st]
    if len(pts) == 0:
        return []
    origins = pts + np.array([0.0, 0.05, 0.0])
    ground, hit, _ = cast_down(origins, terrain.heights, terrain.size, obstacles)
    err = np.abs(pts[:, 1] - ground[:, 1])[hit]
    worst = err.max(initial=0.0)
    return [] if worst <= tol else [f"a planted foot is {worst*100:.1f} cm off the ground"]


def step_lifts(a, step_height, frac=0.4, share=0.9):
    h, st = a["handles"], a["stepping"]
    lifts = []
    for i in range(st.shape[1]):
        s = st[:, i]
        edges = np.flatnonzero(np.diff(s.astype(int)))
        starts = [e + 1 for e in edges if s[e + 1]]
        for b in starts:
            e = b
            while e < len(s) and s[e]:
                e += 1
            if e >= len(s) or b == 0:
                continue
            base = max(h[b - 1, i, 1], h[e, i, 1])
            lifts.append(h[b:e, i, 1].max() - base)
    if not lifts:
        return ["no complete step"]
    good = np.mean(np.array(lifts) >= frac * step_height)
    return [] if good >= share else [f"only {good*100:.0f} % of {len(lifts)} steps lift the foot enough"]


def height_along_up(a):
    """(f,) height of the body over its mean foot, measured along its up."""
    return np.sum((a["body"] - a["handles"].mean(axis=1)) * a["up"], axis=1)


def body_height(a, default_height, tol=0.05):
    """The body is default_height along up over its mean foot (DESIGN §6), at every frame."""
    err = np.abs(height_along_up(a) - default_height)
    return [] if err.max() <= tol else [f"body {err.max()*100:.1f} cm off mean feet + default height along up"]


def speed(a, move_speed, dt, tol=1e-3):
    d = np.linalg.norm(np.diff(a["body"][:, [0, 2]], axis=0), axis=1) / dt
    return [] if d.max(initial=0) <= move_speed + tol else [f"body moved at {d.max():.3f} m/s"]


def all_walk_checks(records, sim_like, s=0, dt=1 / 60, skip_height=False):
    """Every walker check of issue 2 for spider ``s``; returns the failures."""
    a = arrays(records, s)
    sp = sim_like["spec"]
    seg = list(sp.legs.segments)
    fails = []
    fails += gait(a)
    fails += planted_slide(a)
    fails += bone_lengths(a, seg)
    fails += roots_fixed(a)
    fails += feet_on_handles(a, seg)
    fails += feet_on_ground(a, sim_like["terrain"], sim_like["obstacles"])
    fails += feet_not_in_ground(a, sim_like["terrain"], sim_like["obstacles"])
    fails += step_lifts(a, sp.legs.step_height)
    if not skip_height:
        fails += body_height(a, sp.body.default_height)
    fails += speed(a, sp.mover.move_speed, dt)
    return fails


def feet_not_in_ground(a, terrain, obstacles, tol=0.03):
    """No foot, planted or swinging, is ``tol`` or more inside the terrain or an obstacle."""
    from arakne.systems.collide import boxes_collide
    from arakne.systems.terrain_gen import height_at

    h = a["handles"].reshape(-1, 3)
    depth = height_at(terrain.heights, terrain.size, h[:, 0], h[:, 2]) - h[:, 1]
    fails = [] if depth.max() < tol else [f"a foot is {depth.max()*100:.1f} cm into the terrain"]
    probe = h + np.array([0.0, tol, 0.0])
    inside = boxes_collide(probe, np.zeros(len(h)), np.full((len(h), 3), 1e-4),
                           np.full((2, 2), -1e6), terrain.size, obstacles)
    if inside.any():
        fails.append(f"{int(inside.sum())} foot samples are {tol*100:.0f} cm or more inside an obstacle")
    return fails
