"""``smooth``: exact common-tangent borders with a physically shaped profile.

Between the exact borders d1* and d2* (as in ``exact_tangent``) the density follows the
straight-edge coverage curve F(w) = (acos w - w sqrt(1 - w^2)) / pi,
w = 2 (d - d1*)/(d2* - d1*) - 1: the occluded fraction of the light disk cut by a straight
edge. It is C1 at both borders (zero slope), so the penumbra has no Mach band at its edges.
Reduction of segments and triangles as in ``exact_tangent``.
"""

from __future__ import annotations

from . import common as c
from .contract import Model
from .umbra import make_spec_umbra_fn

SPEC = c.Spec(name="smooth", sphere_borders=c.exact_sphere_borders,
              sun_borders=c.exact_sun_borders, profile=c.coverage_profile, vertex_edges=True)

MODEL = Model("smooth", c.make_density_fn(SPEC), umbra_fn=make_spec_umbra_fn(SPEC),
              description="exact borders, straight-edge coverage profile")
