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

Sane caps (documented in the schema too; the first four live in
:mod:`game.constants`): ``legs.pairs`` 1..MAX_PAIRS (16), ``legs.rig`` 1..MAX_RIG_LEGS (32)
legs, ``legs.segments`` 1..MAX_SEGMENTS (8) bones, at most MAX_SPIDERS (16 384) spiders,
``terrain.resolution`` 2..1024, ``noise.octaves`` 1..12, ``legs.iterations`` 1..100,
coordinates within +-100 km (``COORD_LIMIT``), lengths up to 10 km
(``SIZE_LIMIT``).

Use :func:`load_level` / :func:`parse_level` for user input: constructing the
models directly runs the per-field checks but not the semantic ones (call
:func:`check_level` for those).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from arakne.game.constants import MAX_PAIRS, MAX_SEGMENTS, MAX_SPIDERS
from arakne.game.errors import UserError
from arakne.game.level.checks import check_level, level_problems, reach_problem
from arakne.game.level.messages import _duplicate_errors, _pydantic_errors, format_path
from arakne.game.level.models import (
    COORD_LIMIT,  # noqa: F401 - a module attribute, as before the split
    FORMAT,
    REACH_MARGIN,
    SIZE_LIMIT,  # noqa: F401
    BodySpec,
    BoxSpec,
    CylinderSpec,
    LegsSpec,
    Level,
    GaitSpec,
    MoverSpec,
    NoiseSpec,
    Obstacle,
    RampSpec,
    SphereSpec,
    SpiderSpec,
    TerrainSpec,
)
from arakne.game.level.reading import _read, shipped_levels
from pydantic import ValidationError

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
    "GaitSpec",
    "MoverSpec",
    "load_level",
    "parse_level",
    "parse_spider",
    "parse_obstacles",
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

# ---------------------------------------------------------------------------
# public entry points
# ---------------------------------------------------------------------------


def validate_data(data: Any, file: str | None = None, *, name: str | None = None) -> tuple[Level | None, list[UserError]]:
    """Validate a parsed JSON document (see :func:`_validate_data`); a document nested too deeply,
    or holding itself (a Python dict that refers to itself), is one error, not a RecursionError."""
    try:
        return _validate_data(data, file, name=name)
    except RecursionError:
        return None, [UserError(file, "$", "nested too deeply (or holds itself): a level is plain JSON data")]


def _validate_data(data: Any, file: str | None = None, *, name: str | None = None) -> tuple[Level | None, list[UserError]]:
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
    data = python_values(data)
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


def python_values(data: Any, key: Any = None) -> Any:
    """``data`` with Python's and numpy's forms of JSON values made JSON's: a tuple or a numpy array is
    a list, a numpy number a Python one (``position=(1, 2)`` and ``np.array([1.0, 2.0])`` read as
    ``[1, 2]``).  A heightmap's ``heights`` array stays an array; the values themselves are checked
    as strictly as ever.  Data that holds none of these (every parsed JSON file) comes back as the
    same object, so a loader's duplicate-key marks are kept."""
    if isinstance(data, np.ndarray):
        return data if key == "heights" else python_values(data.tolist())
    if isinstance(data, np.generic):
        return data.item()
    if isinstance(data, dict):
        out = {k: python_values(v, k) for k, v in data.items()}
        return data if all(out[k] is data[k] for k in data) else out
    if isinstance(data, (list, tuple)):
        out = [python_values(v) for v in data]
        if isinstance(data, list) and all(a is b for a, b in zip(out, data)):
            return data
        return out
    return data


def parse_level(data: Any, file: str | None = None, *, name: str | None = None) -> Level:
    """Validate a parsed JSON document into a :class:`Level`; raise the first
    problem as a :class:`UserError`. See :func:`validate_data`."""
    level, errors = validate_data(data, file, name=name)
    if errors:
        raise errors[0]
    assert level is not None
    return level


def _sub_errors(data: dict, key: str, file: str) -> UserError | None:
    level, errors = validate_data(data, None)
    if not errors:
        return None
    err = errors[0]
    path = err.path or "$"
    if key == "spiders":
        path = path[len("spiders[0]"):].lstrip(".") or "$" if path.startswith("spiders[0]") else path
    return UserError(file, path, err.message, got=err.got)


def parse_spider(data: Any, size: float, file: str = "spawn") -> SpiderSpec:
    """A spider object of the level format (a dict, or a SpiderSpec) checked as a level's spider would be.

    ``size`` is the terrain square's side (the position must be inside it).
    Raises :class:`UserError` ``FILE: PATH: problem``, PATH inside the spider
    object (``legs.pairs``, ``$`` for the object itself).
    """
    if isinstance(data, SpiderSpec):
        data = data.model_dump(mode="json")
    data = python_values(data)
    if not isinstance(data, dict):
        raise UserError(file, "$", "a spider is an object (a dict of the level format's spider keys)", got=data)
    err = _sub_errors({"format": FORMAT, "terrain": {"kind": "plane", "size": size}, "spiders": [data]},
                      "spiders", file)
    if err is not None:
        raise err
    return Level.model_validate({"format": FORMAT, "terrain": {"kind": "plane", "size": size},
                                 "spiders": [data]}).spiders[0]


def parse_obstacles(data: Any, size: float, file: str = "set_obstacles") -> list:
    """A list of obstacle objects of the level format, checked; their specs.

    Raises :class:`UserError` naming ``obstacles[i]...``.
    """
    if not isinstance(data, (list, tuple)):
        raise UserError(file, "obstacles", "obstacles are a list of obstacle objects", got=data)
    items = [python_values(o.model_dump(mode="json") if hasattr(o, "model_dump") else o) for o in data]
    doc = {"format": FORMAT, "terrain": {"kind": "plane", "size": size}, "obstacles": list(items), "spiders": []}
    err = _sub_errors(doc, "obstacles", file)
    if err is not None:
        raise err
    return list(Level.model_validate(doc).obstacles)


def _default_name(label: str) -> str:
    """The file's stem; bytes of a name that are not UTF-8 (a Latin-1 ``caf\\xe9.json``) spelled ``\\xe9``."""
    stem = Path(label).stem or "Untitled"
    try:
        stem.encode("utf-8")
    except UnicodeEncodeError:
        stem = os.fsencode(stem).decode("utf-8", "backslashreplace")
    return stem[:200]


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

