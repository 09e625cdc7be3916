"""What several commands need: loading mods from the flags, checking ``--target``, opening outputs.

Imports nothing of ``game.cli``, ``game.play`` or ``game.offscreen``: they all
import this module, never each other.
"""

from __future__ import annotations

import errno
import os
import stat
import sys

from arakne.game.errors import UserError, printable

__all__ = ["check_out_folder", "check_target", "install_render_slot", "load_mods", "make_renderer", "open_out",
           "same_file"]


def load_mods(args):
    """The ``setup`` callables of the mods named by ``--mod``/``--skip-mod``/``--no-entry-points``."""
    from arakne.game import mods

    warn = lambda text: print(f"warning: {printable(text)}", file=sys.stderr)  # noqa: E731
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


def same_file(a: str, b: str | None) -> bool:
    """True when the paths ``a`` and ``b`` name one existing file."""
    try:
        return b is not None and os.path.samefile(a, b)
    except (OSError, ValueError):
        return False


def open_out(path: str, flag: str, keep: tuple = (), *, binary: bool = False):
    """Open an output (``--trace``) for writing, or raise a one-line UserError.

    Refuses a folder, a socket and the files in ``keep`` (the level being
    run); a FIFO is opened without blocking, so one nobody reads is an error,
    not a hang.  ``binary`` opens it unbuffered: each write is one system
    call, so a trace line reaches the file whole (a killed run keeps every
    finished line).
    """
    if not path.strip():
        raise UserError(None, flag, "expected a file name", got=path)
    try:
        info = os.stat(path)
    except FileNotFoundError:
        info = None
    except OSError as exc:
        raise UserError(path, None, f"{flag}: cannot write: {exc.strerror or exc}") from None
    if info is not None:
        if stat.S_ISDIR(info.st_mode):
            raise UserError(path, None, f"{flag}: is a directory")
        if stat.S_ISSOCK(info.st_mode):
            raise UserError(path, None, f"{flag}: is a socket, not a file")
        if any(same_file(path, k) for k in keep):
            raise UserError(path, None, f"{flag}: is the level file itself; choose another file name")
    else:
        check_out_folder(path, flag)
    fifo = info is not None and stat.S_ISFIFO(info.st_mode)
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | (os.O_NONBLOCK if fifo else 0), 0o666)
    except OSError as exc:
        if exc.errno == errno.ENXIO:
            raise UserError(path, None, f"{flag}: a FIFO that nobody reads") from None
        raise UserError(path, None, f"{flag}: cannot write: {exc.strerror or exc}") from None
    if fifo:
        os.set_blocking(fd, True)
    if binary:
        return os.fdopen(fd, "wb", buffering=0)
    return os.fdopen(fd, "w", encoding="utf-8")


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


def report_failure(sim, exc) -> None:
    """One ``error:`` line for a system that failed while stepping (a SystemFailure)."""
    from arakne.game.mods import describe_failure

    print(f"error: {printable(describe_failure(sim.pipeline, exc.name, exc.frame, exc.error))}",
          file=sys.stderr)
