"""Does Cycles' Soft Falloff change a point light's shadow densities? (docs/bake.md)

Run with a bpy environment from the repository root:
    .venv/bin/python docs/scripts/soft_falloff.py [--size 48] [--samples 1024] [--cases 2]
A floor, a smooth UV sphere (radius 0.6 at z = 1) and a point light; orthographic camera from
above, BOX filter of width 1, no bounces, no world. Per light placement and per Soft Falloff
setting: two renders with the ball's shadow (seeds 1, 2) and one without; density =
1 - L / L(without). Prints, over the penumbra (0.02 < density < 0.98), the two halves' noise
and the RMSE, mean and largest difference of Soft Falloff on against off. Nothing is written
outside a temporary folder.
"""

import argparse
import math
import os
import tempfile
from pathlib import Path

from addon_session import load_addon  # the folder of this script

#: (light position, light radius)
CASES = (((1.2, 0.6, 3.0), 0.8), ((1.0, 0.5, 6.0), 1.2), ((2.0, 1.0, 2.2), 0.5))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", type=int, default=48)
    ap.add_argument("--samples", type=int, default=1024)
    ap.add_argument("--cases", type=int, default=2)
    args = ap.parse_args()
    softshadow, user = load_addon("softshadow-falloff-")
    import bpy  # noqa: E402  (after load_addon set the user folders)
    import numpy as np  # noqa: E402
    render = softshadow.operators.render
    bpy.ops.wm.read_homefile(use_empty=True)
    sc = bpy.context.scene
    me = bpy.data.meshes.new("Floor")
    me.from_pydata([(-6, -6, 0), (6, -6, 0), (6, 6, 0), (-6, 6, 0)], [], [(0, 1, 2, 3)])
    sc.collection.objects.link(bpy.data.objects.new("Floor", me))
    cam = bpy.data.objects.new("Cam", bpy.data.cameras.new("Cam"))
    sc.collection.objects.link(cam)
    cam.data.type, cam.data.ortho_scale, cam.location = "ORTHO", 4.0, (0.8, 0.8, 8)
    sc.camera = cam
    bpy.ops.mesh.primitive_uv_sphere_add(segments=128, ring_count=64, radius=0.6,
                                         location=(0, 0, 1.0))
    ball = bpy.context.object
    bpy.ops.object.shade_smooth()
    data = bpy.data.lights.new("L", "POINT")
    data.energy = 500
    lamp = bpy.data.objects.new("L", data)
    sc.collection.objects.link(lamp)
    sc.render.engine, sc.world = "CYCLES", None
    cy = sc.cycles
    cy.device, cy.use_denoising, cy.use_adaptive_sampling, cy.max_bounces = "CPU", False, False, 0
    cy.pixel_filter_type, cy.filter_width, cy.samples = "BOX", 1.0, args.samples
    sc.render.resolution_x = sc.render.resolution_y = args.size
    sc.render.resolution_percentage = 100
    render.enable_passes(sc.view_layers[0], position=True, depth=True)
    out = Path(tempfile.mkdtemp(prefix="softshadow-falloff-out-"))

    def shot(seed):
        cy.seed = seed
        f = render.render_passes(sc, tempfile.mkdtemp(dir=out), [render.IMAGE, render.POSITION])
        return {k: render.read_exr(v).astype(np.float64) for k, v in f.items()}

    for location, radius in CASES[: args.cases]:
        lamp.location, data.shadow_soft_size = location, radius
        dens = {}
        for soft in (False, True):
            data.use_soft_falloff = soft
            ball.visible_shadow = True
            a, b = shot(1), shot(2)
            ball.visible_shadow = False
            c = shot(3)
            l0 = c["image"][..., :3].mean(-1)
            ok = (l0 > 1e-3) & (np.abs(c["position"][..., 2]) < 1e-3)
            dens[soft] = [np.where(ok, 1 - s["image"][..., :3].mean(-1) / np.maximum(l0, 1e-9),
                                   0.0) for s in (a, b)]
        off = (dens[False][0] + dens[False][1]) / 2
        on = (dens[True][0] + dens[True][1]) / 2
        pen = ok & (off > 0.02) & (off < 0.98)
        noise = np.sqrt(np.mean(((dens[False][0] - dens[False][1]) / 2)[pen] ** 2))
        d = (on - off)[pen]
        rmse, worst = np.sqrt(np.mean(d ** 2)), np.abs(d).max()
        print(f"light at {location}, radius {radius} ({math.dist(location, (0, 0, 0)) / radius:.1f}"
              f" radii): {pen.sum()} penumbra pixels, noise of a density {noise:.4f} (of the "
              f"difference {noise * math.sqrt(2):.4f}); on - off: RMSE "
              f"{rmse:.4f}, mean {d.mean():+.4f}, largest {worst:.4f}",
              flush=True)
    os._exit(0)


if __name__ == "__main__":
    main()
