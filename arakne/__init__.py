"""Arakne: procedural locomotion for legged creatures in esper games.

The code lives in the checkout's top-level folders and installs under this one
name: ``arakne.components``, ``arakne.systems``, ``arakne.game``,
``arakne.levels``, ``arakne.mods``, ``arakne.benchmarks``.
"""

__version__ = "0.2.0"
