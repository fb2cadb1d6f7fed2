"""The accuracy scenes of issue 11 (sample_blends/accuracy/<name>.blend, made by make_samples.py):
small files, direct light only (a black world), primitives over a floor under one soft light,
to measure the bake against compare's exact-geometry truth.

Each scene is one row of :data:`ACCURACY`: its spheres (empties of kind SPHERE, centre and
radius in metres), capsules (a bevelled poly curve of kind SEGMENTS, the primitive inscribed
at ``PROXY_INSET`` of the tube), or triangles (a mesh of kind TRIANGLES with ``mesh_radius``,
hidden from the camera and its own shadow off: compare's truth renders its exact hull), one
light, a camera. A
POINT light is a true sphere light (``use_soft_falloff`` off); an AREA light is rotated about
its normal by ``spin`` and then tilted about X by ``tilt`` (rotation mode ZXY), both degrees.
Files render at 96 x 72 px (the tests' size; docs/accuracy.md uses ``--resolution 160x120``).

The world scenes of issue 15 (``accuracy_world_*``, :data:`WORLD_SCENES`) are lit by a uniform
grey world (``world``: its colour, no node tree, strength 1), or (``sky``) the generator's
HDRI-like sky (``sample_builders.sky_world``, an Environment Texture the export projects into
SH), with the primitives close to the floor, so that the contact shadow under the sky shows;
their lamp (compare needs a soft-shadowed light) is dim and is hidden from compare's World row
(world-only renders).
"""

from __future__ import annotations

import math

from sample_builders import (
    bpy_module,
    camera,
    light,
    link,
    make_material,
    poly_curve,
    sky_pixels,
    sky_world,
    sphere_primitive,
    start,
)

RESOLUTION = (96, 72)
FOLDER = "accuracy"

# light: (type, location, energy W, {shape fields}); half-angles are seen from the floor below
ACCURACY = {
    "accuracy_sphere_light": {
        "doc": "3 spheres under a sphere light of radius 1.2 at 6 m",
        "spheres": [((0.0, 0.0, 1.0), 0.5), ((1.3, 0.6, 0.7), 0.35), ((-1.2, 0.7, 1.4), 0.4)],
        "light": ("POINT", (0.5, -0.5, 6.0), 2500.0, {"radius": 1.2}),
        "camera": ((0.0, -4.0, 4.6), (0.0, 0.5, 0.0)),
    },
    "accuracy_big_light": {
        "doc": "2 spheres under a big sphere light (radius 2.1 at 4.4 m: 28.5 deg half-angle)",
        "spheres": [((-0.6, 0.0, 0.9), 0.45), ((0.8, 0.3, 0.6), 0.35)],
        "light": ("POINT", (0.3, -0.3, 4.4), 1500.0, {"radius": 2.1}),
        "camera": ((0.0, -3.8, 4.2), (0.0, 0.4, 0.0)),
    },
    "accuracy_low_light": {
        "doc": "2 spheres under a low, grazing sphere light (radius 0.6, 13 deg elevation)",
        "spheres": [((0.0, 0.0, 0.6), 0.45), ((-0.8, 1.0, 0.5), 0.35)],
        "light": ("POINT", (5.5, -1.0, 1.4), 2500.0, {"radius": 0.6}),
        "camera": ((-2.0, -4.8, 4.2), (-2.0, 0.5, 0.0)),
    },
    "accuracy_rectangle": {
        "doc": "3 spheres under a 2.4 x 0.6 rectangle area light, spun 35 deg and tilted 25 deg",
        "spheres": [((0.0, 0.0, 1.0), 0.5), ((1.3, 0.6, 0.7), 0.35), ((-1.2, 0.7, 1.4), 0.4)],
        "light": ("AREA", (0.5, -1.5, 4.5), 800.0,
                  {"shape": "RECTANGLE", "size": 2.4, "size_y": 0.6, "spin": 35.0, "tilt": 25.0}),
        "camera": ((0.0, -4.0, 4.6), (0.0, 0.5, 0.0)),
    },
    "accuracy_disk": {
        "doc": "2 spheres under a disk area light of diameter 1.6",
        "spheres": [((-0.6, 0.0, 0.9), 0.45), ((0.8, 0.3, 0.6), 0.35)],
        "light": ("AREA", (0.3, -0.4, 4.5), 600.0, {"shape": "DISK", "size": 1.6}),
        "camera": ((0.0, -3.8, 4.2), (0.0, 0.4, 0.0)),
    },
    "accuracy_capsule": {
        "doc": "2 capsules (radius 0.225) under a sphere light of radius 0.8 at 5 m",
        "capsules": [[(-1.2, -0.3, 0.8), (1.0, 0.4, 1.1)], [(0.2, 0.9, 0.5), (0.4, -0.9, 1.4)]],
        "bevel": 0.25,
        "light": ("POINT", (0.4, -0.6, 5.0), 2000.0, {"radius": 0.8}),
        "camera": ((0.0, -3.8, 4.2), (0.0, 0.4, 0.0)),
    },
    "accuracy_triangle": {
        "doc": "2 rounded triangles (mesh radius 0.08) under a sphere light of radius 0.8 at 5 m",
        "triangles": [[(-1.4, -0.6, 1.0), (0.6, -0.3, 1.3), (-0.5, 0.9, 0.8)],
                      [(0.5, 0.4, 0.6), (1.6, 0.2, 0.9), (1.2, 1.3, 1.2)]],
        "mesh_radius": 0.08,
        "light": ("POINT", (0.4, -0.6, 5.0), 2000.0, {"radius": 0.8}),
        "camera": ((0.0, -3.8, 4.2), (0.0, 0.4, 0.0)),
    },
    "accuracy_world_sphere": {
        "doc": "2 spheres just above the floor under a uniform grey world (and a dim lamp)",
        "spheres": [((-0.5, 0.0, 0.6), 0.5), ((1.0, 0.6, 0.4), 0.3)],
        "world": (0.5, 0.5, 0.5),
        "light": ("POINT", (2.0, -1.5, 5.0), 300.0, {"radius": 0.8}),
        "camera": ((0.0, -3.8, 4.2), (0.0, 0.4, 0.0)),
    },
    "accuracy_world_capsule": {
        "doc": "2 capsules (radius 0.225) low over the floor under a uniform grey world",
        "capsules": [[(-1.2, -0.3, 0.35), (1.0, 0.4, 0.45)], [(0.2, 0.9, 0.3), (0.5, -0.9, 0.8)]],
        "bevel": 0.25,
        "world": (0.5, 0.5, 0.5),
        "light": ("POINT", (2.0, -1.5, 5.0), 300.0, {"radius": 0.8}),
        "camera": ((0.0, -3.8, 4.2), (0.0, 0.4, 0.0)),
    },
    "accuracy_world_triangle": {
        "doc": "2 rounded triangles (mesh radius 0.08) low over the floor under a uniform grey "
               "world",
        "triangles": [[(-1.4, -0.6, 0.3), (0.6, -0.3, 0.6), (-0.5, 0.9, 0.2)],
                      [(0.5, 0.4, 0.25), (1.6, 0.2, 0.5), (1.2, 1.3, 0.8)]],
        "mesh_radius": 0.08,
        "world": (0.5, 0.5, 0.5),
        "light": ("POINT", (2.0, -1.5, 5.0), 300.0, {"radius": 0.8}),
        "camera": ((0.0, -3.8, 4.2), (0.0, 0.4, 0.0)),
    },
    "accuracy_world_sh": {
        "doc": "2 spheres and a capsule low over the floor under the generator's HDRI-like sky "
               "(an Environment Texture: the export projects it into SH order 3)",
        "spheres": [((-0.5, 0.0, 0.6), 0.5), ((1.0, 0.6, 0.4), 0.3)],
        "capsules": [[(-1.3, 1.0, 0.35), (0.3, 1.4, 0.45)]],
        "bevel": 0.25,
        "sky": (0.6, -0.5, 0.6),       # towards the sky's warm sun region
        "light": ("POINT", (2.0, -1.5, 5.0), 300.0, {"radius": 0.8}),
        "camera": ((0.0, -3.8, 4.2), (0.0, 0.4, 0.0)),
    },
}
#: the accuracy scenes lit by the world (compare's World row, issue 15)
WORLD_SCENES = tuple(name for name, spec in ACCURACY.items() if "world" in spec or "sky" in spec)


def _world_colour(world, color):
    """The world's colour, also on its Background node where a new world has nodes (5.0; 4.2,
    which makes the committed files, gives a new world none: ``world.color`` is what renders)."""
    world.color = color
    tree = getattr(world, "node_tree", None)
    for node in (tree.nodes if tree is not None else ()):
        if node.type == "BACKGROUND":
            node.inputs["Color"].default_value = (*color, 1.0)


def _light(spec):
    kind, location, energy, fields = spec
    if kind == "POINT":
        return light("Lamp", "POINT", location, energy=energy, radius=fields["radius"])
    obj = light("Lamp", "AREA", location, energy=energy)
    data = obj.data
    data.shape = fields["shape"]
    data.size = fields["size"]
    if "size_y" in fields:
        data.size_y = fields["size_y"]
    obj.rotation_mode = "ZXY"       # spin about the light's own normal first, then the tilt
    obj.rotation_euler = (math.radians(fields.get("tilt", 0.0)), 0.0,
                          math.radians(fields.get("spin", 0.0)))
    return obj


def _triangles(name, triangles, radius, material):
    bpy = bpy_module()
    verts = [co for tri in triangles for co in tri]
    faces = [(3 * k, 3 * k + 1, 3 * k + 2) for k in range(len(triangles))]
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(verts, [], faces)
    mesh.materials.append(material)
    obj = link(bpy.data.objects.new(name, mesh))
    obj.softshadow.kind = "TRIANGLES"
    obj.softshadow.mesh_radius = radius
    obj.visible_camera = False      # a surface inside its own rounded triangles would be umbra
    obj.visible_shadow = False      # its soft shadow is the engine's
    return obj


def make_accuracy(name):
    """Fill a fresh file with accuracy scene ``name`` (a key of ACCURACY)."""
    spec = ACCURACY[name]
    scene = start(name)
    _world_colour(scene.world, spec.get("world", (0.0, 0.0, 0.0)))  # black: direct light only
    if "sky" in spec:
        sky_world(sky_pixels(spec["sky"]))
    # the world scenes bake (and compare) with the world pass: World Shadows on
    scene.softshadow.world_shadows = name in WORLD_SCENES
    scene.render.resolution_x, scene.render.resolution_y = RESOLUTION
    grey = make_material("Grey", (0.6, 0.6, 0.6))
    for k, (center, radius) in enumerate(spec.get("spheres", ())):
        sphere_primitive(f"Ball.{k}", center, radius)
    if "capsules" in spec:
        poly_curve("Rods", spec["capsules"], bevel=spec["bevel"], material=grey)
    if "triangles" in spec:
        _triangles("Leaves", spec["triangles"], spec["mesh_radius"], grey)
    _light(spec["light"])
    camera(*spec["camera"])
    return scene

