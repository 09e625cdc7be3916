"""The first run: walk at once on the kernels as Python while numba compiles them behind.

On a cold cache (``systems.jit.mode()`` is ``python``) a simulation starts
one background process, ``python -m arakne.game.warmup``, that compiles and
caches every kernel (at a lower priority), and steps on the plain-Python
kernels meanwhile: slower, the same numbers bit for bit.  Between two steps
:func:`switch_if_ready` swaps in the compiled kernels once that process has
finished.  ``ARAKNE_JIT=wait`` keeps the old way (compile in the process,
``sim`` and ``render`` print one line meanwhile); a warm cache loads in
well under a second and prints nothing.
"""

from __future__ import annotations

import contextlib
import importlib
import os
import subprocess
import sys
import time

from arakne.systems import jit
from arakne.systems.warmup import KERNEL_MODULES, steps

__all__ = ["KERNEL_MODULES", "cache_is_cold", "notice_if_cold", "note_behind", "end_compilers", "start_behind",
           "switch_if_ready", "warm_steps"]

LOCK = "compiling.pid"
"""The file (in the cache folder) that names the process compiling behind, so only one runs."""
_child: subprocess.Popen | None = None
_told = False  # the first-run line was printed in this process
BEHIND_NOTE = ("arakne: first run: the numba kernels compile in the background (a few minutes, once; "
               "cached afterwards); meanwhile they run as plain Python, slower")


def _dispatchers():
    """Every numba dispatcher of the kernel modules (in a process that compiles)."""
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
                yield from (b for b in (value.serial, value.parallel) if isinstance(b, CPUDispatcher))


def cache_is_cold() -> bool:
    """True until a warm-up has cached every kernel of this build (``systems.jit.is_complete``)."""
    return not jit.is_complete()


def warm_steps():
    """(label, callable) pairs that load or compile every kernel module's kernels."""
    return steps()


def warm_all(ahead: bool = True) -> None:
    """Compile (or load) every kernel, mark this build's cache complete, then build the ahead-of-time
    kernels (:func:`build_ahead`) unless ``ahead`` is False or they exist."""
    for _label, run in warm_steps():
        run()
    jit.mark_complete()
    if ahead and os.environ.get("ARAKNE_AOT", "1") != "0" and not jit.is_ahead_built():
        # in a process of its own: there only the signatures called from Python are seen (compiling a
        # kernel here also gave every kernel it calls signatures of its own, which nothing calls)
        env = dict(os.environ, ARAKNE_JIT="wait")
        subprocess.run([sys.executable, "-m", "arakne.game.warmup", "--ahead"], env=env, check=False,
                       stdin=subprocess.DEVNULL)


AHEAD_FRAMES = {"playground": 600}
"""Frames of each shipped level the ahead-of-time build runs to see the kernels' signatures (others: 60)."""


def build_ahead(force: bool = False) -> int:
    """Compile every kernel signature this process used into the ahead-of-time extension (``systems.aot``).

    Runs the shipped levels briefly first (after the warm-up's own calls),
    so the signatures of a real simulation are in.  Returns how many
    signatures were compiled (0: not built, it exists or kernels are off).
    """
    from arakne.systems import aot

    folder = jit.cache_dir()
    if folder is None or jit.mode() != "compiled" or os.environ.get("NUMBA_DISABLE_JIT") == "1":
        return 0
    if not force and aot.load(folder) is not None:
        return 0
    _run_shipped_levels()
    try:
        return aot.build(folder, [(d, opts) for _f, opts, d in jit.compiled_kernels])
    except Exception as exc:  # noqa: BLE001 - e.g. no C compiler: the JIT serves, as without the build
        with contextlib.suppress(OSError):
            (folder / aot.FOLDER).mkdir(exist_ok=True)
            (folder / aot.FOLDER / aot.FAILED).write_text(f"{type(exc).__name__}: {exc}\n")
        return 0


def _run_shipped_levels() -> None:
    from arakne.game.level import load_level
    from arakne.game.level.reading import shipped_levels
    from arakne.game.world import Simulation

    for name in shipped_levels():
        with contextlib.suppress(Exception):  # a level the build cannot run only misses its signatures
            with Simulation(load_level(name)) as sim:
                for _ in range(AHEAD_FRAMES.get(name, 60)):
                    sim.step()


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:
        return True
    return True


def _claim_lock() -> bool:
    """True when this process may start the compiler (no other live one holds the lock)."""
    folder = jit.cache_dir()
    if folder is None:
        return False
    lock = folder / LOCK
    for _ in range(2):
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            try:
                pid = int(lock.read_text().strip() or 0)
            except (OSError, ValueError):
                pid = 0
            if pid and _alive(pid):
                return False
            try:  # a stale lock: its process died
                lock.unlink()
            except OSError:
                return False
            continue
        except OSError:
            return False
        os.close(fd)
        return True
    return False


def start_behind() -> bool:
    """Start the background compiler once (True when this call started it, or one is running)."""
    global _child
    if jit.mode() != "python" or jit.mode_setting() == "python" or jit.is_complete():
        return False
    if _child is not None:
        return _child.poll() is None
    if not _claim_lock():
        return True  # another process compiles this build already
    env = dict(os.environ, ARAKNE_JIT="wait")
    kwargs = dict(stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    if os.name == "posix":
        kwargs.update(start_new_session=True, preexec_fn=lambda: os.nice(5))
    try:
        _child = subprocess.Popen([sys.executable, "-m", "arakne.game.warmup", "--behind"], **kwargs)
    except OSError:
        _release_lock()
        return False
    with contextlib.suppress(OSError):
        (jit.cache_dir() / LOCK).write_text(str(_child.pid))
    return True


def _release_lock() -> None:
    folder = jit.cache_dir()
    if folder is not None:
        with contextlib.suppress(OSError):
            (folder / LOCK).unlink()


def end_compilers(root) -> None:
    """End every background compiler that holds a lock under folder ``root`` (benchmarks and tests
    that start a first run in a scratch cache; the compiler would load the machine after them)."""
    import pathlib
    import signal

    for lock in pathlib.Path(root).rglob(LOCK):
        with contextlib.suppress(OSError, ValueError):
            os.kill(int(lock.read_text().strip()), signal.SIGKILL)


def switch_if_ready() -> bool:
    """Swap in the compiled kernels if the background compiler has finished; True when it switched.

    Cheap while it has not (one file test).  A compiler that died without
    finishing is started again.
    """
    global _child
    if jit.mode() != "python" or jit.mode_setting() == "python":
        return False
    if jit.is_complete():
        jit.use_compiled()
        return True
    if _child is not None and _child.poll() is not None:  # it ended without finishing
        _child = None
        start_behind()
    return False


def notice_if_cold(stream=None) -> None:
    """Before ``sim`` or ``render``: say what a first run does, in one line on stderr; silent when warm.

    Running as Python, the compiler starts behind and the run goes on at
    once.  Compiling in this process (``ARAKNE_JIT=wait``), it compiles now.
    """
    stream = sys.stderr if stream is None else stream
    note = jit.cache_note()
    if note:
        print(note, file=stream, flush=True)
    if jit.mode() == "python":
        if start_behind():
            note_behind(stream)
        return
    if not cache_is_cold():
        return
    t0 = time.perf_counter()
    print("arakne: first run: compiling the numba kernels (cached afterwards, a few minutes)...",
          end="", file=stream, flush=True)
    warm_all()
    print(f" done in {time.perf_counter() - t0:.0f} s", file=stream, flush=True)


def note_behind(stream=None) -> None:
    """Say once a process, on stderr, that the kernels compile in the background (a game that
    makes a Simulation on a cold cache hears why its first frames are slow; the CLI says it first)."""
    global _told
    if _told:
        return
    _told = True
    print(BEHIND_NOTE, file=sys.stderr if stream is None else stream, flush=True)


def _main(argv) -> int:
    """``python -m arakne.game.warmup [--behind | --ahead]``: compile and cache every kernel (and build
    the ahead-of-time extension); ``--ahead``: only build that extension, from the cached kernels."""
    if "--ahead" in argv:
        for _label, run in warm_steps():
            run()
        build_ahead()
        return 0
    try:
        warm_all()
    finally:
        if "--behind" in argv:
            _release_lock()
    return 0


if __name__ == "__main__":
    sys.exit(_main(sys.argv[1:]))
