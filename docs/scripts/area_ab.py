"""Issue 11's area-light cost ratio of two engine checkouts in ONE process, CPU seconds:
``python docs/scripts/area_ab.py BEFORE_ROOT AFTER_ROOT [ROUNDS]``.

Each checkout's ``softshadow_addon`` is imported under its own package name (as
engine_ab.py), and on the bench's 1920 x 1080 floor with its normals (+z) and 100 visible
spheres both run the sphere light and the bench's rotated, tilted 4:1 rectangle
(``bench.AREA_LIGHT``) with ``physical``, checkouts alternating; the best CPU time of ROUNDS
(default 3) is printed per checkout and light, with each checkout's area / sphere ratio (what
``bench.irradiance_ratios`` prints) and the largest difference of the two checkouts' densities.
"""

import importlib
import sys
import time

import numpy as np
from engine_ab import _load  # each checkout under its own package name (this folder is on sys.path)


def main(before, after, rounds=3):
    names = {"before": _load("softshadow_before", before),
             "after": _load("softshadow_after", after)}
    bench = {k: importlib.import_module(f"{v.__name__}.bench") for k, v in names.items()}
    evaluate = {k: importlib.import_module(f"{v.__name__}.evaluate") for k, v in names.items()}
    pts = bench["before"].floor_points()
    normals = np.broadcast_to(np.array([0.0, 0.0, 1.0]), pts.shape)
    best, rows = {}, {}
    for rep in range(rounds):
        for k in ("after", "before") if rep % 2 == 0 else ("before", "after"):
            base = bench[k].visible_scene("sphere", 100)
            scenes = {"sphere": bench[k].parse_scene(base),
                      "area": bench[k].parse_scene({**base, "version": 2,
                                                    "lights": [bench[k].AREA_LIGHT]})}
            for light, scene in scenes.items():
                start = time.process_time()
                res = evaluate[k].evaluate_detailed(scene, pts, normals=normals)
                best[(k, light)] = min(best.get((k, light), np.inf), time.process_time() - start)
                rows[(k, light)] = res.densities
    for k in ("before", "after"):
        s, a = best[(k, "sphere")], best[(k, "area")]
        print(f"{k:6} sphere light {s:.3f} s cpu  area light {a:.3f} s cpu  "
              f"area / sphere {a / s:.2f}x")
    for light in ("sphere", "area"):
        diff = np.abs(rows[("before", light)] - rows[("after", light)])
        gain = best[("before", light)] / best[("after", light)]
        print(f"{light:6} light: before / after {gain:.2f}x  max diff {diff.max():.1e}")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], int(sys.argv[3]) if len(sys.argv) > 3 else 3)
