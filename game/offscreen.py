"""``arakne render``: pictures and animations without a screen.

SDL's ``offscreen`` video driver (EGL) gives a hidden GL context; the scene
is drawn into a multisampled framebuffer object of the requested size, read
back with ``glReadPixels`` (flipped to top-row-first) and saved with Pillow.
"""

from __future__ import annotations

import math
import os
import sys

import numpy as np
from arakne.game.errors import UserError

PNG_FRAMES = 90       # simulated frames before the picture
GIF_FRAMES = 40       # pictures in an animation
from arakne.game.constants import DEFAULT_DT as DT  # the step of a still (as in play)
#: an animation is simulated at its own rate so that it plays in real time: two 20 ms steps
#: per 40 ms GIF frame (GIF delays count in 10 ms units, so 1/60 s frames cannot keep time)
GIF_DT = 0.02
STEPS_PER_GIF_FRAME = 2
GIF_FRAME_MS = round(1000 * GIF_DT * STEPS_PER_GIF_FRAME)
GIF_SIZE = (640, 360)  # the default size of an animation (a still: the --size default)
#: most bytes of pictures an animation may hold in memory (one byte a pixel once quantized)
GIF_MEMORY_LIMIT = 2 * 1024 ** 3
TRANSPARENT = 255  # the palette entry of "unchanged since the last frame"


def _check_out(path: str) -> str:
    ext = os.path.splitext(path)[1].lower()
    if ext not in (".png", ".gif"):
        raise UserError(path, None, "--out: expected a .png or .gif file name", got=ext or path)
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise UserError(path, None, "--out: folder does not exist")
    if os.path.isdir(path):
        raise UserError(path, None, "--out: is a folder")
    return ext


class Offscreen:
    """A hidden GL context, a renderer and a framebuffer of ``width`` x ``height``."""

    def __init__(self, width: int, height: int, quality: str = "high"):
        from arakne.game.render.window import open_window, use_offscreen_driver

        use_offscreen_driver()
        self.width, self.height = int(width), int(height)
        open_window((64, 64), "Arakne (offscreen)", hidden=True, resizable=False, samples=0)
        from arakne.game.commands.common import make_renderer
        from arakne.game.render.gl import GLError, RenderTarget

        self.renderer = make_renderer(quality, hud_size=int(max(11, min(22, round(self.height / 30)))))
        try:
            self.target = RenderTarget(self.width, self.height, self.renderer.samples)
        except GLError:
            self.target = RenderTarget(self.width, self.height, 0)

    def read(self) -> np.ndarray:
        return self.target.read()

    def close(self) -> None:
        from arakne.game.render.window import close_window

        close_window()


def focus_point(crowd) -> np.ndarray:
    """What the camera looks at: the spider, or the middle of a group of spiders."""
    return crowd.pos[0].copy() if crowd.n_spiders == 1 else crowd.pos.mean(axis=0)


def still_camera(camera, crowd, s: int = 0) -> None:
    """A three-quarter view from behind the spider (or above a group), framing its surroundings."""
    from arakne.game.render.renderer import fit_distance, frame_camera

    frame_camera(camera, crowd, s)
    camera.yaw += math.radians(35.0)
    camera.pitch = math.radians(30.0)
    camera.distance = fit_distance(crowd, s)
    if crowd.n_spiders > 1:
        centre = focus_point(crowd)
        reach = np.linalg.norm((crowd.handle - centre)[:, [0, 2]], axis=1).max(initial=1.0)
        camera.focus = centre
        camera.yaw = math.radians(200.0)
        camera.pitch = math.radians(42.0)
        camera.distance = float(np.clip(1.15 * reach / math.tan(0.5 * camera.fovy) + 2.0, 6.0, 60.0))


def _caption(sim) -> list:
    from arakne.game.render.hud import DIM, WHITE

    return [[("Arakne", WHITE), (f"  {sim.level.name}   t {sim.t:5.2f} s", DIM)]]


def render_frames(sim, view: Offscreen, frames: int, steps: int, camera=None, dt: float = DT):
    """Yield ``frames`` pictures (h, w, 3) uint8, stepping ``steps`` sim frames of ``dt`` before each."""
    from arakne.game.render.camera import OrbitCamera

    if camera is None:
        camera = OrbitCamera()
        still_camera(camera, sim.crowd)
    for _ in range(frames):
        for _ in range(steps):
            sim.step(dt, isolate=True)
        if sim.crowd.n_spiders == 1:  # a group is framed once: a still camera keeps the frames small
            camera.follow(focus_point(sim.crowd), steps * dt)
            if sim.crowd.climb[0]:
                camera.face(sim.crowd.up[0], steps * dt)
        view.renderer.draw(sim, camera, view.width, view.height, fbo=view.target.fbo, corner=_caption(sim))
        yield view.read()


class GifFrames:
    """An animation's frames, quantized as they come: one palette for the whole animation.

    The palette (255 colours, median cut) is taken from the first picture,
    which shows the whole scene; every picture is mapped to it without
    dithering, so the terrain's smooth shading stays clean and compresses
    well.  Entry 255 is transparent: a pixel that did not change since the
    last frame is left to show through, which is most of them.
    """

    def __init__(self):
        self.frames: list = []
        self.palette = None
        self._previous = None
        self._written = None

    def add(self, picture: np.ndarray) -> None:
        from PIL import Image

        img = Image.fromarray(picture, "RGB")
        if self.palette is None:
            self.palette = img.quantize(colors=255, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
        data = np.asarray(img.quantize(palette=self.palette, dither=Image.Dither.NONE))
        if self._previous is None:
            frame = data
        else:
            # what did not change is left transparent: the frame below shows through (disposal 1),
            # and long runs of one index cost LZW almost nothing
            frame = np.where(data == self._previous, TRANSPARENT, data).astype(np.uint8)
            if np.array_equal(frame, self._written):  # Pillow would merge the two: keep the count
                frame[-1, -1] = data[-1, -1] if frame[-1, -1] == TRANSPARENT else TRANSPARENT
        self._written = frame
        q = Image.fromarray(frame, "P")
        q.putpalette(self.palette.getpalette()[: 3 * 255] + [0, 0, 0])
        self.frames.append(q)
        self._previous = data

    def save(self, path: str, duration_ms: int) -> None:
        """Write exactly ``len(frames)`` frames of ``duration_ms`` each (10 ms units), looping."""
        if not self.frames:
            raise ValueError("no frames")
        self.frames[0].save(path, save_all=True, append_images=self.frames[1:], duration=int(duration_ms),
                            loop=0, optimize=False, disposal=1, transparency=TRANSPARENT)


def save_gif(pictures: list[np.ndarray], path: str, duration_ms: int) -> None:
    """Write ``pictures`` (h, w, 3) uint8 as a GIF of exactly ``len(pictures)`` frames."""
    frames = GifFrames()
    for pic in pictures:
        frames.add(pic)
    frames.save(path, duration_ms)


def check_gif_memory(frames: int, width: int, height: int) -> None:
    """Refuse an animation whose frames would not fit in memory (they are all kept until written)."""
    need = frames * width * height
    if need > GIF_MEMORY_LIMIT:
        raise UserError(None, "--frames", f"a GIF of {frames} frames at {width}x{height} would hold "
                        f"{need / 1024 ** 3:.1f} GB of pictures in memory (at most "
                        f"{GIF_MEMORY_LIMIT / 1024 ** 3:.0f} GB): use fewer --frames or a smaller --size",
                        got=frames)


def render_command(args) -> int:
    """``arakne render LEVEL --out FILE.png|FILE.gif [--frames N] [--size WxH]``."""
    from arakne.game.commands.common import check_target, install_render_slot, load_mods, report_failure
    from arakne.game.level import load_level
    from arakne.game.warmup import notice_if_cold
    from arakne.game.world import Simulation, SystemFailure

    ext = _check_out(args.out)
    level = load_level(args.level)
    check_target(level, getattr(args, "target", None))
    setups = load_mods(args)
    width, height = args.size or (GIF_SIZE if ext == ".gif" else (960, 540))
    if ext == ".gif":
        check_gif_memory(GIF_FRAMES if args.frames is None else int(args.frames), width, height)
    notice_if_cold()
    sim = Simulation(level, pairs=getattr(args, "pairs", None), target=getattr(args, "target", None),
                     setups=setups)
    view = None
    try:
        install_render_slot(sim)
        view = Offscreen(width, height)
        from arakne.game.render.camera import OrbitCamera

        if ext == ".png":
            n = PNG_FRAMES if args.frames is None else int(args.frames)
            for _ in range(n):
                sim.step(DT, isolate=True)
            camera = OrbitCamera()
            still_camera(camera, sim.crowd)
            (picture,) = render_frames(sim, view, 1, 0, camera)
            from PIL import Image

            try:
                Image.fromarray(picture, "RGB").save(args.out)
            except OSError as exc:
                raise UserError(args.out, None, f"--out: cannot write: {exc}") from None
            _say(f"wrote {args.out}: {width}x{height} PNG after {sim.frame} frames")
        else:
            n = GIF_FRAMES if args.frames is None else int(args.frames)
            frames = GifFrames()
            for picture in render_frames(sim, view, n, STEPS_PER_GIF_FRAME, dt=GIF_DT):
                frames.add(picture)
            try:
                frames.save(args.out, GIF_FRAME_MS)
            except OSError as exc:
                raise UserError(args.out, None, f"--out: cannot write: {exc}") from None
            size = os.path.getsize(args.out)
            _say(f"wrote {args.out}: {width}x{height} GIF, {n} frames of {GIF_FRAME_MS} ms "
                 f"({n * GIF_FRAME_MS / 1000:g} s, {sim.frame} sim steps of {GIF_DT:g} s), {size / 1e6:.1f} MB")
        for name, why in sim.disabled.items():
            print(f"warning: {sim.pipeline.describe(name)} was disabled: {why}", file=sys.stderr)
        return 0
    except SystemFailure as exc:  # a built-in stage failed: nothing to draw after it
        report_failure(sim, exc)
        return 1
    finally:
        sim.close()
        if view is not None:
            view.close()


def _say(text: str) -> None:
    """One line on stdout; a closed or full stdout is one error line (status 2), as for every command."""
    from arakne.game.cli import say

    say(text)
