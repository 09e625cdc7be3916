"""Stats: collect per-frame walking statistics and print a summary at exit.

    arakne sim playground --mod mods/stats.py
    ARAKNE_STATS_JSON=stats.json arakne sim procedural --mod mods/stats.py --json

Adds the system ``stats`` at the end of the frame (after ``ik``, before
``render``), so it sees the frame's final state.  Per spider it collects the
distance walked over the ground (x, z), mean and top speed, the steps taken,
how many legs are in the air on average, the worst foot lag (distance from a
foot's handle to its target) and the frames the body was blocked.

At exit it prints one line per spider on **stderr** (stdout stays clean for
``--json``), and writes the same numbers as JSON to the file named by
``ARAKNE_STATS_JSON`` if that is set.  From Python: ``pipeline.get("stats")``
then ``.summary()`` (a dict) or ``.report(stream)``.

Two styles side by side: speeds, steps and legs in the air are batched numpy
over the Crowd (``arakne.systems.common.the_crowd()``); the foot lag is computed the
per-entity esper way, ``esper.get_components(Leg, LegTarget)``.
"""

from __future__ import annotations

import atexit
import json
import os
import sys

import esper
import numpy as np

from arakne.components import Leg, LegTarget
from arakne.systems.common import the_crowd

ENV_JSON = "ARAKNE_STATS_JSON"


class Stats:
    """Accumulates walking statistics, one slot per spider."""

    name = "stats"

    def __init__(self) -> None:
        self.frames = 0
        self.time = 0.0
        self.reported = False
        self._n = 0
        self._last_xz = self._dist = self._top = self._air = self._blocked = None
        self._steps0 = self._steps = None
        self._lag: dict[int, float] = {}  # spider entity -> worst foot lag (m)

    def _start(self, crowd) -> None:
        n = self._n = crowd.n_spiders
        self._last_xz = crowd.pos[:, [0, 2]].copy()
        self._steps0 = crowd.steps.copy()
        self._steps = crowd.steps.copy()
        self._dist, self._top, self._air = np.zeros(n), np.zeros(n), np.zeros(n)
        self._blocked = np.zeros(n, dtype=np.int64)
        self._entities = crowd.spider_entity.copy()

    def process(self, dt: float) -> None:
        crowd = the_crowd()
        if crowd is None or crowd.n_spiders == 0:
            return
        if crowd.n_spiders != self._n:
            self._start(crowd)  # first frame (reads the pose after it: frame 1 counts as still)
        # batched over all spiders
        xz = crowd.pos[:, [0, 2]]
        moved = np.hypot(*(xz - self._last_xz).T)
        self._last_xz[:] = xz
        self._dist += moved
        if dt > 0:
            np.maximum(self._top, moved / dt, out=self._top)
        np.add.at(self._air, crowd.spider, crowd.stepping.astype(np.float64))
        self._blocked += crowd.blocked
        self._steps[:] = crowd.steps
        # per entity: one Leg (and its LegTarget) per leg
        for _, (leg, target) in esper.get_components(Leg, LegTarget):
            lag = float(np.linalg.norm(leg.handle - target.position))
            if lag > self._lag.get(leg.spider, 0.0):
                self._lag[leg.spider] = lag
        self.frames += 1
        self.time += dt

    def summary(self) -> dict:
        """The numbers so far: ``{"frames", "seconds", "spiders": [{...}, ...]}``."""
        spiders = []
        t = max(self.time, 1e-9)
        for s in range(self._n):  # from our own copies: at exit the world may be gone
            steps = int(self._steps[s] - self._steps0[s])
            spiders.append({
                "distance": round(float(self._dist[s]), 4),
                "mean_speed": round(float(self._dist[s]) / t, 4),
                "top_speed": round(float(self._top[s]), 4),
                "steps": steps,
                "steps_per_second": round(steps / t, 3),
                "legs_in_air": round(float(self._air[s]) / max(self.frames, 1), 3),
                "worst_foot_lag": round(self._lag.get(int(self._entities[s]), 0.0), 4),
                "blocked_frames": int(self._blocked[s]),
            })
        return {"frames": self.frames, "seconds": round(self.time, 4), "spiders": spiders}

    def report(self, stream=None) -> None:
        """Print the summary (once) and write ``$ARAKNE_STATS_JSON`` if set."""
        if self.reported or self.frames == 0:
            return
        self.reported = True
        info = self.summary()
        out = sys.stderr if stream is None else stream
        print(f"stats: {info['frames']} frames, {info['seconds']:.2f} s", file=out)
        for i, s in enumerate(info["spiders"]):
            steps = f"{s['steps']} steps ({s['steps_per_second']:.1f}/s)"
            print(f"stats:   spider {i}: walked {s['distance']:.2f} m, mean speed {s['mean_speed']:.2f} m/s "
                  f"(top {s['top_speed']:.2f}), {steps}, {s['legs_in_air']:.2f} legs in the air, "
                  f"worst foot lag {s['worst_foot_lag']:.2f} m, blocked {s['blocked_frames']} frames",
                  file=out)
        path = os.environ.get(ENV_JSON)
        if path:
            try:
                with open(path, "w", encoding="utf-8") as f:
                    json.dump(info, f, indent=2)
            except OSError as exc:
                print(f"stats: cannot write {path}: {exc.strerror}", file=out)


def setup(pipeline) -> None:
    stats = Stats()
    pipeline.add(stats, after="ik" if "ik" in pipeline else None)
    atexit.register(stats.report)
