"""The kernels compiled ahead of time: one extension module a process imports without numba.

numba's import and its first cached kernel cost about 0.5 s before any work,
however few kernels a run uses.  Once a machine's cache is complete, the
warm-up compiles every kernel signature it saw (its own calls and short runs
of the shipped levels) a second time with ``numba.pycc`` into one extension
module, next to the JIT cache in the source-keyed folder of
:func:`systems.jit.cache_dir` (an edit of any kernel source gives a new
folder, so it is never stale).  A later process imports that module in a
millisecond and calls it through a *guard* per kernel: the guard checks that
the arguments have exactly the types of one compiled signature (the
extension's own wrappers do not check, and a wrong array would crash) and
calls it.  Anything else — a signature never seen, a parallel-sized batch
repeated, a kernel left out — makes the process switch to numba's JIT
(:func:`systems.jit.use_compiled`), whose results are the same bit for bit.

This module imports numba only in :func:`build`.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import importlib.machinery
import importlib.util
import inspect
import json
import marshal
import os
import pathlib
import sys
import tempfile

import numpy as np

__all__ = ["FOLDER", "MODULE", "SPEC", "PARALLEL_SECONDS", "build", "load", "stand_in", "misses"]

FOLDER = "aot"
"""The sub-folder of the cache folder holding the extension and its spec."""
MODULE = "arakne_kernels"
"""The extension module's name (also its init symbol's)."""
SPEC = "kernels.json"
"""The spec: for every exported symbol, its kernel and its argument types (written last: the module is ready)."""
FAILED = "failed.txt"
"""Left when the build failed (e.g. no C compiler), saying why: the JIT serves, and no build is tried again."""
GUARDS = "guards.bin"
"""The kernels' guard factories, compiled Python (``marshal``, headed by the interpreter's magic number)."""
PARALLEL_SECONDS = 0.5
"""A process switches to numba's parallel builds once parallel-sized batches have taken this long (s) in
all on the serial builds ahead of time: a big crowd does in its first seconds, the shipped levels never
(on two cores the parallel builds gain little below a thousand spiders, and the switch costs 0.5 s)."""
FORMAT = 1

_misses: list[str] = []


def misses() -> list[str]:
    """Why this process left the ahead-of-time kernels (empty while it has not), for tests and benchmarks."""
    return list(_misses)


# --- the spec of an argument type (written with numba at build time, read without it) ---

def _arg_spec(t):
    """A numba type as JSON (``None`` when a guard could not check it, so the signature is left out)."""
    from numba.core import types
    from numba.np.numpy_support import as_dtype

    if isinstance(t, types.Array):
        if t.dtype not in types.number_domain and not isinstance(t.dtype, types.Boolean):
            return None
        return ["array", as_dtype(t.dtype).str, t.ndim, t.layout, bool(t.mutable), bool(t.aligned)]
    if isinstance(t, types.Boolean):
        return ["bool"]
    if isinstance(t, (types.Integer, types.Float)) and not isinstance(t, types.IntegerLiteral):
        return ["scalar", np.dtype(str(t)).str]
    if isinstance(t, types.UniTuple):
        inner = _arg_spec(t.dtype)
        return None if inner is None else ["unituple", t.count, inner]
    if isinstance(t, types.Tuple):
        inner = [_arg_spec(x) for x in t.types]
        return None if any(x is None for x in inner) else ["tuple", inner]
    if isinstance(t, types.NoneType):
        return ["none"]
    return None


# --- guards: generated Python that checks the arguments, then calls the compiled function ---

def _check_expr(name: str, spec, consts: dict) -> str:
    kind = spec[0]
    if kind == "array":
        dtype, ndim, layout, mutable, aligned = spec[1:]
        d = consts.setdefault(("dtype", dtype), f"_d{len(consts)}")
        parts = [f"type({name}) is _ndarray", f"{name}.dtype == {d}", f"{name}.ndim == {ndim}"]
        if layout == "C":
            parts.append(f"{name}.flags.c_contiguous")
        elif layout == "F":
            parts.append(f"{name}.flags.f_contiguous")
        parts.append(f"{name}.flags.writeable" if mutable else f"not {name}.flags.writeable")
        if aligned:
            parts.append(f"{name}.flags.aligned")
        return "(" + " and ".join(parts) + ")"
    if kind == "bool":
        return f"({name} is True or {name} is False or type({name}) is _bool_)"
    if kind == "scalar":
        dtype = spec[1]
        t = consts.setdefault(("scalar", dtype), f"_d{len(consts)}")
        py = {"<f8": "float", "<i8": "int"}.get(dtype)
        exact = f"type({name}) is {t}"
        return f"(type({name}) is {py} or {exact})" if py else f"({exact})"
    if kind == "unituple":
        count, inner = spec[1], spec[2]
        item = _check_expr("_x", inner, consts)
        return f"(type({name}) is tuple and len({name}) == {count} and all({item} for _x in {name}))"
    if kind == "tuple":
        inner = spec[1]
        items = [_check_expr(f"{name}[{i}]", s, consts) for i, s in enumerate(inner)]
        return f"(type({name}) is tuple and len({name}) == {len(inner)}" + "".join(f" and {x}" for x in items) + ")"
    if kind == "none":
        return f"({name} is None)"
    raise ValueError(f"unknown argument spec {spec!r}")


def _memo_expr(name: str, spec, memo: str, consts: dict) -> str:
    """The check of an argument, remembered for a tuple: a tuple checked once is known by its id after
    (it cannot change, and the memo holds it, so its id is not reused)."""
    check = _check_expr(name, spec, consts)
    if spec[0] in ("unituple", "tuple"):
        return f"(id({name}) in {memo} or ({check} and _keep({memo}, {name})))"
    return check


def _keep(memo: dict, value) -> bool:
    if len(memo) >= 256:  # tuples made anew every call: forget them rather than grow
        memo.clear()
    memo[id(value)] = value
    return True


def _params(func) -> list[str] | None:
    """The parameter names of ``func``, or None when a guard cannot take them (``*args``, keywords only)."""
    params = list(inspect.signature(func).parameters.values())
    if any(p.kind not in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD) for p in params):
        return None
    return [p.name for p in params]


def _factory_source(factory: str, name: str, names: list[str], specs_list: list, consts: dict) -> str:
    """The source of ``def factory(_fallback, _f0, _f1, ...)``, which returns the guard ``name``.

    The guard has the kernel's parameters and calls the first ``_fK`` whose
    argument specs match, else ``_fallback``.  The arrays of the last call
    are held: on the next call an argument that is the very same object (the
    usual case: a crowd's arrays live across frames) needs no check, and any
    other is checked in full; a tuple checked once is remembered by id.
    """
    held = [n for i, n in enumerate(names) if any(s[i][0] in ("array", "unituple", "tuple") for s in specs_list)]
    cells = {n: f"_c_{n}" for n in held}
    memos = [f"_m{k}_{n}" for k in range(len(specs_list)) for n in names
             if specs_list[k][names.index(n)][0] in ("unituple", "tuple")]
    args = ", ".join(names)
    keep_cells = [f"        {cells[n]} = {n}" for n in held]
    lines = [f"def {name}({args}):", f"    nonlocal _last{''.join(', ' + c for c in cells.values())}"]
    for k, specs in enumerate(specs_list):
        fast = [f"({n} is {cells[n]} or {_memo_expr(n, s, f'_m{k}_{n}', consts)})" if n in cells
                else _check_expr(n, s, consts) for n, s in zip(names, specs)]
        # the export is read last and written around the cells (-1, the cells, k): a call from another
        # thread meanwhile never pairs one export with the arrays checked for another
        lines.append("    if " + " and ".join([*fast, f"_last == {k}"]) + ":")
        lines += keep_cells
        lines.append(f"        return _f{k}({args})")
    for k, specs in enumerate(specs_list):
        full = [_memo_expr(n, s, f"_m{k}_{n}", consts) for n, s in zip(names, specs)]
        lines.append("    if " + " and ".join(full or ["True"]) + ":")
        lines.append("        _last = -1")
        lines += keep_cells
        lines.append(f"        _last = {k}")
        lines.append(f"        return _f{k}({args})")
    lines.append(f"    return _fallback({args})")
    inits = ["    _last = -1"] + [f"    {c} = None" for c in cells.values()] + [f"    {m} = {{}}" for m in memos]
    head = f"def {factory}(_fallback{''.join(f', _f{k}' for k in range(len(specs_list)))}):"
    return "\n".join([head, *inits, *("    " + line for line in lines), f"    return {name}", ""])


def _consts_source(consts: dict) -> str:
    return "".join(f"{const} = _np.dtype({dtype!r}){'' if kind == 'dtype' else '.type'}\n"
                   for (kind, dtype), const in consts.items())


_SPACE = {"_np": np, "_ndarray": np.ndarray, "_bool_": np.bool_, "_keep": _keep}


def _body(func, options: dict) -> tuple[str, str]:
    """(module, qualname) of the body ``func`` compiles: ``systems.parallel.twin``'s parallel copy is its serial body."""
    qualname = func.__qualname__
    if options.get("parallel") and qualname.endswith("_parallel"):
        qualname = qualname[: -len("_parallel")]
    return func.__module__, qualname


def _named(guard, func):
    guard.__name__ = func.__name__
    guard.__doc__ = func.__doc__
    guard.__qualname__ = func.__qualname__
    guard.__module__ = func.__module__
    guard.__wrapped__ = func
    return guard


def _guard(func, exports, fallback):
    """``func``'s guard over ``exports`` (a list of (compiled function, argument specs)), made now.

    The ahead-of-time build writes every kernel's guard factory compiled
    (:func:`build`); this makes one from scratch (a kernel without a
    factory, and the tests).
    """
    names = _params(func)
    if names is None:
        return None
    exports = [(fn, specs) for fn, specs in exports if len(specs) == len(names)]
    if not exports:
        return None
    consts: dict = {}
    factory = _factory_source("_make", func.__name__, names, [specs for _fn, specs in exports], consts)
    space = dict(_SPACE)
    exec(compile(_consts_source(consts) + factory, f"<aot guard of {_name(func)}>", "exec"), space)
    return _named(space["_make"](fallback, *(fn for fn, _specs in exports)), func)


# --- loading ---

def _so(folder: pathlib.Path, name: str) -> pathlib.Path:
    return folder / FOLDER / (name + importlib.machinery.EXTENSION_SUFFIXES[0])


def _import(path: pathlib.Path, name: str):
    loader = importlib.machinery.ExtensionFileLoader(name, str(path))
    module = importlib.util.module_from_spec(importlib.util.spec_from_loader(name, loader))
    loader.exec_module(module)
    return module


class _Table:
    """The compiled functions of every kernel: (module, qualname) -> [(function, argument specs)], and the
    kernels' guard factories (compiled at build time, see :func:`build`)."""

    def __init__(self, modules: dict, spec, factories: dict):
        self.by_kernel: dict[tuple[str, str], list] = {}
        for entry in spec["kernels"]:
            fn = getattr(modules[entry["library"]], entry["symbol"], None)
            if fn is not None:
                self.by_kernel.setdefault((entry["module"], entry["qualname"]), []).append((fn, entry["args"]))
        self.factories = {}
        for key, (factory, count) in spec.get("guards", {}).items():
            module, qualname = key.split(":")
            if factory in factories and len(self.by_kernel.get((module, qualname), ())) == count:
                self.factories[(module, qualname)] = factories[factory]


def _key() -> str:
    """What the extension was built for: Python, the platform, and the CPU (see :func:`_cpu_key`)."""
    machine = os.uname().machine if hasattr(os, "uname") else ""
    return f"{sys.version_info[:3]} {sys.platform} {machine} {_cpu_key() or 'generic'}"


@functools.lru_cache(maxsize=1)
def _cpu_key() -> str | None:
    """A digest of this CPU's model and instruction-set flags (Linux's ``/proc/cpuinfo``), else None.

    With it the extension is compiled for this CPU (about 13 % faster for a
    hundred spiders than for a generic x86-64), and a cache folder shared
    with a machine of another CPU is not loaded there; without it, generic.
    """
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as f:
            lines = []
            for line in f:
                if not line.strip():
                    break
                if line.split(":")[0].strip() in ("vendor_id", "model name", "flags", "Features", "CPU part"):
                    lines.append(line.strip())
    except OSError:
        return None
    return hashlib.sha256("\n".join(lines).encode()).hexdigest()[:16] if lines else None


def load(folder: pathlib.Path | None):
    """The ahead-of-time kernels of the cache folder ``folder``, or None (none built, or unusable here)."""
    if folder is None:
        return None
    try:
        spec = json.loads((folder / FOLDER / SPEC).read_text())
    except (OSError, ValueError):
        return None
    if spec.get("format") != FORMAT or spec.get("key") != _key():
        return None
    try:
        modules = {name: _import(_so(folder, name), name) for name in spec["libraries"]}
    except (ImportError, OSError, KeyError):
        return None
    factories = {}
    with contextlib.suppress(OSError, ValueError, EOFError, TypeError):
        data = (folder / FOLDER / GUARDS).read_bytes()
        if data.startswith(importlib.util.MAGIC_NUMBER):
            space = dict(_SPACE)
            exec(marshal.loads(data[len(importlib.util.MAGIC_NUMBER):]), space)  # noqa: S102 - our own build's
            factories = {k: v for k, v in space.items() if k.startswith("_g")}
    return _Table(modules, spec, factories)


def stand_in(table, func, options: dict, compiled_for):
    """What a kernel is in a process on ahead-of-time kernels: its guard, else a switch to numba's JIT.

    ``compiled_for(stand_in)`` switches the process to numba's JIT (once) and
    gives the kernel's dispatcher.
    """
    key = _body(func, options)
    parallel = bool(options.get("parallel"))
    exports = table.by_kernel.get(key, []) if table is not None else []
    holder: list = []

    def switch(*args, **kwargs):
        if len(_misses) < 16:
            _misses.append(_explain(func, exports, args, kwargs, parallel))
        return compiled_for(holder[0])(*args, **kwargs)

    factory = table.factories.get(key) if table is not None else None
    if factory is not None:
        guard = _named(factory(switch, *(fn for fn, _specs in exports)), func)
    else:
        guard = _guard(func, exports, switch) if exports else None
    if guard is not None and parallel:
        guard = _timed(guard, switch, PARALLEL_SECONDS)
    if guard is None:
        def guard(*args, **kwargs):
            return switch(*args, **kwargs)

        _named(guard, func)
    holder.append(guard)
    return guard


def _timed(guard, fallback, limit: float):
    """``guard`` until the calls through it have taken ``limit`` seconds in all, ``fallback`` after."""
    import time

    clock = time.perf_counter
    spent = [0.0]

    @functools.wraps(guard)
    def timed(*args, **kwargs):
        if spent[0] > limit:
            return fallback(*args, **kwargs)
        t = clock()
        out = guard(*args, **kwargs)
        spent[0] += clock() - t
        return out

    timed.spent = spent
    return timed


def _explain(func, exports, args, kwargs, parallel) -> str:
    """One line: the kernel, and why no compiled signature took the call."""
    where = f"{func.__module__}.{func.__qualname__}"
    if not exports:
        return f"{where}: not compiled ahead of time"
    try:
        bound = inspect.signature(func).bind(*args, **kwargs)
    except TypeError as err:
        return f"{where}: {err}"
    values = list(bound.arguments.items())
    first = []
    for _fn, specs in exports:
        for (name, value), spec in zip(values, specs):
            consts: dict = {}
            expr = _check_expr("x", spec, consts)
            space = dict(_SPACE, x=value)
            exec(_consts_source(consts), space)  # noqa: S102 - our own generated constants
            if not eval(expr, space):  # noqa: S307 - our own generated check
                first.append(f"{name} is {_describe(value)}, compiled for {_spec_text(spec)}")
                break
        else:
            return (f"{where}: parallel-sized batches took {PARALLEL_SECONDS} s on the serial build"
                    if parallel else f"{where}: ?")
    return f"{where}: " + "; or ".join(first)


def _spec_text(spec) -> str:
    if spec[0] == "array":
        return f"{np.dtype(spec[1])}[{spec[2]}d,{spec[3]}{'' if spec[4] else ',ro'}]"
    if spec[0] == "scalar":
        return str(np.dtype(spec[1]))
    if spec[0] == "unituple":
        return f"({_spec_text(spec[2])})x{spec[1]}"
    return spec[0]


def _describe(a) -> str:
    if isinstance(a, np.ndarray):
        order = "C" if a.flags.c_contiguous else "F" if a.flags.f_contiguous else "A"
        return f"{a.dtype}[{a.ndim}d,{order}{'' if a.flags.writeable else ',ro'}]"
    if isinstance(a, tuple):
        return "(" + ",".join(_describe(x) for x in a[:3]) + (",…" if len(a) > 3 else "") + f")x{len(a)}"
    return type(a).__name__


# --- building ---

_PLAIN = {"cache", "nogil", "parallel", "python"}
"""The njit options that leave a kernel's numbers as pycc compiles them (others, e.g. error_model, do not)."""


def build(folder: pathlib.Path, dispatchers) -> int:
    """Compile every signature the ``dispatchers`` have into the extension in ``folder`` (numba's pycc).

    ``dispatchers`` yields (numba dispatcher, njit options); a parallel build's
    signatures are compiled for its serial body.  Returns how many signatures
    were compiled; the spec is removed first and written last, so a
    half-built folder is never loaded.
    """
    from arakne.systems.jit import numba_module

    numba_module()
    entries = []
    seen: dict[tuple, set] = {}
    for d, options in dispatchers:
        if set(options) - _PLAIN or options.get("inline", "never") != "never":
            continue
        func = d.py_func
        module, qualname = _body(func, options)
        if _params(func) is None:
            continue
        done = seen.setdefault((module, qualname), set())
        for sig in d.nopython_signatures:
            specs = [_arg_spec(t) for t in sig.args]
            if any(s is None for s in specs) or str(sig.args) in done:
                continue
            done.add(str(sig.args))
            entries.append((func, sig, {"module": module, "qualname": qualname,
                                        "symbol": f"k{len(entries)}", "args": specs}))
    target = folder / FOLDER
    target.mkdir(parents=True, exist_ok=True)
    with contextlib.suppress(OSError):
        (target / SPEC).unlink()  # not loadable while it is rebuilt
    kept, libraries, todo = [], [], entries
    # pycc types each export in one context: a kernel it cannot type beside the others (it happens, rarely)
    # is built again alone, in a second library
    for name in (MODULE, MODULE + "_alone"):
        if not todo:
            break
        failed = _compile(todo, name, target)
        libraries.append(name)
        kept += [dict(e, library=name) for func, _s, e in todo if _name(func) not in failed]
        todo = [t for t in todo if _name(t[0]) in failed]
    guards = _write_guards(target, entries, kept)
    spec = {"format": FORMAT, "key": _key(), "libraries": libraries, "kernels": kept, "guards": guards,
            "left_out": sorted({_name(t[0]) for t in todo})}
    partial = target / (SPEC + ".tmp")
    partial.write_text(json.dumps(spec))
    os.replace(partial, target / SPEC)
    return len(kept)


def _write_guards(target: pathlib.Path, entries, kept) -> dict:
    """Compile the guard factory of every kernel in ``kept`` into :data:`GUARDS`; ``{key: (factory, exports)}``."""
    funcs = {(e["module"], e["qualname"]): func for func, _s, e in entries}
    groups: dict[tuple, list] = {}
    for e in kept:
        groups.setdefault((e["module"], e["qualname"]), []).append(e["args"])
    consts: dict = {}
    parts, guards = [], {}
    for i, (key, specs_list) in enumerate(groups.items()):
        func = funcs[key]
        names = _params(func)
        if names is None or any(len(specs) != len(names) for specs in specs_list):
            continue
        parts.append(_factory_source(f"_g{i}", func.__name__, names, specs_list, consts))
        guards[f"{key[0]}:{key[1]}"] = (f"_g{i}", len(specs_list))
    code = compile(_consts_source(consts) + "\n".join(parts), "<arakne ahead-of-time guards>", "exec")
    partial = target / (GUARDS + ".tmp")
    partial.write_bytes(importlib.util.MAGIC_NUMBER + marshal.dumps(code))
    os.replace(partial, target / GUARDS)
    return guards


def _compile(entries, name: str, target: pathlib.Path) -> set:
    """Build the extension ``name`` of ``entries`` in ``target``; the names of the kernels left out."""
    import warnings

    from numba.pycc import CC

    failed: set[str] = set()
    with tempfile.TemporaryDirectory(dir=target) as tmp:
        with warnings.catch_warnings(), _stub_failures(failed):
            warnings.simplefilter("ignore")
            cc = CC(name)
            cc.output_dir = tmp
            cc.target_cpu = "host" if _cpu_key() else ""  # this CPU's instructions, where it can be told
            for func, sig, entry in entries:
                cc.export(entry["symbol"], sig)(func)
            cc.compile()
        final = _so(target.parent, name)
        os.replace(pathlib.Path(tmp) / final.name, final)
    return failed


def _name(func) -> str:
    return f"{func.__module__}.{func.__qualname__}"


@contextlib.contextmanager
def _stub_failures(failed: set):
    """While pycc compiles: a kernel it cannot type (pycc types a few kernels the JIT takes, not all)
    is compiled as a stub that is never called, its name put in ``failed``; the rest still build.

    pycc compiles its exports one by one with ``numba.pycc.compiler.compile_extra``; that name is
    wrapped for the build only.
    """
    from numba.core import types
    from numba.core.errors import NumbaError
    from numba.pycc import compiler

    original = compiler.compile_extra

    def compile_extra(typingctx, targetctx, func, args, return_type, flags, locals, **kws):
        try:
            return original(typingctx, targetctx, func, args, return_type, flags, locals, **kws)
        except NumbaError:
            failed.add(_name(func))
            names = ", ".join(f"a{i}" for i in range(len(args)))
            space: dict = {}
            exec(f"def stub({names}):\n    return None\n", space)
            return original(typingctx, targetctx, space["stub"], args, types.none, flags, locals, **kws)

    compiler.compile_extra = compile_extra
    try:
        yield
    finally:
        compiler.compile_extra = original
