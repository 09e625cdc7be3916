"""Renderer: camera math and picking (no GL), pixels of real frames, the render command.

GL tests use SDL's offscreen driver (EGL) and skip, with the reason, when no
OpenGL 3.3 context can be made.
"""

from __future__ import annotations

import ast
import json
import math
import subprocess
import sys


import numpy as np

from helpers import ENV, ROOT, offscreen_view
import pytest

from arakne.components import Obstacles, Terrain
from arakne.game.level import load_level
from arakne.game.render.camera import OrbitCamera, look_at, perspective, project, unproject_ray
from arakne.game.render.picking import pick_ground
from arakne.game.world import Simulation



def run_cli(*args, timeout=300):
    return subprocess.run([sys.executable, "-m", "arakne.game", *args], capture_output=True, text=True,
                          cwd=ROOT, env=ENV, timeout=timeout)


def skip_if_no_gl(proc):
    if proc.returncode == 2 and "cannot open an OpenGL window" in proc.stderr:
        pytest.skip(f"no OpenGL context: {proc.stderr.strip()}")


# -- separation of rendering and simulation ------------------------------------------

@pytest.mark.slow
def test_headless_sim_never_imports_opengl_or_pygame():
    script = ("import json, sys\n"
              "from arakne.game.cli import main\n"
              "rc = main(['sim', 'playground', '--frames', '5', '--json'])\n"
              "print(json.dumps({'rc': rc, 'gl': 'OpenGL' in sys.modules, 'pygame': 'pygame' in sys.modules}))\n")
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, cwd=ROOT,
                          env=ENV, timeout=300)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out == {"rc": 0, "gl": False, "pygame": False}


def test_systems_and_components_import_no_pygame_or_opengl():
    bad = []
    for folder in ("systems", "components"):
        for path in (ROOT / folder).glob("*.py"):
            tree = ast.parse(path.read_text(encoding="utf-8"))
            for node in ast.walk(tree):
                names = []
                if isinstance(node, ast.Import):
                    names = [a.name for a in node.names]
                elif isinstance(node, ast.ImportFrom) and node.module:
                    names = [node.module]
                if any(n.split(".")[0] in ("pygame", "OpenGL") or n.startswith("arakne.game")
                       for n in names):
                    bad.append(f"{path.name}: {names}")
    assert not bad


# -- camera math and picking (no GL) ----------------------------------------------------

def test_project_unproject_round_trip():
    cam = OrbitCamera(focus=np.array([1.0, 0.5, -2.0]), yaw=0.7, pitch=0.5, distance=8.0)
    vp = cam.view_proj(640, 360)
    pts = np.array([[1.0, 0.5, -2.0], [3.0, 0.0, 1.0], [-2.0, 1.0, -4.0]])
    xy, depth, front = project(vp, pts, 640, 360)
    assert front.all() and np.all(np.abs(depth) < 1)
    assert np.allclose(xy[0], [320, 180], atol=1e-6)  # the focus is the screen centre
    for p, (px, py) in zip(pts, xy):
        o, d = unproject_ray(vp, px, py, 640, 360)
        # the point lies on the ray: distance from the line is ~0
        v = p - o
        assert np.linalg.norm(v - np.dot(v, d) * d) < 1e-6
        assert abs(np.linalg.norm(d) - 1.0) < 1e-12


def test_look_at_and_perspective_conventions():
    view = look_at([0, 0, 5], [0, 0, 0])
    assert np.allclose(view @ [0, 0, 0, 1], [0, 0, -5, 1])
    proj = perspective(math.radians(90), 1.0, 1.0, 10.0)
    p = proj @ [0, 0, -1, 1]
    assert np.isclose(p[2] / p[3], -1.0)
    p = proj @ [0, 0, -10, 1]
    assert np.isclose(p[2] / p[3], 1.0)


def test_pick_screen_centre_hits_the_ground_at_the_focus():
    terrain = Terrain(kind="plane", size=40.0, heights=np.zeros((2, 2)), dirty=False)
    cam = OrbitCamera(focus=np.array([3.0, 0.0, -4.0]), yaw=2.0, pitch=0.6, distance=10.0)
    vp = cam.view_proj(800, 600)
    hit = pick_ground(vp, 400, 300, 800, 600, terrain, Obstacles())
    assert hit is not None
    assert np.allclose(hit, [3.0, 0.0, -4.0], atol=1e-6)


def test_pick_matches_the_analytic_plane_hit_and_the_sky_misses():
    terrain = Terrain(kind="plane", size=40.0, heights=np.full((2, 2), 0.5), dirty=False)
    cam = OrbitCamera(focus=np.array([0.0, 1.0, 0.0]), yaw=0.3, pitch=0.4, distance=9.0)
    w, h = 640, 480
    vp = cam.view_proj(w, h)
    for px, py in ((100, 400), (500, 300), (320, 470)):
        o, d = unproject_ray(vp, px, py, w, h)
        t = (0.5 - o[1]) / d[1]
        expected = o + t * d
        hit = pick_ground(vp, px, py, w, h, terrain, Obstacles())
        assert hit is not None and np.allclose(hit, expected, atol=1e-6)
    assert pick_ground(vp, 320, 2, w, h, terrain, Obstacles()) is None  # above the horizon


def test_pick_on_noise_terrain_lands_on_the_surface():
    from arakne.systems.terrain_gen import height_at

    sim = Simulation(load_level("procedural"))
    try:
        cam = OrbitCamera(focus=sim.crowd.pos[0].copy(), yaw=1.0, pitch=0.7, distance=8.0)
        vp = cam.view_proj(640, 360)
        hit = pick_ground(vp, 320, 180, 640, 360, sim.terrain, sim.obstacles)
        assert hit is not None
        ground = height_at(sim.terrain.heights, sim.terrain.size, hit[:1], hit[2:])[0]
        assert abs(hit[1] - ground) < 1e-6
        # the centre ray passes through the focus, which is above the ground: it lands beyond it
        o, d = unproject_ray(vp, 320, 180, 640, 360)
        v = cam.focus - o
        assert np.linalg.norm(v - np.dot(v, d) * d) < 1e-6
        assert np.linalg.norm(hit - o) > np.linalg.norm(cam.focus - o)
    finally:
        sim.close()


def test_scene_instances_cover_every_bone_and_foot():
    from arakne.game.render import scene

    sim = Simulation(load_level("playground"))
    try:
        solid, overlay = scene.build(sim, 0.0, show_gizmos=True)
        c = sim.crowd
        assert len(solid["limb"]) == int(c.nbones.sum())
        assert all(len(v) == 0 or v.shape[1] == 20 for v in solid.values())
        assert len(overlay["tube"]) > 0 and np.isfinite(overlay["tube"]).all()
        _, none = scene.build(sim, 0.0, show_gizmos=False)
        assert all(len(v) == 0 for v in none.values())
    finally:
        sim.close()


# -- real frames ------------------------------------------------------------------------

W, H = 480, 270


@pytest.fixture(scope="module")
def view():
    yield from offscreen_view(W, H)


def _frame(view, sim, cam):
    view.renderer.draw(sim, cam, W, H, fbo=view.target.fbo)
    return view.read().astype(int)


def _shift_spiders(sim, dx):
    c = sim.crowd
    for name in ("pos", "handle", "target_pos", "pole"):
        getattr(c, name)[:, 0] += dx
    c.joints[..., 0] += dx


def test_spider_is_drawn_where_the_projection_says(view):
    sim = Simulation(load_level("playground"))
    try:
        for _ in range(30):
            sim.step(1 / 60)
        c = sim.crowd
        cam = OrbitCamera(focus=c.pos[0] + [1.5, 0.0, 1.0], yaw=float(c.yaw[0]) + math.pi + 0.4,
                          pitch=0.6, distance=7.0)
        with_spider = _frame(view, sim, cam)
        xy, _, front = project(cam.view_proj(W, H), c.pos[:1], W, H)
        x, y = (int(round(v)) for v in xy[0])
        assert front[0] and 5 <= x < W - 5 and 5 <= y < H - 5
        _shift_spiders(sim, 500.0)
        without = _frame(view, sim, cam)
        _shift_spiders(sim, -500.0)
        patch = np.abs(with_spider[y - 2:y + 3, x - 2:x + 3] - without[y - 2:y + 3, x - 2:x + 3]).mean()
        assert patch > 40, f"the body is not at its projected pixel ({x}, {y}): mean difference {patch:.1f}"
        r, g, b = with_spider[y, x]
        assert not (g > r + 20 and g > b), f"pixel at the body is ground-green {with_spider[y, x]}"
        r0, g0, b0 = without[y, x]
        assert g0 > r0, "without the spider the pixel shows the green plane"
        # far from the spider nothing changes (the spider, not the frame, moved)
        assert np.abs(with_spider[:20, :20] - without[:20, :20]).max() <= 2
    finally:
        sim.close()


def test_terrain_mesh_follows_the_terrain_version(view):
    sim = Simulation(load_level("procedural"))
    try:
        cam = OrbitCamera(focus=sim.crowd.pos[0].copy(), distance=12.0)
        a = _frame(view, sim, cam)
        n = view.renderer.terrain_rebuilds
        b = _frame(view, sim, cam)
        assert view.renderer.terrain_rebuilds == n  # unchanged version: no rebuild
        v0 = sim.terrain.version
        sim.terrain.seed = 1234
        sim.terrain.dirty = True
        sim.step(1 / 60)
        assert sim.terrain.version == v0 + 1
        c = _frame(view, sim, cam)
        assert view.renderer.terrain_rebuilds == n + 1
        assert np.abs(a - b).max() <= 2 < np.abs(a - c).mean() + 3
    finally:
        sim.close()


def test_obstacle_mesh_follows_in_place_edits(view):
    from arakne.systems.ground_data import changed

    sim = Simulation(load_level("playground"))
    try:
        cam = OrbitCamera(focus=sim.crowd.pos[0].copy(), distance=12.0)
        _frame(view, sim, cam)
        n = view.renderer.obstacle_rebuilds
        _frame(view, sim, cam)
        assert view.renderer.obstacle_rebuilds == n  # unchanged: no rebuild
        sim.obstacles.boxes[0, 1] += 0.5  # edited in place, no version bump: the content key sees it
        _frame(view, sim, cam)
        assert view.renderer.obstacle_rebuilds == n + 1
        changed(sim.obstacles)  # a bump alone rebuilds too
        _frame(view, sim, cam)
        assert view.renderer.obstacle_rebuilds == n + 2
    finally:
        sim.close()


def test_gizmos_draw_the_arrive_circles(view):
    sim = Simulation(load_level("playground"), target=(0.0, -10.0))
    try:
        c = sim.crowd
        cam = OrbitCamera(focus=np.array([0.0, 0.0, -10.0]), yaw=0.0, pitch=1.2, distance=12.0)
        plain = _frame(view, sim, cam)
        view.renderer.draw(sim, cam, W, H, fbo=view.target.fbo, gizmos=True)
        giz = view.read().astype(int)
        # a point on the slow-down circle (yellow) and on the stop circle (red)
        vp = cam.view_proj(W, H)
        for radius, want in ((float(c.slow_distance[0]), "yellow"), (float(c.stop_distance[0]), "red")):
            pts = np.array([[radius * math.sin(a), 0.05, -10.0 + radius * math.cos(a)]
                            for a in np.linspace(0, 2 * math.pi, 16, endpoint=False)])
            xy, _, _ = project(vp, pts, W, H)
            found = 0
            for px, py in xy.round().astype(int):
                if not (1 <= px < W - 1 and 1 <= py < H - 1):
                    continue
                patch = giz[py - 1:py + 2, px - 1:px + 2].reshape(-1, 3)
                if want == "yellow":
                    ok = ((patch[:, 0] > 200) & (patch[:, 1] > 170) & (patch[:, 2] < 120)).any()
                else:
                    ok = ((patch[:, 0] > 200) & (patch[:, 1] < 110) & (patch[:, 2] < 110)).any()
                found += bool(ok)
            assert found >= 8, f"{want} circle of radius {radius} not drawn ({found}/16)"
        assert np.abs(plain - giz).max() > 100
    finally:
        sim.close()


# -- the render command -------------------------------------------------------------------

@pytest.mark.slow
def test_render_png_has_the_requested_size(tmp_path):
    from PIL import Image

    out = tmp_path / "p.png"
    proc = run_cli("render", "playground", "--out", str(out), "--size", "320x180", "--frames", "20")
    skip_if_no_gl(proc)
    assert proc.returncode == 0, proc.stderr
    with Image.open(out) as im:
        assert im.format == "PNG" and im.size == (320, 180)
        px = np.asarray(im.convert("RGB")).astype(int)
    assert px.std() > 10  # a picture, not a blank frame


@pytest.mark.slow
def test_render_gif_has_exactly_the_requested_frames(tmp_path):
    from PIL import Image

    out = tmp_path / "walk.gif"
    proc = run_cli("render", "playground", "--out", str(out), "--size", "160x90", "--frames", "40")
    skip_if_no_gl(proc)
    assert proc.returncode == 0, proc.stderr
    with Image.open(out) as im:
        assert im.format == "GIF" and im.size == (160, 90)
        assert im.n_frames == 40


def test_gif_frames_are_never_merged(tmp_path):
    from PIL import Image

    from arakne.game.offscreen import save_gif

    still = np.zeros((8, 8, 3), np.uint8) + 90
    path = tmp_path / "still.gif"
    save_gif([still] * 5, str(path), 33)
    with Image.open(path) as im:
        assert im.n_frames == 5


@pytest.mark.parametrize("out, message", [("picture.jpg", "expected a .png"),
                                          ("no/such/folder/p.png", "folder does not exist")])
def test_render_bad_out_is_a_user_error(tmp_path, out, message):
    proc = run_cli("render", "playground", "--out", str(tmp_path / out))
    assert proc.returncode == 2
    assert proc.stderr.startswith("error: ") and message in proc.stderr
    assert "Traceback" not in proc.stderr


def test_render_unknown_level_is_a_user_error(tmp_path):
    proc = run_cli("render", "no-such-level", "--out", str(tmp_path / "x.png"))
    assert proc.returncode == 2 and proc.stderr.startswith("error: ")


# -- mods on screen: footprints, disabled systems in the HUD ------------------------------

FOOTPRINTS_MOD = ROOT / "mods" / "footprints.py"
BOOM_MOD = ("class Boom:\n"
            "    def process(self, dt):\n"
            "        raise RuntimeError('kaput')\n"
            "def setup(pipeline):\n"
            "    pipeline.add(Boom(), name='boom', after='gait')\n")


def _mod_sim(*paths, level="playground"):
    from arakne.game.mods import load, setups

    return Simulation(load_level(level), setups=setups(load([str(p) for p in paths], entry_points=False)))


def _marks(sim):
    sim.activate()
    return sim.pipeline.get("footprints").marks()


def test_footprint_decals_one_row_per_mark_and_none_without_the_mod():
    from arakne.game.render import scene

    sim = _mod_sim(FOOTPRINTS_MOD)
    try:
        assert scene.footprints(sim).shape == (0, 20)  # the system is there, no marks yet
        for _ in range(120):
            sim.step(1 / 60)
        pos, alpha = _marks(sim)
        rows = scene.footprints(sim)
        assert len(pos) > 0 and rows.shape == (len(pos), 20) and np.isfinite(rows).all()
        centres = rows[:, 12:15]  # the matrix's translation column
        # just above the ground (raised along the surface normal: a ramp's tilts it a little)
        assert np.linalg.norm(centres - pos, axis=1).max() < 0.03
        assert np.all(centres[:, 1] > pos[:, 1] + 0.005)
        assert np.allclose(rows[:, 19], alpha * scene.FOOTPRINT_STRENGTH, atol=1e-6)  # fading opacity
        assert np.all(np.diff(rows[:, 19]) >= -1e-6)  # oldest (faintest) first, like marks()
        sim.disabled["footprints"] = "RuntimeError: test"
        assert scene.footprints(sim) is None  # a disabled system's frozen marks are not drawn
    finally:
        sim.close()
    plain = Simulation(load_level("playground"))
    try:
        for _ in range(30):
            plain.step(1 / 60)
        assert scene.footprints(plain) is None
    finally:
        plain.close()


def test_footprints_of_a_processor_with_marks_only():
    from arakne.game.render import scene

    class Marks:
        def process(self, dt):
            pass

        def marks(self):
            return np.array([[1.0, 0.0, 2.0], [-1.0, 0.0, 3.0]]), np.array([0.25, 1.0])

    sim = Simulation(load_level("playground"))
    try:
        sim.pipeline.add(Marks(), name="footprints", after="gait")
        rows = scene.footprints(sim)
        assert rows.shape == (2, 20)
        assert np.allclose(rows[:, [12, 14]], [[1.0, 2.0], [-1.0, 3.0]])
        assert np.allclose(rows[:, 19], np.array([0.25, 1.0]) * scene.FOOTPRINT_STRENGTH)
    finally:
        sim.close()


def test_footprints_are_drawn_where_the_marks_are(view):
    sim = _mod_sim(FOOTPRINTS_MOD)
    try:
        for _ in range(150):
            sim.step(1 / 60)
        pos, alpha = _marks(sim)
        assert len(pos) > 4
        c = sim.crowd
        cam = OrbitCamera(focus=c.pos[0].copy(), yaw=float(c.yaw[0]) + math.pi, pitch=1.25, distance=8.0)
        with_marks = _frame(view, sim, cam)
        r = view.renderer
        assert r.footprint_instances == len(pos) == r.decals.instances  # one batch, every mark
        sim.pipeline.remove("footprints")
        without = _frame(view, sim, cam)
        assert r.footprint_instances == 0 and r.decals.instances == 0
        # the decals only ever darken the picture ...
        assert (with_marks <= without + 3).all()
        # ... and do so at the projected marks (those clear of the spider's legs)
        xy, _, front = project(cam.view_proj(W, H), pos, W, H)
        darker, seen = 0, 0
        for (x, y), ok in zip(xy.round().astype(int), front):
            if not (ok and 2 <= x < W - 2 and 2 <= y < H - 2):
                continue
            seen += 1
            d = (without[y - 1:y + 2, x - 1:x + 2] - with_marks[y - 1:y + 2, x - 1:x + 2]).sum(axis=2).mean()
            darker += d > 30
        assert seen >= 4 and darker >= seen // 2, f"{darker}/{seen} marks darken the ground"
        # nothing else changed: far from every mark the two frames agree
        far = np.ones((H, W), bool)
        for x, y in xy.round().astype(int):
            far[max(y - 12, 0):y + 13, max(x - 12, 0):x + 13] = False
        assert np.abs(with_marks - without)[far].max() <= 3
    finally:
        sim.close()


def test_hud_names_the_disabled_system_and_its_mod(tmp_path):
    from arakne.game.play import Game

    class NoDraw:
        samples = 0

        def draw(self, *a, **kw):
            pass

    mod = tmp_path / "boom.py"
    mod.write_text(BOOM_MOD)
    sim = _mod_sim(mod)
    try:
        g = Game(sim, NoDraw(), 1280, 720)
        g.frame(2 / 60 + 1e-6)
        assert list(sim.disabled) == ["boom"]
        text = [str(line[0]) if isinstance(line, tuple) else "".join(t for t, _ in line)
                for line in g.status_lines()]
        hits = [i for i, t in enumerate(text) if t.startswith("disabled: system 'boom' (mod ")]
        assert len(hits) == 1, text
        shown = " ".join(text[hits[0]:hits[0] + 2])  # a long mod path puts the reason on a second line
        assert "boom.py" in shown and "RuntimeError: kaput" in shown
        assert all(len(t) <= 96 for t in text)
    finally:
        sim.close()


def test_hud_short_disabled_line_reads_like_describe():
    from arakne.game.play import disabled_lines

    class P:
        def describe(self, name):
            return f"system {name!r} (mod boom.py)"

    assert disabled_lines(P(), "boom", "RuntimeError: kaput") == [
        "disabled: system 'boom' (mod boom.py): RuntimeError: kaput"]


def test_hud_panel_drawn_shows_the_disabled_system(view, tmp_path):
    from arakne.game.play import Game

    mod = tmp_path / "boom.py"
    mod.write_text(BOOM_MOD)
    sim = _mod_sim(mod)
    try:
        g = Game(sim, view.renderer, W, H)
        g.frame(2 / 60 + 1e-6, fbo=view.target.fbo)
        panel = repr(view.renderer.hud.status.key)  # the lines the status panel was drawn from
        assert "disabled: system 'boom' (mod " in panel and "kaput" in panel
    finally:
        sim.close()


@pytest.mark.slow
def test_render_command_draws_footprints_and_warns_about_disabled_systems(tmp_path):
    from PIL import Image

    boom = tmp_path / "boom.py"
    boom.write_text(BOOM_MOD)
    out, plain = tmp_path / "f.png", tmp_path / "plain.png"
    proc = run_cli("render", "playground", "--out", str(out), "--size", "320x180", "--frames", "120",
                   "--mod", str(FOOTPRINTS_MOD), "--mod", str(boom))
    skip_if_no_gl(proc)
    assert proc.returncode == 0, proc.stderr
    warnings = [l for l in proc.stderr.splitlines() if l.startswith("warning: ")]
    assert warnings == [f"warning: system 'boom' (mod {boom}) was disabled: RuntimeError: kaput"]
    assert "warning" not in proc.stdout
    proc = run_cli("render", "playground", "--out", str(plain), "--size", "320x180", "--frames", "120")
    assert proc.returncode == 0, proc.stderr
    with Image.open(out) as a, Image.open(plain) as b:
        pa, pb = np.asarray(a.convert("RGB")).astype(int), np.asarray(b.convert("RGB")).astype(int)
    assert (pb - pa).sum(axis=2).max() > 60  # dark marks on the ground


def test_gif_frames_keep_real_time_and_show_through_what_did_not_change(tmp_path):
    from PIL import Image

    from arakne.game.offscreen import GIF_DT, GIF_FRAME_MS, STEPS_PER_GIF_FRAME, save_gif

    assert GIF_FRAME_MS == round(1000 * GIF_DT * STEPS_PER_GIF_FRAME) and GIF_FRAME_MS % 10 == 0
    rng = np.random.default_rng(0)
    base = rng.integers(0, 255, (60, 80, 3), dtype=np.uint8)
    base[:4] = 0  # black is in the first picture, so in the animation's palette
    moved = base.copy()
    moved[10:20, 10:20] = 0
    path = tmp_path / "delta.gif"
    save_gif([base, moved, moved, base], str(path), GIF_FRAME_MS)
    with Image.open(path) as im:
        assert im.n_frames == 4 and im.info["duration"] == GIF_FRAME_MS
        shown = []
        for k in range(4):
            im.seek(k)
            shown.append(np.asarray(im.convert("RGB")).astype(int))
    assert np.abs(shown[1][10:20, 10:20]).max() < 40  # the change is drawn
    assert np.array_equal(shown[0], shown[3]) and np.array_equal(shown[1], shown[2])


def test_a_gif_too_big_for_memory_is_refused_before_rendering():
    proc = run_cli("render", "playground", "--out", "/tmp/never.gif", "--frames", "200", "--size", "7680x4320")
    assert proc.returncode == 2 and proc.stderr.startswith("error: --frames: a GIF of 200 frames")
    assert "GB" in proc.stderr and proc.stderr.count("\n") == 1
