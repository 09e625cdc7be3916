"""One error type for every bad user input, printed as a single line."""

from __future__ import annotations

import json
import re
from typing import Any

_MISSING = object()
_CONTROL = re.compile(r"[\x00-\x08\x0b-\x1f\x7f-\x9f]")


def printable(text: str) -> str:
    """``text`` with control characters (ANSI escapes, NUL, ...) spelled ``\\x1b``.

    A level name or a path can hold anything; printed raw, an escape sequence
    would repaint the user's terminal.
    """
    return _CONTROL.sub(lambda m: f"\\x{ord(m.group()):02x}", text)


def exception_text(exc: BaseException) -> str:
    """``str(exc)``, or a stand-in when the exception's own ``__str__`` raises."""
    try:
        return str(exc)
    except BaseException:  # noqa: BLE001 - a mod's broken __str__ must not end the run
        return f"<{type(exc).__name__} whose message cannot be printed>"


def _short(value: Any, limit: int = 60) -> str:
    """The value as the user wrote it (JSON spelling where possible), shortened."""
    try:
        text = json.dumps(value, allow_nan=True)
    except (TypeError, ValueError, RecursionError):
        try:
            text = repr(value)
        except RecursionError:
            text = f"a {type(value).__name__} nested too deeply"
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
        return printable(" ".join(text.split()))


def interrupt_behind(exc: BaseException) -> KeyboardInterrupt | None:
    """The Ctrl+C or SIGTERM an exception stands for, if it does.

    A signal whose handler raises while a compiled function (a numba kernel)
    runs surfaces as ``SystemError: ... returned a result with an exception
    set``, caused by the KeyboardInterrupt: that is the end of the run, not a
    failing system.
    """
    seen = 0
    while exc is not None and seen < 8:
        if isinstance(exc, KeyboardInterrupt):
            return exc
        exc = exc.__cause__ or exc.__context__
        seen += 1
    return None


class SystemFailure(RuntimeError):
    """A system raised while the world was stepping."""

    def __init__(self, name: str, frame: int, error: BaseException):
        self.name, self.frame, self.error = name, frame, error
        super().__init__(f"system {name!r} failed at frame {frame}: {type(error).__name__}: "
                         f"{exception_text(error)}")
