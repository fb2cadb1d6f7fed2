"""The measured accuracy and cost table (``python -m softshadow_addon accuracy``).

A fixed, committed set of configurations (``softshadow_addon/data/accuracy_configs.json``:
package data, so it ships in the extension zip and the command works from the installed copy):
each is a small scene (format ``softshadow-scene``, docs/scene_format.md) plus a receiver grid;
its ``kind`` says what it measures:

- ``"model"``: one primitive under one sphere light or sun; every model is compared with
  ``reference`` at ``truth_samples`` (max and RMS error, time per million evaluations);
- ``"area"``: one primitive under an area light; the truth is ``reference`` sampling the real
  emitter, compared with ``physical`` and ``reference`` on the equal-area sphere the models see;
- ``"combine"``: two primitives in the scene's union; the truth is ``reference``'s joint
  density (exact union), compared with ``physical``'s own union of balls (``evaluate``: the
  exact union of their caps, models/union.py) and with its per-primitive densities folded by
  max, multiply and sum;
- ``"blend"``: a sum-blend group; the truth is ``reference`` marching the soft-object
  isosurface, compared with ``physical`` summed with and without ``falloff=True``.

Errors are in density units (0 = lit, 1 = umbra). Times are wall-clock on this machine, one
thread, and depend on its load: they are indicative. Numpy only.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from . import compose
from .lights import model_light
from .models import MODELS
from .scene import parse_scene

CONFIGS = Path(__file__).resolve().parent / "data" / "accuracy_configs.json"
TRUTH_SAMPLES = 16384
REFERENCE_SAMPLES = (16, 64, 256)
ANALYTIC = ("paper", "exact_tangent", "smooth", "physical")


def _sc(lights, prims, groups=None):
    return {"format": "softshadow-scene", "version": 1, "lights": lights, "primitives": prims,
            "groups": groups or {}}


def _sphere_l(pos, radius):
    return {"name": "L", "type": "sphere", "position": list(pos), "radius": radius}


def _sun(direction, angle_deg):
    return {"name": "Sun", "type": "sun", "direction": list(direction),
            "angle": float(np.radians(angle_deg))}


def _ball(c, r):
    return {"type": "sphere", "center": list(c), "radius": r}


def _seg(p, q, rp, rq):
    return {"type": "segment", "p": list(p), "q": list(q), "radius_p": rp, "radius_q": rq}


def _tri(v, r):
    return {"type": "triangle", "vertices": [list(a) for a in v], "radii": list(r)}


def _cfg(name, kind, scene, extent, z=0.0, n=14):
    return {"name": name, "kind": kind, "scene": scene,
            "receiver": {"z": z, "extent": list(extent), "n": n}}


def default_configs() -> list[dict]:
    """The configurations committed in CONFIGS (regenerate with ``--write-configs``)."""
    e3 = [-3, 3, -3, 3]
    return [
        _cfg("sphere/sphere-light", "model", _sc([_sphere_l([0, 0, 10], 1.0)],
                                                 [_ball([0, 0, 5], 1.0)]), e3),
        _cfg("sphere/small-light-contact", "model", _sc([_sphere_l([0, 0, 10], 0.2)],
                                                        [_ball([0, 0, 1.3], 1.0)]), [-2, 2, -2, 2]),
        _cfg("sphere/antumbra", "model", _sc([_sphere_l([0, 0, 10], 3.0)],
                                             [_ball([0, 0, 6], 0.3)]), e3),
        _cfg("sphere/slanted-light", "model", _sc([_sphere_l([6, 0, 8], 1.0)],
                                                  [_ball([0, 0, 3], 0.8)]), [-5, 1, -3, 3]),
        _cfg("sphere/sun-5deg", "model", _sc([_sun([0.3, 0, -1], 5)], [_ball([0, 0, 3], 1.0)]),
             [-3, 1, -2, 2]),
        _cfg("sphere/sun-60deg", "model", _sc([_sun([0, 0, -1], 60)], [_ball([0, 0, 2], 1.0)]),
             e3),
        _cfg("segment/capsule", "model", _sc([_sphere_l([0, 0, 10], 1.0)],
                                             [_seg([-2, 0, 3], [2, 0, 3], 0.3, 0.3)]), e3),
        _cfg("segment/cone-sun-60deg", "model", _sc([_sun([0.2, 0.1, -1], 60)],
                                                    [_seg([-2, -1, 2], [2, 1, 3.5], 0.2, 0.8)]),
             [-4, 4, -3, 3]),
        _cfg("segment/thin-big-light", "model", _sc([_sphere_l([0, 0, 8], 2.0)],
                                                    [_seg([-2, 0, 3], [2, 0.5, 3], 0.05, 0.08)]),
             e3),
        _cfg("segment/towards-light-sun-20deg", "model",
             _sc([_sun([0.05, 0, -1], 20)], [_seg([0, 0, 1.5], [0.2, 0, 4], 0.3, 0.5)]),
             [-2, 2, -2, 2]),
        _cfg("triangle/sphere-light", "model",
             _sc([_sphere_l([0, 0, 10], 1.0)],
                 [_tri([[-2, -1, 3], [2, -1, 3.5], [0, 2, 3]], [0.1, 0.1, 0.1])]), e3),
        _cfg("triangle/thin-sun-60deg", "model",
             _sc([_sun([0.1, 0.2, -1], 60)],
                 [_tri([[-2, 0, 2], [2, 0.3, 2.5], [0, 0.6, 2]], [0.05, 0.2, 0.1])]),
             [-4, 4, -3, 3]),
        _cfg("triangle/tilted-big-radii", "model",
             _sc([_sphere_l([2, 0, 9], 2.0)],
                 [_tri([[-1, -1, 2], [1.5, -1, 3.5], [0, 1.5, 2.5]], [0.4, 0.2, 0.6])]),
             [-4, 3, -3, 3]),
        _cfg("triangle/small-big-light", "model",
             _sc([_sphere_l([0, 0, 8], 2.5)],
                 [_tri([[-0.3, -0.2, 4], [0.3, -0.2, 4], [0, 0.3, 4]], [0.05, 0.05, 0.05])]),
             e3),
        _cfg("area/square-sphere", "area",
             _sc([{"name": "A", "type": "area", "position": [0, 0, 8], "direction": [0, 0, -1],
                   "shape": "SQUARE", "size": 2.0}], [_ball([0, 0, 4], 1.0)]), e3),
        _cfg("area/rectangle-segment", "area",
             _sc([{"name": "A", "type": "area", "position": [0, 0, 6], "direction": [0, 0, -1],
                   "shape": "RECTANGLE", "size": 4.0, "size_y": 0.5}],
                 [_seg([0, -2, 3], [0, 2, 3], 0.3, 0.3)]), e3),
        _cfg("area/disk-slanted-sphere", "area",
             _sc([{"name": "A", "type": "area", "position": [3, 0, 6], "direction": [-0.5, 0, -1],
                   "shape": "DISK", "size": 2.0}], [_ball([0, 0, 3], 0.8)]), [-4, 2, -3, 3]),
        _cfg("blend/lone-ball", "blend",
             _sc([_sphere_l([0, 0, 10], 1.0)], [dict(_ball([0, 0, 5], 0.8), group="g")],
                 {"g": {"blend": "sum"}}), e3, n=14),
        _cfg("blend/neck", "blend",
             _sc([_sphere_l([0, 0, 10], 1.0)], [dict(_ball([-0.7, 0, 5], 0.6), group="g"),
                                                dict(_ball([0.7, 0, 5], 0.6), group="g")],
                 {"g": {"blend": "sum"}}), e3, n=14),
        _cfg("blend/apart", "blend",
             _sc([_sphere_l([0, 0, 10], 1.0)], [dict(_ball([-1.0, 0, 5], 0.6), group="g"),
                                                dict(_ball([1.0, 0, 5], 0.6), group="g")],
                 {"g": {"blend": "sum"}}), e3, n=14),
        _cfg("combine/separated", "combine",
             _sc([_sphere_l([0, 0, 10], 1.0)],
                 [_ball([-1.05, 0, 5], 1.0), _ball([1.05, 0, 5], 1.0)]),
             [-4, 4, -3, 3]),
        _cfg("combine/overlapping", "combine",
             _sc([_sphere_l([0, 0, 10], 1.0)],
                 [_ball([-0.5, 0, 5], 1.0), _ball([0.5, 0, 5.3], 1.0)]),
             [-4, 4, -3, 3]),
        _cfg("combine/stacked", "combine",
             _sc([_sphere_l([0, 0, 10], 1.5)], [_ball([0, 0, 6], 0.8), _ball([0.6, 0, 3], 0.6)]),
             [-4, 4, -3, 3]),
    ]


def load_configs(path=CONFIGS) -> list[dict]:
    """The committed configurations (a JSON list of the dicts of ``default_configs``)."""
    with open(path, encoding="utf-8") as fh:
        return json.load(fh)


def receiver_points(cfg: dict) -> np.ndarray:
    """(n^2, 3) receiver grid of a configuration: plane z, extent [x0, x1, y0, y1]."""
    rec = cfg["receiver"]
    x0, x1, y0, y1 = rec["extent"]
    n = int(rec["n"])
    gx, gy = np.meshgrid(np.linspace(x0, x1, n), np.linspace(y0, y1, n), indexing="ij")
    return np.stack([gx.ravel(), gy.ravel(), np.full(n * n, float(rec["z"]))], axis=1)


def _timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def _errors(f, truth):
    d = np.abs(np.asarray(f) - truth)
    return float(d.max()), float(np.sqrt(np.mean(d * d)))


def _runs_for(cfg, scene, ml, truth_samples, reference_samples):
    """(group, truth function, [(model label, function of the points)])."""
    ref = MODELS["reference"]
    kind = cfg["kind"]
    if kind == "model":
        prim = scene.primitives[0]
        group = prim.type + ("/sun" if ml.kind == "sun" else "/sphere-light")
        runs = [(m, _density_of(MODELS[m], prim, ml, 0)) for m in ANALYTIC]
        runs += [(f"reference@{n}", _density_of(ref, prim, ml, n)) for n in reference_samples]
        return group, _density_of(ref, prim, ml, truth_samples), runs
    if kind == "area":
        prim = scene.primitives[0]
        eq = replace(ml, emitter="sphere")
        runs = [("physical", _density_of(MODELS["physical"], prim, eq, 0)),
                (f"reference@{truth_samples} on the sphere",
                 _density_of(ref, prim, eq, truth_samples))]
        return "area light (equal-area sphere)", _density_of(ref, prim, ml, truth_samples), runs
    prims = scene.primitives
    if kind == "blend":
        def blend_truth(x):
            return ref.joint_density(prims, ml, x, samples=truth_samples, blend="sum")

        runs = [(f"physical{' falloff' if fo else ''}, sum", _combined(prims, ml, "sum", fo))
                for fo in (True, False)]
        return "blend " + cfg["name"].split("/", 1)[1], blend_truth, runs

    def truth(x):
        return ref.joint_density(prims, ml, x, samples=truth_samples)

    def union(x):
        from .evaluate import evaluate

        return evaluate(scene, x, model="physical")[0]

    runs = [("physical, default (exact union)", union)]
    runs += [(f"physical, {rule}", _combined(prims, ml, rule))
             for rule in ("max", "multiply", "sum")]
    return "combine " + cfg["name"].split("/", 1)[1], truth, runs


def _density_of(model, prim, ml, samples):
    def fn(x):
        return model.density(prim, ml, x, samples=max(samples, 1))
    return fn


def _combined(prims, ml, rule, falloff=False):
    def fn(x):
        return compose.fold(rule, [MODELS["physical"].density(p, ml, x, falloff=falloff)
                                   for p in prims])
    return fn


#: points used for the timings (receiver grid tiled up to this many; fewer for sampling)
TIME_POINTS = 20000
TIME_POINTS_SAMPLED = 2000


def measure(configs, *, truth_samples=TRUTH_SAMPLES, reference_samples=REFERENCE_SAMPLES,
            timing=True):
    """Rows of measurements: dicts with config, group, model, max, sq, n, seconds, evals."""
    rows = []
    for cfg in configs:
        scene = parse_scene(cfg["scene"])
        x = receiver_points(cfg)
        ml = model_light(scene.lights[0])
        group, truth_fn, runs = _runs_for(cfg, scene, ml, truth_samples, reference_samples)
        truth = truth_fn(x)
        for model, fn in runs:
            f = fn(x)
            mx, rms = _errors(f, truth)
            secs, evals = 0.0, 0
            if timing:
                count = TIME_POINTS_SAMPLED if "reference" in model else TIME_POINTS
                xt = np.tile(x, (max(1, count // len(x)), 1))
                _, secs = _timed(lambda fn=fn, xt=xt: fn(xt))
                evals = len(xt)
            rows.append({"config": cfg["name"], "group": group, "model": model, "max": mx,
                         "sq": rms * rms * len(x), "n": len(x), "seconds": secs,
                         "evals": evals})
    return rows


def table(rows) -> str:
    """Markdown table: per group and model, max and RMS error and microseconds per evaluation
    (= seconds per million evaluations)."""
    keys = []
    agg = {}
    for r in rows:
        k = (r["group"], r["model"])
        if k not in agg:
            keys.append(k)
            agg[k] = {"max": 0.0, "sq": 0.0, "n": 0, "seconds": 0.0, "evals": 0, "configs": 0}
        a = agg[k]
        a["max"] = max(a["max"], r["max"])
        a["sq"] += r["sq"]
        a["n"] += r["n"]
        a["seconds"] += r["seconds"]
        a["evals"] += r["evals"]
        a["configs"] += 1
    lines = ["| primitive / light | model | configs | max error | RMS error | s per 1e6 evals |",
             "| --- | --- | --- | --- | --- | --- |"]
    for k in keys:
        a = agg[k]
        per_million = a["seconds"] / max(a["evals"], 1) * 1e6
        lines.append(f"| {k[0]} | {k[1]} | {a['configs']} | {a['max']:.4f} | "
                     f"{np.sqrt(a['sq'] / a['n']):.4f} | {per_million:.2f} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    """``python -m softshadow_addon accuracy [--quick] [--out FILE] [--write-configs]``."""
    ap = argparse.ArgumentParser(prog="softshadow_addon accuracy")
    ap.add_argument("--quick", action="store_true", help="truth at 1024 samples, 6x6 receivers")
    ap.add_argument("--out", help="also write the table (markdown) to this file")
    ap.add_argument("--write-configs", action="store_true",
                    help="rewrite softshadow_addon/data/accuracy_configs.json from "
                         "default_configs()")
    args = ap.parse_args(argv)
    return run(quick=args.quick, out=args.out, write_configs=args.write_configs)


def run(*, quick=False, out=None, write_configs=False) -> int:
    """The body of ``main`` (also called by the package's command line)."""
    if write_configs:
        with open(CONFIGS, "w", encoding="utf-8") as fh:
            json.dump(default_configs(), fh, indent=1)
            fh.write("\n")
    configs = load_configs()
    truth = TRUTH_SAMPLES
    if quick:
        truth = 1024
        for c in configs:
            c["receiver"]["n"] = 6
    text = table(measure(configs, truth_samples=truth))
    print(text)
    if out:
        Path(out).write_text(text + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
