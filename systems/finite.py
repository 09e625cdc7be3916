"""One compiled pass that tells which of many float arrays holds an inf or NaN (the health checks).

The simulation checks the crowd's arrays after every stage and before every
step; a numpy sum per array costs a few microseconds each, most of a small
crowd's frame.  :func:`first_nonfinite` looks at a whole tuple of arrays in
one call: it reads each value's bits (an inf or NaN is a float whose exponent
bits are all ones), an integer test the compiler vectorises, and stops at the
first array that fails.

The tuple always has :data:`SHORT` or :data:`LONG` entries (:func:`padded`
fills the rest with one empty array), so the kernel has two specialisations
whatever the caller checks.
"""

from __future__ import annotations

import math

import numpy as np

from arakne.systems.jit import njit

__all__ = ["SHORT", "LONG", "first_nonfinite", "padded", "warmup"]

SHORT = 8
"""Entries of a short tuple (a stage's written arrays)."""
LONG = 48
"""Entries of a long tuple (every float array of the crowd); more arrays are checked in several calls."""
_EXPONENT = np.uint64(0x7FF0000000000000)
_EMPTY = np.zeros(0)


def _first_nonfinite_python(arrays) -> int:
    """The kernel's plain-Python stand-in (a numpy sum an array: the same verdict, fast without numba)."""
    for k, a in enumerate(arrays):
        if a.size and not math.isfinite(a.sum()) and not np.isfinite(a).all():
            return k
    return -1


@njit(cache=True, nogil=True, python=_first_nonfinite_python)
def first_nonfinite(arrays) -> int:
    """The index of the first array of ``arrays`` holding an inf or NaN, or -1 when every value is finite.

    Parameters
    ----------
    arrays : tuple of (n_k,) float64, C-contiguous
        :data:`SHORT` or :data:`LONG` of them (:func:`padded`).

    Returns
    -------
    int
        The position in ``arrays``, or -1.
    """
    exponent = np.uint64(0x7FF0000000000000)
    for k in range(len(arrays)):
        bits = arrays[k].view(np.uint64)
        worst = np.uint64(0)
        for i in range(bits.size):
            e = bits[i] & exponent
            if e > worst:
                worst = e
        if worst == exponent:
            return k
    return -1


def padded(arrays: list) -> tuple:
    """``arrays`` (float64, each flattened: a view when contiguous) as a tuple of :data:`SHORT` or :data:`LONG`.

    At most :data:`LONG` arrays; the caller splits longer lists.
    """
    flat = [a.reshape(-1) if a.flags.c_contiguous and a.dtype == np.float64
            else np.ascontiguousarray(a, np.float64).reshape(-1) for a in arrays]
    size = SHORT if len(flat) <= SHORT else LONG
    return tuple(flat) + (_EMPTY,) * (size - len(flat))


def warmup() -> None:
    """Load (or compile) both specialisations."""
    first_nonfinite(padded([np.zeros(3)]))
    first_nonfinite(padded([np.zeros(3)] * (SHORT + 1)))
