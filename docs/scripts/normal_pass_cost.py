"""What the bake's Normal pass costs: bakes with and without normals in one process
(docs/performance.md).

Run with a bpy environment from the repository root:
    .venv/bin/python docs/scripts/normal_pass_cost.py [--resolution 320x240] [--engine CYCLES]
                                                      [--repeats 3] [--model physical]
                                                      [--samples 16] [--aa 1]
Builds sample_blends' "spheres" scene (make_samples.py) and bakes frame 1 with its render
samples, the aa, model and light samples given (a model that takes normals), alternating
normals=False and normals=True, and prints each bake's seconds (wall, bake.json's render and
bake) and the medians. Nothing is written outside temporary folders.
"""

import argparse
import os
import statistics
import tempfile
import time

from addon_session import build_sample, load_addon  # the folder of this script


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--resolution", default="320x240")
    ap.add_argument("--engine", default="CYCLES")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--model", default="physical")
    ap.add_argument("--samples", type=int, default=16)
    ap.add_argument("--aa", type=int, default=1)
    args = ap.parse_args()
    w, h = (int(v) for v in args.resolution.split("x"))
    softshadow, user = load_addon("softshadow-normals-")
    import bpy  # noqa: E402  (after load_addon set the user folders)
    bake = softshadow.operators.bake
    build_sample("spheres")
    scene = bpy.context.scene
    rows = {False: [], True: []}
    for _ in range(args.repeats):
        for normals in (False, True):
            t0 = time.perf_counter()
            m = bake.bake_scene(scene, tempfile.mkdtemp(dir=user), engine=args.engine,
                                resolution=(w, h), frames=(1, 1), aa=args.aa, normals=normals,
                                model=args.model, samples=args.samples)
            wall = time.perf_counter() - t0
            rows[normals].append((wall, m["timings_s"]["render"], m["timings_s"]["bake"]))
            print(f"normals={normals}: wall {wall:.2f} s, render {rows[normals][-1][1]:.2f} s, "
                  f"bake {rows[normals][-1][2]:.2f} s", flush=True)
    for normals, r in rows.items():
        med = [statistics.median(col) for col in zip(*r, strict=True)]
        print(f"median {args.engine} {w}x{h} aa {args.aa} normals={normals}: wall "
              f"{med[0]:.2f} s, render {med[1]:.2f} s, bake {med[2]:.2f} s (render samples "
              f"{scene.softshadow.render_samples}, model {args.model})", flush=True)
    os._exit(0)


if __name__ == "__main__":
    main()
