"""Helpers shared by the command-line commands (``sim``, ``play``, ``render``, ``plot``).

They live here, below ``game.cli``, ``game.play`` and ``game.offscreen``, so
those modules import them without importing each other.
"""
