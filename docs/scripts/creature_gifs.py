"""Animate each creature of the menagerie alone on its hills: docs/img/creature_NAME.gif.

Run from the checkout with a GL context (``SDL_VIDEODRIVER=offscreen python docs/scripts/creature_gifs.py``).
Each GIF is 3 s (75 pictures of 40 ms), after 1 s of walking, seen by a still camera (a still
background keeps the file small: only what moves is written again).
"""

import json
import math
from pathlib import Path

from arakne.game.level import load_level, parse_level
import numpy as np

from arakne.game.offscreen import GIF_DT, GIF_FRAME_MS, STEPS_PER_GIF_FRAME, GifFrames, Offscreen
from arakne.game.render.camera import OrbitCamera
from arakne.game.render.hud import DIM, WHITE
from arakne.game.render.renderer import fit_distance
from arakne.game.world import Simulation

NAMES = ["ant", "crab", "centipede", "quadruped", "biped"]  # the menagerie's spiders, in order
SIZE = (400, 260)
PICTURES = 75
LEAD_IN = 50  # sim steps of GIF_DT before the first picture
OUT = Path(__file__).resolve().parents[1] / "img"


def main() -> None:
    data = json.loads(json.dumps(load_level("menagerie").model_dump(mode="json")))
    view = Offscreen(*SIZE)
    try:
        for i, name in enumerate(NAMES):
            one = dict(data, spiders=[data["spiders"][i]])
            # a first run finds where the creature walks in those 3 s; the camera frames that stretch
            sim = Simulation(parse_level(one))
            path = []
            for k in range(LEAD_IN + PICTURES * STEPS_PER_GIF_FRAME):
                sim.step(GIF_DT)
                if k >= LEAD_IN:
                    path.append(sim.crowd.pos[0].copy())
            span = fit_distance(sim.crowd)
            sim.close()
            path = np.array(path)
            travel = path[-1] - path[0]
            sim = Simulation(parse_level(one))
            for _ in range(LEAD_IN):
                sim.step(GIF_DT)
            camera = OrbitCamera()
            camera.focus = path.mean(axis=0)
            camera.yaw = math.atan2(travel[0], travel[2]) + math.radians(70.0)  # from the side, a little ahead
            camera.pitch = math.radians(20.0)
            camera.distance = 0.6 * span + 0.8 * float(np.linalg.norm(travel))
            caption = [[("Arakne", WHITE), (f"  {name}", DIM)]]
            frames = GifFrames()
            for _ in range(PICTURES):
                for _ in range(STEPS_PER_GIF_FRAME):
                    sim.step(GIF_DT, isolate=True)
                view.renderer.draw(sim, camera, view.width, view.height, fbo=view.target.fbo, corner=caption)
                frames.add(view.read())
            out = OUT / f"creature_{name}.gif"
            frames.save(str(out), GIF_FRAME_MS)
            print(f"{out.name}: {out.stat().st_size / 1e3:.0f} kB")
            sim.close()
    finally:
        view.close()


if __name__ == "__main__":
    main()
