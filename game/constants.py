"""Limits and the fixed time step (1/60 s), each defined once: levels, spawn, CLI and demo read them here."""

from __future__ import annotations

from arakne.systems.common import DEFAULT_DT  # defined once, where the processors need it

__all__ = ["DEFAULT_DT", "MAX_PAIRS", "MAX_RIG_LEGS", "MAX_SEGMENTS", "MAX_SPIDERS"]

MAX_PAIRS = 16
"""Most leg pairs a spider may have (level key ``legs.pairs``, ``--pairs``, play's ``+``)."""

MAX_RIG_LEGS = 32
"""Most legs in one ``legs.rig``."""

MAX_SEGMENTS = 8
"""Most bones in one leg (level key ``legs.segments``)."""

MAX_SPIDERS = 16_384
"""Most spiders in one level."""
