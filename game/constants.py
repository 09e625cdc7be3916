"""Limits and the fixed time step, each defined once (levels, spawn, CLI, demo read them here)."""

from __future__ import annotations

DEFAULT_DT = 1.0 / 60.0
"""The fixed simulation step in seconds (60 steps a second) of ``sim``, ``play`` and ``render``."""

MAX_PAIRS = 16
"""Most leg pairs a spider may have (level key ``legs.pairs``, ``--pairs``, play's ``+``)."""

MAX_SEGMENTS = 8
"""Most bones in one leg (level key ``legs.segments``)."""

MAX_SPIDERS = 16_384
"""Most spiders in one level."""
