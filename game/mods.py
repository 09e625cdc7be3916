"""Mods: Python modules with a ``setup(pipeline)`` that add systems by stage name.

A mod is named by a dotted module name or a path to a ``.py`` file; installed
packages offer mods through the entry-point group ``arakne.mods``.  Every
failure becomes a :class:`~game.errors.UserError` naming the mod.
"""

from __future__ import annotations

import importlib
import importlib.util
import os
import sys
from dataclasses import dataclass
from importlib import metadata
from typing import Callable, Iterable

from game.errors import UserError
from game.pipeline import Pipeline, PipelineError

ENTRY_POINT_GROUP = "arakne.mods"
ENV_DISABLE = "ARAKNE_NO_ENTRY_POINT_MODS"


@dataclass(frozen=True)
class Mod:
    """A loaded mod: its name (as the user gave it) and its setup function."""

    name: str
    setup: Callable[[Pipeline], None]
    origin: str = "--mod"


def _import_path(path: str):
    if not os.path.isfile(path):
        raise UserError(path, None, "mod file not found")
    mod_name = "arakne_mod_" + os.path.splitext(os.path.basename(path))[0].replace("-", "_")
    spec = importlib.util.spec_from_file_location(mod_name, path)
    if spec is None or spec.loader is None:
        raise UserError(path, None, "cannot load this file as a Python module")
    module = importlib.util.module_from_spec(spec)
    sys.modules[mod_name] = module
    try:
        spec.loader.exec_module(module)
    except SyntaxError as exc:
        sys.modules.pop(mod_name, None)
        raise UserError(path, None, f"mod does not import: SyntaxError at line {exc.lineno}: {exc.msg}")
    except Exception as exc:  # noqa: BLE001 - reported as a user error
        sys.modules.pop(mod_name, None)
        raise UserError(path, None, f"mod does not import: {type(exc).__name__}: {exc}")
    return module


def _import_dotted(name: str):
    try:
        return importlib.import_module(name)
    except ModuleNotFoundError as exc:
        if exc.name and (name == exc.name or name.startswith(exc.name + ".")):
            raise UserError(None, None, f"mod {name!r}: no such module (not a file and not importable)")
        raise UserError(None, None, f"mod {name!r} does not import: {type(exc).__name__}: {exc}")
    except SyntaxError as exc:
        raise UserError(None, None, f"mod {name!r} does not import: SyntaxError at line {exc.lineno}: {exc.msg}")
    except Exception as exc:  # noqa: BLE001
        raise UserError(None, None, f"mod {name!r} does not import: {type(exc).__name__}: {exc}")


def load_one(ref: str) -> Mod:
    """Import one mod given as a ``.py`` path or a dotted module name."""
    if not isinstance(ref, str) or not ref.strip():
        raise UserError(None, "--mod", "empty mod name", got=ref)
    is_path = ref.endswith(".py") or os.sep in ref or (os.altsep and os.altsep in ref)
    module = _import_path(ref) if is_path else _import_dotted(ref)
    setup = getattr(module, "setup", None)
    if setup is None or not callable(setup):
        where = (ref, None) if is_path else (None, None)
        label = "" if is_path else f"mod {ref!r}: "
        raise UserError(*where, f"{label}has no top-level setup(pipeline) function")
    return Mod(ref, setup)


def discover(skip: Iterable[str] = ()) -> list[Mod]:
    """Mods offered by installed packages (entry-point group ``arakne.mods``)."""
    skip = set(skip)
    mods = []
    for ep in sorted(metadata.entry_points(group=ENTRY_POINT_GROUP), key=lambda e: e.name):
        if ep.name in skip:
            continue
        try:
            obj = ep.load()
        except Exception as exc:  # noqa: BLE001
            raise UserError(None, None, f"mod {ep.name!r} (entry point {ep.value}) does not import: "
                                        f"{type(exc).__name__}: {exc}")
        setup = getattr(obj, "setup", obj)
        if not callable(setup):
            raise UserError(None, None, f"mod {ep.name!r} (entry point {ep.value}) has no setup(pipeline) function")
        mods.append(Mod(ep.name, setup, origin="entry point"))
    return mods


def load(refs: Iterable[str] = (), *, entry_points: bool = True, skip: Iterable[str] = ()) -> list[Mod]:
    """Entry-point mods first (unless turned off), then the ``--mod`` ones in order."""
    mods: list[Mod] = []
    if entry_points and not os.environ.get(ENV_DISABLE):
        mods.extend(discover(skip))
    mods.extend(load_one(r) for r in refs)
    return mods


def setups(mods: Iterable[Mod]) -> list[Callable[[Pipeline], None]]:
    """Wrap each mod's setup so its failures name the mod."""
    return [_guarded(m) for m in mods]


def _guarded(mod: Mod) -> Callable[[Pipeline], None]:
    def run(pipeline: Pipeline) -> None:
        pipeline.owner = mod.name
        try:
            mod.setup(pipeline)
        except PipelineError as exc:
            raise UserError(None, None, f"mod {mod.name!r}: {exc}")
        except UserError:
            raise
        except Exception as exc:  # noqa: BLE001
            raise UserError(None, None, f"mod {mod.name!r}: setup failed: {type(exc).__name__}: {exc}")
        finally:
            pipeline.owner = None

    return run
