"""The play loop and its input: keys, clicks, drags, fixed steps, the HUD, the window.

Input tests need pygame's event types only (no window).  Window tests use
SDL's offscreen driver and skip, with the reason, when no GL context can be made.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import subprocess
import sys


import numpy as np

from helpers import ENV, ROOT
import pygame
import pytest

from arakne.game import input as inp
from arakne.game.level import load_level
from arakne.game.play import DT, Game, install_render_slot
from arakne.game.render.camera import project
from arakne.game.world import Simulation



def key(k, text=""):
    return pygame.event.Event(pygame.KEYDOWN, key=k, mod=0, unicode=text, scancode=0)


def mouse(kind, pos, button=1, rel=(0, 0)):
    if kind == "down":
        return pygame.event.Event(pygame.MOUSEBUTTONDOWN, pos=pos, button=button)
    if kind == "up":
        return pygame.event.Event(pygame.MOUSEBUTTONUP, pos=pos, button=button)
    return pygame.event.Event(pygame.MOUSEMOTION, pos=pos, rel=rel, buttons=(1, 0, 0))


class CountingRenderer:
    """Stands in for the GL renderer: counts draws."""

    samples = 0

    def __init__(self):
        self.draws = 0

    def draw(self, sim, camera, width, height, **kw):
        self.draws += 1


@pytest.fixture
def game():
    sim = Simulation(load_level("playground"))
    install_render_slot(sim)
    g = Game(sim, CountingRenderer(), 640, 360)
    yield g
    sim.close()


# -- events -> commands ---------------------------------------------------------------

@pytest.mark.parametrize("event, command", [
    (key(pygame.K_PLUS, "+"), inp.ChangeLegs(+1)),
    (key(pygame.K_EQUALS, "="), inp.ChangeLegs(+1)),
    (key(pygame.K_EQUALS, "+"), inp.ChangeLegs(+1)),
    (key(pygame.K_KP_PLUS, "+"), inp.ChangeLegs(+1)),
    (key(pygame.K_MINUS, "-"), inp.ChangeLegs(-1)),
    (key(pygame.K_KP_MINUS, "-"), inp.ChangeLegs(-1)),
    (key(pygame.K_g, "g"), inp.ToggleGizmos()),
    (key(pygame.K_SPACE, " "), inp.TogglePause()),
    (key(pygame.K_r, "r"), inp.NewTerrain()),
    (key(pygame.K_F12), inp.Screenshot()),
    (key(pygame.K_ESCAPE), inp.Quit()),
    (pygame.event.Event(pygame.QUIT), inp.Quit()),
    (pygame.event.Event(pygame.MOUSEWHEEL, x=0, y=1, flipped=False), inp.Zoom(1.0)),
    (pygame.event.Event(pygame.VIDEORESIZE, w=800, h=500, size=(800, 500)), inp.Resize(800, 500)),
])
def test_events_become_commands(event, command):
    assert inp.Input().translate([event]) == [command]


def test_click_without_drag_is_a_click_and_a_drag_orbits():
    i = inp.Input()
    assert i.translate([mouse("down", (100, 100)), mouse("move", (102, 101), rel=(2, 1)),
                        mouse("up", (102, 101))]) == [inp.Click(102.0, 101.0)]
    cmds = i.translate([mouse("down", (100, 100)), mouse("move", (130, 100), rel=(30, 0)),
                        mouse("move", (140, 105), rel=(10, 5)), mouse("up", (140, 105))])
    assert cmds == [inp.Orbit(30.0, 0.0), inp.Orbit(10.0, 5.0)]
    # right drag orbits too, a right click does nothing
    cmds = i.translate([mouse("down", (10, 10), 3), mouse("move", (40, 10), rel=(30, 0)),
                        mouse("up", (40, 10), 3), mouse("down", (5, 5), 3), mouse("up", (5, 5), 3)])
    assert cmds == [inp.Orbit(30.0, 0.0)]


# -- commands act on the game ------------------------------------------------------------

@pytest.mark.slow
def test_keys_change_legs_gizmos_pause_and_quit(game):
    legs = lambda: int(game.sim.crowd.leg_count[0])  # noqa: E731
    assert legs() == 8
    game.handle([key(pygame.K_PLUS, "+")])
    assert legs() == 10
    game.handle([key(pygame.K_EQUALS, "+")])
    assert legs() == 12
    game.handle([key(pygame.K_MINUS, "-")])
    assert legs() == 10
    game.frame(DT)  # the rebuilt spider steps fine
    assert np.isfinite(game.sim.crowd.joints).all()

    assert not game.gizmos
    game.handle([key(pygame.K_g, "g")])
    assert game.gizmos
    game.handle([key(pygame.K_g, "g")])
    assert not game.gizmos

    game.handle([key(pygame.K_SPACE, " ")])
    assert game.paused
    frame = game.sim.frame
    game.frame(0.5)
    assert game.sim.frame == frame  # paused: no steps
    assert any("PAUSED" in str(line) for line in game.status_lines())
    game.handle([key(pygame.K_SPACE, " ")])
    game.frame(2 * DT + 1e-6)
    assert game.sim.frame == frame + 2

    assert not game.done()
    game.handle([key(pygame.K_ESCAPE)])
    assert game.quit and game.done()


def test_legs_stay_within_bounds(game):
    for _ in range(3):
        game.handle([key(pygame.K_MINUS, "-")])
    assert int(game.sim.crowd.leg_count[0]) == 2
    for _ in range(40):
        game.handle([key(pygame.K_PLUS, "+")])
    from arakne.game.constants import MAX_PAIRS

    assert int(game.sim.crowd.leg_count[0]) == 2 * MAX_PAIRS


def test_r_asks_the_terrain_stage_for_new_noise():
    sim = Simulation(load_level("procedural"))
    try:
        g = Game(sim, CountingRenderer(), 640, 360)
        seed, version = sim.terrain.seed, sim.terrain.version
        g.handle([key(pygame.K_r, "r")])
        assert sim.terrain.seed != seed and sim.terrain.dirty
        g.frame(DT)
        assert sim.terrain.version == version + 1 and not sim.terrain.dirty
    finally:
        sim.close()


def test_click_on_the_ground_sets_the_target_and_the_sky_does_not(game):
    c = game.sim.crowd
    goal = c.pos[0] + np.array([1.0, 0.0, 3.0])
    goal[1] = 0.0
    (px, py), = project(game.camera.view_proj(game.width, game.height), goal[None], game.width, game.height)[0]
    game.handle([mouse("down", (px, py)), mouse("up", (px, py))])
    assert np.allclose(c.target[0], goal[[0, 2]], atol=1e-6)
    assert game.sim.route.points[0, : game.sim.route.count[0]].tolist() == [c.target[0].tolist()]
    before = c.target[0].copy()
    game.camera.pitch = game.camera.min_pitch
    game.handle([mouse("down", (320, 1)), mouse("up", (320, 1))])  # top edge: sky
    assert np.array_equal(c.target[0], before)


def test_drag_orbits_and_wheel_zooms_without_moving_the_target(game):
    c = game.sim.crowd
    target, yaw, dist = c.target[0].copy(), game.camera.yaw, game.camera.distance
    game.handle([mouse("down", (300, 200)), mouse("move", (360, 210), rel=(60, 10)),
                 mouse("up", (360, 210))])
    assert game.camera.yaw != yaw
    assert np.array_equal(c.target[0], target)
    game.handle([pygame.event.Event(pygame.MOUSEWHEEL, x=0, y=2, flipped=False)])
    assert game.camera.distance < dist


def test_fixed_steps_and_one_draw_per_displayed_frame(game):
    assert "render" in game.sim.pipeline.names()
    assert game.sim.pipeline.names()[-1] == "render"
    r = game.renderer
    game.frame(3 * DT + 1e-6)
    assert game.sim.frame == 3 and r.draws == 1
    game.frame(DT / 2)
    assert game.sim.frame == 3 and r.draws == 2  # half a step owed: drawn, not stepped
    game.frame(DT / 2 + 1e-6)
    assert game.sim.frame == 4 and r.draws == 3
    game.frame(10.0)  # a long hitch is not caught up at once
    assert game.sim.frame <= 4 + 5 and r.draws == 4


def test_frames_limit_and_trace(tmp_path):
    from arakne.game.trace import TraceWriter

    sim = Simulation(load_level("playground"))
    path = tmp_path / "t.jsonl"
    with open(path, "w") as f:
        g = Game(sim, CountingRenderer(), 320, 180, trace=TraceWriter(f), max_frames=7)
        while not g.done():
            g.frame(DT + 1e-9)
    sim.close()
    assert sum(1 for _ in open(path)) == 7


def test_failing_mod_system_is_disabled_and_shown(tmp_path):
    mod = tmp_path / "broken_mod.py"
    mod.write_text("class Boom:\n"
                   "    def process(self, dt):\n"
                   "        raise RuntimeError('kaboom')\n"
                   "def setup(pipeline):\n"
                   "    pipeline.add(Boom(), name='boom', after='gait')\n")
    from arakne.game.mods import load, setups

    sim = Simulation(load_level("playground"), setups=setups(load([str(mod)], entry_points=False)))
    try:
        g = Game(sim, CountingRenderer(), 320, 180)
        g.frame(2 * DT + 1e-6)
        assert sim.frame == 2 and "boom" in sim.disabled
        assert any("boom" in str(line) and "kaboom" in str(line) for line in g.status_lines())
    finally:
        sim.close()


# -- the real window (offscreen) ------------------------------------------------------------

def _args(**kw):
    base = dict(level="playground", trace=None, size=(320, 180), pairs=None, frames=None, mod=[],
                no_entry_points=True, skip_mod=[])
    base.update(kw)
    return argparse.Namespace(**base)


@pytest.mark.slow
def test_play_window_runs_keys_and_quits_with_escape(monkeypatch):
    from arakne.game import play as play_mod
    from arakne.game.errors import UserError

    script = {3: [key(pygame.K_PLUS, "+")], 6: [key(pygame.K_PLUS, "+")],
              9: [key(pygame.K_MINUS, "-")], 12: [key(pygame.K_F12)], 14: [key(pygame.K_ESCAPE)]}
    seen = {"legs": [], "title": None, "frames": 0, "shot": None}
    real_frame = play_mod.Game.frame

    def frame(self, real_dt, events=(), fbo=0):
        n = seen["frames"]
        seen["frames"] += 1
        real_frame(self, 1 / 60 + 1e-6, list(events) + script.get(n, []), fbo)
        seen["legs"].append(int(self.sim.crowd.leg_count[0]))
        seen["shot"] = self.last_screenshot

    monkeypatch.setattr(play_mod.Game, "frame", frame)
    real_caption = pygame.display.set_caption
    monkeypatch.setattr(pygame.display, "set_caption",
                        lambda t, *a: (seen.__setitem__("title", t), real_caption(t, *a)))
    monkeypatch.chdir(pathlib.Path(os.environ.get("TMPDIR", "/tmp")))
    try:
        status = play_mod.play(_args(frames=1000))
    except UserError as exc:
        pytest.skip(f"no OpenGL context: {exc}")
    assert status == 0
    assert seen["title"].startswith("Arakne")
    assert seen["frames"] == 15  # Esc ended it long before --frames
    legs = seen["legs"]
    assert legs[0] == 8 and legs[4] == 10 and legs[7] == 12 and legs[10] == 10
    assert seen["shot"] and os.path.isfile(seen["shot"])
    from PIL import Image

    with Image.open(seen["shot"]) as im:
        assert im.size == (320, 180)
    os.remove(seen["shot"])


@pytest.mark.slow
def test_play_cli_frames_and_trace(tmp_path):
    trace = tmp_path / "play.jsonl"
    proc = subprocess.run([sys.executable, "-m", "arakne.game", "play", "--frames", "20", "--size", "320x180",
                           "--trace", str(trace)], capture_output=True, text=True, cwd=ROOT, env=ENV,
                          timeout=300)
    if proc.returncode == 2 and "cannot open an OpenGL window" in proc.stderr:
        pytest.skip(f"no OpenGL context: {proc.stderr.strip()}")
    assert proc.returncode == 0, proc.stderr
    lines = trace.read_text().splitlines()
    assert len(lines) == 20 and '"frame":20' in lines[-1]


def test_play_bad_level_exits_2():
    proc = subprocess.run([sys.executable, "-m", "arakne.game", "play", "no-such-level", "--frames", "1"],
                          capture_output=True, text=True, cwd=ROOT, env=ENV, timeout=300)
    assert proc.returncode == 2 and proc.stderr.startswith("error: ")
    assert "Traceback" not in proc.stderr


def test_play_without_any_display_is_a_user_error():
    env = dict(ENV, SDL_VIDEODRIVER="no-such-driver")
    env.pop("DISPLAY", None)
    proc = subprocess.run([sys.executable, "-m", "arakne.game", "play", "--frames", "1"],
                          capture_output=True, text=True, cwd=ROOT, env=env, timeout=300)
    assert proc.returncode == 2
    assert proc.stderr.startswith("error: cannot open an OpenGL window")


def test_shift_click_sends_the_whole_crowd_keeping_its_formation():
    from arakne.game import input as inp2

    sim = Simulation(load_level("colony"))
    try:
        game = Game(sim, CountingRenderer(), 320, 180)
        before = sim.crowd.pos[:, [0, 2]].copy()
        game.pick = lambda x, y: np.array([3.0, 0.0, -2.0])
        inp2.apply(game, [inp2.Click(10.0, 10.0, crowd=True)])
        t = sim.crowd.target
        assert np.allclose(t.mean(axis=0), [3.0, -2.0], atol=1.0)
        assert np.allclose(t - t.mean(axis=0), before - before.mean(axis=0), atol=1.0)
        assert sim.crowd.has_target.all()
    finally:
        sim.close()


# -- inspector, selection, save keys ------------------------------------------------------------

@pytest.mark.parametrize("event, command", [
    (key(pygame.K_F1), inp.ToggleInspector()),
    (pygame.event.Event(pygame.KEYDOWN, key=pygame.K_s, mod=pygame.KMOD_LCTRL, unicode="\x13", scancode=0),
     inp.Save()),
    (key(pygame.K_TAB), inp.NextSpider()),
])
def test_inspector_keys(event, command):
    assert inp.Input().translate([event]) == [command]
    assert inp.Input().translate([key(pygame.K_s, "s")]) == []  # a plain S saves nothing


def test_f1_without_an_overlay_says_why(game):
    game.overlay_error = "ImportError: no imgui"
    game.handle([key(pygame.K_F1)])
    assert not game.show_inspector
    assert any("inspector unavailable" in str(line) for line in game.status_lines())


def test_a_click_on_a_spider_selects_it():
    sim = Simulation(load_level("colony"))
    try:
        g = Game(sim, CountingRenderer(), 960, 540)
        g.camera.focus = sim.crowd.pos.mean(axis=0)
        g.camera.distance = 40.0
        g.camera.pitch = 1.2
        xy, _, _ = project(g.camera.view_proj(960, 540), sim.crowd.pos, 960, 540)
        target = sim.crowd.target[0].copy()
        k = 5
        g.handle([mouse("down", tuple(xy[k])), mouse("up", tuple(xy[k]))])
        assert g.selected == k
        np.testing.assert_allclose(sim.crowd.target[0], target)  # no target set by that click
    finally:
        sim.close()


def _gl_or_skip():
    from arakne.game.errors import UserError
    from arakne.game.render.window import open_window

    try:
        open_window((64, 64), "test", hidden=True, samples=0)
    except UserError as exc:
        pytest.skip(f"no OpenGL context: {exc}")


def test_f1_draws_the_panel_over_the_scene():
    """Offscreen GL: F1 changes the picture where the panel is and nowhere else (paused)."""
    from arakne.game.play import make_overlay, make_renderer
    from arakne.game.render.gl import RenderTarget
    from arakne.game.render.window import close_window

    _gl_or_skip()
    sim = Simulation(load_level("playground"))
    try:
        install_render_slot(sim)
        overlay, why = make_overlay()
        assert overlay is not None, why
        g = Game(sim, make_renderer(), 800, 450, overlay=overlay)
        target = RenderTarget(800, 450, 0)
        for _ in range(20):
            g.advance(DT + 1e-9)
        g.handle([key(pygame.K_SPACE, " ")])
        g.draw(target.fbo)
        before = target.read().astype(int)
        g.handle([key(pygame.K_F1)])
        assert g.show_inspector
        g.draw(target.fbo)
        g.draw(target.fbo)  # ImGui lays a new window out over two frames
        after = target.read().astype(int)
        changed = np.abs(after - before).sum(axis=2) > 30
        from arakne.game.inspector.panel import PANEL_WIDTH

        assert changed[:, 800 - PANEL_WIDTH:].mean() > 0.5
        assert changed[:150, 200:800 - PANEL_WIDTH - 20].mean() < 0.01
        # a press on the panel is the panel's: no target is set
        t0 = sim.crowd.target[0].copy()
        x, y = 800 - PANEL_WIDTH // 2, 300
        g.handle([mouse("move", (x, y))])
        g.draw(target.fbo)
        g.handle([mouse("down", (x, y)), mouse("up", (x, y))])
        np.testing.assert_allclose(sim.crowd.target[0], t0)
        overlay.close()
    finally:
        sim.close()
        close_window()


def _no_display_env(**kw):
    env = {k: v for k, v in ENV.items() if k not in ("SDL_VIDEODRIVER", "DISPLAY", "WAYLAND_DISPLAY",
                                                       "PYOPENGL_PLATFORM")}
    env.update(kw)
    return env


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="display variables are Linux's")
@pytest.mark.parametrize("extra", [{}, {"DISPLAY": ":93"}])
def test_play_with_no_display_exits_2_and_says_so(extra):
    proc = subprocess.run([sys.executable, "-m", "arakne.game", "play", "--frames", "1"],
                          capture_output=True, text=True, cwd=ROOT, env=_no_display_env(**extra), timeout=300)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.startswith("error: no display") and proc.stderr.count("\n") == 1
    assert "XDG_RUNTIME_DIR" not in proc.stderr


def test_the_follow_camera_keeps_the_spider_visible_behind_a_wall():
    from arakne.game.level import parse_level
    from arakne.game.render.camera import OrbitCamera, follow_clear
    from arakne.systems.raycast import cast_rays

    sim = Simulation(parse_level({"format": 1, "terrain": {"kind": "plane", "size": 40},
                                  "obstacles": [{"shape": "box", "center": [0, 2.5, -4], "size": [12, 5, 0.6]}],
                                  "spiders": [{"position": [0, 0]}]}))
    try:
        g = Game(sim, CountingRenderer(), 640, 360)
        g.camera.distance, g.camera.pitch = 12.0, 0.3

        def hidden(cam):
            eye = cam.eye()
            d = cam.focus - eye
            t, hit, _ = cast_rays(eye[None], d[None], sim.terrain.heights, sim.terrain.size, sim.obstacles,
                                  float(np.linalg.norm(d)) - 0.3)
            return bool(hit[0])

        plain = OrbitCamera(focus=sim.crowd.pos[0].copy(), yaw=g.camera.yaw, pitch=0.3, distance=12.0)
        assert hidden(plain)  # without the rule the wall is in the way
        for _ in range(5):
            g.follow(DT)
        assert not hidden(g.camera)
        assert g.camera.distance == 12.0  # the user's zoom is kept for when the view is clear
        g.camera.yaw += np.pi  # look from the open side: the camera eases back out
        for _ in range(240):
            g.follow(DT)
        assert not hidden(g.camera) and np.linalg.norm(g.camera.eye() - g.camera.focus) > 11.0
        follow_clear(g.camera, sim.terrain, sim.obstacles, DT)
    finally:
        sim.close()


def test_first_run_notice_is_one_line_and_silent_when_warm(monkeypatch):
    import io

    from arakne.game import warmup

    quiet = io.StringIO()
    for _, run in warmup.warm_steps():  # this process has the kernels loaded now
        run()
    assert not warmup.cache_is_cold()
    warmup.notice_if_cold(quiet)
    assert quiet.getvalue() == ""
    ran = []
    monkeypatch.setattr(warmup, "cache_is_cold", lambda: True)
    monkeypatch.setattr(warmup, "warm_steps", lambda: [("x", lambda: ran.append(1))])
    loud = io.StringIO()
    warmup.notice_if_cold(loud)
    text = loud.getvalue()
    assert ran == [1] and text.count("\n") == 1 and "compiling the numba kernels" in text and "done in" in text


def test_plus_and_minus_keys_on_a_rig_creature():
    sim = Simulation(load_level("menagerie"))
    try:
        g = Game(sim, CountingRenderer(), 960, 540)
        g.selected = 2  # the centipede: 32 legs, the most a rig holds
        g.handle([key(pygame.K_PLUS, "+")])
        assert sim.crowd.leg_count[2] == 32 and any("already 32 legs" in str(s) for s in g.status_lines())
        g.handle([key(pygame.K_MINUS, "-")])
        assert sim.crowd.leg_count[2] == 30 and any("removed: 30 legs" in str(s) for s in g.status_lines())
        g.selected = 4  # the biped
        g.handle([key(pygame.K_PLUS, "+")])
        assert sim.crowd.leg_count[4] == 4 and len(sim.specs[4].legs.rig) == 4
        sim.step(1 / 60)
    finally:
        sim.close()
