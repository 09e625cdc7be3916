"""The ``arakne`` command line (DESIGN §5).

Every bad input ends as one ``error: ...`` line on stderr and exit status 2,
never a traceback.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time

from arakne.game.commands.common import check_target as _check_target
from arakne.game.commands.common import load_mods as _load_mods
from arakne.game.commands.common import open_out as _open_out
from arakne.game.errors import UserError

EXIT_USAGE = 2


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, no usage dump
        raise UserError(None, None, message)


def _positive_int(flag: str, lo: int = 1, hi: int = 10_000_000):
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise UserError(None, flag, "expected a whole number", got=text) from None
        if not lo <= value <= hi:
            raise UserError(None, flag, f"must be between {lo} and {hi}", got=value)
        return value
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
    try:
        w, h = (int(p) for p in text.lower().split("x"))
    except ValueError:
        raise UserError(None, "--size", "expected WIDTHxHEIGHT, e.g. 640x360", got=text) from None
    if not (16 <= w <= 7680 and 16 <= h <= 4320):
        raise UserError(None, "--size", "width and height must be 16..7680 x 16..4320", got=text)
    return w, h


def _add_mod_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--mod", action="append", default=[], metavar="M",
                   help="add a mod: a dotted module name or a path to a .py file (repeatable)")
    p.add_argument("--no-entry-points", action="store_true",
                   help="do not load mods offered by installed packages (group arakne.mods)")
    p.add_argument("--skip-mod", action="append", default=[], metavar="NAME",
                   help="skip one entry-point mod by name (repeatable)")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="arakne", description="Procedural spider locomotion: demo and tools.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    p = sub.add_parser("play", help="open the demo window")
    p.add_argument("level", nargs="?", default="playground")
    p.add_argument("--trace", metavar="FILE")
    p.add_argument("--size", type=_size, default=(1280, 720), help="window size WxH")
    p.add_argument("--pairs", type=_positive_int("--pairs", 1, 16))
    p.add_argument("--frames", type=_positive_int("--frames"), help="quit after N simulation frames")
    p.add_argument("--save", metavar="FILE", help="where Ctrl+S writes the tuned level "
                   "(default: <level name>-tuned.json in the working folder)")
    _add_mod_args(p)

    p = sub.add_parser("sim", help="headless fixed-step run")
    p.add_argument("level")
    p.add_argument("--frames", type=_positive_int("--frames"), default=600)
    p.add_argument("--dt", type=_dt, default=1.0 / 60.0)
    p.add_argument("--target", type=_xz)
    p.add_argument("--pairs", type=_positive_int("--pairs", 1, 16))
    p.add_argument("--trace", metavar="FILE")
    p.add_argument("--json", action="store_true", help="print the run summary as JSON")
    _add_mod_args(p)

    p = sub.add_parser("render", help="offscreen picture (.png) or animation (.gif)")
    p.add_argument("level")
    p.add_argument("--out", required=True, metavar="FILE")
    p.add_argument("--frames", type=_positive_int("--frames", 1, 100_000), default=None)
    p.add_argument("--size", type=_size, default=None, help="picture size WxH (default 960x540, a GIF 640x360)")
    p.add_argument("--pairs", type=_positive_int("--pairs", 1, 16))
    p.add_argument("--target", type=_xz)
    _add_mod_args(p)

    p = sub.add_parser("validate", help="check level files")
    p.add_argument("levels", nargs="+", metavar="LEVEL")

    p = sub.add_parser("systems", help="print the pipeline order")
    _add_mod_args(p)

    p = sub.add_parser("terrain", help="write the ground heightfield as .npy")
    p.add_argument("level")
    p.add_argument("--out", required=True, metavar="FILE.npy")

    sub.add_parser("schema", help="print the level JSON Schema")

    p = sub.add_parser("plot", help="gait diagram, body height, tilt and speed of a --trace file as a PNG")
    p.add_argument("trace", metavar="TRACE")
    p.add_argument("--out", required=True, metavar="FILE.png")

    p = sub.add_parser("bench", help="run the benchmarks and print the table")
    p.add_argument("--quick", action="store_true")
    return parser


# -- commands -----------------------------------------------------------------

def cmd_sim(args) -> int:
    from arakne.game.level import load_level
    from arakne.game.trace import TraceWriter, summary
    from arakne.game.warmup import notice_if_cold
    from arakne.game.world import Simulation, SystemFailure

    level = load_level(args.level)
    _check_target(level, args.target)
    setups = _load_mods(args)
    notice_if_cold()
    sim = Simulation(level, pairs=args.pairs, target=args.target, setups=setups)
    try:  # opened after the mods' setups, so a failing mod does not truncate an old trace
        trace = TraceWriter(_open_out(args.trace, "--trace")) if args.trace else None
    except UserError:
        sim.close()
        raise
    start = sim.crowd.pos.copy()
    show = sys.stderr.isatty() and not args.json and args.frames >= 2000
    status = 0
    t0 = time.perf_counter()
    try:
        for i in range(args.frames):
            try:
                sim.step(args.dt)
            except SystemFailure as exc:  # trace holds every frame before this one
                from arakne.game.mods import describe_failure

                print(f"error: {describe_failure(sim.pipeline, exc.name, exc.frame, exc.error)}",
                      file=sys.stderr)
                status = 1
                break
            if trace:
                trace.write(sim)
            if show and i % 500 == 0:
                print(f"\r{i}/{args.frames} frames", end="", file=sys.stderr)
    finally:
        if trace:
            trace.stream.close()
    elapsed = time.perf_counter() - t0
    if show:
        print("\r", end="", file=sys.stderr)
    ms = 1000.0 * elapsed / max(sim.frame, 1)
    info = summary(sim, sim.frame, args.dt, ms, start)
    sim.close()
    if args.json:
        print(json.dumps(info))
    else:
        print(f"{info['level']}: {info['frames']} frames at dt {info['dt']:g} s, "
              f"{info['ms_per_frame']:.3f} ms/frame")
        for i, s in enumerate(info["spiders"]):
            print(f"  spider {i}: {s['legs']} legs, {s['steps']} steps, "
                  f"{'reached' if s['reached_target'] else 'not at'} target {s['target']} "
                  f"(distance {s['distance_to_target']:.2f} m), blocked {s['blocked_frames']} frames")
    return status


def cmd_validate(args) -> int:
    from arakne.game.level import validate_all as validate_file

    bad = 0
    for ref in args.levels:
        errors = validate_file(ref)
        if errors:
            bad += 1
            for e in errors:
                print(f"error: {e}", file=sys.stderr)
        else:
            print(f"{ref}: ok")
    return EXIT_USAGE if bad else 0


def cmd_schema(args) -> int:
    from arakne.game.level import level_schema

    print(json.dumps(level_schema(), indent=2))
    return 0


def cmd_systems(args) -> int:
    from arakne.game.world import default_pipeline

    pipeline = default_pipeline(with_render=True)
    for setup in _load_mods(args):
        setup(pipeline)
    print("\n".join(pipeline.names()))
    return 0


def cmd_terrain(args) -> int:
    import numpy as np

    from arakne.game.level import load_level
    from arakne.game.world import terrain_from_spec
    from arakne.systems.terrain_gen import grid_coords, height_at

    level = load_level(args.level)
    if not args.out.endswith(".npy"):
        raise UserError(args.out, None, "--out: expected a .npy file name")
    folder = os.path.dirname(os.path.abspath(args.out))
    if not os.path.isdir(folder):
        raise UserError(args.out, None, "--out: folder does not exist")
    t = terrain_from_spec(level.terrain)
    heights = t.heights
    r = int(level.terrain.resolution)
    if heights.shape != (r, r):
        xs, zs = grid_coords(t.size, r)
        gx, gz = np.meshgrid(xs, zs)
        heights = height_at(heights, t.size, gx.ravel(), gz.ravel()).reshape(r, r)
    np.save(args.out, heights.astype(np.float32))
    print(f"wrote {args.out}: {r}x{r} heights, {heights.min():.3f}..{heights.max():.3f} m")
    return 0


def cmd_play(args) -> int:
    from arakne.game.play import play

    return play(args)


def cmd_render(args) -> int:
    ext = os.path.splitext(args.out)[1].lower()
    if ext not in (".png", ".gif"):
        raise UserError(args.out, None, "--out: expected a .png (still) or .gif (animation) file name")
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
    return bench_main(["--quick"] if args.quick else [])


COMMANDS = {"sim": cmd_sim, "validate": cmd_validate, "schema": cmd_schema, "systems": cmd_systems,
            "terrain": cmd_terrain, "play": cmd_play, "render": cmd_render, "plot": cmd_plot,
            "bench": cmd_bench}


def main(argv: list[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
        return COMMANDS[args.command](args)
    except UserError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("error: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0


if __name__ == "__main__":
    sys.exit(main())
