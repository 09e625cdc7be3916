"""The events a simulation tells the game after each step, through esper's own ``dispatch_event``.

The simulation keeps the state of the frame before (``Simulation._frame_start``);
:func:`step_events` compares it with the state after and :func:`dispatch`
sends what it found to the handlers of the caller's world, then to those set
only in the simulation's own (a mod's).
"""

from __future__ import annotations

import esper
import numpy as np
from arakne.systems.arrivals import new_arrivals

EVENTS = ("arakne_footfall", "arakne_arrived", "arakne_blocked", "arakne_unreachable")
"""The events a simulation dispatches after each step (DESIGN §8)."""


def drop_dead_handlers() -> None:
    """Forget the current world's handlers of our events whose object died.

    esper holds handlers weakly and removes a dead one from the registry of
    the world current when it dies, which misses (and leaves a dead
    reference that ``dispatch_event`` would call) when that was another world.
    """
    registry = esper.event_registry
    for name in EVENTS:
        refs = registry.get(name)
        if refs:
            dead = {ref for ref in refs if ref() is None}
            if dead:
                refs -= dead


def dispatch(sim, events: list[tuple]) -> None:
    """Send ``events`` to the handlers of the caller's world (current), then of this simulation's own.

    esper keeps handlers per world: a game's own are in its world, a
    mod's (set up inside the simulation's world) in that one.
    """
    if not events:
        return
    drop_dead_handlers()
    for event in events:
        esper.dispatch_event(*event)
    if sim.context != esper.current_world and sim.context in esper.list_worlds():
        called = {name: {ref() for ref in esper.event_registry.get(name, ())} for name in EVENTS}
        with sim.world():  # the handlers set only here (a mod's), each called once
            drop_dead_handlers()
            for event in events:
                for ref in list(esper.event_registry.get(event[0], ())):
                    func = ref()
                    if func is not None and func not in called[event[0]]:
                        func(*event[1:])


def _registry_of(context: str):
    """The event registry of world ``context`` read without switching to it (None: only by switching)."""
    if context == esper.current_world:
        return esper.event_registry
    entry = getattr(esper, "_context_map", {}).get(context)
    if isinstance(entry, tuple) and len(entry) == 11 and isinstance(entry[10], dict):
        return entry[10]
    return None


def listening(sim) -> set[str]:
    """Our events someone handles, in the caller's world or this simulation's."""
    registry = esper.event_registry
    names = {n for n in EVENTS if registry.get(n)}
    if sim.context != esper.current_world:
        own = _registry_of(sim.context)
        if own is not None:
            names.update(n for n in EVENTS if own.get(n))
        elif sim.context in esper.list_worlds():
            with sim.world():
                names |= {n for n in EVENTS if esper.event_registry.get(n)}
    return names


def step_events(sim, before) -> list[tuple]:
    """The events of the step just run, from the state ``before`` it (only those someone handles).

    Arrivals are tracked whether or not anyone listens, so a handler set
    later hears only the arrivals that come after it.
    """
    c = sim.crowd
    out: list[tuple] = []
    wanted = listening(sim)
    stepping, blocked, unreachable = before
    ids = c.ids
    if "arakne_footfall" in wanted and len(stepping) == c.n_legs:
        for r in np.flatnonzero(stepping & ~c.stepping):
            out.append(("arakne_footfall", sim, int(ids[c.spider[r]]), int(c.index[r]),
                        c.handle[r].copy()))
    if "arakne_blocked" in wanted and len(blocked) == c.n_spiders:
        for s in np.flatnonzero(c.blocked & ~blocked):
            out.append(("arakne_blocked", sim, int(ids[s])))
    if "arakne_unreachable" in wanted and len(c.unreachable) == c.n_spiders:
        was = unreachable if len(unreachable) == c.n_spiders else np.zeros(c.n_spiders, bool)
        for s in np.flatnonzero(c.unreachable & ~was):
            out.append(("arakne_unreachable", sim, int(ids[s]), tuple(map(float, c.target[s]))))
    route = sim.route
    if len(sim._arrived) == c.n_spiders and route.n_spiders == c.n_spiders:
        rows = sim._arrival_rows
        if len(rows) != c.n_spiders:
            rows = sim._arrival_rows = np.zeros(c.n_spiders, np.int64)
        n = new_arrivals(c.pos, c.target, c.has_target, c.stop_distance, route.count, c.waypoint, route.patrol,
                         sim._arrived, sim._arrived_target, rows)
        if n and "arakne_arrived" in wanted:
            out.extend(("arakne_arrived", sim, int(ids[s]), tuple(map(float, c.target[s]))) for s in rows[:n])
    return out
