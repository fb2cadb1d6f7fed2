"""Planned against naive evaluation on the crowd sample's real Position pass (docs/performance.md).

Run with a bpy environment from the repository root:
    .venv/bin/python docs/scripts/crowd_bench.py [--resolution 320x240] [--models physical,paper]
Bakes sample_blends/crowd.blend once at the resolution (Cycles, 1 sample) to get its positions,
then times the engine on them with planning on and off (best of 3 planned, 1 naive) and prints
seconds, the ratio and the largest difference. Nothing is written outside a temporary folder.
"""

import argparse
import os
import sys
import time

from addon_session import REPO, load_addon  # the folder of this script


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--resolution", default="320x240")
    ap.add_argument("--models", default="physical,paper")
    args = ap.parse_args()
    w, h = (int(v) for v in args.resolution.split("x"))
    softshadow, user = load_addon("softshadow-bench-")
    import bpy  # noqa: E402  (after load_addon set the user folders)
    import numpy as np  # noqa: E402
    import softshadow.softshadow_addon as engine  # noqa: E402

    ops = softshadow.operators
    bpy.ops.wm.open_mainfile(filepath=str(REPO / "sample_blends" / "crowd.blend"),
                             load_ui=False, use_scripts=False)
    scene = bpy.context.scene
    desc = ops.export.scene_description(scene, bpy.context.evaluated_depsgraph_get())
    report = ops.bake.bake_scene(scene, user / "bake", engine="CYCLES", resolution=(w, h),
                                 render_samples=1)
    pos = ops.render.read_exr(user / "bake" / report["frames"][0]["position"])
    points = pos[pos[..., 3] > 0.5][:, :3].astype(np.float64)
    sc = engine.parse_scene(desc)
    print(f"crowd.blend: {len(sc.primitives)} primitives, {len(sc.lights)} light(s), "
          f"{w}x{h}, {len(points)} receiver pixels")
    for model in args.models.split(","):
        best = np.inf
        for _ in range(3):
            t0 = time.perf_counter()
            planned = engine.evaluate(sc, points, model=model, plan=True)
            best = min(best, time.perf_counter() - t0)
        t0 = time.perf_counter()
        naive = engine.evaluate(sc, points, model=model, plan=False)
        t_naive = time.perf_counter() - t0
        print(f"{model:14s} planned {best:8.3f} s  naive {t_naive:8.3f} s  "
              f"ratio {t_naive / best:7.1f}x  max diff {np.abs(planned - naive).max():.1e}")
    sys.stdout.flush()
    os._exit(0)  # bpy 4.2/4.5 can crash or hang at exit with registered poll properties


if __name__ == "__main__":
    main()
