"""Argument checks of the Python API, as strict as the level file's.

Each check returns the value in the form the simulation uses (a float, an
int, a (2,) array) or raises a one-line :class:`~game.errors.UserError`
naming the call, the argument and the value given.  They change nothing, so
a :class:`~game.world.Simulation` method that runs them first leaves the
simulation as it was when one refuses.
"""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np
from arakne.game.constants import MAX_PAIRS
from arakne.game.errors import UserError

__all__ = ["MAX_DT", "SimulationClosed", "check_dt", "check_flag", "check_open", "check_pairs", "check_poses",
           "check_spec", "check_spider", "check_xz", "real"]

MAX_DT = 0.1
"""Longest time step (s) a call may ask for (the CLI's ``--dt`` limit)."""


def _where(call: str, arg: str) -> str:
    return f"{call}: {arg}"


def real(value: Any, call: str, arg: str) -> float:
    """``value`` as a finite float; a bool, a string, None or a non-finite number is refused."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise UserError(None, _where(call, arg), "expected a number", got=_shown(value))
    try:
        x = float(value)
    except Exception:  # noqa: BLE001 - a Real whose __float__ fails or overflows
        raise UserError(None, _where(call, arg), "expected a number", got=_shown(value)) from None
    if not math.isfinite(x):
        raise UserError(None, _where(call, arg), "must be finite", got=_shown(value))
    return x


def whole(value: Any, call: str, arg: str, lo: int, hi: int) -> int:
    """``value`` as an int in lo..hi; floats, bools and strings are refused (no silent rounding)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        raise UserError(None, _where(call, arg), "expected a whole number", got=_shown(value))
    try:
        n = int(value)
    except Exception:  # noqa: BLE001
        raise UserError(None, _where(call, arg), "expected a whole number", got=_shown(value)) from None
    if not lo <= n <= hi:
        raise UserError(None, _where(call, arg), f"must be between {lo} and {hi}", got=n)
    return n


class SimulationClosed(UserError, RuntimeError):
    """A call on a closed simulation (a UserError, and the RuntimeError it always was)."""


def check_open(sim, call: str) -> None:
    """Refuse any call on a closed simulation."""
    if getattr(sim, "closed", False):
        raise SimulationClosed(None, call, f"the simulation {getattr(sim, 'context', '')!r} is closed; "
                        "make a new Simulation")


def check_dt(dt: Any, call: str = "step") -> float:
    """A time step: a finite number of seconds, 0 < dt <= :data:`MAX_DT`."""
    x = real(dt, call, "dt")
    if not 0.0 < x <= MAX_DT:
        raise UserError(None, _where(call, "dt"), f"must be a time step in seconds, 0 < dt <= {MAX_DT:g}",
                        got=x)
    return x


def check_flag(value: Any, call: str, arg: str) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise UserError(None, _where(call, arg), "expected true or false", got=_shown(value))
    return bool(value)


def check_spider(sim, s: Any, call: str, arg: str = "id") -> int:
    """A spider: a whole number naming a live spider (no negative indexing); returned as an int, unchanged.

    With spider ids (a simulation with ``row_of``) the id must be live; without,
    ``s`` is a crowd row, 0..n-1.  The caller maps an id to its row itself.
    """
    row_of = getattr(sim, "row_of", None)
    if callable(row_of):
        if isinstance(s, (bool, np.bool_)) or not isinstance(s, numbers.Integral):
            raise UserError(None, _where(call, arg), "a spider id is a whole number (from sim.ids or sim.spawn)",
                            got=_shown(s))
        try:
            row_of(int(s))
        except UserError as exc:
            raise UserError(None, _where(call, arg), exc.message, exc.got) from None
        return int(s)
    n = int(sim.crowd.n_spiders)
    if n == 0:
        raise UserError(None, _where(call, arg), "the simulation has no spiders", got=_shown(s))
    return whole(s, call, arg, 0, n - 1)


def check_pairs(pairs: Any, call: str, arg: str = "pairs") -> int:
    """Leg pairs: a whole number 1..MAX_PAIRS."""
    return whole(pairs, call, arg, 1, MAX_PAIRS)


def check_xz(value: Any, call: str, arg: str, half: float | None = None) -> np.ndarray:
    """A point [x, z]: two finite numbers, inside the terrain square of half side ``half`` if given."""
    try:
        items = list(value)
    except Exception:  # noqa: BLE001 - not a sequence, or one whose own __iter__ fails
        items = None
    if items is None or isinstance(value, (str, bytes, dict)) or len(items) != 2:
        raise UserError(None, _where(call, arg), "expected [x, z], two numbers", got=_shown(value))
    x, z = (real(v, call, arg) for v in items)
    if half is not None and (abs(x) > half or abs(z) > half):
        raise UserError(None, _where(call, arg), f"outside the terrain square of side {2 * half:g}",
                        got=[x, z])
    return np.array([x, z], dtype=np.float64)


def check_poses(sim, poses: Any, call: str = "place") -> np.ndarray:
    """(n, 3) [x, z, yaw]: one finite pose a spider, each point on the terrain."""
    n = int(sim.crowd.n_spiders)
    try:
        rows = list(poses)
    except Exception:  # noqa: BLE001
        rows = None
    if rows is None or isinstance(poses, (str, bytes, dict)):
        raise UserError(None, _where(call, "poses"), "expected a list of [x, z, yaw]", got=_shown(poses))
    if len(rows) != n:
        raise UserError(None, _where(call, "poses"), f"expected one pose a spider ({n})", got=len(rows))
    half = float(sim.terrain.size) / 2.0
    out = np.empty((n, 3))
    for i, p in enumerate(rows):
        arg = f"poses[{i}]"
        try:
            items = list(p)
        except Exception:  # noqa: BLE001
            items = None
        if items is None or isinstance(p, (str, bytes, dict)) or len(items) != 3:
            raise UserError(None, _where(call, arg), "expected [x, z, yaw], three numbers", got=_shown(p))
        out[i, :2] = check_xz(items[:2], call, arg, half)
        out[i, 2] = real(items[2], call, arg)
        if abs(out[i, 2]) > 1e6:
            raise UserError(None, _where(call, arg), "yaw must be within +-1e6 radians", got=out[i, 2])
    return out


def check_spec(sim, spec: Any, call: str = "set_spec"):
    """A spider spec checked as a level checks it (fields, reach; a copy, so later edits cannot skip it)."""
    from arakne.game.level import SpiderSpec, level_problems
    from arakne.game.level.messages import _pydantic_errors
    from pydantic import ValidationError

    if not isinstance(spec, SpiderSpec):
        raise UserError(None, _where(call, "spec"), "expected a SpiderSpec", got=_shown(spec))
    try:  # re-checked: model_construct or an attribute write skips the field checks
        checked = SpiderSpec.model_validate(spec.model_dump(warnings=False))
    except ValidationError as exc:
        err = _pydantic_errors(exc, None)[0]
        raise UserError(None, _where(call, f"spec.{err.path}" if err.path else "spec"), err.message,
                        err.got) from None
    except Exception as exc:  # noqa: BLE001 - pydantic's serializer errors, a value's own __float__
        raise UserError(None, _where(call, "spec"), "holds a value that is not JSON data "
                        f"({type(exc).__name__})") from None
    alone = _alone(sim.level, checked)
    problems = level_problems(alone, None)
    if problems:
        err = problems[0]
        raise UserError(None, _where(call, "spec" + (err.path or "")[len("spiders[0]"):]), err.message,
                        err.got)
    return checked


def _shown(value: Any) -> Any:
    """What a message shows of ``value`` (arrays as lists, anything else as it is)."""
    if isinstance(value, np.ndarray) and value.size <= 8:
        return value.tolist()
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, (int, float, str, list, tuple, type(None), bool)):
        return value
    return f"<{type(value).__name__}>"


def check_simulation_args(level: Any, pairs: Any, target: Any, setups: Any, context: Any):
    """The arguments of ``Simulation(...)``, checked: (level, pairs, target, setups)."""
    from arakne.game.level import Level

    call = "Simulation"
    if not isinstance(level, Level):
        raise UserError(None, _where(call, "level"), "expected a Level (from load_level or parse_level)",
                        got=_shown(level))
    check_level_numbers(level)
    if pairs is not None:
        pairs = check_pairs(pairs, call)
    if target is not None:
        target = tuple(check_xz(target, call, "target", float(level.terrain.size) / 2.0).tolist())
    if setups is None:
        setups = ()
    try:
        setups = list(setups)
    except Exception:  # noqa: BLE001
        raise UserError(None, _where(call, "setups"), "expected a list of setup functions",
                        got=_shown(setups)) from None
    for i, setup in enumerate(setups):
        if not callable(setup):
            raise UserError(None, _where(call, f"setups[{i}]"), "expected a function taking the Pipeline",
                            got=_shown(setup))
    if context is not None and (not isinstance(context, str) or not context):
        raise UserError(None, _where(call, "context"), "expected an esper world name (a non-empty string)",
                        got=_shown(context))
    if pairs is not None:  # the leg reach holds with the new count too
        from arakne.game.level import level_problems

        seen = set()
        for i, sp in enumerate(level.spiders):
            key = (sp.body.model_dump_json(), sp.legs.model_dump_json(), sp.mover.climb)
            if key in seen:  # a crowd of one build is checked once
                continue
            seen.add(key)
            from arakne.game.rig import with_pairs

            changed = with_pairs(sp, pairs)
            alone = _alone(level, changed)
            problems = level_problems(alone, None)
            if problems:
                raise UserError(None, _where(call, "pairs"), f"spiders[{i}]: {problems[0].message}", got=pairs)
    return level, pairs, target, setups


def check_level_numbers(level) -> None:
    """The numbers a Level hands the kernels are finite and its points on the terrain, however it was made.

    ``parse_level`` checks all of this and more; a Level built with
    ``model_construct`` or changed attribute by attribute skips it.  Whole-array
    checks: cheap for 16 384 spiders.
    """
    call = "Simulation: level"
    t = level.terrain
    try:
        size = real(t.size, call, "terrain.size")
        if size <= 0:
            raise UserError(None, f"{call}.terrain.size", "must be > 0", got=size)
        n = t.noise
        for key in ("amplitude", "frequency", "persistence", "lacunarity", "min_value", "strength"):
            real(getattr(n, key), call, f"terrain.noise.{key}")
        whole(t.resolution, call, "terrain.resolution", 2, 1024)
        whole(n.octaves, call, "terrain.noise.octaves", 1, 12)
        for what, rows, width in (("spiders[].position", [sp.position for sp in level.spiders], 2),
                                  ("spiders[].target", [sp.target for sp in level.spiders
                                                        if sp.target is not None], 2),
                                  ("targets", list(level.targets), 2),
                                  ("spiders[].heading", [[sp.heading] for sp in level.spiders], 1)):
            a = np.array(rows, dtype=np.float64).reshape(-1, width)
            if not np.isfinite(a).all():
                raise UserError(None, f"{call}.{what}", "must be finite")
            if width == 2 and (np.abs(a) > size / 2.0).any():
                raise UserError(None, f"{call}.{what}", f"outside the terrain square of side {size:g}")
        nums = []
        for sp in level.spiders:
            b, lg, m = sp.body, sp.legs, sp.mover
            nums.append(b.width + b.length + b.thickness + b.default_height + b.tilt + sum(lg.segments)
                        + lg.handle_distance + sum(lg.pole_delta) + lg.step_gap + lg.step_height + lg.leg_speed
                        + lg.delta_z + lg.max_step_height + lg.tolerance + m.move_speed + m.slow_distance
                        + m.stop_distance + m.turn_speed + m.facing
                        + sum(sum(leg.root) + sum(leg.rest) + sum(leg.pole) + sum(leg.segments)
                              for leg in (lg.rig or ())))
        if not np.isfinite(np.array(nums, dtype=np.float64)).all():
            i = int(np.flatnonzero(~np.isfinite(np.array(nums, dtype=np.float64)))[0])
            raise UserError(None, f"{call}.spiders[{i}]", "holds a number that is not finite (or one too large)")
        for i, ob in enumerate(level.obstacles):
            nums = list(ob.center) + list(getattr(ob, "size", [])) + [getattr(ob, k, 0.0)
                                                                      for k in ("radius", "height", "yaw")]
            if not np.isfinite(np.array(nums, dtype=np.float64)).all():
                raise UserError(None, f"{call}.obstacles[{i}]", "must be finite")
    except UserError:
        raise
    except Exception as exc:  # noqa: BLE001 - a Level whose fields hold anything at all
        raise UserError(None, call, f"is not a checked level ({type(exc).__name__}); "
                        "make it with load_level or parse_level") from None


def _alone(level, spider):
    """``level`` with ``spider`` alone at the centre on a plane of its size: the spider's own checks only."""
    from arakne.game.level.models import TerrainSpec

    plane = TerrainSpec(kind="plane", size=float(level.terrain.size))
    return level.model_copy(update={"spiders": [spider.model_copy(update={"position": [0.0, 0.0], "target": None})],
                                    "targets": [], "obstacles": [], "terrain": plane})
