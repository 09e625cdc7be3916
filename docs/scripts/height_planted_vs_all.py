"""Plot the body height of one spider on flat ground, ``height_from: "planted"`` against ``"all"``.

Writes docs/img/height_planted_vs_all.png (run from the checkout: ``python docs/scripts/height_planted_vs_all.py``).
"""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from arakne.game.level import parse_level  # noqa: E402
from arakne.game.world import Simulation  # noqa: E402

FRAMES, DT = 300, 1 / 60


def heights(height_from: str) -> np.ndarray:
    level = {"format": 1, "terrain": {"kind": "plane", "size": 60},
             "spiders": [{"position": [0, -25], "heading": 0, "target": [0, 25],
                          "body": {"height_from": height_from}, "mover": {"move_speed": 2.0}}]}
    sim = Simulation(parse_level(level))
    ys = []
    for _ in range(FRAMES):
        sim.step(DT)
        ys.append(float(sim.crowd.pos[0, 1]))
    sim.close()
    return np.array(ys)


def main() -> None:
    t = np.arange(1, FRAMES + 1) * DT
    fig, ax = plt.subplots(figsize=(8, 3.2), dpi=100)
    for mode, colour in (("all", "#d62728"), ("planted", "#1f77b4")):
        y = heights(mode)
        ax.plot(t, y, color=colour, label=f'height_from: "{mode}" (range after 1 s: {np.ptp(y[60:]) * 100:.1f} cm)')
    ax.set_xlabel("time (s)")
    ax.set_ylabel("body height (m)")
    ax.set_title("4 pairs, 2 m/s, flat ground, default_height 0.6 m", loc="left", fontsize=10)
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    out = Path(__file__).resolve().parents[1] / "img" / "height_planted_vs_all.png"
    fig.savefig(out)
    print(out.name)


if __name__ == "__main__":
    main()
