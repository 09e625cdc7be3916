"""The ``render`` stage slot: a no-op until a renderer is attached (no GL import)."""

from __future__ import annotations

import esper


class RenderSlot(esper.Processor):
    """Placeholder for the ``render`` stage; ``play`` sets ``draw`` to its renderer."""

    name = "render"

    def __init__(self, draw=None) -> None:
        self.draw = draw

    def process(self, dt: float) -> None:
        if self.draw is not None:
            self.draw(dt)
