"""numba's decorators for Arakne's kernels, with a cache no edit can make stale.

numba keys a cached kernel on its own source file only: a kernel that inlines
a helper from another file kept running the old helper after an edit of that
file.  Every cached kernel of Arakne is therefore put in a cache folder named
by a digest of all kernel sources (``systems/``, sub-packages included) and
of the numba and Python versions: any edit of any of them gives a fresh
folder, so the next run compiles what it uses and nothing stale is ever
loaded.  Only Arakne's kernels go there; numba's setting for the game's own
kernels is left as it was.

Where the folder goes (the first writable one):

1. ``$ARAKNE_CACHE_DIR``, else ``$NUMBA_CACHE_DIR`` (an empty one means a
   cold start, as benchmarks use it),
2. the package's own ``systems/__pycache__`` (a checkout, a user install),
3. the user's cache folder (``$XDG_CACHE_HOME`` or ``~/.cache``) ``/arakne``,
4. the system's temporary folder.

With none writable the kernels run uncached (compiled in every process),
which :func:`cache_note` says in one line.  Folders of other digests that
were not used for :data:`PRUNE_DAYS` days are removed.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import importlib.util
import os
import pathlib
import sys
import tempfile
import time


@contextlib.contextmanager
def _without_scipy():
    """Hide scipy (or ``scipy.linalg``) from the imports inside, unless it is imported already.

    numba imports scipy, when installed, only to check for a BLAS: the package
    when numba is imported, and ``scipy.linalg`` (about 0.4 s on 2 cores) when
    its first kernel loads.  No Arakne kernel calls BLAS (no ``np.dot``,
    ``@`` or ``np.linalg`` in a kernel); ``systems.tops`` and
    ``systems.surface`` import scipy themselves where they need it.
    """
    hidden = next((name for name in ("scipy", "scipy.linalg") if name not in sys.modules), None)
    if hidden is None:  # the game imported it already: nothing to save
        yield
        return
    sys.modules[hidden] = None  # importing it raises ImportError meanwhile
    try:
        yield
    finally:
        if hidden in sys.modules and sys.modules[hidden] is None:
            del sys.modules[hidden]


__all__ = ["njit", "prange", "source_key", "cache_dir", "cache_note", "is_cold", "numba_module"]

_numba = None


def numba_module():
    """numba, imported on first need (a process on the ahead-of-time kernels never needs it)."""
    global _numba
    if _numba is None:
        with _without_scipy():
            import numba
        _numba = numba
    return _numba


def __getattr__(name: str):
    if name == "prange":  # ``from arakne.systems.jit import prange`` in a kernel module
        return numba_module().prange if mode() == "compiled" else range
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


SOURCES = pathlib.Path(__file__).resolve().parent
"""The folder of the kernel sources (its ``*.py`` files and sub-packages')."""
PRUNE_DAYS = 14.0
"""A cache folder of another digest unused this long is removed."""
_STAMP = "last-used"


@functools.lru_cache(maxsize=None)
def source_key() -> str:
    """A digest of every kernel source file, numba's version and Python's (16 hex digits)."""
    h = hashlib.sha256()
    h.update(f"numba {_numba_version()} python {sys.version_info[:3]}".encode())
    for path in sorted(SOURCES.rglob("*.py")):
        rel = path.relative_to(SOURCES).as_posix()
        if "__pycache__" in rel:
            continue
        h.update(rel.encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()[:16]


def _numba_version() -> str:
    """numba's version, read from its version file (importing numba to ask costs 0.2 s)."""
    import re

    spec = importlib.util.find_spec("numba")
    try:
        text = pathlib.Path(spec.origin).with_name("_version.py").read_text()
        return re.search(r'"version": "([^"]+)"', text).group(1)
    except (AttributeError, OSError, TypeError):
        return numba_module().__version__


def _writable(folder: pathlib.Path) -> bool:
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = folder / f".probe-{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
        return True
    except OSError:
        return False


def _roots():
    for var in ("ARAKNE_CACHE_DIR", "NUMBA_CACHE_DIR"):
        if os.environ.get(var):
            yield pathlib.Path(os.environ[var]).expanduser()
            return  # a folder the user named: that one or none
    yield SOURCES / "__pycache__"
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    yield pathlib.Path(base) / "arakne"
    yield pathlib.Path(tempfile.gettempdir()) / f"arakne-{os.getuid() if hasattr(os, 'getuid') else 'user'}"


def _prune(root: pathlib.Path, keep: str) -> None:
    """Remove the digest folders under ``root`` other than ``keep`` unused for PRUNE_DAYS."""
    import shutil

    now = time.time()
    try:
        entries = list(root.glob("numba-*"))
    except OSError:
        return
    for entry in entries:
        if entry.name == keep:
            continue
        try:
            used = (entry / _STAMP).stat().st_mtime
        except OSError:
            used = entry.stat().st_mtime if entry.exists() else now
        if now - used > PRUNE_DAYS * 86400:
            shutil.rmtree(entry, ignore_errors=True)


@functools.lru_cache(maxsize=None)
def cache_dir() -> pathlib.Path | None:
    """The cache folder of this build's kernels, or None when no folder is writable."""
    name = f"numba-{source_key()}"
    for root in _roots():
        folder = root / name
        if _writable(folder):
            stamp = folder / _STAMP
            with contextlib.suppress(OSError):
                if not stamp.exists() or time.time() - stamp.stat().st_mtime > 86400:
                    stamp.write_bytes(b"")
                    _prune(root, name)
            return folder
    return None


def cache_note() -> str | None:
    """One line to print when kernels cannot be cached (no writable folder), else None."""
    if cache_dir() is not None:
        return None
    return ("arakne: no writable folder for the compiled kernels' cache (set ARAKNE_CACHE_DIR); "
            "they are compiled anew in every run")


def is_cold() -> bool:
    """True when this build's cache holds no compiled kernel yet (the first run compiles)."""
    folder = cache_dir()
    if folder is None:
        return True
    try:
        return not any(p.suffix == ".nbi" for p in folder.rglob("*.nbi"))
    except OSError:
        return True


MODES = ("auto", "wait", "python")
"""``ARAKNE_JIT``: ``auto`` (default) compiles behind a first run that walks on
the kernels as plain Python and, once they are cached, runs on the kernels
compiled ahead of time (:mod:`systems.aot`) without importing numba; ``wait``
runs on numba's JIT, compiling each kernel when first called (the process
waits); ``python`` never compiles (debugging)."""
COMPLETE = "complete"
"""The file a finished warm-up leaves in the cache folder: every kernel is cached."""


def mode_setting() -> str:
    value = os.environ.get("ARAKNE_JIT", "auto").strip().lower() or "auto"
    return value if value in MODES else "auto"


def is_complete() -> bool:
    """True when a warm-up has cached every kernel of this build."""
    folder = cache_dir()
    return folder is not None and (folder / COMPLETE).exists()


def is_ahead_built() -> bool:
    """True when the ahead-of-time extension of this build is there (:mod:`systems.aot`), or failed to build."""
    from arakne.systems import aot

    folder = cache_dir()
    return folder is not None and any((folder / aot.FOLDER / name).exists() for name in (aot.SPEC, aot.FAILED))


def mark_complete() -> None:
    folder = cache_dir()
    if folder is not None:
        with contextlib.suppress(OSError):
            (folder / COMPLETE).write_bytes(b"")


def _start_mode() -> str:
    """``compiled``, ``aot`` or ``python``: how kernels are decorated in this process."""
    global _aot_table
    setting = mode_setting()
    if setting == "python":
        return "python"
    if setting == "wait" or os.environ.get("NUMBA_DISABLE_JIT") == "1" or cache_dir() is None:
        return "compiled"  # nothing to compile behind (or numba is off anyway)
    if not is_complete():
        return "python"
    from arakne.systems import aot

    _aot_table = aot.load(cache_dir())
    return "compiled" if _aot_table is None else "aot"


_mode: str | None = None
_aot_table = None
_python_kernels: list = []
"""(function, signatures, options, stand-in) of the kernels decorated while not on numba's JIT."""
_swapped: dict = {}
"""id of a stand-in -> (the stand-in, its dispatcher), after :func:`use_compiled`."""
compiled_kernels: list = []
"""(function, njit options, dispatcher) of every kernel compiled in this process (the ahead-of-time build reads it)."""


def mode() -> str:
    """``compiled`` (numba dispatchers), ``aot`` (the ahead-of-time kernels, until one is missing) or
    ``python`` (plain functions until :func:`use_compiled`)."""
    global _mode
    if _mode is None:
        _mode = _start_mode()
    return _mode


def _decorate(func, signatures: tuple, options: dict):
    python = options.pop("python", None)
    current = mode()
    if current == "python":
        stand_in = func if python is None else python
        _python_kernels.append((func, signatures, options, stand_in))
        return stand_in
    if current == "aot" and not signatures:
        from arakne.systems import aot

        stand_in = aot.stand_in(_aot_table, func, options, compiled_for)
        _python_kernels.append((func, signatures, options, stand_in))
        return stand_in
    return _compiled(func, signatures, options)


def compiled_for(stand_in):
    """The numba dispatcher of a kernel's stand-in, switching the process to numba's JIT first."""
    use_compiled()
    return _swapped[id(stand_in)][1]


@functools.lru_cache(maxsize=None)
def _prime_numba() -> None:
    """Import numba's array lowering (its first kernel would) without its BLAS probe's scipy.linalg.

    The probe's answer only picks BLAS for ``np.convolve`` and ``np.correlate``;
    it is restored when scipy is installed, so a game's own kernels behave as
    before (``np.dot`` and ``np.linalg`` import scipy when they are compiled).
    """
    numba_module()
    with _without_scipy():
        from numba.np import arraymath
    if not arraymath._HAVE_BLAS and importlib.util.find_spec("scipy") is not None:
        arraymath._HAVE_BLAS = True


def _compiled(func, signatures: tuple, options: dict):
    dispatcher = _dispatcher(func, signatures, options)
    compiled_kernels.append((func, dict(options), dispatcher))
    return dispatcher


def _dispatcher(func, signatures: tuple, options: dict):
    _prime_numba()
    numba = numba_module()
    if not options.get("cache"):
        return numba.njit(*signatures, **options)(func)
    folder = cache_dir()
    if folder is None:
        return numba.njit(*signatures, **{**options, "cache": False})(func)
    previous = numba.config.CACHE_DIR
    numba.config.CACHE_DIR = str(folder)  # read once, when the dispatcher picks its cache
    try:
        return numba.njit(*signatures, **options)(func)
    finally:
        numba.config.CACHE_DIR = previous


def njit(*args, **options):
    """``numba.njit`` (same arguments) whose ``cache=True`` uses :func:`cache_dir`, a source-keyed folder.

    While the process runs its kernels as Python (:func:`mode`), the plain
    function is returned and remembered for :func:`use_compiled`; or
    ``python=``, a plain function that gives the same results where the
    kernel's own Python would not (one relying on ``error_model="numpy"``:
    a Python float divided by zero raises instead of giving inf or NaN).
    """
    if len(args) == 1 and callable(args[0]) and not options:
        return _decorate(args[0], (), {})
    return lambda func: _decorate(func, args, dict(options))


def use_compiled() -> int:
    """Swap every kernel that runs as Python (or ahead of time) for its numba dispatcher (loaded from the cache).

    Every module of the package that holds a kernel under a name (its own,
    or imported from another kernel module) gets the dispatcher there, so
    kernels that call each other compile against dispatchers; a kernel
    module's ``prange`` becomes numba's again.  Returns how many kernels
    were swapped.  Python, ahead-of-time and JIT kernels give the same
    numbers bit for bit (tested on the shipped levels), so a run that
    switches half way traces as one that never switched.
    """
    global _mode
    if mode() not in ("python", "aot"):
        return 0
    swap = {id(stand_in): _compiled(func, sig, opts) for func, sig, opts, stand_in in _python_kernels}
    _swapped.update({id(stand_in): (stand_in, swap[id(stand_in)]) for _f, _s, _o, stand_in in _python_kernels})
    prange = numba_module().prange
    package = __name__.rsplit(".", 2)[0] + "."
    for name, module in list(sys.modules.items()):
        if not name.startswith(package) or module is None:
            continue
        space = vars(module)
        for key, value in list(space.items()):
            if id(value) in swap and callable(value):
                space[key] = swap[id(value)]
            elif key == "prange" and value is range:
                space[key] = prange
            elif hasattr(value, "swap_builds") and not isinstance(value, type):  # a parallel.Twin: its two builds
                value.swap_builds(swap)
    count = len(swap)
    _python_kernels.clear()
    _mode = "compiled"
    return count
