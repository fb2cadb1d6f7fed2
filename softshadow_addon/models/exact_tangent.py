"""``exact_tangent``: the Appendix's exact common-tangent borders with the paper's linear ramp.

d1* = d1 / sqrt(1 - ((r_s - r_p)/D)^2), d2* = d2 / sqrt(1 - ((r_s + r_p)/D)^2) (cosines clamped
to >= common.COS_MIN where the tangent does not exist); sun: r_p / cos(theta) -/+ t tan(theta).
Same segment / triangle reduction as ``paper`` (models/common.py), with one repair: where two
barycentrics are negative, the max of the vertex's two edge segments instead of the vertex's
sphere (equal at acute vertices; right at obtuse ones, where the paper misses edge shadows).
"""

from __future__ import annotations

from . import common as c
from .contract import Model
from .umbra import make_spec_umbra_fn

SPEC = c.Spec(name="exact_tangent", sphere_borders=c.exact_sphere_borders,
              sun_borders=c.exact_sun_borders, profile=c.linear_profile, vertex_edges=True)

MODEL = Model("exact_tangent", c.make_density_fn(SPEC), umbra_fn=make_spec_umbra_fn(SPEC),
              description="exact common-tangent borders, linear ramp")
