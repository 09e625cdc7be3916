"""The frame trace (one JSON object a line) and the run summary of ``--json``.

Lines are encoded by orjson straight from numpy arrays: the crowd's arrays are
rounded once per frame (6 digits) and each spider's record holds views into
them, so no float passes through a Python object.  A number that is not finite
(NaN, +-inf) is written as ``null``, in the trace and in the summary alike, so
every line stays valid JSON; the summary's ``finite`` flag says which spider it
was.
"""

from __future__ import annotations

import io
import os
from typing import IO

import numpy as np
import orjson

from arakne.systems.navigate import path_ahead, walked
from arakne.systems.rhythm import GAITS

DIGITS = 6  # 1 micrometre: far below every tolerance that judges a walk

_OPTS = orjson.OPT_SERIALIZE_NUMPY


def _r(a) -> np.ndarray:
    """Rounded, C-contiguous float64 copy (orjson writes NaN/inf as null)."""
    return np.ascontiguousarray(np.round(np.asarray(a, dtype=np.float64), DIGITS))


def _num(x: float) -> float | None:
    """A rounded Python float, or None when it is not finite."""
    x = float(x)
    return round(x, DIGITS) if np.isfinite(x) else None


def _per_spider(a: np.ndarray, start: np.ndarray, count: np.ndarray, uniform: int) -> list:
    """Rows of ``a`` split by spider: reshaped views when every spider has ``uniform`` legs."""
    if uniform:
        return list(a.reshape((len(start), uniform) + a.shape[1:]))
    return np.split(a, start[1:]) if len(start) else []


def _joint_chains(c, start: np.ndarray, count: np.ndarray, uniform: int) -> list:
    """Each spider's joints, root to tip, cut at each leg's own bone count."""
    nb = c.nbones
    if len(nb) and np.all(nb == nb[0]):
        return _per_spider(_r(c.joints[:, : int(nb[0]) + 1]), start, count, uniform)
    j = _r(c.joints)
    out = []
    for s in range(len(start)):
        a, b = int(start[s]), int(start[s] + count[s])
        out.append([j[i, : int(nb[i]) + 1] for i in range(a, b)])
    return out


def frame_line(sim) -> bytes:
    """The state after the frame as one JSON line (DESIGN §5), newline included."""
    c = sim.crowd
    start, count = c.leg_start, c.leg_count
    uniform = int(count[0]) if len(count) and np.all(count == count[0]) else 0
    body, up, fwd, tgt = _r(c.pos), _r(c.up), _r(c.forward), _r(c.target)
    yaw = _r(c.yaw)  # its items are numpy scalars: orjson writes them, NaN as null
    handles = _per_spider(_r(c.handle), start, count, uniform)
    targets = _per_spider(_r(c.target_pos), start, count, uniform)
    stepping = _per_spider(np.ascontiguousarray(c.stepping), start, count, uniform)
    joints = _joint_chains(c, start, count, uniform)
    blocked = c.blocked.tolist()
    ids = c.ids.tolist()
    gaits = [GAITS[g] for g in c.gait.tolist()] if len(c.gait) == c.n_spiders else ["walk"] * c.n_spiders
    spiders = [
        {"id": ids[s], "body": body[s], "yaw": yaw[s], "up": up[s], "forward": fwd[s],
         "blocked": blocked[s], "target": tgt[s], "handles": handles[s],
         "stepping": stepping[s], "joints": joints[s], "targets": targets[s],
         "gait": gaits[s], "path": _r(path_ahead(c, s))}
        for s in range(c.n_spiders)
    ]
    rec = {"frame": sim.frame, "t": _num(sim.t), "spiders": spiders}
    return orjson.dumps(rec, option=_OPTS | orjson.OPT_APPEND_NEWLINE)


def frame_record(sim) -> dict:
    """The state after the frame as plain Python data: exactly what a trace line holds."""
    return orjson.loads(frame_line(sim))


class TraceWriter:
    """Writes one line a frame, each in one write to the file and flushed at once.

    Given a binary stream opened unbuffered (``open(path, "wb", buffering=0)``,
    what the CLI does) every line reaches the file in one system call, so a run
    killed at any moment (SIGTERM) keeps every finished line with its newline.
    A text stream works too (flushed after each line).
    """

    def __init__(self, stream: IO):
        self.stream = stream
        self._text = isinstance(stream, io.TextIOBase)
        self.size = None  # bytes of whole lines written (binary streams), to cut a partial line off

    def write(self, sim) -> None:
        line = frame_line(sim)
        if self._text:
            self.stream.write(line.decode("utf-8"))
            self.stream.flush()
            return
        if self.size is None:
            try:
                self.size = self.stream.tell()
            except (OSError, ValueError, AttributeError):  # a pipe: nothing to cut
                self.size = -1
        try:
            view = memoryview(line)
            while view.nbytes:  # an unbuffered file may take part of a line (a disk filling up)
                n = self.stream.write(view)
                if n is None:  # a non-blocking stream that took nothing
                    raise BlockingIOError("the trace output would block")
                view = view[n:]
            self.stream.flush()
        except OSError:
            self._cut()
            raise
        if self.size >= 0:
            self.size += len(line)

    def _cut(self) -> None:
        """Drop the part of a line a failed write left (the file ends with its last whole line)."""
        if self.size is None or self.size < 0:
            return
        try:
            os.ftruncate(self.stream.fileno(), self.size)
        except (OSError, ValueError, AttributeError):
            try:
                self.stream.truncate(self.size)
            except (OSError, ValueError, AttributeError):
                pass

    def close(self) -> None:
        self.stream.flush()


def dumps(info: dict) -> str:
    """The summary as one line of JSON; a number that is not finite becomes null."""
    return orjson.dumps(info, option=_OPTS).decode("utf-8")


def summary(sim, frames: int, dt: float, ms_per_frame: float, start: np.ndarray,
            trace_ms_per_frame: float | None = None) -> dict:
    """The ``--json`` summary of a run (DESIGN §5).

    ``ms_per_frame`` is the simulation's own cost; ``trace_ms_per_frame`` (present
    with ``--trace``) is what writing the trace line added to each frame.
    """
    c = sim.crowd
    spiders = []
    for s in range(c.n_spiders):
        d = float(np.hypot(*(c.target[s] - c.pos[s, [0, 2]])))
        r = slice(int(c.leg_start[s]), int(c.leg_start[s] + c.leg_count[s]))
        finite = bool(np.isfinite(c.pos[s]).all() and np.isfinite(c.joints[r]).all()
                      and np.isfinite(c.handle[r]).all())
        spiders.append({
            "id": int(c.ids[s]),
            "legs": int(c.leg_count[s]),
            "start": _r(start[s]).tolist(),
            "end": _r(c.pos[s]).tolist(),
            "target": _r(c.target[s]).tolist(),
            "reached_target": bool(c.has_target[s]) and d <= float(c.stop_distance[s]) + 0.01,
            "distance_to_target": _num(d),
            "steps": int(c.steps[s]),
            "blocked_frames": int(c.blocked_frames[s]),
            "blocked": bool(c.blocked[s]),
            "waypoint": int(c.waypoint[s]),
            "finite": finite,
            "unreachable": bool(s < len(c.unreachable) and c.unreachable[s]),
            "distance_walked": round(walked(c, s), DIGITS),
            "gait": GAITS[int(c.gait[s])] if s < len(c.gait) else "walk",
        })
    info = {"level": sim.level.name, "frames": frames, "dt": round(dt, DIGITS),
            "ms_per_frame": round(ms_per_frame, 4)}
    if trace_ms_per_frame is not None:
        info["trace_ms_per_frame"] = round(trace_ms_per_frame, 4)
    info["spiders"] = spiders
    return info
