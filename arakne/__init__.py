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


def _writable_folder(path: str) -> bool:
    """True when ``path`` is (or can be made) a folder we can write a file in, as numba's cache needs."""
    import tempfile

    try:
        _os.makedirs(path, exist_ok=True)
        tempfile.TemporaryFile(dir=path).close()
        return True
    except (OSError, ValueError):
        return False


def _numba_cache_folder() -> None:
    """Give numba a cache folder it can write, before any kernel is compiled.

    numba caches next to the sources (``systems/__pycache__``), else in the
    user's cache folder; given ``NUMBA_CACHE_DIR`` it uses only that.  On a
    read-only install run by a user without a writable home (or a
    ``NUMBA_CACHE_DIR`` that cannot be written) it would refuse at import with
    "cannot cache function"; instead the kernels are cached in a folder of the
    system's temporary folder, said in one line on stderr.
    """
    import sys
    import tempfile

    given = _os.environ.get("NUMBA_CACHE_DIR")
    if given:
        if _writable_folder(given):
            return
        why = f"NUMBA_CACHE_DIR {given!r} cannot be written"
    else:
        here = _os.path.dirname(_os.path.abspath(__file__))
        sources = [_os.path.join(here, "..", "systems"), _os.path.join(here, "systems")]
        folder = next((p for p in sources if _os.path.isdir(p)), None)
        if folder is None or _writable_folder(_os.path.join(folder, "__pycache__")):
            return
        home_cache = _os.path.join(_os.environ.get("XDG_CACHE_HOME") or _os.path.expanduser("~/.cache"), "numba")
        if _writable_folder(home_cache):
            return  # numba's own second choice works
        why = "the install and the home folder cannot be written"
    try:
        uid = _os.getuid()
    except AttributeError:  # pragma: no cover - Windows
        uid = 0
    fallback = _os.path.join(tempfile.gettempdir(), f"arakne-numba-cache-{uid}")
    if not _writable_folder(fallback):
        try:
            fallback = tempfile.mkdtemp(prefix="arakne-numba-cache-")
        except OSError:
            fallback = None
    if fallback is None:
        print(f"arakne: {why} and no temporary folder either: the kernels compile on every run "
              "(set NUMBA_CACHE_DIR to a writable folder)", file=sys.stderr)
        _os.environ["NUMBA_CACHE_DIR"] = ""
        return
    _os.environ["NUMBA_CACHE_DIR"] = fallback
    config = sys.modules.get("numba.core.config")
    if config is not None:  # numba was imported first: it read the environment already
        config.CACHE_DIR = fallback
    print(f"arakne: {why}; caching the compiled kernels in {fallback}", file=sys.stderr)


_numba_cache_folder()

