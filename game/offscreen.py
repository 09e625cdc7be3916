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
STEPS_PER_GIF_FRAME = 2
DT = 1.0 / 60.0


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
        from arakne.game.play import make_renderer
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


def render_frames(sim, view: Offscreen, frames: int, steps: int, camera=None):
    """Yield ``frames`` pictures (h, w, 3) uint8, stepping ``steps`` sim frames before each."""
    from arakne.game.render.camera import OrbitCamera

    if camera is None:
        camera = OrbitCamera()
        still_camera(camera, sim.crowd)
    for _ in range(frames):
        for _ in range(steps):
            sim.step(DT, isolate=True)
        if sim.crowd.n_spiders:
            camera.follow(focus_point(sim.crowd), steps * DT)
            if sim.crowd.n_spiders == 1 and sim.crowd.climb[0]:
                camera.face(sim.crowd.up[0], steps * DT)
        view.renderer.draw(sim, camera, view.width, view.height, fbo=view.target.fbo, corner=_caption(sim))
        yield view.read()


def save_gif(pictures: list[np.ndarray], path: str, duration_ms: int) -> None:
    """Write exactly ``len(pictures)`` GIF frames (one shared palette, no merging)."""
    from PIL import Image

    if not pictures:
        raise ValueError("no frames")
    picks = [pictures[0], pictures[len(pictures) // 2], pictures[-1]]
    sample = Image.fromarray(np.concatenate(picks, axis=0), "RGB")
    palette = sample.quantize(colors=255, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
    frames = []
    previous = None
    for pic in pictures:
        q = Image.fromarray(pic, "RGB").quantize(palette=palette, dither=Image.Dither.FLOYDSTEINBERG)
        data = np.asarray(q)
        if previous is not None and np.array_equal(data, previous):
            # Pillow merges identical consecutive frames: keep the count exact by
            # nudging one corner pixel to palette entry 255 (unused by the picture)
            data = data.copy()
            data[-1, -1] = 255 if data[-1, -1] != 255 else 254
            q = Image.fromarray(data, "P")
            q.putpalette(palette.getpalette())
        frames.append(q)
        previous = np.asarray(q)
    frames[0].save(path, save_all=True, append_images=frames[1:], duration=int(duration_ms), loop=0,
                   optimize=False, disposal=1)


def render_command(args) -> int:
    """``arakne render LEVEL --out FILE.png|FILE.gif [--frames N] [--size WxH]``."""
    from arakne.game.cli import _check_target, _load_mods
    from arakne.game.level import load_level
    from arakne.game.play import install_render_slot
    from arakne.game.world import Simulation

    ext = _check_out(args.out)
    level = load_level(args.level)
    _check_target(level, getattr(args, "target", None))
    setups = _load_mods(args)
    width, height = args.size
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
            print(f"wrote {args.out}: {width}x{height} PNG after {sim.frame} frames")
        else:
            n = GIF_FRAMES if args.frames is None else int(args.frames)
            pictures = list(render_frames(sim, view, n, STEPS_PER_GIF_FRAME))
            try:
                save_gif(pictures, args.out, round(1000 * STEPS_PER_GIF_FRAME * DT))
            except OSError as exc:
                raise UserError(args.out, None, f"--out: cannot write: {exc}") from None
            print(f"wrote {args.out}: {width}x{height} GIF, {n} frames ({sim.frame} sim frames)")
        for name, why in sim.disabled.items():
            print(f"warning: {sim.pipeline.describe(name)} was disabled: {why}", file=sys.stderr)
        return 0
    finally:
        sim.close()
        if view is not None:
            view.close()
