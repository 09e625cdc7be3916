"""Arakne game wiring: loop, CLI, pipeline, level loading and rendering glue."""
