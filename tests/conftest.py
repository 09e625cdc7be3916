"""Shared fixtures: headless video, a fresh esper world per simulation (builders: ``helpers.py``)."""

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

import pytest  # noqa: E402

from helpers import ENV, FLAT, ROOT, run_cli, run_records  # noqa: E402,F401  (the shared builders: helpers.py)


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


def pytest_sessionstart(session):
    """Compile (or load) every numba kernel once, before any test reads a command's stderr.

    On a cold cache (a fresh checkout, CI) the first command would otherwise
    print the one-line first-run notice into whichever test ran first.
    """
    import io

    from arakne.game.warmup import notice_if_cold

    notice_if_cold(io.StringIO())
