"""Batched storage behind the spider and leg components.

All legs of all spiders live in one set of arrays (rows grouped by spider,
pair-major front to back), so every stage runs one kernel call per frame.
The per-entity components (:class:`~components.Body`, :class:`~components.Leg`,
...) are views into these arrays.  Rebuilt whole when a spider's leg count
changes; the views are then re-bound.  The waypoint routes are a separate
component, :class:`~components.Route`, on the same entity.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(slots=True)
class Crowd:
    """Arrays for S spiders and L legs (K = most bones of any leg).

    Spider arrays (first axis S)
    ----------------------------
    pos (S,3), yaw (S,), last_pos (S,3), last_yaw (S,): pose and last valid pose.
    up (S,3), forward (S,3): the body frame, unit and orthogonal (left = up x
        forward); yaw is the heading of forward about +y.  last_up (S,3): the
        up of the last valid pose.
    tilt (S,): 0..1, how far up follows the plane of the planted feet.
    height_all (S,) bool: the body keeps its height over the mean of every foot
        (``body.height_from: "all"``) instead of over its planted feet.
    ground_set (S,) bool: whether the three below hold a value (else the body
        stage snaps them).  ground_ref, ground_vel (S,): the filtered height (y)
        of the ground under the planted feet at the body, and its rate (m/s).
        ground_raw (S,): the same unfiltered, a frame ago.
    navigate, avoid, climb (S,) bool: the mover's switches (level keys).
    size (S,3) [width, thickness, length]; default_height (S,).
    blocked (S,) bool; blocked_frames (S,) int; steps (S,) int.
    target (S,2), has_target (S,) bool, waypoint (S,) int, speed (S,).
    move_speed, slow_distance, stop_distance, turn_speed (S,) (turn in rad/s).
    facing (S,): radians between the body's forward and the way it travels
        (``mover.facing``; pi/2 walks to its left, a crab).
    leg_start (S,), leg_count (S,) int: legs of spider s are rows
        leg_start[s] : leg_start[s] + leg_count[s].
    spider_entity (S,) int: esper entity of each spider.
    ids (S,) int: the stable id of each spider (``Simulation.ids``; never reused).
    path (S,P,2), path_len (S,), path_next (S,) int: the planned corners [x, z];
        those still ahead of spider s are path[s, path_next[s]:path_len[s]]
        (none: it walks straight).  Sized by the navigate stage.
    corner (S,2), corner_final (S,) bool: the point steering heads for and
        whether it is the last one (arrive slows only there).
    unreachable (S,) bool: no way to the target; the path ends at the
        reachable point nearest to it.
    gait (S,) int: the gait in use, 0 walk, 1 gallop (``stepping.GAITS``); gait_want (S,) int: the
        gait asked for by the speed (it takes over once the feet allow, see systems/stepping.py).
    phase (S,): the rhythm's phase, 0..1 (a cycle = one step of every leg); each spider id starts at
        its own (``game.spawn.start_phases``).
    duty, stance, step_rate (S,): this frame's duty factor (1), stance length (m, relative to the
        body) and step rate (Hz) of the rhythm; 0 for climbers (they step without a rhythm).
        swing_rate (S,): the swing's progress per second (1/s), swing_extra (S,): how far the
        target moves during a swing (m); 0 without a rhythm.
    duty_slow, duty_fall, stride_speed, max_stride, gallop_speed, walk_speed (S,), wave (S,) bool,
        rhythm (S,) bool: the ``gait`` keys of the level (docs/levels.md).
    distance_walked (S,): metres walked in xz up to walk_from (S,2), the
        position it was last counted at.

    Leg arrays (first axis L)
    -------------------------
    spider (L,), index (L,) int; opp, front, back (L,) int, row of the opposite
        leg, the leg in front and behind on the same side (-1 when none).
    root_local, rest_local, pole_local (L,3): body-frame offsets (x left,
        y up, z forward) of the root, the rest foot target and the pole.
    joints (L,K+1,3), lengths (L,K), nbones (L,) int (bones past nbones are 0).
    handle, target_pos, pole (L,3): world IK target, grounded step target, pole.
    stepping (L,) bool; step_from (L,3); step_t (L,) progress 0..1.
    ground_normal (L,3): unit surface normal under each planted foot (from the
        grounding rays; +y until first grounded).
    reach (L,): chain length (sum of the bones), derived once at build.
    step_gap, step_height, leg_speed, max_step_height, tolerance (L,);
        iterations (L,) int.
    leg_entity (L,) int: esper entity of each leg.
    """

    # spiders
    pos: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    yaw: np.ndarray = field(default_factory=lambda: np.zeros(0))
    last_pos: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    last_yaw: np.ndarray = field(default_factory=lambda: np.zeros(0))
    up: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    forward: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    last_up: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    tilt: np.ndarray = field(default_factory=lambda: np.zeros(0))
    height_all: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    ground_set: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    ground_ref: np.ndarray = field(default_factory=lambda: np.zeros(0))
    ground_vel: np.ndarray = field(default_factory=lambda: np.zeros(0))
    ground_raw: np.ndarray = field(default_factory=lambda: np.zeros(0))
    navigate: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    avoid: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    climb: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    size: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    default_height: np.ndarray = field(default_factory=lambda: np.zeros(0))
    blocked: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    blocked_frames: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    steps: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    target: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    has_target: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    waypoint: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    speed: np.ndarray = field(default_factory=lambda: np.zeros(0))
    move_speed: np.ndarray = field(default_factory=lambda: np.zeros(0))
    slow_distance: np.ndarray = field(default_factory=lambda: np.zeros(0))
    stop_distance: np.ndarray = field(default_factory=lambda: np.zeros(0))
    turn_speed: np.ndarray = field(default_factory=lambda: np.zeros(0))
    facing: np.ndarray = field(default_factory=lambda: np.zeros(0))
    leg_start: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    leg_count: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    spider_entity: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    ids: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    path: np.ndarray = field(default_factory=lambda: np.zeros((0, 8, 2)))
    path_len: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    path_next: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    corner: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    corner_final: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    unreachable: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    distance_walked: np.ndarray = field(default_factory=lambda: np.zeros(0))
    walk_from: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    gait: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    gait_want: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    phase: np.ndarray = field(default_factory=lambda: np.zeros(0))
    duty: np.ndarray = field(default_factory=lambda: np.zeros(0))
    stance: np.ndarray = field(default_factory=lambda: np.zeros(0))
    step_rate: np.ndarray = field(default_factory=lambda: np.zeros(0))
    swing_rate: np.ndarray = field(default_factory=lambda: np.zeros(0))
    swing_extra: np.ndarray = field(default_factory=lambda: np.zeros(0))
    duty_slow: np.ndarray = field(default_factory=lambda: np.zeros(0))
    duty_fall: np.ndarray = field(default_factory=lambda: np.zeros(0))
    stride_speed: np.ndarray = field(default_factory=lambda: np.zeros(0))
    max_stride: np.ndarray = field(default_factory=lambda: np.zeros(0))
    gallop_speed: np.ndarray = field(default_factory=lambda: np.zeros(0))
    walk_speed: np.ndarray = field(default_factory=lambda: np.zeros(0))
    wave: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    rhythm: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    # legs
    spider: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    index: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    opp: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    front: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    back: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    root_local: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    rest_local: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    pole_local: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    joints: np.ndarray = field(default_factory=lambda: np.zeros((0, 1, 3)))
    lengths: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    nbones: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    handle: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    target_pos: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    pole: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    stepping: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    step_from: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    step_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    ground_normal: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    reach: np.ndarray = field(default_factory=lambda: np.zeros(0))
    step_gap: np.ndarray = field(default_factory=lambda: np.zeros(0))
    step_height: np.ndarray = field(default_factory=lambda: np.zeros(0))
    leg_speed: np.ndarray = field(default_factory=lambda: np.zeros(0))
    max_step_height: np.ndarray = field(default_factory=lambda: np.zeros(0))
    tolerance: np.ndarray = field(default_factory=lambda: np.zeros(0))
    iterations: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    leg_entity: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))

    @property
    def n_spiders(self) -> int:
        return len(self.pos)

    @property
    def n_legs(self) -> int:
        return len(self.spider)


@dataclass(slots=True, eq=False)
class CrowdStore:
    """Where the components find their rows: the current Crowd and the row of each spider id.

    crowd : the Crowd (replaced whole by a leg rebuild, edited in place by a
        spawn or a despawn).
    rows : (I,) int64, the Crowd row of spider id i, -1 once it is gone.
    """

    crowd: Crowd = field(default_factory=Crowd)
    rows: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))

    def reindex(self) -> None:
        """Recompute ``rows`` from ``crowd.ids`` (after rows moved)."""
        ids = self.crowd.ids
        need = int(ids.max()) + 1 if len(ids) else 0
        if len(self.rows) < need:
            self.rows = np.concatenate([self.rows, np.full(need - len(self.rows), -1, np.int64)])
        self.rows[:] = -1
        self.rows[ids] = np.arange(len(ids))

    def row(self, sid: int) -> int:
        """The Crowd row of spider ``sid``; LookupError once it is gone."""
        r = int(self.rows[sid]) if 0 <= sid < len(self.rows) else -1
        if r < 0:
            raise LookupError(f"spider {sid} is not in the simulation (despawned)")
        return r

    def leg_row(self, sid: int, index: int) -> int:
        """The Crowd row of leg ``index`` of spider ``sid``."""
        s = self.row(sid)
        if not 0 <= index < int(self.crowd.leg_count[s]):
            raise LookupError(f"spider {sid} has no leg {index} (its legs were rebuilt)")
        return int(self.crowd.leg_start[s]) + index
