"""UI: panels where the issue puts them, the primitives list's filter, group operators, and the
bake button. (The bpy module has no window to draw in, so draw() itself is not run here.)"""

import bpy
import pytest


@pytest.fixture
def ui(addon):
    return addon.operators.ui


def test_panels_are_in_the_sidebar_tab_and_render_properties(ui):
    side = bpy.types.SOFTSHADOW_PT_view3d
    assert (side.bl_space_type, side.bl_region_type, side.bl_category) == (
        "VIEW_3D", "UI", "Soft Shadows")
    for cls in ui.classes:
        if issubclass(cls, bpy.types.Panel) and cls.bl_space_type == "VIEW_3D":
            assert cls.bl_category == "Soft Shadows"
    render = bpy.types.SOFTSHADOW_PT_render
    assert (render.bl_space_type, render.bl_region_type, render.bl_context) == (
        "PROPERTIES", "WINDOW", "render")
    assert bpy.types.SOFTSHADOW_PT_light.bl_context == "data"
    assert hasattr(bpy.types, "SOFTSHADOW_UL_primitives")
    assert hasattr(bpy.types, "SOFTSHADOW_UL_groups")


def test_primitive_list_shows_primitives_only(ui, scene):
    objs = []
    for name, kind, gen in (("A", "SPHERE", False), ("B", "NONE", False),
                            ("C", "SEGMENTS", False), ("Gen", "SPHERE", True)):
        o = bpy.data.objects.new(name, None)
        scene.collection.objects.link(o)
        o.softshadow.kind = kind
        o.softshadow.generated = gen
        objs.append(o)
    flags = ui.primitive_filter_flags(objs, 8)
    assert flags == [8, 0, 8, 0]


def test_the_bake_button_calls_the_bake_operator(ui):
    """The panels draw one action, the bake; there is no compare button without an operator."""
    _, ops = _drawn_names(ui)
    assert "softshadow.bake" in ops and hasattr(bpy.types, "SOFTSHADOW_OT_bake")
    assert "softshadow.compare" not in ops


def test_group_settings_sync_and_remove(ui, scene):
    for name, group in (("A", "blob"), ("B", "blob"), ("C", "")):
        o = bpy.data.objects.new(name, None)
        scene.collection.objects.link(o)
        o.softshadow.kind = "SPHERE"
        o.softshadow.group = group
    mb = bpy.data.objects.new("Goo", bpy.data.metaballs.new("Goo"))
    scene.collection.objects.link(mb)
    mb.softshadow.kind = "METABALL"
    assert ui.used_groups(scene) == ["Goo", "blob"]
    assert bpy.ops.softshadow.groups_sync() == {"FINISHED"}
    assert [g.name for g in scene.softshadow.groups] == ["Goo", "blob"]
    assert bpy.ops.softshadow.groups_sync() == {"FINISHED"}  # nothing twice
    assert len(scene.softshadow.groups) == 2
    scene.softshadow.groups_index = 0
    assert bpy.ops.softshadow.group_remove() == {"FINISHED"}
    assert [g.name for g in scene.softshadow.groups] == ["blob"]


def test_ui_operators_undoable_with_tooltips(ui):
    for cls in ui.classes:
        assert cls.__doc__
        if issubclass(cls, bpy.types.Operator):
            assert {"REGISTER", "UNDO"} <= set(cls.bl_options)


def _drawn_names(ui):
    """(property names, operator idnames) that ui.py's draw code passes to layout calls."""
    import ast
    import inspect

    props, ops = set(), set()
    for node in ast.walk(ast.parse(inspect.getsource(ui))):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute):
            strs = [a.value for a in node.args
                    if isinstance(a, ast.Constant) and isinstance(a.value, str)]
            if node.func.attr == "prop" and strs:
                props.add(strs[0])
            elif node.func.attr == "operator" and strs:
                ops.add(strs[0])
    return props, ops


def test_everything_drawn_exists(addon, ui):
    """Every property and operator the panels draw is registered (a typo there would only
    print an error at draw time)."""
    props, ops = _drawn_names(ui)
    known = set()
    for pg in addon.operators.properties.classes:
        known |= {p.identifier for p in pg.bl_rna.properties}
    assert props and props <= known, props - known
    ops |= {idname for idname, _ in ui.CONVERTERS}
    assert len(ops) >= 8
    for idname in ops:
        module, name = idname.split(".")
        assert hasattr(bpy.types, f"{module.upper()}_OT_{name}"), idname


def test_clicking_a_listed_primitive_selects_it(scene):
    a = bpy.data.objects.new("A", None)
    b = bpy.data.objects.new("B", None)
    for o in (a, b):
        scene.collection.objects.link(o)
        o.softshadow.kind = "SPHERE"
    a.select_set(True)
    scene.softshadow.primitives_index = list(scene.objects).index(b)
    assert b.select_get() and not a.select_get()
    assert bpy.context.view_layer.objects.active == b
