"""Mods: Python modules with a ``setup(pipeline)`` that add systems by stage name.

A mod is named by a dotted module name or a path to a ``.py`` file; installed
packages offer mods through the entry-point group ``arakne.mods``.  Every
failure while loading or setting up a mod becomes one
:class:`~game.errors.UserError` line naming the mod and the cause (the CLI
prints it and exits 2, no traceback).  A mod system that fails while the game
runs is named with :func:`describe_failure`.

How a mod is named in messages: a file mod by its path (``PATH: mod ...``),
a module mod as ``mod 'pkg.name'``, an entry-point mod by its entry-point name.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import inspect
import os
import sys
import traceback
from dataclasses import dataclass
from importlib import metadata
from typing import Callable, Iterable

from arakne.game.errors import UserError, exception_text
from arakne.game.pipeline import Pipeline, PipelineError

ENTRY_POINT_GROUP = "arakne.mods"
ENV_DISABLE = "ARAKNE_NO_ENTRY_POINT_MODS"

_FILE_MODULES: dict[str, object] = {}  # realpath -> module, so a file mod is imported once


@dataclass(frozen=True)
class Mod:
    """A loaded mod.

    name : as the user gave it (path or dotted name) or the entry-point name.
    setup : its ``setup(pipeline)`` callable.
    origin : ``"file"``, ``"module"`` or ``"entry point"``.
    source : the entry point's value (``pkg.mod`` or ``pkg.mod:setup``), or the path/name.
    """

    name: str
    setup: Callable[[Pipeline], None]
    origin: str = "module"
    source: str = ""

    def error(self, cause: str) -> UserError:
        """A one-line error about this mod."""
        return _error(self.name, self.origin, cause, self.source)


def _error(ref: str, origin: str, cause: str, source: str = "") -> UserError:
    if origin == "file":
        return UserError(ref, None, f"mod {cause}")
    if origin == "entry point":
        return UserError(None, None, f"mod {ref!r} (entry point {source}): {cause} "
                                     f"(skip it with --skip-mod {ref} or --no-entry-points)")
    return UserError(None, None, f"mod {ref!r}: {cause}")


def _location(tb, prefer: Iterable[str] = ()) -> str:
    """``file.py:LINE`` of the deepest frame in one of ``prefer`` (else the deepest)."""
    frames = [f for f in traceback.extract_tb(tb) if not f.filename.startswith("<frozen")]
    if not frames:
        return ""
    prefer = {os.path.realpath(p) for p in prefer if p}
    mine = [f for f in frames if os.path.realpath(f.filename) in prefer]
    f = (mine or frames)[-1]
    return f"{os.path.basename(f.filename)}:{f.lineno}"


def _cause(exc: BaseException, prefer: Iterable[str] = ()) -> str:
    """``Type: message (at file.py:LINE)`` on one line."""
    if isinstance(exc, SyntaxError):
        where = os.path.basename(exc.filename) + " " if exc.filename else ""
        return f"SyntaxError at {where}line {exc.lineno}: {exc.msg}"
    if isinstance(exc, SystemExit):
        return f"called exit({exc.code!r})"
    message = exception_text(exc)
    text = f"{type(exc).__name__}: {message}" if message else type(exc).__name__
    loc = _location(exc.__traceback__, prefer)
    return " ".join(text.split()) + (f" (at {loc})" if loc else "")


# -- importing ------------------------------------------------------------------

def _is_path(ref: str) -> bool:
    return ref.endswith(".py") or os.sep in ref or bool(os.altsep and os.altsep in ref)


def _import_path(path: str):
    real = os.path.realpath(path)
    if real in _FILE_MODULES:
        return _FILE_MODULES[real]
    if os.path.isdir(path):
        raise _error(path, "file", "is a folder, not a .py file (give the file, or its dotted module name)")
    if not os.path.isfile(path):
        raise _error(path, "file", "file not found")
    stem = os.path.splitext(os.path.basename(path))[0]
    safe = "".join(ch if ch.isalnum() else "_" for ch in stem)
    mod_name = f"arakne_mod_{safe}_{hashlib.sha1(real.encode()).hexdigest()[:8]}"
    spec = importlib.util.spec_from_file_location(mod_name, path)
    if spec is None or spec.loader is None:
        raise _error(path, "file", "cannot be loaded as a Python module (expected a .py file)")
    module = importlib.util.module_from_spec(spec)
    sys.modules[mod_name] = module  # dataclasses and pickling look the module up here
    try:
        spec.loader.exec_module(module)
    except (Exception, SystemExit) as exc:  # noqa: BLE001 - reported as a user error
        sys.modules.pop(mod_name, None)
        raise _error(path, "file", f"does not import: {_cause(exc, [path])}") from None
    _FILE_MODULES[real] = module
    return module


def _import_dotted(name: str):
    try:
        return importlib.import_module(name)
    except ModuleNotFoundError as exc:
        if exc.name and (name == exc.name or name.startswith(exc.name + ".")):
            hint = ""
            guess = name.replace(".", os.sep) + ".py"
            if os.path.isfile(guess):
                hint = f"; did you mean the file --mod {guess}?"
            raise _error(name, "module", f"no such module (not a file and not importable{hint})") from None
        raise _error(name, "module", f"does not import: {_cause(exc)}") from None
    except (Exception, SystemExit) as exc:  # noqa: BLE001
        raise _error(name, "module", f"does not import: {_cause(exc)}") from None


def _setup_of(obj, ref: str, origin: str, source: str = "") -> Callable[[Pipeline], None]:
    """The module's top-level ``setup``, checked to take one argument."""
    setup = getattr(obj, "setup", None) if inspect.ismodule(obj) else obj
    if setup is None or not callable(setup):
        raise _error(ref, origin, "has no top-level setup(pipeline) function", source)
    try:
        inspect.signature(setup).bind(None)
    except TypeError:
        raise _error(ref, origin, f"setup{inspect.signature(setup)} must take one argument, "
                                  "the pipeline", source) from None
    except ValueError:  # no signature (builtin): trust it
        pass
    return setup


def load_one(ref: str) -> Mod:
    """Import one mod given as a ``.py`` path or a dotted module name."""
    if not isinstance(ref, str) or not ref.strip():
        raise UserError(None, "--mod", "expected a dotted module name or a path to a .py file", got=ref)
    ref = ref.strip()
    if _is_path(ref):
        return Mod(ref, _setup_of(_import_path(ref), ref, "file"), "file", ref)
    return Mod(ref, _setup_of(_import_dotted(ref), ref, "module"), "module", ref)


def _env_disabled() -> bool:
    return os.environ.get(ENV_DISABLE, "").strip().lower() not in ("", "0", "false", "no", "off")


def available() -> list:
    """The entry points of group ``arakne.mods``, one per name, sorted by name."""
    seen: dict[str, object] = {}
    for ep in metadata.entry_points(group=ENTRY_POINT_GROUP):
        seen.setdefault(ep.name, ep)
    return [seen[k] for k in sorted(seen)]


def discover(skip: Iterable[str] = ()) -> list[Mod]:
    """Mods offered by installed packages (entry-point group ``arakne.mods``).

    ``skip`` holds entry-point names (or their module names) to leave out.
    """
    skip = set(skip)
    mods = []
    for ep in available():
        module = ep.value.split(":")[0].strip()
        if ep.name in skip or module in skip:
            continue
        try:
            obj = ep.load()
        except (Exception, SystemExit) as exc:  # noqa: BLE001
            raise _error(ep.name, "entry point", f"does not import: {_cause(exc)}", ep.value) from None
        mods.append(Mod(ep.name, _setup_of(obj, ep.name, "entry point", ep.value), "entry point", ep.value))
    return mods


def load(refs: Iterable[str] = (), *, entry_points: bool = True, skip: Iterable[str] = (),
         warn: Callable[[str], None] | None = None) -> list[Mod]:
    """Entry-point mods first (unless turned off), then the ``--mod`` ones in order.

    Entry points are off when ``entry_points`` is False or the environment
    variable ``ARAKNE_NO_ENTRY_POINT_MODS`` is set (to anything but 0/false/no).
    A mod named twice (or offered both ways) is loaded once.  ``warn`` receives
    a line for each ``skip`` name that matched no entry point.
    """
    skip = list(skip)
    found: list[Mod] = []
    if entry_points and not _env_disabled():
        found.extend(discover(skip))
        if warn is not None and skip:
            offered = available()
            names = {ep.name for ep in offered}
            modules = {ep.value.split(":")[0].strip() for ep in offered}
            for s in skip:
                if s not in names and s not in modules:
                    warn(f"--skip-mod {s}: no entry-point mod by that name "
                         f"(installed: {', '.join(sorted(names)) or 'none'})")
    found.extend(load_one(r) for r in refs)
    unique, seen = [], set()
    for m in found:
        if id(m.setup) not in seen:
            seen.add(id(m.setup))
            unique.append(m)
    return unique


# -- running setups ---------------------------------------------------------------

def setups(mods: Iterable[Mod]) -> list[Callable[[Pipeline], None]]:
    """Wrap each mod's setup so its failures name the mod (and its systems are owned by it)."""
    return [_guarded(m) for m in mods]


def _guarded(mod: Mod) -> Callable[[Pipeline], None]:
    prefer = [getattr(getattr(mod.setup, "__code__", None), "co_filename", "")]

    def run(pipeline: Pipeline) -> None:
        pipeline.owner = mod.name
        try:
            mod.setup(pipeline)
            pipeline.check_needs()
        except PipelineError as exc:
            raise mod.error(f"setup: {exc}") from None
        except UserError as exc:
            raise mod.error(f"setup: {exc}") from None
        except (Exception, SystemExit) as exc:  # noqa: BLE001
            raise mod.error(f"setup failed: {_cause(exc, prefer)}") from None
        finally:
            pipeline.owner = None

    run.mod = mod  # type: ignore[attr-defined]
    return run


# -- run-time failures --------------------------------------------------------------

def describe_failure(pipeline: Pipeline, name: str, frame: int, error: BaseException) -> str:
    """``system 'NAME' (mod M) failed at frame N: Type: message (at file.py:LINE)``.

    For :class:`game.world.SystemFailure` pass its ``name``, ``frame`` and
    ``error``; the location prefers the failing processor's own source file.
    """
    prefer = []
    if name in pipeline:
        try:
            prefer.append(inspect.getsourcefile(type(pipeline.get(name))) or "")
        except TypeError:
            pass
    return f"{pipeline.describe(name)} failed at frame {frame}: {_cause(error, prefer)}"
