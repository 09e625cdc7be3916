"""Arakne benchmarks (run the modules as scripts, or import their run())."""
