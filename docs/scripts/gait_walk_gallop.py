"""Gait diagram of one spider speeding up from a walk into a gallop and slowing back into a walk.

Writes docs/img/gait_walk_gallop.png (run from the checkout: ``python docs/scripts/gait_walk_gallop.py``).
The diagram is ``arakne plot``'s (stance dark, swing blank, front legs on top, the gallop shaded, each
change of gait marked), drawn from the trace records of the walk, with its speed under it.
"""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from arakne.game.level import parse_level  # noqa: E402
from arakne.game.plot import _gait_axes, gait_changes, spider_series  # noqa: E402
from arakne.game.trace import frame_record  # noqa: E402
from arakne.game.world import Simulation  # noqa: E402

DT = 1 / 60
SCHEDULE = ((2.0, 90), (4.0, 45), (6.0, 45), (8.0, 90), (5.0, 45), (3.0, 45), (2.0, 90))
"""(move_speed in m/s, frames) in turn."""


def records() -> list[dict]:
    level = {"format": 1, "terrain": {"kind": "plane", "size": 300},
             "spiders": [{"position": [0, -140], "heading": 0, "target": [0, 140]}]}
    sim = Simulation(parse_level(level))
    out = []
    for v, frames in SCHEDULE:
        spec = sim.specs[0]
        sim.set_spec(0, spec.model_copy(update={"mover": spec.mover.model_copy(update={"move_speed": v})}))
        for _ in range(frames):
            sim.step(DT)
            out.append(frame_record(sim))
    sim.close()
    return out


def main() -> None:
    d = spider_series(records(), 0)
    fig, (ax, sp) = plt.subplots(2, 1, figsize=(10, 4.6), dpi=100, sharex=True,
                                 gridspec_kw={"height_ratios": [3, 1]})
    changes = ", ".join(f"{old} \u2192 {new} at {t:.2f} s" for t, old, new in gait_changes(d["t"], d["gait"]))
    _gait_axes(ax, d, f"4 pairs, 2 \u2192 8 \u2192 2 m/s: stance dark, swing blank, gallop shaded ({changes})")
    ax.set_xlabel("")
    sp.plot(d["t"], d["speed"], color="#2ca02c")
    sp.axhline(4.5, color="#1f5fa8", lw=0.8, ls="--")
    sp.axhline(3.5, color="#1f5fa8", lw=0.8, ls=":")
    sp.set_ylabel("speed (m/s)")
    sp.set_xlabel("t (s)   (dashed: gallop_speed 4.5, dotted: walk_speed 3.5)")
    sp.grid(alpha=0.3)
    fig.tight_layout()
    out = Path(__file__).resolve().parents[1] / "img" / "gait_walk_gallop.png"
    fig.savefig(out)
    print(out.name)


if __name__ == "__main__":
    main()
