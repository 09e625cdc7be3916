"""Stages ``body`` (walkers) and ``climb_body`` (climbers): turn the body to the ground, keep its height, dodge.

``body`` covers the walkers only (:attr:`systems.modes.Modes.walkers`);
``climb_body`` places the climbers on their faces (:func:`systems.climb.place`).
For a walker, first the frame: the body's up turns toward the normal of the plane through
its planted feet (blended with +y by ``tilt``), smoothed and capped so it
never turns more than ``frames.MAX_TURN`` a frame; forward keeps the heading.
Then the report's avoidance, measured along up: try ``default_height`` over
the mean foot; if the body box collides there, search lower, then higher, in
``BODY.avoid_step`` increments for free space; if there is none, put the body back
to its last valid pose and flag it ``blocked`` (which stops the mover); the
targets of a blocked spider are then cast again from that pose (they were
cast, before this stage, from the pose it refused).
The body only moves vertically here (its x, z are the mover's), by as much as
it takes to change its height along up by the wanted amount.
"""

from __future__ import annotations

import esper
import numpy as np

from arakne.systems import climb
from arakne.systems.body_box import body_boxes, fill_pieces
from arakne.systems.common import DEFAULT_DT, the_crowd, the_ground
from arakne.systems.ground_service import ground
from arakne.systems.frames import (
    MAX_TURN,
    forward_on,
    level_directions,
    line_normals,
    orient,
    plane_normals,
)
from arakne.systems.arrive import wrap_angle
from arakne.systems.foot_targets import recast_refused
from arakne.systems.ledges import over_drop
from arakne.systems.modes import legs_of, modes_of
from arakne.systems.params import BODY, LEDGES
from arakne.systems.walker_pose import place_pose

_T = np.linspace(-1.0, 1.0, 5)
ASIDE_SAMPLES = np.concatenate([np.column_stack([np.full(5, side), np.zeros(5), _T]) for side in (-1.0, 1.0)]
                               + [np.column_stack([_T, np.zeros(5), np.full(5, side)]) for side in (-1.0, 1.0)])
"""Unit points round a body box at mid-height: how near its sides are to a solid."""


def mean_feet(crowd) -> np.ndarray:
    """(s, 3) mean handle of each spider's legs (rows are contiguous per spider)."""
    return np.add.reduceat(crowd.handle, crowd.leg_start) / crowd.leg_count[:, None]


def mean_feet_height(crowd) -> np.ndarray:
    """(s,) mean handle height of each spider's legs."""
    return mean_feet(crowd)[:, 1]


def orient_bodies(crowd, dt: float | None, rows: np.ndarray | None = None) -> None:
    """Turn the up of each body ``rows`` (default every one) toward the plane of its planted feet, then set forward.

    ``dt`` None snaps (no smoothing, no cap: used when settling a new spider).
    With fewer than 3 usable planted feet the plane is only known up to a turn
    about the feet's line: the one nearest the ground's normal under them is
    taken; with fewer than 2 the current up is kept.  ``tilt`` 0 keeps +y
    exactly.
    """
    rows = np.arange(crowd.n_spiders) if rows is None else np.asarray(rows)
    if rows.size == 0:
        return
    legs, start, count = legs_of(crowd, rows)
    _orient_rows(crowd, rows, legs, start, count, dt)


def _orient_rows(crowd, rows, legs, start, count, dt) -> None:
    handle, planted, up = crowd.handle[legs], ~crowd.stepping[legs], crowd.up[rows]
    tilt = crowd.tilt[rows]
    normal, ok = plane_normals(handle, planted, start, count, up)
    if not ok[tilt > 0.0].all():  # two feet (or a line): the plane through them nearest the ground's
        line, ok2 = line_normals(handle, planted, start, count, crowd.ground_normal[legs], up)
        normal = np.where(ok[:, None], normal, line)
        ok = ok | ok2
    fraction = None if dt is None else 1.0 - np.exp(-max(dt, 0.0) / BODY.up_time)
    crowd.up[rows], crowd.forward[rows] = orient(normal, ok, tilt, up, crowd.yaw[rows], crowd.forward[rows],
                                                 fraction)


def bodies_collide(pos, yaw, rows: np.ndarray, heights: np.ndarray, pieces, terrain,
                   obstacles) -> np.ndarray:
    """(m, j) which bodies ``rows`` of ``pos``, ``yaw`` collide with their centre at y = ``heights`` (m, j)."""
    offsets, half, _ = pieces
    m, j = heights.shape
    p = offsets.shape[1]
    centres = np.repeat(pos[rows], j, axis=0)
    centres[:, 1] = heights.ravel()
    c = centres[:, None, :] + np.repeat(offsets[rows], j, axis=0)
    h = np.repeat(half[rows], j, axis=0)
    yaw = np.repeat(np.repeat(yaw[rows], j), p)
    hits = ground(terrain, obstacles).boxes_collide(c.reshape(-1, 3), yaw, h.reshape(-1, 3))
    return hits.reshape(m, j, p).any(axis=2)


def search_heights(candidate: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                   step=BODY.avoid_step) -> tuple[np.ndarray, np.ndarray]:
    """Heights to try, in the report's order: down from the candidate, then up.

    Parameters
    ----------
    candidate, lower, upper : (m,) float64
    step : float or (m,) float64
        Search increment of each row.

    Returns
    -------
    heights : (m, j) float64
        Column 0 is the candidate, then ``candidate - step*k`` while >= lower,
        then ``candidate + step*k`` while <= upper; j <= 1 + 2 * BODY.max_search
        (a spider whose span needs more takes a longer step).
    valid : (m, j) bool
        Which entries are inside the bounds.
    """
    span = np.maximum(np.maximum(candidate - lower, upper - candidate), 0.0)
    steps = np.maximum(step, span / BODY.max_search)[:, None]  # each spider's own, coarser for huge legs
    k = np.arange(1, int(np.floor(np.max(span / steps[:, 0], initial=0.0) + 1e-9)) + 1)
    down = candidate[:, None] - steps * k[None, :]
    up = candidate[:, None] + steps * k[None, :]
    heights = np.concatenate([candidate[:, None], down, up], axis=1)
    valid = np.concatenate([np.ones((len(candidate), 1), bool),
                            down >= lower[:, None] - 1e-9, up <= upper[:, None] + 1e-9], axis=1)
    return heights, valid


def lowest_height(thickness, default_height):
    """How low (m, along up over the mean foot) a body may duck: its half thickness and a margin."""
    return np.minimum(np.asarray(thickness) * 0.5 + BODY.min_clearance, default_height)


def place_walkers(crowd, terrain, obstacles, dt: float | None = None) -> None:
    """Orient each walker's body, set its height along up; restore and flag the ones that cannot move.

    Rows: the walkers (:attr:`systems.modes.Modes.walkers`).  Heights (along
    up over the mean foot) are searched as in the report and realised as body
    y values: ``y = base + h / up_y`` keeps x, z.  The targets of a walker
    whose move is refused are cast again from its restored pose
    (:func:`systems.foot_targets.recast_refused`): this stage's verdict is
    final for the frame.

    The frame, the ground height and the first box test of every walker are
    one compiled call (:func:`systems.walker_pose.place_pose`), which also
    places the walkers that are free where they want to be; only a walker
    whose box touches a solid or that stands over a drop goes on here.

    ``base``, the y of height 0 under a walker (what its body keeps
    default_height over, along up): ``height_from: "all"``: the plane along
    up through the mean of every foot, at the body's x, z (the report).
    ``"planted"``: the same through the mean of the planted feet (every foot
    when none is planted), passed through a critically damped filter
    (``BODY.ground_time``) fed with the ground's own rate (capped at
    ``BODY.ground_lead_rate * move_speed``), and kept within
    ``BODY.ground_max_lag`` of the unfiltered value.  On flat ground the
    planted feet stay at one height: the body does not bob.  The filter state
    is ``crowd.ground_set``, ``ground_ref``, ``ground_vel``, ``crowd.ground_raw``
    the unfiltered value; ``dt`` None snaps it (a new spider).
    """
    rows = modes_of(crowd).walkers
    m = rows.size
    if m == 0:
        return
    fraction = None if dt is None else 1.0 - np.exp(-max(dt, 0.0) / BODY.up_time)
    feet, uy, candidate, lower, upper, hits, drop, saved, saved_set = place_pose(
        crowd, rows, ground(terrain, obstacles), fraction, dt, ground_time=BODY.ground_time,
        lead_rate=BODY.ground_lead_rate, max_lag=BODY.ground_max_lag, min_up_y=BODY.min_up_y,
        min_clearance=BODY.min_clearance, drop_slack=LEDGES.drop_slack, max_angle=MAX_TURN)
    if not (hits.any() or drop.any()):  # every walker placed where it wanted to be
        return
    up, fwd, yaw, size = crowd.up[rows], crowd.forward[rows], crowd.yaw[rows], crowd.size[rows]
    pos = crowd.pos[rows]  # x, z as the mover left them (y is searched)
    # only the bodies the whole box touches are tested in pieces
    boxes = body_boxes(up, fwd, yaw, size, BODY.slices, rows=())
    fill_pieces(boxes, up, fwd, yaw, size, np.flatnonzero(hits), BODY.slices)
    pieces = (boxes[0], boxes[1], boxes[3])  # set for the bodies the whole box touches only: all that are tested
    near = np.flatnonzero(hits & pieces[2])
    if near.size:
        hits[near] = bodies_collide(pos, yaw, near, candidate[near, None], pieces, terrain, obstacles)[:, 0]
    height = candidate.copy()
    free = ~hits
    hit_rows = np.flatnonzero(hits)
    if hit_rows.size:
        heights, valid = search_heights(candidate[hit_rows], lower[hit_rows], upper[hit_rows],
                                        BODY.avoid_step / uy[hit_rows])
        hit_grid = bodies_collide(pos, yaw, hit_rows, heights, pieces, terrain, obstacles)
        ok = valid & ~hit_grid
        found = ok.any(axis=1)
        first = np.argmax(ok, axis=1)
        height[hit_rows] = np.where(found, heights[np.arange(len(hit_rows)), first], candidate[hit_rows])
        free[hit_rows] = found
    crowd.pos[rows[free], 1] = height[free]
    collided = ~free
    # a walker whose centre would go out over a drop deeper than a step stops at the edge
    feet_y = np.zeros(crowd.n_spiders)
    feet_y[rows] = feet[:, 1]
    drop = np.flatnonzero(drop)
    if drop.size:  # unless it was over the drop already (then it may walk off it)
        free[drop[~over_drop(crowd, feet_y, terrain, obstacles, crowd.last_pos, rows[drop])]] = False
    blocked = ~free
    turning = np.abs(wrap_angle(crowd.yaw[rows] - crowd.last_yaw[rows])) > BODY.aside_min_turn  # before the restore
    b, f = rows[blocked], rows[free]
    if b.size:
        crowd.pos[b] = crowd.last_pos[b]
        crowd.ground_ref[b], crowd.ground_vel[b], crowd.ground_raw[b] = saved[blocked].T
        crowd.ground_set[b] = saved_set[blocked]  # the filter as before the pose refused
        crowd.yaw[b] = crowd.last_yaw[b]
        crowd.up[b] = crowd.last_up[b]
        crowd.forward[b] = forward_on(crowd.up[b], crowd.yaw[b], crowd.forward[b])
        crowd.speed[b] = 0.0
    crowd.last_pos[f] = crowd.pos[f]
    crowd.last_yaw[f] = crowd.yaw[f]
    crowd.last_up[f] = crowd.up[f]
    crowd.blocked[rows] = blocked
    crowd.blocked_frames[rows] += blocked
    # a body stuck at a solid while it turns (not at an edge, nor walking straight into a wall: there it
    # stays) steps away from it
    stuck = collided & turning & (crowd.blocked_frames[rows] >= BODY.aside_after)
    step_aside(crowd, rows[stuck], dt, terrain, obstacles)
    if b.size:  # their targets were cast from the pose just refused: cast from the restored one
        recast_refused(crowd, b, terrain, obstacles)


def place_climbers(crowd, terrain, obstacles, dt: float | None = None) -> None:
    """Orient the climbers' bodies on their faces and set their height (:func:`systems.climb.place`).

    Rows: the climbers (:attr:`systems.modes.Modes.climbers`); their ground
    filter (``height_from``) starts afresh when they walk again.
    """
    rows = modes_of(crowd).climbers
    if rows.size == 0:
        return
    crowd.ground_set[rows] = False
    climb.place(crowd, rows, terrain, obstacles, dt)
    crowd.blocked_frames[rows] += crowd.blocked[rows]


def place_bodies(crowd, terrain, obstacles, dt: float | None = None) -> None:
    """Both modes' body placement, walkers then climbers (what settling a fresh crowd uses)."""
    if crowd.n_spiders == 0:
        return
    place_walkers(crowd, terrain, obstacles, dt)
    place_climbers(crowd, terrain, obstacles, dt)


def step_aside(crowd, rows: np.ndarray, dt: float, terrain, obstacles) -> None:
    """Move the bodies ``rows``, stuck against a solid, one step away from it (``crowd.pos``, in place).

    A body beside a wall cannot turn in place (a corner would swing into the
    wall), and with a heading far off its speed is nil: refused every frame,
    it would stay there.  (The caller passes only bodies refused while
    turning: one walking straight into a wall stays blocked there.)  Each stuck body tries ``BODY.aside_directions`` level
    steps of ``move_speed * dt`` with its heading kept, and takes the one
    whose sides are furthest from every solid (the least distance of points
    round the box at mid-height), if further than where it stands and the
    box is then clear.
    """
    if rows.size == 0:
        return
    k = BODY.aside_directions
    dirs = np.concatenate([level_directions(k), np.zeros((1, 3))])  # the last: stay
    m = len(rows)
    step = crowd.move_speed[rows] * dt
    centers = (crowd.pos[rows][:, None, :] + step[:, None, None] * dirs[None]).reshape(-1, 3)
    up, fwd = np.repeat(crowd.up[rows], k + 1, axis=0), np.repeat(crowd.forward[rows], k + 1, axis=0)
    half = np.repeat(0.5 * crowd.size[rows], k + 1, axis=0)
    g = ground(terrain, obstacles)
    room, _ = g.least_distance(centers, up, fwd, half, ASIDE_SAMPLES)
    room = room.reshape(m, k + 1)
    clear = g.box_depth(centers, up, fwd, half).reshape(m, k + 1) <= 0.0
    score = np.where(clear, room, -np.inf)
    best = np.argmax(score[:, :k], axis=1)
    go = score[np.arange(m), best] > room[:, k] + 1e-9
    moved = rows[go]
    crowd.pos[moved] = centers.reshape(m, k + 1, 3)[np.flatnonzero(go), best[go]]
    crowd.last_pos[moved] = crowd.pos[moved]


class BodyProcessor(esper.Processor):
    """Places the walkers' bodies (rows: :attr:`systems.modes.Modes.walkers`); see :func:`place_walkers`."""
    name = "body"
    writes = ("pos", "yaw", "handle", "target_pos")
    """The Crowd arrays of ``health.WATCHED`` this stage may change (checked after it)."""

    def process(self, dt: float = DEFAULT_DT) -> None:
        crowd = the_crowd()
        if crowd is None:
            return
        terrain, obstacles = the_ground()
        place_walkers(crowd, terrain, obstacles, dt)


class ClimbBodyProcessor(esper.Processor):
    """Places the climbers' bodies (rows: :attr:`systems.modes.Modes.climbers`); see :func:`place_climbers`."""
    name = "climb_body"
    writes = ("pos", "yaw")
    """The Crowd arrays of ``health.WATCHED`` this stage may change (checked after it)."""
    idle = False
    """True after a frame in which there was no climber to move (the world skips its check)."""

    def process(self, dt: float = DEFAULT_DT) -> None:
        crowd = the_crowd()
        self.idle = crowd is None or modes_of(crowd).climbers.size == 0
        if self.idle:
            return
        terrain, obstacles = the_ground()
        place_climbers(crowd, terrain, obstacles, dt)
