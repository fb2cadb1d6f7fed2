"""Every fixed cost of one bake frame, measured in one process (docs/performance.md, "Fixed
costs").

Run with a bpy environment from the repository root:
    .venv/bin/python docs/scripts/fixed_costs.py [--resolutions 320x240,1920x1080]
        [--repeats 2] [--sample spheres] [--render-samples 16] [--model physical]
        [--compose numpy,nodes]

Builds the sample (sample_blends/make_samples.py) and bakes its current frame with Cycles
(``bake.bake_scene``), ``--repeats`` times per resolution and composite path, alternating.
Each bake's time is split by wrapping the functions that do the work (the wrappers only time;
nested calls are listed apart, not subtracted):

- ``render``: ``render.render_passes`` (Blender's render call, including the File Output node
  writing each pass as an EXR: Blender does both in one call);
- ``read EXR``: ``render.read_exr`` (load an EXR into an image datablock, copy its pixels out);
- ``write EXR``: ``render.write_exrs`` (arrays into image datablocks, a compositor run writing
  them), and within it ``images from arrays`` (``render.temporary_images``, every caller);
- ``composite``: ``compositor.composite`` (the composite EXR and PNG), whichever path; with
  ``numpy`` it also writes the densities (``write EXR in composite``, part of ``composite``);
- ``evaluate``: the engine's densities (``bake.frame._evaluate``);
- ``total``: the whole ``bake_scene`` call; ``other``: total minus render, read, write,
  composite and evaluate (options, manifest, moving files).

``--compose``: ``nodes`` runs the "Soft Shadows" node group in the compositor (as before
issue 12), ``numpy`` the numpy composite (``compositor.COMPOSE``). Prints one line per bake and
the medians per (resolution, compose). Nothing is written outside temporary folders.
"""

import argparse
import os
import statistics
import tempfile
import time
from collections import defaultdict
from contextlib import contextmanager
from pathlib import Path

from addon_session import build_sample, load_addon  # the folder of this script

PARTS = ("render", "read EXR", "write EXR", "images from arrays", "composite",
         "write EXR in composite", "evaluate")
NESTED = ("images from arrays", "write EXR in composite")  # parts of other parts


def _timed(table, part, fn, inside=None):
    """``fn`` timed into ``table[part]``; while ``inside`` (a one-item list) holds a name, into
    ``table[part + " in " + name]`` instead (a call nested in another timed one)."""
    def wrapper(*args, **kwargs):
        t0 = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            key = part if not inside or not inside[0] else f"{part} in {inside[0]}"
            table[key] += time.perf_counter() - t0
    return wrapper


def _marking(inside, name, fn):
    def wrapper(*args, **kwargs):
        inside[0] = name
        try:
            return fn(*args, **kwargs)
        finally:
            inside[0] = None
    return wrapper


def _timed_cm(table, part, cm):
    @contextmanager
    def wrapper(*args, **kwargs):
        t0 = time.perf_counter()
        with cm(*args, **kwargs) as value:
            table[part] += time.perf_counter() - t0
            yield value
    return wrapper


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--resolutions", default="320x240,1920x1080")
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--sample", default="spheres")
    ap.add_argument("--render-samples", type=int, default=16)
    ap.add_argument("--model", default="physical")
    ap.add_argument("--compose", default="nodes,numpy")
    args = ap.parse_args()
    softshadow, user = load_addon("softshadow-fixed-costs-")
    import bpy  # noqa: E402  (after load_addon set the user folders)

    ops = softshadow.operators
    bake, render, compositor = ops.bake, ops.render, ops.compositor
    from softshadow.operators.bake import frame as bake_frame

    build_sample(args.sample)
    scene = bpy.context.scene
    scene.cycles.device = "CPU"
    table = defaultdict(float)
    render.render_passes = _timed(table, "render", render.render_passes)
    render.read_exr = _timed(table, "read EXR", render.read_exr)
    inside = [None]
    render.write_exrs = _timed(table, "write EXR", render.write_exrs, inside)
    render.temporary_images = _timed_cm(table, "images from arrays", render.temporary_images)
    bake_frame._evaluate = _timed(table, "evaluate", bake_frame._evaluate)
    composite = compositor.composite
    compositor.composite = _timed(table, "composite", _marking(inside, "composite", composite))
    resolutions = [tuple(int(v) for v in r.split("x")) for r in args.resolutions.split(",")]
    composes = [c.strip() for c in args.compose.split(",") if c.strip()]
    results = defaultdict(list)
    frame = scene.frame_current
    bake.bake_scene(scene, str(Path(tempfile.mkdtemp(dir=user))), engine="CYCLES",
                    model=args.model, resolution=(32, 24), frames=(frame, frame),
                    render_samples=1)  # warm-up: kernels loaded, scene built once
    for _ in range(args.repeats):
        for res in resolutions:
            for how in composes:
                compositor.COMPOSE = how
                table.clear()
                out = Path(tempfile.mkdtemp(dir=user))
                t0 = time.perf_counter()
                bake.bake_scene(scene, str(out), engine="CYCLES", model=args.model,
                                resolution=res, frames=(frame, frame),
                                render_samples=args.render_samples)
                parts = dict(table, total=time.perf_counter() - t0)
                parts["other"] = parts["total"] - sum(
                    parts.get(p, 0.0) for p in PARTS if p not in NESTED)
                results[(res, how)].append(parts)
                print(f"{res[0]}x{res[1]} compose={how}: " + ", ".join(
                    f"{k} {v:.3f}" for k, v in parts.items()), flush=True)
    print(f"medians over {args.repeats}, {args.sample}, {args.model}, "
          f"{args.render_samples} render samples, Cycles CPU, {bpy.app.version_string}, "
          f"load average {os.getloadavg()[0]:.1f}:")
    keys = ("total",) + PARTS + ("other",)
    print("| resolution | compose | " + " | ".join(f"{k} s" for k in keys) + " |")
    print("| --- | --- | " + " | ".join("---" for _ in keys) + " |")
    for (res, how), runs in results.items():
        cells = [f"{statistics.median(r.get(k, 0.0) for r in runs):.3f}" for k in keys]
        print(f"| {res[0]}x{res[1]} | {how} | " + " | ".join(cells) + " |", flush=True)
    os._exit(0)


if __name__ == "__main__":
    main()
