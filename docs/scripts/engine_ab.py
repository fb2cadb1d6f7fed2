"""Two engine checkouts timed in ONE process, CPU seconds: ``python docs/scripts/engine_ab.py
BEFORE_ROOT AFTER_ROOT [ROUNDS]``.

Each checkout's ``softshadow_addon`` is imported under its own package name, and the two are
run in alternating order on the bench's 1920 x 1080 floor with 100 visible spheres (``physical``,
``paper``, ``physical`` with the floor's normals); the best CPU time of ROUNDS (default 3) is
printed per checkout with the largest difference of their densities. On a machine shared with
other work, CPU time is the engine's own (single-threaded numpy), and alternating cancels
drifts in load as far as it can.
"""

import importlib
import importlib.util
import sys
import time

import numpy as np


def _load(name, root):
    spec = importlib.util.spec_from_file_location(
        name, f"{root}/softshadow_addon/__init__.py",
        submodule_search_locations=[f"{root}/softshadow_addon"])
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


def main(before, after, rounds=3):
    names = {"before": _load("softshadow_before", before),
             "after": _load("softshadow_after", after)}
    bench = {k: importlib.import_module(f"{v.__name__}.bench") for k, v in names.items()}
    evaluate = {k: importlib.import_module(f"{v.__name__}.evaluate") for k, v in names.items()}
    pts = bench["before"].floor_points()
    normals = np.broadcast_to(np.array([0.0, 0.0, 1.0]), pts.shape)
    cases = [("physical", None), ("paper", None), ("physical", normals)]
    best, rows = {}, {}
    for rep in range(rounds):
        for k in ("after", "before") if rep % 2 == 0 else ("before", "after"):
            scene = bench[k].parse_scene(bench[k].visible_scene("sphere", 100))
            for model, n in cases:
                start = time.process_time()
                res = evaluate[k].evaluate_detailed(scene, pts, model=model, normals=n)
                key = (k, model, n is not None)
                best[key] = min(best.get(key, np.inf), time.process_time() - start)
                rows[key] = res.densities
    for model, n in cases:
        a, b = (best[(k, model, n is not None)] for k in ("before", "after"))
        key = (model, n is not None)
        diff = np.abs(rows[("before",) + key] - rows[("after",) + key])
        print(f"{model:9} normals={n is not None!s:5} before {a:.3f} s cpu  after {b:.3f} s cpu  "
              f"({a / b:.2f}x)  max diff {diff.max():.1e}")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], int(sys.argv[3]) if len(sys.argv) > 3 else 3)
