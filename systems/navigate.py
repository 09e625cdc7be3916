"""Stage ``navigate``: plan each spider's way to its target and hand steering the next corner.

Walkable maps (:mod:`systems.navgrid`) are built on demand, one per body
shape.  When the terrain is regenerated or the obstacles change, each map is
rebuilt over the next frames (at most ``navgrid.WORK_PER_FRAME`` work units a
frame, counted in ray casts and box tests, never timed, so runs stay
deterministic); spiders keep planning on the old map until the new one is
complete, then all plan again.  A spider given more or fewer legs plans on
the map of its old shape (the same body, other feet) while its own is built
over frames.  The first map of a body (the first frame) and a map of a
square of another size are built at once.  A spider plans again when its
target moves, when a map is swapped in, and when it has been ``blocked`` for
``NAVIGATE.replan_blocked`` frames (the cells in front of it are then marked blocked
first, so the new plan goes another way).  At most
``NAVIGATE.plans_per_frame`` searches run in one frame (lowest rows first, so runs stay
deterministic; a straight way over open ground needs no search and is not
counted); the others walk straight at their target meanwhile.

Writes per spider: ``path`` / ``path_len`` / ``path_next`` (corners ahead are
``path[s, path_next[s]:path_len[s]]``), ``corner`` and ``corner_final`` (what
``steering`` heads for, and whether arrive may slow there), ``unreachable``
and ``distance_walked``.  A spider with ``navigate`` off walks straight at its
target, as the report's agent does.
"""

from __future__ import annotations

import math

import esper
import numpy as np

from arakne.systems.common import DEFAULT_DT, the_crowd, the_ground
from arakne.systems.navgrid import WORK_PER_FRAME, NavGrid, NavGridBuild
from arakne.systems.pathplan import follow_paths, frame_and_follow, plan, straight_clear_many
from arakne.systems.tops import off_map, plan_from_top
from arakne.systems.params import NAVIGATE


def ensure_nav_arrays(crowd, corners: int = 8) -> None:
    """Size the Crowd's navigation arrays for its spiders (after a build or a rebuild)."""
    s = crowd.n_spiders
    if crowd.path.shape[0] == s and len(crowd.corner) == s:
        return
    crowd.path = np.zeros((s, corners, 2))
    crowd.path_len = np.zeros(s, np.int64)
    crowd.path_next = np.zeros(s, np.int64)
    crowd.corner = crowd.target.copy()
    crowd.corner_final = np.ones(s, bool)
    crowd.unreachable = np.zeros(s, bool)
    if len(crowd.distance_walked) != s:
        crowd.distance_walked = np.zeros(s)
        crowd.walk_from = crowd.pos[:, [0, 2]].copy()


def world_key(terrain, obstacles) -> tuple:
    """Changes whenever the ground a map was built from changes."""
    ob = b"".join(np.ascontiguousarray(a, dtype=np.float64).tobytes()
                  for a in (obstacles.boxes, obstacles.ramps, obstacles.spheres, obstacles.cylinders))
    return (terrain.version, id(terrain.heights), float(terrain.size), obstacles.version, hash(ob))


class WorldWatch:
    """Tells cheaply whether :func:`world_key` changed since the ground it last saw.

    It keeps the key, the obstacle arrays and their bytes: while the terrain's
    figures and the obstacles' version are those of the key and the arrays
    are the same float64 objects holding the same bytes (an empty one cannot
    change in place), the key is the same, and nothing is hashed.  Anything
    else (a replaced array, one of another type) is left to :func:`world_key`.
    """

    __slots__ = ("key", "figures", "arrays", "held")

    def __init__(self) -> None:
        self.key = None
        self.figures = None
        self.arrays = (None, None, None, None)
        self.held = None
        """The bytes of each watched obstacle array (None: empty), or None when the arrays are not all float64."""

    def changed(self, terrain, obstacles) -> bool:
        """Whether the world's key differs from the one of the last call (and remember the new one)."""
        b, r, s, c = arrays = obstacles.boxes, obstacles.ramps, obstacles.spheres, obstacles.cylinders
        figures = (terrain.version, id(terrain.heights), float(terrain.size), obstacles.version)
        held, kept = self.held, self.arrays
        if (held is not None and figures == self.figures and b is kept[0] and r is kept[1] and s is kept[2]
                and c is kept[3]
                and (held[0] is None or b.tobytes() == held[0]) and (held[1] is None or r.tobytes() == held[1])
                and (held[2] is None or s.tobytes() == held[2]) and (held[3] is None or c.tobytes() == held[3])):
            return False
        key = world_key(terrain, obstacles)
        new = key != self.key
        self.key, self.figures, self.arrays = key, figures, arrays
        if all(isinstance(a, np.ndarray) and a.dtype == np.float64 for a in arrays):
            self.held = tuple(a.tobytes() if a.size else None for a in arrays)
        else:
            self.held = None
        return new


def shape_key(crowd, s: int) -> tuple:
    """The body and leg figures a walkable map depends on."""
    return _key(shape_figures(crowd, np.array([s]))[0].tolist())


def shape_figures(crowd, rows=None) -> np.ndarray:
    """(s, 7) the figures of :func:`shape_key` per spider, as one array (rounded to 6 places).

    With ``rows`` (m,) only those spiders' figures, (m, 7).
    """
    start, count = crowd.leg_start, crowd.leg_count
    size, height = crowd.size, crowd.default_height
    if rows is None:
        legs = slice(None)
    else:
        start, count, size, height = start[rows], count[rows], size[rows], height[rows]
        legs = np.repeat(start - np.cumsum(count) + count, count) + np.arange(int(count.sum()))
        start = np.cumsum(count) - count
    rest = crowd.rest_local[legs]
    feet = np.maximum.reduceat(np.hypot(rest[:, 0], rest[:, 2]), start)
    return np.round(np.column_stack([size, height, np.maximum.reduceat(crowd.max_step_height[legs], start),
                                     np.maximum.reduceat(crowd.reach[legs], start), feet]), 6)


def _key(figures: list) -> tuple:
    return (tuple(figures[:3]), *figures[3:])


def feet_extent(crowd, s: int) -> np.ndarray:
    """(2,) half extents [side, ahead] of spider ``s``'s resting feet in its body frame."""
    legs = slice(int(crowd.leg_start[s]), int(crowd.leg_start[s] + crowd.leg_count[s]))
    return np.abs(crowd.rest_local[legs][:, [0, 2]]).max(axis=0, initial=0.0)


def stand_room(crowd, s: int) -> float:
    """Room (m) to the map's unwalkable edge that keeps the front feet off a wall it stops facing.

    The edge lies about half the width's diagonal (the map tests a square at
    45 degrees) from a wall, so that much of the feet's reach is already there.
    """
    legs = slice(int(crowd.leg_start[s]), int(crowd.leg_start[s] + crowd.leg_count[s]))
    facing = float(crowd.facing[s]) if len(crowd.facing) > s else 0.0
    if facing == 0.0:
        ahead = float(np.abs(crowd.rest_local[legs, 2]).max(initial=0.0))
    else:  # the feet on the side it travels toward (mover.facing): a crab's left ones
        rest = crowd.rest_local[legs]
        ahead = float(np.abs(rest[:, 0] * math.sin(facing) + rest[:, 2] * math.cos(facing)).max(initial=0.0))
    return max(ahead - math.sqrt(0.5) * float(crowd.size[s, 0]), 0.0) + NAVIGATE.stand_margin


class NavigateProcessor(esper.Processor):
    """Plans, caches and follows each spider's corners (see the module docstring)."""

    name = "navigate"
    writes = ()
    """The Crowd arrays of ``health.WATCHED`` this stage may change (checked after it)."""

    def __init__(self) -> None:
        self._shape_src = None
        self._shape_cache = None
        self.grids: dict[tuple, NavGrid] = {}
        self.builds: dict[tuple, NavGridBuild] = {}
        self._again: set[tuple] = set()
        """Maps whose ground changed again while they were being rebuilt: rebuilt once more when done."""
        self._ground = None
        """(terrain, obstacles) of the newest ground, for the rebuilds that start when one finishes."""
        self.build_work = 0
        """Work units the last frame spent rebuilding maps (<= WORK_PER_FRAME)."""
        self._world = WorldWatch()
        self._size: float | None = None
        self._crowd_id: int | None = None
        self._goal: np.ndarray = np.zeros((0, 2))
        self._planned: np.ndarray = np.zeros(0, bool)
        self._blocked_run: np.ndarray = np.zeros(0, np.int64)
        self._flags = np.empty((3, 0), bool)
        """Scratch for each frame's (s,) moved, stuck and want flags."""

    # -- caches ---------------------------------------------------------------
    def grid_for(self, crowd, s: int, terrain, obstacles, key: tuple | None = None) -> NavGrid:
        """The walkable map for spider ``s``'s shape (the old one while a rebuild is under way)."""
        key = shape_key(crowd, s) if key is None else key
        grid = self.grids.get(key)
        if grid is not None:
            return grid
        # the same body with other feet (legs added or removed): its map differs only in the
        # clearance costs, so it stands in while this shape's own map is built over frames
        like = next((g for k, g in self.grids.items() if k[:4] == key[:4]), None)
        if like is not None:
            if key not in self.builds:
                self.builds[key] = self._build(key, terrain, obstacles)
            return like
        build = self._build(key, terrain, obstacles)
        build.step(math.inf)
        grid = self.grids[key] = build.grid
        return grid

    @staticmethod
    def _build(key: tuple, terrain, obstacles) -> NavGridBuild:
        size, dh, step, reach, feet = key
        return NavGridBuild(terrain.heights, terrain.size, obstacles, np.asarray(size) * 0.5, dh, step,
                            reach, feet)

    def _world_changed(self, terrain, obstacles) -> None:
        """Start rebuilding every map; a map of another square is of no use meanwhile.

        A rebuild under way goes on (on the ground it started from) and is
        started again on the newest ground once it is done: ground that
        changes every frame (a moving platform) still gets fresh maps, one
        rebuild's time behind it, instead of restarting them for ever.
        """
        self._ground = (terrain, obstacles)
        if self._size != float(terrain.size):
            self.grids.clear()
            self.builds.clear()
            self._again.clear()
        self._size = float(terrain.size)
        for k in self.grids:
            if k in self.builds:
                self._again.add(k)
            else:
                self.builds[k] = self._build(k, terrain, obstacles)

    def _advance_builds(self) -> None:
        """Spend this frame's share of work on the rebuilds; swap finished maps in."""
        self.build_work = 0
        for key in list(self.builds):
            left = WORK_PER_FRAME - self.build_work
            if left <= 0:
                break
            build = self.builds[key]
            self.build_work += build.step(left)
            if build.done:
                self.grids[key] = build.grid
                del self.builds[key]
                self._planned[:] = False  # every spider plans again on the new map
                if key in self._again:  # the ground moved on meanwhile
                    self._again.discard(key)
                    self.builds[key] = self._build(key, *self._ground)

    @property
    def rebuilding(self) -> bool:
        """Whether a map rebuild is under way (the spiders plan on the old maps meanwhile)."""
        return bool(self.builds)

    def _reset(self, crowd) -> None:
        s = crowd.n_spiders
        self._crowd_id = id(crowd)
        self._goal = np.full((s, 2), np.nan)
        self._planned = np.zeros(s, bool)
        self._blocked_run = np.zeros(s, np.int64)

    def crowd_resized(self, crowd, keep, added: int) -> None:
        """Spiders came or went between frames: keep the others' caches, start the new ones afresh.

        ``keep`` (S_old,) bool: the rows that stayed (None: all); ``added``:
        rows appended at the end.
        """
        if self._crowd_id != id(crowd):
            return  # not planned yet: the first frame sizes the caches
        if keep is not None:
            if len(keep) != len(self._goal):
                self._crowd_id = None
                return
            self._goal, self._planned = self._goal[keep], self._planned[keep]
            self._blocked_run = self._blocked_run[keep]
        if added:
            self._goal = np.concatenate([self._goal, np.full((added, 2), np.nan)])
            self._planned = np.concatenate([self._planned, np.zeros(added, bool)])
            self._blocked_run = np.concatenate([self._blocked_run, np.zeros(added, np.int64)])

    # -- the stage ------------------------------------------------------------
    def process(self, dt: float = DEFAULT_DT) -> None:
        crowd = the_crowd()
        if crowd is None or crowd.n_spiders == 0:
            return
        terrain, obstacles = the_ground()
        ensure_nav_arrays(crowd)
        if self._crowd_id != id(crowd) or len(self._goal) != crowd.n_spiders:
            self._reset(crowd)
        if self._world.changed(terrain, obstacles):
            self._world_changed(terrain, obstacles)
        if self.builds:
            self._advance_builds()
        else:
            self.build_work = 0

        # the distance walked, the blocked frames, who wants a plan; no path for a spider that does not walk
        # by the map (a climbing spider goes straight over, not round); then, when nobody wants a plan, the
        # corners followed: one compiled call
        n = crowd.n_spiders
        flags = self._flags
        if flags.shape[1] != n:
            flags = self._flags = np.empty((3, n), bool)
        moved, stuck, want = flags
        if not (self._blocked_run.dtype == np.int64 and self._blocked_run.flags.c_contiguous):
            self._blocked_run = np.ascontiguousarray(self._blocked_run, np.int64)
        planning = frame_and_follow(crowd.pos, crowd.walk_from, crowd.distance_walked, crowd.blocked,
                                    self._blocked_run, crowd.navigate, crowd.climb, crowd.has_target, self._goal,
                                    crowd.target, self._planned, NAVIGATE.replan_blocked, crowd.path_len,
                                    crowd.unreachable, moved, stuck, want, crowd.path, crowd.path_next,
                                    NAVIGATE.corner_radius, crowd.corner, crowd.corner_final)
        if planning:
            late = np.zeros(n, bool)
            rows = np.flatnonzero(want)
            self._plan_rows(crowd, rows, moved[rows], stuck[rows] & ~moved[rows], late, terrain, obstacles)
            # a new target whose plan waits: walk straight at it meanwhile
            crowd.path_len[late] = 0
            crowd.unreachable[late] = False
            self._follow(crowd, crowd.pos[:, [0, 2]])

    def _plan_rows(self, crowd, rows, moved, stuck, late, terrain, obstacles) -> None:
        """Plan spiders ``rows`` (ascending): at most NAVIGATE.plans_per_frame searches, lowest rows first.

        Batched per body shape: which spiders stand on a top off the map and
        which have open ground straight to their target (no search) is found
        for all at once; only the searches run one by one.  A stuck spider's
        search marks cells blocked, so the later rows of its map are looked at
        again after it.  The rows whose search must wait get ``late`` (when
        their target moved).
        """
        figures, kinds = self._shapes(crowd)
        figures = figures[rows]
        _, first, group = np.unique(kinds[rows], return_index=True, return_inverse=True)
        group = group.reshape(-1)
        grids = {}
        for g in np.argsort(first, kind="stable"):  # maps looked up in row order, as one by one
            g = int(g)
            s0 = int(rows[first[g]])
            grids[g] = self.grid_for(crowd, s0, terrain, obstacles, _key(figures[first[g]].tolist()))
        xz = crowd.pos[rows][:, [0, 2]]
        top = np.zeros(rows.size, bool)
        straight = np.zeros(rows.size, bool)
        for g, grid in grids.items():
            mine = np.flatnonzero(group == g)
            top[mine] = self._on_tops(crowd, rows[mine], xz[mine], grid)
            self._straight(crowd, rows, xz, top, stuck, straight, mine, grid)
        searches = 0
        served = np.zeros(rows.size, bool)
        at = 0
        while searches < NAVIGATE.plans_per_frame:
            ahead = np.flatnonzero(~straight[at:])
            if ahead.size == 0:
                break
            j = at + int(ahead[0])
            s = int(rows[j])
            grid = grids[int(group[j])]
            searches += 1
            served[j] = True
            if top[j]:
                self._plan_top(crowd, s, grid, terrain, obstacles)
            else:
                self._plan_one(crowd, s, grid, obstacles, bool(stuck[j]))
                if stuck[j]:  # cells marked blocked: the later ways on this map are looked at again
                    later = np.flatnonzero(group == group[j])
                    self._straight(crowd, rows, xz, top, stuck, straight, later[later > j], grid)
            at = j + 1
        wait = ~straight & ~served
        late[rows[wait]] = moved[wait]
        s = rows[straight]
        if s.size:  # open ground: the plan is the target itself
            crowd.path[s, 0] = crowd.target[s]
            crowd.path_len[s] = 1
            crowd.path_next[s] = 0
            crowd.unreachable[s] = False
            self._goal[s] = crowd.target[s]
            self._planned[s] = True
            self._blocked_run[s] = 0

    def _shapes(self, crowd) -> tuple[np.ndarray, np.ndarray]:
        """(s, 7) :func:`shape_figures` of every spider and (s,) the kind of each (equal figures, equal kind).

        Worked out again only when the arrays they come from change (a rebuilt
        crowd, a pair of legs added, a body resized in the inspector): spiders
        waiting for their plan are looked at every frame.
        """
        src = (crowd.size, crowd.default_height, crowd.max_step_height, crowd.reach, crowd.rest_local,
               crowd.leg_start, crowd.leg_count)
        kept = self._shape_src
        if kept is None or not all(
                a.shape == b.shape and np.array_equal(a, b) for a, b in zip(kept, src)):
            figures = shape_figures(crowd)
            _, kinds = np.unique(figures, axis=0, return_inverse=True)
            self._shape_src = tuple(np.array(a, copy=True) for a in src)
            self._shape_cache = (figures, kinds.reshape(-1))
        return self._shape_cache

    @staticmethod
    def _straight(crowd, rows, xz, top, stuck, straight, sel, grid) -> None:
        """``straight[sel]``: not on a top, not stuck, and open ground straight to the target."""
        sel = sel[~top[sel] & ~stuck[sel]]
        straight[sel] = straight_clear_many(grid, xz[sel], crowd.target[rows[sel]])

    @staticmethod
    def _on_tops(crowd, rows, xz, grid: NavGrid) -> np.ndarray:
        """(m,) bool: whether spiders ``rows`` at ``xz`` (m, 2) stand on a top off the map (:func:`tops.off_map`), batched."""
        step = crowd.max_step_height[crowd.leg_start[rows]]
        feet_y = np.add.reduceat(crowd.handle[:, 1], crowd.leg_start)[rows] / crowd.leg_count[rows]
        cells = grid.cells_of(xz)
        walk = grid.walkable[cells[:, 0], cells[:, 1]]
        out = np.abs(grid.ground[cells[:, 0], cells[:, 1]] - feet_y) > step + NAVIGATE.step_slack
        for i in np.flatnonzero(~walk):  # off the walkable cells (rare): the nearest walkable one
            out[i] = off_map(grid, xz[i], float(feet_y[i]), float(step[i]))
        return out

    def _plan_one(self, crowd, s: int, grid: NavGrid, obstacles, stuck: bool) -> None:
        if stuck:
            self._mark_stuck(grid, crowd, s)
        corners, unreachable = plan(grid, crowd.pos[s, [0, 2]], crowd.target[s],
                                    float(crowd.stop_distance[s]), stand_room(crowd, s),
                                    feet=feet_extent(crowd, s), obstacles=obstacles)
        self._store(crowd, s, corners, unreachable)

    @staticmethod
    def _feet_y(crowd, s: int) -> float:
        legs = slice(int(crowd.leg_start[s]), int(crowd.leg_start[s] + crowd.leg_count[s]))
        return float(crowd.handle[legs, 1].mean())

    def _plan_top(self, crowd, s: int, grid: NavGrid, terrain, obstacles) -> None:
        """Plan from a top off the map: down where a step allows, else to its edge (unreachable)."""
        step = float(crowd.max_step_height[crowd.leg_start[s]])
        gap = math.sqrt(0.5) * float(crowd.size[s, 0]) + 2.0 * grid.cell
        margin = NAVIGATE.top_margin + 0.5 * float(crowd.size[s, 2])

        def on_map(from_xz):
            return plan(grid, from_xz, crowd.target[s], float(crowd.stop_distance[s]), stand_room(crowd, s),
                        feet=feet_extent(crowd, s), obstacles=obstacles)

        corners, unreachable = plan_from_top(grid, terrain, obstacles, crowd.pos[s, [0, 2]], crowd.target[s],
                                             self._feet_y(crowd, s), step, gap, margin, on_map,
                                             float(crowd.stop_distance[s]))
        self._store(crowd, s, corners, unreachable)

    def _store(self, crowd, s: int, corners: np.ndarray, unreachable: bool) -> None:
        k = len(corners)
        if k > crowd.path.shape[1]:
            grown = np.zeros((crowd.n_spiders, max(k, 2 * crowd.path.shape[1]), 2))
            grown[:, : crowd.path.shape[1]] = crowd.path
            crowd.path = grown
        crowd.path[s, :k] = corners
        crowd.path_len[s] = k
        crowd.path_next[s] = 0
        crowd.unreachable[s] = unreachable
        self._goal[s] = crowd.target[s]
        self._planned[s] = True
        self._blocked_run[s] = 0

    def _mark_stuck(self, grid: NavGrid, crowd, s: int) -> None:
        """Mark the cells just ahead of a spider that stays blocked as not walkable."""
        way, half = crowd.forward[s, [0, 2]], 0.5 * float(crowd.size[s, 2])
        if len(crowd.facing) > s and crowd.facing[s] != 0.0:  # it travels facing off its forward
            f = float(crowd.facing[s])
            way = np.array([way[0] * math.cos(f) + way[1] * math.sin(f), way[1] * math.cos(f) - way[0] * math.sin(f)])
            half = 0.5 * (abs(math.sin(f)) * float(crowd.size[s, 0]) + abs(math.cos(f)) * float(crowd.size[s, 2]))
        ahead = crowd.pos[s, [0, 2]] + way / max(float(np.hypot(*way)), 1e-9) * (half + 0.3)
        r = int(math.ceil(NAVIGATE.stuck_mark / grid.cell))
        cr, cc = grid.cell_of(ahead)
        rows, cols = np.mgrid[max(cr - r, 0): cr + r + 1, max(cc - r, 0): cc + r + 1]
        rows, cols = rows[rows < grid.n], cols[rows < grid.n]
        sel = cols < grid.n
        rows, cols = rows[sel], cols[sel]
        near = np.hypot(*(grid.centre(np.stack([rows, cols], 1)) - ahead).T) <= NAVIGATE.stuck_mark
        grid.weights[rows[near], cols[near]] = np.inf

    def _follow(self, crowd, xz) -> None:
        """Pass corners within NAVIGATE.corner_radius; set what steering heads for."""
        follow_paths(crowd.path, crowd.path_len, crowd.path_next, np.ascontiguousarray(xz), crowd.target,
                     NAVIGATE.corner_radius, crowd.corner, crowd.corner_final)


def path_ahead(crowd, s: int) -> np.ndarray:
    """(k, 2) the corners still ahead of spider ``s`` ([] when it walks straight)."""
    if len(getattr(crowd, "path_len", ())) <= s:
        return np.zeros((0, 2))
    return crowd.path[s, int(crowd.path_next[s]): int(crowd.path_len[s])]


def walked(crowd, s: int) -> float:
    """Metres spider ``s`` has walked in xz so far (counted up to its current position)."""
    if len(crowd.distance_walked) <= s:
        return 0.0
    return float(crowd.distance_walked[s] + np.hypot(*(crowd.pos[s, [0, 2]] - crowd.walk_from[s])))
