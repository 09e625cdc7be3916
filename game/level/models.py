"""The level models (pydantic): field types, terrain, obstacles, spiders, the level; the caps."""

from __future__ import annotations

from typing import Annotated, Any, Literal, Union

from arakne.game.constants import MAX_PAIRS, MAX_RIG_LEGS, MAX_SEGMENTS, MAX_SPIDERS
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    PrivateAttr,
    field_serializer,
    field_validator,
)

FORMAT = 1
COORD_LIMIT = 1.0e5
SIZE_LIMIT = 1.0e4
REACH_MARGIN = 0.98

Number = Annotated[float, Field(allow_inf_nan=False)]
Coord = Annotated[float, Field(ge=-COORD_LIMIT, le=COORD_LIMIT, allow_inf_nan=False)]
Positive = Annotated[float, Field(gt=0, le=SIZE_LIMIT, allow_inf_nan=False)]
NonNegative = Annotated[float, Field(ge=0, le=SIZE_LIMIT, allow_inf_nan=False)]
Vec2 = Annotated[list[Coord], Field(min_length=2, max_length=2)]
Vec3 = Annotated[list[Coord], Field(min_length=3, max_length=3)]
Size3 = Annotated[list[Positive], Field(min_length=3, max_length=3)]


class _Spec(BaseModel):
    model_config = ConfigDict(
        extra="forbid",
        strict=True,
        allow_inf_nan=False,
        validate_default=False,
    )


# ---------------------------------------------------------------------------
# terrain
# ---------------------------------------------------------------------------


class NoiseSpec(_Spec):
    """Noise parameters of a ``noise`` terrain (layered simplex noise, see docs/algorithms.md)."""

    amplitude: NonNegative = Field(1.0, description="Vertical scale of the noise (m).")
    frequency: Annotated[float, Field(gt=0, le=100.0)] = Field(
        0.08, description="Base frequency (1/m): how rough the ground is."
    )
    octaves: Annotated[int, Field(ge=1, le=12)] = Field(
        4, description="Number of noise layers summed per point (1..12)."
    )
    persistence: Annotated[float, Field(ge=0, le=1.0)] = Field(
        0.5, description="Amplitude factor per extra octave (0..1)."
    )
    lacunarity: Annotated[float, Field(ge=1.0, le=16.0)] = Field(
        2.0, description="Frequency factor per extra octave (1..16)."
    )
    min_value: Annotated[float, Field(ge=-SIZE_LIMIT, le=SIZE_LIMIT)] = Field(
        0.0, description="Noise values below this are clamped, for flat low regions."
    )
    strength: NonNegative = Field(1.0, description="Overall multiplier of the height.")
    offset: Vec2 = Field(
        default_factory=lambda: [0.0, 0.0], description="[x, z] shift of the noise pattern."
    )


class TerrainSpec(_Spec):
    """The ground: a square centred on the origin."""

    kind: Literal["plane", "noise", "heightmap"] = Field(
        description='"plane" (flat), "noise" (a generated heightfield) or "heightmap" (your own grid, `heights`).'
    )
    size: Positive = Field(40.0, description="Side of the terrain square (m), centred on the origin.")
    resolution: Annotated[int, Field(ge=2, le=1024)] = Field(
        128, description="Heightfield vertices per side (2..1024)."
    )
    seed: Annotated[int, Field(ge=-(2**63), le=2**63 - 1)] = Field(0, description="Noise seed.")
    noise: NoiseSpec = Field(default_factory=NoiseSpec, description="Noise parameters (noise only).")
    heights: Union[str, list[list[Number]], None] = Field(
        None,
        description="heightmap only: the grid, row = z, column = x, spanning the terrain square, 2..1024 a "
        "side: a .npy file (metres), an 8/16-bit greyscale .png (0..1 times height_scale), relative to the "
        "level file, or a list of rows (in Python also a numpy array).",
    )
    height_scale: Annotated[float, Field(gt=0, le=SIZE_LIMIT, allow_inf_nan=False)] = Field(
        1.0, description="heightmap .png only: the height (m) of white."
    )

    _grid: Any = PrivateAttr(default=None)

    @field_validator("heights", mode="wrap")
    @classmethod
    def _array_heights(cls, value: Any, handler: Any) -> Any:
        import sys

        np = sys.modules.get("numpy")
        if (np is not None and isinstance(value, np.ndarray)) or isinstance(value, list):
            return value  # checked cell by cell with the level (game.level.heights)
        if value is None or isinstance(value, str):
            return handler(value)
        raise ValueError("expected a .npy or .png path, a list of rows or a 2-D array")

    @field_serializer("heights")
    def _dump_heights(self, value: Any) -> Any:
        return value.tolist() if hasattr(value, "tolist") else value

    @property
    def grid(self):
        """The checked (R, R) float64 grid of a heightmap terrain (None before the level check)."""
        return self._grid


# ---------------------------------------------------------------------------
# obstacles
# ---------------------------------------------------------------------------


class BoxSpec(_Spec):
    """An oriented box; feet may stand on it."""

    shape: Literal["box"]
    center: Vec3 = Field(description="[x, y, z] of the box centre (m).")
    size: Size3 = Field(description="[sx, sy, sz] full extents (m), all > 0.")
    yaw: Coord = Field(0.0, description="Turn about +y (degrees).")


class RampSpec(_Spec):
    """A ramp filling its box's footprint, rising along local +z from the
    bottom face to the top face."""

    shape: Literal["ramp"]
    center: Vec3 = Field(description="[x, y, z] of the ramp's box centre (m).")
    size: Size3 = Field(description="[sx, sy, sz] full extents of the ramp's box (m), all > 0.")
    yaw: Coord = Field(0.0, description="Turn about +y (degrees).")


class SphereSpec(_Spec):
    """A sphere."""

    shape: Literal["sphere"]
    center: Vec3 = Field(description="[x, y, z] of the centre (m).")
    radius: Positive = Field(description="Radius (m), > 0.")


class CylinderSpec(_Spec):
    """An upright cylinder (axis along +y), centred on ``center``."""

    shape: Literal["cylinder"]
    center: Vec3 = Field(description="[x, y, z] of the centre (m).")
    radius: Positive = Field(description="Radius (m), > 0.")
    height: Positive = Field(description="Height along y (m), > 0.")


Obstacle = Annotated[
    Union[BoxSpec, RampSpec, SphereSpec, CylinderSpec],
    Field(discriminator="shape"),
]

_SHAPES: dict[str, type[_Spec]] = {
    "box": BoxSpec,
    "ramp": RampSpec,
    "sphere": SphereSpec,
    "cylinder": CylinderSpec,
}

# ---------------------------------------------------------------------------
# spiders
# ---------------------------------------------------------------------------


class BodySpec(_Spec):
    """The spider's body; its collision box is [width, thickness, length]."""

    width: Positive = Field(1.0, description="Body width, x (m).")
    length: Positive = Field(1.4, description="Body length, z (m).")
    thickness: Positive = Field(0.3, description="Body thickness, y (m).")
    default_height: Positive = Field(0.6, description="Rest height of the body centre above the ground (m).")
    tilt: Annotated[float, Field(ge=0, le=1, allow_inf_nan=False)] = Field(
        1.0, description="How far the body's up follows the plane of its planted feet: 0 level, 1 fully (0..1)."
    )
    height_from: Literal["planted", "all"] = Field(
        "planted", description="What the body keeps default_height over: \"planted\", the ground under its planted "
        "feet, smoothed (no bob with each step); \"all\", the mean of every foot, swinging ones included (the report)."
    )


class RigLegSpec(_Spec):
    """One leg of a ``legs.rig``, in the body frame (x left, y up, z forward, from the body centre)."""

    root: Vec3 = Field(description="[x, y, z] of the hip, where the chain starts (m).")
    rest: Vec3 = Field(
        description="[x, y, z] of the foot at rest (m); the foot stands on the ground under it "
        "(y is usually -body.default_height)."
    )
    segments: Annotated[list[Positive], Field(min_length=1, max_length=MAX_SEGMENTS)] = Field(
        description=f"This leg's bone lengths root to tip (m), 1..{MAX_SEGMENTS} bones, each > 0."
    )
    pole: Vec3 = Field(description="[x, y, z] the knee bends toward (m).")


class LegsSpec(_Spec):
    """The legs: ``pairs`` pairs of FABRIK chains, front to back, or a ``rig`` of any build."""

    pairs: Annotated[int, Field(ge=1, le=MAX_PAIRS)] = Field(
        4, description=f"Number of leg pairs (1..{MAX_PAIRS})."
    )
    segments: Annotated[list[Positive], Field(min_length=1, max_length=MAX_SEGMENTS)] = Field(
        default_factory=lambda: [0.6, 0.8, 0.9],
        description=f"Bone lengths root to tip (m), 1..{MAX_SEGMENTS} bones, each > 0.",
    )
    handle_distance: Positive = Field(
        1.6, description="Horizontal distance of a rest foot at the middle of a side from the body centre (m); "
        "every leg's rest foot is handle_distance - width/2 out from its root."
    )
    pole_delta: Vec3 = Field(
        default_factory=lambda: [0.5, 1.5, 0.0],
        description="Pole offset from the leg's rest foot, [outward along the leg, up, forward] in the body frame (m).",
    )
    step_gap: Positive = Field(
        0.5, description="The stance (how far the body moves over a planted foot) at gait.stride_speed, and the "
        "lag at which a foot steps off the beat (m); with gait.rhythm false, a foot steps at this lag."
    )
    step_height: NonNegative = Field(0.3, description="Arc height of a step (m).")
    leg_speed: Positive = Field(
        6.0, description="Fastest swing of a foot relative to the body (m/s): the duty factor is at most "
        "leg_speed / (leg_speed + speed); with gait.rhythm false, the foot speed during a step."
    )
    delta_z: Annotated[float, Field(ge=-SIZE_LIMIT, le=SIZE_LIMIT)] = Field(
        0.25, description="Zig-zag offset of the rest feet along z (m), with gait.rhythm false (on the rhythm "
        "the phase staggers the legs)."
    )
    max_step_height: Positive = Field(
        1.0, description="Highest rise a foot may step onto from the body's ground (m)."
    )
    iterations: Annotated[int, Field(ge=1, le=100)] = Field(10, description="FABRIK iterations (1..100).")
    tolerance: Annotated[float, Field(gt=0, le=1.0)] = Field(
        0.001, description="FABRIK tolerance (m), > 0."
    )
    rig: Annotated[list[RigLegSpec], Field(min_length=1, max_length=MAX_RIG_LEGS)] | None = Field(
        None, description=f"A creature of any build: its legs (1..{MAX_RIG_LEGS}), each with its own root, rest "
        "foot, bones and pole in the body frame. Replaces pairs, segments, handle_distance, delta_z and "
        "pole_delta (ignored when a rig is given). Legs mirrored across x = 0 are pairs; the neighbours of a "
        "leg are the next legs on its side, front to back."
    )


class MoverSpec(_Spec):
    """Arrive steering."""

    move_speed: NonNegative = Field(2.0, description="Top speed (m/s).")
    slow_distance: Positive = Field(3.0, description="Start slowing down this far from the target (m).")
    stop_distance: NonNegative = Field(
        0.3, description="Stop this close to the target (m); <= slow_distance."
    )
    turn_speed: Annotated[float, Field(ge=0, le=1.0e6)] = Field(
        180.0, description="Turn rate (degrees/s); 0 = turn at once."
    )
    navigate: bool = Field(
        True, description="Plan a path round what the spider cannot step over or duck under; false walks straight."
    )
    avoid: bool = Field(True, description="Keep the body clear of the other spiders.")
    climb: bool = Field(False, description="Walk up walls, over edges and under overhangs instead of stopping.")
    facing: Annotated[float, Field(ge=-180.0, le=180.0, allow_inf_nan=False)] = Field(
        0.0, description="Degrees between the body's forward and the way it travels (-180..180; 90: a crab "
        "walking sideways, to its left)."
    )


class GaitSpec(_Spec):
    """The rhythm of the legs: duty factor, stride and step rate by speed, and the gait by speed.

    A cycle is one step of every leg.  At speed v the duty factor (the share of
    a cycle a foot is planted) is ``duty_slow - duty_fall * v`` (at most
    ``leg_speed / (leg_speed + v)``, so a foot never swings faster than
    leg_speed relative to the body); the stance (how far the body moves over a
    planted foot) is ``step_gap * sqrt(v / stride_speed)`` (at most
    ``max_stride`` step gaps); the step rate and the swing time follow.
    """

    duty_slow: Annotated[float, Field(gt=0.5, lt=1.0, allow_inf_nan=False)] = Field(
        0.8, description="Duty factor (share of a cycle a foot is planted) at a crawl (0.5..1)."
    )
    duty_fall: Annotated[float, Field(ge=0.0, le=1.0, allow_inf_nan=False)] = Field(
        0.045, description="Fall of the duty factor per m/s of speed, linear (1/(m/s))."
    )
    stride_speed: Positive = Field(
        2.0, description="Speed at which a stance is step_gap long; it grows as the square root of the speed (m/s)."
    )
    max_stride: Annotated[float, Field(ge=0.2, le=10.0, allow_inf_nan=False)] = Field(
        2.0, description="Longest stance, in step gaps (0.2..10)."
    )
    gallop_speed: Positive = Field(
        4.5, description="Above this speed the legs of a pair step together, pair after pair (a gallop) (m/s)."
    )
    walk_speed: Positive = Field(
        3.5, description="Below this speed a galloping creature walks again; below gallop_speed (m/s)."
    )
    order: Literal["alternate", "wave"] = Field(
        "alternate", description="The walk's order: \"alternate\", neighbours half a cycle apart (the tetrapod "
        "of spiders); \"wave\", each leg lifts after the one in front of it on its side (many legs)."
    )
    rhythm: bool = Field(
        True, description="Step on a rhythm set by the speed (the duty factor falling with speed, a gallop "
        "above gallop_speed, the wave order; each stance centred under its rest foot); false steps each foot "
        "when it lags by step_gap (the report's gait: no gallop, the duty factor set by leg_speed, the rest "
        "feet zig-zagged by legs.delta_z)."
    )


class SpiderSpec(_Spec):
    """One spider agent."""

    position: Vec2 = Field(
        default_factory=lambda: [0.0, 0.0], description="[x, z] start, inside the terrain square (m)."
    )
    heading: Coord = Field(0.0, description="Start yaw (degrees); 0 faces +z.")
    body: BodySpec = Field(default_factory=BodySpec)
    legs: LegsSpec = Field(default_factory=LegsSpec)
    mover: MoverSpec = Field(default_factory=MoverSpec)
    gait: GaitSpec = Field(default_factory=GaitSpec)
    target: Vec2 | None = Field(None, description="[x, z] of this spider's own first target.")


# ---------------------------------------------------------------------------
# level
# ---------------------------------------------------------------------------


class Level(_Spec):
    """An Arakne level, format 1."""

    format: Literal[1] = Field(description="Level format version; must be 1.")
    name: Annotated[str, Field(min_length=1, max_length=200)] = Field(
        "Untitled", description="Display name (defaults to the file name)."
    )
    terrain: TerrainSpec
    obstacles: list[Obstacle] = Field(
        default_factory=list, description="Solid shapes; feet may stand on them."
    )
    spiders: Annotated[list[SpiderSpec], Field(max_length=MAX_SPIDERS)] = Field(
        default_factory=lambda: [SpiderSpec()],
        description=f"The agents (default: one default spider at [0, 0]; at most {MAX_SPIDERS}).",
    )
    targets: list[Vec2] = Field(
        default_factory=list, description="[x, z] waypoints, visited in order by every spider."
    )
    patrol: bool = Field(False, description="Start again at the first waypoint after the last.")

    _source: str | None = PrivateAttr(default=None)

    @field_validator("format", mode="before")
    @classmethod
    def _exact_format(cls, value: Any) -> Any:
        if type(value) is not int:
            raise ValueError(f"expected the integer {FORMAT}")
        return value

    @property
    def source(self) -> str | None:
        """Path of the file this level was loaded from (None if built in code)."""
        return self._source

    @source.setter
    def source(self, value: str | None) -> None:
        self._source = value


