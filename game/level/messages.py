"""pydantic's validation errors as one-line UserErrors: JSON paths, bounds, did-you-mean."""

from __future__ import annotations

import difflib
import functools
import json
import types
import typing
from typing import Annotated, Any, Union

from arakne.game.errors import UserError
from arakne.game.level.models import _SHAPES, Level
from arakne.game.level.reading import _JsonConstant
from pydantic import (
    BaseModel,
    ValidationError,
)
from pydantic.fields import FieldInfo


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
    the constraints of the value there.  The walk depends only on where the
    list indices are, not on their values, so it is cached on that shape: a
    file with 10^5 bad obstacles is one walk, not 10^5.
    """
    shape = tuple(0 if isinstance(p, int) else p for p in loc)
    keep, tp, decl = _walk_shape(shape)
    return [loc[i] for i in keep], tp, decl


@functools.lru_cache(maxsize=1024)
def _walk_shape(loc: tuple) -> tuple[tuple, Any, Any]:
    tp: Any = Level
    decl: Any = None
    keep: list = []
    for i, part in enumerate(loc):
        plain = _unwrap(tp)
        tags = _union_tags(plain)
        if tags and isinstance(part, str) and part in tags:
            tp = tags[part]
            continue
        keep.append(i)
        if isinstance(part, int) and typing.get_origin(plain) is list:
            tp = decl = typing.get_args(plain)[0]
        elif isinstance(part, str) and isinstance(plain, type) and issubclass(plain, BaseModel):
            field = plain.model_fields.get(part)
            tp = field.annotation if field is not None else None
            decl = field
        else:
            tp = decl = None
    return tuple(keep), tp, decl


def _metadata(decl: Any) -> list:
    out: list = []
    if isinstance(decl, FieldInfo):
        for item in decl.metadata:
            out.extend(_metadata(item) if isinstance(item, FieldInfo) else [item])
        out.extend(_metadata(decl.annotation))
    elif typing.get_origin(decl) is Annotated:
        for item in typing.get_args(decl)[1:]:
            out.extend(_metadata(item) if isinstance(item, FieldInfo) else [item])
    elif typing.get_origin(decl) in (Union, types.UnionType):  # an optional value: its own constraints
        members = [a for a in typing.get_args(decl) if a is not type(None)]
        if len(members) == 1:
            out.extend(_metadata(members[0]))
    return out


_CONSTRAINTS: dict = {}


def _constraint(decl: Any, name: str) -> Any:
    key = (id(decl), name)  # declarations are the models' own, alive as long as they are
    if key not in _CONSTRAINTS:
        _CONSTRAINTS[key] = _find_constraint(decl, name)
    return _CONSTRAINTS[key]


def _find_constraint(decl: Any, name: str) -> Any:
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


