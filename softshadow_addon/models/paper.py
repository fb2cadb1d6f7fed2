"""``paper``: the paper as written (sections 3.1 to 3.3), with the errata of the method notes.

Sphere light: d1 = r_p + lambda (r_p - r_s), d2 = r_p + lambda (r_p + r_s) (approximate tangent
points q_p = p + r_p d-hat), linear ramp f = (d2 - d) / (d2 - d1), lambda <= 0 casts nothing,
a step where d2 - d1 -> 0 (contact, r_s = 0). Sun: d1,2 = r_p -/+ t sin(theta). Segment and
triangle reductions in models/common.py. Formulas and discontinuities: docs/method.md.
"""

from __future__ import annotations

from . import common as c
from .contract import Model
from .umbra import make_spec_umbra_fn

SPEC = c.Spec(name="paper", sphere_borders=c.paper_sphere_borders,
              sun_borders=c.paper_sun_borders, profile=c.linear_profile)

MODEL = Model("paper", c.make_density_fn(SPEC), umbra_fn=make_spec_umbra_fn(SPEC),
              description="the paper as written: approximate tangent borders, linear ramp")
