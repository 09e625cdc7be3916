"""Saving a tuned level (Ctrl+S) and reloading the level file when it changes on disk.

Headless: no window, no ImGui.  A save is a strict format-1 level (every
key written out, checked by the same loader ``arakne validate`` uses before
the file is replaced); a reload builds a new Simulation from the file and,
when the layout allows (same number of spiders, still on the terrain), puts
the spiders back where they were.
"""

from __future__ import annotations

import json
import os
import re

from arakne.game.errors import UserError

__all__ = ["LevelWatcher", "default_save_path", "reload_simulation", "save_level"]


def default_save_path(level, folder: str | None = None) -> str:
    """``<level name>-tuned.json`` in ``folder`` (the working folder by default)."""
    stem = re.sub(r"[^A-Za-z0-9._-]+", "-", level.name).strip("-.") or "level"
    return os.path.join(folder or os.getcwd(), f"{stem}-tuned.json")


def save_level(level, path: str) -> str:
    """Write ``level`` to ``path`` as strict JSON; returns the path written.

    The text is parsed back with the level loader before it replaces the
    file, so what lands on disk is always a level ``arakne validate`` accepts.
    """
    from arakne.game.level import level_to_dict, parse_level

    data = level_to_dict(level)
    _rebase_heights(data, level, path)
    text = json.dumps(data, indent=2) + "\n"
    parse_level(json.loads(text), path)  # raises UserError if the tuned level is not strict
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise UserError(path, None, "--save: folder does not exist")
    tmp = f"{path}.tmp-{os.getpid()}"
    try:
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, path)
    except OSError as exc:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise UserError(path, None, f"--save: cannot write: {exc.strerror or exc}") from None
    return path


def _rebase_heights(data: dict, level, path: str) -> None:
    """Point a relative ``terrain.heights`` file at the same grid from the saved file's folder.

    A relative path is relative to the level file, so a tuned copy saved in
    another folder must say where the grid is from there.
    """
    heights = data.get("terrain", {}).get("heights")
    source = getattr(level, "source", None)
    if not isinstance(heights, str) or os.path.isabs(heights) or not source or not os.path.isfile(source):
        return
    grid = os.path.join(os.path.dirname(os.path.abspath(source)), heights)
    try:
        data["terrain"]["heights"] = os.path.relpath(grid, os.path.dirname(os.path.abspath(path)))
    except ValueError:  # another drive (Windows): no relative way there
        data["terrain"]["heights"] = grid


class LevelWatcher:
    """Notices when a level file changes on disk (its modification time or size)."""

    def __init__(self, path: str):
        self.path = path
        self.stamp = self._stamp()

    def _stamp(self):
        try:
            st = os.stat(self.path)
        except OSError:
            return None
        return (st.st_mtime_ns, st.st_size)

    def changed(self) -> bool:
        """True once per change (a file that vanished counts when it comes back)."""
        stamp = self._stamp()
        if stamp is None or stamp == self.stamp:
            return False
        self.stamp = stamp
        return True

    def forget(self) -> None:
        """Take the file as it is now as seen (after writing it ourselves)."""
        self.stamp = self._stamp()


def _routing(level) -> tuple:
    """What a level says about where its spiders go (compared across a reload)."""
    return (level.targets, level.patrol, [sp.target for sp in level.spiders])


def reload_simulation(old, level, *, pairs=None, setups=()):
    """A new Simulation of ``level`` that carries on from ``old`` (same clock; spiders in place if they fit).

    Spiders keep their place when the count is the same and they stand inside
    the new terrain; they also keep where they were going (a clicked target,
    the waypoint reached so far) unless the edit changed the level's targets.

    Raises what building the new one raises (a mod's setup may fail); ``old``
    is left untouched in that case.  The caller closes ``old`` on success.
    """
    from arakne.game.commands.common import install_render_slot
    from arakne.game.world import Simulation

    new = Simulation(level, pairs=pairs, setups=setups)
    try:
        install_render_slot(new) if "render" in old.pipeline else None
        oc = old.crowd
        half = level.terrain.size / 2.0
        if oc.n_spiders and oc.n_spiders == new.crowd.n_spiders and \
                (abs(oc.pos[:, [0, 2]]) <= half).all():
            new.place([(float(p[0]), float(p[2]), float(y)) for p, y in zip(oc.pos, oc.yaw)])
            if _routing(old.level) == _routing(level):
                _carry_routes(old, new)
        new.frame, new.t = old.frame, old.t
    except BaseException:
        new.close()
        raise
    return new


def _carry_routes(old, new) -> None:
    """Copy the routes, targets and waypoint progress of ``old``'s spiders into ``new``."""
    new.route.points = old.route.points.copy()
    new.route.shared = old.route.shared.copy()
    for name in ("count", "loop_from", "patrol", "own"):
        getattr(new.route, name)[:] = getattr(old.route, name)
    for name in ("target", "has_target", "waypoint"):
        getattr(new.crowd, name)[:] = getattr(old.crowd, name)
