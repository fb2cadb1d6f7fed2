"""The world's segments and triangles in two engine checkouts, timed in ONE process, CPU
seconds: ``python docs/scripts/world_hull_ab.py BEFORE_ROOT AFTER_ROOT [ROUNDS] [COUNT]``.

``world_eval.evaluate_world`` under a uniform world on the bench's 240 x 135 floor (normals
+z) with COUNT (default 10) visible segments, then triangles (``bench.visible_scene``), the two
checkouts alternating; prints the best of ROUNDS (default 3) per checkout, ns per pixel, and
the largest difference of their densities.
"""

import importlib
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from engine_ab import _load  # noqa: E402  (the one loader of two checkouts)


def main(before, after, rounds=3, count=10):
    roots = {"before": before, "after": after}
    mods = {k: _load(f"softshadow_{k}", root) for k, root in roots.items()}
    bench = {k: importlib.import_module(f"{m.__name__}.bench") for k, m in mods.items()}
    world_eval = {k: importlib.import_module(f"{m.__name__}.world_eval")
                  for k, m in mods.items()}
    pts = bench["before"].floor_points(240, 135)
    normals = np.broadcast_to(np.array([0.0, 0.0, 1.0]), pts.shape)
    world = {"version": 1, "type": "uniform", "color": [1.0, 1.0, 1.0]}
    for kind in ("segment", "triangle"):
        best, dens = {}, {}
        for rep in range(rounds):
            for k in ("after", "before") if rep % 2 == 0 else ("before", "after"):
                scene = bench[k].parse_scene({**bench[k].visible_scene(kind, count),
                                              "version": 2, "world": world})
                cpu = time.process_time()
                dens[k] = world_eval[k].evaluate_world(scene, pts, normals).density
                best[k] = min(best.get(k, np.inf), time.process_time() - cpu)
        ns = {k: 1e9 * s / (pts.size // 3) for k, s in best.items()}
        print(f"{count} {kind}s: before {ns['before']:.0f} ns/pixel cpu, after "
              f"{ns['after']:.0f} ({best['before'] / best['after']:.2f}x), max diff "
              f"{np.abs(dens['before'] - dens['after']).max():.1e}")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], *(int(a) for a in sys.argv[3:5]))
