"""Judge a walk from its trace records, as an outside tool would.

Each check returns a list of human-readable failures (empty = pass), so tests
can assert on them and print what went wrong.
"""

from __future__ import annotations

import numpy as np

from arakne.systems.frames import world_to_body
from arakne.systems.raycast import cast_down
from arakne.systems.solids import box_penetration, segment_penetration, signed_distance


def arrays(records, s=0):
    """Stack one spider's trace into arrays (frames first)."""
    sp = [r["spiders"][s] for r in records]
    yaw = np.array([x["yaw"] for x in sp])
    heading = np.column_stack([np.sin(yaw), np.zeros_like(yaw), np.cos(yaw)])
    return {
        "body": np.array([x["body"] for x in sp]),
        "yaw": np.array([x["yaw"] for x in sp]),
        "blocked": np.array([x["blocked"] for x in sp]),
        "handles": np.array([x["handles"] for x in sp]),
        "stepping": np.array([x["stepping"] for x in sp]),
        "joints": np.array([x["joints"] for x in sp]),
        "target": np.array([x["target"] for x in sp]),
        # the body frame (older traces without it: level, facing the yaw)
        "up": np.array([x.get("up", (0.0, 1.0, 0.0)) for x in sp], dtype=float),
        "forward": np.array([x["forward"] if "forward" in x else heading[i] for i, x in enumerate(sp)], dtype=float),
        "gait": np.array([x.get("gait", "walk") for x in sp]),
    }


def gait(a):
    """The gait invariant of the gait in use at each frame (the trace's ``gait``; older traces: the walk).

    A walk: no two legs of a pair and no two same-side neighbours in the air
    together.  A gallop: the two legs of a pair are in the air together or not
    at all, and one pair at least is planted.
    """
    st = a["stepping"]
    g = a.get("gait")
    walk = np.ones(len(st), bool) if g is None else (g == "walk")
    gallop = np.zeros(len(st), bool) if g is None else (g == "gallop")
    bad = []
    if g is not None and not np.all(walk | gallop):
        bad.append(f"unknown gait {sorted(set(g[~(walk | gallop)]))[:3]}")
    n = st.shape[1]
    for i in range(n):
        o = i ^ 1
        if o > i and o < n and np.any(walk & st[:, i] & st[:, o]):
            bad.append(f"legs {i} and {o} (a pair) in the air together in a walk at frames "
                       f"{np.flatnonzero(walk & st[:, i] & st[:, o])[:5].tolist()}")
        if i >= 2 and np.any(walk & st[:, i] & st[:, i - 2]):
            bad.append(f"legs {i} and {i-2} (same side) in the air together in a walk at frames "
                       f"{np.flatnonzero(walk & st[:, i] & st[:, i - 2])[:5].tolist()}")
        if o > i and o < n and np.any(gallop & (st[:, i] != st[:, o])):
            bad.append(f"legs {i} and {o} (a pair) not together in a gallop at frames "
                       f"{np.flatnonzero(gallop & (st[:, i] != st[:, o]))[:5].tolist()}")
    if n >= 4 and np.any(gallop & st.all(axis=1)):
        bad.append(f"every leg in the air in a gallop at frames {np.flatnonzero(gallop & st.all(axis=1))[:5].tolist()}")
    return bad


def duty_factor(a, skip=0):
    """(legs,) the share of frames each foot is planted, from frame ``skip`` on."""
    return 1.0 - a["stepping"][skip:].mean(axis=0)


def lift_offs(a):
    """(frames, legs) True where a foot lifts off (planted the frame before, in the air now)."""
    st = a["stepping"]
    out = np.zeros_like(st)
    out[1:] = st[1:] & ~st[:-1]
    return out


def gait_over(a, opp, front):
    """The gait invariant over a creature's own neighbours: ``opp`` and ``front`` (n,) leg indices (-1 none),
    as :func:`arakne.systems.layout.rig_neighbours` gives them for a ``legs.rig``."""
    st = a["stepping"]
    g = a.get("gait")
    walk = np.ones(len(st), bool) if g is None else (g == "walk")
    bad = []
    for i in range(st.shape[1]):
        for j, what in ((int(opp[i]), "a pair"), (int(front[i]), "neighbours")):
            if j >= 0 and (what != "a pair" or j > i) and np.any(walk & st[:, i] & st[:, j]):
                bad.append(f"legs {i} and {j} ({what}) in the air together at frames "
                           f"{np.flatnonzero(walk & st[:, i] & st[:, j])[:5].tolist()}")
        j = int(opp[i])
        if j > i and np.any(~walk & (st[:, i] != st[:, j])):
            bad.append(f"legs {i} and {j} (a pair) not together in a gallop at frames "
                       f"{np.flatnonzero(~walk & (st[:, i] != st[:, j]))[:5].tolist()}")
    return bad


def leg_segments(spec):
    """The bone lengths of every leg of a spider spec (a rig's must all be alike: the array checks need it)."""
    rig = spec.legs.rig
    if rig is None:
        return list(spec.legs.segments)
    segs = {tuple(leg.segments) for leg in rig}
    assert len(segs) == 1, "the walk checks take one bone list for every leg"
    return list(segs.pop())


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


def height_along_up(a, planted=True):
    """(f,) height of the body along its up over its feet: the mean of the planted ones
    (``body.height_from: "planted"``, docs/levels.md; every foot in a frame with none planted), or of every foot."""
    if not planted:
        return np.sum((a["body"] - a["handles"].mean(axis=1)) * a["up"], axis=1)
    down = ~a["stepping"]
    none = ~down.any(axis=1)
    down[none] = True
    feet = (a["handles"] * down[..., None]).sum(axis=1) / down.sum(axis=1)[:, None]
    return np.sum((a["body"] - feet) * a["up"], axis=1)


def body_height(a, default_height, tol=0.05, planted=True):
    """The body is default_height along up over its feet (the frame rules: docs/algorithms.md), at every frame."""
    err = np.abs(height_along_up(a, planted) - default_height)
    return [] if err.max() <= tol else [f"body {err.max()*100:.1f} cm off mean feet + default height along up"]


def speed(a, move_speed, dt, tol=1e-3):
    d = np.linalg.norm(np.diff(a["body"][:, [0, 2]], axis=0), axis=1) / dt
    return [] if d.max(initial=0) <= move_speed + tol else [f"body moved at {d.max():.3f} m/s"]


def chain_checks(a, seg):
    """The rules that hold on any ground: gait, planted feet still, bones, roots, feet on handles."""
    return gait(a) + planted_slide(a) + bone_lengths(a, seg) + roots_fixed(a) + feet_on_handles(a, seg)


def all_walk_checks(records, sim_like, s=0, dt=1 / 60, skip_height=False, skip_bones=False):
    """Every walker check of issue 2 and of the frame rules (docs/algorithms.md) for spider ``s``; the failures."""
    a = arrays(records, s)
    sp = sim_like["spec"]
    seg = leg_segments(sp)
    if sp.legs.rig is None:
        fails = chain_checks(a, seg)
    else:  # a creature of any build: the gait over its own pairs and neighbours
        from arakne.systems.layout import rig_neighbours

        opp, front, _ = rig_neighbours([leg.root for leg in sp.legs.rig])
        fails = (gait_over(a, opp, front) + planted_slide(a) + bone_lengths(a, seg) + roots_fixed(a)
                 + feet_on_handles(a, seg))
    fails += feet_on_ground(a, sim_like["terrain"], sim_like["obstacles"])
    fails += feet_not_in_ground(a, sim_like["terrain"], sim_like["obstacles"])
    if not skip_bones:
        fails += bones_in_solids(a, sim_like["terrain"], sim_like["obstacles"])
    fails += body_in_solids(a, sim_like["terrain"], sim_like["obstacles"], sp.body)
    fails += step_lifts(a, sp.legs.step_height)
    if not skip_height:
        fails += body_height(a, sp.body.default_height)
    fails += speed(a, sp.mover.move_speed, dt)
    return fails


def _where(depth, names):
    """'name i, name j ... at frame f' for the deepest entry of ``depth`` (frames first)."""
    idx = np.unravel_index(int(np.argmax(depth)), depth.shape)
    parts = [f"{n} {i}" for n, i in zip(names, idx[1:])]
    return (" of ".join(reversed(parts)) + " " if parts else "") + f"at frame {idx[0]}"


def _box_axes(yaw):
    """(f, 2, 2) the xz unit axes (local x, local z) of boxes with these yaws."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], axis=1)


def bodies_apart(records, sizes, tol=1e-6):
    """No two spiders' body boxes overlap in any frame (2-D SAT in xz plus the y interval).

    ``sizes`` is (S, 3) [width, thickness, length] per spider; the box is centred on
    the body with its yaw, as the body stage collides it.  Pairs are first found
    with a k-d tree on the circumscribed circles, so a swarm stays cheap.
    """
    from scipy.spatial import cKDTree

    body = np.array([[s["body"] for s in r["spiders"]] for r in records], dtype=np.float64)
    yaw = np.array([[s.get("yaw", 0.0) for s in r["spiders"]] for r in records], dtype=np.float64)
    half = np.asarray(sizes, dtype=np.float64) * 0.5
    reach = 2.0 * float(np.hypot(half[:, 0], half[:, 2]).max()) if len(half) else 0.0
    pairs = set()
    for f in range(len(body)):
        pairs |= cKDTree(body[f][:, [0, 2]]).query_pairs(reach)
    fails = []
    for i, j in sorted(pairs):
        t = body[:, j, [0, 2]] - body[:, i, [0, 2]]
        ai, aj = _box_axes(yaw[:, i]), _box_axes(yaw[:, j])
        apart = np.abs(body[:, j, 1] - body[:, i, 1]) >= half[i, 1] + half[j, 1] - tol
        for axes in (ai, aj):
            for k in range(2):
                ax = axes[:, k]
                ri = half[i, 0] * np.abs(np.sum(ax * ai[:, 0], 1)) + half[i, 2] * np.abs(np.sum(ax * ai[:, 1], 1))
                rj = half[j, 0] * np.abs(np.sum(ax * aj[:, 0], 1)) + half[j, 2] * np.abs(np.sum(ax * aj[:, 1], 1))
                apart |= np.abs(np.sum(ax * t, 1)) >= ri + rj - tol
        if not apart.all():
            frames = [records[f].get("frame", f) for f in np.flatnonzero(~apart)[:5]]
            fails.append(f"bodies of spiders {i} and {j} overlap at frame {frames[0]} (frames {frames})")
    return fails


def body_out_of_solids(records, s, size, terrain, obstacles):
    """Spider ``s``'s body box is never inside a solid (frames where it is)."""
    from arakne.systems.collide import boxes_collide

    a = arrays(records, s)
    half = np.repeat(np.asarray(size, dtype=np.float64)[None] * 0.5, len(a["body"]), axis=0)
    hits = boxes_collide(a["body"], a["yaw"], half, terrain.heights, terrain.size, obstacles)
    return [] if not hits.any() else [f"body of spider {s} inside a solid at frames {np.flatnonzero(hits)[:5].tolist()}"]



def feet_not_in_ground(a, terrain, obstacles, tol=0.03):
    """No foot (handle), planted or swinging, is ``tol`` or more inside the terrain or an obstacle.

    Depth is the Euclidean distance to the nearest surface (systems.solids).
    """
    h = a["handles"]
    d = signed_distance(h.reshape(-1, 3), terrain.heights, terrain.size, obstacles).reshape(h.shape[:2])
    depth = np.maximum(-d, 0.0)
    if depth.max(initial=0.0) < tol:
        return []
    return [f"a foot is {depth.max()*100:.1f} cm inside a solid ({_where(depth, ['leg'])}; "
            f"{int((depth >= tol).sum())} foot samples {tol*100:.0f} cm or more inside)"]


def bones_in_solids(a, terrain, obstacles, tol=0.02):
    """No bone of any leg passes more than ``tol`` into the terrain or an obstacle (the frame rules)."""
    j = a["joints"]  # (frames, legs, joints, 3)
    A = j[:, :, :-1].reshape(-1, 3)
    B = j[:, :, 1:].reshape(-1, 3)
    depth = segment_penetration(A, B, terrain.heights, terrain.size, obstacles).reshape(j.shape[:2] + (j.shape[2] - 1,))
    worst = depth.max(initial=0.0)
    if worst <= tol:
        return []
    return [f"a bone is {worst*100:.1f} cm inside a solid ({_where(depth, ['leg', 'bone'])})"]


def body_in_solids(a, terrain, obstacles, body, tol=0.01):
    """The body box ([width, thickness, length] along left, up, forward) is never more than ``tol`` inside a solid.

    ``body`` has ``width``, ``thickness`` and ``length`` (a level's body spec);
    the box is posed by the trace's ``up`` and ``forward``.
    """
    half = 0.5 * np.array([body.width, body.thickness, body.length], dtype=float)
    depth = box_penetration(a["body"], a["up"], a["forward"], half, terrain.heights, terrain.size, obstacles)
    worst = depth.max(initial=0.0)
    if worst <= tol:
        return []
    return [f"the body is {worst*100:.1f} cm inside a solid ({_where(depth, [])})"]


# -- the body frame (the frame rules, issue 9) -------------------------------------------

def _angles(a, b):
    return np.degrees(np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1)))


def feet_plane_normals(a, min_spread=0.02):
    """(f,3) normal of the least-squares plane of each frame's planted feet, (f,) usable.

    Usable: 3 or more planted feet, not on a line.  Computed here from the
    trace alone (not with the simulation's own kernel).
    """
    h, st, up = a["handles"], a["stepping"], a["up"]
    f = len(h)
    normals = np.tile([0.0, 1.0, 0.0], (f, 1))
    ok = np.zeros(f, bool)
    for i in range(f):
        p = h[i][~st[i]]
        if len(p) < 3:
            continue
        _, sv, vt = np.linalg.svd(p - p.mean(axis=0))
        if len(sv) < 3 or sv[1] ** 2 <= min_spread * sv[0] ** 2:
            continue
        n = vt[2] if np.dot(vt[2], up[i]) >= 0 else -vt[2]
        normals[i], ok[i] = n, True
    return normals, ok


def frame_orthonormal(a, tol=1e-5):
    """up and forward are unit and orthogonal; yaw is forward's heading."""
    up, fw = a["up"], a["forward"]
    bad = []
    worst = max(np.abs(np.linalg.norm(up, axis=1) - 1).max(), np.abs(np.linalg.norm(fw, axis=1) - 1).max(),
                np.abs(np.sum(up * fw, axis=1)).max())
    if worst > tol:
        bad.append(f"body frame not orthonormal (off by {worst:.2e})")
    horiz = np.hypot(fw[:, 0], fw[:, 2]) > 1e-3
    err = np.abs((np.arctan2(fw[:, 0], fw[:, 2]) - a["yaw"] + np.pi) % (2 * np.pi) - np.pi)[horiz]
    if err.max(initial=0.0) > 1e-4:
        bad.append(f"yaw is {np.degrees(err.max()):.3f} deg off forward's heading")
    return bad


def up_follows_feet(a, median_deg=5.0, p95_deg=12.0):
    """With tilt 1 the body's up is near the planted-feet plane's normal."""
    n, ok = feet_plane_normals(a)
    if not ok.any():  # one pair: up must at least be square to the line of its planted feet
        h, st = a["handles"], a["stepping"]
        two = st.shape[1] == 2 and (~st).all(axis=1)
        if not two.any():
            return ["no frame with 2 planted feet"]
        line = h[two, 0] - h[two, 1]
        line /= np.linalg.norm(line, axis=1, keepdims=True)
        off = np.degrees(np.arcsin(np.abs(np.sum(line * a["up"][two], axis=1)).clip(0, 1)))
        return [] if np.median(off) <= median_deg else [f"up is {np.median(off):.1f} deg off square to the feet's line"]
    err = _angles(a["up"][ok], n[ok])
    med, p95 = np.median(err), np.percentile(err, 95)
    bad = []
    if med > median_deg:
        bad.append(f"up is {med:.1f} deg (median) off the planted-feet plane")
    if p95 > p95_deg:
        bad.append(f"up is {p95:.1f} deg (95th percentile) off the planted-feet plane")
    return bad


def up_turn_rate(a, max_deg=4.0):
    """The body's up turns at most ``max_deg`` a frame."""
    d = _angles(a["up"][1:], a["up"][:-1])
    return [] if d.max(initial=0.0) <= max_deg else [f"up turned {d.max():.2f} deg in one frame"]


def stays_level(a, tol_deg=0.1):
    """With tilt 0 the body's up is +y."""
    d = _angles(a["up"], np.array([0.0, 1.0, 0.0]))
    return [] if d.max() <= tol_deg else [f"a level body tilted {d.max():.3f} deg"]


def height_along_up_median(a, default_height, tol=0.05, planted=True):
    """The median (over frames) distance along up from the feet to the body is default_height."""
    err = np.median(np.abs(height_along_up(a, planted) - default_height))
    return [] if err <= tol else [f"body {err*100:.1f} cm (median) off default height along up"]


def frame_checks(records, s=0, tilt=1.0, default_height=0.6):
    """Every frame rule for spider ``s``; returns the failures."""
    a = arrays(records, s)
    fails = frame_orthonormal(a) + up_turn_rate(a) + height_along_up_median(a, default_height)
    if tilt <= 0.0:
        fails += stays_level(a)
    elif tilt >= 1.0:
        fails += up_follows_feet(a)
    return fails


def solid_checks(records, terrain, obstacles, s=0):
    """Bones (2 cm) and feet (3 cm) against every solid, for spider ``s``."""
    a = arrays(records, s)
    return bones_in_solids(a, terrain, obstacles) + feet_not_in_ground(a, terrain, obstacles)


# -- any face (climbing, issue 11) ----------------------------------------------------------

def _sd(points, terrain, obstacles):
    from arakne.systems.solids import signed_distance

    return signed_distance(np.asarray(points, dtype=np.float64).reshape(-1, 3), terrain.heights,
                           terrain.size, obstacles)


def feet_on_surface(a, terrain, obstacles, tol=0.03):
    """Planted feet stand on a surface of any face: within ``tol`` of a solid, not ``tol`` inside."""
    pts = a["handles"][~a["stepping"]]
    if len(pts) == 0:
        return []
    d = np.abs(_sd(pts, terrain, obstacles))
    return [] if d.max() <= tol else [f"a planted foot is {d.max()*100:.1f} cm off every surface"]


def planted_feet_in_reach(a, lengths, tol=0.01):
    """Every planted foot's handle is within its chain's length (plus ``tol``) of its root.

    A planted handle out of reach leaves the drawn foot hanging in the air
    while the handle still stands on a face: the body has walked away from
    its feet (the spider let go), which the foot-on-handle rule cannot see.
    """
    j, h, st = a["joints"], a["handles"], a["stepping"]
    over = np.linalg.norm(h - j[:, :, 0], axis=2) - sum(lengths)
    over = np.where(st, 0.0, np.maximum(over, 0.0))
    if over.max(initial=0.0) <= tol:
        return []
    return [f"a planted foot is {over.max()*100:.1f} cm out of its leg's reach ({_where(over, ['leg'])})"]


def speed_3d(a, move_speed, dt, tol=1e-3):
    """The body moves no faster than move_speed in any direction."""
    d = np.linalg.norm(np.diff(a["body"], axis=0), axis=1) / dt
    return [] if d.max(initial=0) <= move_speed + tol else [f"body moved at {d.max():.3f} m/s"]


def climb_checks(records, sim_like, s=0, dt=1 / 60):
    """Every frame rule on whatever face spider ``s`` is on; returns the failures."""
    a = arrays(records, s)
    sp = sim_like["spec"]
    seg = list(sp.legs.segments)
    size = [sp.body.width, sp.body.thickness, sp.body.length]
    t, ob = sim_like["terrain"], sim_like["obstacles"]
    fails = chain_checks(a, seg)
    fails += planted_feet_in_reach(a, seg)
    fails += feet_on_surface(a, t, ob)
    fails += feet_not_in_ground(a, t, ob)
    fails += bones_in_solids(a, t, ob)
    fails += body_in_solids(a, t, ob, sp.body)
    fails += frame_orthonormal(a)
    fails += up_turn_rate(a)
    fails += speed_3d(a, sp.mover.move_speed, dt)
    return fails


# -- a natural pose (issue 9: few legs stand and walk like a creature) -----------------------

def _body_local(a, points):
    """(f, ..., 3) world points of each frame in that frame's body frame (x left, y up, z forward)."""
    f = len(points)
    flat = points.reshape(f, -1, 3)
    m = flat.shape[1]
    local = world_to_body(np.repeat(a["body"], m, axis=0), np.repeat(a["up"], m, axis=0),
                          np.repeat(a["forward"], m, axis=0), flat.reshape(-1, 3))
    return local.reshape(points.shape)


def knees_up(a, margin=0.05):
    """Every first knee (joint 1) stands ``margin`` or more above its root and above its foot, along up.

    A leg drawn knee-down under its root, or with its foot above the knee, reads as a
    stilt or a broken leg, not as a spider's.
    """
    j = a["joints"]
    if j.shape[2] < 3:
        return []
    local = _body_local(a, j)
    over_root = (local[:, :, 1, 1] - local[:, :, 0, 1]).min()
    over_foot = (local[:, :, 1, 1] - local[:, :, -1, 1]).min()
    bad = []
    if over_root < margin:
        bad.append(f"a knee is only {over_root*100:.1f} cm above its root")
    if over_foot < margin:
        bad.append(f"a knee is only {over_foot*100:.1f} cm above its foot")
    return bad


def first_bone_slope(a, max_deg=60.0):
    """No first bone points more than ``max_deg`` above the body's plane (toward the body's up)."""
    j = a["joints"]
    local = _body_local(a, j[:, :, :2])
    b = local[:, :, 1] - local[:, :, 0]
    deg = np.degrees(np.arcsin(np.clip(b[..., 1] / np.maximum(np.linalg.norm(b, axis=-1), 1e-12), -1, 1)))
    worst = deg.max(initial=-90.0)
    if worst <= max_deg:
        return []
    return [f"a first bone points {worst:.1f} deg up ({_where(np.maximum(deg - max_deg, 0), ['leg'])})"]


def feet_both_sides(a, margin=0.1):
    """Left feet (even legs) stand left of the body's forward axis and right feet right of it, by ``margin``."""
    local = _body_local(a, a["handles"])
    x = local[..., 0]
    side = np.where(np.arange(x.shape[1]) % 2 == 0, 1.0, -1.0)
    worst = (x * side).min()
    return [] if worst >= margin else [f"a foot is {worst*100:.1f} cm across to its own side of the body"]


def _segment_distance(p, a, b):
    ab = b - a
    t = np.clip(np.dot(p - a, ab) / max(float(np.dot(ab, ab)), 1e-18), 0.0, 1.0)
    return float(np.linalg.norm(p - (a + t * ab)))


def hull_distance(point, pts):
    """Distance (m) from a 2-D point to the convex hull of ``pts`` (k, 2); 0 inside."""
    from scipy.spatial import ConvexHull, QhullError

    pts = np.asarray(pts, dtype=float)
    if len(pts) == 1:
        return float(np.linalg.norm(point - pts[0]))
    try:
        hull = ConvexHull(pts)
    except QhullError:  # two feet, or feet on a line: the segment between the outermost
        d = pts - pts.mean(axis=0)
        s = d @ np.linalg.svd(d)[2][0]
        return _segment_distance(point, pts[np.argmin(s)], pts[np.argmax(s)])
    if (hull.equations[:, :2] @ point + hull.equations[:, 2] <= 1e-12).all():
        return 0.0
    v = pts[hull.vertices]
    return min(_segment_distance(point, v[i], v[(i + 1) % len(v)]) for i in range(len(v)))


def body_over_support(a, margin=0.4):
    """Whenever two or more feet are planted, the body centre is within ``margin`` of their support.

    The support is the convex hull of the planted feet seen along the body's up
    (two feet: the segment between them).  A body beside its feet (all feet on one
    side, a one-pair spider hopping on one stilt) fails.
    """
    local = _body_local(a, a["handles"])[..., [0, 2]]
    st = a["stepping"]
    worst, at = 0.0, -1
    for f in range(len(local)):
        feet = local[f][~st[f]]
        if len(feet) < 2:
            continue
        d = hull_distance(np.zeros(2), feet)
        if d > worst:
            worst, at = d, f
    return [] if worst <= margin else [f"the body centre is {worst*100:.0f} cm outside its planted feet at frame {at}"]


def pose_checks(records, s=0, max_first_bone_deg=60.0):
    """Every natural-pose rule for spider ``s``; returns the failures."""
    a = arrays(records, s)
    return (knees_up(a) + first_bone_slope(a, max_first_bone_deg) + feet_both_sides(a)
            + body_over_support(a))
