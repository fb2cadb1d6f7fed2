"""What the data-pass bake's render costs against a 16-sample Cycles render of the same frame,
in one process (docs/performance.md, "The data-pass render").

Run with a bpy environment from the repository root:
    .venv/bin/python docs/scripts/passes_only_bench.py [--resolution 1920x1080] [--repeats 2]
                                                       [--sample stick_figure] [--samples 16]
Builds the sample (sample_blends/make_samples.py), then, alternating, times

- the data-pass render: ``bake.passes.render_frame`` with ``passes_only`` (Depth, Position and
  Normal, one sample, no lights, no world, no bounces, written as EXRs), the scene restored
  after each (``bake.scene_state``);
- the full render: the same frame with the scene's lights and world at ``--samples`` Cycles
  samples (no denoising, no adaptive sampling), its Image written as an EXR the same way
  (``render.render_passes``);

and prints each time, the medians and their ratio (data / full). Nothing is written outside
temporary folders.
"""

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

from addon_session import build_sample, load_addon  # the folder of this script


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--resolution", default="1920x1080")
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--sample", default="stick_figure")
    ap.add_argument("--samples", type=int, default=16)
    args = ap.parse_args()
    w, h = (int(v) for v in args.resolution.split("x"))
    softshadow, user = load_addon("softshadow-passes-only-")
    import bpy  # noqa: E402  (after load_addon set the user folders)

    ops = softshadow.operators
    bake, export, render = ops.bake, ops.export, ops.render
    from softshadow.operators.bake import passes

    build_sample(args.sample)
    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y = w, h
    scene.render.resolution_percentage = 100
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = args.samples
    scene.cycles.use_denoising = False
    scene.cycles.use_adaptive_sampling = False
    vl = passes.view_layer_of(scene)
    options = bake.resolve_options(scene, engine="CYCLES", resolution=(w, h),
                                   render_samples=args.samples, passes_only=True)
    lights = export.light_objects(scene, vl)
    casters = export.shadow_casters_to_hide(scene)
    times = {"data": [], "full": []}
    for _ in range(args.repeats):
        work = Path(tempfile.mkdtemp(dir=user))
        t0 = time.perf_counter()
        with bake.scene_state(scene):
            passes.render_frame(scene, options, lights, work / "data", vl, casters)
        times["data"].append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        render.render_passes(scene, work / "full", [render.IMAGE], view_layer=vl)
        times["full"].append(time.perf_counter() - t0)
        print(f"data-pass render {times['data'][-1]:.2f} s, {args.samples}-sample render "
              f"{times['full'][-1]:.2f} s", flush=True)
    data, full = statistics.median(times["data"]), statistics.median(times["full"])
    print(f"median over {args.repeats}, {args.sample} {w}x{h}, Cycles CPU, "
          f"{bpy.app.version_string}: data-pass render {data:.2f} s, {args.samples}-sample "
          f"render {full:.2f} s, ratio {data / full:.3f} (1/{full / data:.1f})", flush=True)
    os._exit(0)


if __name__ == "__main__":
    main()
