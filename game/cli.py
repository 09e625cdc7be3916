"""The ``arakne`` command line (the commands: README; outputs and exit statuses: docs/outputs.md).

Every bad input ends as one ``error: ...`` line on stderr and exit status 2,
never a traceback.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import signal
import sys
import time

from arakne.game.commands.common import check_target as _check_target
from arakne.game.commands.common import load_mods as _load_mods
from arakne.game.commands.common import open_out as _open_out
from arakne.game.commands.common import report_failure
from arakne.game.commands.common import same_file as _same_file
from arakne.game.constants import DEFAULT_DT, MAX_PAIRS
from arakne.game.errors import UserError, printable

EXIT_USAGE = 2


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, no usage dump
        raise UserError(None, None, message)


class Terminated(KeyboardInterrupt):
    """SIGTERM, ended like Ctrl+C: the trace keeps every finished frame."""


def _whole(flag: str, lo: int = 1, hi: int = 10_000_000):
    """A type for a count: plain digits only (no spaces, no ``5_0``), in lo..hi."""
    def parse(text: str) -> int:
        if not re.fullmatch(r"[0-9]+", text):
            raise UserError(None, flag, "expected a whole number", got=text)
        value = int(text)
        if not lo <= value <= hi:
            raise UserError(None, flag, f"must be between {lo} and {hi}", got=value)
        return value
    return parse


_positive_int = _whole  # the old name, for callers outside this module


def _file_name(flag: str):
    def parse(text: str) -> str:
        if not text.strip():
            raise UserError(None, flag, "expected a file name", got=text)
        return text
    return parse


def _dt(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise UserError(None, "--dt", "expected a number of seconds", got=text) from None
    if not math.isfinite(value) or not 0.0 < value <= 0.1:
        raise UserError(None, "--dt", "must be a time step in seconds, 0 < dt <= 0.1", got=text)
    return value


def _xz(text: str) -> tuple[float, float]:
    parts = text.split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        x, z = (float(p) for p in parts)
    except ValueError:
        raise UserError(None, "--target", "expected X,Z (two numbers, comma-separated)", got=text) from None
    if not (math.isfinite(x) and math.isfinite(z)):
        raise UserError(None, "--target", "coordinates must be finite", got=text)
    return x, z


def _size(text: str) -> tuple[int, int]:
    parts = text.lower().split("x")
    if len(parts) != 2 or not all(re.fullmatch(r"[0-9]+", p) for p in parts):
        raise UserError(None, "--size", "expected WIDTHxHEIGHT, e.g. 640x360", got=text)
    w, h = (int(p) for p in parts)
    if not (16 <= w <= 7680 and 16 <= h <= 4320):
        raise UserError(None, "--size", "width and height must be 16..7680 x 16..4320", got=text)
    return w, h


NEGATIVE_VALUE_OPTIONS = ("--target",)
"""Options whose value may start with ``-`` (``--target -5,3``)."""


def _join_negative_values(argv: list[str]) -> list[str]:
    """``--target -5,3`` -> ``--target=-5,3``: argparse would take ``-5,3`` for an option."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        arg = argv[i]
        if (arg in NEGATIVE_VALUE_OPTIONS and i + 1 < len(argv)
                and re.fullmatch(r"-[0-9.]", argv[i + 1][:2])):
            out.append(f"{arg}={argv[i + 1]}")
            i += 2
            continue
        out.append(arg)
        i += 1
    return out


# -- the parser ---------------------------------------------------------------
# One small function a subcommand; a new subcommand adds one function, one
# line in SUBCOMMANDS and one entry in COMMANDS.

def _add_level(p, default=None) -> None:
    if default is None:
        p.add_argument("level", metavar="LEVEL", help="a level file or the name of a shipped level")
    else:
        p.add_argument("level", metavar="LEVEL", nargs="?", default=default,
                       help=f"a level file or the name of a shipped level (default: {default})")


def _add_pairs(p) -> None:
    p.add_argument("--pairs", type=_whole("--pairs", 1, MAX_PAIRS), metavar="N",
                   help=f"leg pairs of every spider, 1..{MAX_PAIRS} (default: each spider's own)")


def _add_target(p) -> None:
    p.add_argument("--target", type=_xz, metavar="X,Z",
                   help="send every spider to this point only (default: the level's waypoints)")


def _add_trace(p) -> None:
    p.add_argument("--trace", type=_file_name("--trace"), metavar="FILE",
                   help="write one JSON line a frame to FILE (default: no trace)")


def _add_mod_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--mod", action="append", default=[], metavar="M",
                   help="add a mod: a dotted module name or a path to a .py file (repeatable; default: none)")
    p.add_argument("--no-entry-points", action="store_true",
                   help="do not load mods offered by installed packages, group arakne.mods (default: load them)")
    p.add_argument("--skip-mod", action="append", default=[], metavar="NAME",
                   help="skip one entry-point mod by name (repeatable; default: none)")


def _sub_play(sub) -> None:
    p = sub.add_parser("play", help="open the demo window")
    _add_level(p, default="playground")
    _add_trace(p)
    p.add_argument("--size", type=_size, default=(1280, 720), metavar="WxH",
                   help="window size (default: 1280x720)")
    _add_pairs(p)
    p.add_argument("--frames", type=_whole("--frames"), metavar="N",
                   help="quit after N simulation frames (default: run until closed)")
    p.add_argument("--save", type=_file_name("--save"), metavar="FILE",
                   help="where Ctrl+S writes the tuned level (default: <level name>-tuned.json in the working folder)")
    _add_mod_args(p)


def _sub_sim(sub) -> None:
    p = sub.add_parser("sim", help="headless fixed-step run")
    _add_level(p)
    p.add_argument("--frames", type=_whole("--frames"), default=600, metavar="N",
                   help="frames to run (default: 600)")
    p.add_argument("--dt", type=_dt, default=DEFAULT_DT, metavar="S",
                   help=f"time step in seconds, 0 < S <= 0.1 (default: 1/60 = {DEFAULT_DT:.6f})")
    _add_target(p)
    _add_pairs(p)
    _add_trace(p)
    p.add_argument("--json", action="store_true", help="print the run summary as JSON (default: text)")
    _add_mod_args(p)


def _sub_render(sub) -> None:
    p = sub.add_parser("render", help="offscreen picture (.png) or animation (.gif)")
    _add_level(p)
    p.add_argument("--out", required=True, type=_file_name("--out"), metavar="FILE",
                   help="FILE.png (a still) or FILE.gif (an animation); required")
    p.add_argument("--frames", type=_whole("--frames", 1, 100_000), default=None, metavar="N",
                   help="PNG: sim frames before the picture; GIF: animation frames (default: 60 / 90)")
    p.add_argument("--size", type=_size, default=None, metavar="WxH",
                   help="picture size (default: 960x540, a GIF 640x360)")
    _add_pairs(p)
    _add_target(p)
    _add_mod_args(p)


def _sub_validate(sub) -> None:
    p = sub.add_parser("validate", help="check level files")
    p.add_argument("levels", nargs="+", metavar="LEVEL", help="level files or shipped level names")


def _sub_systems(sub) -> None:
    p = sub.add_parser("systems", help="print the pipeline order")
    _add_mod_args(p)


def _sub_terrain(sub) -> None:
    p = sub.add_parser("terrain", help="write the ground heightfield as .npy")
    _add_level(p)
    p.add_argument("--out", required=True, type=_file_name("--out"), metavar="FILE.npy",
                   help="the .npy file to write (resolution x resolution float32); required")


def _sub_schema(sub) -> None:
    sub.add_parser("schema", help="print the level JSON Schema")


def _sub_plot(sub) -> None:
    p = sub.add_parser("plot", help="gait diagram, body height, tilt and speed of a --trace file as a PNG")
    p.add_argument("trace", metavar="TRACE", help="a file written by sim --trace or play --trace")
    p.add_argument("--out", required=True, type=_file_name("--out"), metavar="FILE.png",
                   help="the picture to write; required")


def _sub_bench(sub) -> None:
    p = sub.add_parser("bench", help="run the benchmarks and print the table")
    p.add_argument("--quick", action="store_true", help="fewer repeats and sizes (default: the full table)")
    p.add_argument("--markdown", type=_file_name("--markdown"), metavar="FILE",
                   help="also write the figures as a markdown page, e.g. docs/benchmarks.md (default: none)")
    p.add_argument("--before", type=_file_name("--before"), metavar="CHECKOUT",
                   help="a checkout of an earlier build with its own .venv: start-up and small crowds "
                        "measured beside it, alternating (default: this build alone)")


SUBCOMMANDS = [_sub_play, _sub_sim, _sub_render, _sub_validate, _sub_systems, _sub_terrain,
               _sub_schema, _sub_plot, _sub_bench]


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="arakne", description="Procedural spider locomotion: demo and tools.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for add in SUBCOMMANDS:
        add(sub)
    return parser


# -- output -------------------------------------------------------------------

def _silence_stdout() -> None:
    """Point stdout at /dev/null so Python's exit-time flush cannot fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):
        pass


def say(text: str = "") -> None:
    """Print one line on stdout; a write error becomes a UserError (a full disk, a closed stdout, ...).

    Text the output's encoding cannot show is escaped (``\\xe9``), never an error.
    """
    if sys.stdout is None:  # started with stdout closed
        raise UserError(None, None, "cannot write to standard output: it is closed")
    try:
        print(text)
        sys.stdout.flush()
    except BrokenPipeError:
        raise
    except UnicodeEncodeError:  # a stream we could not reconfigure (embedded, replaced)
        encoding = getattr(sys.stdout, "encoding", None) or "ascii"
        say(text.encode(encoding, "backslashreplace").decode(encoding, "replace"))
    except (OSError, ValueError) as exc:  # ValueError: the stream was closed under us
        _silence_stdout()
        raise UserError(None, None, f"cannot write to standard output: {getattr(exc, 'strerror', None) or exc}") from None


def say_json(text: str) -> None:
    """Print one line of JSON on stdout, \\u-escaped when the output's encoding cannot show it."""
    encoding = getattr(sys.stdout, "encoding", None) or "utf-8"
    try:
        text.encode(encoding)
    except (UnicodeEncodeError, LookupError):
        text = json.dumps(json.loads(text), separators=(",", ":"))  # ASCII, still the same JSON
    say(text)


def _escape_outputs() -> None:
    """stdout and stderr escape what their encoding cannot show (``PYTHONIOENCODING=ascii``)."""
    for stream in (sys.stdout, sys.stderr):
        reconfigure = getattr(stream, "reconfigure", None)
        if reconfigure is not None:
            try:
                reconfigure(errors="backslashreplace")
            except (ValueError, OSError, TypeError):
                pass


def warn(text: str) -> None:
    print(f"warning: {printable(text)}", file=sys.stderr)


# -- commands -----------------------------------------------------------------

class _Trace:
    """The ``--trace`` file of a run: write errors become one UserError line."""

    def __init__(self, path: str, keep: tuple):
        from arakne.game.trace import TraceWriter

        self.path = path
        self.writer = TraceWriter(_open_out(path, "--trace", keep, binary=True))

    def _failed(self, exc: OSError) -> UserError:
        return UserError(self.path, None, f"--trace: cannot write: {exc.strerror or exc}")

    def write(self, sim) -> None:
        try:
            self.writer.write(sim)
        except OSError as exc:
            raise self._failed(exc) from None

    def close(self) -> None:
        stream = self.writer.stream
        try:
            stream.close()
        except OSError as exc:
            try:  # the buffer is lost; close the descriptor without flushing again
                os.close(stream.fileno())
            except (OSError, ValueError):
                pass
            raise self._failed(exc) from None


def cmd_sim(args) -> int:
    from arakne.game.health import crowd_problem
    from arakne.game.level import load_level
    from arakne.game.trace import dumps, summary
    from arakne.game.warmup import notice_if_cold
    from arakne.game.world import Simulation, SystemFailure

    level = load_level(args.level)
    _check_target(level, args.target)
    setups = _load_mods(args)
    notice_if_cold()
    sim = Simulation(level, pairs=args.pairs, target=args.target, setups=setups)
    try:  # opened after the mods' setups, so a failing mod does not truncate an old trace
        trace = _Trace(args.trace, keep=(level.source,)) if args.trace else None
    except UserError:
        sim.close()
        raise
    start = sim.crowd.pos.copy()
    show = sys.stderr.isatty() and not args.json and args.frames >= 2000
    status = 0
    sim_s = trace_s = 0.0  # the simulation's own cost and what the trace adds, apart
    clock = time.perf_counter
    try:
        for i in range(args.frames):
            t0 = clock()
            try:
                sim.step(args.dt)
            except SystemFailure as exc:  # trace holds every frame before this one
                report_failure(sim, exc)
                status = 1
                break
            t1 = clock()
            sim_s += t1 - t0
            if trace:
                trace.write(sim)
                trace_s += clock() - t1
            if show and i % 500 == 0:
                print(f"\r{i}/{args.frames} frames", end="", file=sys.stderr)
    except BaseException:
        sim.close()
        raise
    finally:
        if trace:
            trace.close()
    if show:
        print("\r", end="", file=sys.stderr)
    broken = crowd_problem(sim.crowd)
    if broken:  # a mod replaced a Crowd array: the summary cannot be read from it
        sim.close()
        print(f"error: {printable(broken)}; no summary", file=sys.stderr)
        return 1
    n = max(sim.frame, 1)
    info = summary(sim, sim.frame, args.dt, 1000.0 * sim_s / n, start,
                   1000.0 * trace_s / n if trace else None)
    sim.close()
    if args.json:
        say_json(dumps(info))
    else:
        say(f"{printable(str(info['level']))}: {info['frames']} frames at dt {info['dt']:g} s, "
            f"{info['ms_per_frame']:.3f} ms/frame")
        for i, s in enumerate(info["spiders"]):
            dist = s["distance_to_target"]
            say(f"  spider {i}: {s['legs']} legs, {s['steps']} steps, "
                f"{'reached' if s['reached_target'] else 'not at'} target {s['target']} "
                f"(distance {'unknown' if dist is None else f'{dist:.2f}'} m), "
                f"blocked {s['blocked_frames']} frames")
    return status


VALIDATE_SHOWN = 20
"""``validate`` prints at most this many errors a file, then a count of the rest."""


def cmd_validate(args) -> int:
    from arakne.game.level import validate_all as validate_file

    bad = 0
    for ref in args.levels:
        errors = validate_file(ref)
        if errors:
            bad += 1
            for e in errors[:VALIDATE_SHOWN]:
                print(f"error: {e}", file=sys.stderr)
            if len(errors) > VALIDATE_SHOWN:
                print(f"error: {printable(ref)}: ... and {len(errors) - VALIDATE_SHOWN} more errors",
                      file=sys.stderr)
        else:
            say(f"{printable(ref)}: ok")
    return EXIT_USAGE if bad else 0


def cmd_schema(args) -> int:
    from arakne.game.level import level_schema

    say(json.dumps(level_schema(), indent=2))
    return 0


def cmd_systems(args) -> int:
    from arakne.game.world import default_pipeline

    pipeline = default_pipeline(with_render=True)
    for setup in _load_mods(args):
        setup(pipeline)
    say("\n".join(printable(n) for n in pipeline.names()))
    return 0


def cmd_terrain(args) -> int:
    import numpy as np
    from arakne.game.level import load_level
    from arakne.game.world import terrain_from_spec
    from arakne.systems.terrain_gen import grid_coords, height_at

    level = load_level(args.level)
    if not args.out.endswith(".npy"):
        raise UserError(args.out, None, "--out: expected a .npy file name")
    if os.path.isdir(args.out):
        raise UserError(args.out, None, "--out: is a directory")
    folder = os.path.dirname(os.path.abspath(args.out))
    if not os.path.isdir(folder):
        raise UserError(args.out, None, "--out: folder does not exist")
    if _same_file(args.out, level.source):
        raise UserError(args.out, None, "--out: is the level file itself; choose another file name")
    t = terrain_from_spec(level.terrain)
    heights = t.heights
    r = int(t.resolution)  # a heightmap's is its own grid's
    if heights.shape != (r, r):
        xs, zs = grid_coords(t.size, r)
        gx, gz = np.meshgrid(xs, zs)
        heights = height_at(heights, t.size, gx.ravel(), gz.ravel()).reshape(r, r)
    try:
        with open(args.out, "wb") as f:
            np.save(f, heights.astype(np.float32))
    except OSError as exc:
        raise UserError(args.out, None, f"--out: cannot write: {exc.strerror or exc}") from None
    say(f"wrote {args.out}: {r}x{r} heights, {heights.min():.3f}..{heights.max():.3f} m")
    return 0


def cmd_play(args) -> int:
    from arakne.game.play import play

    return play(args)


def cmd_render(args) -> int:
    ext = os.path.splitext(args.out)[1].lower()
    if ext not in (".png", ".gif"):
        raise UserError(args.out, None, "--out: expected a .png (still) or .gif (animation) file name")
    if os.path.isdir(args.out):
        raise UserError(args.out, None, "--out: is a directory")
    if not os.path.isdir(os.path.dirname(os.path.abspath(args.out))):
        raise UserError(args.out, None, "--out: folder does not exist")
    from arakne.game.offscreen import render_command

    return render_command(args)


def cmd_plot(args) -> int:
    from arakne.game.plot import plot_command

    return plot_command(args)


def cmd_bench(args) -> int:
    try:
        from arakne.benchmarks.run import main as bench_main
    except ImportError as exc:
        raise UserError(None, None, f"the benchmarks need the 'bench' extra: pip install 'arakne[bench]' ({exc})")
    if args.before and not os.path.isfile(os.path.join(args.before, ".venv", "bin", "python")):
        raise UserError(None, "--before", "expected a checkout with its own venv (no .venv/bin/python there)",
                        got=args.before)
    argv = (["--quick"] if args.quick else []) + (["--markdown", args.markdown] if args.markdown else [])
    return bench_main(argv + (["--before", args.before] if args.before else []))


COMMANDS = {"sim": cmd_sim, "validate": cmd_validate, "schema": cmd_schema, "systems": cmd_systems,
            "terrain": cmd_terrain, "play": cmd_play, "render": cmd_render, "plot": cmd_plot,
            "bench": cmd_bench}


def _on_sigterm(signum, frame):
    raise Terminated()


def _threads_left() -> list:
    """Threads other than this one that would keep the process alive (not daemons)."""
    import threading

    me = threading.current_thread()
    return [t for t in threading.enumerate() if t is not me and not t.daemon and t.is_alive()
            and t is not threading.main_thread()]


def _end_now_if_threads_left(status: int) -> int:
    """A run always ends: threads a mod left running would keep the process alive after the summary.

    Says so on stderr and ends the process at once (outputs flushed).  Only
    for the program itself, never for a caller of :func:`main` in Python.
    """
    left = _threads_left()
    if not left:
        return status
    names = ", ".join(printable(t.name) for t in left[:4]) + (" ..." if len(left) > 4 else "")
    try:
        print(f"warning: {len(left)} thread{'s' if len(left) != 1 else ''} left running by a mod ({names}); "
              "exiting without waiting for them", file=sys.stderr)
    except (OSError, ValueError, AttributeError):
        pass
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError, AttributeError):
            pass
    os._exit(status)


def main(argv: list[str] | None = None) -> int:
    if argv is None:  # the program: no thread left behind keeps it alive
        return _end_now_if_threads_left(_main(list(sys.argv[1:])))
    return _main(list(argv))


def _main(argv: list[str]) -> int:
    _escape_outputs()
    previous = None
    try:
        previous = signal.signal(signal.SIGTERM, _on_sigterm)
    except ValueError:  # not the main thread: leave signals alone
        pass
    try:
        args = build_parser().parse_args(_join_negative_values(argv))
        return COMMANDS[args.command](args)
    except UserError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except Terminated:
        print("error: terminated (SIGTERM)", file=sys.stderr)
        return 128 + signal.SIGTERM
    except KeyboardInterrupt:
        print("error: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        _silence_stdout()
        return 0
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    sys.exit(main())
