"""The benchmark: ``python -m softshadow_addon bench [--naive] [--quick]``.

Fixed synthetic workloads (deterministic, no randomness): the positions a 1920 x 1080 pinhole
camera sees of the floor z = 0 (camera at (0, -10, 8) looking at the origin, 40 degrees vertical
field of view, every pixel hits the floor), one sphere light at (0, -4, 20) of radius 1, and
1, 10, 100 or 1000 primitives of one type (sphere, segment, triangle) on a grid 2 units above
the visible floor. Each primitive shadows about 1 % of the view (about 0.1 % for 1000
primitives, so that the total shadow area stays that of 100); the output reports the measured
mean fraction of the view one primitive shadows (``shadow/prim``, f > 0, at 480 x 270).

Columns: wall and CPU seconds of ``evaluate`` (planning included; CPU time shows how much of the
wall time was the engine's when other work shares the machine), evaluations done and pixels x
primitives, nanoseconds per evaluation done, peak memory traced by tracemalloc (numpy's buffers
included); with ``--naive`` the same workload without planning and the ratio naive / planned.
Naive runs of more than 4e6 evaluations use every k-th primitive on all pixels and
their time is scaled by the primitive count ratio (marked ``est 1/k``; naive cost is linear in
the primitives). Then the targets of docs/performance.md, each as a ratio to one numpy pass
``sqrt(x*x + y*y + z*z)`` over the same positions measured in the same process, with the stage
breakdown (stages.py) of the best run: 100 visible spheres with the default model and with
``paper``, 1000 primitives whose shadows all fall outside the view, the 100 spheres plus those
1000, segments and triangles against spheres in the same layout (480 x 270), issue 11's two
ratios measured in one process (``irradiance_ratios``: the cosine-weighted ``physical`` with the
floor's normals against the unweighted one, target <= 1.5x; a rotated, tilted 4:1 rectangle
area light against the sphere light for the same 100 spheres, both with normals, target <= 2x),
and the peak resident memory of a 3840 x 2160 evaluation with 1000 primitives in a fresh
process.
"""

from __future__ import annotations

import json
import resource
import subprocess
import sys
import time
import tracemalloc

import numpy as np

from .evaluate import DEFAULT_MODEL, evaluate_detailed
from .scene import parse_scene
from .types import Scene

LIGHT = {"name": "Key", "type": "sphere", "position": [0.0, -4.0, 20.0], "radius": 1.0}
CAMERA = np.array([0.0, -10.0, 8.0])
FOV_Y = np.radians(40.0)
NAIVE_LIMIT = 4e6  # naive runs above this many evaluations are estimated (see _naive)
REFERENCE_SAMPLES = 4


def floor_points(width: int = 1920, height: int = 1080) -> np.ndarray:
    """(height, width, 3) world positions of the floor z = 0 seen by the benchmark camera."""
    fwd = -CAMERA / np.linalg.norm(CAMERA)
    right = np.cross(fwd, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, fwd)
    half_h = np.tan(FOV_Y / 2)
    half_w = half_h * width / height
    u = (np.arange(width) + 0.5) / width * 2 - 1
    v = 1 - (np.arange(height) + 0.5) / height * 2
    rays = (fwd[None, None, :] + u[None, :, None] * half_w * right
            + v[:, None, None] * half_h * up)
    t = -CAMERA[2] / rays[..., 2]
    return CAMERA + t[..., None] * rays


def _grid(count: int, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """``count`` (x, y) positions on a regular grid inside the rectangle lo..hi."""
    side = int(np.ceil(np.sqrt(count)))
    xs = lo[0] + (np.arange(side) + 0.5) / side * (hi[0] - lo[0])
    ys = lo[1] + (np.arange(side) + 0.5) / side * (hi[1] - lo[1])
    gx, gy = np.meshgrid(xs, ys)
    return np.stack([gx.ravel(), gy.ravel()], axis=1)[:count]


def _primitive(kind: str, x: float, y: float, z: float, r: float) -> dict:
    table = {
        "sphere": lambda: {"type": "sphere", "center": [x, y, z], "radius": r},
        "segment": lambda: {"type": "segment", "p": [x - r, y, z], "q": [x + r, y, z],
                            "radius_p": 0.6 * r, "radius_q": 0.6 * r},
        "triangle": lambda: {"type": "triangle",
                             "vertices": [[x - r, y - 0.6 * r, z], [x + r, y - 0.6 * r, z],
                                          [x, y + 1.1 * r, z]],
                             "radii": [0.3 * r, 0.3 * r, 0.3 * r]},
    }
    return table[kind]()


def visible_scene(kind: str, count: int, hidden: int = 0) -> dict:
    """The workload scene: ``count`` primitives over the view, ``hidden`` behind the camera."""
    radius = 0.9 * np.sqrt(min(1.0, 100.0 / count))
    spots = _grid(count, np.array([-7.0, -3.0]), np.array([7.0, 10.0]))
    prims = [_primitive(kind, float(px), float(py), 2.0, float(radius)) for px, py in spots]
    for px, py in _grid(hidden, np.array([-20.0, -40.0]), np.array([20.0, -16.0])):
        prims.append(_primitive(kind, float(px), float(py), 2.0, 0.3))
    return {"format": "softshadow-scene", "version": 1, "lights": [LIGHT], "primitives": prims}


def _run(scene, points, model, plan, trace=True):
    """(result, (wall s, cpu s), traced peak bytes) of one evaluate call."""
    samples = REFERENCE_SAMPLES if model == "reference" else 64
    if trace:
        tracemalloc.start()
    start, cpu = time.perf_counter(), time.process_time()
    result = evaluate_detailed(scene, points, model=model, samples=samples, plan=plan)
    seconds = (time.perf_counter() - start, time.process_time() - cpu)
    peak = tracemalloc.get_traced_memory()[1] if trace else 0
    if trace:
        tracemalloc.stop()
    return result, seconds, peak


def _naive(scene, points, model):
    """Naive wall seconds and the scale k: runs of more than NAIVE_LIMIT evaluations use every
    k-th primitive on all pixels (naive cost is linear in the primitives) and are scaled by k."""
    flat = points.reshape(-1, 3)
    prims = scene.primitives
    k = max(1, min(len(prims), int(np.ceil(len(flat) * len(prims) / NAIVE_LIMIT))))
    part = Scene(lights=scene.lights, primitives=prims[::k], groups=scene.groups,
                 combine=scene.combine)
    _result, seconds, _peak = _run(part, flat, model, plan=False, trace=False)
    return seconds[0] * len(prims) / len(part.primitives), k


def _best_of(repeats, scene, points, model):
    """The run with the least wall time of ``repeats`` (untraced: peak reported as 0)."""
    runs = [_run(scene, points, model, plan=True, trace=False) for _ in range(repeats)]
    return min(runs, key=lambda run: run[1][0])


def _row(label, result, seconds, peak, naive=None) -> str:
    st = result.stats
    done, full = st["evaluations"], st["evaluations_naive"]
    wall, cpu = seconds
    ns = 1e9 * wall / done if done else 0.0
    text = (f"{label:<26} {wall:7.3f} s (cpu {cpu:7.3f})  evals {done:>11,} / {full:>13,}  "
            f"{ns:7.0f} ns/eval  peak {peak / 2**20:6.1f} MiB")
    if naive is not None:
        naive_s, k = naive
        mark = f" est 1/{k}" if k > 1 else ""
        text += f"  naive {naive_s:8.2f} s{mark}  ratio {naive_s / wall:6.1f}x"
    return text


def footprint(kind: str, count: int, model: str) -> float:
    """Mean fraction of the view (480 x 270) shadowed (f > 0) by one primitive of the workload,
    over up to 10 of its primitives evaluated alone."""
    points = floor_points(480, 270)
    prims = visible_scene(kind, count)["primitives"]
    picks = prims[:: max(1, len(prims) // 10)][:10]
    fractions = []
    for prim in picks:
        scene = parse_scene({**visible_scene(kind, 1), "primitives": [prim]})
        samples = REFERENCE_SAMPLES if model == "reference" else 64
        result = evaluate_detailed(scene, points, model=model, samples=samples)
        fractions.append(float((result.densities > 0).mean()))
    return float(np.mean(fractions))


def _models():
    from .models import MODELS

    return sorted(MODELS)


def bake_peak_rss(width: int, height: int, count: int, model: str) -> tuple[float, float]:
    """(seconds, peak resident MiB) of one evaluation in a fresh Python process."""
    code = (
        "import json, resource, sys, time\n"
        "from softshadow_addon.bench import floor_points, visible_scene\n"
        "from softshadow_addon import parse_scene, evaluate\n"
        f"s = parse_scene(visible_scene('sphere', {count}))\n"
        f"p = floor_points({width}, {height}).astype('float32')\n"
        "t = time.perf_counter()\n"
        f"evaluate(s, p, model={model!r})\n"
        "t = time.perf_counter() - t\n"
        "print(json.dumps([t, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024]))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    seconds, mib = json.loads(out.stdout.strip().splitlines()[-1])
    return seconds, mib


def main(naive: bool = False, quick: bool = False, models=None, parts=("table", "targets")) -> int:
    """Print the benchmark (``parts``: "table" and/or "targets"; ``models``: the table's models,
    default all); returns 0."""
    width, height = (480, 270) if quick else (1920, 1080)
    points = floor_points(width, height)
    if "targets" in parts:
        _targets(points, width, height, quick)
    if "table" in parts:
        _table(points, width, height, quick, naive, models or _models())
    if "combine" in parts:
        print_combine_accuracy(samples=1024 if quick else 4096)
    print(f"this process peak resident: "
          f"{resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MiB")
    return 0


def _table(points, width, height, quick, naive, models):
    counts = (1, 10, 100) if quick else (1, 10, 100, 1000)
    print(f"softshadow bench: {width}x{height} floor positions, one sphere light "
          f"(radius 1), models {', '.join(models)} (reference with {REFERENCE_SAMPLES} samples)")
    for model in models:
        for kind in ("sphere", "segment", "triangle"):
            for count in counts:
                if model == "reference" and count > 100:
                    continue
                scene = parse_scene(visible_scene(kind, count))
                result, seconds, peak = _run(scene, points, model, plan=True)
                row = _row(f"{model} {kind} x{count}", result, seconds, peak,
                           _naive(scene, points, model) if naive else None)
                print(f"{row}  shadow/prim {100 * footprint(kind, count, model):.2f} %",
                      flush=True)


def numpy_pass(points: np.ndarray, repeats: int = 5) -> float:
    """Best wall seconds of one numpy pass ``sqrt(x*x + y*y + z*z)`` over ``points`` (..., 3):
    the yardstick of the targets' ratios (measured in the same process as what it divides)."""
    x, y, z = points[..., 0], points[..., 1], points[..., 2]
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        np.sqrt(x * x + y * y + z * z)
        best = min(best, time.perf_counter() - start)
    return best


def culled_scene(count: int = 1000) -> dict:
    """``count`` primitives whose shadows all fall outside the view (the all-culled frame)."""
    scene = visible_scene("sphere", 1, hidden=count)
    scene["primitives"] = scene["primitives"][1:]
    return scene


def _stage_line(result, unit: float) -> str:
    """The stage breakdown of a profiled run, in numpy passes (stages.py)."""
    seconds = result.stats["stage_seconds"]
    return "    stages (numpy passes): " + "  ".join(
        f"{name} {t / unit:.1f}" for name, t in seconds.items() if t > 0)


def _profiled(repeats, scene, points, model):
    """The best of ``repeats`` profiled, untraced runs: (result, (wall, cpu))."""
    samples = REFERENCE_SAMPLES if model == "reference" else 64
    best = None
    for _ in range(repeats):
        start, cpu = time.perf_counter(), time.process_time()
        result = evaluate_detailed(scene, points, model=model, samples=samples, profile=True)
        seconds = (time.perf_counter() - start, time.process_time() - cpu)
        if best is None or seconds[0] < best[1][0]:
            best = (result, seconds)
    return best


def _targets(points, width, height, quick):
    """The targets of docs/performance.md, each as a ratio to one numpy pass over the same
    positions measured in this process, with the stage breakdown of the best run."""
    models = _models()
    target_model = DEFAULT_MODEL if DEFAULT_MODEL in models else models[0]
    unit = numpy_pass(points)
    print(f"targets ({width}x{height}, best of 3, untraced; one numpy pass sqrt(x*x + y*y + z*z) "
          f"over the positions: {1e3 * unit:.1f} ms):")
    base = parse_scene(visible_scene("sphere", 100))
    rows = {}
    for label, scene, model in (
            (f"100 visible spheres, {target_model}", base, target_model),
            ("100 visible spheres, paper", base, "paper"),
            ("1000 primitives, all culled", parse_scene(culled_scene()), target_model)):
        result, seconds = _profiled(3, scene, points, model)
        rows[label] = (result, seconds)
        print(f"{_row(label, result, seconds, 0)}  = {seconds[0] / unit:5.1f} numpy passes")
        print(_stage_line(result, unit))
    crowd = parse_scene(visible_scene("sphere", 100, hidden=1000))
    r1, t1 = rows[f"100 visible spheres, {target_model}"]
    r2, t2 = _profiled(3, crowd, points, target_model)
    print(_row("+1000 outside the view", r2, t2, 0, _naive(crowd, points, target_model))
          + f"  added {100 * (t2[0] - t1[0]) / t1[0]:+.1f} % (cpu "
            f"{100 * (t2[1] - t1[1]) / t1[1]:+.1f} %)  max diff "
            f"{np.abs(r1.densities - r2.densities).max():.1e}")
    _kinds(target_model)
    irradiance_ratios(points, unit)
    world_cost(floor_points(480, 270))
    if not quick:
        seconds, mib = bake_peak_rss(3840, 2160, 1000, target_model)
        print(f"3840x2160, 1000 spheres: {seconds:.2f} s, peak resident {mib:.0f} MiB "
              f"(fresh process, float32 positions in)")


def _kinds(model: str, count: int = 100, width: int = 480, height: int = 270) -> None:
    """Segments and triangles against spheres: the same layout and pixel count, ratio of times."""
    points = floor_points(width, height)
    unit = numpy_pass(points)
    times = {}
    for kind in ("sphere", "segment", "triangle"):
        result, seconds = _profiled(3 if kind == "sphere" else 1,
                                    parse_scene(visible_scene(kind, count)), points, model)
        times[kind] = seconds[0]
        print(f"{_row(f'{count} {kind}s {width}x{height}', result, seconds, 0)}  = "
              f"{seconds[0] / unit:6.1f} numpy passes, {seconds[0] / times['sphere']:5.1f}x "
              "the spheres")
        print(_stage_line(result, unit))


# ---- normals: the cosine weighting and area lights (issue 11) -------------------------------

#: the area light of the area-light ratio: a 4:1 rectangle, rotated and tilted, at LIGHT's place
AREA_LIGHT = {"name": "Panel", "type": "area", "position": LIGHT["position"],
              "direction": [0.0, 0.25, -1.0], "shape": "RECTANGLE", "size": 3.2, "size_y": 0.8,
              "tangent": [1.0, 1.0, 0.0]}
#: targets of issue 11: cosine-weighted / unweighted, area light / sphere light (with normals)
COSINE_TARGET = 1.5
AREA_TARGET = 2.0


#: runs per configuration of the cost ratios: a best of 3 moved the ratios by +-0.1 between
#: runs on a quiet 2-core machine (the solid-angle run alone by 15 %), a best of 5 by less
RATIO_REPEATS = 5


def irradiance_ratios(points: np.ndarray, unit: float, model: str = DEFAULT_MODEL) -> dict:
    """Issue 11's two ratios, measured here in one process on the 100 visible spheres:
    ``physical`` with the floor's normals (+z, the irradiance fraction) against without (the
    solid-angle fraction), and the rotated, tilted 4:1 rectangle ``AREA_LIGHT`` against the
    sphere light, both with normals. The ratios are of CPU seconds (the engine is one thread:
    its CPU time is its own work, whatever else loads the machine), each the best of
    RATIO_REPEATS interleaved runs. Printed; returns {name: ratio}."""
    normals = np.broadcast_to(np.array([0.0, 0.0, 1.0]), points.shape)
    base = visible_scene("sphere", 100)
    sphere = parse_scene(base)
    panel = parse_scene({**base, "version": 2, "lights": [AREA_LIGHT]})
    configs = (("solid angle", sphere, None), ("cosine-weighted", sphere, normals),
               ("area light, cosine-weighted", panel, normals))
    runs = {}
    for _ in range(RATIO_REPEATS):  # interleaved, so that the machine's load hits all alike
        for label, scene, n in configs:
            start, cpu = time.perf_counter(), time.process_time()
            result = evaluate_detailed(scene, points, model=model, normals=n, profile=True)
            seconds = (time.perf_counter() - start, time.process_time() - cpu)
            if label not in runs or seconds[1] < runs[label][1][1]:
                runs[label] = (result, seconds)
    for label, (result, (wall, cpu)) in runs.items():
        print(f"  100 spheres, {label}: {wall:.3f} s wall, {cpu:.3f} s cpu = "
              f"{wall / unit:.1f} numpy passes")
        print(_stage_line(result, unit))
    ratios = {"cosine / solid angle": (runs["cosine-weighted"][1][1]
                                       / runs["solid angle"][1][1]),
              "area / sphere light": (runs["area light, cosine-weighted"][1][1]
                                      / runs["cosine-weighted"][1][1])}
    for (name, ratio), target in zip(ratios.items(), (COSINE_TARGET, AREA_TARGET), strict=True):
        print(f"  {name}: {ratio:.2f}x cpu (target <= {target}x)")
    return ratios


# ---- which union combine is closer to the truth ---------------------------------------------

COMBINE_CASES = {
    # name -> two spheres (center, radius) under the sphere light (0, 0, 10) of radius 1
    "separated (gap 0.2)": (((-0.6, 0.0, 3.0), 0.5), ((0.6, 0.0, 3.0), 0.5)),
    "overlapping (half)": (((-0.25, 0.0, 3.0), 0.5), ((0.25, 0.0, 3.0), 0.5)),
    "stacked on the axis": (((0.0, 0.0, 3.0), 0.5), ((0.0, 0.0, 5.0), 0.4)),
    "far apart (gap 2)": (((-1.5, 0.0, 3.0), 0.5), ((1.5, 0.0, 3.0), 0.5)),
}


def combine_accuracy(model: str = "physical", samples: int = 4096) -> list[dict]:
    """Max and RMS error of each union combine (``max``, ``multiply`` and a clamped sum) of
    ``model``'s per-primitive densities against ``reference``'s joint union (``samples`` rays).

    Receivers: a 201 x 201 grid of the floor z = 0 over [-3, 3]^2; errors over the points where
    the reference or any combine is > 0.
    """
    from . import compose
    from .lights import model_light
    from .models import MODELS
    from .types import Light, Primitive

    light = model_light(Light(name="Key", type="sphere", position=np.array([0.0, 0.0, 10.0]),
                              radius=1.0))
    g = np.linspace(-3.0, 3.0, 201)
    gx, gy = np.meshgrid(g, g)
    x = np.stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)], axis=1)
    rows = []
    for name, balls in COMBINE_CASES.items():
        prims = [Primitive("sphere", np.array([c]), np.array([r]), np.array([2 * r]))
                 for c, r in balls]
        fs = [MODELS[model].density(p, light, x, samples=samples) for p in prims]
        truth = MODELS["reference"].joint_density(prims, light, x, samples=samples, blend=None)
        combos = {"max": compose.fold("max", fs), "multiply": compose.fold("multiply", fs),
                  "sum": compose.fold("sum", fs)}
        where = (truth > 0) | np.any([c > 0 for c in combos.values()], axis=0)
        for combo, f in combos.items():
            err = (f - truth)[where]
            rows.append({"case": name, "combine": combo, "max": float(np.abs(err).max()),
                         "rms": float(np.sqrt(np.mean(err * err)))})
    return rows


def print_combine_accuracy(model: str = "physical", samples: int = 4096) -> None:
    print(f"union combines of {model} against reference ({samples} samples), two spheres, "
          f"sphere light r = 1 at height 10, floor grid 201 x 201 over [-3, 3]^2")
    for row in combine_accuracy(model, samples):
        print(f"{row['case']:<22} {row['combine']:<9} max {row['max']:.4f}  rms {row['rms']:.4f}")


# ---- the world as a light (issue 15) ---------------------------------------------------------

#: the target of issue 15: the world's cost per pixel at most this times a sphere light's
WORLD_TARGET = 3.0


def world_cost(points: np.ndarray, model: str = DEFAULT_MODEL) -> dict:
    """The world's cost per pixel against the sphere light's, on the 100 visible spheres with
    the floor's normals (+z): ``world_eval.evaluate_world`` with a uniform world, the same with
    the world disabled (it must cost nothing), and ``evaluate`` of the sphere light (the
    cosine-weighted ``physical``). CPU seconds, best of RATIO_REPEATS interleaved. Printed;
    returns {name: ns per pixel}."""
    from .world_eval import evaluate_world

    normals = np.broadcast_to(np.array([0.0, 0.0, 1.0]), points.shape)
    base = {**visible_scene("sphere", 100), "version": 2}
    world = {"version": 1, "type": "uniform", "color": [1.0, 1.0, 1.0]}
    lit = parse_scene({**base, "world": world})
    off = parse_scene({**base, "world": {**world, "enabled": False}})
    runs = (("sphere light", lambda: evaluate_detailed(lit, points, model=model,
                                                       normals=normals)),
            ("world", lambda: evaluate_world(lit, points, normals)),
            ("world disabled", lambda: evaluate_world(off, points, normals)))
    best = {}
    for _ in range(RATIO_REPEATS):
        for label, call in runs:
            cpu = time.process_time()
            call()
            best[label] = min(best.get(label, np.inf), time.process_time() - cpu)
    pixels = points.size // 3
    ns = {label: 1e9 * seconds / pixels for label, seconds in best.items()}
    print(f"  world (uniform, 100 spheres, normals +z): {ns['world']:.0f} ns/pixel cpu, sphere "
          f"light {ns['sphere light']:.0f} ns/pixel = {ns['world'] / ns['sphere light']:.2f}x "
          f"(target <= {WORLD_TARGET}x); world disabled {ns['world disabled']:.1f} ns/pixel")
    return ns
