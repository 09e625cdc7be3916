"""The frame trace (one JSON object a line) and the run summary of ``--json``."""

from __future__ import annotations

import json
from typing import IO

import numpy as np

from arakne.systems.navigate import path_ahead, walked

DIGITS = 6  # 1 micrometre: far below every tolerance that judges a walk


def _r(a) -> list:
    return np.round(np.asarray(a, dtype=np.float64), DIGITS).tolist()


def frame_record(sim) -> dict:
    """The state after the frame, as DESIGN §5 lists it (real state, not a copy)."""
    c = sim.crowd
    spiders = []
    for s in range(c.n_spiders):
        r = slice(int(c.leg_start[s]), int(c.leg_start[s] + c.leg_count[s]))
        nb = c.nbones[r]
        joints = c.joints[r]
        if np.all(nb == nb[0]):
            jl = _r(joints[:, : int(nb[0]) + 1])
        else:
            jl = [_r(j[: int(k) + 1]) for j, k in zip(joints, nb)]
        spiders.append({
            "body": _r(c.pos[s]),
            "yaw": round(float(c.yaw[s]), DIGITS),
            "up": _r(c.up[s]),
            "forward": _r(c.forward[s]),
            "blocked": bool(c.blocked[s]),
            "target": _r(c.target[s]),
            "handles": _r(c.handle[r]),
            "stepping": c.stepping[r].tolist(),
            "joints": jl,
            "targets": _r(c.target_pos[r]),
            "path": _r(path_ahead(c, s)),
        })
    return {"frame": sim.frame, "t": round(sim.t, DIGITS), "spiders": spiders}


class TraceWriter:
    """Writes one line a frame; flushes so a run that stops keeps what it did."""

    def __init__(self, stream: IO[str]):
        self.stream = stream

    def write(self, sim) -> None:
        self.stream.write(json.dumps(frame_record(sim), separators=(",", ":")))
        self.stream.write("\n")

    def close(self) -> None:
        self.stream.flush()


def summary(sim, frames: int, dt: float, ms_per_frame: float, start: np.ndarray) -> dict:
    """The ``--json`` summary of a run (DESIGN §5)."""
    c = sim.crowd
    spiders = []
    for s in range(c.n_spiders):
        d = float(np.hypot(*(c.target[s] - c.pos[s, [0, 2]])))
        r = slice(int(c.leg_start[s]), int(c.leg_start[s] + c.leg_count[s]))
        finite = bool(np.isfinite(c.pos[s]).all() and np.isfinite(c.joints[r]).all()
                      and np.isfinite(c.handle[r]).all())
        spiders.append({
            "legs": int(c.leg_count[s]),
            "start": _r(start[s]),
            "end": _r(c.pos[s]),
            "target": _r(c.target[s]),
            "reached_target": bool(c.has_target[s]) and d <= float(c.stop_distance[s]) + 0.01,
            "distance_to_target": round(d, DIGITS),
            "steps": int(c.steps[s]),
            "blocked_frames": int(c.blocked_frames[s]),
            "blocked": bool(c.blocked[s]),
            "waypoint": int(c.waypoint[s]),
            "finite": finite,
            "unreachable": bool(s < len(c.unreachable) and c.unreachable[s]),
            "distance_walked": round(walked(c, s), DIGITS),
        })
    return {"level": sim.level.name, "frames": frames, "dt": round(dt, DIGITS),
            "ms_per_frame": round(ms_per_frame, 4), "spiders": spiders}
