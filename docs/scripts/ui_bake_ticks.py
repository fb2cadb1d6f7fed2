"""The UI bake's timer ticks on 1000 sphere primitives (docs/primitives.md, "The UI bake").

Run with a bpy environment from the repository root:
    .venv/bin/python docs/scripts/ui_bake_ticks.py [--resolution 320x240] [--render-samples 16]
Builds the scene of tests/blender/test_ui_bake_steps.py (a floor, a camera, one point light,
1000 sphere primitives in a 40 x 25 grid), then ticks ``ChildBake`` as the modal operator does
(one ``tick()`` per 0.05 s timer) and prints, per phase, the ticks and the longest one (the
last phase links the compositor, as the operator does when the bake finishes), the longest of
all and the whole bake's wall time. Nothing is written outside a temporary folder.
"""

import argparse
import os
import sys
import time

from addon_session import REPO, load_addon  # the folder of this script

TIMER_S = 0.05


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--resolution", default="320x240")
    ap.add_argument("--render-samples", type=int, default=16)
    args = ap.parse_args()
    w, h = (int(v) for v in args.resolution.split("x"))
    softshadow, user = load_addon("softshadow-ui-ticks-")
    import bpy  # noqa: E402  (after load_addon set the user folders)

    sys.path.insert(0, str(REPO / "tests" / "blender"))
    from test_ui_bake_steps import thousand_primitives  # noqa: E402

    bpy.ops.wm.read_homefile(use_empty=True)
    scene = thousand_primitives(w, h)
    bpy.context.view_layer.update()  # as in the UI, where every redraw evaluates the edits
    job = softshadow.operators.bake.child_bake.ChildBake(
        scene, user / "bake", frames=(1, 1), render_samples=args.render_samples)
    ticks, start = [], time.perf_counter()
    while True:
        phase = job.phase
        t0 = time.perf_counter()
        step = job.tick()
        ticks.append((phase, time.perf_counter() - t0))
        if step is None:
            break
        time.sleep(TIMER_S)
    wall = time.perf_counter() - start
    t0 = time.perf_counter()  # the modal operator's last tick also links the compositor
    linked = softshadow.operators.compositor_link.link_after_bake(scene, job.out_dir,
                                                                  job.manifest)
    ticks.append(("link", time.perf_counter() - t0))
    entry = job.manifest["frames"][0]
    print(f"{w}x{h}, {entry['stats']['primitives']} primitives, render samples "
          f"{args.render_samples}: bake {wall:.1f} s in the child (render "
          f"{entry['timings_s']['render']:.2f} s, engine {entry['timings_s']['bake']:.2f} s, "
          f"composite {entry['timings_s']['composite']:.2f} s)")
    for phase in dict.fromkeys(p for p, _s in ticks):
        mine = [s for p, s in ticks if p == phase]
        print(f"  {phase:6s} {len(mine):5d} tick(s), longest {max(mine) * 1000:7.1f} ms")
    print(f"  ({linked})")
    print(f"  all    {len(ticks):5d} tick(s), longest {max(s for _p, s in ticks) * 1000:7.1f} ms")
    sys.stdout.flush()
    os._exit(0)  # bpy's own teardown at exit can crash (4.2) or hang (4.5)


if __name__ == "__main__":
    main()
