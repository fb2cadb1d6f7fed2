"""The picture of docs/primitives.md's "Rendered through F12": the character of
primitives_workflow.py given capsule shadows, rendered by F12 through the linked compositor.

Run with a bpy environment from the repository root:
    .venv/bin/python docs/scripts/f12_linked.py [--resolution 320x240] [--samples 16]

Builds the character (``primitives_workflow._scene``), runs Make Shadow Proxies on every part,
bakes with "Data Passes Only" on (Bake Soft Shadows, the operator, synchronously; with "Link
Compositor" on, its default, it links the bake into the scene's compositor) and writes
``bpy.ops.render.render(write_still=True)`` of the scene as ``docs/img/primitives_f12_linked.png``.
Nothing else is written outside temporary folders.
"""

import argparse
import os
import shutil
import sys
import tempfile
from pathlib import Path

from primitives_workflow import OUT, PARTS, _load_addon, _scene  # the folder of this script

NAME = "primitives_f12_linked.png"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--resolution", default="320x240")
    ap.add_argument("--samples", type=int, default=16)
    args = ap.parse_args()
    w, h = (int(v) for v in args.resolution.split("x"))
    user = _load_addon()
    import bpy

    work = Path(tempfile.mkdtemp(prefix="softshadow-f12-linked-"))
    try:
        scene = _scene(w, h, args.samples)
        for name, kind, *_ in PARTS:  # Make Shadow Proxies on every part
            part = bpy.data.objects[name]
            for o in bpy.context.view_layer.objects:
                o.select_set(False)
            part.select_set(True)
            bpy.context.view_layer.objects.active = part
            bpy.ops.softshadow.make_proxies(spheres=1 if kind == "sphere" else 0)
        scene.softshadow.output_dir = str(work / "bake")
        scene.softshadow.passes_only = True
        bpy.ops.softshadow.bake()  # Bake Soft Shadows (data passes only); it links the
        if "softshadow_link" not in scene.keys():  # compositor (Link Compositor is on)
            raise SystemExit("the UI bake did not link the compositor")
        scene.render.filepath = str(work / "f12.png")
        bpy.ops.render.render(write_still=True)   # F12, through the linked compositor
        OUT.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(work / "f12.png", OUT / NAME)
        print(f"wrote {OUT / NAME}")
    finally:
        shutil.rmtree(work, ignore_errors=True)
        shutil.rmtree(user, ignore_errors=True)
    sys.stdout.flush()
    os._exit(0)  # the bpy module's own teardown can hang once the add-on is registered


if __name__ == "__main__":
    main()
