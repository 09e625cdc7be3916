"""Fuzz of the public Simulation API: random values at every method, fixed seeds, bounded work.

Every call either works or raises a one-line :class:`UserError`; a refused call
changes nothing, and the simulation steps on afterwards with a finite pose.
Methods another part of the API may add (``spawn``, ``despawn``,
``set_obstacles``, ``set_heights``) are fuzzed when they exist and skipped,
said so, when they do not.
"""

from __future__ import annotations

import inspect
import math

import numpy as np
import pytest
from helpers import FLAT

from arakne.game.errors import UserError

LEVEL = {"format": 1, "terrain": {"kind": "plane", "size": 20},
         "obstacles": [{"shape": "box", "center": [3, 0.3, 3], "size": [1, 0.6, 1]}],
         "spiders": [{"position": [0, 0]}, {"position": [-4, 2], "legs": {"pairs": 2}}],
         "targets": [[4, -4], [-4, -4]], "patrol": True}
OPTIONAL = ("spawn", "despawn", "set_obstacles", "set_heights")
CALLS = 60  # per method and seed


class Odd:
    def __float__(self):
        raise RuntimeError("no float for you")

    def __index__(self):
        raise RuntimeError("no index for you")

    def __iter__(self):
        raise RuntimeError("no items for you")

    def __len__(self):
        return 2


def atoms(rng):
    """One odd or ordinary scalar."""
    pool = [math.nan, math.inf, -math.inf, None, True, False, 0, 1, -1, 2, 3, 16, 17, 99, 2**63, -2**70,
            0.0, 1 / 60, 0.05, -0.0, 1e-300, 1e308, 0.5, "3", "", "nan", b"1", 1 + 1j, np.float32(np.nan),
            np.int64(1), np.float64(0.01), np.bool_(True), Odd(), object(), {}, [], (), type]
    return pool[rng.integers(len(pool))]


def value(rng, depth=0):
    """A random argument: a scalar, a short sequence of values, an array or a nested list."""
    k = rng.integers(6 if depth < 2 else 1)
    if k == 0:
        return atoms(rng)
    if k == 1:
        return [atoms(rng) for _ in range(rng.integers(0, 4))]
    if k == 2:
        return tuple(float(x) for x in rng.uniform(-12, 12, rng.integers(1, 4)))
    if k == 3:
        return np.array([atoms(rng) if rng.random() < 0.3 else rng.normal() for _ in range(rng.integers(1, 4))],
                        dtype=object)
    if k == 4:
        return [value(rng, depth + 1) for _ in range(rng.integers(0, 3))]
    return rng.uniform(-12, 12, (rng.integers(0, 4), 3))


def spec_value(sim, rng):
    """A SpiderSpec with some fields set to random values past the checks (or a random value)."""
    if rng.random() < 0.25:
        return value(rng)
    sp = sim.specs[0]
    part = ["legs", "body", "mover"][rng.integers(3)]
    sub = getattr(sp, part)
    key = list(type(sub).model_fields)[rng.integers(len(type(sub).model_fields))]
    bad = type(sub).model_construct(**{**sub.__dict__, key: value(rng)})  # skips every check
    return type(sp).model_construct(**{**sp.__dict__, part: bad})


def snapshot(sim):
    c = sim.crowd
    return [c.pos.copy(), c.target.copy(), c.handle.copy(), c.joints.copy(), c.leg_count.copy(),
            sim.route.count.copy(), sim.frame, len(sim.specs)]


def unchanged(a, b):
    return len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b))


def args_for(method, sim, rng, name):
    """Random positional arguments, as many as the method takes (sometimes one fewer or more)."""
    if rng.random() < 0.3 and name in ("set_target", "set_pairs", "place", "step"):  # an ordinary call
        n = sim.crowd.n_spiders
        return {"set_target": lambda: [int(rng.integers(n)), tuple(rng.uniform(-9, 9, 2))],
                "set_pairs": lambda: [int(rng.integers(n)), int(rng.integers(1, 17))],
                "place": lambda: [[(*rng.uniform(-9, 9, 2), rng.uniform(-3, 3)) for _ in range(n)]],
                "step": lambda: [float(rng.uniform(0.001, 0.1))]}[name]()
    if name == "set_spec":
        return [value(rng) if rng.random() < 0.2 else int(rng.integers(-1, 3)), spec_value(sim, rng)]
    params = [p for p in inspect.signature(method).parameters.values()
              if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
    need = [p for p in params if p.default is p.empty]
    n = len(need) if rng.random() < 0.9 else len(params)
    out = []
    for p in params[:n]:
        if p.name == "s" and rng.random() < 0.5:
            out.append(int(rng.integers(-2, 4)))
        else:
            out.append(value(rng))
    return out


def call(sim, name, args, kwargs):
    """Call ``sim.name(*args, **kwargs)``; True when it worked, False when it was refused with a UserError."""
    before = snapshot(sim)
    try:
        getattr(sim, name)(*args, **kwargs)
    except UserError as exc:
        text = str(exc)
        assert "\n" not in text and text, (name, args, text)
        assert unchanged(before, snapshot(sim)), f"{name}{tuple(args)} was refused but changed the simulation"
        return False
    return True


def present_methods():
    from arakne.game.world import Simulation

    names = ["step", "set_target", "set_pairs", "set_spec", "place"]
    return names + [n for n in OPTIONAL if callable(getattr(Simulation, n, None))]


def test_optional_methods_are_fuzzed_when_present():
    """Says which optional methods the fuzz covers on this build (the rest are skipped, listed here)."""
    from arakne.game.world import Simulation

    missing = [n for n in OPTIONAL if not callable(getattr(Simulation, n, None))]
    if missing:
        pytest.skip(f"not on Simulation yet, not fuzzed: {', '.join(missing)}")


@pytest.mark.parametrize("seed", [1, 2, 3, 4])
def test_random_values_at_every_method(make_sim, seed):
    rng = np.random.default_rng(seed)
    sim = make_sim(LEVEL)
    worked = {}
    for i in range(CALLS):
        for name in present_methods():
            method = getattr(sim, name)
            kwargs = {}
            if name == "step" and rng.random() < 0.3:
                kwargs["isolate"] = value(rng) if rng.random() < 0.5 else bool(rng.integers(2))
            args = args_for(method, sim, rng, name)
            ok = call(sim, name, args, kwargs)
            worked[name] = worked.get(name, 0) + ok
        if i % 4 == 0:  # stays usable: a plain step after anything
            sim.step()
            c = sim.crowd
            assert np.isfinite(c.pos).all() and np.isfinite(c.joints).all() and not sim.disabled
    # the fuzz reached the working side of each method too, not only its refusals
    assert worked["step"] > 0 and worked["set_pairs"] + worked["set_target"] > 0, worked


@pytest.mark.parametrize("seed", [5, 6])
def test_random_values_at_the_constructor_and_after_close(seed):
    from arakne.game.level import parse_level
    from arakne.game.world import Simulation

    rng = np.random.default_rng(seed)
    level = parse_level(FLAT)
    made = 0
    for _ in range(25):
        kw = {}
        for key in ("pairs", "target", "setups", "context"):
            if rng.random() < 0.5:
                kw[key] = value(rng)
        lv = level if rng.random() < 0.85 else value(rng)
        try:
            sim = Simulation(lv, **kw)
        except UserError as exc:
            assert "\n" not in str(exc)
            continue
        made += 1
        try:
            sim.step()
            assert np.isfinite(sim.crowd.pos).all()
        finally:
            sim.close()
            if not sim.owns_context:  # a world the fuzz named: not Arakne's to delete, the test's
                import esper

                if sim.context in esper.list_worlds() and esper.current_world != sim.context:
                    esper.delete_world(sim.context)
        for name in present_methods():
            with pytest.raises(UserError, match="is closed"):
                getattr(sim, name)(*args_for(getattr(sim, name), sim, rng, name))
    assert made > 0
