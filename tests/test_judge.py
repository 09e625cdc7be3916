"""The trace judge used by the walk tests must itself catch broken walks."""

import numpy as np

import judge
from arakne.components import Obstacles, Terrain


def walk(frames=5, legs=4):
    body = np.zeros((frames, 3))
    body[:, 1] = 0.6
    joints = np.zeros((frames, legs, 3, 3))
    for f in range(frames):
        for i in range(legs):
            side = 1.0 if i % 2 == 0 else -1.0
            root = np.array([0.5 * side, 0.6, 0.5 - (i // 2)])
            joints[f, i] = [root, root + [0.3 * side, 0.0, 0.0], root + [0.3 * side, -0.6, 0.0]]
    handles = joints[:, :, -1].copy()
    up = np.tile([0.0, 1.0, 0.0], (frames, 1))
    forward = np.tile([0.0, 0.0, 1.0], (frames, 1))
    return {"body": body, "yaw": np.zeros(frames), "up": up, "forward": forward,
            "blocked": np.zeros(frames, bool),
            "handles": handles, "stepping": np.zeros((frames, legs), bool), "joints": joints,
            "target": np.zeros((frames, 2)), "up": np.tile([0.0, 1.0, 0.0], (frames, 1)),
            "forward": np.tile([0.0, 0.0, 1.0], (frames, 1))}


def lengths(a):
    return np.linalg.norm(np.diff(a["joints"][0, 0], axis=0), axis=1).tolist()


def test_a_clean_walk_passes():
    a = walk()
    assert judge.gait(a) == [] and judge.planted_slide(a) == [] and judge.roots_fixed(a) == []
    assert judge.bone_lengths(a, lengths(a)) == [] and judge.feet_on_handles(a, lengths(a)) == []


def test_catches_a_pair_and_a_side_in_the_air_together():
    a = walk()
    a["stepping"][2, [0, 1]] = True
    assert judge.gait(a)
    a = walk()
    a["stepping"][3, [1, 3]] = True
    assert judge.gait(a)


def test_catches_a_planted_foot_the_body_walked_away_from():
    a = walk()
    ln = lengths(a)
    assert judge.planted_feet_in_reach(a, ln) == []
    a["handles"][3, 2] = a["joints"][3, 2, 0] + [0.0, -sum(ln) - 0.05, 0.0]  # planted, out of reach
    assert judge.planted_feet_in_reach(a, ln)
    a["stepping"][3, 2] = True  # a foot in the air may be out of reach
    assert judge.planted_feet_in_reach(a, ln) == []


def test_catches_a_sliding_planted_foot():
    a = walk()
    a["handles"][3:, 0, 0] += 0.002
    assert judge.planted_slide(a)


def test_catches_stretched_bones_moving_roots_and_feet_off_handles():
    a = walk()
    ln = lengths(a)
    a["joints"][2, 1, 2] += [0.0, -0.05, 0.0]
    assert judge.bone_lengths(a, ln) and judge.feet_on_handles(a, ln)
    a = walk()
    a["joints"][4, 0] += [0.0, 0.0, 0.01]
    assert judge.roots_fixed(a)


def test_catches_feet_in_the_ground_and_off_it():
    a = walk()
    flat = Terrain(heights=np.zeros((2, 2)), size=20.0)
    box = Obstacles(boxes=np.array([[0.8, 0.0, 0.5, 0.5, 0.5, 0.5, 0.0]]))
    assert judge.feet_on_ground(a, flat, Obstacles()) == []
    assert judge.feet_not_in_ground(a, flat, box)  # feet are 0.5 m inside the box
    a["handles"][:, :, 1] += 0.1
    assert judge.feet_on_ground(a, flat, Obstacles())


def test_catches_too_fast_a_body_and_low_steps():
    a = walk(frames=10)
    a["body"][:, 2] = np.arange(10) * 0.1  # 6 m/s at 60 fps
    assert judge.speed(a, 2.0, 1 / 60)
    a = walk(frames=10)
    a["stepping"][3:6, 0] = True  # a step that never leaves the ground
    assert judge.step_lifts(a, 0.3)
    a["handles"][4, 0, 1] += 0.2
    assert judge.step_lifts(a, 0.3) == []


def test_catches_two_bodies_overlapping_and_passes_apart_ones():
    sizes = np.array([[1.0, 0.3, 1.4], [1.0, 0.3, 1.4], [0.6, 0.2, 0.8]])

    def rec(frame, xs):
        return {"frame": frame, "spiders": [{"body": [x, 0.6, z]} for x, z in xs]}

    apart = [rec(1, [(0, 0), (1.2, 0), (5, 5)]), rec(2, [(0, 0), (0, 1.5), (5, 5)])]
    assert judge.bodies_apart(apart, sizes) == []
    close = apart + [rec(3, [(0, 0), (0.5, 0.3), (5, 5)])]
    fails = judge.bodies_apart(close, sizes)
    assert len(fails) == 1 and "frame 3" in fails[0]


def _recs(bodies, yaws):
    return [{"spiders": [{"body": list(b), "yaw": y} for b, y in zip(fb, fy)]}
            for fb, fy in zip(bodies, yaws)]


def test_bodies_apart_catches_overlap_and_passes_clear_bodies():
    size = [[1.0, 0.3, 1.4]] * 2
    side_by_side = _recs([[[0, 0.6, 0], [1.05, 0.6, 0]]], [[0.0, 0.0]])
    assert judge.bodies_apart(side_by_side, size) == []
    touching_rotated = _recs([[[0, 0.6, 0], [1.05, 0.6, 0]]], [[0.0, np.pi / 2]])  # long side across
    assert judge.bodies_apart(touching_rotated, size)
    stacked = _recs([[[0, 0.6, 0], [0.2, 0.95, 0]]], [[0.0, 0.0]])  # above, not inside
    assert judge.bodies_apart(stacked, size) == []
    assert judge.bodies_apart(_recs([[[0, 0.6, 0], [0.2, 0.7, 0.3]]], [[0.0, 0.3]]), size)


def test_catches_a_bone_through_a_bar():
    a = walk()
    flat = Terrain(heights=np.zeros((2, 2)), size=20.0)
    # a bar along z under the first bone of leg 0 (root (0.5, 0.6, 0.5) -> knee (0.8, 0.6, 0.5))
    bar = Obstacles(boxes=np.array([[0.65, 0.55, 0.0, 0.03, 0.03, 3.0, 0.0]]))
    assert judge.bones_in_solids(a, flat, bar) == []  # 2 cm under the bone: clear
    a["joints"][3, 0, :2, 1] -= 0.05  # the bone dips 5 cm at frame 3: through the bar's middle
    fails = judge.bones_in_solids(a, flat, bar)
    assert fails and "3.0 cm" in fails[0] and "bone 0 of leg 0" in fails[0] and "frame 3" in fails[0]
    assert judge.bones_in_solids(a, flat, bar, tol=0.035) == []
    # the hills: a foot bone pushed 10 cm under the plane
    a = walk()
    a["joints"][2, 1, 2, 1] -= 0.1
    assert "bone 1 of leg 1" in judge.bones_in_solids(a, flat, Obstacles())[0]


def test_catches_a_body_box_in_a_solid_posed_by_up_and_forward():
    from types import SimpleNamespace

    body = SimpleNamespace(width=1.0, thickness=0.3, length=1.4)
    flat = Terrain(heights=np.zeros((2, 2)), size=20.0)
    a = walk()
    # a bar crossing under the body: body bottom at 0.45, bar top at 0.43
    bar = Obstacles(boxes=np.array([[0.0, 0.4, 0.0, 3.0, 0.03, 0.03, 0.0]]))
    assert judge.body_in_solids(a, flat, bar, body) == []
    a["body"][4, 1] = 0.45  # sinks over the bar at frame 4: the whole bar is inside the box
    fails = judge.body_in_solids(a, flat, bar, body)
    assert fails and "frame 4" in fails[0] and "3.0 cm" in fails[0]
    # pitched 60 degrees nose down: the front bottom edge is 8 cm under the ground
    a = walk()
    p = np.radians(60.0)
    a["up"][2] = [0.0, np.cos(p), np.sin(p)]
    a["forward"][2] = [0.0, -np.sin(p), np.cos(p)]
    fails = judge.body_in_solids(a, flat, Obstacles(), body)
    assert fails and "frame 2" in fails[0]
    assert judge.body_in_solids(walk(), flat, Obstacles(), body) == []


def spider_pose(frames=3, legs=4):
    """A clean natural pose: knees up and out over the root, feet out on their own side."""
    a = walk(frames, legs)
    for i in range(legs):
        side = 1.0 if i % 2 == 0 else -1.0
        root = a["joints"][0, i, 0]
        a["joints"][:, i] = [root, root + [0.3 * side, 0.3, 0.0], root + [0.9 * side, -0.6, 0.0]]
    a["handles"] = a["joints"][:, :, -1].copy()
    return a


def test_pose_checks_pass_a_natural_pose():
    a = spider_pose()
    assert judge.knees_up(a) == [] and judge.first_bone_slope(a) == []
    assert judge.feet_both_sides(a) == [] and judge.body_over_support(a) == []


def test_pose_checks_catch_a_knee_down_a_steep_first_bone_and_a_foot_across():
    a = spider_pose()
    a["joints"][1, 0, 1] = a["joints"][1, 0, 0] + [0.3, -0.1, 0.0]
    assert judge.knees_up(a)
    a = spider_pose()
    a["joints"][1, 2, 1] = a["joints"][1, 2, 0] + [0.05, 0.3, 0.0]  # 80 degrees up, at the pole
    assert judge.first_bone_slope(a) and not judge.first_bone_slope(a, 85.0)
    a = spider_pose()
    a["handles"][2, 3, 0] = 0.2  # a right foot on the left of the body
    assert judge.feet_both_sides(a)


def test_body_over_support_catches_a_body_beside_its_feet():
    a = spider_pose(legs=2)
    a["handles"][:, :, 2] = 0.0
    assert judge.body_over_support(a) == []  # one pair: the body on the line between its feet
    a["handles"][:, :, 2] += 1.0  # both feet a metre ahead of the body
    assert judge.body_over_support(a)
    a = spider_pose(legs=2)
    a["handles"][:, :, 2] = 1.0
    a["stepping"][:, 1] = True  # one foot planted: nothing to stand between, not judged
    assert judge.body_over_support(a) == []
    assert judge.hull_distance(np.zeros(2), np.array([[1.0, 1.0], [-1.0, 1.0], [0.0, 2.0]])) == 1.0
