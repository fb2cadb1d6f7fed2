"""Issue 16 item 3, guard rails, on real bpy: every primitive kind on every object type gives a
result or a clear message naming the object (never a traceback), through the bake's export
and Generate Geometry; operators that can be greyed out say why; the bake's cheap pre-check;
the curve converters' bevel dialog."""

import ast
import importlib.util
import inspect
import textwrap
from pathlib import Path

import bpy
import pytest

_spec = importlib.util.spec_from_file_location(
    "scene_builders", Path(__file__).with_name("scene_builders.py"))
sb = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(sb)

OBJECT_TYPES = ("EMPTY", "MESH", "CURVE", "META", "LIGHT", "CAMERA", "ARMATURE", "FONT")
KINDS = ("SPHERE", "SEGMENTS", "TRIANGLES", "METABALL")


@pytest.fixture
def mods(addon):
    ops = addon.operators
    return ops.kinds, ops.export, ops.bake


def _data(object_type, name):
    """Data for an object of ``object_type`` that would export for its own kind."""
    if object_type == "EMPTY":
        return None
    if object_type == "MESH":
        mesh = bpy.data.meshes.new(name)
        mesh.from_pydata([(0, 0, 1), (1, 0, 1), (0, 1, 1)], [], [(0, 1, 2)])
        return mesh
    if object_type == "CURVE":
        data = bpy.data.curves.new(name, "CURVE")
        data.dimensions, data.bevel_depth = "3D", 0.1
        sp = data.splines.new("POLY")
        sp.points.add(2)
        for p, co in zip(sp.points, [(0, 0, 1), (1, 0, 1), (0, 1, 1)], strict=True):
            p.co = (*co, 1.0)
        return data
    if object_type == "META":
        mb = bpy.data.metaballs.new(name)
        mb.elements.new(type="BALL").co = (0, 0, 1)
        return mb
    if object_type == "LIGHT":
        return bpy.data.lights.new(name, "POINT")
    if object_type == "CAMERA":
        return bpy.data.cameras.new(name)
    if object_type == "ARMATURE":
        return bpy.data.armatures.new(name)
    return bpy.data.curves.new(name, "FONT")


def _pair_scene(object_type, kind):
    scene = sb.base_scene(16, 12)
    sb.add_point_light(scene, "Lamp", (0, 0, 4))
    obj = bpy.data.objects.new("Thing", _data(object_type, "Thing"))
    if object_type == "EMPTY":
        obj.empty_display_type = "SPHERE"
    obj.location = (0, 0, 0.5)
    scene.collection.objects.link(obj)
    obj.softshadow.kind = kind
    bpy.context.view_layer.update()
    return scene, obj


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("object_type", OBJECT_TYPES)
def test_every_type_and_kind_pair_gives_a_result_or_a_clear_error(mods, scene, tmp_path,
                                                                  object_type, kind):
    """The 32 pairs: the bake's input check and Generate Geometry either succeed or name the
    object; the sidebar offers exactly the kinds that export."""
    kinds, export, bake = mods
    scene, obj = _pair_scene(object_type, kind)
    offered = kind in kinds.kinds_for(object_type)
    steps = bake.bake_steps(scene, tmp_path / "out")
    try:
        next(steps)  # the input check runs before the first step
        exported = True
    except bake.BakeInputError as exc:
        exported = False
        assert "'Thing'" in str(exc) and "Traceback" not in str(exc)
    finally:
        steps.close()
    assert exported == offered, (object_type, kind)
    res = bpy.ops.softshadow.generate_geometry()
    assert res == {"FINISHED"}
    assert ("Thing" in addon_errors(scene)) == (not offered)
    if not offered:
        why = kinds.mismatch(kind, object_type)
        assert why and kinds.LABELS[kind] in why
        with pytest.raises(export.ExportError, match="'Thing'"):
            export.primitive_entries(obj, bpy.context.evaluated_depsgraph_get())


def addon_errors(scene):
    """Generate Geometry's messages per object (its warnings), read from the function."""
    from softshadow.operators import generated

    return generated.update_geometry(scene, bpy.context.evaluated_depsgraph_get())["errors"]


def test_the_sidebar_offers_only_valid_kinds(mods):
    kinds, _, _ = mods
    assert kinds.kinds_for("EMPTY") == ("NONE", "SPHERE")
    assert kinds.kinds_for("CURVE") == ("NONE", "SEGMENTS", "TRIANGLES")
    assert kinds.kinds_for("MESH") == ("NONE", "TRIANGLES")
    assert kinds.kinds_for("META") == ("NONE", "METABALL")
    for t in ("LIGHT", "CAMERA", "ARMATURE", "FONT"):
        assert kinds.kinds_for(t) == ("NONE",)
    assert "prop_enum" in inspect.getsource(
        __import__("softshadow.operators.ui", fromlist=["x"]).draw_kind_choice)


# --------------------------------------------------------------------------- poll messages


def _operator_classes(addon):
    return [c for c in addon.operators.all_classes() if issubclass(c, bpy.types.Operator)]


def test_every_operator_that_can_be_greyed_out_says_why(addon):
    """Each poll that can return False goes through compat.poll_refused (poll_message_set)."""
    for cls in _operator_classes(addon):
        if "poll" not in cls.__dict__:
            continue
        src = inspect.getsource(cls.poll.__func__)
        tree = ast.parse(textwrap.dedent(src))
        returns = [n for n in ast.walk(tree) if isinstance(n, ast.Return)]
        plain = [r for r in returns if not (isinstance(r.value, ast.Constant)
                                            and r.value.value is True)]
        assert "poll_refused" in src or "_active_mesh" in src, cls.__name__
        assert plain, cls.__name__


@pytest.mark.parametrize("op, needle", [
    ("empties_to_spheres", "Select at least one empty"),
    ("curves_to_segments", "Select at least one curve"),
    ("curves_to_triangles", "Select at least one curve or mesh"),
    ("metaballs_to_primitives", "Select at least one metaball"),
    ("make_proxies", "Make a mesh the active object"),
    ("remove_proxies", "Make a mesh the active object"),
    ("clear", "Select at least one shadow primitive"),
    ("remove_geometry", "no generated geometry"),
    ("group_remove", "No blend group"),
    ("bake", "has no camera"),
])
def test_a_refused_call_gives_the_reason(scene, op, needle):
    with pytest.raises(RuntimeError, match=needle):
        getattr(bpy.ops.softshadow, op)()


def test_remove_proxies_of_a_mesh_without_proxies_says_so(scene):
    bpy.ops.mesh.primitive_cube_add()
    with pytest.raises(RuntimeError, match="has no shadow proxies"):
        bpy.ops.softshadow.remove_proxies()


# --------------------------------------------------------------------------- bake pre-check


def test_the_bake_pre_check_names_what_is_missing(mods, scene):
    _, export, _ = mods
    scene = sb.base_scene(16, 12)
    cam, scene.camera = scene.camera, None
    assert "has no camera" in export.bake_blockers(scene)
    scene.camera = cam
    assert "no light that casts" in export.bake_blockers(scene)
    with pytest.raises(RuntimeError, match="no light that casts"):
        bpy.ops.softshadow.bake()
    sb.add_point_light(scene, "Lamp", (0, 0, 4))
    assert "no shadow primitive" in export.bake_blockers(scene)
    ball = sb.add_sphere_primitive(scene, "Ball", (0, 0, 1), 0.5)
    assert export.bake_blockers(scene) is None and bpy.ops.softshadow.bake.poll()
    ball.softshadow.enabled = False  # a disabled primitive casts nothing
    assert "no shadow primitive" in export.bake_blockers(scene)


# --------------------------------------------------------------------------- bevel dialog


def test_curve_converters_ask_for_a_missing_bevel(addon, scene):
    """Without a window (the bpy module) invoke runs the conversion as called; the dialog is
    opened only with a window, offering SUGGESTED_BEVEL for curves without a bevel."""
    prims = addon.operators.primitives
    data = bpy.data.curves.new("Wire", "CURVE")
    sp = data.splines.new("POLY")
    sp.points.add(1)
    sp.points[1].co = (1, 0, 0, 1)
    wire = bpy.data.objects.new("Wire", data)
    scene.collection.objects.link(wire)
    assert prims.unbevelled([wire]) == [wire] and prims.SUGGESTED_BEVEL > 0
    for cls in (prims.SOFTSHADOW_OT_curves_to_segments,
                prims.SOFTSHADOW_OT_curves_to_triangles):
        assert "invoke_props_dialog" in inspect.getsource(cls.invoke)
    bpy.context.view_layer.objects.active = wire
    wire.select_set(True)
    with pytest.raises(RuntimeError, match="'Wire'.*bevel depth 0"):
        bpy.ops.softshadow.curves_to_segments("INVOKE_DEFAULT")
    assert bpy.ops.softshadow.curves_to_segments("INVOKE_DEFAULT", bevel=0.02) == {"FINISHED"}
    assert data.bevel_depth == pytest.approx(0.02)
