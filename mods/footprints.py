"""Footprints: leave a mark where each foot lands; marks fade and expire.

    arakne sim playground --mod mods/footprints.py
    arakne play playground --mod mods/footprints.py

Adds the system ``footprints`` right after ``gait``.  Each landing, told by
the simulation's ``arakne_footfall`` event (``esper.set_handler``), becomes a
new esper entity with a :class:`Footprint` component; marks
age every frame, expire after ``life`` seconds, and the oldest go first when
there are more than ``cap``.  A game does the same for a sound or a dust puff;
see ``mods/wave_gait.py`` for batched numpy over the whole Crowd.

The Footprint component (for renderers and other mods)
------------------------------------------------------
``Footprint(position, heading, spider, leg, age, life, serial)``

position : (3,) float64, world point where the foot landed (on the ground).
heading : float, radians about +y of the leg's outward direction (root to
    foot, projected on the ground), to orient an elongated print.
spider : int, the spider's esper entity; leg : int, the leg index (2k left).
age, life : float seconds; draw with opacity ``fp.alpha = 1 - age / life``.
serial : int, creation order (oldest first).

Renderer contract: the system is named ``footprints``;
``sim.pipeline.get("footprints").component`` is this class (query it with
``esper.get_component(...)``), and ``.marks()`` returns ``(positions (n, 3),
alpha (n,))`` numpy arrays, oldest first, for drawing them in one batch.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass

import esper
import numpy as np


CAP = 400
"""Most marks alive at once (all spiders together)."""
LIFE = 10.0
"""Seconds a mark lasts."""


@dataclass(slots=True)
class Footprint:
    """A footprint on the ground (plain mutable data owned by this mod)."""

    position: np.ndarray
    heading: float
    spider: int
    leg: int
    age: float = 0.0
    life: float = LIFE
    serial: int = 0

    @property
    def alpha(self) -> float:
        """Opacity, 1 when fresh down to 0 when it expires."""
        return max(0.0, 1.0 - self.age / self.life) if self.life > 0 else 0.0


_LIVE: "weakref.WeakSet[Footprints]" = weakref.WeakSet()
"""The Footprints systems alive (esper holds handlers weakly; a plain module function never dies)."""


def _on_footfall(sim, sid: int, leg: int, position) -> None:
    for system in list(_LIVE):
        system.on_footfall(sim, sid, leg, position)


class Footprints:
    """Spawns a :class:`Footprint` entity at every landing; ages and caps them."""

    name = "footprints"
    component = Footprint

    def __init__(self, cap: int = CAP, life: float = LIFE) -> None:
        self.cap = int(cap)
        self.life = float(life)
        self.made = 0  # marks made so far (the next serial)
        self.pipeline = None  # the pipeline this system is in (its simulation's events only)
        _LIVE.add(self)
        esper.set_handler("arakne_footfall", _on_footfall)  # in the world current at setup: the simulation's

    def on_footfall(self, sim, sid: int, leg: int, position) -> None:
        """A foot of spider ``sid`` landed at ``position`` (the ``arakne_footfall`` event)."""
        if self.pipeline is not None and getattr(sim, "pipeline", None) is not self.pipeline:
            return  # another simulation's foot
        c = sim.crowd
        row = sim.store.leg_row(sid, leg)
        out = np.asarray(position) - c.joints[row, 0]  # root to foot
        heading = math.atan2(float(out[0]), float(out[2])) if np.any(out[[0, 2]]) else 0.0
        mark = Footprint(position=np.array(position, dtype=np.float64), heading=heading,
                         spider=int(c.spider_entity[c.spider[row]]), leg=int(leg), life=self.life,
                         serial=self.made)
        self.made += 1
        with sim.world():  # the marks live beside the spiders
            esper.create_entity(mark)

    def process(self, dt: float) -> None:
        # 1. age the marks; collect the expired ones (delete after the loop)
        alive, dead = [], []  # alive: (serial, entity); dead: entity
        for ent, fp in esper.get_component(Footprint):
            fp.age += dt
            if fp.age >= fp.life:
                dead.append(ent)
            else:
                alive.append((fp.serial, ent))

        # 3. over the cap: the oldest go first
        if len(alive) > self.cap:
            alive.sort()
            dead.extend(ent for _, ent in alive[: len(alive) - self.cap])
        for ent in dead:
            esper.delete_entity(ent, immediate=True)

    def marks(self) -> tuple[np.ndarray, np.ndarray]:
        """All marks as arrays, oldest first: positions (n, 3) and alpha (n,)."""
        fps = sorted((fp for _, fp in esper.get_component(Footprint)), key=lambda f: f.serial)
        if not fps:
            return np.zeros((0, 3)), np.zeros(0)
        return np.array([f.position for f in fps]), np.array([f.alpha for f in fps])


def setup(pipeline) -> None:
    fp = Footprints()
    fp.pipeline = pipeline
    pipeline.add(fp, after="gait")
