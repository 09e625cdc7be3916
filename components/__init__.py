"""Plain data components of Arakne.

Every spider and leg component is a handle whose fields are *views* into one
batched store (:class:`Crowd`, found through a :class:`CrowdStore` by the
spider's stable id), so kernels work on all legs of all spiders at once while
esper still sees one :class:`Leg` per leg, and the components stay valid while
spiders come and go (their rows move, their ids do not).  The dataclasses are
frozen: write into the arrays in place (``body.position[:] = p``,
``body.yaw[...] = a``), never rebind a field.
"""

from arakne.components.crowd import Crowd, CrowdStore
from arakne.components.spider import Body, Mover
from arakne.components.leg import Leg, LegTarget, Pole
from arakne.components.ground import NoiseSettings, Obstacles, Terrain
from arakne.components.owner import Owner
from arakne.components.route import Route

__all__ = [
    "Body",
    "Crowd",
    "CrowdStore",
    "Leg",
    "LegTarget",
    "Mover",
    "NoiseSettings",
    "Obstacles",
    "Owner",
    "Pole",
    "Route",
    "Terrain",
]
