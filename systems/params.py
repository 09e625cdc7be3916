"""The tuning parameters of the stages: one frozen, typed, documented object per stage.

Every default is declared here once; the stage modules read the module-level
instances (``STEERING``, ``GROUNDING``, ...).  docs/algorithms.md lists them
all (name, default, unit, meaning).  A few are read by compiled kernels
(``GAIT``'s lag and step-speed rules): numba freezes those at compile time.

The shared numeric tolerances (how near is "on a surface", etc.) are not
here but in :mod:`systems.tolerances`; constants of the ground kernels
(solids, rays, the navigation grid) stay next to their kernels.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class SteeringParams:
    """Stages ``steering`` and ``climb_steering``."""

    ground_up_y: float = 0.9
    """A climber whose up_y is above this walks on level ground: it steers round others as walkers do (1)."""


@dataclass(frozen=True, slots=True)
class GroundingParams:
    """Stage ``grounding`` (walkers' foot targets, :mod:`systems.foot_targets`); ``lead_steps`` also climbers'."""

    lead_steps: float = 1.0
    """Targets lead by the body's velocity times this many step durations; climbers' too (steps)."""
    max_lead_turn: float = 0.6
    """Largest lead of a turn, so a turn at once does not fling the targets (rad)."""
    foot_recast: float = 0.05
    """A planted foot on a surface is re-cast from this far over itself and moves at most this far (m)."""
    on_surface: float = 0.01
    """A planted foot this near a surface stands on it: only the small re-cast window (m)."""
    target_clear: float = 0.05
    """A target whose straight line from the root goes deeper than this into a solid is pulled in (m)."""
    pull_back: tuple[float, ...] = (0.75, 0.5)
    """Fractions of the root-to-target way tried, in order, for such a target (1)."""
    foot_room: float = 0.2
    """A foothold needs this much room over it: a solid there makes it one reached only through it (m)."""
    wall_margin: float = 0.12
    """A target cut off by a solid is put this far in front of it (m)."""


@dataclass(frozen=True, slots=True)
class LedgeParams:
    """Targets past a drop (:mod:`systems.ledges`), for the ``grounding`` and ``body`` stages and the spawn."""

    pull_in: tuple[float, ...] = (0.8, 0.6, 0.4, 0.2)
    """Fractions of the body-centre-to-target way tried, in order, for a target past a drop (1)."""
    settle_pull_in: tuple[float, ...] = (0.8, 0.6, 0.4, 0.2, 0.0)
    """The same at spawn, down to the body centre itself (on the top the spider was placed on) (1)."""
    last_pull_in: tuple[float, ...] = (0.1, 0.0)
    """Tried for a target past a drop whose last target the body has left out of reach (1)."""
    beside_top: float = 0.25
    """A foot higher than the body's centre less this share of its default_height is on a top beside it (1)."""
    drop_slack: float = 1e-3
    """A step down this much deeper than max_step_height still counts as a step (m)."""


@dataclass(frozen=True, slots=True)
class GaitParams:
    """Stage ``gait`` (:mod:`systems.gait`, :mod:`systems.stepping`), every leg."""

    surface_gap: float = 1e-3
    """A swinging foot found inside a solid is put this far outside its nearest surface (m)."""
    escape_directions: int = 16
    """Level directions a swinging foot inside a solid tries, to leave it (count)."""
    escape_step: float = 0.02
    """Spacing of the tries along each direction (m)."""
    escape_max: float = 0.6
    """The farthest a foot is moved sideways out of a solid (m)."""
    escape_refine: int = 5
    """Halvings of the last step, to put the foot on the surface (to escape_step / 32) (count)."""
    max_step_fraction: float = 0.5
    """Most of a step done in one frame: a step lasts at least two frames, so its lift is seen (1)."""
    lag_accel: float = 2.0
    """A foot lagging more than this many step gaps behind its target speeds up (step gaps)."""
    lag_extreme: float = 4.0
    """Past this many step gaps (or the leg's reach) the step is as fast as allowed (step gaps)."""
    overdue_reach: float = 0.75
    """A planted foot lagging more than this share of its reach (or lag_extreme gaps) is overdue:
    it holds its neighbours back until it has stepped (1)."""
    max_swing_time: float = 0.4
    """The slowest swing of the rhythm (a spider standing or nearly so still finishes its steps) (s)."""
    slow_swing: float = 2.0
    """Nor is a swing slower than this many swings of the first version's (step_gap / leg_speed): a
    spider turning on the spot steps briskly (1)."""
    min_stride: float = 0.2
    """The shortest stance of the rhythm, in step gaps (at a crawl) (step gaps)."""
    off_beat: float = 1.2
    """A planted foot lagging more than this many stances (and at least its step gap) steps off the beat,
    the rule of the gait without a rhythm: turning on the spot, rough ground (stances)."""
    late_share: float = 0.5
    """A leg may still start its swing this far into its swing window (a neighbour kept it waiting) (1)."""
    min_lag_share: float = 0.1
    """A leg whose turn it is steps only when its foot lags its target by this share of a stance (1)."""


@dataclass(frozen=True, slots=True)
class BodyParams:
    """Stage ``body`` (walkers); ``up_time`` also ``climb_body``'s."""

    avoid_step: float = 0.15
    """Vertical search increment of the avoidance, the Unity spider agent's (m)."""
    max_search: int = 64
    """Most heights tried each way (down, up); a longer span is searched in coarser steps, so huge
    legs cannot make a frame try ~10^5 heights a spider (count)."""
    min_clearance: float = 0.05
    """Lowest the body goes: its bottom this far over the mean foot height (m)."""
    up_time: float = 0.12
    """Time constant of the up's low-pass, so steps do not make it shiver; climbers' too (s)."""
    slices: tuple[int, int] = (2, 4)
    """Pieces (across, along) a tilted body box is tested as (count)."""
    aside_after: int = 10
    """Frames a walker's body is refused at a solid before it steps aside (frames)."""
    aside_min_turn: float = 1e-4
    """A refused move that turns the heading more than this is a turn the body may step aside for (rad)."""
    aside_directions: int = 8
    """Level directions a stuck body tries (count)."""
    min_up_y: float = 0.2
    """Heights along up are realised by vertical moves; up_y is taken as at least this (1)."""
    ground_time: float = 0.08
    """``height_from: "planted"``: time constant of the critically damped filter on the ground under
    the planted feet, so a foot landing on a step does not jolt the body (s)."""
    ground_lead_rate: float = 1.0
    """The filter is fed the ground's own rate (it does not lag on a slope), at most this times
    move_speed: a jump (a foot landing on a step) is smoothed, not followed (1)."""
    ground_max_lag: float = 0.03
    """The filtered ground is never further than this from the unfiltered one (m)."""


@dataclass(frozen=True, slots=True)
class ClimbParams:
    """Stages ``climb_steering``, ``climb_grounding``, ``climb_body`` and the climbers' part of ``gait``."""

    arrive_up_y: float = 0.5
    """A climber arrives only standing on a face this level (up_y above it) (1)."""
    ceiling_up_y: float = -0.3
    """Below this up_y a climber is upside down: it walks straight on to the rim (1)."""
    top_probe_y: float = 1e4
    """Height the ray that finds the surface at a target starts from (m)."""
    body_margin: float = 0.03
    """The body box is kept this far from every solid (m)."""
    body_spacing: float = 0.1
    """Grid spacing of the body-box samples tested against the solids (m)."""
    coarse_spacing: float = 0.35
    """Grid spacing of the first, coarse body-box test (m)."""
    swing_margin: float = 0.02
    """A stepping foot is kept this far out of every solid (m)."""
    guard_rounds: int = 4
    """Most push-outs a frame for a body that touches a solid (count)."""
    stretch: float = 0.9
    """A planted foot further than this share of its reach from the root steps (1)."""
    height_rate: float = 0.5
    """The body's height along up comes back to default_height at most this times move_speed (1)."""
    reach_slack: float = 0.005
    """The body waits rather than pull a planted foot nearer than this to its reach (m)."""
    roll_reach: float = 2.0
    """A body whose down ray (along -up) meets nothing within this times default_height is off a rim (1)."""


@dataclass(frozen=True, slots=True)
class IKParams:
    """Stage ``ik``, every leg."""

    extra_rounds: int = 8
    """At most this many further rounds of ``iterations`` for a chain that still misses (count)."""
    clearance: float = 0.01
    """A chain whose bones go deeper than this into a solid looks for another pose (m)."""
    fold_open: float = 0.25
    """A two-bone chain that cannot reach a foot inside its fold opens this share of its shorter bone (1)."""
    surface_lift: float = 1e-3
    """Bones are tested this much higher, so a foot on the surface is not a contact (m)."""
    ring: int = 12
    """The knee's plane is also swept round the root-foot line in this many steps (count)."""
    warm_start: bool = False
    """A leg that barely moved since last frame starts from last frame's pose, not the straight pole
    pose (``tolerances.WARM_*`` say how little). Off: it saves one iteration of a planted leg, but the
    iterations are a tenth of the solve, and the poses drift from the history-free ones (switch)."""


@dataclass(frozen=True, slots=True)
class NavigateParams:
    """Stage ``navigate`` (:mod:`systems.navigate`, :mod:`systems.tops`), every spider with navigate on."""

    plans_per_frame: int = 4
    """Most path searches run in one frame; the rest wait a frame or more (count)."""
    replan_blocked: int = 10
    """Frames in a row a spider may be blocked before it plans again (frames)."""
    corner_radius: float = 0.4
    """A corner this close is passed: steering turns toward the next one (m)."""
    stand_margin: float = 0.1
    """Room kept between the front feet and a wall where a spider stops short of its target (m)."""
    top_margin: float = 0.15
    """Room, besides half the body's length, kept to a top's edge where a spider on it stops (m)."""
    stuck_mark: float = 0.45
    """Radius of the patch marked blocked in front of a spider that stays blocked (m)."""
    step_slack: float = 1e-3
    """A step this much more than max_step_height still counts (m)."""


@dataclass(frozen=True, slots=True)
class SpawnParams:
    """Placing spawned spiders (``game.placement``: a level's at the start, ``Simulation.spawn``'s at run time)."""

    aside_directions: int = 16
    """Level directions a spawned body stuck in a solid beside it tries, to step out (count)."""
    aside_step: float = 0.05
    """Spacing of its tries along each direction (m)."""
    aside_max: float = 2.0
    """The farthest a spawned body steps aside (m)."""
    aside_room: float = 0.05
    """Room left round a body that stepped aside: touching a wall, its first move could be refused (m)."""


STEERING = SteeringParams()
GROUNDING = GroundingParams()
LEDGES = LedgeParams()
GAIT = GaitParams()
BODY = BodyParams()
CLIMB = ClimbParams()
IK = IKParams()
NAVIGATE = NavigateParams()
SPAWN = SpawnParams()

ALL = {"steering": STEERING, "grounding": GROUNDING, "ledges": LEDGES, "gait": GAIT, "body": BODY,
       "climb": CLIMB, "ik": IK, "navigate": NAVIGATE, "spawn": SPAWN}
"""Every parameter object by name (what docs/algorithms.md lists)."""
