"""Which simulation made an entity."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(slots=True, frozen=True, eq=False)
class Owner:
    """Marks an entity Arakne created; one instance per simulation, compared by identity.

    ``Simulation.close()`` deletes exactly the entities carrying its own
    ``Owner``, so entities of yours are never taken, even after
    ``esper.clear_database()`` has handed their ids out again.
    ``world`` names the esper world the simulation lives in.
    """

    world: str
