"""One error type for every bad user input, printed as a single line."""

from __future__ import annotations

import json
from typing import Any

_MISSING = object()


def _short(value: Any, limit: int = 60) -> str:
    """The value as the user wrote it (JSON spelling where possible), shortened."""
    try:
        text = json.dumps(value, allow_nan=True)
    except (TypeError, ValueError):
        text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


class UserError(Exception):
    """Bad input from a user: a level file, a CLI value or a mod.

    ``str(err)`` is ``FILE: JSON.PATH: message (got VALUE)``; parts that do not
    apply are left out. The CLI prints it after ``error: `` and exits 2.
    """

    def __init__(self, file: str | None, path: str | None, message: str, got: Any = _MISSING):
        self.file = file
        self.path = path
        self.message = message
        self.got = got
        super().__init__(str(self))

    def __str__(self) -> str:
        parts = [p for p in (self.file, self.path) if p]
        text = ": ".join(parts + [self.message])
        if self.got is not _MISSING:
            text += f" (got {_short(self.got)})"
        return " ".join(text.split())
