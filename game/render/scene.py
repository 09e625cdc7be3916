"""What to draw this frame, as instance rows per unit mesh (pure numpy, no OpenGL).

:func:`build` reads the simulation state (never writes it) and returns two
buckets, ``solid`` (casts shadows: spiders, target flags) and ``overlay``
(gizmos), each a dict ``mesh name -> (n, 20) float32`` rows (see
:mod:`game.render.geometry`).  Mesh names: ``sphere`` (smooth), ``ball``
(low-poly sphere for small dots), ``dot`` (lower still: distant bodies),
``speck`` (an octahedron: the smallest dots), ``limb`` (tapered tube), ``limb_lo`` (its distant version), ``tube``, ``box``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from arakne.game.render import geometry as g

MESHES = ("sphere", "ball", "dot", "speck", "limb", "limb_lo", "tube", "box")

#: the pipeline system whose marks are drawn as footprints (``mods/footprints.py``)
FOOTPRINTS = "footprints"
#: footprint decals: semi-axes (across, along the leg's outward direction), m
FOOTPRINT_RADII = (0.075, 0.11)
#: what a fresh footprint multiplies the ground colour by (a dark, earthy imprint)
FOOTPRINT_TINT = (0.36, 0.31, 0.26)
#: the darkening of a fresh mark (0 invisible .. 1 the full tint)
FOOTPRINT_STRENGTH = 0.85

# palette (linear-ish RGB); alpha = material
BODY = (0.17, 0.11, 0.09, g.GLOSSY)
BODY_BLOCKED = (0.62, 0.10, 0.08, g.GLOSSY)
CARAPACE = (0.30, 0.18, 0.11, g.GLOSSY)
MARKING = (0.85, 0.55, 0.22, g.GLOSSY)
EYE = (0.03, 0.03, 0.04, g.GLOSSY)
BONE = ((0.22, 0.14, 0.10, g.GLOSSY), (0.36, 0.23, 0.14, g.GLOSSY), (0.55, 0.36, 0.20, g.GLOSSY),
        (0.62, 0.42, 0.24, g.GLOSSY))
KNEE = (0.80, 0.44, 0.14, g.GLOSSY)
FOOT = (0.10, 0.09, 0.09, g.GLOSSY)
FOOT_STEPPING = (1.00, 0.78, 0.20, g.UNLIT)
RING = (1.00, 0.50, 0.10, g.MATTE)
RING_DONE = (0.35, 0.85, 0.35, g.MATTE)
FLAG = (0.95, 0.28, 0.15, g.MATTE)
FLAG_DONE = (0.30, 0.80, 0.30, g.MATTE)
POLE_STICK = (0.92, 0.92, 0.88, g.MATTE)
WAYPOINT = (0.55, 0.75, 1.00, g.MATTE)
PATH = (0.20, 0.85, 1.00, g.UNLIT)
FLAG_NO_WAY = (0.45, 0.45, 0.50, g.MATTE)
SLOW = (1.00, 0.88, 0.15, g.UNLIT)
STOP = (1.00, 0.18, 0.12, g.UNLIT)
LEG_TARGET = (0.25, 1.00, 0.35, g.UNLIT)
POLE = (0.30, 0.55, 1.00, g.UNLIT)
RAY = (0.30, 0.95, 1.00, g.UNLIT)
BOX_EDGE = (0.95, 0.95, 0.95, g.UNLIT)


def ground_y(terrain, obstacles, x, z, above: float = 1.2) -> np.ndarray:
    """Visible ground height at (x, z) points: terrain or an obstacle top close over it."""
    from arakne.systems.ground_service import ground

    x = np.atleast_1d(np.asarray(x, np.float64))
    z = np.atleast_1d(np.asarray(z, np.float64))
    here = ground(terrain, obstacles)
    h = here.height(x, z)
    origins = np.stack([x, h + above, z], axis=1)
    points, hit, _ = here.down(origins)
    return np.where(hit, points[:, 1], h)


def ground_circle(terrain, obstacles, centre_xz, radius: float, n: int = 48, lift: float = 0.04):
    a = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    x = centre_xz[0] + radius * np.sin(a)
    z = centre_xz[1] + radius * np.cos(a)
    y = ground_y(terrain, obstacles, x, z) + lift
    return np.stack([x, y, z], axis=1)


#: levels of detail by the on-screen radius (pixels) of a spider's bounding sphere:
#: full model at or over LOD_PIXELS; low-poly body and thin bones down to MID_PIXELS;
#: a dot body and thin bones down to DOT_PIXELS; under it the dot alone
LOD_PIXELS = 70.0
MID_PIXELS = 18.0
DOT_PIXELS = 2.5
#: frustum culling keeps spiders this close outside the view (m): their shadows fall inside it
SHADOW_MARGIN = 2.5


@dataclass(frozen=True, slots=True)
class View:
    """What the camera sees: for culling and level of detail."""

    view_proj: np.ndarray   # (4, 4)
    eye: np.ndarray         # (3,)
    fovy: float             # radians
    height: int             # pixels
    light_view_proj: np.ndarray | None = None  # (4, 4) the sun's box: only spiders in it cast shadows


def bounding_radius(crowd) -> np.ndarray:
    """(S,) radius around each body that holds its body and its outstretched legs."""
    S = crowd.n_spiders
    body = 0.5 * np.max(crowd.size, axis=1) if S else np.zeros(0)
    if crowd.n_legs == 0:
        return body
    leg = np.linalg.norm(crowd.root_local, axis=1) + crowd.reach
    out = np.zeros(S)
    has = crowd.leg_count > 0
    if has.any():
        out[has] = np.maximum.reduceat(leg, crowd.leg_start[has])
    return np.maximum(body, out)


def inside(planes: np.ndarray, points: np.ndarray, margin) -> np.ndarray:
    """(n,) bool: points (n,3) at most ``margin`` (scalar or (n,)) outside the planes."""
    d = points @ planes[:, :3].T + planes[:, 3]
    return np.all(d >= -np.broadcast_to(margin, (len(points),))[:, None], axis=1)


def visibility(crowd, view: View | None):
    """``(keep (S,) bool, pixels (S,), casts (S,) bool, dist (S,) or None)`` of each spider.

    ``keep``: in the view frustum (frustum culling, with a margin for shadows);
    ``pixels``: on-screen radius (level of detail); ``casts``: inside the sun's
    shadow box; ``dist``: from the eye.  Without a view everything is kept at
    full detail, casting.
    """
    S = crowd.n_spiders
    if view is None:
        return np.ones(S, bool), np.full(S, np.inf), np.ones(S, bool), None
    r = bounding_radius(crowd)
    finite = np.isfinite(crowd.pos).all(axis=1)
    pos = np.where(finite[:, None], crowd.pos, 0.0)
    keep = inside(g.frustum_planes(view.view_proj), pos, r + SHADOW_MARGIN) & finite
    dist = np.maximum(np.linalg.norm(pos - view.eye, axis=1), 1e-6)
    pixels = r * view.height / (2.0 * dist * math.tan(0.5 * view.fovy))
    if view.light_view_proj is None:
        casts = keep
    else:
        casts = keep & inside(g.frustum_planes(view.light_view_proj), pos, r)
    return keep, pixels, casts, dist


def _local(pos, left, up, fwd, x, y, z):
    """Body-frame offsets (x left, y up, z forward; each (n,) or scalar) to world points (n,3)."""
    return pos + left * np.asarray(x)[..., None] + up * np.asarray(y)[..., None] + fwd * np.asarray(z)[..., None]


def spiders(crowd, out: dict, keep=None, pixels=None, dist=None, frames=None) -> int:
    """Bodies, legs (tapered bones, knees) and feet of all spiders at once; returns how many drawn.

    Near spiders get the full model; smaller ones on screen (:data:`LOD_PIXELS`,
    :data:`MID_PIXELS`, :data:`DOT_PIXELS`) a low-poly body and thin bones, then
    a dot body, then the dot alone.  Bodies are oriented by the body frame
    (left = up x forward).  With ``dist`` (S,) (from the eye) rows are ordered
    near to far, so the depth test spares the shading of what is hidden.
    """
    S = crowd.n_spiders
    if S == 0:
        return 0
    keep = np.ones(S, bool) if keep is None else keep
    pixels = np.full(S, np.inf) if pixels is None else pixels
    rank = np.empty(S, np.int64)
    rank[np.argsort(dist, kind="stable") if dist is not None else np.arange(S)] = np.arange(S)

    def near_first(idx):
        return idx[np.argsort(rank[idx], kind="stable")] if dist is not None else idx

    near = keep & (pixels >= LOD_PIXELS)
    mid = keep & ~near & (pixels >= MID_PIXELS)
    far = keep & ~near & ~mid
    legged = keep & ~near & (pixels >= DOT_PIXELS)
    left, up, fwd = g.body_frames(crowd.up, crowd.forward, crowd.yaw) if frames is None else frames
    w, t, length = crowd.size[:, 0], crowd.size[:, 1], crowd.size[:, 2]
    scale = np.clip(np.sqrt(w * length / 1.4), 0.5, 2.0)
    colour = np.where(crowd.blocked[:, None], np.array(BODY_BLOCKED), np.array(BODY))

    # near bodies: an ellipsoid of the body box's size, a raised carapace, a marking, eyes
    i = near_first(np.flatnonzero(near))
    if len(i):
        P, L, U, F = crowd.pos[i], left[i], up[i], fwd[i]
        wi, ti, li = w[i], t[i], length[i]
        out["sphere"].append(g.oriented(P, np.stack([wi / 2, ti / 2, li / 2], 1), L, U, F, colour[i]))
        out["sphere"].append(g.oriented(_local(P, L, U, F, 0.0, 0.22 * ti, 0.16 * li),
                                        np.stack([0.30 * wi, 0.42 * ti, 0.26 * li], 1), L, U, F, CARAPACE))
        out["sphere"].append(g.oriented(_local(P, L, U, F, 0.0, 0.18 * ti, -0.20 * li),
                                        np.stack([0.045 * wi, 0.34 * ti, 0.24 * li], 1), L, U, F, MARKING))
        eyes = [(sx * 0.07, 0.38, 0.40, 0.045) for sx in (-1, 1)] + [(sx * 0.15, 0.30, 0.36, 0.032) for sx in (-1, 1)]
        pts = np.concatenate([_local(P, L, U, F, ex * wi, ey * ti, ez * li) for ex, ey, ez, _ in eyes])
        radii = np.concatenate([np.full(len(i), er) * scale[i] for *_, er in eyes])
        out["ball"].append(g.spheres(pts, radii, EYE))
    # mid bodies: a low-poly ellipsoid and its carapace; far ones: a dot ellipsoid
    j = near_first(np.flatnonzero(mid))
    if len(j):
        P, L, U, F = crowd.pos[j], left[j], up[j], fwd[j]
        out["ball"].append(g.oriented(P, np.stack([w[j] / 2, t[j] / 2, length[j] / 2], 1), L, U, F, colour[j]))
        out["ball"].append(g.oriented(_local(P, L, U, F, 0.0, 0.22 * t[j], 0.16 * length[j]),
                                      np.stack([0.30 * w[j], 0.42 * t[j], 0.26 * length[j]], 1), L, U, F,
                                      CARAPACE))
    j = near_first(np.flatnonzero(far))
    if len(j):
        out["dot"].append(g.oriented(crowd.pos[j], np.stack([w[j] / 2, t[j] / 2, length[j] / 2], 1),
                                     left[j], up[j], fwd[j], colour[j]))

    if crowd.n_legs == 0:
        return int(keep.sum())
    owner = crowd.spider
    near_leg, far_leg = near[owner], legged[owner]
    nb = crowd.nbones
    joints = crowd.joints
    base = 0.075 * scale[owner]
    bone_colours = np.array(BONE)
    for leg_mask, mesh, knees in ((near_leg, "limb", True), (far_leg, "limb_lo", False)):
        if not leg_mask.any():
            continue
        # every bone of every chosen leg in one batch: (leg, k) pairs
        rows, ks = np.nonzero(leg_mask[:, None] & (np.arange(joints.shape[1] - 1)[None, :] < nb[:, None]))
        if dist is not None:
            o = np.argsort(rank[owner[rows]], kind="stable")
            rows, ks = rows[o], ks[o]
        radius = base[rows] * 0.72 ** ks
        cols = bone_colours[np.minimum(ks, len(BONE) - 1)]
        out[mesh].append(g.segments(joints[rows, ks], joints[rows, ks + 1], radius, cols))
        if knees:
            root = ks == 0
            knee_r = radius * np.where(root, 1.15, 1.08)
            knee_c = np.where(root[:, None], np.array(BONE[0]), np.array(KNEE))
            out["ball"].append(g.spheres(joints[rows, ks], knee_r, knee_c))
    # feet of near spiders: dark when planted, bright while stepping
    legs = np.flatnonzero(near_leg)
    if dist is not None:
        legs = legs[np.argsort(rank[owner[legs]], kind="stable")]
    if len(legs):
        tips = joints[legs, nb[legs]]
        step = crowd.stepping[legs]
        foot_r = 0.055 * scale[owner[legs]] * np.where(step, 1.15, 1.0)
        out["ball"].append(g.spheres(tips, foot_r, np.where(step[:, None], np.array(FOOT_STEPPING),
                                                             np.array(FOOT))))
    return int(keep.sum())


def spider(crowd, s: int, out: dict) -> None:
    """Body, legs and feet of spider ``s`` alone (full detail)."""
    keep = np.zeros(crowd.n_spiders, bool)
    keep[s] = True
    spiders(crowd, out, keep)


def target_marker(crowd, s: int, terrain, obstacles, t: float, out: dict, done: bool | None = None) -> None:
    """A flag on spider ``s``'s target with a ring around it (green once reached)."""
    if not bool(crowd.has_target[s]):
        return
    if done is None:
        d = math.hypot(*(crowd.target[s] - crowd.pos[s, [0, 2]]))
        done = d <= float(crowd.stop_distance[s]) + 0.01
    no_way = np.array([s < len(crowd.unreachable) and bool(crowd.unreachable[s])])
    flags(crowd.target[s][None], crowd.yaw[s:s + 1], np.array([done]), terrain, obstacles, t, out, no_way)


RING_SEGMENTS = 32


def flags(xz, yaw, done, terrain, obstacles, t: float, out: dict, no_way=None) -> None:
    """Flags on the ground at ``xz`` (n,2), each with a ring, in a few batched calls.

    ``yaw`` (n,) turns each flag cloth, ``done`` (n,) bool makes it green,
    ``no_way`` (n,) bool grey (no way there).
    """
    n = len(xz)
    if not n:
        return
    no_way = np.zeros(n, bool) if no_way is None else np.asarray(no_way, bool)
    tx, tz = xz[:, 0], xz[:, 1]
    pulse = 0.45 * (1.0 + 0.08 * math.sin(4.0 * t))
    a = np.linspace(0.0, 2.0 * math.pi, RING_SEGMENTS, endpoint=False)
    rx = (tx[:, None] + pulse * np.sin(a)).ravel()
    rz = (tz[:, None] + pulse * np.cos(a)).ravel()
    ys = ground_y(terrain, obstacles, np.concatenate([tx, rx]), np.concatenate([tz, rz]))
    y, ry = ys[:n], ys[n:] + 0.03
    ring = np.stack([rx, ry, rz], 1).reshape(n, RING_SEGMENTS, 3)
    ring_col = np.where(done[:, None], np.array(RING_DONE), np.array(RING))
    out["tube"].append(g.segments(ring.reshape(-1, 3), np.roll(ring, -1, axis=1).reshape(-1, 3), 0.035,
                                  np.repeat(ring_col, RING_SEGMENTS, axis=0)))
    foot = np.stack([tx, y, tz], 1)
    top = foot + [0.0, 1.15, 0.0]
    out["tube"].append(g.segments(foot, top, 0.022, POLE_STICK))
    out["ball"].append(g.spheres(top, np.full(n, 0.04), POLE_STICK))
    flag_yaw = np.asarray(yaw, np.float64) + math.pi / 2 + 0.25 * math.sin(3.0 * t)
    centre = top + np.stack([np.sin(flag_yaw) * 0.22, np.full(n, -0.15), np.cos(flag_yaw) * 0.22], 1)
    out["box"].append(g.boxes(centre, np.broadcast_to([0.012, 0.13, 0.22], (n, 3)),
                              np.where(no_way[:, None], np.array(FLAG_NO_WAY),
                                       np.where(done[:, None], np.array(FLAG_DONE), np.array(FLAG))), flag_yaw))


#: at most this many distinct targets get a flag (the nearest to the eye)
MAX_FLAGS = 16


def target_markers(crowd, terrain, obstacles, t: float, out: dict, view: View | None = None) -> None:
    """One flag per distinct target (a swarm heading to one point gets one flag).

    The flag turns green when every spider heading there has arrived; targets
    outside the view are skipped, and only the :data:`MAX_FLAGS` nearest drawn.
    """
    has = np.flatnonzero(crowd.has_target)
    if not len(has):
        return
    key = np.round(crowd.target[has], 3)
    _, first, group = np.unique(key, axis=0, return_index=True, return_inverse=True)
    group = group.reshape(-1)
    d = np.hypot(*(crowd.target[has] - crowd.pos[has][:, [0, 2]]).T)
    arrived = d <= crowd.stop_distance[has] + 0.01
    all_in = np.ones(len(first), bool)
    np.logical_and.at(all_in, group, arrived)
    no_way = np.zeros(len(first), bool)
    if len(crowd.unreachable) == crowd.n_spiders:
        np.logical_or.at(no_way, group, crowd.unreachable[has])
    lead = has[first]  # the first spider heading to each target: its yaw turns the flag
    xz = crowd.target[lead]
    sel = np.argsort(first)
    if view is not None:
        planes = g.frustum_planes(view.view_proj)
        p = np.stack([xz[:, 0], np.full(len(xz), float(crowd.pos[:, 1].mean())), xz[:, 1]], 1)
        inside = np.all(p @ planes[:, :3].T + planes[:, 3] >= -(SHADOW_MARGIN + 3.0), axis=1)
        sel = sel[inside[sel]]
        dist = np.linalg.norm(p[sel] - view.eye, axis=1)
        sel = sel[np.argsort(dist, kind="stable")]
    sel = np.sort(sel[:MAX_FLAGS])
    flags(xz[sel], crowd.yaw[lead[sel]], all_in[sel], terrain, obstacles, t, out, no_way[sel])


def waypoints(sim, s: int | None, out: dict) -> None:
    """Small posts on the waypoints still ahead (of spider ``s``, or of every spider, each once)."""
    from arakne.systems.waypoints import route_points

    route = getattr(sim, "route", None)
    if route is None:
        return
    wp = sim.crowd.waypoint
    ahead = set()
    n = min(route.n_spiders, len(wp))
    if s is None and n and int(wp[:n].min()) >= -1:
        # every spider's points after its current waypoint at once (a crowd has no loop per spider)
        from arakne.systems.waypoints import own_counts

        own = own_counts(route)[:n]
        j = np.arange(route.points.shape[1])
        mask = (j[None, :] > wp[:n, None]) & (j[None, :] < np.minimum(route.count[:n], own)[:, None])
        picked = route.points[:n][mask].tolist() if mask.any() else []
        sharing = route.count[:n] > own  # the level's waypoints ahead of the spider furthest behind
        if sharing.any():
            first = int(np.maximum(wp[:n][sharing] + 1 - own[sharing], 0).min())
            picked += route.shared[first:int((route.count[:n] - own)[sharing].max())].tolist()
        ahead = {(round(x, 3), round(z, 3)) for x, z in picked}
    else:
        for k in ([s] if s is not None else range(n)):
            for p in route_points(route, k)[int(wp[k]) + 1:]:
                ahead.add((round(float(p[0]), 3), round(float(p[1]), 3)))
    if not ahead:
        return
    p = np.array(sorted(ahead), np.float64).reshape(-1, 2)
    y = ground_y(sim.terrain, sim.obstacles, p[:, 0], p[:, 1])
    a = np.stack([p[:, 0], y, p[:, 1]], 1)
    b = a + [0.0, 0.45, 0.0]
    out["tube"].append(g.segments(a, b, 0.02, WAYPOINT))
    out["ball"].append(g.spheres(b, np.full(len(b), 0.06), WAYPOINT))


def gizmos(sim, s: int, out: dict) -> None:
    """Arrive circles, leg targets, poles, grounding rays, the body's collision box."""
    from arakne.systems.common import ray_origins_y
    from arakne.systems.frames import body_to_world

    c = sim.crowd
    if bool(c.has_target[s]):
        xz = c.target[s]
        for radius, colour in ((float(c.slow_distance[s]), SLOW), (float(c.stop_distance[s]), STOP)):
            if radius > 0.0:
                n = int(max(24, min(128, radius * 24)))
                pts = ground_circle(sim.terrain, sim.obstacles, xz, radius, n, lift=0.05)
                out["tube"].append(g.polyline(pts, 0.02, colour, closed=True))
    r = np.arange(int(c.leg_start[s]), int(c.leg_start[s] + c.leg_count[s]))
    if len(r) == 0:
        return
    out["ball"].append(g.spheres(c.target_pos[r], np.full(len(r), 0.05), LEG_TARGET))
    out["ball"].append(g.spheres(c.pole[r], np.full(len(r), 0.045), POLE))
    out["tube"].append(g.segments(c.joints[r, 0], c.pole[r], 0.008, POLE))
    ride = body_to_world(c.pos, c.up, c.forward, c.rest_local[r], c.spider[r])
    top = c.target_pos[r].copy()
    top[:, 1] = ray_origins_y(c, ride[:, 1], r)
    out["tube"].append(g.segments(top, c.target_pos[r], 0.008, RAY))
    out["tube"].append(g.box_edges(c.pos[s], c.size[s] / 2.0, float(c.yaw[s]), 0.008,
                                   STOP if bool(c.blocked[s]) else BOX_EDGE))


def planned_path(sim, s: int, out: dict) -> None:
    """The corners still ahead of spider ``s`` as a line over the ground (gizmos)."""
    from arakne.systems.navigate import path_ahead

    ahead = path_ahead(sim.crowd, s)
    if len(ahead) == 0:
        return
    p = np.vstack([sim.crowd.pos[s, [0, 2]], ahead])
    # sample each leg so the line follows the ground
    t = np.linspace(0.0, 1.0, 12)[:-1]
    pts = np.vstack([a + t[:, None] * (b - a) for a, b in zip(p[:-1], p[1:])] + [p[-1:]])
    y = ground_y(sim.terrain, sim.obstacles, pts[:, 0], pts[:, 1]) + 0.06
    line = np.stack([pts[:, 0], y, pts[:, 1]], 1)
    out["tube"].append(g.polyline(line, 0.03, PATH, closed=False))
    corners = np.stack([ahead[:, 0], ground_y(sim.terrain, sim.obstacles, ahead[:, 0], ahead[:, 1]) + 0.06,
                        ahead[:, 1]], 1)
    out["ball"].append(g.spheres(corners, np.full(len(corners), 0.08), PATH))


def footprint_marks(sim):
    """``(positions (n,3), headings (n,), alpha (n,))`` of the ``footprints`` system, oldest first.

    None when no system of that name is in the pipeline (or it was disabled).
    Reads the marks' components in the simulation's esper world (or, for a
    processor without ``component``, its ``marks()``); never writes them.
    """
    if FOOTPRINTS not in sim.pipeline or FOOTPRINTS in getattr(sim, "disabled", {}):
        return None
    import esper

    proc = sim.pipeline.get(FOOTPRINTS)
    world = getattr(sim, "context", None)
    previous = esper.current_world
    switch = world is not None and world != previous
    if switch:
        esper.switch_world(world)
    try:
        comp = getattr(proc, "component", None)
        if comp is not None and all(hasattr(comp, k) for k in ("position", "heading", "alpha")):
            fps = sorted((fp for _, fp in esper.get_component(comp)), key=lambda f: getattr(f, "serial", 0))
            if not fps:
                return np.zeros((0, 3)), np.zeros(0), np.zeros(0)
            return (np.array([f.position for f in fps], np.float64).reshape(-1, 3),
                    np.array([f.heading for f in fps], np.float64),
                    np.array([f.alpha for f in fps], np.float64))
        pos, alpha = proc.marks()
        pos = np.asarray(pos, np.float64).reshape(-1, 3)
        return pos, np.zeros(len(pos)), np.asarray(alpha, np.float64).reshape(-1)
    finally:
        if switch:
            esper.switch_world(previous)


def footprints(sim) -> np.ndarray | None:
    """Decal rows (n, 20) of the footprint marks, or None without a ``footprints`` system.

    Each mark becomes a dark oval lying on the surface under it (tilted to the
    terrain or ramp there), long along the leg's outward direction; the
    colour's alpha is the mark's opacity (``1 - age / life``) times
    :data:`FOOTPRINT_STRENGTH`.
    """
    marks = footprint_marks(sim)
    if marks is None:
        return None
    pos, heading, alpha = marks
    keep = np.isfinite(pos).all(axis=1) & (alpha > 0.0)
    pos, heading, alpha = pos[keep], heading[keep], alpha[keep]
    if not len(pos):
        return np.zeros((0, g.INSTANCE_FLOATS), np.float32)
    from arakne.systems.ground_service import ground

    # the surface's normal under each mark (terrain triangle, ramp slope, box top)
    _, hit, normals = ground(sim.terrain, sim.obstacles).down(pos + [0.0, 0.05, 0.0])
    normals = np.where(hit[:, None], normals, [[0.0, 1.0, 0.0]])
    return g.decals(pos, normals, heading, FOOTPRINT_RADII, FOOTPRINT_TINT, alpha * FOOTPRINT_STRENGTH)


#: gizmos are drawn for at most this many spiders, the nearest to the eye
MAX_GIZMO_SPIDERS = 32
#: ``(mesh, coarser mesh, pixels)``: a round instance (body, knee, foot, eye) whose radius on
#: screen is under ``pixels`` is drawn with the coarser sphere, whose outline is still within
#: about 2 px of a circle at that size (a software rasteriser pays for every triangle)
ROUND_LOD = (("sphere", "ball", 18.0), ("ball", "dot", 10.0), ("dot", "speck", 4.0))


def simplify_round(parts: dict, view: View) -> None:
    """Move the instances of :data:`ROUND_LOD` meshes small on screen to the coarser mesh (in place)."""
    per_metre = view.height / (2.0 * math.tan(0.5 * view.fovy))
    for fine, coarse, pixels in ROUND_LOD:
        blocks = [b for b in parts[fine] if len(b)]
        if not blocks:
            continue
        rows = np.concatenate(blocks) if len(blocks) > 1 else blocks[0]
        axes = rows[:, :12].reshape(-1, 3, 4)[:, :, :3]
        radius = np.sqrt(np.max(np.sum(axes * axes, axis=2), axis=1))
        dist = np.maximum(np.linalg.norm(rows[:, 12:15] - view.eye, axis=1), 1e-6)
        small = radius * per_metre < pixels * dist
        if small.any():
            parts[fine] = [rows[~small]]
            parts[coarse].append(rows[small])


def build(sim, t: float, show_gizmos: bool = False, view: View | None = None) -> tuple[dict, dict]:
    """Instance rows of this frame: ``(solid, overlay)`` dicts mesh name -> (n, 20) float32.

    With a ``view``, spiders outside it are culled and distant ones simplified;
    :func:`build_parts` gives the same rows unjoined (what the renderer uploads).
    """
    solid, lit, overlay, _ = build_parts(sim, t, show_gizmos, view)
    return ({k: g.concat(solid[k] + lit[k]) for k in MESHES}, {k: g.concat(v) for k, v in overlay.items()})


def build_parts(sim, t: float, show_gizmos: bool = False, view: View | None = None):
    """``(solid, lit, overlay, drawn)``: lists of row blocks per mesh, and how many spiders are drawn.

    ``solid`` casts shadows; ``lit`` (spiders outside the sun's shadow box) does not.
    """
    solid = {k: [] for k in MESHES}
    lit = {k: [] for k in MESHES}
    overlay = {k: [] for k in MESHES}
    c = sim.crowd
    keep, pixels, casts, dist = visibility(c, view)
    frames = g.body_frames(c.up, c.forward, c.yaw)
    drawn = (spiders(c, solid, keep & casts, pixels, dist, frames)
             + spiders(c, lit, keep & ~casts, pixels, dist, frames))
    target_markers(c, sim.terrain, sim.obstacles, t, solid, view)
    waypoints(sim, None, solid)
    if view is not None:
        simplify_round(solid, view)
        simplify_round(lit, view)
    if show_gizmos:
        near = np.arange(c.n_spiders) if dist is None else np.argsort(dist, kind="stable")
        for s in np.sort(near[:MAX_GIZMO_SPIDERS]):
            gizmos(sim, int(s), overlay)
            planned_path(sim, int(s), overlay)
    return solid, lit, overlay, drawn
