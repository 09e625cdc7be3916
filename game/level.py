"""Level files, format 1: models, strict loading, one-line errors, JSON Schema.

A level is a JSON object (the format: docs/levels.md). Loading is strict:

* unknown keys are errors, with a did-you-mean suggestion;
* numbers must be JSON numbers (no strings, no ``true``/``false``), finite
  (the ``NaN``/``Infinity`` literals Python's :mod:`json` accepts are
  rejected, as are overflowing literals such as ``1e999``); integers are
  accepted where a float is expected, not the other way round;
* vectors have a fixed length; values have sane ranges;
* duplicate keys in one object are errors;
* semantic checks: ``stop_distance <= slow_distance``; spider positions,
  spider targets and waypoints inside the terrain square; the body height
  below the leg chain length; the rest pose of every leg reachable with a
  step gap to spare (see :func:`reach_problem`).

Every problem is a :class:`game.errors.UserError` naming the file and the JSON
path of the offending value (``terrain.noise.octaves``,
``spiders[0].legs.segments[2]``, ``$`` for the whole document).
:func:`load_level` raises the first one (deterministically);
:func:`validate_all` returns them all.

Sane caps (documented in the schema too; the first three live in
:mod:`game.constants`): ``legs.pairs`` 1..MAX_PAIRS (16), ``legs.segments``
1..MAX_SEGMENTS (8) bones, at most MAX_SPIDERS (16 384) spiders,
``terrain.resolution`` 2..1024, ``noise.octaves`` 1..12, ``legs.iterations`` 1..100,
coordinates within +-100 km (``COORD_LIMIT``), lengths up to 10 km
(``SIZE_LIMIT``).

Use :func:`load_level` / :func:`parse_level` for user input: constructing the
models directly runs the per-field checks but not the semantic ones (call
:func:`check_level` for those).
"""

from __future__ import annotations

import difflib
import json
import os
import types
import typing
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal, Union

import numpy as np
from arakne.game.constants import MAX_PAIRS, MAX_SEGMENTS, MAX_SPIDERS
from arakne.game.errors import UserError
from arakne.systems.layout import rest_layout
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    PrivateAttr,
    ValidationError,
    field_validator,
)
from pydantic.fields import FieldInfo

__all__ = [
    "FORMAT",
    "MAX_PAIRS",
    "MAX_SEGMENTS",
    "MAX_SPIDERS",
    "REACH_MARGIN",
    "Level",
    "TerrainSpec",
    "NoiseSpec",
    "BoxSpec",
    "RampSpec",
    "SphereSpec",
    "CylinderSpec",
    "Obstacle",
    "SpiderSpec",
    "BodySpec",
    "LegsSpec",
    "MoverSpec",
    "load_level",
    "parse_level",
    "validate_all",
    "validate_data",
    "check_level",
    "level_problems",
    "reach_problem",
    "shipped_levels",
    "level_schema",
    "level_to_dict",
    "format_path",
]

FORMAT = 1
COORD_LIMIT = 1.0e5
SIZE_LIMIT = 1.0e4
REACH_MARGIN = 0.98

# ---------------------------------------------------------------------------
# field types
# ---------------------------------------------------------------------------

Number = Annotated[float, Field(allow_inf_nan=False)]
Coord = Annotated[float, Field(ge=-COORD_LIMIT, le=COORD_LIMIT, allow_inf_nan=False)]
Positive = Annotated[float, Field(gt=0, le=SIZE_LIMIT, allow_inf_nan=False)]
NonNegative = Annotated[float, Field(ge=0, le=SIZE_LIMIT, allow_inf_nan=False)]
Vec2 = Annotated[list[Coord], Field(min_length=2, max_length=2)]
Vec3 = Annotated[list[Coord], Field(min_length=3, max_length=3)]
Size3 = Annotated[list[Positive], Field(min_length=3, max_length=3)]


class _Spec(BaseModel):
    model_config = ConfigDict(
        extra="forbid",
        strict=True,
        allow_inf_nan=False,
        validate_default=False,
    )


# ---------------------------------------------------------------------------
# terrain
# ---------------------------------------------------------------------------


class NoiseSpec(_Spec):
    """Noise parameters of a ``noise`` terrain (layered simplex noise, see docs/algorithms.md)."""

    amplitude: NonNegative = Field(1.0, description="Vertical scale of the noise (m).")
    frequency: Annotated[float, Field(gt=0, le=100.0)] = Field(
        0.08, description="Base frequency (1/m): how rough the ground is."
    )
    octaves: Annotated[int, Field(ge=1, le=12)] = Field(
        4, description="Number of noise layers summed per point (1..12)."
    )
    persistence: Annotated[float, Field(ge=0, le=1.0)] = Field(
        0.5, description="Amplitude factor per extra octave (0..1)."
    )
    lacunarity: Annotated[float, Field(ge=1.0, le=16.0)] = Field(
        2.0, description="Frequency factor per extra octave (1..16)."
    )
    min_value: Annotated[float, Field(ge=-SIZE_LIMIT, le=SIZE_LIMIT)] = Field(
        0.0, description="Noise values below this are clamped, for flat low regions."
    )
    strength: NonNegative = Field(1.0, description="Overall multiplier of the height.")
    offset: Vec2 = Field(
        default_factory=lambda: [0.0, 0.0], description="[x, z] shift of the noise pattern."
    )


class TerrainSpec(_Spec):
    """The ground: a square centred on the origin."""

    kind: Literal["plane", "noise"] = Field(description='"plane" (flat) or "noise" (heightfield).')
    size: Positive = Field(40.0, description="Side of the terrain square (m), centred on the origin.")
    resolution: Annotated[int, Field(ge=2, le=1024)] = Field(
        128, description="Heightfield vertices per side (2..1024)."
    )
    seed: Annotated[int, Field(ge=-(2**63), le=2**63 - 1)] = Field(0, description="Noise seed.")
    noise: NoiseSpec = Field(default_factory=NoiseSpec, description="Noise parameters (noise only).")


# ---------------------------------------------------------------------------
# obstacles
# ---------------------------------------------------------------------------


class BoxSpec(_Spec):
    """An oriented box; feet may stand on it."""

    shape: Literal["box"]
    center: Vec3 = Field(description="[x, y, z] of the box centre (m).")
    size: Size3 = Field(description="[sx, sy, sz] full extents (m), all > 0.")
    yaw: Coord = Field(0.0, description="Turn about +y (degrees).")


class RampSpec(_Spec):
    """A ramp filling its box's footprint, rising along local +z from the
    bottom face to the top face."""

    shape: Literal["ramp"]
    center: Vec3 = Field(description="[x, y, z] of the ramp's box centre (m).")
    size: Size3 = Field(description="[sx, sy, sz] full extents of the ramp's box (m), all > 0.")
    yaw: Coord = Field(0.0, description="Turn about +y (degrees).")


class SphereSpec(_Spec):
    """A sphere."""

    shape: Literal["sphere"]
    center: Vec3 = Field(description="[x, y, z] of the centre (m).")
    radius: Positive = Field(description="Radius (m), > 0.")


class CylinderSpec(_Spec):
    """An upright cylinder (axis along +y), centred on ``center``."""

    shape: Literal["cylinder"]
    center: Vec3 = Field(description="[x, y, z] of the centre (m).")
    radius: Positive = Field(description="Radius (m), > 0.")
    height: Positive = Field(description="Height along y (m), > 0.")


Obstacle = Annotated[
    Union[BoxSpec, RampSpec, SphereSpec, CylinderSpec],
    Field(discriminator="shape"),
]

_SHAPES: dict[str, type[_Spec]] = {
    "box": BoxSpec,
    "ramp": RampSpec,
    "sphere": SphereSpec,
    "cylinder": CylinderSpec,
}

# ---------------------------------------------------------------------------
# spiders
# ---------------------------------------------------------------------------


class BodySpec(_Spec):
    """The spider's body; its collision box is [width, thickness, length]."""

    width: Positive = Field(1.0, description="Body width, x (m).")
    length: Positive = Field(1.4, description="Body length, z (m).")
    thickness: Positive = Field(0.3, description="Body thickness, y (m).")
    default_height: Positive = Field(0.6, description="Rest height of the body centre above the ground (m).")
    tilt: Annotated[float, Field(ge=0, le=1, allow_inf_nan=False)] = Field(
        1.0, description="How far the body's up follows the plane of its planted feet: 0 level, 1 fully (0..1)."
    )


class LegsSpec(_Spec):
    """The legs: ``pairs`` pairs of FABRIK chains, front to back."""

    pairs: Annotated[int, Field(ge=1, le=MAX_PAIRS)] = Field(
        4, description=f"Number of leg pairs (1..{MAX_PAIRS})."
    )
    segments: Annotated[list[Positive], Field(min_length=1, max_length=MAX_SEGMENTS)] = Field(
        default_factory=lambda: [0.6, 0.8, 0.9],
        description=f"Bone lengths root to tip (m), 1..{MAX_SEGMENTS} bones, each > 0.",
    )
    handle_distance: Positive = Field(
        1.6, description="Horizontal distance of a rest foot from the body centre (m)."
    )
    pole_delta: Vec3 = Field(
        default_factory=lambda: [0.5, 1.5, 0.0],
        description="Pole offset from the leg root, [outward, up, forward] in the body frame (m).",
    )
    step_gap: Positive = Field(0.5, description="A foot steps when its target is this far from it (m).")
    step_height: NonNegative = Field(0.3, description="Arc height of a step (m).")
    leg_speed: Positive = Field(6.0, description="Foot speed during a step (m/s).")
    delta_z: Annotated[float, Field(ge=-SIZE_LIMIT, le=SIZE_LIMIT)] = Field(
        0.25, description="Zig-zag offset of the rest feet along z (m)."
    )
    max_step_height: Positive = Field(
        1.0, description="Highest rise a foot may step onto from the body's ground (m)."
    )
    iterations: Annotated[int, Field(ge=1, le=100)] = Field(10, description="FABRIK iterations (1..100).")
    tolerance: Annotated[float, Field(gt=0, le=1.0)] = Field(
        0.001, description="FABRIK tolerance (m), > 0."
    )


class MoverSpec(_Spec):
    """Arrive steering."""

    move_speed: NonNegative = Field(2.0, description="Top speed (m/s).")
    slow_distance: Positive = Field(3.0, description="Start slowing down this far from the target (m).")
    stop_distance: NonNegative = Field(
        0.3, description="Stop this close to the target (m); <= slow_distance."
    )
    turn_speed: Annotated[float, Field(ge=0, le=1.0e6)] = Field(
        180.0, description="Turn rate (degrees/s); 0 = turn at once."
    )
    navigate: bool = Field(
        True, description="Plan a path round what the spider cannot step over or duck under; false walks straight."
    )
    avoid: bool = Field(True, description="Keep the body clear of the other spiders.")
    climb: bool = Field(False, description="Walk up walls, over edges and under overhangs instead of stopping.")


class SpiderSpec(_Spec):
    """One spider agent."""

    position: Vec2 = Field(
        default_factory=lambda: [0.0, 0.0], description="[x, z] start, inside the terrain square (m)."
    )
    heading: Coord = Field(0.0, description="Start yaw (degrees); 0 faces +z.")
    body: BodySpec = Field(default_factory=BodySpec)
    legs: LegsSpec = Field(default_factory=LegsSpec)
    mover: MoverSpec = Field(default_factory=MoverSpec)
    target: Vec2 | None = Field(None, description="[x, z] of this spider's own first target.")


# ---------------------------------------------------------------------------
# level
# ---------------------------------------------------------------------------


class Level(_Spec):
    """An Arakne level, format 1."""

    format: Literal[1] = Field(description="Level format version; must be 1.")
    name: Annotated[str, Field(min_length=1, max_length=200)] = Field(
        "Untitled", description="Display name (defaults to the file name)."
    )
    terrain: TerrainSpec
    obstacles: list[Obstacle] = Field(
        default_factory=list, description="Solid shapes; feet may stand on them."
    )
    spiders: Annotated[list[SpiderSpec], Field(max_length=MAX_SPIDERS)] = Field(
        default_factory=lambda: [SpiderSpec()],
        description=f"The agents (default: one default spider at [0, 0]; at most {MAX_SPIDERS}).",
    )
    targets: list[Vec2] = Field(
        default_factory=list, description="[x, z] waypoints, visited in order by every spider."
    )
    patrol: bool = Field(False, description="Start again at the first waypoint after the last.")

    _source: str | None = PrivateAttr(default=None)

    @field_validator("format", mode="before")
    @classmethod
    def _exact_format(cls, value: Any) -> Any:
        if type(value) is not int:
            raise ValueError(f"expected the integer {FORMAT}")
        return value

    @property
    def source(self) -> str | None:
        """Path of the file this level was loaded from (None if built in code)."""
        return self._source

    @source.setter
    def source(self, value: str | None) -> None:
        self._source = value


# ---------------------------------------------------------------------------
# JSON reading
# ---------------------------------------------------------------------------


class _JsonConstant(float):
    """``NaN``/``Infinity``/``-Infinity`` as read by :mod:`json`, kept spelled."""

    text: str

    def __new__(cls, text: str) -> "_JsonConstant":
        obj = super().__new__(cls, text)
        obj.text = text
        return obj

    def __repr__(self) -> str:
        return self.text

    __str__ = __repr__


class _JsonObject(dict):
    """A JSON object that remembers keys given more than once."""

    duplicates: list

    @classmethod
    def from_pairs(cls, pairs: list[tuple[str, Any]]) -> "_JsonObject":
        obj = cls()
        obj.duplicates = []
        for key, value in pairs:
            if key in obj:
                obj.duplicates.append((key, value))
            obj[key] = value
        return obj


def _loads(text: str, file: str) -> Any:
    if not text.strip():
        raise UserError(file, None, "invalid JSON: the file is empty")
    try:
        return json.loads(
            text, parse_constant=_JsonConstant, object_pairs_hook=_JsonObject.from_pairs
        )
    except json.JSONDecodeError as err:
        lines = err.doc.splitlines() or [""]
        line = lines[err.lineno - 1] if 0 < err.lineno <= len(lines) else ""
        snippet = line[err.colno - 1 : err.colno - 1 + 20].rstrip()
        message = f"invalid JSON at line {err.lineno}, column {err.colno}: {err.msg}"
        if snippet[:1] in ("}", "]") and err.msg.startswith(("Expecting property name", "Expecting value")):
            message += " (a trailing comma?)"
        if snippet:
            raise UserError(file, None, message, got=snippet) from None
        raise UserError(file, None, message) from None
    except RecursionError:
        raise UserError(file, None, "invalid JSON: nested too deeply") from None
    except ValueError as err:  # e.g. integer literal over the digit limit
        raise UserError(file, None, f"invalid JSON: {err}") from None


def _shipped() -> dict[str, Any]:
    try:
        root = resources.files("arakne.levels")
    except (ModuleNotFoundError, TypeError):  # pragma: no cover - broken install
        return {}
    found = {}
    for entry in root.iterdir():
        if entry.name.endswith(".json") and entry.is_file():
            found[entry.name[: -len(".json")]] = entry
    return dict(sorted(found.items()))


def shipped_levels() -> list[str]:
    """Names of the levels shipped in the ``levels`` package, sorted."""
    return list(_shipped())


def _read(ref: str | os.PathLike) -> tuple[str, Any]:
    """Resolve ``ref`` (a file path or a shipped level name) and parse its JSON.

    Returns the file label (the path as given, or the shipped file's path) and
    the parsed document. Raises :class:`UserError` for any problem.
    """
    text = os.fspath(ref)
    if isinstance(text, bytes):  # pragma: no cover - bytes paths
        text = os.fsdecode(text)
    if not text.strip():
        raise UserError(None, None, "empty level name or path", got=text)
    path = Path(text)
    source: Any = None
    label = text
    try:
        is_file = path.is_file()
    except (OSError, ValueError) as err:  # a name too long, a NUL byte, ...
        why = getattr(err, "strerror", None) or str(err)
        raise UserError(text, None, f"cannot read the file: {why}") from None
    if is_file:
        source = path
    else:
        shipped = _shipped()
        key = text[: -len(".json")] if text.endswith(".json") else text
        plain_name = "/" not in text and os.sep not in text and (os.altsep or "/") not in text
        if plain_name and key in shipped:
            source = shipped[key]
            label = str(source)
        elif path.is_dir():
            raise UserError(text, None, "is a directory, not a level file")
        elif path.exists():
            raise UserError(text, None, "not a regular file")
        else:
            names = ", ".join(shipped) or "none"
            raise UserError(text, None, f"no such file or shipped level; shipped levels: {names}")
    try:
        raw = source.read_bytes()
    except PermissionError:
        raise UserError(label, None, "cannot read the file: permission denied") from None
    except OSError as err:
        raise UserError(label, None, f"cannot read the file: {err.strerror or err}") from None
    try:
        content = raw.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        raise UserError(label, None, f"not UTF-8 text (bad byte at offset {err.start})") from None
    return label, _loads(content, label)


# ---------------------------------------------------------------------------
# pydantic errors -> UserError
# ---------------------------------------------------------------------------


def format_path(parts: typing.Sequence[str | int]) -> str:
    """``('spiders', 0, 'legs', 'segments', 2)`` -> ``spiders[0].legs.segments[2]``;
    the empty path is ``$``. Keys that are not identifiers are quoted."""
    out = ""
    for part in parts:
        if isinstance(part, int):
            out += f"[{part}]"
        elif part.isidentifier():
            out += ("." if out else "") + part
        else:
            out += f"[{json.dumps(part)}]"
    return out or "$"


def _unwrap(tp: Any) -> Any:
    """Strip ``Annotated`` and ``Optional`` from a type."""
    while True:
        origin = typing.get_origin(tp)
        if origin is Annotated:
            tp = typing.get_args(tp)[0]
            continue
        if origin in (Union, types.UnionType):
            members = [a for a in typing.get_args(tp) if a is not type(None)]
            if len(members) == 1:
                tp = members[0]
                continue
        return tp


def _union_tags(tp: Any) -> dict[str, type[BaseModel]]:
    origin = typing.get_origin(tp)
    if origin is not Union and origin is not types.UnionType:
        return {}
    tags = {}
    for member in typing.get_args(tp):
        if isinstance(member, type) and issubclass(member, BaseModel) and "shape" in member.model_fields:
            for value in typing.get_args(member.model_fields["shape"].annotation):
                tags[value] = member
    return tags


def _walk(loc: tuple) -> tuple[list, Any, Any]:
    """Follow a pydantic ``loc`` through the models.

    Returns the JSON path parts (union tags removed), the type found there
    (or None) and the declaration (FieldInfo or annotated type) that holds
    the constraints of the value there.
    """
    tp: Any = Level
    decl: Any = None
    parts: list = []
    for part in loc:
        plain = _unwrap(tp)
        tags = _union_tags(plain)
        if tags and isinstance(part, str) and part in tags:
            tp = tags[part]
            continue
        parts.append(part)
        if isinstance(part, int) and typing.get_origin(plain) is list:
            tp = decl = typing.get_args(plain)[0]
        elif isinstance(part, str) and isinstance(plain, type) and issubclass(plain, BaseModel):
            field = plain.model_fields.get(part)
            tp = field.annotation if field is not None else None
            decl = field
        else:
            tp = decl = None
    return parts, tp, decl


def _metadata(decl: Any) -> list:
    out: list = []
    if isinstance(decl, FieldInfo):
        for item in decl.metadata:
            out.extend(_metadata(item) if isinstance(item, FieldInfo) else [item])
        out.extend(_metadata(decl.annotation))
    elif typing.get_origin(decl) is Annotated:
        for item in typing.get_args(decl)[1:]:
            out.extend(_metadata(item) if isinstance(item, FieldInfo) else [item])
    return out


def _constraint(decl: Any, name: str) -> Any:
    for item in _metadata(decl):
        value = getattr(item, name, None)
        if value is not None:
            return value
    return None


def _num(value: Any) -> str:
    if isinstance(value, float) and value.is_integer() and abs(value) < 1e15:
        return str(int(value))
    return f"{value:g}" if isinstance(value, float) else str(value)


def _bounds_text(decl: Any, ctx: dict) -> str:
    lo = ("ge", _constraint(decl, "ge"))
    if lo[1] is None and _constraint(decl, "gt") is not None:
        lo = ("gt", _constraint(decl, "gt"))
    hi = ("le", _constraint(decl, "le"))
    if hi[1] is None and _constraint(decl, "lt") is not None:
        hi = ("lt", _constraint(decl, "lt"))
    if lo[1] is None and hi[1] is None:  # fall back on the error's own context
        for key in ("gt", "ge", "lt", "le"):
            if key in ctx:
                return f"must be {_OPS[key]} {_num(ctx[key])}"
        return "out of range"
    if lo[0] == "ge" and hi[0] == "le" and lo[1] is not None and hi[1] is not None:
        return f"must be from {_num(lo[1])} to {_num(hi[1])}"
    pieces = [f"{_OPS[k]} {_num(v)}" for k, v in (lo, hi) if v is not None]
    return "must be " + " and ".join(pieces)


_OPS = {"gt": ">", "ge": ">=", "lt": "<", "le": "<="}


def _item_word(tp: Any) -> str:
    plain = _unwrap(tp)
    if typing.get_origin(plain) is list:
        item = _unwrap(typing.get_args(plain)[0])
        if item is float or item is int:
            return "numbers"
        if typing.get_origin(item) is list:
            return "lists"
        if typing.get_origin(item) is Union or (isinstance(item, type) and issubclass(item, BaseModel)):
            return "objects"
    return "items"


def _length_text(decl: Any, tp: Any) -> str:
    lo = _constraint(decl, "min_length")
    hi = _constraint(decl, "max_length")
    word = _item_word(tp)
    if lo is not None and lo == hi:
        return f"expected a list of {lo} {word}"
    if lo is not None and hi is not None:
        return f"expected a list of {lo} to {hi} {word}"
    if hi is not None:
        return f"expected at most {hi} {word}"
    if lo is not None:
        return f"expected at least {lo} {word}"
    return "wrong number of items"


def _suggest(word: Any, choices: typing.Iterable[str]) -> str | None:
    if not isinstance(word, str):
        return None
    choices = list(choices)
    match = difflib.get_close_matches(word, choices, n=1, cutoff=0.6)
    if not match:
        lowered = {c.lower(): c for c in choices}
        match = difflib.get_close_matches(word.lower(), list(lowered), n=1, cutoff=0.6)
        match = [lowered[m] for m in match]
    return match[0] if match else None


_NO_GOT = object()


def _convert(err: dict) -> tuple[list, str, Any, str | None]:
    """One pydantic error -> (path parts, message, got, suggested key)."""
    kind = err["type"]
    loc = tuple(err["loc"])
    value = err.get("input", _NO_GOT)
    ctx = err.get("ctx") or {}
    parts, tp, decl = _walk(loc)

    if kind == "missing":
        return parts, "missing required key", _NO_GOT, None
    if kind == "extra_forbidden":
        _, parent, _ = _walk(loc[:-1])
        parent = _unwrap(parent)
        allowed = list(parent.model_fields) if isinstance(parent, type) and issubclass(parent, BaseModel) else []
        key = loc[-1]
        best = _suggest(key, allowed)
        if best is not None:
            return parts, f"unknown key; did you mean {best!r}?", value, best
        return parts, "unknown key; allowed keys: " + ", ".join(allowed), value, None
    if kind in ("union_tag_invalid", "union_tag_not_found"):
        shapes = ", ".join(repr(s) for s in _SHAPES)
        if kind == "union_tag_not_found":
            return parts + ["shape"], f"missing required key (one of {shapes})", _NO_GOT, None
        tag = value.get("shape") if isinstance(value, dict) else ctx.get("tag")
        best = _suggest(tag, _SHAPES)
        hint = f"; did you mean {best!r}?" if best else f"; expected one of {shapes}"
        return parts + ["shape"], f"unknown shape{hint}", tag, None
    if kind == "literal_error":
        expected = ctx.get("expected", "")
        plain = _unwrap(tp)
        options = [o for o in typing.get_args(plain) if isinstance(o, str)]
        best = _suggest(value, options)
        hint = f"; did you mean {best!r}?" if best else ""
        return parts, f"expected {expected}{hint}", value, None
    if kind == "finite_number":
        if isinstance(value, _JsonConstant):
            return parts, f"{value.text} is not allowed; numbers must be finite", value, None
        return parts, "must be a finite number", value, None
    if kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        return parts, _bounds_text(decl, ctx), value, None
    if kind in ("too_short", "too_long"):
        return parts, _length_text(decl, tp), value, None
    if kind == "string_too_short":
        return parts, "must not be empty", value, None
    if kind == "string_too_long":
        return parts, f"must be at most {ctx.get('max_length')} characters long", value, None
    messages = {
        "float_type": "expected a number",
        "float_parsing": "expected a number",
        "int_type": "expected an integer",
        "int_parsing": "expected an integer",
        "int_from_float": "expected an integer",
        "string_type": "expected a string",
        "bool_type": "expected true or false",
        "list_type": "expected a list",
        "model_type": "expected an object",
        "model_attributes_type": "expected an object",
        "dict_type": "expected an object",
    }
    if kind == "list_type":
        lo = _constraint(decl, "min_length")
        if lo is not None and lo == _constraint(decl, "max_length"):
            return parts, _length_text(decl, tp), value, None
    if kind == "float_type" and isinstance(value, int) and not isinstance(value, bool):
        return parts, "number out of range", value, None
    if kind in messages:
        return parts, messages[kind], value, None
    message = str(err.get("msg", "invalid value"))
    if message.startswith("Value error, "):
        message = message[len("Value error, ") :]
    return parts, message[:1].lower() + message[1:], value, None


def _pydantic_errors(exc: ValidationError, file: str | None) -> list[UserError]:
    converted = [_convert(e) for e in exc.errors()]
    # An unknown key that names a missing one ("terain" for "terrain") says it all.
    implied = {
        format_path(parts[:-1] + [best]) for parts, _, _, best in converted if best is not None
    }
    out = []
    for parts, message, got, _ in converted:
        path = format_path(parts)
        if message == "missing required key" and path in implied:
            continue
        out.append(_error(file, path, message, got))
    return out


def _error(file: str | None, path: str | None, message: str, got: Any = _NO_GOT) -> UserError:
    if got is _NO_GOT:
        return UserError(file, path, message)
    return UserError(file, path, message, got=got)


def _duplicate_errors(data: Any, file: str | None, parts: list | None = None) -> list[UserError]:
    parts = [] if parts is None else parts
    out: list[UserError] = []
    if isinstance(data, dict):
        for key, value in getattr(data, "duplicates", ()):
            out.append(_error(file, format_path(parts + [key]), "duplicate key; each key may appear once", value))
        for key, value in data.items():
            out.extend(_duplicate_errors(value, file, parts + [key]))
    elif isinstance(data, list):
        for i, value in enumerate(data):
            out.extend(_duplicate_errors(value, file, parts + [i]))
    return out


# ---------------------------------------------------------------------------
# semantic checks
# ---------------------------------------------------------------------------


def reach_problem(spider: SpiderSpec) -> str | None:
    """Why the rest pose of ``spider`` is out of reach, or None if it is fine.

    For every leg, the distance from its root to its rest foot point
    (:func:`systems.layout.rest_layout`) plus ``step_gap`` must be at most
    ``REACH_MARGIN`` (98 %) of the chain length (the sum of the segments), so
    the leg still reaches at the end of a step gap.
    """
    body, legs = spider.body, spider.legs
    chain = float(sum(legs.segments))
    roots, rests = rest_layout(
        legs.pairs, body.width, body.length, legs.handle_distance, legs.delta_z, body.default_height
    )
    dist = float(np.max(np.linalg.norm(rests - roots, axis=1)))
    if dist + legs.step_gap <= REACH_MARGIN * chain:
        return None
    fix = (f"lower legs.handle_distance ({legs.handle_distance:g}) or body.default_height "
           f"({body.default_height:g}), or lengthen legs.segments")
    if dist > chain:
        return (
            f"rest foot at {dist:.2f} m from the root is out of reach of the leg "
            f"(chain length {chain:.2f} m): {fix}"
        )
    return (
        f"rest foot at {dist:.2f} m from the root leaves no room for a step gap of "
        f"{legs.step_gap:g} m (needs at most {REACH_MARGIN * chain:.2f} m in all, "
        f"{REACH_MARGIN:.0%} of the chain length {chain:.2f} m): {fix}, or lower legs.step_gap"
    )


def _inside(point: list[float], half: float) -> bool:
    return abs(point[0]) <= half and abs(point[1]) <= half


def level_problems(level: Level, file: str | None = None) -> list[UserError]:
    """The semantic problems of an already well-typed level, in document order."""
    file = level.source if file is None else file
    out: list[UserError] = []
    half = level.terrain.size / 2.0
    where = f"outside the terrain square (|x| and |z| must be <= {_num(half)})"
    for i, spider in enumerate(level.spiders):
        p = f"spiders[{i}]"
        if not _inside(spider.position, half):
            out.append(UserError(file, f"{p}.position", where, got=spider.position))
        chain = float(sum(spider.legs.segments))
        if spider.body.default_height >= chain:
            out.append(
                UserError(
                    file,
                    f"{p}.body.default_height",
                    f"must be below the leg chain length {chain:.2f} m (the sum of legs.segments)",
                    got=spider.body.default_height,
                )
            )
        problem = reach_problem(spider)
        if problem is not None:
            out.append(UserError(file, f"{p}.legs", problem))
        mover = spider.mover
        if mover.stop_distance > mover.slow_distance:
            out.append(
                UserError(
                    file,
                    f"{p}.mover.stop_distance",
                    f"must not exceed slow_distance ({_num(mover.slow_distance)})",
                    got=mover.stop_distance,
                )
            )
        if spider.target is not None and not _inside(spider.target, half):
            out.append(UserError(file, f"{p}.target", where, got=spider.target))
    for j, target in enumerate(level.targets):
        if not _inside(target, half):
            out.append(UserError(file, f"targets[{j}]", where, got=target))
    return out


def check_level(level: Level, file: str | None = None) -> Level:
    """Raise the first semantic problem of ``level`` as a :class:`UserError`;
    return the level when it has none."""
    problems = level_problems(level, file)
    if problems:
        raise problems[0]
    return level


# ---------------------------------------------------------------------------
# public entry points
# ---------------------------------------------------------------------------


def validate_data(data: Any, file: str | None = None, *, name: str | None = None) -> tuple[Level | None, list[UserError]]:
    """Validate a parsed JSON document.

    Parameters
    ----------
    data : Any
        The parsed document (as from :func:`json.loads`).
    file : str, optional
        File label used in the errors and stored as :attr:`Level.source`.
    name : str, optional
        Level name to use when the document has no ``name``.

    Returns
    -------
    (level, errors)
        ``level`` is None when ``errors`` is not empty. Errors are ordered
        deterministically; the first one is what :func:`parse_level` raises.
    """
    if not isinstance(data, dict):
        return None, [UserError(file, "$", "a level must be a JSON object", got=data)]
    errors = _duplicate_errors(data, file)
    if "format" in data:
        version = data["format"]
        if type(version) is not int:
            return None, errors + [UserError(file, "format", f"expected the integer {FORMAT}", got=version)]
        if version != FORMAT:
            return None, errors + [
                UserError(
                    file,
                    "format",
                    f"unsupported level format; this version of Arakne reads format {FORMAT}",
                    got=version,
                )
            ]
    if "name" not in data and name:
        data = {**data, "name": name}
    try:
        level = Level.model_validate(data)
    except ValidationError as exc:
        return None, errors + _pydantic_errors(exc, file)
    level.source = file
    errors += level_problems(level, file)
    return (None, errors) if errors else (level, [])


def parse_level(data: Any, file: str | None = None, *, name: str | None = None) -> Level:
    """Validate a parsed JSON document into a :class:`Level`; raise the first
    problem as a :class:`UserError`. See :func:`validate_data`."""
    level, errors = validate_data(data, file, name=name)
    if errors:
        raise errors[0]
    assert level is not None
    return level


def _default_name(label: str) -> str:
    return Path(label).stem or "Untitled"


def load_level(ref: str | os.PathLike) -> Level:
    """Load and validate a level.

    Parameters
    ----------
    ref : str or os.PathLike
        A path to a JSON file, or the name of a shipped level
        (see :func:`shipped_levels`). An existing file wins over a shipped
        name.

    Returns
    -------
    Level
        With :attr:`Level.source` set to the file's path.

    Raises
    ------
    UserError
        For any problem (missing file, unreadable, invalid JSON, wrong
        value...): the first one, with the file and the JSON path.
    """
    label, data = _read(ref)
    return parse_level(data, label, name=_default_name(label))


def validate_all(ref: str | os.PathLike) -> list[UserError]:
    """All problems of one level file (empty list: the level is fine).

    A file that cannot be read or parsed gives a single error.
    """
    try:
        label, data = _read(ref)
    except UserError as err:
        return [err]
    return validate_data(data, label, name=_default_name(label))[1]


def level_schema() -> dict:
    """JSON Schema (draft 2020-12) of level format 1, for editors."""
    schema = Level.model_json_schema(mode="validation")
    schema["title"] = f"Arakne level (format {FORMAT})"
    schema["description"] = (
        "A level of the Arakne procedural-locomotion demo: terrain, obstacles, "
        "spiders and waypoints. Unknown keys are errors; all keys but 'format' "
        "and 'terrain' are optional. Angles are in degrees, lengths in metres, "
        "y is up, the terrain square is centred on the origin."
    )
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", **schema}


def level_to_dict(level: Level) -> dict:
    """The level as a JSON-ready dict (format 1, all defaults filled in)."""
    return level.model_dump(mode="json")

