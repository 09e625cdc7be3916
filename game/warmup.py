"""The first run: numba compiles the kernels (about a minute on a cold cache on 2 cores), then caches them.

``play`` runs :func:`warm_steps` in a thread behind a progress bar; ``sim``
and ``render`` call :func:`notice_if_cold`, which prints one line on stderr
while it compiles.  A warm cache loads in well under a second and prints
nothing.
"""

from __future__ import annotations

import importlib
import os
import sys
import time

from arakne.systems.warmup import KERNEL_MODULES, steps

__all__ = ["KERNEL_MODULES", "cache_is_cold", "notice_if_cold", "warm_steps"]


def _dispatchers():
    from numba.core.registry import CPUDispatcher

    from arakne.systems.parallel import Twin

    for name in KERNEL_MODULES:
        mod = importlib.import_module(name)
        for value in vars(mod).values():
            if getattr(value, "__module__", None) != mod.__name__:
                continue
            if isinstance(value, CPUDispatcher):
                yield value
            elif isinstance(value, Twin):  # one body, its serial and its parallel build
                yield value.serial
                yield value.parallel


def cache_is_cold() -> bool:
    """True when some cached kernel has no entry in numba's cache yet (it will be compiled)."""
    for disp in _dispatchers():
        cache = getattr(disp, "_cache", None)
        index = getattr(getattr(cache, "_cache_file", None), "_index_path", None)
        if index and not os.path.exists(index):
            return True
    return False


def warm_steps():
    """(label, callable) pairs that load or compile every kernel module's kernels."""
    return steps()


def notice_if_cold(stream=None) -> None:
    """On a cold cache, compile now behind one line on stderr; on a warm one, do nothing."""
    stream = sys.stderr if stream is None else stream
    if not cache_is_cold():
        return
    t0 = time.perf_counter()
    print("arakne: first run: compiling the numba kernels (cached afterwards, about a minute)...",
          end="", file=stream, flush=True)
    for _label, run in warm_steps():
        run()
    print(f" done in {time.perf_counter() - t0:.0f} s", file=stream, flush=True)
