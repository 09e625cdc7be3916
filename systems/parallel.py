"""One kernel body, compiled serial and parallel, and the one rule choosing between them.

A batched kernel is written once, as a Python function whose outer loop is a
``numba.prange``; :func:`twin` compiles it twice: without ``parallel`` (the
``prange`` is a plain ``range``) and with it.  Each item's work is independent
of the others' (every loop writes its own rows only), so both give the same
bits; only the launch cost differs.  A call says how many items it has:
:meth:`Twin.__call__` runs the parallel build when ``items * cost`` reaches
:data:`PARALLEL_WORK`, where ``cost`` is the kernel's declared work per item
relative to the cheapest kernel (a signed-distance query).

numba's cache keys an entry on the function's qualified name, source line and
bytecode, not on its compile options: the two builds of one function would
share (and overwrite) one cache entry.  The parallel build is therefore made
from a copy of the function whose qualified name is ``<name>_parallel``, which
gives it its own cache files.
"""

from __future__ import annotations

import types

from arakne.systems.jit import njit

__all__ = ["PARALLEL_WORK", "POINT", "STEER", "ROW", "RAY", "CHAIN", "Twin", "twin", "parallel_for"]

#: a batch with at least this much work (items x cost per item) runs in parallel; below it,
#: starting the threads costs more than they save (one unit: one signed-distance query)
PARALLEL_WORK = 8192

# the work of one item of each kind of kernel, in units of PARALLEL_WORK: the thresholds the hand-written
# serial/parallel pairs had (8 192 points, 4 096 spiders, 2 048 rows, 256 rays or chains), kept
#: a signed-distance, segment or bone query that looks at the few obstacles near it (parallel from 8 192)
POINT = 1
#: one spider's avoidance steering (parallel from 4 096)
STEER = 2
#: one row of a per-leg or per-body pass: a down ray, a box collision, a foothold, a body frame (from 2 048)
ROW = 4
#: a ray in any direction (it tests every obstacle) (from 256)
RAY = 32
#: a FABRIK chain solve (a few dozen passes over its bones) (from 256)
CHAIN = 32


def parallel_for(items, cost=1) -> bool:
    """Whether ``items`` items of ``cost`` units each run in parallel (the one threshold rule)."""
    return items * cost >= PARALLEL_WORK


class Twin:
    """A kernel's serial and parallel builds from one body.

    ``twin(items, *args)`` runs the parallel build when :func:`parallel_for`
    says so, the serial one otherwise.  ``min_items`` is the smallest batch
    that runs in parallel (for warm-ups and tests).
    """

    def __init__(self, serial, parallel, cost):
        self.serial = serial
        self.parallel = parallel
        self.cost = cost
        self.__name__ = serial.__name__
        self.__doc__ = serial.__doc__
        self.__module__ = serial.__module__

    @property
    def min_items(self) -> int:
        return -(-PARALLEL_WORK // self.cost)

    def swap_builds(self, swap) -> None:
        """Take the compiled builds for the plain functions that stood in for them (``jit.use_compiled``)."""
        self.serial = swap.get(id(self.serial), self.serial)
        self.parallel = swap.get(id(self.parallel), self.parallel)

    def pick(self, items):
        """The build for a batch of ``items`` items."""
        return self.parallel if parallel_for(items, self.cost) else self.serial

    def __call__(self, items, *args):
        return self.pick(items)(*args)

    def __repr__(self) -> str:
        return f"Twin({self.__name__}, cost={self.cost})"


def twin(cost=1, **options):
    """Decorator: compile a ``prange`` kernel serial and parallel (numba ``cache=True, nogil=True``).

    ``cost`` is the work of one item in units of :data:`PARALLEL_WORK` (a ray
    cast that tests every obstacle costs more than a signed distance that
    looks at a few).
    """

    def wrap(fn):
        serial = njit(cache=True, nogil=True, **options)(fn)
        copy = types.FunctionType(fn.__code__, fn.__globals__, fn.__name__, fn.__defaults__, fn.__closure__)
        copy.__qualname__ = fn.__qualname__ + "_parallel"  # its own cache files
        copy.__module__ = fn.__module__
        copy.__doc__ = fn.__doc__
        par = njit(cache=True, nogil=True, parallel=True, **options)(copy)
        return Twin(serial, par, cost)

    return wrap
