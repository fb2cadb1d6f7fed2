"""Max |f - physical| of paper, exact_tangent and smooth for a large ball under smaller lights.

A ball of radius 2 at height 5 (falloff 4), a sphere light at height 30 of radius r_s, receivers
on the ground from the axis to 4 units out (4001 points). ``physical`` is the exact solid-angle
fraction for spheres (docs/method.md), so this measures the borders and the profile alone.

Run from the repository root:  PYTHONPATH=. .venv/bin/python docs/scripts/sphere_profiles.py
"""

import numpy as np

from softshadow_addon.lights import sphere_light
from softshadow_addon.models import MODELS
from softshadow_addon.types import Primitive

BALL = Primitive("sphere", np.array([[0.0, 0.0, 5.0]]), np.array([2.0]), np.array([4.0]))
X = np.column_stack([np.linspace(0, 4, 4001), np.zeros(4001), np.zeros(4001)])

print("| r_s | paper | exact_tangent | smooth |")
print("| --- | --- | --- | --- |")
for rs in (0.05, 0.2, 1.0):
    light = sphere_light([0.0, 0.0, 30.0], rs)
    truth = MODELS["physical"].density(BALL, light, X, samples=1)
    cells = [f"{np.abs(MODELS[m].density(BALL, light, X) - truth).max():.4f}"
             for m in ("paper", "exact_tangent", "smooth")]
    print(f"| {rs:g} | " + " | ".join(cells) + " |")
