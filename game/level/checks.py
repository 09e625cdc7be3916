"""Checks a schema cannot express: legs in reach, points on the terrain square."""

from __future__ import annotations

import numpy as np
from arakne.game.errors import UserError
from arakne.game.level.messages import _num
from arakne.game.level.models import REACH_MARGIN, Level, SpiderSpec
from arakne.systems.layout import rest_layout


def reach_problem(spider: SpiderSpec) -> str | None:
    """Why the rest pose of ``spider`` is out of reach, or None if it is fine.

    For every leg, the distance from its root to its rest foot point
    (:func:`systems.layout.rest_layout`) plus ``step_gap`` must be at most
    ``REACH_MARGIN`` (98 %) of the chain length (the sum of the segments), so
    the leg still reaches at the end of a step gap.
    """
    body, legs = spider.body, spider.legs
    if legs.rig is not None:
        return next((problem for _, problem in rig_problems(spider)), None)
    chain = float(sum(legs.segments))
    roots, rests = rest_layout(
        legs.pairs, body.width, body.length, legs.handle_distance, legs.delta_z, body.default_height,
        even_spans=not spider.mover.climb,
    )
    dist = float(np.max(np.linalg.norm(rests - roots, axis=1)))
    if dist + legs.step_gap <= REACH_MARGIN * chain:
        return None
    fix = (f"lower legs.handle_distance ({legs.handle_distance:g}) or body.default_height "
           f"({body.default_height:g}), or lengthen legs.segments")
    if dist > chain:
        return (
            f"rest foot at {dist:.2f} m from the root is out of reach of the leg "
            f"(chain length {chain:.2f} m): {fix}"
        )
    return (
        f"rest foot at {dist:.2f} m from the root leaves no room for a step gap of "
        f"{legs.step_gap:g} m (needs at most {REACH_MARGIN * chain:.2f} m in all, "
        f"{REACH_MARGIN:.0%} of the chain length {chain:.2f} m): {fix}, or lower legs.step_gap"
    )


def rig_problems(spider: SpiderSpec) -> list[tuple[str, str]]:
    """(path inside ``legs``, problem) of each leg of a ``legs.rig`` whose rest foot is out of reach.

    A rig leg's foot stands on the ground under its rest point, so both the
    rest point and the point ``default_height`` under the body there must be
    within ``REACH_MARGIN`` of the chain length less the step gap (as for
    the pair layout).  A root may lie outside the body's box (a crab's hips).
    """
    out = []
    legs = spider.legs
    for i, leg in enumerate(legs.rig or ()):
        chain = float(sum(leg.segments))
        root = np.asarray(leg.root, dtype=np.float64)
        rest = np.asarray(leg.rest, dtype=np.float64)
        ground = np.array([rest[0], -spider.body.default_height, rest[2]])
        dist = float(max(np.linalg.norm(rest - root), np.linalg.norm(ground - root)))
        if dist + legs.step_gap <= REACH_MARGIN * chain:
            continue
        out.append((f"rig[{i}]", (
            f"rest foot {dist:.2f} m from the root (at the rest point or on the ground under it) leaves no room "
            f"for a step gap of {legs.step_gap:g} m (needs at most {REACH_MARGIN * chain:.2f} m in all, "
            f"{REACH_MARGIN:.0%} of the chain length {chain:.2f} m): move rest nearer to root, lengthen its "
            f"segments, or lower legs.step_gap or body.default_height")))
    return out


MAX_STEEPNESS = 4.0
"""Steepest noise ground a level may ask for (:func:`steepness`; 4 is a mean slope of 76 degrees).

Steeper ground is cliffs everywhere: nothing walks it, and the body's and the
feet's distance queries there cost 10 to 50 times those of normal hills
(measured: amplitude 20 at frequency 1, steepness 48, 770 ms a frame against
16 ms; amplitude 1e4 at frequency 100, 3 s a frame).  The shipped and tested
hills are below 2."""


def steepness(terrain) -> float:
    """An upper estimate of the slope (rise over run) of a noise terrain's heightfield.

    ``amplitude * strength * sum(persistence**i * f_i)`` over the octaves, with
    ``f_i = frequency * lacunarity**i`` capped at the finest detail the grid
    holds, ``(resolution - 1) / (2 * size)`` (a finer octave only adds noise of
    one cell's size).  0 for a plane.
    """
    if terrain.kind != "noise":
        return 0.0
    n = terrain.noise
    finest = (int(terrain.resolution) - 1) / (2.0 * float(terrain.size))
    total, f, a = 0.0, float(n.frequency), 1.0
    for _ in range(int(n.octaves)):
        total += a * min(f, finest)
        f *= float(n.lacunarity)
        a *= float(n.persistence)
    return float(n.amplitude) * float(n.strength) * total


def _inside(point: list[float], half: float) -> bool:
    return abs(point[0]) <= half and abs(point[1]) <= half


def terrain_problems(terrain, file: str | None = None) -> list[UserError]:
    """A heightmap terrain's grid, read and checked (kept on the spec as ``grid``); its problem."""
    from arakne.game.level.heights import load_heights

    if terrain.kind != "heightmap":
        if terrain.heights is not None:
            return [UserError(file, "terrain.heights", 'only a "heightmap" terrain has heights',
                              got=terrain.kind)]
        return []
    if terrain.heights is None:
        return [UserError(file, "terrain.heights", 'a "heightmap" terrain needs its heights (a .npy or .png '
                          "path, or a list of rows)")]
    try:
        terrain._grid = load_heights(terrain.heights, terrain.height_scale, file, "terrain.heights")
    except UserError as err:
        return [err]
    return []


def level_problems(level: Level, file: str | None = None) -> list[UserError]:
    """The semantic problems of an already well-typed level, in document order."""
    file = level.source if file is None else file
    out: list[UserError] = []
    half = level.terrain.size / 2.0
    steep = steepness(level.terrain)
    if steep > MAX_STEEPNESS:
        out.append(UserError(file, "terrain.noise", (
            f"the ground would be cliffs everywhere: steepness {steep:.3g} (amplitude x strength x frequency "
            f"summed over the octaves), at most {MAX_STEEPNESS:g} walks; lower amplitude, strength or frequency")))
    out += terrain_problems(level.terrain, file)
    where = f"outside the terrain square (|x| and |z| must be <= {_num(half)})"
    for i, spider in enumerate(level.spiders):
        p = f"spiders[{i}]"
        if not _inside(spider.position, half):
            out.append(UserError(file, f"{p}.position", where, got=spider.position))
        chain = float(sum(spider.legs.segments)) if spider.legs.rig is None else \
            max(float(sum(leg.segments)) for leg in spider.legs.rig)
        if spider.body.default_height >= chain:
            out.append(
                UserError(
                    file,
                    f"{p}.body.default_height",
                    f"must be below the leg chain length {chain:.2f} m (the sum of legs.segments"
                    + (", of the longest rig leg)" if spider.legs.rig is not None else ")"),
                    got=spider.body.default_height,
                )
            )
        if spider.legs.rig is not None:
            out += [UserError(file, f"{p}.legs.{where_}", problem) for where_, problem in rig_problems(spider)]
        else:
            problem = reach_problem(spider)
            if problem is not None:
                out.append(UserError(file, f"{p}.legs", problem))
        mover = spider.mover
        if mover.stop_distance > mover.slow_distance:
            out.append(
                UserError(
                    file,
                    f"{p}.mover.stop_distance",
                    f"must not exceed slow_distance ({_num(mover.slow_distance)})",
                    got=mover.stop_distance,
                )
            )
        gait = spider.gait
        if gait.walk_speed >= gait.gallop_speed:
            out.append(
                UserError(
                    file,
                    f"{p}.gait.walk_speed",
                    f"must be below gallop_speed ({_num(gait.gallop_speed)}): the gap keeps the gait from "
                    "flickering at one speed",
                    got=gait.walk_speed,
                )
            )
        if spider.target is not None and not _inside(spider.target, half):
            out.append(UserError(file, f"{p}.target", where, got=spider.target))
    for j, target in enumerate(level.targets):
        if not _inside(target, half):
            out.append(UserError(file, f"targets[{j}]", where, got=target))
    return out


def check_level(level: Level, file: str | None = None) -> Level:
    """Raise the first semantic problem of ``level`` as a :class:`UserError`;
    return the level when it has none."""
    problems = level_problems(level, file)
    if problems:
        raise problems[0]
    return level


