"""Arakne systems: one processor module per stage, pure kernels beside them."""
