"""What several commands need: loading mods from the flags, checking ``--target``, opening outputs.

Imports nothing of ``game.cli``, ``game.play`` or ``game.offscreen``: they all
import this module, never each other.
"""

from __future__ import annotations

import os
import sys

from arakne.game.errors import UserError

__all__ = ["check_out_folder", "check_target", "install_render_slot", "load_mods", "make_renderer", "open_out"]


def load_mods(args):
    """The ``setup`` callables of the mods named by ``--mod``/``--skip-mod``/``--no-entry-points``."""
    from arakne.game import mods

    warn = lambda text: print(f"warning: {text}", file=sys.stderr)
    return mods.setups(mods.load(getattr(args, "mod", []) or [],
                                 entry_points=not getattr(args, "no_entry_points", False),
                                 skip=getattr(args, "skip_mod", []) or [], warn=warn))


def check_target(level, target) -> None:
    """``--target X,Z`` must lie on the level's terrain square."""
    if target is None:
        return
    half = level.terrain.size / 2.0
    if abs(target[0]) > half or abs(target[1]) > half:
        raise UserError(None, "--target", f"outside the terrain square of side {level.terrain.size:g}",
                        got=f"{target[0]:g},{target[1]:g}")


def check_out_folder(path: str, flag: str) -> None:
    """The folder of an output file must exist, and the path must not be a folder."""
    if not os.path.isdir(os.path.dirname(os.path.abspath(path))):
        raise UserError(path, None, f"{flag}: folder does not exist")
    if os.path.isdir(path):
        raise UserError(path, None, f"{flag}: is a folder")


def open_out(path: str, flag: str):
    """Open a text output (``--trace``) for writing, or raise a one-line UserError."""
    check_out_folder(path, flag)
    try:
        return open(path, "w", encoding="utf-8")
    except OSError as exc:
        raise UserError(path, None, f"{flag}: cannot write: {exc.strerror}") from None


def install_render_slot(sim) -> None:
    """Give the pipeline its ``render`` stage (a no-op slot) and hand it to esper."""
    from arakne.game.render_slot import RenderSlot

    if "render" not in sim.pipeline:
        sim.pipeline.add(RenderSlot(), name="render")
    sim.activate()
    sim.pipeline.install()


def make_renderer(quality: str = "auto", hud_size: int = 18):
    """A :class:`Renderer` for the current GL context; GL failures become UserErrors."""
    from arakne.game.render.gl import GLError
    from arakne.game.render.renderer import Renderer

    try:
        return Renderer(quality, hud_size=hud_size)
    except GLError as exc:
        raise UserError(None, None, f"cannot open an OpenGL window: {exc}") from None
    except Exception as exc:  # noqa: BLE001 - PyOpenGL raises its own error types
        raise UserError(None, None, f"cannot open an OpenGL window: {type(exc).__name__}: {exc}") from None
