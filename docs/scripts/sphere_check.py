"""Densities of two engine checkouts compared, imported side by side in one process:
``python docs/scripts/sphere_check.py BEFORE_ROOT AFTER_ROOT [SEEDS]``.

The bench's 1920 x 1080 floor with 100 visible spheres (``physical`` with and without the
floor's normals, ``paper``, ``exact_tangent``, ``smooth``; the crowd of 1000 more off-screen
spheres; the all-culled frame) and the engine tests' random scenes (every light type, blend
groups, NaN rows, receivers inside casters; image and scattered points, with random normals
for ``physical``) for SEEDS seeds (default 12). Prints the largest absolute difference per
case and exits 1 when one exceeds 1e-12.
"""

import importlib
import importlib.util
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from engine_ab import _load  # noqa: E402  (one loader of a checkout, beside its twin)


def main(before, after, seeds=12):
    sys.path.insert(0, after)
    from tests.engine import scenes_random as sr

    mods = [_load("softshadow_before", before), _load("softshadow_after", after)]
    ev = [importlib.import_module(f"{m.__name__}.evaluate") for m in mods]
    bench = [importlib.import_module(f"{m.__name__}.bench") for m in mods]
    pts = bench[0].floor_points()
    up = np.broadcast_to(np.array([0.0, 0.0, 1.0]), pts.shape)
    cases = []
    for label, obj in (("100 spheres", bench[0].visible_scene("sphere", 100)),
                       ("100 + 1000 off-screen", bench[0].visible_scene("sphere", 100, 1000)),
                       ("1000 culled", bench[0].culled_scene())):
        for model, n in (("physical", None), ("physical", up), ("paper", None),
                         ("exact_tangent", None), ("smooth", None)):
            if label != "100 spheres" and model not in ("physical", "paper"):
                continue
            cases.append((f"{label}, {model}{' normals' if n is not None else ''}", obj,
                          pts, model, n, {}))
    scenes = []
    for seed in range(seeds):
        obj = sr.random_scene(seed)
        scenes.append((seed, "", obj))
        balls = [p for p in obj["primitives"] if p["type"] == "sphere"]
        if balls and len(balls) < len(obj["primitives"]):      # the spheres alone too
            scenes.append((seed, " spheres", dict(obj, primitives=balls)))
    for seed, tag, obj in scenes:
        for points in (sr.floor_image(seed=seed), sr.scattered_points(seed=seed)):
            shape = ("image" if points.ndim == 3 else "points") + tag
            for model in ("physical", "paper", "exact_tangent", "smooth"):
                cases.append((f"random {seed} {shape}, {model}", obj, points, model, None,
                              {"chunk": 300}))
            cases.append((f"random {seed} {shape}, physical normals", obj, points, "physical",
                          sr.random_normals(points.shape, seed=seed), {"chunk": 300}))
    return report(((label, [e.evaluate_detailed(m.parse_scene(obj), points, model=model,
                                                normals=n, **kw).densities
                            for e, m in zip(ev, mods, strict=True)])
                   for label, obj, points, model, n, kw in cases), width=45)


def report(labelled, width=50) -> int:
    """Print each (label, [before, after]) pair's largest difference and the largest of all;
    returns the exit code: 0 when every one is within 1e-12, else 1."""
    worst = 0.0
    for label, rows in labelled:
        diff = float(np.nanmax(np.abs(rows[0] - rows[1]))) if rows[0].size else 0.0
        worst = max(worst, diff)
        print(f"{label:{width}} max diff {diff:.1e}")
    print(f"largest difference {worst:.1e} ({'ok' if worst <= 1e-12 else 'ABOVE 1e-12'})")
    return 0 if worst <= 1e-12 else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2], int(sys.argv[3]) if len(sys.argv) > 3 else 12))
