"""Scene export: the engine's scene description from small hand-made scenes (real bpy)."""

import json
import math

import bpy
import pytest
from mathutils import Euler, Vector


def link(scene, name, data=None):
    obj = bpy.data.objects.new(name, data)
    scene.collection.objects.link(obj)
    return obj


def sphere_empty(scene, name, loc=(0, 0, 0), size=1.0, scale=(1, 1, 1)):
    obj = link(scene, name)
    obj.empty_display_type = "SPHERE"
    obj.empty_display_size = size
    obj.location = loc
    obj.scale = scale
    obj.softshadow.kind = "SPHERE"
    return obj


def light(scene, name, kind, loc=(0, 0, 5), rot=(0, 0, 0), enabled=True):
    data = bpy.data.lights.new(name, kind)
    data.softshadow.enabled = enabled
    obj = link(scene, name, data)
    obj.location = loc
    obj.rotation_euler = rot
    return obj


def poly_curve(scene, name, points, bevel=0.1, radii=None, cyclic=False, kind="SEGMENTS"):
    data = bpy.data.curves.new(name, "CURVE")
    data.dimensions = "3D"
    data.bevel_depth = bevel
    sp = data.splines.new("POLY")
    sp.points.add(len(points) - 1)
    for i, (p, co) in enumerate(zip(sp.points, points, strict=True)):
        p.co = (*co, 1.0)
        p.radius = 1.0 if radii is None else radii[i]
    sp.use_cyclic_u = cyclic
    obj = link(scene, name, data)
    obj.softshadow.kind = kind
    return obj


def describe(export, scene, **kw):
    bpy.context.view_layer.update()
    return export.scene_description(scene, bpy.context.evaluated_depsgraph_get(), **kw)


def close(a, b, tol=1e-6):
    return all(abs(x - y) <= tol for x, y in zip(a, b, strict=True))


@pytest.fixture
def export(addon):
    return addon.operators.export


def test_sphere_and_point_light(export, scene):
    sphere_empty(scene, "Ball", loc=(1, 2, 3), size=0.5, scale=(1, 3, 2))
    lamp = light(scene, "Key", "POINT", loc=(0, 0, 10))
    lamp.data.shadow_soft_size = 0.25
    light(scene, "Fill", "POINT", enabled=False)  # not a soft-shadow light: left out
    d = describe(export, scene)
    assert d["format"] == "softshadow-scene" and d["version"] == 2
    assert d["combine"] == "max" and d["groups"] == {}
    assert len(d["lights"]) == 1
    lt = d["lights"][0]
    assert lt["type"] == "sphere" and lt["name"] == "Key" and lt["object"] == "Key"
    assert close(lt["position"], (0, 0, 10)) and lt["radius"] == pytest.approx(0.25)
    (p,) = d["primitives"]
    assert p["type"] == "sphere" and p["object"] == "Ball"
    assert close(p["center"], (1, 2, 3))
    assert p["radius"] == pytest.approx(0.5 * 3)           # display size x max world scale
    assert p["falloff_radius"] == pytest.approx(2 * 1.5)   # falloff scale 2
    assert "group" not in p
    json.dumps(d)  # JSON-ready


def test_lights_of_every_type(export, scene):
    sphere_empty(scene, "Ball")
    spot = light(scene, "Spot", "SPOT", loc=(0, 0, 4))
    spot.data.spot_size = 0.8
    spot.data.shadow_soft_size = 0.1
    sun = light(scene, "Sun", "SUN", rot=(math.pi / 2, 0, 0))  # -Z rotated to +Y
    sun.data.angle = 0.1
    area = light(scene, "Area", "AREA", loc=(1, 0, 3))
    area.data.shape = "RECTANGLE"
    area.data.size, area.data.size_y = 2.0, 0.5
    area.scale = (2, 3, 1)
    lights = {lt["object"]: lt for lt in describe(export, scene)["lights"]}
    assert lights["Spot"]["type"] == "spot"
    assert close(lights["Spot"]["direction"], (0, 0, -1))
    assert lights["Spot"]["spot_size"] == pytest.approx(0.8)
    assert lights["Spot"]["radius"] == pytest.approx(0.1)
    assert lights["Sun"]["type"] == "sun"
    assert close(lights["Sun"]["direction"], (0, 1, 0))
    assert lights["Sun"]["angle"] == pytest.approx(0.1)
    a = lights["Area"]
    assert a["type"] == "area" and a["shape"] == "RECTANGLE"
    assert a["size"] == pytest.approx(4.0) and a["size_y"] == pytest.approx(1.5)
    assert close(a["position"], (1, 0, 3)) and close(a["direction"], (0, 0, -1))


def test_curve_segments_and_groups(export, scene):
    light(scene, "Key", "POINT")
    c = poly_curve(scene, "Rope", [(0, 0, 0), (1, 0, 0), (1, 1, 0)], bevel=0.1, radii=[1, 2, 3])
    c.scale = (2, 2, 2)
    c.softshadow.group = "rope"
    c.softshadow.falloff_scale = 3.0
    scene.softshadow.combine = "multiply"
    g = scene.softshadow.groups.add()
    g.name, g.blend = "rope", "smooth"
    d = describe(export, scene)
    segs = d["primitives"]
    assert [s["type"] for s in segs] == ["segment", "segment"]
    assert close(segs[0]["p"], (0, 0, 0)) and close(segs[0]["q"], (2, 0, 0))
    assert close(segs[1]["q"], (2, 2, 0))
    assert segs[0]["radius_p"] == pytest.approx(0.2) and segs[0]["radius_q"] == pytest.approx(0.4)
    assert segs[1]["radius_q"] == pytest.approx(0.6)
    assert segs[1]["falloff_radius"] == pytest.approx([1.2, 1.8])
    assert all(s["group"] == "rope" for s in segs)
    assert d["groups"] == {"rope": {"blend": "smooth"}} and d["combine"] == "multiply"


def test_cyclic_curve_is_closed_and_bezier_sampled(export, scene):
    light(scene, "Key", "POINT")
    poly_curve(scene, "Loop", [(0, 0, 0), (1, 0, 0), (0, 1, 0)], cyclic=True)
    data = bpy.data.curves.new("Bez", "CURVE")
    data.bevel_depth = 0.1
    data.resolution_u = 4
    sp = data.splines.new("BEZIER")
    sp.bezier_points.add(1)
    for bp, x in zip(sp.bezier_points, (0.0, 3.0), strict=True):
        bp.co = (x, 5, 0)
        bp.handle_left_type = bp.handle_right_type = "AUTO"
    link(scene, "Bez", data).softshadow.kind = "SEGMENTS"
    prims = describe(export, scene)["primitives"]
    loop = [p for p in prims if p["object"] == "Loop"]
    assert len(loop) == 3 and close(loop[-1]["q"], (0, 0, 0))
    bez = [p for p in prims if p["object"] == "Bez"]
    assert len(bez) == 4                           # resolution_u spans per Bezier span
    assert close(bez[0]["p"], (0, 5, 0)) and close(bez[-1]["q"], (3, 5, 0))


def test_triangles_from_curve_and_mesh(export, scene):
    light(scene, "Key", "POINT")
    poly_curve(scene, "Tri", [(0, 0, 0), (1, 0, 0), (0, 1, 0)], bevel=0.05, cyclic=True,
               kind="TRIANGLES")
    mesh = bpy.data.meshes.new("Quad")
    mesh.from_pydata([(0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)], [], [(0, 1, 2, 3)])
    m = link(scene, "Quad", mesh)
    m.softshadow.kind = "TRIANGLES"
    m.softshadow.mesh_radius = 0.02
    prims = describe(export, scene)["primitives"]
    quad = [p for p in prims if p["object"] == "Quad"]
    tri = [p for p in prims if p["object"] == "Tri"]
    assert len(quad) == 2 and all(p["radii"] == pytest.approx([0.02] * 3) for p in quad)
    assert len(tri) == 1 and tri[0]["radii"] == pytest.approx([0.05] * 3)
    assert close(tri[0]["vertices"][1], (1, 0, 0))


def test_metaball_elements(export, scene):
    light(scene, "Key", "POINT")
    mb = bpy.data.metaballs.new("Blob")
    mb.threshold = 0.6
    ball = mb.elements.new(type="BALL")
    ball.co, ball.radius, ball.stiffness = (0, 0, 0), 1.0, 2.0
    cap = mb.elements.new(type="CAPSULE")
    cap.co, cap.radius, cap.stiffness, cap.size_x = (0, 0, 2), 0.5, 2.0, 1.0
    obj = link(scene, "Blob", mb)
    obj.location = (0, 0, 1)
    obj.softshadow.kind = "METABALL"
    d = describe(export, scene)
    s, g = d["primitives"]
    surface = math.sqrt(1 - (0.6 / 2.0) ** (1 / 3))
    assert s["type"] == "sphere" and close(s["center"], (0, 0, 1))
    assert s["radius"] == pytest.approx(surface) and s["falloff_radius"] == pytest.approx(1.0)
    assert g["type"] == "segment"
    assert close(g["p"], (-1, 0, 3)) and close(g["q"], (1, 0, 3))
    assert g["radius_p"] == pytest.approx(0.5 * surface)
    assert s["group"] == g["group"] == "Blob"
    assert d["groups"] == {"Blob": {"blend": "sum"}}


def test_disabled_hidden_and_generated_are_left_out(export, scene):
    light(scene, "Key", "POINT")
    sphere_empty(scene, "On")
    sphere_empty(scene, "Off").softshadow.enabled = False
    sphere_empty(scene, "Hidden").hide_render = True
    gen = sphere_empty(scene, "Gen")
    gen.softshadow.generated = True
    assert [p["object"] for p in describe(export, scene)["primitives"]] == ["On"]
    assert gen in export.shadow_casters_to_hide(scene)


def test_objects_outside_the_view_layer_are_left_out(export, scene):
    light(scene, "Key", "POINT")
    sphere_empty(scene, "In")
    coll = bpy.data.collections.new("Off")
    scene.collection.children.link(coll)
    out = sphere_empty(scene, "Out")
    scene.collection.objects.unlink(out)
    coll.objects.link(out)
    bpy.context.view_layer.layer_collection.children["Off"].exclude = True
    assert [p["object"] for p in describe(export, scene)["primitives"]] == ["In"]


def test_evaluated_positions_follow_parents(export, scene):
    light(scene, "Key", "POINT")
    parent = link(scene, "Parent")
    parent.location = (10, 0, 0)
    parent.rotation_euler = Euler((0, 0, math.pi / 2))
    child = sphere_empty(scene, "Child", loc=(1, 0, 0))
    child.parent = parent
    (p,) = describe(export, scene)["primitives"]
    assert close(p["center"], Vector((10, 1, 0)), tol=1e-5)


def test_shadow_casters_to_hide(export, scene):
    light(scene, "Key", "POINT")
    mesh = link(scene, "Body", bpy.data.meshes.new("Body"))
    link(scene, "Other", bpy.data.meshes.new("Other"))
    proxy = sphere_empty(scene, "Proxy")
    proxy.softshadow.shadow_of = mesh
    rope = poly_curve(scene, "Rope", [(0, 0, 0), (1, 0, 0)])  # a bevelled curve renders itself
    names = [o.name for o in export.shadow_casters_to_hide(scene)]
    assert names == sorted(["Body", rope.name])


@pytest.mark.parametrize("case, match", [
    ("no_light", r"Scene '.*': no light casts"),
    ("zero_scale", r"'Ball': scale is zero"),
    ("zero_radius", r"'Ball': radius .*must be > 0, got 0"),
    ("nan_radius", r"'Ball': radius .*must be > 0, got nan"),
    ("cube_empty", r"'Ball': kind SPHERE needs an empty of display type Sphere"),
    ("one_point_curve", r"Curve 'Rope': spline 0 has 1 point"),
    ("no_bevel", r"Object 'Rope': spline 0 point 0 radius .*bevel depth 0"),
    ("four_point_triangle", r"Curve 'Rope': spline 0 has 4 point\(s\); a triangle needs"),
    ("plane_element", r"Metaball 'Blob': element 0 is PLANE"),
    ("falloff_below_radius", r"'Ball': falloff radius .* must be at least the radius"),
    ("nan_location", r"'Ball': location is not finite"),
    ("portal", r"Light 'Portal': a light portal emits no light"),
    ("too_many", r"Curve 'Rope': about 25600 segments is more than the limit of 20000"),
    ("dense_mesh", r"Mesh 'Dense': 5120 triangles is more than the limit of 2000"),
])
def test_bad_input_names_object_and_field(export, scene, case, match):
    if case != "no_light":
        light(scene, "Key", "POINT")
    ball = sphere_empty(scene, "Ball")
    if case == "zero_scale":
        ball.scale = (0, 0, 0)
    elif case == "zero_radius":
        ball.softshadow.radius_scale = 0.0
    elif case == "nan_radius":
        ball.softshadow.radius_scale = float("nan")
    elif case == "cube_empty":
        ball.empty_display_type = "CUBE"
    elif case == "one_point_curve":
        poly_curve(scene, "Rope", [(0, 0, 0)])
    elif case == "no_bevel":
        poly_curve(scene, "Rope", [(0, 0, 0), (1, 0, 0)], bevel=0.0)
    elif case == "four_point_triangle":
        poly_curve(scene, "Rope", [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)],
                   kind="TRIANGLES")
    elif case == "plane_element":
        mb = bpy.data.metaballs.new("Blob")
        mb.elements.new(type="PLANE")
        link(scene, "Blob", mb).softshadow.kind = "METABALL"
    elif case == "falloff_below_radius":
        ball.softshadow.falloff_scale = 0.5
    elif case == "nan_location":
        ball.location = (float("nan"), 0, 0)
    elif case == "portal":
        light(scene, "Portal", "AREA").data.cycles.is_portal = True
    elif case == "dense_mesh":
        bpy.ops.mesh.primitive_ico_sphere_add(subdivisions=5)
        bpy.context.active_object.name = "Dense"
        bpy.context.active_object.softshadow.kind = "TRIANGLES"
    elif case == "too_many":
        data = bpy.data.curves.new("Rope", "CURVE")
        data.resolution_u = 64
        data.splines.new("BEZIER").bezier_points.add(399)
        link(scene, "Rope", data).softshadow.kind = "SEGMENTS"
    before = len(bpy.data.objects), [o.softshadow.kind for o in bpy.data.objects]
    with pytest.raises(export.ExportError, match=match):
        describe(export, scene)
    assert (len(bpy.data.objects), [o.softshadow.kind for o in bpy.data.objects]) == before


def test_engine_reads_the_description(export, scene):
    light(scene, "Key", "POINT")
    sphere_empty(scene, "Ball")
    poly_curve(scene, "Rope", [(0, 0, 0), (1, 0, 0)])
    d = describe(export, scene)
    from softshadow.softshadow_addon import scene as engine_scene
    parsed = engine_scene.parse_scene(json.loads(json.dumps(d)))
    assert len(parsed.primitives) == 2 and parsed.lights[0].name == "Key"
    # the format's name and version are the engine's own, not a second copy
    assert (d["format"], d["version"]) == (engine_scene.FORMAT, engine_scene.VERSION)
    assert (export.FORMAT, export.VERSION) == (engine_scene.FORMAT, engine_scene.VERSION)


def test_every_kind_exports_as_the_entry_types_of_the_table(addon, export, scene):
    """Each kind of the table in kinds.py has a builder, and what it writes is an engine type."""
    from softshadow.softshadow_addon.types import PRIMITIVE_TYPES

    kinds = addon.operators.kinds
    assert set(export.primitives._PRIMITIVE_BUILDERS) == set(kinds.PRIMITIVE_KINDS)
    for kind in kinds.KINDS:
        assert set(kind.entry_types) <= set(PRIMITIVE_TYPES), kind
    light(scene, "Key", "POINT")
    sphere_empty(scene, "Ball")
    poly_curve(scene, "Rope", [(0, 0, 0), (1, 0, 0)])
    d = describe(export, scene)
    for p in d["primitives"]:
        kind = bpy.data.objects[p["object"]].softshadow.kind
        assert p["type"] in kinds.BY_VALUE[kind].entry_types


def test_animated_positions_at_the_current_frame(export, scene):
    light(scene, "Key", "POINT")
    ball = sphere_empty(scene, "Ball", loc=(0, 0, 0))
    ball.keyframe_insert("location", frame=1)
    ball.location = (4, 0, 0)
    ball.keyframe_insert("location", frame=11)
    scene.frame_set(6)
    (p,) = export.scene_description(scene)["primitives"]
    assert close(p["center"], (2, 0, 0), tol=1e-4)  # symmetric ease: the midpoint
    scene.frame_set(11)
    (p,) = export.scene_description(scene)["primitives"]
    assert close(p["center"], (4, 0, 0))
