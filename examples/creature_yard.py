"""A headless esper game with three creatures on its own ground, and ground that changes under them.

    python examples/creature_yard.py [--frames N]

A spider, a crab (``mover.facing: 90``: it walks sideways) and the shipped
ant walk over the game's own heightmap; a platform slides to and fro
(``set_obstacles`` every frame), a crater opens (``set_heights``), the spider
leaves half way (``despawn``), and the game counts footfalls and arrivals
through esper's own event handlers.  Only ``arakne.*`` names, esper and numpy.
"""

from __future__ import annotations

import argparse

import esper
import numpy as np

import arakne

SIZE = 30.0  # the terrain square (m)
X = np.linspace(-SIZE / 2, SIZE / 2, 65)
GROUND = 0.25 * np.sin(X[None, :] / 2.5) * np.cos(X[:, None] / 3.0)  # row = z, column = x

footfalls: dict[int, int] = {}
arrived: list[int] = []


# esper holds handlers weakly: module-level functions stay alive as long as the game
def on_footfall(sim, sid, leg, position):
    footfalls[sid] = footfalls.get(sid, 0) + 1


def on_arrived(sim, sid, target):
    arrived.append(sid)


def platform(frame: int) -> list[dict]:
    """A box sliding along x; the same index every frame, so the feet on it ride along."""
    return [{"shape": "box", "center": (6 + 2 * np.sin(frame / 60), 0.25, 0), "size": (2, 0.5, 2)}]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--frames", type=int, default=900)
    args = parser.parse_args(argv)

    esper.switch_world("yard")
    level = arakne.parse_level({"format": 1, "terrain": {"kind": "heightmap", "size": SIZE, "heights": GROUND},
                                "obstacles": platform(0), "spiders": []})  # no key: one default spider
    sim = arakne.Simulation(level, context="yard")  # Arakne's processors join the game's world
    esper.set_handler("arakne_footfall", on_footfall)
    esper.set_handler("arakne_arrived", on_arrived)

    spider = sim.spawn({"position": (6, -6), "target": (6, 6), "legs": {"pairs": 4}})  # over the platform
    # slow_distance: the arrive ramp goes as the distance squared, so a short one arrives sooner
    sim.spawn({"position": (3, -3), "target": (3, 3), "mover": {"facing": 90, "slow_distance": 1.0}})  # a crab
    ant = arakne.load_level("menagerie").spiders[0]  # the shipped ant's build
    sim.spawn({**ant.model_dump(mode="json"), "position": (-3, 4), "target": (-3, -2),
               "mover": {**ant.mover.model_dump(mode="json"), "slow_distance": 1.0}})

    crater = GROUND - 0.3 * ((X[None, :] - 3) ** 2 + (X[:, None] - 3) ** 2 < 4)
    for frame in range(args.frames):
        sim.set_obstacles(platform(frame))
        if frame == 100:
            sim.set_heights(crater)
        if frame == args.frames // 2:
            sim.despawn(spider)
        esper.process()  # the game's processors and Arakne's, 1/60 s
    print("frames", args.frames)
    print("spiders", len(sim.ids))
    print("footfalls", sum(footfalls.values()))
    print("arrived", len(set(arrived)))
    for _ent, body in esper.get_component(arakne.Body):
        print("body", body.id, *np.round(body.position, 2))
    sim.close()  # the world "yard" stays, without a trace of Arakne
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
