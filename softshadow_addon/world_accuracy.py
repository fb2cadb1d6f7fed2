"""The world's accuracy table (docs/world.md): ``python -m softshadow_addon.world_accuracy``.

Each case's receivers (a 21 x 21 grid of the floor z = 0 over [-2.5, 2.5]^2, normal +z, and the
same grid with normals tilted 60 degrees towards +x) are evaluated with ``evaluate_world`` for
every combine of models/world.py and against the joint Monte-Carlo truth
``world.reference_density`` (``samples`` cosine-distributed directions, seeded). RMSE and max
error are over the receivers where the truth or the estimate is > 0.
"""

from __future__ import annotations

import sys

import numpy as np

from .models import world as model
from .scene import parse_scene
from .world_eval import evaluate_world

UNIFORM = {"version": 1, "type": "uniform", "color": [1.0, 1.0, 1.0]}
#: an SH sky (order 3) bright above, dim below, with a sun-ward lobe; negative low down
SKY = {"version": 1, "type": "sh", "order": 3, "strength": 1.0,
       "coefficients": [[1.2, 1.3, 1.6], [0.1, 0.1, 0.1], [0.9, 1.0, 1.3], [0.3, 0.3, 0.2],
                        [0.0, 0.0, 0.0], [0.1, 0.1, 0.1], [0.3, 0.3, 0.4], [0.2, 0.2, 0.1],
                        [0.1, 0.1, 0.1]]}


def _sphere(c, r):
    return {"type": "sphere", "center": list(c), "radius": r}


CASES = {
    "sphere": [_sphere((0.3, 0.0, 0.8), 0.5)],
    "sphere touching": [_sphere((0.0, 0.0, 0.5), 0.5)],
    "capsule": [{"type": "segment", "p": [-0.8, 0.0, 0.6], "q": [0.8, 0.3, 1.0],
                 "radius_p": 0.3, "radius_q": 0.15}],
    "triangle": [{"type": "triangle", "vertices": [[-0.8, -0.5, 0.7], [0.8, -0.4, 0.9],
                                                   [0.0, 0.9, 1.2]], "radii": [0.1, 0.1, 0.2]}],
    "2 spheres apart": [_sphere((-0.8, 0.0, 0.7), 0.4), _sphere((0.8, 0.0, 0.7), 0.4)],
    "2 spheres overlapping": [_sphere((-0.25, 0.0, 0.8), 0.5), _sphere((0.25, 0.0, 0.8), 0.5)],
    "2 spheres stacked": [_sphere((0.0, 0.0, 0.6), 0.4), _sphere((0.0, 0.0, 1.6), 0.4)],
    "crowd of 9": [_sphere((x, y, 0.6), 0.3) for x in (-1.0, 0.0, 1.0) for y in (-1.0, 0.0, 1.0)],
    "stick figure": [_sphere((0.0, 0.0, 1.6), 0.2),
                     {"type": "segment", "p": [0.0, 0.0, 1.4], "q": [0.0, 0.0, 0.8],
                      "radius_p": 0.15, "radius_q": 0.12},
                     {"type": "segment", "p": [0.0, 0.0, 0.8], "q": [0.3, 0.0, 0.05],
                      "radius_p": 0.08, "radius_q": 0.06},
                     {"type": "segment", "p": [0.0, 0.0, 0.8], "q": [-0.3, 0.0, 0.05],
                      "radius_p": 0.08, "radius_q": 0.06}],
}


def receivers():
    g = np.linspace(-2.5, 2.5, 21)
    gx, gy = np.meshgrid(g, g)
    x = np.stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)], axis=1)
    up = np.tile([0.0, 0.0, 1.0], (len(x), 1))
    tilt = np.tile([np.sin(np.pi / 3), 0.0, np.cos(np.pi / 3)], (len(x), 1))
    return np.concatenate([x, x]), np.concatenate([up, tilt])


def table(samples: int = 8192, worlds=(("uniform", UNIFORM), ("SH sky", SKY))) -> list[dict]:
    """Rows {world, case, combine, rmse, max} (module docstring)."""
    x, n = receivers()
    rows = []
    for wname, world in worlds:
        for case, prims in CASES.items():
            scene = parse_scene({"format": "softshadow-scene", "version": 2, "lights": [],
                                 "primitives": prims, "world": world})
            truth = model.reference_density(scene.world, scene.primitives, x, n, samples)
            for combine in model.COMBINES if len(prims) > 1 else model.COMBINES[:1]:
                f = evaluate_world(scene, x, n, combine=combine, plan=False).density
                where = (truth > 0) | (f > 0)
                err = (f - truth)[where]
                rows.append({"world": wname, "case": case, "combine": combine,
                             "rmse": float(np.sqrt(np.mean(err * err))) if err.size else 0.0,
                             "max": float(np.abs(err).max()) if err.size else 0.0})
    return rows


def main(samples: int = 8192) -> int:
    print(f"| world | case | combine | RMSE | max |  (truth: joint Monte Carlo, {samples} "
          "directions)")
    print("| --- | --- | --- | --- | --- |")
    for r in table(samples):
        print(f"| {r['world']} | {r['case']} | {r['combine']} | {r['rmse']:.4f} | "
              f"{r['max']:.4f} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(int(sys.argv[1]) if len(sys.argv) > 1 else 8192))
