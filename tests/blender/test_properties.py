"""Stored settings: defaults, and every field surviving save and reload of the .blend."""

import math

import bpy
import pytest


def test_defaults(scene):
    obj = bpy.data.objects.new("E", None)
    scene.collection.objects.link(obj)
    ss = obj.softshadow
    assert (ss.enabled, ss.kind, ss.radius_scale, ss.falloff_scale, ss.group, ss.shadow_of) == (
        True, "NONE", 1.0, 2.0, "", None)
    light = bpy.data.lights.new("L", "POINT").softshadow
    assert (light.enabled, light.strength) == (False, 1.0)
    sc = scene.softshadow
    assert (sc.model, sc.samples, sc.output_dir, sc.aa, sc.engine, sc.render_samples,
            sc.combine) == ("physical", 64, "//softshadow/", 1, "CYCLES", 16, "max")


def test_enum_items_are_the_fixed_names(addon):
    props = addon.operators.properties
    assert [i[0] for i in props.KIND_ITEMS] == ["NONE", "SPHERE", "SEGMENTS", "TRIANGLES",
                                                "METABALL"]
    # one table owns the kinds: the property, the conversions and the list's icons derive it
    kinds = addon.operators.kinds
    assert props.KIND_ITEMS == kinds.ENUM_ITEMS
    assert addon.operators.primitives.KIND_OF == kinds.OBJECT_TYPES
    assert set(addon.operators.ui.KIND_ICONS) == {i[0] for i in props.KIND_ITEMS}
    assert {kinds.ADD_KIND[i[0]] for i in addon.operators.primitives.ADD_ITEMS} <= set(
        kinds.PRIMITIVE_KINDS)
    assert [i[0] for i in props.MODEL_ITEMS] == ["paper", "exact_tangent", "smooth",
                                                 "physical", "reference"]
    assert [i[0] for i in props.COMBINE_ITEMS] == ["max", "multiply"]
    assert [i[0] for i in props.BLEND_ITEMS] == ["sum", "smooth", "union"]


def test_settings_survive_save_and_reload(scene, tmp_path):
    mesh = bpy.data.objects.new("Body", bpy.data.meshes.new("Body"))
    scene.collection.objects.link(mesh)
    obj = bpy.data.objects.new("Ball", None)
    scene.collection.objects.link(obj)
    ss = obj.softshadow
    ss.enabled, ss.kind, ss.radius_scale, ss.falloff_scale = False, "SPHERE", 0.75, 3.5
    ss.group, ss.shadow_of, ss.mesh_radius = "blob", mesh, 0.125
    light = bpy.data.lights.new("Key", "SPOT")
    light.softshadow.enabled, light.softshadow.strength = True, 0.25
    scene.collection.objects.link(bpy.data.objects.new("Key", light))
    sc = scene.softshadow
    sc.model, sc.samples, sc.output_dir, sc.aa = "reference", 128, "//out/", 3
    sc.engine, sc.render_samples, sc.combine = "EEVEE", 8, "multiply"
    g = sc.groups.add()
    g.name, g.blend = "blob", "smooth"

    path = str(tmp_path / "settings.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.read_homefile(use_empty=True)
    assert "Ball" not in bpy.data.objects
    bpy.ops.wm.open_mainfile(filepath=path, load_ui=False, use_scripts=False)

    obj = bpy.data.objects["Ball"]
    ss = obj.softshadow
    assert (ss.enabled, ss.kind, ss.group) == (False, "SPHERE", "blob")
    assert math.isclose(ss.radius_scale, 0.75) and math.isclose(ss.falloff_scale, 3.5)
    assert math.isclose(ss.mesh_radius, 0.125)
    assert ss.shadow_of == bpy.data.objects["Body"]
    light = bpy.data.lights["Key"].softshadow
    assert light.enabled and math.isclose(light.strength, 0.25)
    sc = bpy.context.scene.softshadow
    assert (sc.model, sc.samples, sc.output_dir, sc.aa, sc.engine, sc.render_samples,
            sc.combine) == ("reference", 128, "//out/", 3, "EEVEE", 8, "multiply")
    assert [(g.name, g.blend) for g in sc.groups] == [("blob", "smooth")]


def test_shadow_of_offers_meshes_and_export_refuses_others(addon, scene):
    export = addon.operators.export
    obj = bpy.data.objects.new("Ball", None)
    obj.empty_display_type = "SPHERE"
    obj.softshadow.kind = "SPHERE"
    cam = bpy.data.objects.new("Cam", bpy.data.cameras.new("Cam"))
    for o in (obj, cam):
        scene.collection.objects.link(o)
    poll = addon.operators.properties._poll_mesh
    assert not poll(None, cam)
    obj.softshadow.shadow_of = cam  # Python can still set it: the export names it
    with pytest.raises(export.ExportError, match="'Ball': shadow_of 'Cam' is a camera"):
        export.primitive_entries(obj)


def test_unregister_removes_the_properties(addon):
    props = addon.operators.properties
    props.unregister()
    try:
        assert not hasattr(bpy.types.Object, "softshadow")
        assert not hasattr(bpy.types.Scene, "softshadow")
        assert not hasattr(bpy.types.Light, "softshadow")
    finally:
        props.register()
    assert hasattr(bpy.types.Object, "softshadow")
