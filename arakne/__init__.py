"""Arakne: procedural locomotion for legged creatures in esper games.

The code lives in the checkout's top-level folders and installs under this one
name: ``arakne.components``, ``arakne.systems``, ``arakne.game``,
``arakne.levels``, ``arakne.mods``, ``arakne.benchmarks``.
"""

__version__ = "0.2.0"

import os as _os

# numba's parallel kernels run on OpenMP threads, which by default spin while
# they wait for work.  On a machine whose cores are busy (other processes, or a
# software OpenGL rasteriser in the same process) the spinning threads steal
# the time the working ones need: measured on 2 shared cores, a frame of 100 or
# 1 000 spiders took about twice the wall time and three times the CPU time.
# Passive waiting (threads sleep when idle) is read once, when the OpenMP
# runtime starts, so it is set before any kernel runs; a user's own setting wins.
_os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
