"""Reading a level file: resolve a path or a shipped name, decode, parse strict JSON."""

from __future__ import annotations

import json
import os
from importlib import resources
from pathlib import Path
from typing import Any

from arakne.game.errors import UserError


MAX_LEVEL_BYTES = 64 * 2**20
"""The largest level file read (64 MiB: 16 384 spiders with every key written out, and a long route, fit);
a larger one is refused before it is read."""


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
        size = source.stat().st_size if isinstance(source, Path) else 0
        if size > MAX_LEVEL_BYTES:
            raise UserError(label, None, f"the file is {size / 2**20:.0f} MiB; a level file may be at most "
                                         f"{MAX_LEVEL_BYTES // 2**20} MiB")
        if isinstance(source, Path):
            with source.open("rb") as f:  # what the file holds now, never more than the limit
                raw = f.read(MAX_LEVEL_BYTES + 1)
            if len(raw) > MAX_LEVEL_BYTES:
                raise UserError(label, None, f"the file is over {MAX_LEVEL_BYTES // 2**20} MiB, "
                                             "the most a level file may be")
        else:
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


