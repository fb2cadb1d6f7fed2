"""Tiny test scenes for the bake tests, built with bpy (no sample files needed).

Every scene: a 10 x 10 floor at z = 0, a camera looking down at it, tiny Cycles settings
(CPU, few samples, no denoising, no adaptive sampling), primitives as Sphere empties with
``softshadow.kind = 'SPHERE'``, lights with ``softshadow.enabled``.
"""

import bpy

WIDTH, HEIGHT = 32, 24


def base_scene(width=WIDTH, height=HEIGHT):
    """Floor + camera + tiny render settings in the current (empty) file; returns the scene."""
    scene = bpy.context.scene
    mesh = bpy.data.meshes.new("Floor")
    mesh.from_pydata([(-5, -5, 0), (5, -5, 0), (5, 5, 0), (-5, 5, 0)], [], [(0, 1, 2, 3)])
    floor = bpy.data.objects.new("Floor", mesh)
    scene.collection.objects.link(floor)
    cam = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    scene.collection.objects.link(cam)
    cam.location = (0.0, -5.0, 5.0)
    cam.rotation_euler = (0.785398, 0.0, 0.0)
    cam.data.lens = 30
    scene.camera = cam
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = 4
    scene.cycles.use_denoising = False
    scene.cycles.use_adaptive_sampling = False
    scene.cycles.max_bounces = 0
    scene.render.resolution_x = width
    scene.render.resolution_y = height
    scene.render.resolution_percentage = 100
    scene.softshadow.render_samples = 4
    scene.softshadow.samples = 8
    scene.eevee.taa_render_samples = 4
    return scene


def add_sphere_primitive(scene, name, location, radius):
    """A Sphere empty marked as a soft-shadow sphere primitive (world radius = ``radius``)."""
    empty = bpy.data.objects.new(name, None)
    empty.empty_display_type = "SPHERE"
    empty.empty_display_size = radius
    empty.location = location
    empty.softshadow.kind = "SPHERE"
    scene.collection.objects.link(empty)
    return empty


def add_point_light(scene, name, location, radius=0.5, energy=300.0, strength=1.0):
    """A point light casting primitive soft shadows."""
    data = bpy.data.lights.new(name, "POINT")
    data.energy = energy
    data.shadow_soft_size = radius
    data.softshadow.enabled = True
    data.softshadow.strength = strength
    obj = bpy.data.objects.new(name, data)
    obj.location = location
    scene.collection.objects.link(obj)
    return obj


def one_light_scene(width=WIDTH, height=HEIGHT):
    """A sphere primitive above the floor under one point light."""
    scene = base_scene(width, height)
    add_sphere_primitive(scene, "Ball", (0.0, 0.0, 1.0), 0.6)
    add_point_light(scene, "Lamp", (0.5, 0.5, 4.0), radius=0.6)
    return scene


def two_light_scene(width=WIDTH, height=HEIGHT):
    """Two sphere primitives and two soft-shadowed point lights of different strengths."""
    scene = base_scene(width, height)
    add_sphere_primitive(scene, "BallA", (-1.0, 0.0, 1.0), 0.5)
    add_sphere_primitive(scene, "BallB", (1.2, 0.5, 0.8), 0.4)
    add_point_light(scene, "LampA", (-2.0, 1.0, 4.0), radius=0.5, energy=400.0, strength=1.0)
    add_point_light(scene, "LampB", (2.5, -1.0, 3.5), radius=0.8, energy=300.0, strength=0.6)
    return scene


def add_image_world(scene, path, filepath=None):
    """A world lit by an Environment Texture of a 4 x 2 PNG saved at ``path``; the image's
    ``filepath`` is then set to ``filepath`` (e.g. a relative ``//env.png``) when given.
    Returns the image."""
    image = bpy.data.images.new("env", 4, 2)
    image.filepath_raw = str(path)
    image.file_format = "PNG"
    image.save()
    image.source = "FILE"
    if filepath is not None:
        image.filepath = filepath
    world = bpy.data.worlds.new("Sky")
    if world.node_tree is None:  # 4.x: a new world has no nodes yet (5.0: always has)
        world.use_nodes = True
    node = world.node_tree.nodes.new("ShaderNodeTexEnvironment")
    node.image = image
    world.node_tree.links.new(node.outputs["Color"],
                              world.node_tree.nodes["Background"].inputs["Color"])
    scene.world = world
    return image
