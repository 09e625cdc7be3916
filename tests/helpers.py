"""Builders shared by the tests: level dicts, obstacle arrays, the judge's context, CLI and trace runs.

Import them as ``from helpers import level, spider`` (``conftest`` puts this
folder on ``sys.path``).  Generated scenes that the benchmarks use as well
(crowds on a grid, a forest of posts, walled and mixed obstacle sets) live in
the package, :mod:`arakne.levels.generated`.
"""

from __future__ import annotations

import contextlib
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
    """``data`` (a level dict, or text as it is) written to ``tmp_path/name`` in UTF-8; its path."""
    p = tmp_path / name
    p.write_text(json.dumps(data, ensure_ascii=False) if not isinstance(data, str) else data, encoding="utf-8")
    return str(p)


# -- arrays and contexts ----------------------------------------------------------------------

def obs(boxes=(), ramps=(), spheres=(), cylinders=()):
    """An :class:`~arakne.components.Obstacles` from rows: boxes and ramps [cx, cy, cz, sx, sy, sz, yaw],
    spheres [cx, cy, cz, r], cylinders [cx, cy, cz, r, h]."""
    from arakne.components import Obstacles

    def arr(rows, w):
        return np.array(rows, dtype=float).reshape(-1, w)

    return Obstacles(boxes=arr(boxes, 7), ramps=arr(ramps, 7), spheres=arr(spheres, 4), cylinders=arr(cylinders, 5))


def unit(v):
    """``v`` scaled to unit length along its last axis."""
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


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


def walk(make_sim, data, frames):
    """A simulation of ``data`` run ``frames`` frames: ``(sim, records, the summary's spiders)``."""
    from arakne.game.trace import summary

    sim = make_sim(data)
    start = sim.crowd.pos.copy()
    recs = run_records(sim, frames)
    return sim, recs, summary(sim, frames, 1 / 60, 0.0, start)["spiders"]


@contextlib.contextmanager
def scratch_world(name):
    """An esper world ``name``, current within the block, deleted after (the previous one current again)."""
    import esper

    previous = esper.current_world
    esper.switch_world(name)
    try:
        yield name
    finally:
        esper.switch_world(previous if previous != name else "default")
        esper.delete_world(name)


def offscreen_view(width, height, **kw):
    """A fixture body: an offscreen renderer view (the test skips where there is no OpenGL context)."""
    import pytest

    from arakne.game.errors import UserError
    from arakne.game.offscreen import Offscreen

    try:
        v = Offscreen(width, height, **kw)
    except UserError as exc:
        pytest.skip(f"no OpenGL context: {exc}")
    yield v
    v.close()


def run_records(sim, frames, dt=1 / 60):
    """Step and collect JSON-equivalent trace records."""
    from arakne.game.trace import frame_record

    recs = []
    for _ in range(frames):
        sim.step(dt)
        recs.append(json.loads(json.dumps(frame_record(sim))))
    return recs
