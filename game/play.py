"""``arakne play``: the demo window.

The loop: events -> commands (``game.input``) -> fixed simulation steps
(dt = 1/60 s, an accumulator, at most :data:`MAX_CATCH_UP` steps a frame) ->
one draw -> flip, at up to 60 displayed frames a second.  The pipeline gets a
``render`` stage (a no-op :class:`~game.render_slot.RenderSlot`) so mods can
order systems against it; the drawing itself happens once per displayed frame,
after the steps, never once per step.
"""

from __future__ import annotations

import math
import os
import sys
import time

from arakne.game.commands.common import install_render_slot, make_renderer

from arakne.game.constants import DEFAULT_DT as DT
TARGET_FPS = 60
MAX_CATCH_UP = 5          # steps per displayed frame at most (then the sim slows down)
MAX_FRAME_TIME = 0.25     # a longer hitch is not caught up


class Game:
    """The demo's state around one :class:`~game.world.Simulation`: camera, flags, HUD.

    Drive it with :meth:`frame` (events, steps, camera, draw); the window
    loop in :func:`play` and the tests and benchmark all do.
    """

    def __init__(self, sim, renderer, width: int, height: int, *, trace=None,
                 max_frames: int | None = None, title: str = "Arakne", overlay=None,
                 save_path: str | None = None, watch: str | None = None, pairs: int | None = None,
                 setups=()):
        from arakne.game.input import Input
        from arakne.game.inspector.files import LevelWatcher, default_save_path
        from arakne.game.inspector.history import History
        from arakne.game.inspector.model import Inspector
        from arakne.game.render.camera import OrbitCamera
        from arakne.game.render.renderer import fit_distance, frame_camera

        self.sim = sim
        self.renderer = renderer
        self.width, self.height = int(width), int(height)
        self.trace = trace
        self.max_frames = max_frames
        self.title = title
        self.input = Input()
        self.camera = OrbitCamera()
        self.selected = 0
        if sim.crowd.n_spiders:
            frame_camera(self.camera, sim.crowd, 0)
            self.camera.distance = fit_distance(sim.crowd, 0)
        self.paused = False
        self.gizmos = False
        self.quit = False
        self.want_screenshot = False
        self.accumulator = 0.0
        self.fps = 0.0
        self.frames_drawn = 0
        self.toast: tuple[str, float] | None = None
        self.last_screenshot: str | None = None
        self._target = None
        self._fps_t0 = time.perf_counter()
        self._fps_n = 0
        #: the panel model (headless) and the plots' data; the ImGui overlay draws them when shown
        self.inspector = Inspector(sim)
        self.history = History(dt=DT)
        self.overlay = overlay
        self.show_inspector = False
        self.save_path = save_path or default_save_path(sim.level)
        self.last_save: str | None = None
        self.pairs, self.setups = pairs, tuple(setups)
        self.watcher = LevelWatcher(watch) if watch else None
        self.reload_error: str | None = None
        self._next_poll = 0.0

    # -- services used by input.apply ------------------------------------------------
    def notify(self, text: str, seconds: float = 2.5) -> None:
        self.toast = (text, time.monotonic() + seconds)

    def pick(self, x: float, y: float):
        """Ground point under pixel (x, y) as last drawn, or None (sky)."""
        from arakne.game.render.picking import pick_ground

        vp = self.camera.view_proj(self.width, self.height)
        return pick_ground(vp, x, y, self.width, self.height, self.sim.terrain, self.sim.obstacles)

    def pick_spider(self, x: float, y: float, radius: float = 28.0):
        """The spider whose body is drawn under pixel (x, y) (within ``radius`` px or its size), or None."""
        import numpy as np
        from arakne.game.render.camera import project

        c = self.sim.crowd
        if not c.n_spiders:
            return None
        vp = self.camera.view_proj(self.width, self.height)
        xy, _, front = project(vp, c.pos, self.width, self.height)
        d = np.hypot(xy[:, 0] - x, xy[:, 1] - y)
        # a body's screen size: project a point one half-length to its side
        side = c.pos + c.up * 0.0 + np.c_[0.5 * c.size[:, 2], np.zeros(len(c.pos)), np.zeros(len(c.pos))]
        xy2, _, _ = project(vp, side, self.width, self.height)
        reach = np.maximum(radius, np.hypot(*(xy2 - xy).T))
        d = np.where(front & (d <= reach), d, np.inf)
        best = int(np.argmin(d))
        return best if np.isfinite(d[best]) else None

    def toggle_inspector(self) -> None:
        if self.overlay is None:
            self.notify("inspector unavailable: " + getattr(self, "overlay_error", "no ImGui overlay"), 4.0)
            return
        self.show_inspector = not self.show_inspector

    def save_level(self) -> str | None:
        """Ctrl+S: the tuned level to ``save_path``; the HUD says where (or why not)."""
        from arakne.game.errors import UserError
        from arakne.game.inspector.files import save_level

        try:
            path = save_level(self.inspector.tuned_level(), self.save_path)
        except UserError as exc:
            self.notify(f"not saved: {exc}", 6.0)
            return None
        if self.watcher is not None and os.path.abspath(path) == os.path.abspath(self.watcher.path):
            self.watcher.forget()  # our own write: no reload
        self.last_save = path
        print(f"saved: {path}", flush=True)
        self.notify(f"level saved to {path}", 5.0)
        return path

    def poll_reload(self, force: bool = False) -> bool:
        """Reload the level file if it changed on disk; True when the game now runs the new level."""
        if self.watcher is None:
            return False
        now = time.monotonic()
        if not force and now < self._next_poll:
            return False
        self._next_poll = now + 0.4
        if not (self.watcher.changed() or force):
            return False
        from arakne.game.errors import UserError
        from arakne.game.inspector.files import reload_simulation
        from arakne.game.inspector.model import Inspector
        from arakne.game.level import load_level

        try:
            level = load_level(self.watcher.path)
            new = reload_simulation(self.sim, level, pairs=self.pairs, setups=self.setups)
        except UserError as exc:
            self.reload_error = f"reload failed, kept the last good level: {exc}"
            print(f"error: {exc}", file=sys.stderr, flush=True)
            return False
        except Exception as exc:  # noqa: BLE001 - a mod's setup may raise anything
            self.reload_error = f"reload failed, kept the last good level: {type(exc).__name__}: {exc}"
            return False
        old, self.sim = self.sim, new
        old.close()
        new.activate()
        self.reload_error = None
        self.inspector = Inspector(new)
        self.history.clear()
        self.selected = min(self.selected, max(new.crowd.n_spiders - 1, 0))
        self.notify(f"reloaded {os.path.basename(self.watcher.path)}", 3.0)
        return True

    def resize(self, width: int, height: int) -> None:
        self.width, self.height = max(int(width), 1), max(int(height), 1)

    # -- the frame ---------------------------------------------------------------------
    def handle(self, events) -> None:
        from arakne.game.input import apply

        if self.overlay is not None and self.show_inspector:
            events = [ev for ev in events if not self.overlay.feed(ev)]
        apply(self, self.input.translate(events))

    def done(self) -> bool:
        return self.quit or (self.max_frames is not None and self.sim.frame >= self.max_frames)

    def step(self) -> None:
        self.sim.step(DT, isolate=True)
        if self.sim.crowd.n_spiders:
            self.history.push(self.sim, min(self.selected, self.sim.crowd.n_spiders - 1))
        if self.trace is not None:
            self.trace.write(self.sim)

    def advance(self, real_dt: float) -> int:
        """Run the fixed steps that ``real_dt`` seconds of wall time owe; returns how many."""
        if self.paused:
            self.accumulator = 0.0
            return 0
        self.accumulator += min(max(real_dt, 0.0), MAX_FRAME_TIME)
        n = 0
        while self.accumulator >= DT and n < MAX_CATCH_UP and not self.done():
            self.step()
            self.accumulator -= DT
            n += 1
        if n == MAX_CATCH_UP:
            self.accumulator = min(self.accumulator, DT)
        return n

    def follow(self, real_dt: float) -> None:
        c = self.sim.crowd
        if c.n_spiders:
            from arakne.game.render.camera import follow_clear

            self.selected = min(self.selected, c.n_spiders - 1)
            self.camera.follow(c.pos[self.selected], real_dt)
            if c.climb[self.selected]:
                self.camera.face(c.up[self.selected], real_dt)
            follow_clear(self.camera, self.sim.terrain, self.sim.obstacles, real_dt)

    def frame(self, real_dt: float, events=(), fbo: int = 0) -> None:
        """One displayed frame: input, steps, camera, one draw."""
        self.handle(events)
        self.poll_reload()
        self.advance(real_dt)
        self.follow(real_dt)
        self.draw(fbo)

    def _msaa_target(self):
        """A multisampled framebuffer for the window when the GPU can afford it."""
        samples = getattr(self.renderer, "samples", 0)
        if not samples:
            return None
        t = self._target
        if t is None or (t.width, t.height) != (self.width, self.height):
            from arakne.game.render.gl import GLError, RenderTarget

            if t is not None:
                t.delete()
            try:
                t = self._target = RenderTarget(self.width, self.height, samples)
            except GLError:
                self.renderer.samples = 0
                t = self._target = None
        return t

    def draw(self, fbo: int = 0) -> None:
        target = self._msaa_target() if fbo == 0 else None
        self.renderer.draw(self.sim, self.camera, self.width, self.height,
                           fbo=target.fbo if target is not None else fbo,
                           gizmos=self.gizmos, status=self.status_lines(), help=self.help_lines())
        if target is not None:
            target.blit_to(0)
        if self.overlay is not None and self.show_inspector:
            from arakne.game.inspector.panel import draw_panel
            from OpenGL import GL

            GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, fbo)
            self.overlay.frame(self.width, self.height, lambda: draw_panel(self))
        self.frames_drawn += 1
        self._count_fps()
        if self.want_screenshot:
            self.want_screenshot = False
            self.save_screenshot(fbo)

    def _count_fps(self) -> None:
        self._fps_n += 1
        now = time.perf_counter()
        if now - self._fps_t0 >= 0.5:
            self.fps = self._fps_n / (now - self._fps_t0)
            self._fps_t0, self._fps_n = now, 0

    # -- HUD --------------------------------------------------------------------------
    def status_lines(self) -> list:
        from arakne.game.render.hud import BAD, DIM, GOOD, WARN, WHITE

        sim, c, s = self.sim, self.sim.crowd, self.selected
        lines = [[("Arakne", WHITE), (f"  {sim.level.name}", DIM)],
                 [(f"{self.fps:4.0f} fps", WHITE), (f"   t {int(sim.t)} s", DIM)]]
        if c.n_spiders:
            legs = int(c.leg_count[s])
            d = math.hypot(*(c.target[s] - c.pos[s, [0, 2]]))
            if s < len(c.unreachable) and bool(c.unreachable[s]):
                state = ("no way there", BAD)
            elif bool(c.blocked[s]):
                state = ("BLOCKED", BAD)
            elif c.has_target[s] and d <= float(c.stop_distance[s]) + 0.01:
                state = ("arrived", GOOD)
            elif float(c.speed[s]) > 0.02:
                state = (f"walking  {float(c.speed[s]):.1f} m/s", WHITE)
            else:
                state = ("idle", DIM)
            who = f"spider {s + 1}/{c.n_spiders}: " if c.n_spiders > 1 else ""
            lines.append([(f"{who}{legs} legs   ", WHITE), state])
        flags = []
        if self.paused:
            flags.append(("PAUSED   ", WARN))
        if self.gizmos:
            flags.append(("gizmos on", DIM))
        if flags:
            lines.append(flags)
        from arakne.systems import jit

        if jit.mode() == "python":
            lines.append(("first run: kernels compiling in the background; running them as Python (slower)", WARN))
        for name, why in sorted(sim.disabled.items()):
            lines.extend((text, BAD) for text in disabled_lines(sim.pipeline, name, why))
        if self.reload_error:
            lines.extend((text, BAD) for text in _wrap(self.reload_error))
        if self.toast is not None:
            text, until = self.toast
            if time.monotonic() < until:
                lines.append((text, GOOD))
            else:
                self.toast = None
        return lines

    def help_lines(self) -> list:
        from arakne.game.input import HELP
        from arakne.game.render.hud import DIM

        if self.width >= 1100:
            return [(HELP, DIM)]
        parts = HELP.split("   ")
        half = (len(parts) + 1) // 2
        return [("   ".join(parts[:half]), DIM), ("   ".join(parts[half:]), DIM)]

    # -- screenshots -------------------------------------------------------------------
    def save_screenshot(self, fbo: int = 0, folder: str | None = None) -> str:
        from arakne.game.render.gl import read_pixels
        from OpenGL import GL
        from PIL import Image

        GL.glBindFramebuffer(GL.GL_READ_FRAMEBUFFER, fbo)
        if fbo == 0:
            GL.glReadBuffer(GL.GL_BACK)
        pixels = read_pixels(self.width, self.height)
        stamp = time.strftime("%Y%m%d-%H%M%S")
        base = os.path.join(folder or os.getcwd(), f"arakne-{stamp}")
        path, k = base + ".png", 1
        while os.path.exists(path):
            k += 1
            path = f"{base}-{k}.png"
        Image.fromarray(pixels, "RGB").save(path)
        self.last_screenshot = path
        print(f"screenshot: {path}", flush=True)
        self.notify(f"screenshot saved: {os.path.basename(path)}")
        return path


HUD_WIDTH = 96  # characters of a HUD line at most


def _clip(text: str, width: int = HUD_WIDTH, middle: bool = False) -> str:
    """``text`` in at most ``width`` characters: cut at the end, or in the middle (paths)."""
    if len(text) <= width:
        return text
    if middle:
        head = width // 3
        return text[:head] + "..." + text[-(width - 3 - head):]
    return text[:width - 3] + "..."


def _wrap(text: str, width: int = HUD_WIDTH) -> list[str]:
    """``text`` over at most two HUD lines (the second cut at the end)."""
    if len(text) <= width:
        return [text]
    cut = text.rfind(" ", 0, width)
    cut = cut if cut > width // 2 else width
    return [text[:cut], _clip("    " + text[cut:].lstrip(), width)]


def disabled_lines(pipeline, name: str, why: str, width: int = HUD_WIDTH) -> list[str]:
    """HUD text for a system the run disabled: ``disabled: system 'NAME' (mod M): Type: message``.

    One line when it fits in ``width`` characters, else the system and its mod
    (a long path cut in the middle, keeping the file name) on one line and the
    reason on the next.
    """
    who = f"disabled: {pipeline.describe(name)}"
    text = f"{who}: {why}"
    if len(text) <= width:
        return [text]
    return [_clip(who + ":", width, middle=True), _clip("    " + why, width)]


def check_display() -> None:
    """Fail like bad input when there is no screen to open a window on (DESIGN §5).

    On Linux SDL would otherwise print a misleading line about
    ``XDG_RUNTIME_DIR`` and fall back to its invisible offscreen driver: a
    window nobody sees, forever.  An explicit ``SDL_VIDEODRIVER`` is obeyed.
    """
    from arakne.game.errors import UserError

    if os.environ.get("SDL_VIDEODRIVER") or not sys.platform.startswith("linux"):
        return
    if os.environ.get("WAYLAND_DISPLAY"):
        return
    display = os.environ.get("DISPLAY")
    if not display:
        raise UserError(None, None, "no display to open the window on: DISPLAY is not set "
                        "(run it in a desktop session; `arakne render` makes pictures without a screen)")
    os.environ["SDL_VIDEODRIVER"] = "x11"  # no Wayland probe, no silent fallback to an invisible window


def _open_display_window(size, title):
    from arakne.game.errors import UserError
    from arakne.game.render.window import open_window

    try:
        open_window(size, title, samples=0)
    except UserError as exc:
        if os.environ.get("SDL_VIDEODRIVER") == "x11" and os.environ.get("DISPLAY"):
            raise UserError(None, None, f"no display: cannot open a window on DISPLAY="
                            f"{os.environ['DISPLAY']} ({exc.message})") from None
        raise
    import pygame

    driver = pygame.display.get_driver()
    if driver in ("offscreen", "dummy") and os.environ.get("SDL_VIDEODRIVER") != driver:
        raise UserError(None, None, f"no display: SDL fell back to its invisible {driver!r} driver")


def make_overlay():
    """The ImGui overlay, or (None, why) when imgui-bundle cannot be used."""
    try:
        from arakne.game.inspector.overlay import Overlay

        return Overlay(), ""
    except Exception as exc:  # noqa: BLE001 - a missing wheel or a GL problem: play without the panel
        return None, f"{type(exc).__name__}: {exc}"


def _draw_plain_bar(width: int, height: int, fraction: float) -> None:
    """A progress bar from two scissored clears: shown before ImGui has loaded (about 1 s)."""
    from OpenGL import GL

    bar_w, bar_h = min(480, width - 40), 18
    x, y = (width - bar_w) // 2, height // 2 - bar_h // 2
    GL.glEnable(GL.GL_SCISSOR_TEST)
    for (cx, cy, cw, ch), rgb in (((x - 4, y - 4, bar_w + 8, bar_h + 8), (0.16, 0.16, 0.17)),
                                   ((x, y, max(1, int(bar_w * fraction)), bar_h), (0.90, 0.70, 0.05))):
        GL.glScissor(cx, cy, cw, ch)
        GL.glClearColor(*rgb, 1.0)
        GL.glClear(GL.GL_COLOR_BUFFER_BIT)
    GL.glDisable(GL.GL_SCISSOR_TEST)


def warm_up_with_progress(size, title: str):
    """Load the numba kernels in a thread (compiling them on the first run) behind a progress bar.

    The window is already open.  The warm-up thread starts at once; a plain
    bar is drawn before the ImGui overlay is made (importing imgui-bundle
    takes about a second), then the overlay's bar with its text.  Returns
    ``(ok, overlay, why)``: ok is False when the user closed the window
    meanwhile; overlay is None (with why) when imgui-bundle cannot be used.
    """
    import threading

    import pygame

    state = {"done": 0, "total": 1, "label": "loading", "cold": False, "error": None}

    def work():
        try:
            from arakne.game.warmup import cache_is_cold, start_behind, warm_steps
            from arakne.systems import jit

            if jit.mode() == "python":  # walk at once on the Python kernels; compile in a process behind
                start_behind()
                return
            steps = warm_steps()
            state["cold"] = cache_is_cold()
            if not state["cold"]:
                return
            state["total"] = len(steps)
            for label, run in steps:
                state["label"] = label
                run()
                state["done"] += 1
            jit.mark_complete()
        except BaseException as exc:  # noqa: BLE001 - raised again by the main thread
            state["error"] = exc

    thread = threading.Thread(target=work, name="arakne-warmup", daemon=True)
    t0 = time.perf_counter()
    thread.start()
    width, height = size
    _clear_window(width, height)
    _draw_plain_bar(width, height, 0.02)
    pygame.display.set_caption(f"{title} (starting)")
    pygame.display.flip()
    overlay, why = make_overlay()
    while thread.is_alive():
        for ev in pygame.event.get():
            if ev.type == pygame.QUIT or (ev.type == pygame.KEYDOWN and ev.key == pygame.K_ESCAPE):
                return False, overlay, why
            if ev.type == pygame.VIDEORESIZE:
                width, height = ev.w, ev.h
        _clear_window(width, height)
        elapsed = time.perf_counter() - t0
        within = min(0.9, elapsed / 4.0 - int(elapsed / 4.0))  # keeps moving inside a step
        fraction = (state["done"] + within) / state["total"]
        text = (f"first run: compiling the numba kernels ({state['label']}), {elapsed:.0f} s; "
                "cached afterwards" if state["cold"] else "loading the kernels...")
        pygame.display.set_caption(f"{title} ({fraction:.0%} compiled)" if state["cold"] else title)
        if overlay is not None:
            from arakne.game.inspector.panel import draw_progress

            overlay.frame(width, height, lambda w=width, h=height, f=fraction, t=text: draw_progress(w, h, f, t))
        else:
            _draw_plain_bar(width, height, fraction)
        pygame.display.flip()
        thread.join(0.1)  # a few frames a second: the compiler keeps the CPU
    pygame.display.set_caption(title)
    if state["error"] is not None:
        raise state["error"]
    return True, overlay, why


def _clear_window(width: int, height: int) -> None:
    from OpenGL import GL

    GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, 0)
    GL.glViewport(0, 0, width, height)
    GL.glClearColor(0.78, 0.85, 0.92, 1.0)
    GL.glClear(GL.GL_COLOR_BUFFER_BIT | GL.GL_DEPTH_BUFFER_BIT)


def play(args) -> int:
    """The demo window (``arakne play``); returns the exit status."""
    from arakne.game.commands.common import check_out_folder, load_mods, open_out, report_failure
    from arakne.game.level import load_level

    level = load_level(args.level)
    setups = load_mods(args)
    save = getattr(args, "save", None)
    if save:
        check_out_folder(save, "--save")
    check_display()
    trace_stream = open_out(args.trace, "--trace", (level.source,), binary=True) if getattr(args, "trace", None) else None
    trace = game = sim = None
    try:
        width, height = getattr(args, "size", None) or (1280, 720)
        title = f"Arakne \u2014 {level.name}"
        _open_display_window((width, height), title)  # at once: the first run compiles behind it
        import pygame

        _clear_window(width, height)
        pygame.display.flip()
        from arakne.game.trace import TraceWriter  # after the window: it imports the simulation (1.5 s cold)

        trace = TraceWriter(trace_stream) if trace_stream else None

        ok, overlay, why = warm_up_with_progress((width, height), title)
        if not ok:
            if overlay is not None:
                overlay.close()
            return 0
        from arakne.game.world import Simulation

        pairs = getattr(args, "pairs", None)
        sim = Simulation(level, pairs=pairs, target=getattr(args, "target", None), setups=setups)
        install_render_slot(sim)
        watch = args.level if os.path.isfile(args.level) else None
        game = Game(sim, make_renderer(), width, height, trace=trace,
                    max_frames=getattr(args, "frames", None), title=title, overlay=overlay,
                    save_path=save, watch=watch, pairs=pairs, setups=setups)
        game.overlay_error = why
        clock = pygame.time.Clock()
        clock.tick()
        from arakne.game.world import SystemFailure

        try:
            while True:
                real_dt = clock.tick(TARGET_FPS) / 1000.0
                game.frame(real_dt, pygame.event.get())
                pygame.display.flip()
                if game.done():
                    break
        except SystemFailure as exc:  # a built-in stage failed (a mod's is disabled and shown in the HUD)
            report_failure(game.sim, exc)
            return 1
        return 0
    finally:
        if trace_stream is not None:
            trace_stream.close()
        if game is not None:
            sim = game.sim
            if game.overlay is not None:
                game.overlay.close()
        if sim is not None:
            sim.close()
        if "pygame" in sys.modules:
            sys.modules["pygame"].quit()
