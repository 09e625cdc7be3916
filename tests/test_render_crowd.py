"""Crowd rendering: culling, levels of detail, body frames, one upload and a few draws a frame."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import offscreen_view
from arakne.levels.generated import crowd_level
from arakne.game.level import load_level, parse_level
from arakne.game.render import geometry as g
from arakne.game.render import scene
from arakne.game.render.camera import OrbitCamera
from arakne.game.world import Simulation


def _view(cam, w=1280, h=720):
    return scene.View(cam.view_proj(w, h), cam.eye(), cam.fovy, h)


def test_spiders_behind_the_camera_are_culled_and_far_ones_simplified(make_sim):
    sim = make_sim(parse_level(crowd_level(100, "plane")))
    c = sim.crowd
    cam = OrbitCamera(focus=c.pos[0].copy(), yaw=math.pi, pitch=0.3, distance=6.0)  # looks toward +z
    keep, pixels, _, dist = scene.visibility(c, _view(cam))
    ahead = c.pos[:, 2] > cam.eye()[2] + 5.0
    behind = c.pos[:, 2] < cam.eye()[2] - 10.0
    assert keep[ahead & (np.abs(c.pos[:, 0] - c.pos[0, 0]) < 3.0)].all()
    assert not keep[behind].any()
    assert np.all(np.diff(pixels[np.argsort(dist)]) <= 1e-9)  # nearer is bigger on screen
    solid, lit, _, drawn = scene.build_parts(sim, 0.0, False, _view(cam))
    assert drawn == keep.sum() < c.n_spiders
    near = keep & (pixels >= scene.LOD_PIXELS)
    legs_near = near[c.spider]
    n_limb = sum(len(b) for b in solid["limb"] + lit["limb"])
    n_lo = sum(len(b) for b in solid["limb_lo"] + lit["limb_lo"])
    assert n_limb == int(c.nbones[legs_near].sum())
    far_legged = keep & ~near & (pixels >= scene.DOT_PIXELS)
    assert n_lo == int(c.nbones[far_legged[c.spider]].sum()) and n_lo > 0


def test_body_instance_follows_the_body_frame(make_sim):
    sim = make_sim(load_level("playground"))
    c = sim.crowd
    up = np.array([0.3, 0.9, 0.1])
    up /= np.linalg.norm(up)
    fwd = np.array([0.0, -0.1, 1.0])
    fwd -= up * (fwd @ up)
    fwd /= np.linalg.norm(fwd)
    c.up[0], c.forward[0] = up, fwd
    out = {k: [] for k in scene.MESHES}
    scene.spiders(c, out)
    body = out["sphere"][0][0]  # the first sphere row: the body ellipsoid
    m = body[:16].reshape(4, 4).T  # rows are column-major
    w, t, length = c.size[0]
    assert np.allclose(m[:3, 1] / (t / 2), up, atol=1e-6)
    assert np.allclose(m[:3, 2] / (length / 2), fwd, atol=1e-6)
    assert np.allclose(m[:3, 0] / (w / 2), np.cross(up, fwd), atol=1e-6)  # left = up x forward


def test_body_frames_fall_back_to_yaw_when_degenerate():
    left, up, fwd = g.body_frames(np.zeros((1, 3)), np.zeros((1, 3)), np.array([0.5]))
    assert np.allclose(up, [[0, 1, 0]]) and np.allclose(fwd, [[math.sin(0.5), 0, math.cos(0.5)]])
    assert np.allclose(left, np.cross(up, fwd))


def test_one_flag_per_distinct_target(make_sim):
    data = crowd_level(9, "plane")
    for sp in data["spiders"]:
        sp["target"] = [1.0, 2.0]
    sim = make_sim(parse_level(data))
    out = {k: [] for k in scene.MESHES}
    scene.target_markers(sim.crowd, sim.terrain, sim.obstacles, 0.0, out)
    assert sum(len(b) for b in out["box"]) == 1  # nine spiders, one target, one flag


@pytest.fixture(scope="module")
def view():
    yield from offscreen_view(320, 180, quality="fast")


def test_draw_calls_and_uploads_do_not_grow_with_the_crowd(view):
    counts = []
    for n in (1, 100):
        sim = Simulation(parse_level(crowd_level(n, "plane")))
        try:
            sim.step()
            cam = OrbitCamera(focus=sim.crowd.pos.mean(axis=0), yaw=math.pi, pitch=0.8, distance=30.0)
            before = view.renderer.batch.uploads
            view.renderer.draw(sim, cam, 320, 180, fbo=view.target.fbo)
            assert view.renderer.batch.uploads == before + 1  # one instance upload a frame
            counts.append(view.renderer.batch.draws)
            assert view.renderer.spiders_drawn > (0 if n == 1 else 10)
        finally:
            sim.close()
    # shadow pass + main pass, one call per unit mesh in use, whatever the crowd
    assert counts[1] <= 2 * len(scene.MESHES) and counts[1] - counts[0] <= 4
