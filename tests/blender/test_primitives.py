"""Primitive operators on real bpy: each operator through bpy.ops, and bad input leaves the
scene exactly as it was (a snapshot of objects and their data before and after)."""

import math

import bpy
import pytest


def link(scene, name, data=None):
    obj = bpy.data.objects.new(name, data)
    scene.collection.objects.link(obj)
    return obj


def empty(scene, name, display="SPHERE", size=1.0, scale=(1, 1, 1), loc=(0, 0, 0)):
    obj = link(scene, name)
    obj.empty_display_type = display
    obj.empty_display_size = size
    obj.scale = scale
    obj.location = loc
    return obj


def curve(scene, name, points, bevel=0.1, cyclic=False):
    data = bpy.data.curves.new(name, "CURVE")
    data.dimensions = "3D"
    data.bevel_depth = bevel
    sp = data.splines.new("POLY")
    sp.points.add(len(points) - 1)
    for p, co in zip(sp.points, points, strict=True):
        p.co = (*co, 1.0)
    sp.use_cyclic_u = cyclic
    return link(scene, name, data)


def metaball(scene, name, types=("BALL",)):
    mb = bpy.data.metaballs.new(name)
    for t in types:
        el = mb.elements.new(type=t)
        el.radius = 1.0
    return link(scene, name, mb)


def select(*objs):
    for o in bpy.context.view_layer.objects:
        o.select_set(False)
    for o in objs:
        o.select_set(True)
    bpy.context.view_layer.objects.active = objs[0] if objs else None
    bpy.context.view_layer.update()


def snapshot():
    """Every object and its data, as plain values."""
    objs = {}
    for o in bpy.data.objects:
        ss = o.softshadow
        objs[o.name] = (o.type, tuple(o.location), tuple(o.scale), o.parent and o.parent.name,
                        ss.kind, ss.enabled, ss.group, ss.shadow_of and ss.shadow_of.name,
                        ss.radius_scale, ss.generated, o.data and o.data.name)
    data = {kind: sorted(d.name for d in getattr(bpy.data, kind))
            for kind in ("meshes", "curves", "metaballs", "collections", "lights")}
    curves = {c.name: (c.bevel_depth, [len(s.points) + len(s.bezier_points) for s in c.splines])
              for c in bpy.data.curves}
    return objs, data, curves


@pytest.fixture
def prims(addon):
    return addon.operators.primitives


@pytest.fixture
def export(addon):
    return addon.operators.export


def entries(export, obj):
    bpy.context.view_layer.update()
    return export.primitive_entries(obj, bpy.context.evaluated_depsgraph_get())


# --------------------------------------------------------------------------- good input


def test_empties_to_spheres(scene, export):
    a = empty(scene, "A", size=0.5, scale=(1, 4, 1))
    b = empty(scene, "B", size=2.0)
    cam = link(scene, "Cam", bpy.data.cameras.new("Cam"))  # not an empty: ignored
    select(a, b, cam)
    assert bpy.ops.softshadow.empties_to_spheres() == {"FINISHED"}
    assert (a.softshadow.kind, b.softshadow.kind, cam.softshadow.kind) == (
        "SPHERE", "SPHERE", "NONE")
    assert entries(export, a)[0]["radius"] == pytest.approx(2.0)
    assert entries(export, b)[0]["radius"] == pytest.approx(2.0)


def test_curves_to_segments(scene, export):
    c = curve(scene, "Rope", [(0, 0, 0), (1, 0, 0), (2, 0, 0)], bevel=0.2)
    c.scale = (3, 3, 3)
    select(c)
    assert bpy.ops.softshadow.curves_to_segments() == {"FINISHED"}
    assert c.softshadow.kind == "SEGMENTS"
    segs = entries(export, c)
    assert len(segs) == 2 and segs[0]["radius_p"] == pytest.approx(0.6)


def test_curves_without_bevel_get_the_default_bevel(scene, export):
    c = curve(scene, "Wire", [(0, 0, 0), (1, 0, 0)], bevel=0.0)
    select(c)
    assert bpy.ops.softshadow.curves_to_segments(bevel=0.05) == {"FINISHED"}
    assert c.data.bevel_depth == pytest.approx(0.05)
    assert entries(export, c)[0]["radius_p"] == pytest.approx(0.05)


def test_default_bevel_is_put_back_when_a_curve_fails(scene):
    wire = curve(scene, "Wire", [(0, 0, 0), (1, 0, 0)], bevel=0.0)
    dot = curve(scene, "Dot", [(0, 0, 0)], bevel=0.0)
    select(wire, dot)
    before = snapshot()
    assert bpy.ops.softshadow.curves_to_segments(bevel=0.05) == {"FINISHED"}  # Dot skipped
    assert dot.data.bevel_depth == 0.0 and dot.softshadow.kind == "NONE"
    assert wire.data.bevel_depth == pytest.approx(0.05) and wire.softshadow.kind == "SEGMENTS"
    objs, _, curves = snapshot()
    assert objs["Dot"] == before[0]["Dot"] and curves["Dot"] == before[2]["Dot"]


def test_curves_to_triangles_and_mesh_faces(scene, export):
    tri = curve(scene, "Tri", [(0, 0, 0), (1, 0, 0), (0, 1, 0)], cyclic=True)
    bpy.ops.mesh.primitive_cube_add(size=1)
    cube = bpy.context.active_object
    select(tri, cube)
    assert bpy.ops.softshadow.curves_to_triangles() == {"FINISHED"}
    assert (tri.softshadow.kind, cube.softshadow.kind) == ("TRIANGLES", "NONE")
    select(cube)
    assert bpy.ops.softshadow.curves_to_triangles(use_meshes=True) == {"FINISHED"}
    assert cube.softshadow.kind == "TRIANGLES"
    assert len(entries(export, cube)) == 12


def test_metaballs_to_primitives(scene, export):
    m = metaball(scene, "Blob", ("BALL", "CAPSULE"))
    select(m)
    assert bpy.ops.softshadow.metaballs_to_primitives() == {"FINISHED"}
    assert m.softshadow.kind == "METABALL"
    got = entries(export, m)
    assert [e["type"] for e in got] == ["sphere", "segment"]
    assert {e["group"] for e in got} == {"Blob"}


def test_add_primitive_at_cursor(scene, export):
    scene.cursor.location = (1, 2, 3)
    for kind, want in (("SPHERE", "sphere"), ("SEGMENT", "segment"), ("TRIANGLE", "triangle")):
        assert bpy.ops.softshadow.add_primitive(kind=kind, radius=0.25, size=2.0) == {"FINISHED"}
        obj = bpy.context.active_object
        (e,) = entries(export, obj)
        assert e["type"] == want
        pts = {"sphere": ["center"], "segment": ["p", "q"]}.get(want)
        verts = [e[k] for k in pts] if pts else e["vertices"]
        centre = [sum(v[i] for v in verts) / len(verts) for i in range(3)]
        assert centre == pytest.approx([1, 2, 3], abs=1e-5)
        assert e.get("radius", e.get("radius_p", (e.get("radii") or [0])[0])) == pytest.approx(
            0.25)


def test_make_proxies(scene, export):
    bpy.ops.mesh.primitive_cylinder_add(radius=0.3, depth=4, rotation=(0, math.pi / 2, 0))
    body = bpy.context.active_object
    select(body)
    assert bpy.ops.softshadow.make_proxies(spheres=2) == {"FINISHED"}
    proxies = [o for o in scene.objects if o.softshadow.shadow_of == body]
    assert len(proxies) == 3 and all(o.parent == body for o in proxies)
    capsule = next(o for o in proxies if o.softshadow.kind == "SEGMENTS")
    (seg,) = entries(export, capsule)
    assert seg["radius_p"] == pytest.approx(0.3, rel=1e-3)
    assert abs(seg["p"][0] - seg["q"][0]) == pytest.approx(4 - 2 * 0.3, rel=1e-3)  # along X
    assert body in export.shadow_casters_to_hide(scene)
    body.location.y = 5  # proxies follow the mesh
    assert entries(export, capsule)[0]["p"][1] == pytest.approx(5, abs=1e-5)


def test_clear(scene):
    a = empty(scene, "A")
    a.softshadow.kind = "SPHERE"
    a.softshadow.shadow_of = link(scene, "M", bpy.data.meshes.new("M"))
    select(a)
    assert bpy.ops.softshadow.clear() == {"FINISHED"}
    assert a.softshadow.kind == "NONE" and a.softshadow.shadow_of is None


def test_operators_are_undoable_with_tooltips(addon):
    for cls in addon.operators.primitives.classes:
        assert {"REGISTER", "UNDO"} <= set(cls.bl_options)
        assert cls.__doc__ and hasattr(cls, "poll")


def test_poll_needs_the_right_selection(scene):
    select(empty(scene, "A", display="CUBE"))
    assert not bpy.ops.softshadow.curves_to_segments.poll()
    assert not bpy.ops.softshadow.metaballs_to_primitives.poll()
    assert bpy.ops.softshadow.empties_to_spheres.poll()


# --------------------------------------------------------------------------- bad input


def _bad_scene(scene, case):
    """Build a scene for ``case``: (objects to select, operator, kwargs, name in the report)."""
    good = empty(scene, "Good")
    if case == "cube_empty":
        return [good, empty(scene, "Boxy", display="CUBE")], "empties_to_spheres", {}, "Boxy"
    if case == "zero_scale_empty":
        return [good, empty(scene, "Flat", scale=(0, 0, 0))], "empties_to_spheres", {}, "Flat"
    rope = curve(scene, "Rope", [(0, 0, 0), (1, 0, 0)])
    if case == "one_point_curve":
        return [rope, curve(scene, "Dot", [(0, 0, 0)])], "curves_to_segments", {}, "Dot"
    if case == "zero_bevel_curve":
        return [rope, curve(scene, "Thin", [(0, 0, 0), (1, 0, 0)], bevel=0.0)], \
            "curves_to_segments", {}, "Thin"
    if case == "zero_scale_curve":
        flat = curve(scene, "Squashed", [(0, 0, 0), (1, 0, 0)])
        flat.scale = (0, 0, 0)
        return [rope, flat], "curves_to_segments", {}, "Squashed"
    if case == "four_point_triangle":
        return [curve(scene, "Quad", [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)])], \
            "curves_to_triangles", {}, "Quad"
    if case == "plane_metaball":
        return [metaball(scene, "Ok"), metaball(scene, "Sheet", ("BALL", "PLANE"))], \
            "metaballs_to_primitives", {}, "Sheet"
    if case == "soft_metaball":
        m = metaball(scene, "Mushy")
        m.data.elements[0].stiffness = 0.5  # below the threshold 0.6: no surface
        return [m], "metaballs_to_primitives", {}, "Mushy"
    if case == "proxy_zero_scale_mesh":
        bpy.ops.mesh.primitive_cube_add()
        cube = bpy.context.active_object
        cube.name = "Crushed"
        cube.scale = (0, 0, 0)
        return [cube], "make_proxies", {}, "Crushed"
    if case == "proxy_one_vertex":
        mesh = bpy.data.meshes.new("Speck")
        mesh.from_pydata([(0, 0, 0)], [], [])
        return [link(scene, "Speck", mesh)], "make_proxies", {}, "Speck"
    raise AssertionError(case)


BAD_CASES = ["cube_empty", "zero_scale_empty", "one_point_curve",
             "zero_bevel_curve", "zero_scale_curve", "four_point_triangle", "plane_metaball",
             "soft_metaball", "proxy_zero_scale_mesh", "proxy_one_vertex"]


#: cases with a good object beside the bad one: the converter skips the bad one, converts the rest
MIXED_CASES = ["cube_empty", "zero_scale_empty", "one_point_curve", "zero_bevel_curve",
               "zero_scale_curve", "plane_metaball"]


@pytest.mark.parametrize("case", [c for c in BAD_CASES if c not in MIXED_CASES])
def test_bad_input_reports_the_object_and_changes_nothing(scene, case):
    objs, op, kwargs, name = _bad_scene(scene, case)
    select(*objs)
    before = snapshot()
    with pytest.raises(RuntimeError, match=f"'{name}'"):
        getattr(bpy.ops.softshadow, op)(**kwargs)
    assert snapshot() == before


@pytest.mark.parametrize("case", MIXED_CASES)
def test_converters_skip_a_bad_object_and_convert_the_rest(prims, scene, case):
    """Issue 16: one bad object in a selection no longer cancels the conversion of all."""
    objs, op, kwargs, name = _bad_scene(scene, case)
    bad = bpy.data.objects[name]
    good = [o for o in objs if o is not bad]
    select(*objs)
    before = snapshot()[0][name]
    assert getattr(bpy.ops.softshadow, op)(**kwargs) == {"FINISHED"}
    assert all(o.softshadow.kind != "NONE" for o in good)
    assert snapshot()[0][name] == before and bad.softshadow.kind == "NONE"
    for o in good:  # the plain function says what it skipped and why, naming the object
        o.softshadow.kind = "NONE"
    done, skipped = prims.convert(objs, getattr(bpy.types, _OP_CLASS[op]).kind,
                                  bpy.context.evaluated_depsgraph_get())
    assert done == good and list(skipped) == [name] and f"'{name}'" in skipped[name]


_OP_CLASS = {"empties_to_spheres": "SOFTSHADOW_OT_empties_to_spheres",
             "curves_to_segments": "SOFTSHADOW_OT_curves_to_segments",
             "metaballs_to_primitives": "SOFTSHADOW_OT_metaballs_to_primitives"}


def test_ui_ranges_are_what_the_export_accepts(prims, export, scene):
    """Issue 16: every value the UI allows exports; radius scale 0, falloff scale below 1 and a
    zero radius of a new primitive cannot be entered (one source: export.checks)."""
    checks = export.checks
    ball = empty(scene, "Ball")
    ball.softshadow.kind = "SPHERE"
    ball.softshadow.radius_scale = 0.0
    ball.softshadow.falloff_scale = 0.5
    assert ball.softshadow.radius_scale == pytest.approx(checks.MIN_RADIUS_SCALE)
    assert ball.softshadow.falloff_scale == pytest.approx(checks.MIN_FALLOFF_SCALE)
    (e,) = entries(export, ball)
    assert e["radius"] > 0 and e["falloff_radius"] >= e["radius"]
    props = bpy.ops.softshadow.add_primitive.get_rna_type().properties
    assert props["radius"].hard_min == pytest.approx(checks.MIN_LENGTH)
    assert props["size"].hard_min == pytest.approx(checks.MIN_LENGTH)
    assert bpy.ops.softshadow.add_primitive(kind="SPHERE", radius=0.0) == {"FINISHED"}
    (e,) = entries(export, bpy.context.active_object)
    assert e["radius"] == pytest.approx(checks.MIN_LENGTH)
    obj_props = ball.softshadow.bl_rna.properties
    assert obj_props["mesh_radius"].hard_min == pytest.approx(checks.MIN_LENGTH)


def test_negative_radius_is_refused(prims, scene):
    before = snapshot()
    for kind in ("SPHERE", "SEGMENT", "TRIANGLE"):
        with pytest.raises(prims.ExportError, match="radius must be > 0, got -1"):
            prims.add_primitive(kind, (0, 0, 0), -1.0, 1.0, scene.collection)
    assert snapshot() == before


def test_nothing_selected_is_a_clear_error(prims, scene):
    with pytest.raises(prims.ExportError, match="No empty object selected"):
        prims.convert([], "SPHERE")


def test_fit_proxies_pure():
    import numpy as np
    from softshadow.operators.primitives import fit_proxies

    rng = np.random.default_rng(1)
    t = rng.uniform(-2, 2, 500)
    ang = rng.uniform(0, 2 * np.pi, 500)
    pts = np.stack([0.5 * np.cos(ang), t, 0.5 * np.sin(ang)], axis=1)  # a tube along Y
    (p, q, r), balls = fit_proxies(pts, spheres=3)
    assert r == pytest.approx(0.5, rel=0.1)
    assert abs(p[1] - q[1]) == pytest.approx(4 - 2 * r, abs=0.05)
    assert abs(p[0] - q[0]) < 0.1 and len(balls) == 3
