"""A simulation: one level in its own esper world, stepped at a fixed dt."""

from __future__ import annotations

import itertools
import math
import time
from contextlib import contextmanager
from typing import Callable, Iterable, Iterator

import esper
import numpy as np
from arakne.components import Body, Crowd, CrowdStore, Mover, Owner
from arakne.game import api_checks as check
from arakne.game.constants import DEFAULT_DT, MAX_SPIDERS
from arakne.game.errors import UserError
from arakne.game.errors import SystemFailure, exception_text, interrupt_behind  # noqa: F401  (their old home)
from arakne.game.events import EVENTS, dispatch, step_events  # noqa: F401  (EVENTS: the names a game handles)
from arakne.game.ground_specs import carry_feet, obstacles_from_specs, replace_heights, terrain_from_spec  # noqa: F401
from arakne.game.health import EVERY, WATCHED, nonfinite_anywhere, nonfinite_field
from arakne.game.pipeline import STAGES, Pipeline
from arakne.game.placement import spawn_ground
from arakne.game.rig import leg_pairs, with_pairs
from arakne.game.spawn import SpiderState, bind_entities, build_crowd, delete_owned
from arakne.systems import jit as _jit
from arakne.systems.common import Home, bound_to

#: (part, key) of a spider spec whose change rebuilds its legs (the layout depends on them)
LAYOUT_KEYS = (("legs", "pairs"), ("legs", "segments"), ("legs", "handle_distance"),
               ("legs", "pole_delta"), ("legs", "delta_z"), ("body", "width"), ("body", "length"),
               ("body", "default_height"), ("legs", "rig"),
               ("gait", "rhythm"))  # on a rhythm the rest feet are not zig-zagged (game.spawn)
_world_ids = itertools.count(1)


def _start_compiling_behind() -> None:
    """On a cold cache, start compiling the kernels in the background (the run walks on them as Python)."""
    if _jit.mode() == "python":
        from arakne.game.warmup import note_behind, start_behind

        if start_behind():
            note_behind()  # once a process, on stderr: why the first frames are slow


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
        from arakne.game import api_checks as check

        level, pairs, target, setups = check.check_simulation_args(level, pairs, target, setups, context)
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
                self._check_needs()
                if not self.owns_context:  # under your esper.process() the events come too
                    self.pipeline.frame_hooks = (self._frame_start, self._frame_end)
                self.pipeline.install()
        except BaseException:
            self.close()
            raise

    # -- set-up --------------------------------------------------------------
    def _check_needs(self) -> None:
        from arakne.game.errors import UserError
        from arakne.game.pipeline import PipelineError

        try:
            self.pipeline.check_needs()
        except PipelineError as exc:
            raise UserError(None, "Simulation: setups", str(exc)) from None

    def _spawn(self, level, pairs, target) -> None:

        self.terrain = terrain_from_spec(level.terrain)
        self.obstacles = obstacles_from_specs(level.obstacles)
        self.ground_entity = esper.create_entity(self.terrain, self.obstacles, self.owner)

        self.specs = [sp if pairs is None else with_pairs(sp, int(pairs)) for sp in level.spiders]
        xz = np.array([sp.position for sp in self.specs], dtype=np.float64).reshape(-1, 2)
        ground = spawn_ground(self.terrain, self.obstacles, self.specs, xz,
                              [math.radians(sp.heading) for sp in self.specs])
        states = [SpiderState(pos=np.array([x, y + sp.body.default_height, z]),
                              yaw=math.radians(sp.heading), target=np.array([x, z]), has_target=False)
                  for sp, (x, z), y in zip(self.specs, xz, ground)]
        self.crowd = build_crowd(self.specs, states)
        self.store = CrowdStore(self.crowd)
        self.store.reindex()
        self._next_id = len(self.specs)
        self._guests: dict[int, int] = {}  # spider id -> the game's own entity that carries its body
        self._arrived = np.zeros(len(self.specs), bool)  # per crowd row: the arrival was told
        self._arrived_target = np.full((len(self.specs), 2), np.nan)  # ... for this target
        self._arrival_rows = np.zeros(len(self.specs), np.int64)  # the new arrivals' rows (events)
        self.crowd_entity = esper.create_entity(self.crowd, self.owner)
        bind_entities(self.crowd, self.owner, self.store)
        self._settle()

    def _set_routes(self, level, target) -> None:
        """The level's waypoints as the world's Route (on the crowd's entity), stored once for all spiders."""
        from arakne.systems.waypoints import empty_route, set_route

        self.route = empty_route(self.crowd.n_spiders, np.array(level.targets, np.float64).reshape(-1, 2))
        self.route.patrol[:] = bool(level.patrol)
        for s, sp in enumerate(self.specs):
            own, loop_from, shared = self._route_of(sp, target)
            set_route(self.route, self.crowd, s, own, loop_from, shared=shared)
        esper.add_component(self.crowd_entity, self.route)

    def _route_of(self, sp, target=None) -> tuple[np.ndarray, int, bool]:
        """(own points (n, 2), loop_from, shared) of a spider: its own target, then (``shared``) the level's
        waypoints, which ``Route.shared`` holds once for all."""
        level = self.level
        if target is not None:
            return np.array([target], dtype=np.float64).reshape(-1, 2), 0, False
        own = [sp.target] if sp.target is not None else []
        loop_from = len(own) if len(level.targets) > 1 else 0
        return np.array(own, dtype=np.float64).reshape(-1, 2), loop_from, True

    def _settle(self, bodies: bool = True, crowd: Crowd | None = None) -> None:
        """Ground fresh legs and bend the chains; with ``bodies``, also set the body heights.

        A leg rebuild (``set_pairs``) keeps the bodies where they are.  ``crowd``
        (default the simulation's) is a spawn's own one-spider Crowd.
        """
        from arakne.systems.body import place_bodies
        from arakne.systems.grounding import ground_legs, settle_feet_in_the_open
        from arakne.systems.ik import solve_legs
        from arakne.systems.ledges import settle_feet_on_top

        c = self.crowd if crowd is None else crowd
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
        check.check_open(self, "world")  # SimulationClosed, a RuntimeError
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
        from arakne.game import api_checks as check

        check.check_open(self, "step")
        dt = check.check_dt(dt)
        isolate = check.check_flag(isolate, "step", "isolate")
        if not self._tainted:  # what was written between steps (by the caller, a thread) is checked too
            where = nonfinite_anywhere(self.crowd, self.terrain, self.obstacles, self.route)
            if where is not None:
                raise check.UserError(None, "step", f"{where} holds inf or NaN, written between steps "
                                      "(by no system); nothing ran")
        if _jit.mode() == "python":  # a first run: use the compiled kernels once they are cached
            from arakne.game.warmup import switch_if_ready

            switch_if_ready()
        c = self.crowd
        before = (c.stepping.copy(), c.blocked.copy(), c.unreachable.copy())
        with self.world(), bound_to(self.pipeline.home):
            if self.owns_context:  # in your world, your esper.process() does this
                esper.clear_dead_entities()
            frame = self.frame + 1
            seconds = self.stage_seconds
            for name, proc, owner in self.pipeline.entries():
                if name in self.disabled:
                    seconds[name] = 0.0
                    continue
                if self._tainted and owner is None:  # no kernel runs on inf/NaN
                    if isolate:  # what a disabled mod left: the built-in stages wait
                        seconds[name] = 0.0
                        continue
                    raise SystemFailure(name, frame, FloatingPointError(
                        f"not run: the crowd holds inf or NaN ({self._tainted}) an earlier system wrote"))
                t0 = time.perf_counter()
                tainted = self._tainted
                try:
                    proc.process(dt)
                    names = self._written(name, proc, owner)
                    # a built-in stage that writes no watched array, or wrote nothing this frame
                    # (``idle``), is not checked: the crowd is as the last check left it, finite
                    error = (None if owner is None and (not names or getattr(proc, "idle", False))
                             else self._nonfinite_error(names))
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
                if not isolate or owner is None:
                    raise SystemFailure(name, frame, error) from error
                self.disabled[name] = f"{type(error).__name__}: {exception_text(error)}"
            self.frame = frame
            self.t = frame * dt
        dispatch(self, step_events(self, before))

    def _written(self, name: str, proc, owner=False) -> tuple[str, ...]:
        """The watched arrays to check after system ``name``: all, unless a built-in stage says which it writes.

        A built-in stage declares ``writes`` (what else it leaves as it was, finite);
        a mod's system, a stage a mod replaced and a subclass that does not declare
        its own ``writes`` are checked on every array.
        """
        if owner is False:
            owner = self.pipeline.owner_of(name)
        if owner is not None:  # a mod's system may write any array
            return EVERY
        writes = type(proc).__dict__.get("writes")
        if writes is None or self._tainted:
            return WATCHED
        return writes

    def _nonfinite_error(self, names=WATCHED) -> FloatingPointError | None:
        """An error for the system that just left inf/NaN in the crowd (only the first one)."""
        if names is EVERY:  # a mod's system: the ground and the routes too
            where = nonfinite_anywhere(self.crowd, self.terrain, self.obstacles, self.route)
        else:
            bad = nonfinite_field(self.crowd, names)
            where = f"crowd.{bad}" if bad is not None else None
        blame = where is not None and not self._tainted
        self._tainted = where if where is not None else False
        return FloatingPointError(f"wrote inf or NaN into {where}") if blame else None

    def set_target(self, s: int, xz) -> None:
        """Send spider ``s`` (its id) to a point now (a click); it stays its only target."""
        from arakne.game import api_checks as check
        from arakne.systems.waypoints import set_route

        check.check_open(self, "set_target")
        s = self.row_of(check.check_spider(self, s, "set_target"))
        xz = check.check_xz(xz, "set_target", "xz", float(self.terrain.size) / 2.0)
        self._arrived[s] = False  # a new arrival to tell, even at the same point
        set_route(self.route, self.crowd, s, xz.reshape(1, 2))

    def set_pairs(self, s: int, pairs: int) -> int:
        """Spider ``s`` (its id) with ``pairs`` pairs of legs (1..MAX_PAIRS), rebuilt; a rig grows at its back."""
        from arakne.game import api_checks as check

        check.check_open(self, "set_pairs")
        s = check.check_spider(self, s, "set_pairs")
        pairs = check.check_pairs(pairs, "set_pairs")
        sp = self.specs[self.row_of(s)]
        if leg_pairs(sp) == pairs:
            return pairs
        self.set_spec(s, with_pairs(sp, pairs))
        return leg_pairs(self.specs[self.row_of(s)])

    def set_spec(self, s: int, spec) -> bool:
        """Give spider ``s`` new body, legs and mover settings (a checked ``SpiderSpec``) now.

        Settings the leg layout depends on (:data:`LAYOUT_KEYS`) rebuild the
        spider's legs as :meth:`set_pairs` does (the body keeps its place);
        the others are written in place into the Crowd.  ``position``,
        ``heading`` and ``target`` are start values and are ignored here.
        Returns True when the legs were rebuilt.  ``s`` is the spider's id.
        """
        from arakne.game import api_checks as check

        check.check_open(self, "set_spec")
        s = self.row_of(check.check_spider(self, s, "set_spec"))
        spec = check.check_spec(self, spec)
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
        c.facing[s] = math.radians(mover.facing)
        c.navigate[s], c.avoid[s], c.climb[s] = mover.navigate, mover.avoid, mover.climb
        gait = spec.gait
        for name in ("duty_slow", "duty_fall", "stride_speed", "max_stride", "gallop_speed", "walk_speed"):
            getattr(c, name)[s] = getattr(gait, name)
        c.wave[s], c.rhythm[s] = gait.order == "wave", gait.rhythm

    def _rebuild_legs(self, s: int) -> None:
        """Rebuild the Crowd from ``self.specs``: spider ``s`` gets fresh legs at rest, the others keep theirs."""
        old = self.crowd
        states = [SpiderState(pos=old.pos[i].copy(), yaw=float(old.yaw[i]),
                              target=old.target[i].copy(), has_target=bool(old.has_target[i]),
                              waypoint=int(old.waypoint[i]), steps=int(old.steps[i]),
                              blocked_frames=int(old.blocked_frames[i]), up=tuple(old.up[i]))
                  for i in range(old.n_spiders)]
        new = build_crowd(self.specs, states, ids=old.ids)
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
        new.ground_set[:] = old.ground_set
        new.gait[:], new.gait_want[:], new.phase[:] = old.gait, old.gait_want, old.phase
        new.gait[s] = new.gait_want[s] = 0  # fresh legs at rest walk
        new.ground_set[s] = False  # fresh legs at rest: its ground is found again
        new.forward[:] = old.forward
        self._swap_crowd(new, old)
        self._settle(bodies=False)

    def _swap_crowd(self, new, old) -> None:
        esper.remove_component(self.crowd_entity, Crowd)
        esper.add_component(self.crowd_entity, new)
        self.crowd = new
        self.store.crowd = new
        self.store.reindex()
        bind_entities(new, self.owner, self.store, old, guests=set(self._guests.values()))

    def place(self, poses) -> None:
        """Put the spiders at ``poses`` [(x, z, yaw radians), ...] (one per spider), legs at rest.

        Used by a hot reload so the spiders keep their place; bodies are set
        to their height over the ground there.
        """

        from arakne.game import api_checks as check

        check.check_open(self, "place")
        poses = check.check_poses(self, poses)
        old = self.crowd
        xz = poses[:, :2].copy()
        ground = spawn_ground(self.terrain, self.obstacles, self.specs, xz, poses[:, 2])
        states = [SpiderState(pos=np.array([x, y + sp.body.default_height, z]), yaw=float(yaw),
                              target=old.target[i].copy(), has_target=bool(old.has_target[i]),
                              waypoint=int(old.waypoint[i]))
                  for i, (sp, (x, z), (_, _, yaw), y) in enumerate(zip(self.specs, xz, poses, ground))]
        new = build_crowd(self.specs, states, ids=old.ids)
        with self.world():
            self._swap_crowd(new, old)
            self._settle(bodies=True)

    # -- the game's API: ids, spawn and despawn, the ground at run time, events ----
    @property
    def ids(self) -> list[int]:
        """The live spider ids in crowd order: crowd row i is spider ``sim.ids[i]``."""
        return self.crowd.ids.tolist()

    def row_of(self, sid) -> int:
        """The crowd row of spider ``sid`` (its id); UserError for an id that is not live."""
        if isinstance(sid, (bool, np.bool_)) or not isinstance(sid, (int, np.integer)):
            raise UserError(None, "id", "a spider id is an int (from sim.ids or sim.spawn)", got=sid)
        sid = int(sid)
        r = int(self.store.rows[sid]) if 0 <= sid < len(self.store.rows) else -1
        if r < 0:
            gone = 0 <= sid < self._next_id
            raise UserError(None, "id", "that spider was despawned" if gone else "no spider has this id",
                            got=sid)
        return r

    def spawn(self, spider=None, entity: int | None = None) -> int:
        """Add a spider now (between steps) and return its id (never reused).

        Parameters
        ----------
        spider : dict or SpiderSpec, optional
            A spider object of the level format (``{"position": [x, z], ...}``),
            checked like a level's: a bad one raises :class:`UserError` naming
            its JSON path, and nothing changes.  Default: a default spider at
            the origin.  It stands on whatever is under it (on an obstacle's top
            if its position is inside one) and walks to its ``target``, then
            the level's waypoints, as a level's spider does.
        entity : int, optional
            An entity of the simulation's world (yours): the spider's ``Body``
            and ``Mover`` go on it, beside your own components.  Default: a new
            entity of Arakne's.
        """
        from arakne.game.crowd_edit import append
        from arakne.game.level import parse_spider
        from arakne.systems.navigate import ensure_nav_arrays
        from arakne.systems.waypoints import append_routes, empty_route, set_route

        self._check_open("spawn")
        spec = parse_spider({} if spider is None else spider, float(self.terrain.size), "spawn")
        if self.crowd.n_spiders >= MAX_SPIDERS:
            raise UserError("spawn", None, f"the simulation holds the most spiders it may ({MAX_SPIDERS})")
        if entity is not None:
            self._check_entity(entity)
        sid = self._next_id
        xz = np.array([spec.position], dtype=np.float64)
        yaw = math.radians(spec.heading)
        ground = spawn_ground(self.terrain, self.obstacles, [spec], xz, [yaw])
        state = SpiderState(pos=np.array([xz[0, 0], ground[0] + spec.body.default_height, xz[0, 1]]),
                            yaw=yaw, target=xz[0].copy(), has_target=False)
        new = build_crowd([spec], [state], ids=[sid])
        self._settle(bodies=True, crowd=new)  # on its own: nobody else's state is touched
        c = self.crowd
        ensure_nav_arrays(c)
        ensure_nav_arrays(new, corners=c.path.shape[1])
        route = empty_route(1, self.route.shared)
        route.patrol[:] = bool(self.level.patrol)
        points, loop_from, shared = self._route_of(spec)
        set_route(route, new, 0, points, loop_from, shared=shared)
        with self.world():
            append(c, new)
            append_routes(self.route, route)
            self.specs.append(spec)
            self.store.reindex()
            self._arrived = np.concatenate([self._arrived, [False]])
            self._arrived_target = np.concatenate([self._arrived_target, [[np.nan, np.nan]]])
            row = c.n_spiders - 1
            guests = ()
            if entity is not None:
                c.spider_entity[row] = int(entity)
                self._guests[sid] = int(entity)
                guests = (int(entity),)
            bind_entities(c, self.owner, self.store, spiders=[row], guests=guests)
            self._resized(None, 1)
        self._next_id += 1
        return sid

    def despawn(self, sid) -> None:
        """Take spider ``sid`` out now (between steps); its id is never given again.

        Its leg entities go; its body entity goes too if Arakne made it, or,
        for a spider spawned on your entity, only the ``Body`` and ``Mover``
        come off it (the entity and your components stay).
        """
        from arakne.game.crowd_edit import keep
        from arakne.systems.waypoints import keep_routes

        self._check_open("despawn")
        row = self.row_of(check.check_spider(self, sid, "despawn"))
        sid = int(sid)
        c = self.crowd
        mask = np.ones(c.n_spiders, bool)
        mask[row] = False
        legs = c.leg_entity[int(c.leg_start[row]): int(c.leg_start[row] + c.leg_count[row])].copy()
        ent = int(c.spider_entity[row])
        with self.world():
            delete_owned(legs, self.owner)
            guest = self._guests.pop(sid, None)
            if guest is not None:
                if esper.entity_exists(guest):
                    for kind in (Body, Mover):
                        if esper.has_component(guest, kind):
                            esper.remove_component(guest, kind)
            else:
                delete_owned([ent], self.owner)
            keep(c, mask)
            keep_routes(self.route, mask)
            del self.specs[row]
            self.store.reindex()
            self._arrived = self._arrived[mask]
            self._arrived_target = self._arrived_target[mask]
            self._resized(mask, 0)

    def set_obstacles(self, obstacles) -> None:
        """Replace every obstacle now with ``obstacles`` (a list of level obstacle objects).

        Checked like a level's (a bad one raises :class:`UserError` naming
        ``obstacles[i]...`` and nothing changes).  An obstacle that keeps its
        place in the list (same shape, same index among its shape) and moves
        carries the planted feet standing on it: a lift, a moving platform,
        calling this every frame.  The walkable maps are rebuilt over frames.
        """
        from arakne.game.level import parse_obstacles
        from arakne.systems.ground_data import changed

        self._check_open("set_obstacles")
        specs = parse_obstacles(obstacles, float(self.terrain.size), "set_obstacles")
        new = obstacles_from_specs(specs)
        old = self.obstacles
        carry_feet(self.crowd, old, new)
        for name in ("boxes", "ramps", "spheres", "cylinders"):
            setattr(old, name, getattr(new, name))
        changed(old)  # the same component, its version bumped: every cache on it rebuilds

    def set_heights(self, grid) -> None:
        """Replace the terrain's heightfield now (a crater, a dug hole); the square keeps its size.

        ``grid`` is a 2-D array (or list of rows), row = z, column = x,
        spanning the terrain square, 2..1024 a side, all finite (else
        :class:`UserError`, nothing changes).  Planted feet on the terrain
        stay on it (they follow the new surface); the bodies follow over the
        next frames; the walkable maps are rebuilt over frames.
        """
        from arakne.game.level.heights import check_grid

        self._check_open("set_heights")
        replace_heights(self.crowd, self.terrain, check_grid(grid, "set_heights", "heights"))

    def _check_open(self, what: str) -> None:
        check.check_open(self, what)

    def _check_entity(self, entity) -> None:
        if isinstance(entity, (bool, np.bool_)) or not isinstance(entity, (int, np.integer)):
            raise UserError("spawn", "entity", "an entity is an int (from esper.create_entity)", got=entity)
        with self.world():
            if not esper.entity_exists(int(entity)):
                raise UserError("spawn", "entity", f"no such entity in the world {self.context!r}", got=entity)
            if esper.has_component(int(entity), Body) or esper.has_component(int(entity), Mover):
                raise UserError("spawn", "entity", "this entity already carries a spider's Body", got=entity)

    def _resized(self, keep, added: int) -> None:
        """Tell the systems with per-spider caches that rows went (``keep`` False) or came (``added``)."""
        for _name, proc in self.pipeline.items():
            hook = getattr(proc, "crowd_resized", None)
            if hook is not None:
                hook(self.crowd, keep, added)

    def _frame_start(self) -> None:
        c = self.crowd
        self._before = (c.stepping.copy(), c.blocked.copy(), c.unreachable.copy())

    def _frame_end(self) -> None:
        before, self._before = getattr(self, "_before", None), None
        if before is not None:
            dispatch(self, step_events(self, before))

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
            for guest in self._guests.values():  # your entities keep everything but our body
                if esper.entity_exists(guest):
                    for kind in (Body, Mover):
                        if esper.has_component(guest, kind):
                            esper.remove_component(guest, kind)
        finally:
            esper.switch_world(previous)

    def __enter__(self) -> "Simulation":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
