"""Issue 16 item 5 on real bpy: reach. The Shift+A "Shadow Primitive" submenu and the Object
menus, single-line tooltips, Title Case, lengths as distances, a working list search,
translation-ready strings, keyframe decorators on animatable settings, the UI bake's options."""

import ast
import inspect
import re

import bpy
import pytest

SMALL_WORDS = {"a", "an", "and", "as", "at", "by", "for", "from", "in", "of", "on", "or",
               "the", "to", "with"}


@pytest.fixture
def ui(addon):
    return addon.operators.ui


def _classes(addon):
    return addon.operators.all_classes()


def _props(addon):
    """(owner name, property) of every registered Soft Shadows property and operator option."""
    out = []
    owners = [bpy.types.Object.bl_rna.properties["softshadow"].fixed_type,
              bpy.types.Light.bl_rna.properties["softshadow"].fixed_type,
              bpy.types.Scene.bl_rna.properties["softshadow"].fixed_type,
              bpy.types.Scene.bl_rna.properties["softshadow"].fixed_type.properties[
                  "groups"].fixed_type]
    for owner in owners:
        out += [(owner.identifier, p) for p in owner.properties if p.identifier != "rna_type"]
    for cls in _classes(addon):
        if issubclass(cls, bpy.types.Operator):
            module, name = cls.bl_idname.split(".")
            rna = getattr(getattr(bpy.ops, module), name).get_rna_type()
            out += [(cls.bl_idname, p) for p in rna.properties if p.identifier != "rna_type"]
    return out


def _title_case(text):
    words = re.findall(r"[A-Za-z][A-Za-z'-]*", text)
    return all(w[0].isupper() or (i and w in SMALL_WORDS) for i, w in enumerate(words))


def test_shift_a_has_a_shadow_primitive_submenu(ui, scene):
    add = bpy.types.SOFTSHADOW_MT_add
    assert add.bl_label == "Shadow Primitive"
    assert ui.draw_add_menu in bpy.types.VIEW3D_MT_add._dyn_ui_initialize()
    for menu in ("VIEW3D_MT_object", "VIEW3D_MT_object_context_menu"):
        assert ui.draw_object_menu in getattr(bpy.types, menu)._dyn_ui_initialize()
    src = inspect.getsource(ui.SOFTSHADOW_MT_add.draw)
    assert "kinds.ADDABLE" in src  # Sphere / Capsule / Triangle, from the table
    assert [a.label for a in ui.kinds.ADDABLE] == ["Sphere", "Capsule", "Triangle"]
    for value, want in (("SPHERE", "sphere"), ("SEGMENT", "segment"), ("TRIANGLE", "triangle")):
        assert bpy.ops.softshadow.add_primitive(kind=value) == {"FINISHED"}
        obj = bpy.context.active_object
        assert obj.softshadow.kind == ui.kinds.ADD_KIND[value], want


def test_tooltips_are_single_lines(addon):
    shown = (bpy.types.Operator, bpy.types.Panel, bpy.types.Menu, bpy.types.UIList)
    for cls in _classes(addon):  # their docstrings are their tooltips
        if issubclass(cls, shown):
            assert cls.__doc__ and "\n" not in cls.__doc__.strip(), cls.__name__
    for owner, prop in _props(addon):
        assert "\n" not in prop.description, (owner, prop.identifier)


def test_labels_are_title_case(addon):
    for cls in _classes(addon):
        if hasattr(cls, "bl_label"):
            assert _title_case(cls.bl_label), cls.bl_label
    for owner, prop in _props(addon):
        assert _title_case(prop.name), (owner, prop.name)
        for item in getattr(prop, "enum_items", ()):
            assert _title_case(item.name), (owner, prop.identifier, item.name)


def test_lengths_are_distances(addon):
    lengths = [(o, p) for o, p in _props(addon) if p.type == "FLOAT" and p.unit == "LENGTH"]
    assert len(lengths) >= 4
    for owner, prop in lengths:
        assert prop.subtype == "DISTANCE", (owner, prop.identifier)


def test_the_primitives_list_search_filters_by_name(ui, scene):
    objs = []
    for name in ("Arm.L", "Arm.R", "Head", "Plain"):
        o = bpy.data.objects.new(name, None)
        scene.collection.objects.link(o)
        o.softshadow.kind = "NONE" if name == "Plain" else "SPHERE"
        objs.append(o)
    assert ui.primitive_filter_flags(objs, 1) == [1, 1, 1, 0]
    assert ui.primitive_filter_flags(objs, 1, "arm") == [1, 1, 0, 0]
    assert ui.primitive_filter_flags(objs, 1, "arm", invert=True) == [0, 0, 1, 0]
    assert ui.primitive_filter_flags(objs, 1, "*.r") == [0, 1, 0, 0]
    assert "self.filter_name" in inspect.getsource(ui.SOFTSHADOW_UL_primitives.filter_items)


def _text_arguments(module):
    tree = ast.parse(inspect.getsource(module))
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            for kw in node.keywords:
                if kw.arg == "text":
                    yield kw.value


def test_drawn_strings_are_translation_ready(ui):
    """Every literal label drawn goes through iface_ (property names and tooltips are
    translated by Blender itself); reports go through tip_."""
    for value in _text_arguments(ui):
        if isinstance(value, ast.Constant):
            assert value.value == "", value.value
        elif isinstance(value, ast.Call):
            assert getattr(value.func, "id", None) == "iface_" or (
                isinstance(value.func, ast.Attribute)
                and getattr(value.func.value, "func", None) is not None
                and value.func.value.func.id == "iface_"), ast.dump(value)
    from softshadow.operators import primitives

    assert "tip_(" in inspect.getsource(primitives.SOFTSHADOW_OT_clear.execute)


def test_animatable_settings_show_keyframe_decorators(ui, scene):
    for draw in (ui.draw_object_settings, ui.draw_light_settings):
        assert "use_property_decorate = True" in inspect.getsource(draw)
    obj = bpy.data.objects.new("Ball", None)
    scene.collection.objects.link(obj)
    ss = obj.softshadow
    for key in ("enabled", "radius_scale", "falloff_scale", "mesh_radius"):
        assert ss.bl_rna.properties[key].is_animatable, key
        assert ss.keyframe_insert(key, frame=1)
    for key in ("group", "shadow_of", "show_in_bake"):
        assert not ss.bl_rna.properties[key].is_animatable, key


def test_the_ui_bake_takes_the_scene_range_and_samples(addon, scene):
    operator = addon.operators.bake.operator
    scene.frame_start, scene.frame_end = 3, 7
    scene.cycles.samples = 33
    sc = scene.softshadow
    assert sc.use_scene_frames and sc.use_scene_samples  # the defaults
    assert operator.ui_bake_options(scene) == {"frames": (3, 7), "render_samples": 33}
    sc.use_scene_frames, sc.frame_start, sc.frame_end = False, 4, 5
    sc.use_scene_samples, sc.render_samples = False, 8
    assert operator.ui_bake_options(scene) == {"frames": (4, 5), "render_samples": 8}
    sc.engine, sc.use_scene_samples = "EEVEE", True
    scene.eevee.taa_render_samples = 12
    assert operator.ui_bake_options(scene)["render_samples"] == 12
    src = inspect.getsource(operator.SOFTSHADOW_OT_bake.job_done)
    assert "self._job.out_dir" in src  # the finish report names the output folder
