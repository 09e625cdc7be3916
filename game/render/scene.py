"""What to draw this frame, as instance rows per unit mesh (pure numpy, no OpenGL).

:func:`build` reads the simulation state (never writes it) and returns two
buckets, ``solid`` (casts shadows: spiders, target flags) and ``overlay``
(gizmos), each a dict ``mesh name -> (n, 20) float32`` rows (see
:mod:`game.render.geometry`).  Mesh names: ``sphere`` (smooth), ``ball``
(low-poly sphere for small dots), ``limb`` (tapered tube), ``tube``, ``box``.
"""

from __future__ import annotations

import math

import numpy as np

from arakne.game.render import geometry as g

MESHES = ("sphere", "ball", "limb", "tube", "box")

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
SLOW = (1.00, 0.88, 0.15, g.UNLIT)
STOP = (1.00, 0.18, 0.12, g.UNLIT)
LEG_TARGET = (0.25, 1.00, 0.35, g.UNLIT)
POLE = (0.30, 0.55, 1.00, g.UNLIT)
RAY = (0.30, 0.95, 1.00, g.UNLIT)
BOX_EDGE = (0.95, 0.95, 0.95, g.UNLIT)


def ground_y(terrain, obstacles, x, z, above: float = 1.2) -> np.ndarray:
    """Visible ground height at (x, z) points: terrain or an obstacle top close over it."""
    from arakne.systems.raycast import cast_down
    from arakne.systems.terrain_gen import height_at

    x = np.atleast_1d(np.asarray(x, np.float64))
    z = np.atleast_1d(np.asarray(z, np.float64))
    h = height_at(terrain.heights, terrain.size, x, z)
    origins = np.stack([x, h + above, z], axis=1)
    points, hit, _ = cast_down(origins, terrain.heights, terrain.size, obstacles)
    return np.where(hit, points[:, 1], h)


def ground_circle(terrain, obstacles, centre_xz, radius: float, n: int = 48, lift: float = 0.04):
    a = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    x = centre_xz[0] + radius * np.sin(a)
    z = centre_xz[1] + radius * np.cos(a)
    y = ground_y(terrain, obstacles, x, z) + lift
    return np.stack([x, y, z], axis=1)


def _body_point(crowd, s, local):
    """Body-frame points of spider ``s`` in the world (the body's own frame: it tilts)."""
    from arakne.systems.frames import body_to_world

    local = np.asarray(local, np.float64).reshape(-1, 3)
    owner = np.full(len(local), s)
    return body_to_world(crowd.pos, crowd.up, crowd.forward, local, owner)


def _framed(inst, crowd, s, radii):
    """Turn instances built level (yaw 0) into the body's frame: columns left, up, forward."""
    from arakne.systems.frames import rotation

    rot = rotation(crowd.up[s:s + 1], crowd.forward[s:s + 1])[0]
    r = np.asarray(radii, np.float64).reshape(-1, 3)
    for k in range(3):
        inst[:, 4 * k:4 * k + 3] = (rot[:, k][None, :] * r[:, k:k + 1]).astype(np.float32)
    return inst


def spider(crowd, s: int, out: dict) -> None:
    """Body (in its tilted frame), legs (tapered bones, knees), feet of spider ``s``."""
    w, t, length = (float(v) for v in crowd.size[s])
    scale = max(0.5, min(2.0, math.sqrt(w * length / 1.4)))
    blocked = bool(crowd.blocked[s])

    # body: an ellipsoid of the body box's size, a raised carapace, a marking, eyes
    parts = (((0.0, 0.0, 0.0), (w / 2, t / 2, length / 2), BODY_BLOCKED if blocked else BODY),
             ((0.0, 0.22 * t, 0.16 * length), (0.30 * w, 0.42 * t, 0.26 * length), CARAPACE),
             ((0.0, 0.18 * t, -0.20 * length), (0.045 * w, 0.34 * t, 0.24 * length), MARKING))
    for local, radii, colour in parts:
        radii = np.array([radii])
        out["sphere"].append(_framed(g.spheres(_body_point(crowd, s, local), radii, colour), crowd, s, radii))
    eyes = [(sx * 0.07 * w, 0.38 * t, 0.40 * length) for sx in (-1, 1)]
    eyes += [(sx * 0.15 * w, 0.30 * t, 0.36 * length) for sx in (-1, 1)]
    out["ball"].append(g.spheres(_body_point(crowd, s, eyes),
                                   np.array([0.045, 0.045, 0.032, 0.032]) * scale, EYE))

    r = slice(int(crowd.leg_start[s]), int(crowd.leg_start[s] + crowd.leg_count[s]))
    joints = crowd.joints[r]
    nb = crowd.nbones[r]
    if len(joints) == 0:
        return
    kmax = int(nb.max())
    base = 0.075 * scale
    for k in range(kmax):
        has = nb > k
        if not has.any():
            continue
        radius = base * (0.72 ** k)
        a, b = joints[has, k], joints[has, k + 1]
        out["limb"].append(g.segments(a, b, radius, BONE[min(k, len(BONE) - 1)]))
        if k == 0:
            out["ball"].append(g.spheres(a, np.full(len(a), radius * 1.15), BONE[0]))
        else:
            out["ball"].append(g.spheres(a, np.full(len(a), radius * 1.08), KNEE))
    tips = joints[np.arange(len(joints)), nb]
    stepping = crowd.stepping[r]
    foot_r = 0.055 * scale
    if (~stepping).any():
        out["ball"].append(g.spheres(tips[~stepping], np.full(int((~stepping).sum()), foot_r), FOOT))
    if stepping.any():
        out["ball"].append(g.spheres(tips[stepping], np.full(int(stepping.sum()), foot_r * 1.15),
                                       FOOT_STEPPING))


def target_marker(crowd, s: int, terrain, obstacles, t: float, out: dict) -> None:
    """A flag on the target with a ring around it (green once reached)."""
    if not bool(crowd.has_target[s]):
        return
    tx, tz = (float(v) for v in crowd.target[s])
    d = math.hypot(tx - crowd.pos[s, 0], tz - crowd.pos[s, 2])
    done = d <= float(crowd.stop_distance[s]) + 0.01
    y = float(ground_y(terrain, obstacles, [tx], [tz])[0])
    pulse = 1.0 + 0.08 * math.sin(4.0 * t)
    ring = ground_circle(terrain, obstacles, (tx, tz), 0.45 * pulse, 32, lift=0.03)
    out["tube"].append(g.polyline(ring, 0.035, RING_DONE if done else RING, closed=True))
    top = np.array([tx, y + 1.15, tz])
    out["tube"].append(g.segments(np.array([[tx, y, tz]]), top[None], 0.022, POLE_STICK))
    out["ball"].append(g.spheres(top[None], np.array([0.04]), POLE_STICK))
    wave = 0.25 * math.sin(3.0 * t)
    flag_yaw = float(crowd.yaw[s]) + math.pi / 2 + wave
    centre = top + np.array([math.sin(flag_yaw) * 0.22, -0.15, math.cos(flag_yaw) * 0.22])
    out["box"].append(g.boxes(centre[None], np.array([[0.012, 0.13, 0.22]]),
                              FLAG_DONE if done else FLAG, flag_yaw))


def waypoints(sim, s: int, out: dict) -> None:
    """Small posts on the waypoints still ahead of spider ``s``."""
    steering = sim.steering
    route = getattr(steering, "routes", {}).get(s, []) if steering is not None else []
    ahead = route[int(sim.crowd.waypoint[s]) + 1:]
    if not ahead:
        return
    p = np.asarray(ahead, np.float64).reshape(-1, 2)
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
    from arakne.systems.raycast import cast_down

    # the surface's normal under each mark (terrain triangle, ramp slope, box top)
    _, hit, normals = cast_down(pos + [0.0, 0.05, 0.0], sim.terrain.heights, sim.terrain.size, sim.obstacles)
    normals = np.where(hit[:, None], normals, [[0.0, 1.0, 0.0]])
    return g.decals(pos, normals, heading, FOOTPRINT_RADII, FOOTPRINT_TINT, alpha * FOOTPRINT_STRENGTH)


def build(sim, t: float, show_gizmos: bool = False) -> tuple[dict, dict]:
    """Instance rows of this frame: ``(solid, overlay)`` dicts mesh name -> (n, 20) float32."""
    solid = {k: [] for k in MESHES}
    overlay = {k: [] for k in MESHES}
    c = sim.crowd
    for s in range(c.n_spiders):
        spider(c, s, solid)
        target_marker(c, s, sim.terrain, sim.obstacles, t, solid)
        waypoints(sim, s, solid)
        if show_gizmos:
            gizmos(sim, s, overlay)
    return ({k: g.concat(v) for k, v in solid.items()}, {k: g.concat(v) for k, v in overlay.items()})
