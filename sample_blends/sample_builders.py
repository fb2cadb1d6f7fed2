"""Building blocks of the sample .blend files (sample_blends/make_samples.py): objects made
the way the samples need them. Run inside Blender (bpy imported lazily, through
:func:`bpy_module`, so that importing this file does not import bpy).

Units are Blender's: metres, radians, watts. Every light made here has soft shadows enabled;
every sphere primitive is an empty of display type Sphere.
"""

from __future__ import annotations

RESOLUTION = (64, 48)   # pixels
RENDER_SAMPLES = 4      # Cycles and EEVEE samples of the sample files
# A primitive standing in for visible geometry is inscribed in it: radius = PROXY_INSET x the
# geometry's. Pixels of a surface that lies inside its own primitive are umbra (x inside an
# occluder), so a proxy as large as its mesh (whose flat faces are chords, inside the sphere)
# would black out the mesh's lit side.
PROXY_INSET = 0.9


def bpy_module():
    """The bpy module, imported on first use (the script sets Blender's user folders first)."""
    import bpy

    return bpy


def link(obj):
    """Link ``obj`` into the current scene's collection; returns it."""
    bpy_module().context.scene.collection.objects.link(obj)
    return obj


def look_at(obj, target):
    """Point ``obj``'s -Z axis at ``target`` with +Y up (cameras, spots, suns)."""
    from mathutils import Vector

    direction = Vector(target) - obj.location
    obj.rotation_euler = direction.to_track_quat("-Z", "Y").to_euler()


def make_material(name, color):
    """The material ``name`` (made if missing): a Principled BSDF of ``color`` (linear RGB),
    roughness 0.8."""
    bpy = bpy_module()
    mat = bpy.data.materials.get(name) or bpy.data.materials.new(name)
    mat.diffuse_color = (*color, 1.0)
    if mat.node_tree is None:  # 4.x makes materials without nodes; 5.0 always has them
        mat.use_nodes = True
    bsdf = next(n for n in mat.node_tree.nodes if n.type == "BSDF_PRINCIPLED")
    bsdf.inputs["Base Color"].default_value = (*color, 1.0)
    bsdf.inputs["Roughness"].default_value = 0.8
    return mat


def mesh_object(name, build, material):
    """A mesh object whose mesh ``build(bm)`` fills with bmesh; smooth shaded."""
    import bmesh

    bpy = bpy_module()
    mesh = bpy.data.meshes.new(name)
    bm = bmesh.new()
    build(bm)
    bm.to_mesh(mesh)
    bm.free()
    for poly in mesh.polygons:
        poly.use_smooth = True
    mesh.materials.append(material)
    return link(bpy.data.objects.new(name, mesh))


def uv_sphere(bm, center, radius, segments=16, rings=8):
    import bmesh
    from mathutils import Matrix

    bmesh.ops.create_uvsphere(bm, u_segments=segments, v_segments=rings, radius=radius,
                              matrix=Matrix.Translation(center))


def floor(size=10.0):
    import bmesh

    def build(bm):
        bmesh.ops.create_grid(bm, x_segments=1, y_segments=1, size=size / 2)

    obj = mesh_object("Floor", build, make_material("Floor", (0.8, 0.8, 0.8)))
    for poly in obj.data.polygons:
        poly.use_smooth = False
    return obj


def camera(location, target, lens=35.0):
    bpy = bpy_module()
    cam = link(bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera")))
    cam.data.lens = lens
    cam.location = location
    look_at(cam, target)
    bpy.context.scene.camera = cam
    return cam


def light(name, kind, location, *, energy, radius=0.0, angle=0.0, target=(0, 0, 0),
           spot_size=None, strength=1.0):
    """A light with soft shadows enabled; radius = shadow_soft_size (point/spot), angle = a sun's
    full angular diameter (radians)."""
    bpy = bpy_module()
    data = bpy.data.lights.new(name, kind)
    data.energy = energy
    if kind in ("POINT", "SPOT"):
        data.shadow_soft_size = radius
        data.use_soft_falloff = False  # Cycles: a true sphere light, as the engine models it
    if kind == "SPOT" and spot_size is not None:
        data.spot_size = spot_size
    if kind == "SUN":
        data.angle = angle
    data.softshadow.enabled = True
    data.softshadow.strength = strength
    obj = link(bpy.data.objects.new(name, data))
    obj.location = location
    if kind in ("SPOT", "SUN"):
        look_at(obj, target)
    return obj


def sphere_primitive(name, center, radius, *, shadow_of=None, group="", display_size=None,
                      scale=1.0):
    """An empty of display type Sphere: radius = display size x scale."""
    bpy = bpy_module()
    empty = link(bpy.data.objects.new(name, None))
    empty.empty_display_type = "SPHERE"
    empty.empty_display_size = radius / scale if display_size is None else display_size
    empty.scale = (scale, scale, scale)
    empty.location = center
    empty.softshadow.kind = "SPHERE"
    empty.softshadow.group = group
    if shadow_of is not None:
        empty.softshadow.shadow_of = shadow_of
    return empty


def visible_sphere(name, center, radius, material, *, group=""):
    """A UV-sphere mesh of ``radius`` and its inscribed sphere primitive (PROXY_INSET x radius)
    whose shadow_of is the mesh."""
    mesh = mesh_object(name, lambda bm: uv_sphere(bm, center, radius, 24, 12), material)
    return mesh, sphere_primitive(f"{name}.prim", center, PROXY_INSET * radius, shadow_of=mesh,
                                   group=group)


def poly_curve(name, splines, *, bevel, material, kind="SEGMENTS", cyclic=False):
    """A bevelled poly curve, one spline per point list (point radius 1): it renders as tubes
    of radius ``bevel``; its primitives are inscribed (radius_scale = PROXY_INSET)."""
    bpy = bpy_module()
    curve = bpy.data.curves.new(name, "CURVE")
    curve.dimensions = "3D"
    curve.bevel_depth = bevel
    curve.bevel_resolution = 4
    curve.use_fill_caps = True
    for points in splines:
        spline = curve.splines.new("POLY")
        spline.points.add(len(points) - 1)
        for point, co in zip(spline.points, points, strict=True):
            point.co = (*co, 1.0)
            point.radius = 1.0
        spline.use_cyclic_u = cyclic
    curve.materials.append(material)
    obj = link(bpy.data.objects.new(name, curve))
    obj.softshadow.kind = kind
    obj.softshadow.radius_scale = PROXY_INSET
    obj.visible_shadow = False  # it renders, but its soft shadow is the engine's
    return obj


def world(color=(0.05, 0.05, 0.06)):
    bpy = bpy_module()
    world = bpy.data.worlds.new("World")
    world.color = color
    bpy.context.scene.world = world
    return world


def tiny_render(scene):
    """64x48, Cycles CPU 4 samples without denoising or adaptive sampling; EEVEE 4 samples."""
    scene.render.engine = "CYCLES"
    scene.render.resolution_x, scene.render.resolution_y = RESOLUTION
    scene.render.resolution_percentage = 100
    scene.cycles.device = "CPU"
    scene.cycles.samples = RENDER_SAMPLES
    scene.cycles.preview_samples = RENDER_SAMPLES
    scene.cycles.use_denoising = False
    scene.cycles.use_adaptive_sampling = False
    scene.cycles.max_bounces = 2
    scene.eevee.taa_render_samples = RENDER_SAMPLES
    scene.frame_start = scene.frame_end = scene.frame_current = 1
    settings = scene.softshadow
    settings.engine = "CYCLES"
    settings.render_samples = RENDER_SAMPLES
    settings.samples = 16
    settings.model = "physical"
    settings.aa = 1


def start(name):
    """A fresh empty file whose scene is named after the sample, with world and tiny settings."""
    bpy = bpy_module()
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    scene.name = name
    world()
    tiny_render(scene)
    floor()
    return scene


# ------------------------------------------------------------------------------ an HDRI-like sky

SKY_SIZE = (128, 64)    # the generated sky's pixels, W x H (2:1, equirectangular)


def sky_pixels(sun, size=SKY_SIZE):
    """(H, W, 4) float32 linear radiance of a smooth HDRI-like sky, row 0 at the bottom (as
    ``Image.pixels`` holds it), in Blender's equirectangular convention (the centre column looks
    along +X; softshadow_addon/world_project.py). Per direction w (z up):

        sky    = (1 - z+) (0.6, 0.7, 0.85) + z+ (0.2, 0.35, 0.8)     a pale horizon to a blue zenith
        above  = (1 + tanh(z / 0.5)) / 2                           the horizon, blended softly
        warm   = 1.2 ((1 + w . sun) / 2)^3 (1.0, 0.75, 0.45)        a soft sun region around ``sun``
        L      = above (sky + warm) + (1 - above) (0.18, 0.15, 0.12)   a darker ground half

    (z+ = max(z, 0); ``sun`` a direction towards the sun, normalised here). Smooth on purpose:
    its order-3 SH (world_project) stays positive (lowest channel 0.026) and misses it by an
    RMS of 11 % of its mean luminance (both weighted by solid angle; 128 x 64 pixels)."""
    import numpy as np

    width, height = size
    elevation = ((np.arange(height) + 0.5) / height - 0.5) * np.pi
    phi = (0.5 - (np.arange(width) + 0.5) / width) * 2.0 * np.pi
    ce = np.cos(elevation)[:, None]
    w = np.stack([ce * np.cos(phi), ce * np.sin(phi),
                  np.broadcast_to(np.sin(elevation)[:, None], (height, width))], axis=-1)
    z = w[..., 2:3]
    up = np.clip(z, 0.0, 1.0)
    sky = (1.0 - up) * np.array([0.6, 0.7, 0.85]) + up * np.array([0.2, 0.35, 0.8])
    above = 0.5 * (1.0 + np.tanh(z / 0.5))
    sun = np.asarray(sun, dtype=float) / np.linalg.norm(sun)
    warm = 1.2 * ((1.0 + w @ sun) / 2.0)[..., None] ** 3 * np.array([1.0, 0.75, 0.45])
    rgb = above * (sky + warm) + (1.0 - above) * np.array([0.18, 0.15, 0.12])
    out = np.ones((height, width, 4), dtype=np.float32)
    out[..., :3] = rgb
    return out


def sky_world(pixels, *, strength=1.0, name="Sky"):
    """A world lit by ``pixels`` (H, W, 4, row 0 at the bottom) through an Environment Texture
    (Equirectangular) on the Background's Color, the image packed into the .blend as a float
    EXR (image "<name> HDRI", node "<name> HDRI"); the scene's world."""
    bpy = bpy_module()
    height, width = pixels.shape[:2]
    image = bpy.data.images.new(f"{name} HDRI", width, height, float_buffer=True, alpha=False)
    image.pixels.foreach_set(pixels.ravel())
    image.file_format = "OPEN_EXR"
    image.pack()
    world = bpy.data.worlds.new(name)
    world.color = tuple(float(c) for c in pixels[..., :3].mean(axis=(0, 1)))
    if bpy.app.version < (5, 0):  # 5.0 always renders with the node tree (and warns on use_nodes)
        world.use_nodes = True
    tree = world.node_tree
    background = next(n for n in tree.nodes if n.type == "BACKGROUND")
    background.inputs["Strength"].default_value = strength
    env = tree.nodes.new("ShaderNodeTexEnvironment")
    env.name = env.label = f"{name} HDRI"
    env.image = image
    env.location = (background.location.x - 300.0, background.location.y)
    tree.links.new(env.outputs["Color"], background.inputs["Color"])
    # the light's importance map at the image's own size: Cycles' automatic 1024 builds a far
    # larger map (about 2 s per render here) for a 128 x 64 sky, and converges to the same image
    world.cycles.sampling_method = "MANUAL"
    world.cycles.sample_map_resolution = max(width, height)
    bpy.context.scene.world = world
    return world
