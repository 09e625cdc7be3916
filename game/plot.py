"""``arakne plot TRACE --out FILE.png``: pictures of a recorded walk.

For each spider of a ``--trace`` file (one JSON object a line): the gait
diagram (each leg's stance as a dark bar, swing as a gap, front legs on top,
the picture biomechanics reads a gait from; the spans of a gallop shaded and
each change of the gait in use marked), the body's height over the
ground (its legs' grounded step targets) and its tilt, and its speed over time.  matplotlib is an
optional dependency (the ``plot`` extra).
"""

from __future__ import annotations

import json
import math
import os

import numpy as np
from arakne.game.errors import UserError
from arakne.game.inspector.history import height_over_ground, tilt_degrees

__all__ = ["gait_changes", "plot_command", "plot_trace", "read_trace", "spider_series", "stance_intervals"]

MAX_SPIDERS = 8  # rows in one picture; the rest are left out (and said so)


def _warn(text: str) -> None:
    import sys

    from arakne.game.errors import printable

    print(f"warning: {printable(text)}", file=sys.stderr)


def read_trace(path: str, warn=_warn) -> list[dict]:
    """The frame records of a trace file; one-line UserErrors for anything unreadable.

    A last line cut short (no newline: the disk filled, the run was killed
    mid-write) is left out with a warning; a bad line anywhere else is an error.
    """
    if not os.path.isfile(path):
        raise UserError(path, None, "no such trace file" if not os.path.exists(path) else "not a file")
    frames = []
    try:
        with open(path, encoding="utf-8") as f:
            for n, line in enumerate(f, 1):
                if not line.strip():
                    continue
                try:
                    rec = json.loads(line)
                except (json.JSONDecodeError, RecursionError) as exc:
                    if not line.endswith("\n"):
                        warn(f"{path}: line {n}: left out, cut short (the trace's last line, never finished)")
                        break
                    if isinstance(exc, RecursionError):
                        raise UserError(path, f"line {n}", "not a trace frame (nested too deeply)") from None
                    raise UserError(path, f"line {n}", f"not JSON: {exc.msg}", got=line.strip()[:30]) from None
                if not isinstance(rec, dict) or not isinstance(rec.get("spiders"), list) or "t" not in rec:
                    raise UserError(path, f"line {n}", "not a trace frame (needs t and spiders)",
                                    got=line.strip()[:30])
                frames.append(rec)
    except UnicodeDecodeError:
        raise UserError(path, None, "not a text file") from None
    except OSError as exc:
        raise UserError(path, None, f"cannot read: {exc.strerror}") from None
    if not frames:
        raise UserError(path, None, "the trace has no frames")
    return frames


def _floats(value, shape: tuple) -> np.ndarray:
    """``value`` as a float array of ``shape`` (``null``, a non-finite number, read as NaN); ValueError if not."""
    if isinstance(value, (bool, str, dict)):
        raise ValueError("not numbers")
    try:
        a = np.array(value, dtype=object)
    except (ValueError, TypeError, RecursionError):
        raise ValueError("not numbers") from None
    if a.shape != shape:
        raise ValueError(f"expected shape {shape}")
    flat = a.ravel()
    if not all(v is None or (isinstance(v, (int, float)) and not isinstance(v, bool)) for v in flat):
        raise ValueError("not numbers")
    try:
        return np.array([np.nan if v is None else float(v) for v in flat], dtype=np.float64).reshape(shape)
    except OverflowError:
        raise ValueError("a number too large") from None


def _spider_row(frame: dict, s: int):
    """(t, swing (legs,), body (3,), up (3,), targets (legs, 3)) of spider ``s`` in one frame; ValueError if malformed."""
    sp = frame["spiders"][s]
    if not isinstance(sp, dict):
        raise ValueError("a spider is not an object")
    t = frame.get("t")
    try:
        ok = not isinstance(t, bool) and isinstance(t, (int, float)) and math.isfinite(float(t))
    except OverflowError:
        ok = False
    if not ok:
        raise ValueError("t is not a finite number")
    stepping = sp.get("stepping")
    if not isinstance(stepping, list) or not stepping or not all(isinstance(v, bool) for v in stepping):
        raise ValueError("stepping is not a list of true/false")
    legs = len(stepping)
    body = _floats(sp.get("body"), (3,))
    up = _floats(sp.get("up", [0.0, 1.0, 0.0]), (3,))
    targets = sp.get("targets", sp.get("handles"))
    if not isinstance(targets, list) or len(targets) < legs:
        raise ValueError("targets do not match the legs")
    gait = sp.get("gait", "walk")
    return (float(t), np.array(stepping, bool), body, up, _floats(targets[:legs], (legs, 3)),
            gait if isinstance(gait, str) else "walk")


def spider_series(frames: list[dict], s: int, warn=_warn) -> dict:
    """Time series of spider ``s``: t, swing (frames, legs) bool, height over the ground (m), tilt (deg),
    horizontal speed (m/s).  A frame whose record of the spider is malformed is left out (one warning)."""
    rows, bad, first = [], 0, ""
    for n, f in enumerate(frames):
        if len(f["spiders"]) <= s:
            continue
        try:
            rows.append(_spider_row(f, s))
        except ValueError as exc:
            bad += 1
            first = first or f"frame {f.get('frame', n + 1)!r}: {exc}"
    if bad:
        warn(f"spider {s + 1}: left out {bad} malformed frame{'s' if bad != 1 else ''} (first: {first})")
    legs = min((len(r[1]) for r in rows), default=0)
    t = np.array([r[0] for r in rows], dtype=np.float64)
    swing = np.array([r[1][:legs] for r in rows], dtype=bool).reshape(len(rows), legs)
    body = np.array([r[2] for r in rows], dtype=np.float64).reshape(len(rows), 3)
    up = np.array([r[3] for r in rows], dtype=np.float64).reshape(len(rows), 3)
    height = np.array([height_over_ground(r[2], r[3], r[4][:legs]) for r in rows], dtype=np.float64)
    speed = np.zeros(len(t))
    if len(t) > 1:
        step = np.linalg.norm(np.diff(body[:, [0, 2]], axis=0), axis=1)
        speed[1:] = step / np.maximum(np.diff(t), 1e-9)
        speed[0] = speed[1]
    return {"t": t, "swing": swing, "height": height, "tilt": tilt_degrees(up), "speed": speed,
            "legs": legs, "gait": np.array([r[5] for r in rows], dtype=object)}


def gait_changes(t: np.ndarray, gait: np.ndarray) -> list[tuple[float, str, str]]:
    """(time, from, to) of each change of the gait in use."""
    at = np.flatnonzero(gait[1:] != gait[:-1]) + 1
    return [(float(t[i]), str(gait[i - 1]), str(gait[i])) for i in at]


def stance_intervals(t: np.ndarray, planted: np.ndarray) -> list[tuple[float, float]]:
    """(start, width) of each run of ``planted`` frames, in the units of ``t``."""
    if len(t) == 0:
        return []
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    edges = np.diff(np.r_[0, planted.astype(np.int8), 0])
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return [(float(t[a]) - 0.5 * dt, float(t[b - 1] - t[a]) + dt) for a, b in zip(starts, ends)]


def trace_leg_labels(frames: list[dict], s: int, legs: int) -> list[str]:
    """Each leg's name (``L1``, ``R2``, ``C1``: :func:`game.rig.leg_labels`) from its root in the body frame
    of the first frame that has them; ``L1, R1, L2, ...`` when no frame does (an older trace)."""
    from arakne.game.rig import leg_labels

    for f in frames:
        try:
            sp = f["spiders"][s]
            body = _floats(sp["body"], (3,))
            up = _floats(sp["up"], (3,))
            fwd = _floats(sp["forward"], (3,))
            roots = _floats([j[0] for j in sp["joints"][:legs]], (legs, 3)) - body
        except (KeyError, IndexError, TypeError, ValueError):
            continue
        left = np.cross(up, fwd)
        return leg_labels(np.column_stack([roots @ left, roots @ up, roots @ fwd]))
    return [f"{'LR'[i % 2]}{i // 2 + 1}" for i in range(legs)]


def _gait_axes(ax, data, title: str, labels=None) -> None:
    t, swing, legs = data["t"], data["swing"], data["legs"]
    gait = data.get("gait")
    if gait is not None and len(gait):
        fast = gait != "walk"
        for a, w in stance_intervals(t, fast):  # the spans of a faster gait, shaded
            ax.axvspan(a, a + w, color="#4c8fd6", alpha=0.18, lw=0)
        for at, old, new in gait_changes(t, gait):
            ax.axvline(at, color="#1f5fa8", lw=1.5)
            ax.text(at, legs, f" {old} \u2192 {new}", va="bottom", ha="left", fontsize=8, color="#1f5fa8")
    for i in range(legs):
        y = legs - 1 - i  # front legs on top
        ax.broken_barh(stance_intervals(t, ~swing[:, i]), (y + 0.12, 0.76), facecolors="#222831")
    ax.set_yticks(np.arange(legs) + 0.5)
    labels = labels or [f"{'LR'[i % 2]}{i // 2 + 1}" for i in range(legs)]
    ax.set_yticklabels(list(labels)[:legs][::-1])
    ax.set_ylim(0, legs)
    ax.set_xlim(t[0], t[-1])
    ax.set_xlabel("t (s)")
    ax.set_title(title, loc="left", fontsize=10)
    ax.grid(axis="x", alpha=0.3)


def _top(a: np.ndarray) -> float:
    """The largest finite value of ``a`` (0 when none is)."""
    a = a[np.isfinite(a)]
    return float(a.max()) if a.size else 0.0


def _bottom(a: np.ndarray) -> float:
    a = a[np.isfinite(a)]
    return float(a.min()) if a.size else 0.0


def plot_trace(frames: list[dict], out: str, title: str = "") -> int:
    """Draw the pictures of ``frames`` into the PNG ``out``; returns the number of spiders drawn."""
    try:
        import matplotlib
    except ImportError:
        raise UserError(None, None, "arakne plot needs matplotlib: pip install 'arakne[plot]'") from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = min(max(len(f["spiders"]) for f in frames), MAX_SPIDERS)
    if n == 0:
        raise UserError(None, None, "the trace has no spiders")
    fig, axes = plt.subplots(n, 3, figsize=(15, 2.0 + 2.6 * n), squeeze=False,
                             gridspec_kw={"width_ratios": [2.4, 1.2, 1.0]})
    for s in range(n):
        d = spider_series(frames, s)
        if len(d["t"]) == 0:
            for ax in axes[s]:
                ax.set_axis_off()
            axes[s, 0].set_title(f"spider {s + 1}: no readable frames", loc="left", fontsize=10)
            continue
        steps = int(np.sum(np.diff(d["swing"].astype(np.int8), axis=0) == 1))
        changes = len(gait_changes(d["t"], d["gait"]))
        shaded = f", gallop shaded, {changes} change{'s' if changes != 1 else ''} of gait" if changes or \
            (d["gait"] != "walk").any() else ""
        _gait_axes(axes[s, 0], d, f"spider {s + 1}: {d['legs']} legs, "
                                   f"gait diagram - stance dark, swing blank ({steps} steps{shaded})",
                   trace_leg_labels(frames, s, d["legs"]))
        ax = axes[s, 1]
        ax.plot(d["t"], d["height"], color="#1f77b4", label="height over the ground")
        ax.set_ylabel("height (m)", color="#1f77b4")
        ax.set_xlabel("t (s)")
        tw = ax.twinx()
        tw.plot(d["t"], d["tilt"], color="#d62728", label="tilt")
        tw.set_ylabel("tilt (deg)", color="#d62728")
        tw.set_ylim(0, max(5.0, 1.15 * _top(d["tilt"])))
        lo, hi = _bottom(d["height"]), _top(d["height"])
        ax.set_ylim(min(0.0, lo), max(hi * 1.15, 0.1))
        ax.set_title("body height and tilt", loc="left", fontsize=10)
        ax.grid(alpha=0.3)
        ax = axes[s, 2]
        ax.plot(d["t"], d["speed"], color="#2ca02c")
        ax.set_ylim(0, max(0.1, 1.15 * _top(d["speed"])))
        ax.set_ylabel("speed (m/s)")
        ax.set_xlabel("t (s)")
        ax.set_title("speed", loc="left", fontsize=10)
        ax.grid(alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    try:
        fig.savefig(out, dpi=100)
    except OSError as exc:
        raise UserError(out, None, f"--out: cannot write: {exc.strerror or exc}") from None
    finally:
        plt.close(fig)
    return n


def plot_command(args) -> int:
    """``arakne plot TRACE --out FILE.png``."""
    from arakne.game.commands.common import check_out_folder

    if not args.out.lower().endswith(".png"):
        raise UserError(args.out, None, "--out: expected a .png file name")
    check_out_folder(args.out, "--out")
    frames = read_trace(args.trace)
    n = plot_trace(frames, args.out, title=os.path.basename(args.trace))
    total = max(len(f["spiders"]) for f in frames)
    more = f" (first {n} of {total} spiders)" if total > n else ""
    _say(f"wrote {args.out}: {len(frames)} frames, {n} spider{'s' if n != 1 else ''}{more}")
    return 0


def _say(text: str) -> None:
    """One line on stdout; a closed or full stdout is one error line (status 2), as for every command."""
    from arakne.game.cli import say

    say(text)
