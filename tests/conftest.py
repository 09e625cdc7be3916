"""Shared fixtures: headless video, a fresh esper world per simulation."""

from __future__ import annotations

import os
import sys

os.environ.setdefault("SDL_VIDEODRIVER", "offscreen")
if os.environ["SDL_VIDEODRIVER"] == "offscreen":
    os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
os.environ.setdefault("ARAKNE_NO_ENTRY_POINT_MODS", "")
# the tests compile every kernel once, up front (below), instead of walking on them as Python meanwhile
os.environ.setdefault("ARAKNE_JIT", "wait")
sys.path.insert(0, os.path.dirname(__file__))

import pathlib  # noqa: E402

import pytest  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]
ENV = dict(os.environ, SDL_VIDEODRIVER="offscreen", PYGAME_HIDE_SUPPORT_PROMPT="1")
FLAT = {"format": 1, "terrain": {"kind": "plane", "size": 30},
        "spiders": [{"position": [0, 0], "heading": 0, "target": [0, 5]}]}
"""One spider on a plane, walking 5 m: the level the CLI tests start from."""


def run_cli(argv, capsys):
    """``arakne ARGV`` in process: (exit code, stdout, stderr)."""
    from arakne.game.cli import main

    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture
def make_sim():
    """Build Simulations from level dicts; every one is closed after the test."""
    from arakne.game.level import parse_level
    from arakne.game.world import Simulation

    made = []

    def make(data, **kw):
        sim = Simulation(parse_level(data) if isinstance(data, dict) else data, **kw)
        made.append(sim)
        return sim

    yield make
    for sim in made:
        sim.close()


def run_records(sim, frames, dt=1 / 60):
    """Step and collect JSON-equivalent trace records."""
    import json

    from arakne.game.trace import frame_record

    recs = []
    for _ in range(frames):
        sim.step(dt)
        recs.append(json.loads(json.dumps(frame_record(sim))))
    return recs


def pytest_sessionstart(session):
    """Compile (or load) every numba kernel once, before any test reads a command's stderr.

    On a cold cache (a fresh checkout, CI) the first command would otherwise
    print the one-line first-run notice into whichever test ran first.
    """
    import io

    from arakne.game.warmup import notice_if_cold

    notice_if_cold(io.StringIO())
