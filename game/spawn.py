"""Build the batched Crowd (and the leg entities) from level specs.

Runs at start and whenever a spider's number of leg pairs changes; the
per-spider loop here is build-time only, never per frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import esper
import numpy as np

from arakne.components import Body, Crowd, CrowdStore, Leg, LegTarget, Mover, Owner, Pole
from arakne.systems.frames import body_to_world, forward_on
from arakne.systems.layout import pole_offsets, rest_layout, rig_neighbours



@dataclass
class SpiderState:
    """What survives a leg rebuild: the body pose and the walk so far."""

    pos: np.ndarray
    yaw: float
    target: np.ndarray
    has_target: bool
    waypoint: int = 0
    steps: int = 0
    blocked_frames: int = 0
    up: tuple = (0.0, 1.0, 0.0)


START_PHASE = 0.5
"""The rhythm's phase at spawn of spider id 0: the legs half a cycle ahead (``order: "alternate"``: the
legs of even pair + side) start their stance, the others are half way into it."""
PHASE_STEP = (5.0 ** 0.5 - 1.0) / 2.0
"""Each spider id starts this much of a cycle after the one before (the golden ratio's part: the
phases of any number of spiders spread evenly round the cycle), so a crowd does not step in step."""


def start_phases(ids) -> np.ndarray:
    """(S,) the rhythm's phase at spawn of the spiders ``ids`` (0..1): ``START_PHASE + id * PHASE_STEP``."""
    p = START_PHASE + np.asarray(ids, dtype=np.float64) * PHASE_STEP
    return p - np.floor(p)


def build_crowd(specs: list, states: list[SpiderState], ids=None) -> Crowd:
    """Allocate and fill every array of a Crowd.

    Legs are placed at rest around each body: handles on their un-zig-zagged
    rest points, targets on the zig-zagged ones (so alternate legs step first),
    chains straight from root to handle (the first IK pass bends them).
    ``ids`` are the spiders' stable ids (default 0..S-1).
    """
    s_count = len(specs)
    leg_count = np.array([leg_total(sp) for sp in specs], dtype=np.int64)
    leg_start = np.concatenate([[0], np.cumsum(leg_count)[:-1]]).astype(np.int64) if s_count else np.zeros(0, np.int64)
    n = int(leg_count.sum())
    k = max((max_bones(sp) for sp in specs), default=1)

    c = Crowd()
    c.pos = np.array([st.pos for st in states], dtype=np.float64).reshape(s_count, 3)
    c.yaw = np.array([st.yaw for st in states], dtype=np.float64)
    c.last_pos = c.pos.copy()
    c.last_yaw = c.yaw.copy()
    c.up = np.array([st.up for st in states], dtype=np.float64).reshape(s_count, 3)
    c.forward = forward_on(c.up, c.yaw)
    c.last_up = c.up.copy()
    c.tilt = np.array([sp.body.tilt for sp in specs], dtype=np.float64)
    c.height_all = np.array([sp.body.height_from == "all" for sp in specs], dtype=bool)
    c.ground_set = np.zeros(s_count, bool)
    c.ground_ref = np.zeros(s_count)
    c.ground_vel = np.zeros(s_count)
    c.ground_raw = np.zeros(s_count)
    c.navigate = np.array([sp.mover.navigate for sp in specs], dtype=bool)
    c.avoid = np.array([sp.mover.avoid for sp in specs], dtype=bool)
    c.climb = np.array([sp.mover.climb for sp in specs], dtype=bool)
    c.size = np.array([[sp.body.width, sp.body.thickness, sp.body.length] for sp in specs],
                      dtype=np.float64).reshape(s_count, 3)
    c.default_height = np.array([sp.body.default_height for sp in specs], dtype=np.float64)
    c.blocked = np.zeros(s_count, bool)
    c.blocked_frames = np.array([st.blocked_frames for st in states], dtype=np.int64)
    c.steps = np.array([st.steps for st in states], dtype=np.int64)
    c.target = np.array([st.target for st in states], dtype=np.float64).reshape(s_count, 2)
    c.has_target = np.array([st.has_target for st in states], dtype=bool)
    c.waypoint = np.array([st.waypoint for st in states], dtype=np.int64)
    c.speed = np.zeros(s_count)
    c.move_speed = np.array([sp.mover.move_speed for sp in specs], dtype=np.float64)
    c.slow_distance = np.array([sp.mover.slow_distance for sp in specs], dtype=np.float64)
    c.stop_distance = np.array([sp.mover.stop_distance for sp in specs], dtype=np.float64)
    c.turn_speed = np.radians([sp.mover.turn_speed for sp in specs]).astype(np.float64)
    gaits = [sp.gait for sp in specs]
    for name in ("duty_slow", "duty_fall", "stride_speed", "max_stride", "gallop_speed", "walk_speed"):
        setattr(c, name, np.array([getattr(g, name) for g in gaits], dtype=np.float64))
    c.wave = np.array([g.order == "wave" for g in gaits], dtype=bool)
    c.rhythm = np.array([g.rhythm for g in gaits], dtype=bool)
    c.gait = np.zeros(s_count, dtype=np.int64)
    c.gait_want = np.zeros(s_count, dtype=np.int64)
    c.duty = np.zeros(s_count)
    c.stance = np.zeros(s_count)
    c.step_rate = np.zeros(s_count)
    c.swing_rate = np.zeros(s_count)
    c.swing_extra = np.zeros(s_count)
    c.facing = np.radians([sp.mover.facing for sp in specs]).astype(np.float64).reshape(s_count)
    c.leg_start = leg_start
    c.leg_count = leg_count
    c.spider_entity = np.full(s_count, -1, dtype=np.int64)
    c.ids = (np.arange(s_count, dtype=np.int64) if ids is None
             else np.asarray(ids, dtype=np.int64).reshape(s_count))
    c.phase = start_phases(c.ids)  # by id: the same level and seed give the same walk

    c.spider = np.repeat(np.arange(s_count), leg_count).astype(np.int64)
    c.index = np.concatenate([np.arange(m) for m in leg_count]).astype(np.int64) if n else np.zeros(0, np.int64)
    rows = np.arange(n)
    c.opp = leg_start[c.spider] + (c.index ^ 1)  # legs of a pair are adjacent rows (a rig's are set below)
    c.front = np.where(c.index >= 2, rows - 2, -1)
    c.back = np.where(c.index + 2 < leg_count[c.spider], rows + 2, -1)
    c.root_local = np.zeros((n, 3))
    c.rest_local = np.zeros((n, 3))
    c.pole_local = np.zeros((n, 3))
    handle_local = np.zeros((n, 3))
    c.lengths = np.zeros((n, k))
    c.nbones = np.zeros(n, dtype=np.int64)
    per_leg = {name: np.zeros(n) for name in
               ("step_gap", "step_height", "leg_speed", "max_step_height", "tolerance")}
    c.iterations = np.zeros(n, dtype=np.int64)
    for s, sp in enumerate(specs):
        legs, body = sp.legs, sp.body
        r = slice(int(leg_start[s]), int(leg_start[s] + leg_count[s]))
        if legs.rig is not None:
            _fill_rig(c, handle_local, r, legs.rig)
            for name in per_leg:
                per_leg[name][r] = getattr(legs, name)
            c.iterations[r] = legs.iterations
            continue
        natural = not sp.mover.climb  # climbers keep the report's layout (climb is tuned to it)
        roots, rests = rest_layout(legs.pairs, body.width, body.length, legs.handle_distance,
                                   legs.delta_z, body.default_height, even_spans=natural)
        _, handles = rest_layout(legs.pairs, body.width, body.length, legs.handle_distance,
                                 0.0, body.default_height, even_spans=natural)
        if natural and sp.gait.rhythm:  # the phase staggers the legs: each stance centres on its rest point
            rests = handles
        c.root_local[r], c.rest_local[r], handle_local[r] = roots, rests, handles
        c.pole_local[r] = pole_offsets(roots, handles, legs.pole_delta, over_foot=natural)
        seg = np.asarray(legs.segments, dtype=np.float64)
        c.lengths[r, : len(seg)] = seg
        c.nbones[r] = len(seg)
        for name in per_leg:
            per_leg[name][r] = getattr(legs, name)
        c.iterations[r] = legs.iterations
    for name, values in per_leg.items():
        setattr(c, name, values)

    c.handle = body_to_world(c.pos, c.up, c.forward, handle_local, c.spider) if n else np.zeros((0, 3))
    c.target_pos = body_to_world(c.pos, c.up, c.forward, c.rest_local, c.spider) if n else np.zeros((0, 3))
    c.pole = body_to_world(c.pos, c.up, c.forward, c.root_local + c.pole_local, c.spider) if n else np.zeros((0, 3))
    roots_w = body_to_world(c.pos, c.up, c.forward, c.root_local, c.spider) if n else np.zeros((0, 3))
    c.joints = np.zeros((n, k + 1, 3))
    direction = c.handle - roots_w
    direction /= np.maximum(np.linalg.norm(direction, axis=1, keepdims=True), 1e-9)
    cum = np.concatenate([np.zeros((n, 1)), np.cumsum(c.lengths, axis=1)], axis=1)
    c.joints[:] = roots_w[:, None, :] + cum[:, :, None] * direction[:, None, :]
    c.stepping = np.zeros(n, bool)
    c.step_from = c.handle.copy()
    c.step_t = np.zeros(n)
    c.ground_normal = np.tile([0.0, 1.0, 0.0], (n, 1))
    c.reach = c.lengths.sum(axis=1)
    c.leg_entity = np.full(n, -1, dtype=np.int64)
    return c


def leg_total(spec) -> int:
    """Number of legs of a spider spec: its rig's, else two a pair."""
    return len(spec.legs.rig) if spec.legs.rig is not None else 2 * int(spec.legs.pairs)


def max_bones(spec) -> int:
    """Most bones of any leg of a spider spec."""
    if spec.legs.rig is not None:
        return max(len(leg.segments) for leg in spec.legs.rig)
    return len(spec.legs.segments)


def _fill_rig(c: Crowd, handle_local: np.ndarray, r: slice, rig) -> None:
    """The leg rows ``r`` of a Crowd from a ``legs.rig``: roots, rests, poles, bones and neighbours.

    The feet start on their rest points; the neighbour tables come from the
    layout (:func:`systems.layout.rig_neighbours`), shifted to Crowd rows.
    """
    roots = np.array([leg.root for leg in rig], dtype=np.float64)
    c.root_local[r] = roots
    c.rest_local[r] = np.array([leg.rest for leg in rig], dtype=np.float64)
    handle_local[r] = c.rest_local[r]
    c.pole_local[r] = np.array([leg.pole for leg in rig], dtype=np.float64) - roots
    for i, leg in enumerate(rig):
        c.lengths[r.start + i, :len(leg.segments)] = leg.segments
        c.nbones[r.start + i] = len(leg.segments)
    opp, front, back = rig_neighbours(roots)
    for name, local in (("opp", opp), ("front", front), ("back", back)):
        getattr(c, name)[r] = np.where(local >= 0, local + r.start, -1)


def owned_by(ent: int, owner: Owner) -> bool:
    """True if entity ``ent`` exists in the current world and carries ``owner``."""
    return esper.entity_exists(ent) and esper.try_component(ent, Owner) is owner


def delete_owned(ents, owner: Owner) -> None:
    """Delete those of ``ents`` that are ``owner``'s (others are left alone)."""
    for ent in ents:
        if owned_by(int(ent), owner):
            esper.delete_entity(int(ent), immediate=True)


def bind_entities(crowd: Crowd, owner: Owner, store: CrowdStore, old: Crowd | None = None,
                  spiders=None, guests=frozenset()) -> None:
    """Create (or re-create) the esper entities and their view components.

    Every entity made carries ``owner``.  Spider entities are kept across
    rebuilds (their ids stay stable); leg entities are replaced, since a
    rebuild may change their number.  ``spiders`` (rows, default all) limits
    the work to those spiders (a spawn); an entity in ``guests`` is the
    game's own (``spawn(entity=)``): it gets the components but no Owner.
    """
    if old is not None:
        delete_owned(old.leg_entity, owner)
        crowd.spider_entity[:] = old.spider_entity[: crowd.n_spiders]
    rows = range(crowd.n_spiders) if spiders is None else spiders
    for s in rows:
        ent = int(crowd.spider_entity[s])
        sid = int(crowd.ids[s])
        if ent not in guests and (ent < 0 or not owned_by(ent, owner)):  # a game's own entity is kept
            ent = esper.create_entity(owner)
            crowd.spider_entity[s] = ent
        esper.add_component(ent, Body(store, sid))
        esper.add_component(ent, Mover(store, sid))
    for s in rows:
        ent, sid = int(crowd.spider_entity[s]), int(crowd.ids[s])
        start = int(crowd.leg_start[s])
        for i in range(int(crowd.leg_count[s])):
            crowd.leg_entity[start + i] = esper.create_entity(
                Leg(store, sid, ent, i), LegTarget(store, sid, i), Pole(store, sid, i), owner)
