"""The inspector's panel model: which level keys it shows, their ranges, and how a change applies.

No window, no ImGui: the panel (``game.inspector.panel``) draws what this
model lists and hands every edit to :meth:`Inspector.set`, so the binding is
tested headless.  Ranges come from the level schema (the pydantic models of
``game.level``): a value outside them, or one the level checks would reject
(a rest pose out of reach, ``stop_distance > slow_distance``, ...), can never
reach the simulation — numbers are clamped into the schema's range, then
moved back toward the last good value until the level checks pass.
"""

from __future__ import annotations

import math
import typing
from dataclasses import dataclass

from annotated_types import Ge, Gt, Le, Lt, MaxLen, MinLen
from arakne.game.level import (
    BodySpec,
    GaitSpec,
    LegsSpec,
    Level,
    MoverSpec,
    NoiseSpec,
    TerrainSpec,
    level_problems,
)
from arakne.game.level.models import RigLegSpec

__all__ = ["SPIDER_SECTIONS", "TERRAIN_SECTIONS", "Inspector", "Param", "Rejected", "params_of"]

#: the spider's parts the panel edits, with the spec class of each
SPIDER_SECTIONS = {"body": BodySpec, "legs": LegsSpec, "mover": MoverSpec, "gait": GaitSpec}
#: the keys of one leg of a ``legs.rig`` (section "rig": edited per leg, ``leg=`` its index)
RIG_SECTIONS = {"rig": RigLegSpec}
#: the legs keys a rig replaces (the panel hides them for a rig; the rig itself is the "rig" section)
RIG_REPLACES = ("pairs", "segments", "handle_distance", "delta_z", "pole_delta")
#: the terrain keys the panel edits ("terrain" = kind, seed, resolution; "noise" = every noise key)
TERRAIN_SECTIONS = {"terrain": TerrainSpec, "noise": NoiseSpec}
TERRAIN_KEYS = ("kind", "seed", "resolution")

#: slider spans for comfortable dragging (always inside the schema's range, widened to the
#: current value); the schema's own range is the hard limit either way
SOFT = {
    ("body", "width"): (0.1, 4.0), ("body", "length"): (0.1, 6.0),
    ("body", "thickness"): (0.05, 2.0), ("body", "default_height"): (0.05, 4.0),
    ("legs", "segments"): (0.05, 3.0), ("legs", "handle_distance"): (0.1, 6.0),
    ("legs", "pole_delta"): (-3.0, 3.0), ("legs", "step_gap"): (0.02, 3.0),
    ("legs", "step_height"): (0.0, 2.0), ("legs", "leg_speed"): (0.2, 40.0),
    ("legs", "delta_z"): (-1.5, 1.5), ("legs", "max_step_height"): (0.05, 4.0),
    ("legs", "tolerance"): (0.0001, 0.05),
    ("rig", "root"): (-3.0, 3.0), ("rig", "rest"): (-4.0, 4.0), ("rig", "segments"): (0.05, 3.0),
    ("rig", "pole"): (-4.0, 4.0), ("mover", "facing"): (-180.0, 180.0),
    ("mover", "move_speed"): (0.0, 10.0), ("mover", "slow_distance"): (0.1, 20.0),
    ("mover", "stop_distance"): (0.0, 5.0), ("mover", "turn_speed"): (0.0, 720.0),
    ("gait", "stride_speed"): (0.2, 10.0), ("gait", "gallop_speed"): (0.5, 12.0),
    ("gait", "walk_speed"): (0.5, 12.0),
    ("noise", "amplitude"): (0.0, 10.0), ("noise", "frequency"): (0.005, 1.0),
    ("noise", "min_value"): (-2.0, 2.0), ("noise", "strength"): (0.0, 5.0),
    ("noise", "offset"): (-100.0, 100.0), ("terrain", "resolution"): (2, 512),
}
#: an exclusive bound (gt/lt) becomes this close an inclusive one
OPEN_STEP = 1e-6


class Rejected(ValueError):
    """An edit the level checks refuse even at the nearest legal value."""


@dataclass(frozen=True)
class Param:
    """One editable level key.

    kind is ``float``, ``int``, ``bool``, ``choice`` (a Literal), ``vector``
    (fixed length) or ``list`` (a length between ``min_len`` and ``max_len``).
    ``lo``/``hi`` are the schema's inclusive limits of a number (or of each
    item), ``soft_lo``/``soft_hi`` the slider's span inside them.
    """

    section: str
    key: str
    kind: str
    lo: float | None = None
    hi: float | None = None
    soft_lo: float | None = None
    soft_hi: float | None = None
    min_len: int = 0
    max_len: int = 0
    choices: tuple = ()
    help: str = ""

    @property
    def path(self) -> str:
        return f"{self.section}.{self.key}"

    @property
    def integer(self) -> bool:
        return self.kind == "int"

    def clamp(self, value: float) -> float:
        """``value`` inside the schema's range (an int for an int key)."""
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise Rejected(f"{self.path}: expected a number (got {value!r})")
        if not math.isfinite(value):
            raise Rejected(f"{self.path}: expected a finite number (got {value})")
        v = round(value) if self.integer else float(value)
        if self.lo is not None:
            v = max(v, self.lo)
        if self.hi is not None:
            v = min(v, self.hi)
        return v

    def slider_span(self, current) -> tuple[float, float]:
        """The slider's (min, max): the soft span widened to hold ``current``, inside the schema's."""
        lo, hi = self.soft_lo, self.soft_hi
        values = current if isinstance(current, (list, tuple)) else [current]
        lo = min([lo, *values]) if lo is not None else min(values)
        hi = max([hi, *values]) if hi is not None else max(values)
        return self.clamp(lo), self.clamp(hi)


def _bounds(metadata, integer: bool = False) -> tuple[float | None, float | None]:
    step = 1 if integer else OPEN_STEP
    lo = hi = None
    for m in metadata:
        if isinstance(m, Ge):
            lo = m.ge
        elif isinstance(m, Gt):
            lo = m.gt + step
        elif isinstance(m, Le):
            hi = m.le
        elif isinstance(m, Lt):
            hi = m.lt - step
    return lo, hi


def _param(section: str, key: str, info) -> Param:
    tp = info.annotation
    help_text = info.description or ""
    if typing.get_origin(tp) is typing.Literal:
        return Param(section, key, "choice", choices=typing.get_args(tp), help=help_text)
    if tp is bool:
        return Param(section, key, "bool", help=help_text)
    soft = SOFT.get((section, key), (None, None))
    if typing.get_origin(tp) is list:
        (item,) = typing.get_args(tp)
        inner = [m for a in typing.get_args(item)[1:] for m in getattr(a, "metadata", [])]
        lo, hi = _bounds(inner)
        n_lo = next((m.min_length for m in info.metadata if isinstance(m, MinLen)), 0)
        n_hi = next((m.max_length for m in info.metadata if isinstance(m, MaxLen)), 0)
        kind = "vector" if n_lo == n_hi else "list"
        return Param(section, key, kind, lo, hi, *_soft(soft, lo, hi), min_len=n_lo, max_len=n_hi,
                     help=help_text)
    kind = "int" if tp is int else "float"
    lo, hi = _bounds(info.metadata, integer=kind == "int")
    return Param(section, key, kind, lo, hi, *_soft(soft, lo, hi), help=help_text)


def _soft(soft, lo, hi) -> tuple:
    s_lo, s_hi = soft
    s_lo = lo if s_lo is None else (s_lo if lo is None else max(s_lo, lo))
    s_hi = hi if s_hi is None else (s_hi if hi is None else min(s_hi, hi))
    return s_lo, s_hi


def params_of(section: str) -> list[Param]:
    """Every editable key of one section, in the schema's order."""
    spec = {**SPIDER_SECTIONS, **RIG_SECTIONS, **TERRAIN_SECTIONS}[section]
    keys = TERRAIN_KEYS if section == "terrain" else tuple(k for k in spec.model_fields
                                                             if (section, k) != ("legs", "rig"))
    return [_param(section, k, spec.model_fields[k]) for k in keys]


def _path(p: Param, leg: int | None) -> str:
    """The level path of a key as a message names it (``legs.rig[3].pole`` for a rig leg's)."""
    return f"legs.rig[{leg}].{p.key}" if p.section in RIG_SECTIONS else p.path


class Inspector:
    """Binds the panel to one :class:`~game.world.Simulation` and the level it came from.

    ``sections`` maps a section name to its :class:`Param` list; ``value``
    reads the live value, ``set`` validates and applies one, ``tuned_level``
    is the level with every change so far (what ``Ctrl+S`` saves).  The
    ``rig`` section holds the keys of one leg of a ``legs.rig`` (root, rest,
    segments, pole): ``value``/``set`` take that leg's index as ``leg=``.
    """

    def __init__(self, sim):
        self.sim = sim
        self.terrain_spec: TerrainSpec = sim.level.terrain
        self.sections = {name: params_of(name) for name in (*SPIDER_SECTIONS, *RIG_SECTIONS, *TERRAIN_SECTIONS)}
        #: the last refusal, for the panel to show (None after a good edit)
        self.message: str | None = None
        self.changes = 0

    def param(self, path: str) -> Param:
        section, key = path.split(".", 1)
        for p in self.sections[section]:
            if p.key == key:
                return p
        raise KeyError(path)

    # -- reading -----------------------------------------------------------------
    def rig_legs(self, spider: int = 0) -> int:
        """Number of legs of spider ``spider``'s rig (0: it has the pair layout)."""
        rig = self.sim.specs[spider].legs.rig
        return 0 if rig is None else len(rig)

    def value(self, param: Param | str, spider: int = 0, leg: int | None = None):
        p = self.param(param) if isinstance(param, str) else param
        if p.section in RIG_SECTIONS:
            part = self._rig_leg(spider, leg)
        elif p.section in SPIDER_SECTIONS:
            part = getattr(self.sim.specs[spider], p.section)
        elif p.section == "noise":
            part = self.terrain_spec.noise
        else:
            part = self.terrain_spec
        v = getattr(part, p.key)
        return list(v) if isinstance(v, list) else v

    def _rig_leg(self, spider: int, leg: int | None):
        rig = self.sim.specs[spider].legs.rig
        if rig is None:
            raise Rejected(f"spider {spider + 1} has no legs.rig (its legs are pairs)")
        if leg is None or not 0 <= leg < len(rig):
            raise Rejected(f"legs.rig: no leg {leg} (the rig has {len(rig)})")
        return rig[leg]

    # -- writing -----------------------------------------------------------------
    def set(self, param: Param | str, value, spider: int = 0, leg: int | None = None):
        """Check ``value`` against the schema and the level checks, then apply it live.

        Numbers are clamped to the schema's range; when the level checks
        refuse the result, a number is moved back toward the current value
        (bisection) to the nearest one they accept.  Returns the value
        applied; raises :class:`Rejected` (and leaves everything as it was)
        when no such value exists.
        """
        p = self.param(param) if isinstance(param, str) else param
        value = self._coerce(p, value)
        old = self.value(p, spider, leg)
        self.message = None
        if value == old:
            return old
        if self._problem(p, value, spider, leg) is not None:
            value = self._nearest_legal(p, old, value, spider, leg)
        self._apply(p, value, spider, leg)
        self.changes += 1
        return value

    def _coerce(self, p: Param, value):
        if p.kind == "bool":
            return bool(value)
        if p.kind == "choice":
            if value not in p.choices:
                raise Rejected(f"{p.path}: must be one of {', '.join(map(str, p.choices))} (got {value})")
            return value
        if p.kind in ("vector", "list"):
            items = [p.clamp(v) for v in value]
            n = len(items)
            if not p.min_len <= n <= p.max_len:
                raise Rejected(f"{p.path}: needs {p.min_len}..{p.max_len} values (got {n})")
            return items
        return p.clamp(value)

    def _nearest_legal(self, p: Param, old, new, spider: int, leg: int | None = None):
        problem = self._problem(p, new, spider, leg)
        numeric = p.kind in ("float", "int") or (p.kind in ("vector", "list") and len(old) == len(new))
        if not numeric or self._problem(p, old, spider, leg) is not None:
            self.message = f"{_path(p, leg)}: {problem}"
            raise Rejected(self.message)
        mix = (lambda t: p.clamp(old + t * (new - old))) if p.kind in ("float", "int") else \
              (lambda t: [p.clamp(a + t * (b - a)) for a, b in zip(old, new)])
        good, bad = 0.0, 1.0
        for _ in range(30):
            mid = 0.5 * (good + bad)
            if self._problem(p, mix(mid), spider, leg) is None:
                good = mid
            else:
                bad = mid
        best = mix(good)
        if best == old:
            self.message = f"{_path(p, leg)}: {problem}"
            raise Rejected(self.message)
        self.message = f"{_path(p, leg)}: stopped at the limit ({problem})"
        return best

    def _candidate(self, p: Param, value, spider: int, leg: int | None = None):
        """(spider spec or None, terrain spec) with ``value`` in place, schema-validated."""
        if p.section in RIG_SECTIONS:
            sp = self.sim.specs[spider]
            old = self._rig_leg(spider, leg)
            rig = list(sp.legs.rig)
            rig[leg] = RigLegSpec.model_validate({**old.model_dump(), p.key: value})
            return sp.model_copy(update={"legs": sp.legs.model_copy(update={"rig": rig})}), self.terrain_spec
        if p.section in SPIDER_SECTIONS:
            sp = self.sim.specs[spider]
            part = getattr(sp, p.section)
            new_part = type(part).model_validate({**part.model_dump(), p.key: value})
            return sp.model_copy(update={p.section: new_part}), self.terrain_spec
        t = self.terrain_spec
        if p.section == "noise":
            noise = NoiseSpec.model_validate({**t.noise.model_dump(), p.key: value})
            return None, t.model_copy(update={"noise": noise})
        data = {**t.model_dump(), p.key: value}
        data["noise"] = t.noise
        return None, TerrainSpec.model_validate(data)

    def _problem(self, p: Param, value, spider: int, leg: int | None = None) -> str | None:
        from pydantic import ValidationError

        try:
            sp, terrain = self._candidate(p, value, spider, leg)
        except ValidationError as exc:
            return exc.errors()[0]["msg"]
        if sp is None:  # a terrain key: the level's own limit on how steep noise may be
            from arakne.game.level.checks import MAX_STEEPNESS, steepness

            steep = steepness(terrain)
            if steep > MAX_STEEPNESS:
                return f"the ground would be cliffs everywhere (steepness {steep:.3g}, at most {MAX_STEEPNESS:g})"
            return None
        specs = list(self.sim.specs)
        specs[spider] = sp
        level = self.sim.level.model_copy(update={"spiders": specs, "terrain": terrain})
        problems = [e for e in level_problems(level, "") if e.path.startswith(f"spiders[{spider}]")]
        return problems[0].message if problems else None

    def _apply(self, p: Param, value, spider: int, leg: int | None = None) -> None:
        sp, terrain = self._candidate(p, value, spider, leg)
        if sp is not None:
            self.sim.set_spec(spider, sp)
            return
        self.terrain_spec = terrain
        self._apply_terrain(terrain)

    def _apply_terrain(self, spec: TerrainSpec) -> None:
        """Copy the terrain spec into the live Terrain and have it regenerated."""
        from arakne.components import NoiseSettings
        from arakne.systems.terrain import regenerate

        t = self.sim.terrain
        n = spec.noise
        t.kind, t.seed, t.resolution = spec.kind, int(spec.seed), int(spec.resolution)
        t.noise = NoiseSettings(amplitude=n.amplitude, frequency=n.frequency, octaves=n.octaves,
                                persistence=n.persistence, lacunarity=n.lacunarity,
                                min_value=n.min_value, strength=n.strength, offset=tuple(n.offset))
        regenerate(t)  # at once, paused or not
        c = self.sim.crowd
        if c.n_spiders:  # stand the spiders on the new ground where they are
            half = float(t.size) / 2.0  # place() takes points on the terrain square only
            self.sim.place([(min(max(float(p[0]), -half), half), min(max(float(p[2]), -half), half), float(y))
                            for p, y in zip(c.pos, c.yaw)])

    # -- the pipeline --------------------------------------------------------------
    def systems(self) -> list[tuple[str, str, bool]]:
        """(name, owner, enabled) of every system in pipeline order; owner is a mod or ``arakne``."""
        pl = self.sim.pipeline
        return [(name, pl.owner_of(name) or "arakne", name not in self.sim.disabled)
                for name in pl.names()]

    def set_enabled(self, name: str, enabled: bool) -> None:
        """Switch one system off (skipped by every step) or back on."""
        if name not in self.sim.pipeline:
            raise KeyError(name)
        if enabled:
            self.sim.disabled.pop(name, None)
        else:
            self.sim.disabled.setdefault(name, "switched off in the inspector")

    # -- the level -----------------------------------------------------------------
    def tuned_level(self) -> Level:
        """The level as tuned so far: the spiders' settings and the terrain, all else as loaded."""
        return self.sim.level.model_copy(update={"spiders": list(self.sim.specs),
                                                 "terrain": self.terrain_spec})
