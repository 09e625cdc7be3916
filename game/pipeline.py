"""Named stages resolved into esper priorities (like Bevy's system sets).

The order is declared once, by name.  Mods insert by name with ``before=`` or
``after=``; unknown names, duplicates and impossible orders fail loudly with a
:class:`PipelineError` whose message says what to do instead.
"""

from __future__ import annotations

import difflib
import inspect
from dataclasses import dataclass
from typing import Any, Iterator

import esper
import numpy as np
from arakne.systems.common import DEFAULT_DT, bound_to

STAGES = ("navigate", "steering", "climb_steering", "terrain", "grounding", "climb_grounding", "gait", "body",
          "climb_body", "ik", "render")
"""Default stage order; ``render`` is only present when a window is open.

``steering``, ``grounding`` and ``body`` move the walkers only, ``climb_steering``,
``climb_grounding`` and ``climb_body`` the climbers only (``systems.modes``); the
others treat every spider alike.  docs/architecture.md has the table."""

OPTIONAL_STAGES = ("render",)
"""Stages that may be absent (headless).  While one was never added (and not
removed), anchoring to it is allowed: ``before=``/``after=`` it means "at the
end", so a mod that draws works unchanged in ``sim``."""


NEEDS = {"steering": ("navigate", "its corner and path arrays (the trace and the summary read the path too)")}
"""Built-in stages whose input another stage makes: stage -> (the stage it needs, what it reads of it).

A pipeline that keeps ``steering`` keeps a ``navigate`` (the built-in one, or
a mod's system under that name: ``replace('navigate', ...)``); see
:meth:`Pipeline.check_needs`.
"""


class PipelineError(ValueError):
    """A pipeline edit that cannot be honoured (unknown name, cycle, duplicate)."""


@dataclass(slots=True)
class _Entry:
    name: str
    processor: Any
    after: str | None = None
    before: str | None = None
    owner: str | None = None  # the mod that added (or last replaced) it, for error messages


def _default_name(processor: Any) -> str:
    name = getattr(processor, "name", None)
    return name if isinstance(name, str) and name else type(processor).__name__


def _check_processor(processor: Any, what: str) -> None:
    if isinstance(processor, type):
        raise PipelineError(f"{what}: got the class {processor.__name__}, not a processor; "
                            f"pass an instance: {processor.__name__}()")
    process = getattr(processor, "process", None)
    if not callable(process):
        raise PipelineError(f"{what}: {processor!r} is not a processor (it has no process(dt) method)")
    try:
        sig = inspect.signature(process)
    except (TypeError, ValueError):  # builtins and C callables: trust them
        return
    try:
        sig.bind(0.0)
    except TypeError:
        raise PipelineError(f"{what}: {type(processor).__name__}.process{sig} must accept one "
                            "argument, the time step dt") from None


def _check_name(value: Any, what: str) -> None:
    if value is not None and (not isinstance(value, str) or not value):
        raise PipelineError(f"{what} must be a system or stage name (a non-empty string), got {value!r}")


class Pipeline:
    """An ordered list of named systems.

    ``add(processor, name=None, before=None, after=None)`` inserts right after
    ``after`` (or right before ``before``); with neither, at the end (before
    ``render``).  ``replace(name, processor)`` swaps a system, ``remove(name)``
    drops one, ``names()`` lists the order, ``get(name)`` returns a system.
    ``install()`` hands the order to the current esper world as priorities.

    Every entry remembers who added it (``owner_of(name)``: the mod's name, or
    None for the built-in stages), so failures can name the mod.
    """

    def __init__(self) -> None:
        self._entries: list[_Entry] = []
        self._removed: dict[str, str | None] = {}  # name -> owner who removed it
        self.owner: str | None = None  # set by the mod loader while a mod's setup runs
        self._installed: list = []  # the Stages install() put into esper
        self._installed_world: str | None = None
        self.home = None  # systems.common.Home: the simulation whose crowd its stages drive

    # -- queries -----------------------------------------------------------
    def names(self) -> list[str]:
        """The system names in run order."""
        return [e.name for e in self._entries]

    def __contains__(self, name: object) -> bool:
        return any(e.name == name for e in self._entries)

    def __len__(self) -> int:
        return len(self._entries)

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())

    def __repr__(self) -> str:
        return f"Pipeline({' -> '.join(self.names())})"

    def get(self, name: str) -> Any:
        """The processor running under ``name`` (PipelineError if none)."""
        return self._entries[self._index(name)].processor

    def items(self) -> list[tuple[str, Any]]:
        """(name, processor) pairs in run order."""
        return [(e.name, e.processor) for e in self._entries]

    def entries(self) -> list[tuple[str, Any, str | None]]:
        """(name, processor, owner) triples in run order (owner: the mod, None for a built-in stage)."""
        return [(e.name, e.processor, e.owner) for e in self._entries]

    def owner_of(self, name: str) -> str | None:
        """The mod that added (or last replaced) ``name``; None for a built-in stage."""
        return self._entries[self._index(name)].owner

    def describe(self, name: str) -> str:
        """``system 'NAME'`` or ``system 'NAME' (mod M)`` for messages."""
        owner = self.owner_of(name) if name in self else None
        return f"system {name!r}" + (f" (mod {owner})" if owner else "")

    def _index(self, name: str) -> int:
        for i, e in enumerate(self._entries):
            if e.name == name:
                return i
        raise PipelineError(self._unknown(name))

    def _unknown(self, name: str) -> str:
        names = self.names()
        if name in self._removed:
            by = self._removed[name]
            hint = f"it was removed by mod {by}; " if by else "it was removed; "
        else:
            close = difflib.get_close_matches(str(name), names, n=1)
            hint = f"did you mean {close[0]!r}? " if close else ""
        known = ", ".join(names) or "none"
        return f"unknown system or stage {name!r} ({hint}known: {known})"

    def _absent_optional(self, name: str | None) -> bool:
        return name in OPTIONAL_STAGES and name not in self and name not in self._removed

    # -- edits -------------------------------------------------------------
    def add(self, processor: Any, *, name: str | None = None,
            before: str | None = None, after: str | None = None) -> str:
        """Insert ``processor`` and return the name it runs under.

        ``after=X`` puts it right after X, ``before=Y`` right before Y (X, Y are
        stage names or names of systems added earlier); with both, right after
        X, and Y must come later than X.  With neither it goes last (but before
        ``render``).
        """
        _check_name(name, "name")
        _check_name(before, "before")
        _check_name(after, "after")
        name = name or _default_name(processor)
        _check_processor(processor, f"add {name!r}")
        if name in self:
            i = self._index(name)
            owner = self._entries[i].owner
            by = f"by mod {owner}" if owner else "as a built-in stage"
            raise PipelineError(f"duplicate system name {name!r} (already added {by}); pick another "
                                f"name=, or use replace({name!r}, processor) to swap it")
        if name == before or name == after:
            raise PipelineError(f"{name!r} cannot be ordered relative to itself")
        # an absent optional stage (render, headless) means "at the end"
        if self._absent_optional(before):
            before = None
        if self._absent_optional(after):
            after = None
        if before is not None and after is not None:
            if before == after:
                raise PipelineError(f"cycle: {name!r} cannot run both before and after {before!r}")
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
            if self._entries and self._entries[-1].name == "render" and name != "render":
                pos -= 1
        entry = _Entry(name, processor, after, before, self.owner)
        self._entries.insert(pos, entry)
        try:
            self._check()
        except PipelineError:
            self._entries.remove(entry)
            raise
        self._removed.pop(name, None)
        return name

    def replace(self, name: str, processor: Any) -> Any:
        """Run ``processor`` in place of ``name`` (same slot, same name); returns the old one."""
        entry = self._entries[self._index(name)]
        _check_processor(processor, f"replace {name!r}")
        old, entry.processor = entry.processor, processor
        if self.owner is not None:
            entry.owner = self.owner
        return old

    def remove(self, name: str) -> Any:
        """Drop ``name``; later anchors to it fail as unknown.  Returns the processor."""
        entry = self._entries.pop(self._index(name))
        self._removed[name] = self.owner
        for e in self._entries:  # orders relative to the removed system go with it
            if e.after == name:
                e.after = None
            if e.before == name:
                e.before = None
        return entry.processor

    def check_needs(self) -> None:
        """Every stage present has the stages it reads (:data:`NEEDS`); PipelineError naming both if not.

        Run at the end of each mod's setup (a mod may remove a stage and add
        its own under the same name) and before the simulation starts.
        """
        for stage, (needed, what) in NEEDS.items():
            if stage in self and needed not in self:
                by = self._removed.get(needed)
                who = f" (removed by mod {by})" if by else (" (removed)" if needed in self._removed else "")
                raise PipelineError(
                    f"stage {needed!r}{who} cannot be left out: {stage!r} depends on it, it reads {what}; "
                    f"replace({needed!r}, processor) to run your own instead, or remove {stage!r} too")

    def _check(self) -> None:
        """Every recorded before/after constraint still holds."""
        pos = {e.name: i for i, e in enumerate(self._entries)}
        for e in self._entries:
            if e.after in pos and pos[e.after] >= pos[e.name]:
                raise PipelineError(f"cycle: {e.name!r} must run after {e.after!r}")
            if e.before in pos and pos[e.before] <= pos[e.name]:
                raise PipelineError(f"cycle: {e.name!r} must run before {e.before!r}")

    # -- esper -------------------------------------------------------------
    def install(self, base_priority: int = 0) -> None:
        """Register every system in the current esper world, highest priority first.

        Priorities run from ``base_priority + len(self)`` down to
        ``base_priority + 1``, so processors of your own game with priority
        ``<= base_priority`` run after Arakne's and higher ones before.  Each
        system goes in as a :class:`Stage` (see there): it runs under
        ``esper.process()`` and ``esper.process(dt)`` alike, on this pipeline's
        own simulation.  Only what this pipeline installed before is taken out
        again (wherever it went); your own processors stay.
        """
        self.uninstall()
        n = len(self._entries)
        stages = [Stage.make(e.name, e.processor, self) for e in self._entries]
        for i, stage in enumerate(stages):
            esper.add_processor(stage, priority=base_priority + n - i)
        self._installed = stages
        self._installed_world = esper.current_world

    def uninstall(self) -> None:
        """Take out of esper what :meth:`install` put there, and only that.

        Works from any world (it visits the one installed into and comes back)
        and through esper's public ``remove_processor``: every :class:`Stage`
        has a class of its own, so removing it by type removes exactly it.
        """
        installed, self._installed = self._installed, []
        world = getattr(self, "_installed_world", None)
        if not installed or world not in esper.list_worlds():
            return
        previous = esper.current_world
        esper.switch_world(world)
        try:
            for stage in installed:
                if esper.get_processor(type(stage)) is stage:
                    esper.remove_processor(type(stage))
        finally:
            esper.switch_world(previous)

    def installed(self) -> list[Stage]:
        """The esper processors :meth:`install` registered, in run order."""
        return list(self._installed)


def _dt_of(args: tuple, kwargs: dict) -> float:
    """The time step in an ``esper.process(...)`` call: ``dt=``, else a leading number, else the default."""
    dt = kwargs.get("dt", args[0] if args else None)
    if isinstance(dt, (int, float, np.floating, np.integer)) and not isinstance(dt, bool):
        return float(dt)
    return DEFAULT_DT


class Stage(esper.Processor):
    """One pipeline system as esper sees it.

    ``esper.process(*args)`` calls every processor with the game's own
    arguments; a Stage passes its system only the time step (``dt=`` or a
    leading number; :data:`~arakne.systems.common.DEFAULT_DT` when there is
    none, as under a bare ``esper.process()``), and binds the system to its
    pipeline's simulation (``the_crowd()`` is that simulation's Crowd).
    ``processor`` is the system, ``name`` its pipeline name.

    Each Stage is an instance of a class made for it (named
    ``Arakne[<name>]``, so ``esper.timed_process`` reports it by stage): esper
    keeps one processor per type, and a class of its own lets
    ``esper.remove_processor`` take out exactly this one, even beside a second
    simulation's systems or a processor of yours of the same class.
    """

    name: str
    processor: Any
    pipeline: Pipeline

    @classmethod
    def make(cls, name: str, processor: Any, pipeline: Pipeline) -> Stage:
        own = type(f"Arakne[{name}]", (cls,), {"__module__": cls.__module__})
        stage = own()
        stage.name, stage.processor, stage.pipeline = name, processor, pipeline
        return stage

    def process(self, *args: Any, **kwargs: Any) -> None:
        installed = self.pipeline._installed
        hooks = getattr(self.pipeline, "frame_hooks", None)  # (start, end) of the simulation's events
        if hooks is not None and installed and installed[0] is self:
            hooks[0]()
        with bound_to(self.pipeline.home):
            self.processor.process(_dt_of(args, kwargs))
        if hooks is not None and installed and installed[-1] is self:
            hooks[1]()

    def __repr__(self) -> str:
        return f"<Stage {self.name!r}: {self.processor!r}>"
