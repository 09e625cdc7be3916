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

DT = 1.0 / 60.0
TARGET_FPS = 60
MAX_CATCH_UP = 5          # steps per displayed frame at most (then the sim slows down)
MAX_FRAME_TIME = 0.25     # a longer hitch is not caught up


def install_render_slot(sim) -> None:
    """Give the pipeline its ``render`` stage (a no-op slot) and hand it to esper."""
    from arakne.game.render_slot import RenderSlot

    if "render" not in sim.pipeline:
        sim.pipeline.add(RenderSlot(), name="render")
    sim.activate()
    sim.pipeline.install()


class Game:
    """The demo's state around one :class:`~game.world.Simulation`: camera, flags, HUD.

    Drive it with :meth:`frame` (events, steps, camera, draw); the window
    loop in :func:`play` and the tests and benchmark all do.
    """

    def __init__(self, sim, renderer, width: int, height: int, *, trace=None,
                 max_frames: int | None = None, title: str = "Arakne"):
        from arakne.game.input import Input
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

    # -- services used by input.apply ------------------------------------------------
    def notify(self, text: str, seconds: float = 2.5) -> None:
        self.toast = (text, time.monotonic() + seconds)

    def pick(self, x: float, y: float):
        """Ground point under pixel (x, y) as last drawn, or None (sky)."""
        from arakne.game.render.picking import pick_ground

        vp = self.camera.view_proj(self.width, self.height)
        return pick_ground(vp, x, y, self.width, self.height, self.sim.terrain, self.sim.obstacles)

    def resize(self, width: int, height: int) -> None:
        self.width, self.height = max(int(width), 1), max(int(height), 1)

    # -- the frame ---------------------------------------------------------------------
    def handle(self, events) -> None:
        from arakne.game.input import apply

        apply(self, self.input.translate(events))

    def done(self) -> bool:
        return self.quit or (self.max_frames is not None and self.sim.frame >= self.max_frames)

    def step(self) -> None:
        self.sim.step(DT, isolate=True)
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
            self.selected = min(self.selected, c.n_spiders - 1)
            self.camera.follow(c.pos[self.selected], real_dt)
            if c.climb[self.selected]:
                self.camera.face(c.up[self.selected], real_dt)

    def frame(self, real_dt: float, events=(), fbo: int = 0) -> None:
        """One displayed frame: input, steps, camera, one draw."""
        self.handle(events)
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
            if bool(c.blocked[s]):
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
        for name, why in sorted(sim.disabled.items()):
            lines.extend((text, BAD) for text in disabled_lines(sim.pipeline, name, why))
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
        from OpenGL import GL
        from PIL import Image

        from arakne.game.render.gl import read_pixels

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


def make_renderer(quality: str = "auto", hud_size: int = 18):
    """A :class:`Renderer` for the current context; GL failures become UserErrors."""
    from arakne.game.errors import UserError
    from arakne.game.render.gl import GLError
    from arakne.game.render.renderer import Renderer

    try:
        return Renderer(quality, hud_size=hud_size)
    except GLError as exc:
        raise UserError(None, None, f"cannot open an OpenGL window: {exc}") from None
    except Exception as exc:  # noqa: BLE001 - PyOpenGL raises its own error types
        raise UserError(None, None, f"cannot open an OpenGL window: {type(exc).__name__}: {exc}") from None


def play(args) -> int:
    """The demo window (``arakne play``); returns the exit status."""
    from arakne.game.cli import _load_mods, _open_out
    from arakne.game.level import load_level
    from arakne.game.render.window import open_window
    from arakne.game.trace import TraceWriter
    from arakne.game.world import Simulation

    level = load_level(args.level)
    setups = _load_mods(args)
    trace_stream = _open_out(args.trace, "--trace") if getattr(args, "trace", None) else None
    trace = TraceWriter(trace_stream) if trace_stream else None
    sim = None
    try:
        sim = Simulation(level, pairs=getattr(args, "pairs", None), target=getattr(args, "target", None),
                         setups=setups)
        install_render_slot(sim)
        width, height = getattr(args, "size", None) or (1280, 720)
        title = f"Arakne \u2014 {level.name}"
        open_window((width, height), title, samples=0)
        import pygame

        game = Game(sim, make_renderer(), width, height, trace=trace,
                    max_frames=getattr(args, "frames", None), title=title)
        clock = pygame.time.Clock()
        clock.tick()
        while True:
            real_dt = clock.tick(TARGET_FPS) / 1000.0
            game.frame(real_dt, pygame.event.get())
            pygame.display.flip()
            if game.done():
                break
        return 0
    finally:
        if trace_stream is not None:
            trace_stream.close()
        if sim is not None:
            sim.close()
        if "pygame" in sys.modules:
            sys.modules["pygame"].quit()
