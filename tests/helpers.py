"""Builders shared by the tests: level dicts, obstacle arrays, the judge's context, CLI and trace runs.

Import them as ``from helpers import level, spider`` (``conftest`` puts this
folder on ``sys.path``).  Generated scenes that the benchmarks use as well
(crowds on a grid, a forest of posts, walled and mixed obstacle sets) live in
the package, :mod:`arakne.levels.generated`.
"""

from __future__ import annotations

import json
import os
import pathlib

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
ENV = dict(os.environ, SDL_VIDEODRIVER="offscreen", PYGAME_HIDE_SUPPORT_PROMPT="1")
FLAT = {"format": 1, "terrain": {"kind": "plane", "size": 30},
        "spiders": [{"position": [0, 0], "heading": 0, "target": [0, 5]}]}
"""One spider on a plane, walking 5 m: the level the CLI tests start from."""


# -- level dicts ------------------------------------------------------------------------------

def spider(position=(0, 0), target=None, heading=0, **keys) -> dict:
    """A level spider object: ``position`` [x, z], ``heading`` in degrees, an optional ``target``,
    and any other spider keys as given (``legs={"pairs": 3}``, ``mover={"climb": True}``)."""
    sp = {"position": list(position), "heading": heading}
    if target is not None:
        sp["target"] = list(target)
    sp.update(keys)
    return sp


def level(*spiders, size=30, terrain=None, obstacles=(), **keys) -> dict:
    """A format-1 level dict: the ``spiders`` given (objects of :func:`spider`) on a plane ``size`` m
    square (``size=None``: the format's default), or on ``terrain``; ``obstacles`` and any other
    top-level keys (``targets``, ``patrol``, ``name``, even a wrong ``format``) as given."""
    data = {"format": 1, "terrain": terrain if terrain is not None else
            ({"kind": "plane"} if size is None else {"kind": "plane", "size": size})}
    if obstacles:
        data["obstacles"] = list(obstacles)
    if spiders:
        data["spiders"] = list(spiders)
    data.update(keys)
    return data


def box(center, size, **keys) -> dict:
    """A level box obstacle (``yaw=`` and the like as keys)."""
    return {"shape": "box", "center": list(center), "size": list(size), **keys}


def write_level(tmp_path, data, name="lv.json") -> str:
    """``data`` (a level dict, or text as it is) written to ``tmp_path/name``; its path."""
    p = tmp_path / name
    p.write_text(json.dumps(data) if not isinstance(data, str) else data)
    return str(p)


# -- arrays and contexts ----------------------------------------------------------------------

def obs(boxes=(), ramps=(), spheres=(), cylinders=()):
    """An :class:`~arakne.components.Obstacles` from rows: boxes and ramps [cx, cy, cz, sx, sy, sz, yaw],
    spheres [cx, cy, cz, r], cylinders [cx, cy, cz, r, h]."""
    from arakne.components import Obstacles

    def arr(rows, w):
        return np.array(rows, dtype=float).reshape(-1, w)

    return Obstacles(boxes=arr(boxes, 7), ramps=arr(ramps, 7), spheres=arr(spheres, 4), cylinders=arr(cylinders, 5))


def ctx(sim, s=0) -> dict:
    """What the judge's walk checks need to know of spider ``s`` of ``sim``."""
    return {"spec": sim.specs[s], "terrain": sim.terrain, "obstacles": sim.obstacles}


# -- runs -------------------------------------------------------------------------------------

def run_cli(argv, capsys):
    """``arakne ARGV`` in process: (exit code, stdout, stderr)."""
    from arakne.game.cli import main

    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def run_records(sim, frames, dt=1 / 60):
    """Step and collect JSON-equivalent trace records."""
    from arakne.game.trace import frame_record

    recs = []
    for _ in range(frames):
        sim.step(dt)
        recs.append(json.loads(json.dumps(frame_record(sim))))
    return recs
