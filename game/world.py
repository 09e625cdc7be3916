"""A simulation: one level in its own esper world, stepped at a fixed dt."""

from __future__ import annotations

import itertools
import math
import time
from contextlib import contextmanager
from typing import Callable, Iterable, Iterator

import esper
import numpy as np
from arakne.components import Crowd, NoiseSettings, Obstacles, Owner, Terrain
from arakne.game.constants import DEFAULT_DT, MAX_PAIRS
from arakne.game.errors import exception_text
from arakne.game.health import WATCHED, nonfinite_field
from arakne.game.pipeline import STAGES, Pipeline
from arakne.game.spawn import SpiderState, bind_entities, build_crowd, delete_owned
from arakne.systems import jit as _jit
from arakne.systems.common import Home, bound_to
from arakne.systems.params import SPAWN

#: (part, key) of a spider spec whose change rebuilds its legs (the layout depends on them)
LAYOUT_KEYS = (("legs", "pairs"), ("legs", "segments"), ("legs", "handle_distance"),
               ("legs", "pole_delta"), ("legs", "delta_z"), ("body", "width"), ("body", "length"),
               ("body", "default_height"))
_world_ids = itertools.count(1)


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


def _start_compiling_behind() -> None:
    """On a cold cache, start compiling the kernels in the background (the run walks on them as Python)."""
    if _jit.mode() == "python":
        from arakne.game.warmup import start_behind

        start_behind()


class SystemFailure(RuntimeError):
    """A system raised while the world was stepping."""

    def __init__(self, name: str, frame: int, error: BaseException):
        self.name, self.frame, self.error = name, frame, error
        super().__init__(f"system {name!r} failed at frame {frame}: {type(error).__name__}: "
                         f"{exception_text(error)}")


def terrain_from_spec(spec) -> Terrain:
    """The level's terrain, its heightfield generated (version 1, not dirty)."""
    from arakne.systems.terrain import regenerate

    n = spec.noise
    terrain = Terrain(kind=spec.kind, size=float(spec.size), resolution=int(spec.resolution),
                      seed=int(spec.seed),
                      noise=NoiseSettings(amplitude=n.amplitude, frequency=n.frequency,
                                          octaves=n.octaves, persistence=n.persistence,
                                          lacunarity=n.lacunarity, min_value=n.min_value,
                                          strength=n.strength, offset=tuple(n.offset)))
    regenerate(terrain)
    return terrain


def obstacles_from_specs(specs: Iterable) -> Obstacles:
    boxes, ramps, spheres, cylinders = [], [], [], []
    for ob in specs:
        c = list(map(float, ob.center))
        if ob.shape in ("box", "ramp"):
            row = c + [s / 2.0 for s in ob.size] + [math.radians(ob.yaw)]
            (boxes if ob.shape == "box" else ramps).append(row)
        elif ob.shape == "sphere":
            spheres.append(c + [float(ob.radius)])
        elif ob.shape == "cylinder":
            cylinders.append(c + [float(ob.radius), float(ob.height) / 2.0])
    arr = lambda rows, w: np.array(rows, dtype=np.float64).reshape(len(rows), w)
    return Obstacles(boxes=arr(boxes, 7), ramps=arr(ramps, 7), spheres=arr(spheres, 4),
                     cylinders=arr(cylinders, 5))


def default_pipeline(with_render: bool = False) -> Pipeline:
    """The built-in stages in their declared order."""
    from arakne.systems.body import BodyProcessor, ClimbBodyProcessor
    from arakne.systems.gait import GaitProcessor
    from arakne.systems.grounding import ClimbGroundingProcessor, GroundingProcessor
    from arakne.systems.ik import IKProcessor
    from arakne.systems.navigate import NavigateProcessor
    from arakne.systems.steering import ClimbSteeringProcessor, SteeringProcessor
    from arakne.systems.terrain import TerrainProcessor

    built_in = {"navigate": NavigateProcessor, "steering": SteeringProcessor,
                "climb_steering": ClimbSteeringProcessor, "terrain": TerrainProcessor,
                "grounding": GroundingProcessor, "climb_grounding": ClimbGroundingProcessor,
                "gait": GaitProcessor, "body": BodyProcessor, "climb_body": ClimbBodyProcessor,
                "ik": IKProcessor}
    p = Pipeline()
    for name in STAGES:
        if name in built_in:
            p.add(built_in[name](), name=name)
    if with_render:
        from arakne.game.render_slot import RenderSlot

        p.add(RenderSlot(), name="render")
    return p


class Simulation:
    """One level with its pipeline, living in an esper world.

    Parameters
    ----------
    level : game.level.Level
    pairs : int, optional
        Overrides every spider's number of leg pairs.
    target : (x, z), optional
        Sends every spider to this point only (no waypoints).
    setups : callables taking the Pipeline (mods' ``setup``), run in order.
    context : the esper world to live in.  By default a new world of
        Arakne's own, deleted by :meth:`close`.  Pass your game's world name
        to put the spiders in it: Arakne's processors are installed beside
        yours (see ``Pipeline.install``) and a plain ``esper.process()`` (or
        ``esper.process(dt)``) then steps everything.  A world you name is
        yours: Arakne creates it if it does not exist yet, and ``close()``
        takes out only its own entities and processors, never the world.

    Every call returns with the caller's esper world current; to query
    Arakne's entities through esper, use ``with sim.world(): ...``.
    """

    def __init__(self, level, *, pairs: int | None = None, target=None,
                 setups: Iterable[Callable[[Pipeline], None]] = (), context: str | None = None):
        self.level = level
        self.owns_context = context is None
        if context is None:
            context = f"arakne-{next(_world_ids)}"
            while context in esper.list_worlds():
                context = f"arakne-{next(_world_ids)}"
        self.context = context
        self.owner = Owner(context)
        self.frame = 0
        self.t = 0.0
        self.closed = False
        self.disabled: dict[str, str] = {}
        self._tainted = False  # the crowd holds inf/NaN (its writer was already named)
        #: wall time of each system in the last step (s), by name
        self.stage_seconds: dict[str, float] = {}
        _start_compiling_behind()
        if context not in esper.list_worlds():  # create it, and stay where the caller is
            previous = esper.current_world
            esper.switch_world(context)
            esper.switch_world(previous)
        try:
            with self.world():
                self._spawn(level, pairs, target)
                self.pipeline = default_pipeline()
                self.pipeline.home = Home(self.crowd_entity, self.ground_entity)
                self._set_routes(level, target)
                for setup in setups:
                    setup(self.pipeline)
                self.pipeline.install()
        except BaseException:
            self.close()
            raise

    # -- set-up --------------------------------------------------------------
    def _spawn(self, level, pairs, target) -> None:

        self.terrain = terrain_from_spec(level.terrain)
        self.obstacles = obstacles_from_specs(level.obstacles)
        self.ground_entity = esper.create_entity(self.terrain, self.obstacles, self.owner)

        self.specs = [sp if pairs is None else
                      sp.model_copy(update={"legs": sp.legs.model_copy(update={"pairs": int(pairs)})})
                      for sp in level.spiders]
        xz = np.array([sp.position for sp in self.specs], dtype=np.float64).reshape(-1, 2)
        ground = self._spawn_ground(xz, [math.radians(sp.heading) for sp in self.specs])
        states = [SpiderState(pos=np.array([x, y + sp.body.default_height, z]),
                              yaw=math.radians(sp.heading), target=np.array([x, z]), has_target=False)
                  for sp, (x, z), y in zip(self.specs, xz, ground)]
        self.crowd = build_crowd(self.specs, states)
        self.crowd_entity = esper.create_entity(self.crowd, self.owner)
        bind_entities(self.crowd, self.owner)
        self._settle()

    def _spawn_ground(self, xz: np.ndarray, yaw) -> np.ndarray:
        """(s,) ground y under each spawn point: the terrain, or the top of the obstacle it stands in.

        A spider whose level body over the terrain would be inside an
        obstacle even fully ducked (its position is on a box, a rock...)
        starts on the highest surface there instead; one that fits (under a
        table, ducking under a low bar) stays below.  One whose centre is
        beside a solid its body still overlaps (a wall by its side) steps
        aside, the least way that frees it (``xz`` is moved in place).
        """
        from arakne.systems.raycast import cast_down
        from arakne.systems.solids import box_penetration
        from arakne.systems.terrain_gen import height_at

        t = self.terrain
        ground = height_at(t.heights, t.size, xz[:, 0], xz[:, 1])
        if len(xz) == 0 or self.obstacles is None:
            return ground
        sizes = np.array([[sp.body.width, sp.body.thickness, sp.body.length] for sp in self.specs], np.float64)
        from arakne.systems.body import lowest_height
        from arakne.systems.gait import FLOOR

        ducked = lowest_height(sizes[:, 1], [sp.body.default_height for sp in self.specs])
        centers = np.column_stack([xz[:, 0], ground + ducked, xz[:, 1]])  # as low as the body may duck
        up = np.tile([0.0, 1.0, 0.0], (len(xz), 1))
        yaw = np.asarray(yaw, np.float64)
        fwd = np.column_stack([np.sin(yaw), np.zeros_like(yaw), np.cos(yaw)])
        inside = box_penetration(centers, up, fwd, sizes * 0.5, t.heights, t.size, self.obstacles) > 0.01
        if inside.any():
            origins = np.column_stack([xz[:, 0], np.full(len(xz), 1e4), xz[:, 1]])  # above every solid
            hit_pts, hit, _ = cast_down(origins[inside], t.heights, t.size, self.obstacles)
            ground[inside] = np.where(hit, hit_pts[:, 1], ground[inside])
            # a body whose centre is beside a solid it still overlaps (a wall by its side)
            # starts on the highest surface under its footprint
            rows = np.flatnonzero(inside)
            centers[rows, 1] = ground[rows] + ducked[rows]
            still = rows[box_penetration(centers[rows], up[rows], fwd[rows], sizes[rows] * 0.5, FLOOR, t.size,
                                         self.obstacles) > 0.01]  # the obstacles only: a slope is no wall
            if still.size:
                ground[still] = self._step_aside(xz, still, up, fwd, sizes, ducked)
        return ground

    def _step_aside(self, xz, rows, up, fwd, sizes, ducked) -> np.ndarray:
        """Move the spawn points ``xz[rows]`` (in place) the least way that frees their bodies; their ground.

        ``SPAWN.aside_directions`` level directions, steps of ``SPAWN.aside_step``
        up to ``SPAWN.aside_max``; ties go to the first direction.  A spider with
        no free place that near starts on the highest surface under its
        footprint, where it stands.
        """
        from arakne.systems.frames import level_directions
        from arakne.systems.gait import FLOOR
        from arakne.systems.solids import box_penetration
        from arakne.systems.terrain_gen import height_at

        t = self.terrain
        dirs = level_directions(SPAWN.aside_directions)[:, [0, 2]]
        steps = np.arange(1, int(round(SPAWN.aside_max / SPAWN.aside_step)) + 1) * SPAWN.aside_step
        out = np.empty(len(rows))
        half = t.size / 2.0
        for i, r in enumerate(rows):  # once per spider stuck in a solid at spawn
            cand = xz[r] + (steps[:, None, None] * dirs[None]).reshape(-1, 2)  # step-major
            cand = cand[(np.abs(cand) <= half).all(axis=1)]
            g = height_at(t.heights, t.size, cand[:, 0], cand[:, 1])
            centers = np.column_stack([cand[:, 0], g + ducked[r], cand[:, 1]])
            n = len(cand)
            depth = box_penetration(centers, np.tile(up[r], (n, 1)), np.tile(fwd[r], (n, 1)),
                                    np.tile(sizes[r] * 0.5 + SPAWN.aside_room, (n, 1)), FLOOR, t.size,
                                    self.obstacles)
            free = np.flatnonzero(depth <= 0.0)
            if free.size:
                xz[r] = cand[free[0]]
                out[i] = g[free[0]]
            else:
                out[i] = self._footprint_top(xz[r:r + 1], fwd[r:r + 1], sizes[r:r + 1])[0]
        return out

    def _footprint_top(self, xz, fwd, sizes) -> np.ndarray:
        """(m,) the highest surface under each body's footprint (its centre, corners and edge midpoints)."""
        from arakne.systems.raycast import cast_down

        left = np.column_stack([fwd[:, 2], np.zeros(len(fwd)), -fwd[:, 0]])
        a, b = np.meshgrid([-0.5, 0.0, 0.5], [-0.5, 0.0, 0.5])
        pts = (np.column_stack([xz[:, 0], np.zeros(len(xz)), xz[:, 1]])[:, None, :]
               + (a.ravel()[None, :, None] * sizes[:, None, 0:1]) * left[:, None, :]
               + (b.ravel()[None, :, None] * sizes[:, None, 2:3]) * fwd[:, None, :])  # (m, 9, 3)
        pts[..., 1] = 1e4
        hit_pts, hit, _ = cast_down(pts.reshape(-1, 3), self.terrain.heights, self.terrain.size, self.obstacles)
        y = np.where(hit, hit_pts[:, 1], -np.inf).reshape(len(xz), -1)
        return y.max(axis=1)

    def _set_routes(self, level, target) -> None:
        """The level's waypoints as the world's Route (on the crowd's entity)."""
        from arakne.systems.waypoints import empty_route, set_route

        self.route = empty_route(self.crowd.n_spiders)
        self.route.patrol[:] = bool(level.patrol)
        for s, sp in enumerate(self.specs):
            if target is not None:
                points, loop_from = [target], 0
            else:
                own = [sp.target] if sp.target is not None else []
                points = own + list(level.targets)
                loop_from = len(own) if len(level.targets) > 1 else 0
            set_route(self.route, self.crowd, s, np.array(points, dtype=np.float64).reshape(-1, 2),
                      loop_from)
        esper.add_component(self.crowd_entity, self.route)

    def _settle(self, bodies: bool = True) -> None:
        """Ground fresh legs and bend the chains; with ``bodies``, also set the body heights.

        A leg rebuild (``set_pairs``) keeps the bodies where they are.
        """
        from arakne.systems.body import place_bodies
        from arakne.systems.grounding import ground_legs, settle_feet_in_the_open
        from arakne.systems.ik import solve_legs
        from arakne.systems.ledges import settle_feet_on_top

        c = self.crowd
        ground_legs(c, self.terrain, self.obstacles)
        if bodies:  # a walker placed on a top stands on it, no foot down past its edge
            settle_feet_on_top(c, c.pos[:, 1] - c.default_height, self.terrain, self.obstacles)
            c.last_pos[:] = c.pos
            place_bodies(c, self.terrain, self.obstacles)  # snaps the frame to the feet
            ground_legs(c, self.terrain, self.obstacles)  # targets in that frame
            c.blocked[:] = False
            c.blocked_frames[:] = 0
        settle_feet_in_the_open(c, self.terrain, self.obstacles)
        solve_legs(c, self.terrain, self.obstacles)

    @property
    def steering(self):
        return self.pipeline.get("steering") if hasattr(self, "pipeline") else None

    # -- run time ------------------------------------------------------------
    @contextmanager
    def world(self) -> Iterator[None]:
        """Within the block this simulation's esper world is current; then the caller's again.

        >>> with sim.world():
        ...     feet = [leg.joints[-1] for _, leg in esper.get_component(Leg)]
        """
        if self.closed:
            raise RuntimeError(f"simulation {self.context!r} is closed")
        if self.context not in esper.list_worlds():
            raise RuntimeError(f"the esper world {self.context!r} of this simulation was deleted; "
                               "close() it and make a new Simulation")
        previous = esper.current_world
        esper.switch_world(self.context)
        try:
            yield
        finally:
            if previous in esper.list_worlds():
                esper.switch_world(previous)

    def activate(self) -> None:
        """Make this simulation's world current and leave it so (the demo's loop lives there).

        Embedders want ``with sim.world():`` instead, which switches back.
        """
        esper.switch_world(self.context)

    def step(self, dt: float = DEFAULT_DT, *, isolate: bool = False) -> None:
        """Run every system once, in pipeline order.

        With ``isolate`` a failing system that a mod added or replaced is
        disabled (named in ``disabled``) and the frame goes on; a failing
        built-in stage, or any failure without ``isolate``, raises
        :class:`SystemFailure`. A system fails when it raises anything but
        KeyboardInterrupt (``sys.exit()`` too) or leaves an inf/NaN in the
        crowd's pose, feet or chains; under ``isolate`` a failure on inf/NaN
        input is the writer's, already named, and nobody else's.
        """
        if _jit.mode() == "python":  # a first run: use the compiled kernels once they are cached
            from arakne.game.warmup import switch_if_ready

            switch_if_ready()
        with self.world(), bound_to(self.pipeline.home):
            if self.owns_context:  # in your world, your esper.process() does this
                esper.clear_dead_entities()
            frame = self.frame + 1
            seconds = self.stage_seconds
            for name, proc in self.pipeline.items():
                if name in self.disabled:
                    seconds[name] = 0.0
                    continue
                t0 = time.perf_counter()
                tainted = self._tainted
                try:
                    proc.process(dt)
                    error = self._nonfinite_error(self._written(name, proc))
                except KeyboardInterrupt:  # Ctrl+C and SIGTERM end the run, they are no failure
                    raise
                except BaseException as exc:  # noqa: BLE001 - reported, not swallowed
                    interrupt = interrupt_behind(exc)
                    if interrupt is not None:  # the signal came while compiled code ran
                        raise interrupt from None
                    error = exc
                seconds[name] = time.perf_counter() - t0
                if error is None or (isolate and tainted):
                    continue
                if not isolate or self.pipeline.owner_of(name) is None:
                    raise SystemFailure(name, frame, error) from error
                self.disabled[name] = f"{type(error).__name__}: {exception_text(error)}"
            self.frame = frame
            self.t = frame * dt

    def _written(self, name: str, proc) -> tuple[str, ...]:
        """The watched arrays to check after system ``name``: all, unless a built-in stage says which it writes.

        A built-in stage declares ``writes`` (what else it leaves as it was, finite);
        a mod's system, a stage a mod replaced and a subclass that does not declare
        its own ``writes`` are checked on every array.
        """
        writes = type(proc).__dict__.get("writes")
        if writes is None or self._tainted or self.pipeline.owner_of(name) is not None:
            return WATCHED
        return writes

    def _nonfinite_error(self, names=WATCHED) -> FloatingPointError | None:
        """An error for the system that just left inf/NaN in the crowd (only the first one)."""
        bad = nonfinite_field(self.crowd, names)
        blame = bad is not None and not self._tainted
        self._tainted = bad is not None
        return FloatingPointError(f"wrote inf or NaN into crowd.{bad}") if blame else None

    def set_target(self, s: int, xz) -> None:
        """Send spider ``s`` to a point now (a click); it stays its only target."""
        from arakne.systems.waypoints import set_route

        set_route(self.route, self.crowd, s, np.asarray(xz, dtype=np.float64).reshape(1, 2))

    def set_pairs(self, s: int, pairs: int) -> int:
        """Change spider ``s`` to ``pairs`` pairs of legs (clamped 1..MAX_PAIRS); rebuilds the legs."""
        pairs = max(1, min(MAX_PAIRS, int(pairs)))
        sp = self.specs[s]
        if sp.legs.pairs == pairs:
            return pairs
        self.set_spec(s, sp.model_copy(update={"legs": sp.legs.model_copy(update={"pairs": pairs})}))
        return pairs

    def set_spec(self, s: int, spec) -> bool:
        """Give spider ``s`` new body, legs and mover settings (a checked ``SpiderSpec``) now.

        Settings the leg layout depends on (:data:`LAYOUT_KEYS`) rebuild the
        spider's legs as :meth:`set_pairs` does (the body keeps its place);
        the others are written in place into the Crowd.  ``position``,
        ``heading`` and ``target`` are start values and are ignored here.
        Returns True when the legs were rebuilt.
        """
        old = self.specs[s]
        self.specs[s] = spec
        rebuild = any(getattr(getattr(old, part), key) != getattr(getattr(spec, part), key)
                      for part, key in LAYOUT_KEYS)
        if rebuild:
            with self.world():
                self._rebuild_legs(s)
        else:
            self._write_settings(s, spec)
        return rebuild

    def _write_settings(self, s: int, spec) -> None:
        """The per-spider and per-leg settings that need no rebuild, written in place."""
        c = self.crowd
        r = slice(int(c.leg_start[s]), int(c.leg_start[s] + c.leg_count[s]))
        legs, body, mover = spec.legs, spec.body, spec.mover
        for name in ("step_gap", "step_height", "leg_speed", "max_step_height", "tolerance", "iterations"):
            getattr(c, name)[r] = getattr(legs, name)
        c.size[s, 1] = body.thickness
        c.tilt[s] = body.tilt
        c.height_all[s] = body.height_from == "all"
        c.move_speed[s] = mover.move_speed
        c.slow_distance[s] = mover.slow_distance
        c.stop_distance[s] = mover.stop_distance
        c.turn_speed[s] = math.radians(mover.turn_speed)
        c.navigate[s], c.avoid[s], c.climb[s] = mover.navigate, mover.avoid, mover.climb

    def _rebuild_legs(self, s: int) -> None:
        """Rebuild the Crowd from ``self.specs``: spider ``s`` gets fresh legs at rest, the others keep theirs."""
        old = self.crowd
        states = [SpiderState(pos=old.pos[i].copy(), yaw=float(old.yaw[i]),
                              target=old.target[i].copy(), has_target=bool(old.has_target[i]),
                              waypoint=int(old.waypoint[i]), steps=int(old.steps[i]),
                              blocked_frames=int(old.blocked_frames[i]), up=tuple(old.up[i]))
                  for i in range(old.n_spiders)]
        new = build_crowd(self.specs, states)
        # legs of the other spiders keep their exact state
        for i in range(old.n_spiders):
            if i == s:
                continue
            o = slice(int(old.leg_start[i]), int(old.leg_start[i] + old.leg_count[i]))
            n_ = slice(int(new.leg_start[i]), int(new.leg_start[i] + new.leg_count[i]))
            for name in ("handle", "target_pos", "pole", "stepping", "step_from", "step_t",
                         "ground_normal"):
                getattr(new, name)[n_] = getattr(old, name)[o]
            new.joints[n_, : old.joints.shape[1]] = old.joints[o, : new.joints.shape[1]]
        new.last_pos[:] = old.last_pos
        new.last_yaw[:] = old.last_yaw
        new.distance_walked, new.walk_from = old.distance_walked.copy(), old.walk_from.copy()
        new.last_up[:] = old.last_up
        new.ground_ref[:], new.ground_vel[:], new.ground_raw[:] = old.ground_ref, old.ground_vel, old.ground_raw
        new.ground_ref[s] = np.nan  # fresh legs at rest: its ground is found again
        new.forward[:] = old.forward
        self._swap_crowd(new, old)
        self._settle(bodies=False)

    def _swap_crowd(self, new, old) -> None:
        esper.remove_component(self.crowd_entity, Crowd)
        esper.add_component(self.crowd_entity, new)
        self.crowd = new
        bind_entities(new, self.owner, old)

    def place(self, poses) -> None:
        """Put the spiders at ``poses`` [(x, z, yaw radians), ...] (one per spider), legs at rest.

        Used by a hot reload so the spiders keep their place; bodies are set
        to their height over the ground there.
        """

        old = self.crowd
        xz = np.array([p[:2] for p in poses], dtype=np.float64).reshape(-1, 2)
        ground = self._spawn_ground(xz, [p[2] for p in poses])
        states = [SpiderState(pos=np.array([x, y + sp.body.default_height, z]), yaw=float(yaw),
                              target=old.target[i].copy(), has_target=bool(old.has_target[i]),
                              waypoint=int(old.waypoint[i]))
                  for i, (sp, (x, z), (_, _, yaw), y) in enumerate(zip(self.specs, xz, poses, ground))]
        new = build_crowd(self.specs, states)
        with self.world():
            self._swap_crowd(new, old)
            self._settle(bodies=True)

    def close(self) -> None:
        """Take Arakne out of esper: its own world, or in a world you passed in, only its part.

        In your world that is exactly the entities carrying this simulation's
        :class:`~arakne.components.Owner` and the processors its pipeline
        installed; your entities, processors and event handlers stay.  Safe
        to call twice, and after the world was deleted by someone else.
        """
        if self.closed:
            return
        self.closed = True
        if hasattr(self, "pipeline"):
            self.pipeline.uninstall()
        if self.context not in esper.list_worlds():
            return
        if self.owns_context:
            if esper.current_world == self.context:  # called inside sim.world() or after activate()
                esper.switch_world("default")
            esper.delete_world(self.context)
            return
        previous = esper.current_world
        esper.switch_world(self.context)
        try:
            delete_owned([ent for ent, mark in esper.get_component(Owner) if mark is self.owner],
                         self.owner)
        finally:
            esper.switch_world(previous)

    def __enter__(self) -> "Simulation":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
