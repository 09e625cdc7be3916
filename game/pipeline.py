"""Named stages resolved into esper priorities (like Bevy's system sets).

The order is declared once, by name.  Mods insert by name with ``before=`` or
``after=``; unknown names, duplicates and impossible orders fail loudly.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import esper

STAGES = ("steering", "terrain", "grounding", "gait", "body", "ik", "render")
"""Default stage order; ``render`` is only present when a window is open."""


class PipelineError(ValueError):
    """A pipeline edit that cannot be honoured (unknown name, cycle, duplicate)."""


@dataclass(slots=True)
class _Entry:
    name: str
    processor: Any
    after: str | None = None
    before: str | None = None
    owner: str | None = None  # the mod that added it, for error messages


def _default_name(processor: Any) -> str:
    name = getattr(processor, "name", None)
    return name if isinstance(name, str) and name else type(processor).__name__


class Pipeline:
    """An ordered list of named systems.

    ``add(processor, name=None, before=None, after=None)`` inserts right after
    ``after`` (or right before ``before``); with neither, at the end (before
    ``render``).  ``replace(name, processor)`` swaps a system, ``remove(name)``
    drops one, ``names()`` lists the order.  ``install()`` hands the order to
    the current esper world as priorities.
    """

    def __init__(self) -> None:
        self._entries: list[_Entry] = []
        self.owner: str | None = None  # set by the mod loader while a mod's setup runs

    # -- queries -----------------------------------------------------------
    def names(self) -> list[str]:
        return [e.name for e in self._entries]

    def __contains__(self, name: str) -> bool:
        return any(e.name == name for e in self._entries)

    def __len__(self) -> int:
        return len(self._entries)

    def get(self, name: str) -> Any:
        return self._entries[self._index(name)].processor

    def items(self) -> list[tuple[str, Any]]:
        return [(e.name, e.processor) for e in self._entries]

    def _index(self, name: str) -> int:
        for i, e in enumerate(self._entries):
            if e.name == name:
                return i
        known = ", ".join(self.names()) or "none"
        raise PipelineError(f"unknown system or stage {name!r} (known: {known})")

    # -- edits -------------------------------------------------------------
    def add(self, processor: Any, *, name: str | None = None,
            before: str | None = None, after: str | None = None) -> str:
        if not hasattr(processor, "process") or not callable(processor.process):
            raise PipelineError(f"{processor!r} is not a processor (it has no process() method)")
        name = name or _default_name(processor)
        if name in self:
            raise PipelineError(f"duplicate system name {name!r}")
        if before is not None and after is not None:
            lo, hi = self._index(after), self._index(before)
            if lo >= hi:
                raise PipelineError(
                    f"cycle: {name!r} cannot run after {after!r} and before {before!r}, "
                    f"since {after!r} already runs after {before!r}")
            pos = lo + 1
        elif after is not None:
            pos = self._index(after) + 1
        elif before is not None:
            pos = self._index(before)
        else:
            pos = len(self._entries)
            if self._entries and self._entries[-1].name == "render":
                pos -= 1
        self._entries.insert(pos, _Entry(name, processor, after, before, self.owner))
        self._check()
        return name

    def replace(self, name: str, processor: Any) -> None:
        if not hasattr(processor, "process") or not callable(processor.process):
            raise PipelineError(f"{processor!r} is not a processor (it has no process() method)")
        self._entries[self._index(name)].processor = processor

    def remove(self, name: str) -> Any:
        return self._entries.pop(self._index(name)).processor

    def _check(self) -> None:
        """Every recorded before/after constraint still holds."""
        pos = {e.name: i for i, e in enumerate(self._entries)}
        for e in self._entries:
            if e.after in pos and pos[e.after] >= pos[e.name]:
                raise PipelineError(f"cycle: {e.name!r} must run after {e.after!r}")
            if e.before in pos and pos[e.before] <= pos[e.name]:
                raise PipelineError(f"cycle: {e.name!r} must run before {e.before!r}")

    # -- esper -------------------------------------------------------------
    def install(self) -> None:
        """Register every system in the current esper world, highest priority first."""
        for proc in list(esper._processors):
            esper.remove_processor(type(proc))
        n = len(self._entries)
        for i, e in enumerate(self._entries):
            esper.add_processor(e.processor, priority=n - i)
