"""Parameters as data: one frozen, documented parameter object per stage, defaults in one place."""

from __future__ import annotations

import dataclasses
import importlib
import pathlib

import numpy as np
import pytest

from arakne.systems import params

ROOT = pathlib.Path(__file__).resolve().parents[1]

STAGE_MODULES = ("steering", "grounding", "foot_targets", "gait", "body", "ik", "navigate", "climb", "ledges",
                 "tops", "stepping")
DERIVED = {
    "gait": {"FLOOR", "ESCAPE_DIRS"},  # a heightfield far below everything; the ring of escape directions
    "body": {"ASIDE_SAMPLES"},  # unit points round a box
    "ik": {"LIFT"},  # IK.surface_lift as a vector
    "foot_targets": {"WORLD_DOWN"},
    "stepping": {"MAX_STEP_FRACTION", "LAG_ACCEL", "LAG_EXTREME", "OVERDUE_REACH"},  # GAIT's, for numba
}
"""The module-level upper-case names a stage module may still hold: derived from a parameter, or no parameter."""


def test_every_parameter_object_is_a_frozen_dataclass():
    for name, obj in params.ALL.items():
        assert dataclasses.is_dataclass(obj), name
        field = dataclasses.fields(obj)[0].name
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(obj, field, getattr(obj, field))


def test_every_parameter_is_listed_in_algorithms_md_with_its_default():
    text = (ROOT / "docs" / "algorithms.md").read_text()
    for obj in params.ALL.values():
        for f in dataclasses.fields(obj):
            assert f"| `{f.name}` | `{f.default!r}` |" in text, (type(obj).__name__, f.name)


def test_stage_modules_define_no_tuning_constants_of_their_own():
    for mod_name in STAGE_MODULES:
        mod = importlib.import_module(f"arakne.systems.{mod_name}")
        own = {k for k, v in vars(mod).items()
               if k.isupper() and not k.startswith("_") and isinstance(v, (int, float, tuple, np.ndarray))
               and getattr(v, "__module__", None) is None and not _imported(mod, k)}
        assert own <= DERIVED.get(mod_name, set()), (mod_name, own - DERIVED.get(mod_name, set()))


def _imported(mod, name) -> bool:
    """``name`` in ``mod`` came from another module (an import), not a definition there."""
    src = pathlib.Path(mod.__file__).read_text()
    return not any(line.startswith((f"{name} =", f"{name}:")) for line in src.splitlines())


def test_the_kernels_compile_time_copies_are_the_parameters():
    from arakne.systems import stepping

    g = params.GAIT
    assert (stepping.MAX_STEP_FRACTION, stepping.LAG_ACCEL, stepping.LAG_EXTREME, stepping.OVERDUE_REACH) == (
        g.max_step_fraction, g.lag_accel, g.lag_extreme, g.overdue_reach)
    assert params.LEDGES.settle_pull_in == params.LEDGES.pull_in + (0.0,)  # spawn: the same, then the centre
