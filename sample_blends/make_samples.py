"""Make the sample .blend files of softshadow (run with a bpy Python; save them from bpy 4.2).

    .venvs/blender-4.2/bin/python sample_blends/make_samples.py [--out DIR] [NAME ...]

writes ``DIR/<NAME>.blend`` (default: this folder, every sample; the accuracy scenes of
``accuracy_samples.py`` go to ``DIR/accuracy/``). Files saved by 4.2 open in 4.2, 4.5 and 5.0,
so the committed files are made with 4.2.

Every sample has a camera, a floor (a plain mesh: a receiver, not a primitive), a dim world
(``sky``: an HDRI-like one) and tiny render settings (64x48 px, Cycles CPU 4 samples, no
denoising, no adaptive sampling, EEVEE 4 samples), so that tests and a first bake run in
seconds. The engine's shadows come from the primitives; the meshes that show those primitives in
the render are linked with ``Object.softshadow.shadow_of`` (the capsule-shadow proxy workflow),
so the bake turns their own shadows off; primitives that render themselves (curves, the
metaball, the canopy mesh) have ``visible_shadow`` off in the file.

Samples (primitives; soft-shadowed lights):

- ``spheres`` (the default): three spheres (empties) over the floor; one sphere light.
- ``stick_figure``: capsules (a bevelled poly curve) and a sphere head; a sun and a point light.
- ``canopy``: triangles of a low-poly mesh and of a curve (three-point splines); a spot light.
- ``blends``: a metaball (one blend group), a pair of spheres blended in group "pair" next to the
  same pair as a plain union; one sphere light.
- ``crowd``: 100 capsule bodies and 100 sphere heads (200 primitives); a sun.
- ``hard_cases``: a light inside a sphere, a light almost touching one, a light on a segment's
  line, a 1e-3 sphere (scale 1e-4), a sphere of radius 400 (scale 100) far away; three point
  lights and a sun.
- ``sky``: the stick figure and three capsules under an HDRI-like world (an Environment
  Texture of a sky generated here with numpy, packed into the file) and a sun; the world
  shadows on.

The building blocks (floor, camera, lights, primitives, proxy meshes, tiny render settings)
are in ``sample_builders.py`` next to this file; this one holds the samples and the script.

Used from the tests too (with the add-on already registered): :func:`build` fills the current
file with one sample, :data:`SAMPLES` lists them. Only running this file as a script loads the
add-on itself (like ``tests/blender/conftest.py``: isolated user folders, the checkout linked as
package ``softshadow``), so that the ``softshadow`` properties exist when the files are saved.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
if str(HERE) not in sys.path:  # imported by file path (tests/blender/conftest.py)
    sys.path.insert(0, str(HERE))

from accuracy_samples import ACCURACY, make_accuracy  # noqa: E402
from sample_builders import (  # noqa: E402  (this folder is on sys.path from here on)
    PROXY_INSET,
    bpy_module,
    camera,
    light,
    link,
    make_material,
    mesh_object,
    poly_curve,
    sky_pixels,
    sky_world,
    sphere_primitive,
    start,
    uv_sphere,
    visible_sphere,
)

# ------------------------------------------------------------------------------------ samples

def make_spheres():
    """Three spheres at different heights over the floor under one sphere light (radius 0.5)."""
    start("spheres")
    blue = make_material("Blue", (0.2, 0.35, 0.8))
    for name, center, radius in (("Ball", (0.0, 0.0, 0.9), 0.5),
                                 ("Ball.Small", (1.2, 0.6, 0.5), 0.3),
                                 ("Ball.High", (-1.1, 0.9, 1.6), 0.35)):
        visible_sphere(name, center, radius, blue)
    light("Lamp", "POINT", (1.5, -1.0, 4.0), energy=600.0, radius=0.5)
    camera((0.0, -6.5, 3.6), (0.0, 0.3, 0.5))


def stick_figure():
    """The capsule stick figure (one bevelled poly curve "Figure": spine, arms, legs) with a
    sphere head ("Head" and its primitive), standing on the floor at the origin; the curve."""
    skin = make_material("Skin", (0.8, 0.55, 0.4))
    limbs = [
        [(0.0, 0.0, 0.95), (0.0, 0.0, 1.55)],                        # spine
        [(-0.45, 0.0, 1.0), (-0.3, 0.0, 1.3), (0.0, 0.0, 1.5)],       # left arm
        [(0.0, 0.0, 1.5), (0.32, 0.05, 1.25), (0.5, 0.15, 1.0)],      # right arm
        [(-0.12, 0.0, 0.07), (-0.1, 0.05, 0.5), (0.0, 0.0, 0.95)],    # left leg
        [(0.0, 0.0, 0.95), (0.13, -0.05, 0.5), (0.2, 0.0, 0.07)],     # right leg
    ]
    figure = poly_curve("Figure", limbs, bevel=0.06, material=skin)
    figure.softshadow.falloff_scale = 2.0
    visible_sphere("Head", (0.0, 0.0, 1.75), 0.16, skin)
    return figure


def make_stick_figure():
    """A capsule stick figure (one bevelled poly curve: spine, arms, legs) with a sphere head,
    under a sun (angle 0.1 rad) and a point light (radius 0.3)."""
    start("stick_figure")
    stick_figure()
    light("Sun", "SUN", (2.0, -2.0, 5.0), energy=3.0, angle=0.1, target=(0.0, 0.0, 0.0))
    light("Lamp", "POINT", (-1.8, -1.2, 2.4), energy=250.0, radius=0.3)
    camera((0.0, -4.5, 2.2), (0.0, 0.3, 0.8))


def make_canopy():
    """Implicit triangles: a low-poly canopy mesh (kind TRIANGLES, mesh radius 0.03, hidden
    from the camera; a copy 0.05 higher shows it) on four poles, and three leaves (three-point
    cyclic poly splines), under a spot light."""
    start("canopy")
    green = make_material("Leaf", (0.2, 0.6, 0.25))
    wood = make_material("Wood", (0.45, 0.3, 0.15))

    def canopy(bm):
        verts = [bm.verts.new(co) for co in ((-1.0, -0.8, 1.5), (1.0, -0.8, 1.5),
                                            (1.0, 0.8, 1.5), (-1.0, 0.8, 1.5),
                                            (0.0, 0.0, 1.9))]
        for a, b in ((0, 1), (1, 2), (2, 3), (3, 0)):
            bm.faces.new((verts[a], verts[b], verts[4]))

    # The primitive mesh is not seen by the camera: a surface inside its own rounded triangles
    # would be umbra. What the camera sees is "Roof", the same faces 0.05 higher, whose own
    # shadow the bake turns off (shadow_of).
    primitive = mesh_object("Canopy", canopy, green)
    primitive.softshadow.kind = "TRIANGLES"
    primitive.softshadow.mesh_radius = 0.03
    primitive.visible_shadow = False
    primitive.visible_camera = False
    roof = mesh_object("Roof", canopy, green)
    roof.location.z = 0.05
    primitive.softshadow.shadow_of = roof

    def poles(bm):
        import bmesh
        from mathutils import Matrix

        for x, y in ((-0.95, -0.75), (0.95, -0.75), (0.95, 0.75), (-0.95, 0.75)):
            bmesh.ops.create_cone(bm, cap_ends=True, segments=8, radius1=0.03, radius2=0.03,
                                  depth=1.5, matrix=Matrix.Translation((x, y, 0.75)))

    mesh_object("Poles", poles, wood)
    leaves = [[(1.3, 0.2, 0.9), (1.9, 0.4, 1.0), (1.5, 0.9, 1.1)],
              [(-1.8, 0.3, 0.8), (-1.3, 0.1, 1.0), (-1.5, 0.8, 0.9)],
              [(0.2, 1.3, 1.1), (0.8, 1.6, 1.2), (0.1, 1.9, 1.0)]]
    poly_curve("Leaves", leaves, bevel=0.02, material=green, kind="TRIANGLES", cyclic=True)
    light("Spot", "SPOT", (0.8, -1.5, 4.5), energy=1500.0, radius=0.4,
           spot_size=math.radians(70.0), target=(0.0, 0.2, 0.0))
    camera((0.0, -6.0, 3.2), (0.0, 0.3, 0.7))


def make_blends():
    """Soft-object blends where the section-5 remedy shows: a metaball of three balls and a
    capsule (one blend group), a pair of touching spheres blended in group "pair" (sum), and the
    same pair as a plain union for contrast, under one sphere light (radius 0.6)."""
    scene = start("blends")
    red = make_material("Red", (0.8, 0.2, 0.2))
    bpy = bpy_module()
    meta = bpy.data.metaballs.new("Blob")
    meta.resolution = 0.08
    meta.render_resolution = 0.05
    meta.threshold = 0.6
    for co, radius in (((-0.25, 0.0, 0.0), 0.6), ((0.25, 0.1, 0.05), 0.55),
                       ((0.0, -0.25, 0.2), 0.5)):
        element = meta.elements.new(type="BALL")
        element.co = co
        element.radius = radius
    capsule = meta.elements.new(type="CAPSULE")
    capsule.co = (0.0, 0.3, -0.15)
    capsule.radius = 0.45
    capsule.size_x = 0.4
    meta.materials.append(red)
    blob = link(bpy.data.objects.new("Blob", meta))
    blob.location = (-1.5, 0.3, 1.0)
    blob.softshadow.kind = "METABALL"
    blob.softshadow.radius_scale = PROXY_INSET
    blob.visible_shadow = False  # its soft shadow is the engine's

    blue = make_material("Blue", (0.2, 0.35, 0.8))
    for suffix, x, group in (("Blended", 0.6, "pair"), ("Union", 2.0, "")):
        for k, dy in enumerate((-0.22, 0.22)):
            visible_sphere(f"Pair.{suffix}.{k}", (x, 0.2 + dy, 0.9), 0.28, blue, group=group)
    item = scene.softshadow.groups.add()
    item.name = "pair"
    item.blend = "sum"
    light("Lamp", "POINT", (0.5, -1.0, 4.0), energy=700.0, radius=0.6)
    camera((0.2, -6.0, 3.4), (0.2, 0.3, 0.6))


def make_crowd(rows=10, cols=10):
    """A crowd of rows x cols people: a capsule body (one two-point spline each, one curve) and
    a sphere head each (empties showing through one mesh): 2 x rows x cols primitives, under a
    sun (angle 0.05 rad)."""
    start("crowd")
    cloth = make_material("Cloth", (0.6, 0.5, 0.3))
    spacing = 0.55
    people = []
    for i in range(rows):
        for j in range(cols):
            x = (j - (cols - 1) / 2) * spacing + 0.1 * math.sin(3.1 * i + 1.7 * j)
            y = (i - (rows - 1) / 2) * spacing + 0.1 * math.cos(2.3 * i - 1.1 * j)
            height = 0.9 + 0.15 * math.sin(1.3 * i * j + i)
            people.append((x, y, height))
    poly_curve("Bodies", [[(x, y, 0.12), (x, y, h)] for x, y, h in people], bevel=0.1,
                material=cloth)
    head_radius = 0.1

    def heads_mesh(bm):
        for x, y, h in people:
            uv_sphere(bm, (x, y, h + 0.2), head_radius, segments=10, rings=5)

    heads = mesh_object("Heads", heads_mesh, cloth)
    for n, (x, y, h) in enumerate(people):
        sphere_primitive(f"Head.{n:03d}", (x, y, h + 0.2), PROXY_INSET * head_radius,
                          shadow_of=heads)
    light("Sun", "SUN", (3.0, -3.0, 6.0), energy=4.0, angle=0.05, target=(0.0, 0.0, 0.0))
    camera((0.0, -7.5, 5.5), (0.0, 0.0, 0.4))


def make_hard_cases():
    """Where formulas break: a point light inside a sphere primitive ("Inside", radius 0.15 in a
    sphere of radius 0.3), a light almost touching a sphere ("Close", its surface 0.01 from the
    sphere's), a light exactly on a segment's line ("OnLine"), a tiny sphere (radius 1e-3, made
    by scale 1e-4), and a huge sphere (radius 400 by scale 100, far away) under a sun."""
    start("hard_cases")
    grey = make_material("Grey", (0.6, 0.6, 0.6))
    sphere_primitive("Shell", (-1.5, 0.5, 1.2), 0.3)                   # holds light "Inside"
    light("Inside", "POINT", (-1.5, 0.5, 1.2), energy=150.0, radius=0.15)
    sphere_primitive("Near", (1.2, 0.8, 1.0), 0.35)
    light("Close", "POINT", (1.2, 0.8, 1.0 + 0.35 + 0.01 + 0.1), energy=150.0, radius=0.1)
    poly_curve("Rod", [[(0.0, -0.5, 0.4), (0.0, 0.5, 1.2)]], bevel=0.05, material=grey)
    p, q = (0.0, -0.5, 0.4), (0.0, 0.5, 1.2)
    t = 2.5  # beyond q on the line through p and q
    light("OnLine", "POINT", tuple(a + t * (b - a) for a, b in zip(p, q, strict=True)),
           energy=150.0, radius=0.1)
    sphere_primitive("Tiny", (0.6, -0.6, 0.05), 1e-3, display_size=10.0, scale=1e-4)
    sphere_primitive("Huge", (-900.0, 600.0, 300.0), 400.0, display_size=4.0, scale=100.0)
    light("Sun", "SUN", (0.0, 0.0, 10.0), energy=2.0, angle=0.2, target=(0.3, -0.2, 0.0))
    camera((0.0, -6.0, 3.5), (0.0, 0.3, 0.6))


#: the sky sample's sun: the direction towards it (elevation about 48 degrees), the warm lobe
#: of its sky and the sun light both
SKY_SUN = (0.5, -0.45, 0.74)


def make_sky():
    """The world as a light (issue 15): the stick figure and three capsules on the floor (one
    lying on it, one leaning, one upright) under an HDRI-like sky generated here
    (``sample_builders.sky_pixels``: a smooth gradient, a warm soft sun region, a darker ground;
    128 x 64 float pixels packed into the file as an Environment Texture world) and a sun
    light (angle 0.1 rad) from the sky's warm lobe. The scene's World Shadows toggle
    (``Scene.softshadow.world_shadows``) is on."""
    scene = start("sky")
    sky_world(sky_pixels(SKY_SUN), strength=1.0)
    stick_figure()
    stone = make_material("Stone", (0.55, 0.55, 0.6))
    poly_curve("Capsules", [[(0.7, -0.5, 0.1), (1.4, -0.2, 0.1)],      # lying on the floor
                            [(-0.95, -0.45, 0.1), (-0.65, -0.25, 0.8)],  # leaning
                            [(-0.8, 0.6, 0.1), (-0.8, 0.6, 1.0)]],     # upright
               bevel=0.1, material=stone)
    sun = tuple(5.0 * c / math.hypot(*SKY_SUN) for c in SKY_SUN)
    light("Sun", "SUN", sun, energy=2.5, angle=0.1, target=(0.0, 0.0, 0.0))
    camera((0.2, -4.6, 2.3), (0.1, 0.2, 0.6))
    scene.softshadow.world_shadows = True           # the bake's world pass


SAMPLES = {
    "spheres": make_spheres,
    "stick_figure": make_stick_figure,
    "canopy": make_canopy,
    "blends": make_blends,
    "crowd": make_crowd,
    "hard_cases": make_hard_cases,
    "sky": make_sky,
}
DEFAULT_SAMPLE = "spheres"


def build(name):
    """Replace the current file by sample ``name`` (a key of SAMPLES or of the accuracy scenes'
    ACCURACY; the add-on must be registered); the scene."""
    if name in ACCURACY:
        make_accuracy(name)
    else:
        SAMPLES[name]()
    return bpy_module().context.scene


def sample_path(folder, name) -> Path:
    """Where sample ``name`` is saved under ``folder`` (accuracy scenes in its accuracy/)."""
    folder = Path(folder)
    return folder / "accuracy" / f"{name}.blend" if name in ACCURACY else folder / f"{name}.blend"


def save(path):
    """Save the current file compressed, without a backup (.blend1) and with relative paths."""
    bpy = bpy_module()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    bpy.ops.wm.save_as_mainfile(filepath=str(path), compress=True, copy=False,
                                relative_remap=True)
    backup = path.with_name(path.name + "1")
    if backup.exists():
        backup.unlink()
    return path


# --------------------------------------------------------------------------------------- script

def load_addon():
    """Import and register the add-on from this checkout as package ``softshadow``, with
    Blender's user folders in a temporary place (as the test harness does). Returns it."""
    user = Path(tempfile.mkdtemp(prefix="softshadow-samples-user-"))
    for var, sub in (("BLENDER_USER_CONFIG", "config"), ("BLENDER_USER_SCRIPTS", "scripts"),
                     ("BLENDER_USER_EXTENSIONS", "extensions"),
                     ("BLENDER_USER_DATAFILES", "datafiles")):
        (user / sub).mkdir(parents=True, exist_ok=True)
        os.environ[var] = str(user / sub)
    import bpy  # noqa: F401  (after the environment above)

    links = user / "pkg"
    links.mkdir()
    (links / "softshadow").symlink_to(REPO, target_is_directory=True)
    sys.path.insert(0, str(links))
    import softshadow

    softshadow.register()
    return softshadow


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("names", nargs="*", metavar="NAME",
                        help=f"samples to make (default: all of {', '.join(SAMPLES)} and the "
                             f"accuracy scenes {', '.join(ACCURACY)})")
    parser.add_argument("--out", default=str(HERE), help="folder to write (default: here)")
    args = parser.parse_args(argv)
    known = {**SAMPLES, **ACCURACY}
    unknown = [name for name in args.names if name not in known]
    if unknown:
        parser.error(f"unknown sample(s) {', '.join(unknown)}; known: {', '.join(known)}")
    load_addon()
    import bpy

    if bpy.app.version[:2] != (4, 2):
        print(f"note: saving from Blender {bpy.app.version_string}; commit files saved by 4.2 "
              "so that 4.2 opens them", file=sys.stderr)
    for name in args.names or known:
        build(name)
        path = save(sample_path(args.out, name))
        print(f"wrote {path} ({path.stat().st_size // 1024} KiB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
