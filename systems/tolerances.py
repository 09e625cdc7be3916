"""Numerical tolerances shared by the kernels and their tests.

Keep every threshold that a kernel relies on, or that a test checks against,
here, so that the two never drift apart. Values are plain floats.
"""

#: Relative bound on a bone-length error after an IK solve: for every bone,
#: ``abs(|j[i+1] - j[i]| - length[i]) <= BONE_LENGTH_RTOL * max(length[i], 1)``.
BONE_LENGTH_RTOL = 1e-9

#: Relative "zero" used by the kernels: a vector shorter than ``EPS`` times the
#: chain's full length is treated as having no direction.
EPS = 1e-12

#: A warm-start chain whose inner joints all lie closer than
#: ``COLLINEAR_RTOL * full_length`` to the root->target line cannot be bent by
#: FABRIK (the passes keep it on that line); the solver re-seeds it with a
#: bent pose first.
COLLINEAR_RTOL = 1e-6

#: A ray origin within ``SURFACE_EPS`` metres of a solid's surface is *on* it:
#: the ray hits at t = 0 only if it goes into the solid (``systems.solids``).
SURFACE_EPS = 1e-9

#: ``systems.solids.segment_penetration``: the depth of a segment into the
#: terrain is found within this many metres below the exact value.
TERRAIN_SEGMENT_TOL = 1e-3

#: ``systems.solids.box_penetration``: the depth of a box into the terrain is
#: found within this many metres below the exact value.
BOX_TERRAIN_TOL = 1e-3

#: ``systems.footing``: a segment whose lowest end is this many metres (relative to the
#: heights' size) over every heightfield vertex under it is over the terrain surface, whatever
#: the rounding of the surface height (a blend of its triangle's vertices).
OVER_TERRAIN_EPS = 1e-9

#: Warm start of the IK (``systems.fabrik_lanes``): a chain starts from last frame's joints
#: (moved with its root) instead of the straight pole pose only when its root moved less than
#: ``WARM_ROOT_SHARE`` of the chain's full length since then, last frame's tip is within
#: ``WARM_TIP_SHARE`` of it from this frame's target, and every bone of last frame's pose has
#: its length to ``WARM_BONE_RTOL * max(length, 1)``: a planted leg of a walking body (its root
#: moves a few centimetres a frame, its foot stays), not a swinging one or a pose of another rig.
WARM_ROOT_SHARE = 0.05
WARM_TIP_SHARE = 0.01
WARM_BONE_RTOL = 1e-6
