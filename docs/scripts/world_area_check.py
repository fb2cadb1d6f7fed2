"""World and area-light densities of two engine checkouts compared, imported side by side in
one process: ``python docs/scripts/world_area_check.py BEFORE_ROOT AFTER_ROOT [SEEDS]``.

The world (``world_eval.evaluate_world``, uniform and order-3 SH, each of ``world.COMBINES``,
planned and naive) and the area lights (``evaluate_detailed`` with normals, ``physical``: the
bench's rotated, tilted 4:1 rectangle ``bench.AREA_LIGHT`` and one random area light of each
shape per seed) on the bench's floor with its normals (+z; the uniform world at 480 x 270 and
1920 x 1080, the SH world at 96 x 54, the panel at 1920 x 1080) and on the engine tests'
random scenes (tests/engine/scenes_random.py: image and scattered points with random
normals, receivers inside casters, NaN rows; chunks of 300 and the default) for SEEDS seeds
(default 12). Prints the largest absolute difference per case and exits 1 when one exceeds
1e-12.
"""

import importlib
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from engine_ab import _load  # noqa: E402  (one loader of a checkout, beside its twin)
from sphere_check import report  # noqa: E402  (one report of the differences)

UNIFORM = {"version": 1, "type": "uniform", "color": [1.0, 0.9, 0.8]}
SH = {"version": 1, "type": "sh", "order": 3,
      "coefficients": [[1.0, 1.0, 1.0], [0.2, 0.1, 0.0], [0.5, 0.4, 0.3], [-0.1, 0.0, 0.1],
                       [0.05, 0.0, 0.0], [0.0, 0.05, 0.0], [0.1, 0.1, 0.1], [0.0, 0.0, 0.05],
                       [-0.05, 0.0, 0.0]]}
SHAPES = ("SQUARE", "RECTANGLE", "DISK", "ELLIPSE")


def _cases(bench, sr, seeds):
    """(label, kind, scene dict, points, normals, keywords) of every comparison."""
    up = lambda p: np.broadcast_to(np.array([0.0, 0.0, 1.0]), p.shape)  # noqa: E731
    small, big = bench.floor_points(480, 270), bench.floor_points()
    base = {**bench.visible_scene("sphere", 100), "version": 2}
    cases = []
    for pts, size in ((small, "480x270"), (big, "1920x1080")):
        for combine in ("multiply", "sum", "max"):
            cases.append((f"bench world {size} uniform {combine}", "world",
                          {**base, "world": UNIFORM}, pts, up(pts), {"combine": combine}))
    tiny = bench.floor_points(96, 54)          # an SH world's spheres go one at a time: slow
    cases.append(("bench world 96x54 sh", "world", {**base, "world": SH}, tiny, up(tiny), {}))
    cases.append(("bench panel 1920x1080", "area", {**base, "lights": [bench.AREA_LIGHT]},
                  big, up(big), {}))
    for seed in range(seeds):
        obj = {**sr.random_scene(seed), "version": 2}
        rng = np.random.default_rng(seed + 101)
        lights = []
        for i, shape in enumerate(SHAPES):
            light = sr.LIGHT_MAKERS["area"](rng)
            lights.append({**light, "shape": shape, "name": f"A{i}",
                           "tangent": [float(v) for v in rng.normal(size=3)]})
        for points in (sr.floor_image(seed=seed), sr.scattered_points(seed=seed)):
            shape = "image" if points.ndim == 3 else "points"
            n = sr.random_normals(points.shape, seed=seed)
            for world in (UNIFORM, SH):
                for plan in (True, False):
                    cases.append((f"random {seed} {shape} world {world['type']} "
                                  f"{'planned' if plan else 'naive'}", "world",
                                  {**obj, "world": world}, points, n, {"plan": plan, "chunk": 300}))
            for chunk in (300, None):
                kw = {} if chunk is None else {"chunk": chunk}
                cases.append((f"random {seed} {shape} area lights chunk {chunk or 'default'}",
                              "area", {**obj, "lights": lights}, points, n, kw))
    return cases


def main(before, after, seeds=12):
    sys.path.insert(0, after)
    from tests.engine import scenes_random as sr

    mods = [_load("softshadow_before", before), _load("softshadow_after", after)]
    ev = [importlib.import_module(f"{m.__name__}.evaluate") for m in mods]
    we = [importlib.import_module(f"{m.__name__}.world_eval") for m in mods]
    bench = [importlib.import_module(f"{m.__name__}.bench") for m in mods]
    def rows(kind, obj, points, n, kw):
        out = []
        for e, w, b in zip(ev, we, bench, strict=True):
            scene = b.parse_scene(obj)
            if kind == "world":
                out.append(w.evaluate_world(scene, points, n, **kw).density)
            else:
                out.append(e.evaluate_detailed(scene, points, model="physical", normals=n,
                                               **kw).densities)
        return out

    return report((label, rows(kind, obj, points, n, kw))
                  for label, kind, obj, points, n, kw in _cases(bench[0], sr, seeds))

if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2], int(sys.argv[3]) if len(sys.argv) > 3 else 12))
