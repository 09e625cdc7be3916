"""A tiny game that adopts Arakne: your world, your heightmap, spiders where you click.

    python examples/spider_garden.py            # a window (top view)
    python examples/spider_garden.py --frames 300 --headless   # what the test runs

Left click: a spider appears there and walks to the next click (right click).
Space: the oldest spider leaves.  Each footfall draws a dust puff and plays a
click.  Esc quits.
"""

from __future__ import annotations

import argparse
import os
from dataclasses import dataclass

import esper
import numpy as np
import pygame

import arakne

SIZE = 24.0  # the terrain square (m)
SCREEN = 600  # pixels
SCALE = SCREEN / SIZE


@dataclass
class Puff:
    """Dust where a foot landed (the game's own component)."""

    x: float
    z: float
    age: float = 0.0


@dataclass
class Monster:
    """The game's own data on the entity that carries a spider's body."""

    name: str


class PuffFader(esper.Processor):
    """The game's own processor: ages and removes the dust puffs."""

    def process(self, dt: float = 1 / 60) -> None:
        for ent, puff in esper.get_component(Puff):
            puff.age += dt
            if puff.age > 0.6:
                esper.delete_entity(ent)


def my_heightmap(n: int = 96) -> np.ndarray:
    """The game's ground: two hills and a dip (row = z, column = x)."""
    x = np.linspace(-SIZE / 2, SIZE / 2, n)
    X, Z = np.meshgrid(x, x)
    return (0.8 * np.exp(-((X - 5) ** 2 + (Z - 4) ** 2) / 12) + 0.6 * np.exp(-((X + 6) ** 2 + Z**2) / 8)
            - 0.4 * np.exp(-((X - 1) ** 2 + (Z + 6) ** 2) / 10))


def click_sound() -> "pygame.mixer.Sound | None":
    try:
        pygame.mixer.init()
    except pygame.error:
        return None  # no audio device: silent
    t = np.arange(int(0.02 * 22050)) / 22050
    wave = (np.sin(2 * np.pi * 1800 * t) * np.exp(-t * 300) * 8000).astype(np.int16)
    channels = (pygame.mixer.get_init() or (0, 0, 1))[2]
    return pygame.sndarray.make_sound(np.repeat(wave[:, None], channels, axis=1).copy())


def to_screen(x: float, z: float) -> tuple[int, int]:
    return int((x + SIZE / 2) * SCALE), int((SIZE / 2 - z) * SCALE)


def to_world(px: int, py: int) -> tuple[float, float]:
    return px / SCALE - SIZE / 2, SIZE / 2 - py / SCALE


class Game:
    def __init__(self) -> None:
        esper.switch_world("garden")  # the game's world
        esper.add_processor(PuffFader(), priority=-10)  # after Arakne's stages
        level = arakne.parse_level({"format": 1, "name": "Garden", "spiders": [],
                                    "terrain": {"kind": "heightmap", "size": SIZE, "heights": my_heightmap()},
                                    "obstacles": [{"shape": "box", "center": [-3, 0.4, 6], "size": [2, 0.8, 2]}]})
        self.sim = arakne.Simulation(level, context="garden")
        self.spiders: list[int] = []  # ids, oldest first
        self.sound = click_sound()
        self.footfalls = 0
        esper.set_handler("arakne_footfall", self.on_footfall)  # kept weakly: self stays alive

    def on_footfall(self, sim, sid, leg, position) -> None:
        self.footfalls += 1
        esper.create_entity(Puff(float(position[0]), float(position[2])))
        if self.sound is not None:
            self.sound.play()

    def spawn_at(self, x: float, z: float) -> None:
        if abs(x) > SIZE / 2 - 1 or abs(z) > SIZE / 2 - 1:
            return
        monster = esper.create_entity(Monster(f"spider {len(self.spiders)}"))
        self.spiders.append(self.sim.spawn({"position": [x, z], "legs": {"pairs": 3}}, entity=monster))

    def send_all(self, x: float, z: float) -> None:
        for sid in self.spiders:
            self.sim.set_target(sid, (x, z))

    def despawn_oldest(self) -> None:
        if self.spiders:
            self.sim.despawn(self.spiders.pop(0))

    def draw(self, screen) -> None:
        screen.fill((40, 60, 40))
        for _, puff in esper.get_component(Puff):
            r = int(4 + 20 * puff.age)
            pygame.draw.circle(screen, (150, 140, 110), to_screen(puff.x, puff.z), r, 1)
        for _, leg in esper.get_component(arakne.Leg):
            pts = [to_screen(p[0], p[2]) for p in leg.joints]
            pygame.draw.lines(screen, (20, 20, 20), False, pts, 2)
        for _, (body, _monster) in esper.get_components(arakne.Body, Monster):
            pygame.draw.circle(screen, (200, 60, 40), to_screen(body.position[0], body.position[2]), 10)

    def close(self) -> None:
        self.sim.close()
        esper.switch_world("default")
        esper.delete_world("garden")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=0, help="stop after N frames (0: until Esc)")
    ap.add_argument("--headless", action="store_true", help="no window (offscreen video, no audio)")
    args = ap.parse_args(argv)
    if args.headless:
        os.environ.setdefault("SDL_VIDEODRIVER", "offscreen")
        os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
    pygame.init()
    screen = pygame.display.set_mode((SCREEN, SCREEN))
    pygame.display.set_caption("Arakne garden: click to spawn, right click to send, space to despawn")
    clock = pygame.time.Clock()
    game = Game()
    frame = 0
    try:
        running = True
        while running:
            for ev in pygame.event.get():
                if ev.type == pygame.QUIT or (ev.type == pygame.KEYDOWN and ev.key == pygame.K_ESCAPE):
                    running = False
                elif ev.type == pygame.MOUSEBUTTONDOWN and ev.button == 1:
                    game.spawn_at(*to_world(*ev.pos))
                elif ev.type == pygame.MOUSEBUTTONDOWN and ev.button == 3:
                    game.send_all(*to_world(*ev.pos))
                elif ev.type == pygame.KEYDOWN and ev.key == pygame.K_SPACE:
                    game.despawn_oldest()
            esper.process(1 / 60)  # Arakne's stages and the game's processors, one frame
            game.draw(screen)
            pygame.display.flip()
            frame += 1
            if args.frames and frame >= args.frames:
                running = False
            if not args.headless:
                clock.tick(60)
    finally:
        print(f"frames {frame} spiders {len(game.spiders)} footfalls {game.footfalls}")
        game.close()
        pygame.quit()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
