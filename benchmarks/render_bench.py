"""Render benchmark: frames per second of the ``arakne play`` loop, offscreen.

Each displayed frame does what the window does: input (none), one fixed
simulation step (dt = 1/60 s, as at 60 fps), camera follow, the full draw
(shadow pass, terrain, obstacles, spiders, sky, HUD) and a buffer swap, at
1280x720, uncapped (no frame-rate clock), on SDL's offscreen driver.

The measurement runs in a child process (the GL platform must be chosen
before OpenGL is imported).  The figure is throughput: the driver may queue
frames, so single frame times say little.  Run ``python benchmarks/render_bench.py`` for a
table, or call :func:`run`.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

LEVELS = ("playground", "procedural", "colony", "crowd:100", "swarm")
SIZE = (1280, 720)


def load(level: str):
    """A shipped level by name, or ``crowd:N``: N spiders on hills (``arakne.levels.generated.crowd_level``)."""
    from arakne.game.level import load_level, parse_level

    if level.startswith("crowd:"):
        from arakne.levels.generated import crowd_level

        return parse_level(crowd_level(int(level.split(":", 1)[1]), "noise"))
    return load_level(level)


def measure(level: str, frames: int = 300, warmup: int | None = None, size=SIZE) -> dict:
    """Run the play loop for ``frames`` frames in this process (needs a fresh process)."""
    os.environ.setdefault("SDL_VIDEODRIVER", "offscreen")
    from arakne.game.play import Game, install_render_slot, make_renderer
    from arakne.game.render.window import open_window
    from arakne.game.world import Simulation

    sim = Simulation(load(level))
    install_render_slot(sim)
    width, height = size
    open_window((width, height), "Arakne (benchmark)", hidden=True, samples=0)
    import pygame
    from OpenGL import GL

    game = Game(sim, make_renderer(), width, height)
    from arakne.game.constants import DEFAULT_DT as dt
    warmup = min(30, max(5, frames // 4)) if warmup is None else warmup
    for _ in range(warmup):
        game.frame(dt, [])
        pygame.display.flip()
    GL.glFinish()
    t0 = time.perf_counter()
    c0 = time.process_time()
    for _ in range(frames):
        game.frame(dt, [])
        pygame.display.flip()
    GL.glFinish()
    total = time.perf_counter() - t0
    cpu = time.process_time() - c0
    row = {
        "level": sim.level.name,
        "size": f"{width}x{height}",
        "frames": frames,
        "fps": round(frames / total, 1),
        "ms_per_frame": round(1000.0 * total / frames, 2),
        # CPU time of the whole process (llvmpipe's threads included) a frame: what
        # the frame costs, less dependent on how busy the machine is than wall time
        "cpu_ms_per_frame": round(1000.0 * cpu / frames, 2),
        "spiders": sim.crowd.n_spiders,
        "drawn": getattr(game.renderer, "spiders_drawn", sim.crowd.n_spiders),
        "renderer": game.renderer.gl_renderer,
        "quality": game.renderer.quality,
    }
    sim.close()
    pygame.quit()
    return row


def run(levels=LEVELS, frames: int = 300) -> list[dict]:
    """One row per level (each measured in a child process); big crowds run fewer frames."""
    rows = []
    for level in levels:
        n = frames if level not in ("swarm", "crowd:1000") else max(20, frames // 5)
        env = dict(os.environ)
        env.setdefault("SDL_VIDEODRIVER", "offscreen")
        env.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
        proc = subprocess.run([sys.executable, os.path.abspath(__file__), "--child", level,
                               "--frames", str(n)], capture_output=True, text=True, env=env,
                              timeout=600)
        line = next((l for l in reversed(proc.stdout.splitlines()) if l.startswith("{")), None)
        if proc.returncode != 0 or line is None:
            err = (proc.stderr.strip().splitlines() or ["no output"])[-1]
            rows.append({"level": level, "size": f"{SIZE[0]}x{SIZE[1]}", "error": err})
            continue
        rows.append(json.loads(line))
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--child", metavar="LEVEL", help=argparse.SUPPRESS)
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--levels", nargs="+", default=list(LEVELS))
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    if args.child:
        print(json.dumps(measure(args.child, args.frames)), flush=True)
        return 0
    rows = run(args.levels, frames=args.frames)
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    print(f"{'level':12s} {'size':>9s} {'fps':>7s} {'ms/frame':>9s}  renderer")
    for r in rows:
        if "error" in r:
            print(f"{r['level']:12s} {r['size']:>9s}  error: {r['error']}")
        else:
            print(f"{r['level']:12s} {r['size']:>9s} {r['fps']:7.1f} {r['ms_per_frame']:9.2f}  "
                  f"{r['drawn']}/{r['spiders']} spiders drawn  "
                  f"{r['renderer']} ({r['quality']})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
