"""Issue 13's target in two engine checkouts, ONE process: ``python docs/scripts/kinds_ab.py
BEFORE_ROOT AFTER_ROOT [ROUNDS] [MODEL]``.

``bench._kinds``' workload (100 visible spheres, segments, triangles on the bench's 480 x 270
floor, ``physical`` unless MODEL is given), the two checkouts alternating per round; prints per
kind and checkout the best CPU seconds of ROUNDS (default 5), the evaluations, the ratio to
that checkout's spheres, the best wall seconds (the bench's measure: numpy's BLAS threads can
spin on the second core, so the two differ) and the largest difference of the two checkouts'
densities. Profiled runs (``profile=True``) as ``bench._kinds``.
"""

import importlib
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from engine_ab import _load  # noqa: E402  (the one loader of two checkouts)

KINDS = ("sphere", "segment", "triangle")


def main(before, after, rounds=5, model="physical"):
    roots = {"before": before, "after": after}
    mods = {k: _load(f"softshadow_{k}", root) for k, root in roots.items()}
    bench = {k: importlib.import_module(f"{m.__name__}.bench") for k, m in mods.items()}
    evaluate = {k: importlib.import_module(f"{m.__name__}.evaluate") for k, m in mods.items()}
    pts = bench["before"].floor_points(480, 270)
    best, wall, dens, evals = {}, {}, {}, {}
    for rep in range(rounds):
        for k in ("after", "before") if rep % 2 == 0 else ("before", "after"):
            for kind in KINDS:
                scene = bench[k].parse_scene(bench[k].visible_scene(kind, 100))
                start, cpu = time.perf_counter(), time.process_time()
                res = evaluate[k].evaluate_detailed(scene, pts, model=model, profile=True)
                key = (k, kind)
                best[key] = min(best.get(key, np.inf), time.process_time() - cpu)
                wall[key] = min(wall.get(key, np.inf), time.perf_counter() - start)
                dens[key], evals[key] = res.densities, res.stats["evaluations"]
    for kind in KINDS:
        row = [f"100 {kind + 's':9}"]
        for k in ("before", "after"):
            row.append(f"{k} {best[(k, kind)]:.3f} s cpu {evals[(k, kind)]:>8,} evals "
                       f"{best[(k, kind)] / best[(k, 'sphere')]:5.2f}x, wall "
                       f"{wall[(k, kind)]:.3f} s {wall[(k, kind)] / wall[(k, 'sphere')]:5.2f}x")
        diff = np.abs(dens[("before", kind)] - dens[("after", kind)]).max()
        row.append(f"({best[('before', kind)] / best[('after', kind)]:.2f}x) max diff {diff:.1e}")
        print("  ".join(row))


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], *(int(a) for a in sys.argv[3:4]), *sys.argv[4:5])
