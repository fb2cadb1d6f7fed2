"""Generated geometry: meshes for primitives, metaballs for blend groups, following edits,
removed cleanly, ignored by export, and casting real Cycles shadows."""

import math

import bpy
import numpy as np
import pytest


@pytest.fixture
def geo(addon):
    return addon.operators.generated


@pytest.fixture
def prims(addon):
    return addon.operators.primitives


def verts(obj):
    co = np.empty(len(obj.data.vertices) * 3)
    obj.data.vertices.foreach_get("co", co)
    m = np.array(obj.matrix_world)
    return co.reshape(-1, 3) @ m[:3, :3].T + m[:3, 3]


def update(geo, scene):
    bpy.context.view_layer.update()
    return geo.update_geometry(scene, bpy.context.evaluated_depsgraph_get())


def generated(scene):
    return {o.softshadow.source_key: o for o in scene.objects if o.softshadow.generated}


def test_meshes_follow_the_primitives(geo, prims, scene):
    s = prims.add_primitive("SPHERE", (0, 0, 1), 0.5, 1.0, scene.collection)
    c = prims.add_primitive("SEGMENT", (3, 0, 1), 0.2, 2.0, scene.collection)
    t = prims.add_primitive("TRIANGLE", (0, 4, 1), 0.1, 1.0, scene.collection)
    res = update(geo, scene)
    assert sorted(res["built"]) == sorted([s.name, c.name, t.name]) and not res["errors"]
    gen = generated(scene)
    coll = geo.geometry_collection(scene)
    assert coll is not None and coll.name == "SoftShadow Geometry"
    assert all(o.name in coll.objects for o in gen.values())
    d = np.linalg.norm(verts(gen[s.name]) - (0, 0, 1), axis=1)
    assert d.max() == pytest.approx(0.5, abs=1e-4) and d.min() > 0.45
    v = verts(gen[c.name])
    assert v[:, 0].min() == pytest.approx(3 - 1 - 0.2, abs=5e-3)   # capsule of length 2
    assert v[:, 0].max() == pytest.approx(3 + 1 + 0.2, abs=5e-3)
    v = verts(gen[t.name])
    assert v[:, 2].max() == pytest.approx(1.1, abs=5e-3)          # rounded triangle, r 0.1
    assert gen[s.name].softshadow.source == s


def test_unchanged_primitives_are_not_rebuilt_and_edits_are_followed(geo, prims, scene):
    s = prims.add_primitive("SPHERE", (0, 0, 0), 0.5, 1.0, scene.collection)
    update(geo, scene)
    mesh = generated(scene)[s.name].data
    assert update(geo, scene)["built"] == []
    assert generated(scene)[s.name].data == mesh
    s.location = (2, 0, 0)
    bpy.context.view_layer.update()  # the depsgraph handler follows the edit
    centre = verts(generated(scene)[s.name]).mean(axis=0)
    assert centre == pytest.approx([2, 0, 0], abs=1e-2)
    s.empty_display_size = 1.0
    bpy.context.view_layer.update()
    d = np.linalg.norm(verts(generated(scene)[s.name]) - (2, 0, 0), axis=1)
    assert d.max() == pytest.approx(1.0, abs=1e-3)
    s.softshadow.kind = "NONE"
    assert s.name in update(geo, scene)["removed"]
    assert generated(scene) == {}


def test_blend_group_becomes_one_metaball(geo, prims, scene):
    a = prims.add_primitive("SPHERE", (0, 0, 0), 0.5, 1.0, scene.collection)
    b = prims.add_primitive("SEGMENT", (0.6, 0, 0), 0.3, 1.0, scene.collection)
    for o in (a, b):
        o.softshadow.group = "blob"
    update(geo, scene)
    gen = generated(scene)
    assert list(gen) == ["group:blob"]
    mb = gen["group:blob"]
    assert mb.type == "META" and mb.name == "SoftShadow Blend blob"
    types = sorted(e.type for e in mb.data.elements)
    assert types == ["BALL", "CAPSULE"]
    ball = next(e for e in mb.data.elements if e.type == "BALL")
    # a lone element of this radius has its surface at the primitive's radius
    s, t = ball.stiffness, mb.data.threshold
    assert ball.radius * math.sqrt(1 - (t / s) ** (1 / 3)) == pytest.approx(0.5, rel=1e-5)


def test_metaball_primitives_are_their_own_surface(geo, scene):
    mb = bpy.data.metaballs.new("Blob")
    mb.elements.new(type="BALL")
    obj = bpy.data.objects.new("Blob", mb)
    scene.collection.objects.link(obj)
    obj.softshadow.kind = "METABALL"
    update(geo, scene)
    assert generated(scene) == {}


def test_export_ignores_generated_geometry_and_hides_its_shadow(addon, geo, prims, scene):
    export = addon.operators.export
    lamp = bpy.data.lights.new("Key", "POINT")
    lamp.softshadow.enabled = True
    scene.collection.objects.link(bpy.data.objects.new("Key", lamp))
    prims.add_primitive("SPHERE", (0, 0, 1), 0.5, 1.0, scene.collection)
    bpy.context.view_layer.update()
    before = export.scene_description(scene)
    update(geo, scene)
    assert export.scene_description(scene) == before
    gen = list(generated(scene).values())
    assert set(gen) <= set(export.shadow_casters_to_hide(scene))


def test_bad_primitives_are_skipped_and_named(geo, prims, scene):
    s = prims.add_primitive("SPHERE", (0, 0, 0), 0.5, 1.0, scene.collection)
    s.scale = (0, 0, 0)
    res = update(geo, scene)
    assert "scale is zero" in res["errors"][s.name] and generated(scene) == {}


def test_remove_geometry_leaves_nothing(geo, prims, scene):
    a = prims.add_primitive("SPHERE", (0, 0, 0), 0.5, 1.0, scene.collection)
    b = prims.add_primitive("SPHERE", (2, 0, 0), 0.5, 1.0, scene.collection)
    b.softshadow.group = "g"
    meshes, metaballs = len(bpy.data.meshes), len(bpy.data.metaballs)
    assert bpy.ops.softshadow.generate_geometry() == {"FINISHED"}
    assert len(generated(scene)) == 2
    assert bpy.ops.softshadow.remove_geometry() == {"FINISHED"}
    assert generated(scene) == {} and geo.geometry_collection(scene) is None
    assert (len(bpy.data.meshes), len(bpy.data.metaballs)) == (meshes, metaballs)
    assert "SoftShadow Geometry" not in bpy.data.collections
    assert a.softshadow.kind == "SPHERE"
    assert not bpy.ops.softshadow.remove_geometry.poll()


def test_handler_registered_and_removed(geo):
    assert geo.on_depsgraph_update in bpy.app.handlers.depsgraph_update_post
    geo.unregister()
    try:
        assert geo.on_depsgraph_update not in bpy.app.handlers.depsgraph_update_post
    finally:
        geo.register()
    assert list(bpy.app.handlers.depsgraph_update_post).count(geo.on_depsgraph_update) == 1


def _render_luminance(scene, path):
    r = scene.render
    r.engine = "CYCLES"
    r.resolution_x, r.resolution_y, r.resolution_percentage = 32, 24, 100
    scene.cycles.samples = 4
    scene.cycles.device = "CPU"
    scene.cycles.use_denoising = False
    scene.cycles.use_adaptive_sampling = False
    r.image_settings.file_format = "PNG"
    r.filepath = str(path)
    bpy.ops.render.render(write_still=True)
    img = bpy.data.images.load(str(path))
    px = np.empty(32 * 24 * 4, dtype=np.float32)
    img.pixels.foreach_get(px)
    bpy.data.images.remove(img)
    return px.reshape(24, 32, 4)[..., :3].mean(axis=2)  # row 0 = bottom (y = -3)


def test_generated_sphere_casts_a_cycles_shadow(geo, prims, scene, tmp_path):
    """A tiny Cycles render (32x24, 4 samples): the generated mesh of a sphere primitive at
    height 2 shadows the floor where a 45-degree sun puts it (y = 2), and nothing does once
    the geometry is removed."""
    bpy.ops.mesh.primitive_plane_add(size=20)
    sun = bpy.data.lights.new("Sun", "SUN")
    sun.energy = 3.0
    sun_obj = bpy.data.objects.new("Sun", sun)
    sun_obj.rotation_euler = (math.radians(45), 0, 0)  # light travels towards +y and down
    scene.collection.objects.link(sun_obj)
    cam = bpy.data.objects.new("Cam", bpy.data.cameras.new("Cam"))
    cam.location = (0, 0, 10)
    cam.data.type = "ORTHO"
    cam.data.ortho_scale = 8                            # x in [-4, 4], y in [-3, 3]
    scene.collection.objects.link(cam)
    scene.camera = cam
    prims.add_primitive("SPHERE", (0, 0, 2), 1.0, 1.0, scene.collection)
    update(geo, scene)
    lum = _render_luminance(scene, tmp_path / "with.png")
    shadow, lit = lum[20, 16], lum[20, 2]               # (0, 2) and (-3.5, 2) on the floor
    assert shadow < 0.5 * lit
    geo.remove_geometry(scene)
    lum = _render_luminance(scene, tmp_path / "without.png")
    assert lum[20, 16] == pytest.approx(lum[20, 2], rel=0.2)
