"""The pictures of docs/primitives.md: a character given capsule shadows the way an artist does it.

Run with a bpy environment from the repository root:
    .venv/bin/python docs/scripts/primitives_workflow.py [--resolution 320x240] [--samples 16]

Builds a small character of mesh parts (torso, head, arms, legs) on a floor under a big point
light, and writes into docs/img/:

- ``primitives_f12.png``: the plain F12 render (``bpy.ops.render.render``), Cycles' own shadows
  of the meshes;
- ``primitives_capsule_shadows.png``: after Make Shadow Proxies on every part (each gets a
  capsule, the head a sphere too) and Bake Soft Shadows (the operator, synchronously): the
  bake's composite, where the capsules' soft shadows replace the meshes' own and no stand-in
  is seen.

Nothing else is written outside temporary folders.
"""

import argparse
import math
import os
import shutil
import sys
import tempfile
from pathlib import Path

from addon_session import REPO, load_addon  # the folder of this script

OUT = REPO / "docs" / "img"

#: (name, kind, location, rotation (x, y, z radians), radius, depth): the character's parts
PARTS = (
    ("Torso", "cylinder", (0.0, 0.0, 1.25), (0.0, 0.0, 0.0), 0.26, 0.8),
    ("Head", "sphere", (0.0, 0.0, 1.92), (0.0, 0.0, 0.0), 0.2, 0.0),
    ("Arm.L", "cylinder", (0.5, 0.0, 1.3), (0.0, math.radians(35), 0.0), 0.08, 0.75),
    ("Arm.R", "cylinder", (-0.5, 0.0, 1.3), (0.0, math.radians(-35), 0.0), 0.08, 0.75),
    ("Leg.L", "cylinder", (0.14, 0.0, 0.45), (0.0, math.radians(5), 0.0), 0.1, 0.9),
    ("Leg.R", "cylinder", (-0.14, 0.0, 0.45), (0.0, math.radians(-5), 0.0), 0.1, 0.9),
)


def _load_addon():
    return load_addon("softshadow-workflow-")[1]


def _scene(width, height, samples):
    import bpy

    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    bpy.ops.mesh.primitive_plane_add(size=12)
    floor = bpy.context.active_object
    floor.name = "Floor"
    for name, kind, loc, rot, radius, depth in PARTS:
        if kind == "cylinder":
            bpy.ops.mesh.primitive_cylinder_add(radius=radius, depth=depth, location=loc,
                                                rotation=rot, vertices=24)
        else:
            bpy.ops.mesh.primitive_uv_sphere_add(radius=radius, location=loc)
        bpy.context.active_object.name = name
    light = bpy.data.lights.new("Key", "POINT")
    light.energy, light.shadow_soft_size = 900.0, 0.9
    light.softshadow.enabled = True
    lamp = bpy.data.objects.new("Key", light)
    lamp.location = (1.6, -1.2, 4.2)
    scene.collection.objects.link(lamp)
    cam = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    cam.location, cam.rotation_euler = (0.0, -6.0, 3.0), (math.radians(70), 0.0, 0.0)
    scene.collection.objects.link(cam)
    scene.camera = cam
    world = bpy.data.worlds.new("World")
    world.color = (0.05, 0.05, 0.06)
    scene.world = world
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = samples
    scene.cycles.use_denoising = False
    scene.render.resolution_x, scene.render.resolution_y = width, height
    scene.render.resolution_percentage = 100
    return scene


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--resolution", default="320x240")
    ap.add_argument("--samples", type=int, default=16)
    args = ap.parse_args()
    w, h = (int(v) for v in args.resolution.split("x"))
    user = _load_addon()
    import bpy

    work = Path(tempfile.mkdtemp(prefix="softshadow-workflow-out-"))
    try:
        scene = _scene(w, h, args.samples)
        scene.render.filepath = str(work / "f12.png")
        bpy.ops.render.render(write_still=True)  # F12
        OUT.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(work / "f12.png", OUT / "primitives_f12.png")

        for name, kind, *_ in PARTS:  # the artist: Make Shadow Proxies on every part
            part = bpy.data.objects[name]
            for o in bpy.context.view_layer.objects:
                o.select_set(False)
            part.select_set(True)
            bpy.context.view_layer.objects.active = part
            bpy.ops.softshadow.make_proxies(spheres=1 if kind == "sphere" else 0)
        scene.softshadow.output_dir = str(work / "bake")
        scene.softshadow.render_samples = args.samples
        bpy.ops.softshadow.bake()  # Bake Soft Shadows
        shutil.copyfile(work / "bake" / "composite_0001.png",
                        OUT / "primitives_capsule_shadows.png")
        print(f"wrote {OUT / 'primitives_f12.png'} and {OUT / 'primitives_capsule_shadows.png'}")
    finally:
        shutil.rmtree(work, ignore_errors=True)
        shutil.rmtree(user, ignore_errors=True)
    sys.stdout.flush()
    os._exit(0)  # the bpy module's own teardown can hang once the add-on is registered


if __name__ == "__main__":
    main()
