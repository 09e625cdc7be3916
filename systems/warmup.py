"""Load (or compile, the first time on a machine) every numba kernel.

One place for warming up, so that kernel modules never import each other for
it.  :func:`steps` gives labelled parts (for a progress bar); :func:`warmup`
runs them all.  Each part calls its kernels once on tiny inputs, serial and
parallel, so that every specialisation the simulation uses is loaded.
"""

from __future__ import annotations

import numpy as np

__all__ = ["KERNEL_MODULES", "steps", "warmup"]

#: every module holding numba kernels
KERNEL_MODULES = ("arakne.systems.ground_data", "arakne.systems.terrain_gen", "arakne.systems.ray_primitives",
                  "arakne.systems.raycast", "arakne.systems.collide", "arakne.systems.solid_shapes",
                  "arakne.systems.solid_distance", "arakne.systems.solid_segments", "arakne.systems.solid_boxes",
                  "arakne.systems.solid_rays", "arakne.systems.fabrik_passes", "arakne.systems.fabrik_lanes",
                  "arakne.systems.pathplan", "arakne.systems.avoid",
                  "arakne.systems.frames", "arakne.systems.navgrid", "arakne.systems.body_box",
                  "arakne.systems.footing", "arakne.systems.stepping", "arakne.systems.finite", "arakne.systems.arrive",
                  "arakne.systems.rhythm", "arakne.systems.walker_pose", "arakne.systems.arrivals",
                  "arakne.systems.gait_frame", "arakne.systems.walker_ground", "arakne.systems.leg_solve",
                  "arakne.systems.walker_steer")


def _inputs():
    from arakne.systems.ground_data import sample_obstacles
    from arakne.systems.parallel import PARALLEL_WORK, ROW

    return sample_obstacles(), np.zeros((3, 3)), (1, PARALLEL_WORK // ROW)


def _terrain() -> None:
    from arakne.systems import terrain_gen

    terrain_gen.heightfield("noise", 4.0, 4, 0, None)
    terrain_gen.height_at(np.zeros((3, 3)), 4.0, np.zeros(1), np.zeros(1))


def _rays() -> None:
    from arakne.systems import raycast

    ob, h, sizes = _inputs()
    for n in sizes:
        o = np.zeros((n, 3))
        o[:, 1] = 2.0
        raycast.cast_down(o, h, 4.0, ob)
        raycast.cast_rays(o, np.tile([0.0, -1.0, 0.0], (n, 1)), h, 4.0, ob, 10.0)
    from arakne.systems.ground_data import points_near_obstacles

    points_near_obstacles(np.zeros((1, 3)), ob, 0.1)


def _collide() -> None:
    from arakne.systems import collide

    ob, h, sizes = _inputs()
    for n in sizes:
        collide.boxes_collide(np.zeros((n, 3)) + [0, 2, 0], np.zeros(n), np.full((n, 3), 0.5), h, 4.0, ob)
    collide.terrain_max_in_box(np.zeros((1, 3)), np.zeros(1), np.full((1, 3), 0.5), h, 4.0)
    from arakne.systems.body_box import body_boxes

    body_boxes(np.array([[0.0, 1.0, 0.0]]), np.array([[0.0, 0.0, 1.0]]), np.zeros(1), np.ones((1, 3)), rows=())
    _walker_pose(ob, h, sizes)


def _walker_pose(ob, h, sizes) -> None:
    """The body stage's fused kernel, serial and parallel, with and without a time step."""
    from types import SimpleNamespace

    from arakne.systems.ground_service import Ground
    from arakne.systems.walker_pose import place_pose

    g = Ground.of(h, 4.0, ob)
    for n in sizes:
        legs = 3 * n
        up = np.zeros((n, 3))
        up[:, 1] = 1.0
        fwd = np.zeros((n, 3))
        fwd[:, 2] = 1.0
        crowd = SimpleNamespace(
            leg_start=np.arange(0, legs, 3, dtype=np.int64), leg_count=np.full(n, 3, np.int64),
            handle=np.tile([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]], (n, 1)),
            stepping=np.zeros(legs, bool), ground_normal=np.tile([0.0, 1.0, 0.0], (legs, 1)),
            reach=np.ones(legs), max_step_height=np.ones(legs), up=up, forward=fwd, yaw=np.zeros(n),
            tilt=np.ones(n), size=np.ones((n, 3)), pos=np.zeros((n, 3)) + [0.0, 1.0, 0.0],
            default_height=np.full(n, 0.6), height_all=np.zeros(n, bool), climb=np.zeros(n, bool),
            move_speed=np.ones(n), ground_ref=np.zeros(n), ground_vel=np.zeros(n), ground_raw=np.zeros(n),
            ground_set=np.zeros(n, bool), last_pos=np.zeros((n, 3)), last_yaw=np.zeros(n),
            last_up=up.copy(), blocked=np.zeros(n, bool))
        for dt in (None, 0.01):
            place_pose(crowd, np.arange(n, dtype=np.int64), g, None if dt is None else 0.1, dt, ground_time=0.08,
                       lead_rate=1.0, max_lag=0.03, min_up_y=0.2, min_clearance=0.05, drop_slack=1e-3,
                       max_angle=0.06)


def _solids() -> None:
    from arakne.systems import solids
    from arakne.systems.parallel import PARALLEL_WORK

    ob, h, sizes = _inputs()
    for n in sizes:
        o = np.zeros((n, 3))
        o[:, 1] = 2.0
        solids.cast_rays(o, [0.0, -1.0, 0.0], 10.0, h, 4.0, ob)
    for n in (1, PARALLEL_WORK):  # the serial kernels and the parallel ones
        p = np.zeros((n, 3))
        p[:, 1] = 2.0
        solids.signed_distance(p, h, 4.0, ob, with_normal=True)
        solids.segment_penetration(p, p + 1.0, h, 4.0, ob)
        solids.chain_penetration(np.stack([p, p + 1.0], axis=1), np.ones(n, np.int64), h, 4.0, ob, 1e-3)
    p = np.array([[0.0, 2.0, 0.0]])
    for n in (1, 64):  # the serial kernel and the parallel one
        solids.boxes_least_distance(np.tile(p, (n, 1)), np.tile([[0.0, 1.0, 0.0]], (n, 1)),
                                    np.tile([[0.0, 0.0, 1.0]], (n, 1)), np.full((n, 3), 0.3),
                                    np.eye(3).repeat(PARALLEL_WORK // 64 + 1, axis=0), h, 4.0, ob)
    from arakne.systems.parallel import RAY

    for n in (1, -(-PARALLEL_WORK // RAY)):  # the serial kernel and the parallel one (a box costs a ray)
        solids.box_penetration(np.tile(p, (n, 1)), np.tile([[0.0, 1.0, 0.0]], (n, 1)),
                               np.tile([[0.0, 0.0, 1.0]], (n, 1)), [0.5, 0.15, 0.7], h, 4.0, ob)


def _footing() -> None:
    from arakne.systems import arrivals, finite, footing, gait_frame, rhythm, stepping, walker_ground

    arrivals.warmup()
    footing.warmup()
    walker_ground.warmup()
    stepping.warmup()
    rhythm.warmup()
    gait_frame.warmup()
    finite.warmup()


def _fabrik() -> None:
    from arakne.systems import fabrik, frames, leg_solve

    fabrik.warmup()
    frames.warmup()
    leg_solve.warmup()


def _navigation() -> None:
    """Path pulling, arrive steering and the avoidance grid."""
    from arakne.systems import arrive, avoid, navgrid, pathplan
    from arakne.systems.params import NAVIGATE

    one = np.ones(1)
    arrive.arrive(np.zeros((1, 3)), np.zeros(1), np.ones((1, 2)), np.ones(1, bool), one, one, one, one, 1 / 60,
                  final=np.ones(1, bool))

    ob, h, _ = _inputs()
    navgrid.build_navgrid(h, 4.0, ob, np.array([0.5, 0.15, 0.7]), 0.6, 1.0, 1.7, 0.05)

    w = np.ones((4, 4), np.float32)
    pathplan.simplify(np.array([[0, 0], [1, 1], [2, 2], [3, 3]]), w, 0.25)
    pathplan._line_cost(w, 0, 0, 3, 3, 0.25)
    pathplan._straight_many(w, np.ones((4, 4), bool), np.array([[0, 0, 3, 3]], np.int64))
    pathplan._nearest_good(np.ones((4, 4), bool), 0.0, 0.0, 0.25, 5.0, 0.3)
    b = np.zeros(2, bool)
    pathplan.frame_start(np.zeros((2, 3)), np.zeros((2, 2)), np.zeros(2), b, np.zeros(2, np.int64), ~b, b, ~b,
                         np.zeros((2, 2)), np.ones((2, 2)), b, NAVIGATE.replan_blocked, np.zeros(2, np.int64), b.copy(),
                         b.copy(), b.copy(), b.copy())
    pathplan.follow_paths(np.zeros((2, 3, 2)), np.array([0, 2]), np.zeros(2, np.int64), np.zeros((2, 2)),
                          np.ones((2, 2)), 0.4, np.zeros((2, 2)), np.ones(2, bool))
    xz = np.array([[0.0, 0.0], [1.0, 0.0]])
    r = np.full(2, 0.5)
    avoid.avoid_velocities(xz, np.array([[1.0, 0.0], [-1.0, 0.0]]), r, np.ones(2), np.ones(2, bool))
    many = avoid._steer.min_items  # the parallel steering kernel too
    avoid.avoid_velocities(np.arange(2.0 * many).reshape(many, 2), np.zeros((many, 2)), np.full(many, 0.1),
                           np.ones(many), np.ones(many, bool))
    avoid.keep_apart(xz, xz + 0.01, r)
    avoid.crowded_arrivals(xz, xz[::-1].copy(), np.ones(2, bool), r, np.full(2, 0.3))
    from arakne.systems import walker_steer  # the steering stage's fused kernel

    walker_steer.warmup()
    pathplan.frame_and_follow(np.zeros((2, 3)), np.zeros((2, 2)), np.zeros(2), b, np.zeros(2, np.int64), ~b, b, ~b,
                              np.zeros((2, 2)), np.ones((2, 2)), b, NAVIGATE.replan_blocked, np.zeros(2, np.int64),
                              b.copy(), b.copy(), b.copy(), b.copy(), np.zeros((2, 3, 2)), np.zeros(2, np.int64), 0.4,
                              np.zeros((2, 2)), np.ones(2, bool))


def steps() -> list:
    """(label, callable) pairs, one per kernel family, in warming order."""
    return [("terrain", _terrain), ("ray casts", _rays), ("collisions", _collide), ("solids", _solids),
            ("footing", _footing),
            ("FABRIK", _fabrik), ("navigation", _navigation)]


def warmup() -> None:
    """Every kernel: the ground's, the IK solver's and navigation's."""
    for _, run in steps():
        run()
