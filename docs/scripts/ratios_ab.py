"""The two cost ratios that have the sphere light as denominator, for two engine checkouts in
ONE process, CPU seconds: ``python docs/scripts/ratios_ab.py BEFORE_ROOT AFTER_ROOT [ROUNDS]``.

Each checkout's ``softshadow_addon`` is imported under its own package name (engine_ab.py's
loader), checkouts alternating per round. What ``bench.world_cost`` and
``bench.irradiance_ratios`` divide: on the bench's 100 visible spheres with the floor's normals
(+z), the uniform world (``world_eval.evaluate_world``) against the cosine-weighted sphere
light (``physical``) at 480 x 270 (issue 15: at most 3x), and the bench's rotated, tilted 4:1
rectangle (``bench.AREA_LIGHT``) against the sphere light at 1920 x 1080 (issue 11: at most
2x). Prints the best CPU time of ROUNDS (default 3) per checkout and case, each checkout's two
ratios, and the largest difference of the two checkouts' results per case.
"""

import importlib
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from engine_ab import _load  # noqa: E402  (one loader of a checkout, beside its twin)


def _cases(k, mods):
    bench, ev, we = (importlib.import_module(f"{mods[k].__name__}.{m}")
                     for m in ("bench", "evaluate", "world_eval"))
    small, big = bench.floor_points(480, 270), bench.floor_points()
    n_small, n_big = (np.broadcast_to(np.array([0.0, 0.0, 1.0]), p.shape) for p in (small, big))
    base = {**bench.visible_scene("sphere", 100), "version": 2}
    world = {"version": 1, "type": "uniform", "color": [1.0, 1.0, 1.0]}
    lit = bench.parse_scene({**base, "world": world})
    sphere = bench.parse_scene(bench.visible_scene("sphere", 100))
    panel = bench.parse_scene({**base, "lights": [bench.AREA_LIGHT]})
    return {
        "world 480x270": lambda: we.evaluate_world(lit, small, n_small).density,
        "sphere light 480x270": lambda: ev.evaluate_detailed(lit, small, model="physical",
                                                             normals=n_small).densities,
        "area light 1920x1080": lambda: ev.evaluate_detailed(panel, big, model="physical",
                                                             normals=n_big).densities,
        "sphere light 1920x1080": lambda: ev.evaluate_detailed(sphere, big, model="physical",
                                                               normals=n_big).densities,
    }


def main(before, after, rounds=3):
    mods = {"before": _load("softshadow_before", before),
            "after": _load("softshadow_after", after)}
    cases = {k: _cases(k, mods) for k in mods}
    best, rows = {}, {}
    for rep in range(rounds):
        for k in ("after", "before") if rep % 2 == 0 else ("before", "after"):
            for label, call in cases[k].items():
                start = time.process_time()
                rows[(k, label)] = call()
                best[(k, label)] = min(best.get((k, label), np.inf),
                                       time.process_time() - start)
    for label in cases["before"]:
        a, b = best[("before", label)], best[("after", label)]
        diff = np.abs(rows[("before", label)] - rows[("after", label)]).max()
        print(f"{label:24} before {a:.3f} s cpu  after {b:.3f} s cpu  ({a / b:.2f}x)  "
              f"max diff {diff:.1e}")
    for k in ("before", "after"):
        t = {label: best[(k, label)] for label in cases[k]}
        print(f"{k:6} world / sphere light {t['world 480x270'] / t['sphere light 480x270']:.2f}x"
              f" (<= 3)  area / sphere light "
              f"{t['area light 1920x1080'] / t['sphere light 1920x1080']:.2f}x (<= 2)")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], int(sys.argv[3]) if len(sys.argv) > 3 else 3)
