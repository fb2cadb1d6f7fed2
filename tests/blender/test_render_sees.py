"""Issue 16 item 1 on real bpy: the export reads what the render sees. Evaluated curves (a hook
and an armature over three frames, shape keys), collection instances of a linked character
(the library written here), render visibility of collections and view layers, and settings a
library override keeps after save and reload."""

import importlib.util
from pathlib import Path

import bpy
import pytest

_spec = importlib.util.spec_from_file_location(
    "scene_builders", Path(__file__).with_name("scene_builders.py"))
sb = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(sb)


@pytest.fixture
def mods(addon):
    ops = addon.operators
    return ops.export, ops.bake, ops.render


def _rope(scene, name="Rope", points=((0, 0, 0), (1, 0, 0))):
    data = bpy.data.curves.new(name, "CURVE")
    data.dimensions, data.bevel_depth = "3D", 0.1
    sp = data.splines.new("POLY")
    sp.points.add(len(points) - 1)
    for p, co in zip(sp.points, points, strict=True):
        p.co = (*co, 1.0)
    obj = bpy.data.objects.new(name, data)
    scene.collection.objects.link(obj)
    return obj


def _segments_at(export, scene, frame):
    scene.frame_set(frame)
    desc = export.scene_description(scene, require_lights=False)
    return [(e["p"], e["q"]) for e in desc["primitives"] if e["type"] == "segment"]


def test_a_hooked_curve_shadow_follows_over_three_frames(mods, scene):
    export = mods[0]
    rope = _rope(scene)
    rope.softshadow.kind = "SEGMENTS"
    hook = bpy.data.objects.new("Hook", None)
    scene.collection.objects.link(hook)
    mod = rope.modifiers.new("Hook", "HOOK")
    mod.object = hook
    mod.vertex_indices_set([1])
    for frame, z in ((1, 0.0), (2, 1.0), (3, 2.0)):
        hook.location = (0, 0, z)
        hook.keyframe_insert("location", frame=frame)
    for frame, z in ((1, 0.0), (2, 1.0), (3, 2.0)):
        ((p, q),) = _segments_at(export, scene, frame)
        assert p == pytest.approx([0, 0, 0], abs=1e-5)
        assert q == pytest.approx([1, 0, z], abs=1e-5)  # the hooked end moves


def _rig(scene):
    arm = bpy.data.armatures.new("Rig")
    rig = bpy.data.objects.new("Rig", arm)
    scene.collection.objects.link(rig)
    bpy.context.view_layer.objects.active = rig
    bpy.ops.object.mode_set(mode="EDIT")
    bone = arm.edit_bones.new("Bone")
    bone.head, bone.tail = (0, 0, 0), (0, 0, 1)
    bone.envelope_distance, bone.head_radius, bone.tail_radius = 5.0, 2.0, 2.0
    bpy.ops.object.mode_set(mode="OBJECT")
    return rig


def test_an_armature_deformed_curve_shadow_follows_over_three_frames(mods, scene):
    export = mods[0]
    rig = _rig(scene)
    rope = _rope(scene)
    mod = rope.modifiers.new("Armature", "ARMATURE")
    mod.object, mod.use_bone_envelopes, mod.use_vertex_groups = rig, True, False
    pose = rig.pose.bones["Bone"]
    for frame, lift in ((1, 0.0), (2, 0.5), (3, 1.5)):
        pose.location = (0, lift, 0)  # the bone's +Y is world +Z
        pose.keyframe_insert("location", frame=frame)
    rig.select_set(False)
    rope.select_set(True)
    bpy.context.view_layer.objects.active = rope
    bpy.context.view_layer.update()
    assert bpy.ops.softshadow.curves_to_segments() == {"FINISHED"}
    assert mod.use_apply_on_spline  # the converter makes the shadow follow the armature
    for frame, lift in ((1, 0.0), (2, 0.5), (3, 1.5)):
        ((p, q),) = _segments_at(export, scene, frame)
        assert p[2] == pytest.approx(lift, abs=1e-4) and q[2] == pytest.approx(lift, abs=1e-4)
    mod.use_apply_on_spline = False  # a deformer the points do not see is a clear error
    with pytest.raises(export.ExportError, match="'Rope': modifier 'Armature' deforms"):
        _segments_at(export, scene, 2)


def test_curve_shape_keys_are_read(mods, scene):
    export = mods[0]
    rope = _rope(scene)
    rope.softshadow.kind = "SEGMENTS"
    rope.shape_key_add(name="Basis")
    up = rope.shape_key_add(name="Up")
    up.data[1].co = (1, 0, 3)
    up.value = 1.0
    ((_p, q),) = _segments_at(export, scene, 1)
    assert q == pytest.approx([1, 0, 3], abs=1e-5)


# --------------------------------------------------------------------------- instances


def _write_character(path):
    """A library .blend holding the collection "Character": a capsule curve and a head sphere,
    both primitives. The current file is replaced by an empty one afterwards."""
    bpy.ops.wm.read_homefile(use_empty=True)
    coll = bpy.data.collections.new("Character")
    head = bpy.data.objects.new("Head", None)
    head.empty_display_type, head.empty_display_size = "SPHERE", 0.3
    head.location = (0, 0, 1.6)
    head.softshadow.kind = "SPHERE"
    coll.objects.link(head)
    data = bpy.data.curves.new("Body", "CURVE")
    data.dimensions, data.bevel_depth = "3D", 0.25
    sp = data.splines.new("POLY")
    sp.points.add(1)
    sp.points[0].co, sp.points[1].co = (0, 0, 0.3, 1), (0, 0, 1.2, 1)
    body = bpy.data.objects.new("Body", data)
    body.softshadow.kind = "SEGMENTS"
    coll.objects.link(body)
    bpy.data.libraries.write(str(path), {coll}, fake_user=True)
    bpy.ops.wm.read_homefile(use_empty=True)


def _link_character(path):
    with bpy.data.libraries.load(str(path), link=True) as (_src, dst):
        dst.collections = ["Character"]
    return dst.collections[0]


def _instance(scene, coll, name, location):
    inst = bpy.data.objects.new(name, None)
    inst.instance_type, inst.instance_collection = "COLLECTION", coll
    inst.location = location
    scene.collection.objects.link(inst)
    return inst


def test_a_linked_character_instance_bakes_its_primitives(mods, scene, tmp_path):
    export, bake, render = mods
    _write_character(tmp_path / "character.blend")
    scene = sb.base_scene(24, 18)
    sb.add_point_light(scene, "Lamp", (0.3, 0.3, 5.0), radius=0.4)
    scene.softshadow.render_samples = 1
    coll = _link_character(tmp_path / "character.blend")
    assert coll.library is not None
    _instance(scene, coll, "Hero", (0.5, 0, 0))
    _instance(scene, coll, "Twin", (-1.5, 0, 0))
    assert export.bake_blockers(scene) is None  # the casters are inside the instances
    desc = export.scene_description(scene)
    got = {e["object"]: e for e in desc["primitives"]}
    assert sorted(got) == ["Hero/Body", "Hero/Head", "Twin/Body", "Twin/Head"]
    assert got["Hero/Head"]["center"] == pytest.approx([0.5, 0, 1.6], abs=1e-5)
    assert got["Twin/Body"]["p"] == pytest.approx([-1.5, 0, 0.3], abs=1e-5)
    manifest = bake.bake_scene(scene, tmp_path / "out", frames=(1, 1))
    (entry,) = manifest["frames"]
    assert entry["stats"]["primitives"] == 4
    dens = render.read_exr(tmp_path / "out" / entry["lights"]["Lamp"]["shadow_density"])
    assert dens[..., 0].max() > 0.5  # the character's shadow is in the bake


def test_an_override_keeps_its_settings_after_save_and_reload(mods, scene, tmp_path):
    _write_character(tmp_path / "character.blend")
    scene = bpy.context.scene
    coll = _link_character(tmp_path / "character.blend")
    scene.collection.children.link(coll)
    over = coll.override_hierarchy_create(scene, bpy.context.view_layer,
                                          do_fully_editable=True)
    head = next(o for o in over.all_objects if o.name.startswith("Head"))
    assert head.override_library is not None
    head.softshadow.radius_scale = 2.0
    head.softshadow.falloff_scale = 3.0
    main = tmp_path / "shot.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(main))
    bpy.ops.wm.open_mainfile(filepath=str(main))
    (head,) = [o for o in bpy.data.objects if o.name.startswith("Head")
               and o.override_library is not None]
    assert head.softshadow.radius_scale == pytest.approx(2.0)
    assert head.softshadow.falloff_scale == pytest.approx(3.0)
    for key in ("enabled", "kind", "radius_scale", "falloff_scale", "group", "shadow_of"):
        assert head.softshadow.is_property_overridable_library(key), key


# --------------------------------------------------------------------------- visibility


def test_a_render_disabled_collection_is_not_exported(mods, scene):
    export = mods[0]
    scene = sb.base_scene(16, 12)
    sb.add_point_light(scene, "Lamp", (0, 0, 4))
    sb.add_sphere_primitive(scene, "Seen", (0, 0, 1), 0.3)
    props = bpy.data.collections.new("Props")
    scene.collection.children.link(props)
    inner = bpy.data.collections.new("Inner")
    props.children.link(inner)
    for coll, name in ((props, "Hidden"), (inner, "Deeper")):
        ball = sb.add_sphere_primitive(scene, name, (1, 0, 1), 0.3)
        scene.collection.objects.unlink(ball)
        coll.objects.link(ball)
    lamp2 = sb.add_point_light(scene, "Lamp2", (2, 0, 4))
    scene.collection.objects.unlink(lamp2)
    props.objects.link(lamp2)

    def names():
        desc = export.scene_description(scene)
        return sorted(e["object"] for e in desc["primitives"]), sorted(
            e["object"] for e in desc["lights"])

    assert names() == (["Deeper", "Hidden", "Seen"], ["Lamp", "Lamp2"])
    props.hide_render = True  # "Disable in Renders": the collection and its children
    assert names() == (["Seen"], ["Lamp"])
    props.hide_render = False
    layer = bpy.context.view_layer.layer_collection.children["Props"].children["Inner"]
    layer.exclude = True  # excluded from the view layer
    assert names() == (["Hidden", "Seen"], ["Lamp", "Lamp2"])


def test_the_command_line_bakes_a_scene_whose_casters_are_instanced(addon, scene, tmp_path):
    """The command line's pre-check counts instanced casters too (was: 'no soft-shadow
    caster' for a scene whose only primitives are in a linked character)."""
    import json

    _write_character(tmp_path / "character.blend")
    scene = sb.base_scene(16, 12)
    sb.add_point_light(scene, "Lamp", (0, 0, 5))
    _instance(scene, _link_character(tmp_path / "character.blend"), "Hero", (0, 0, 0))
    blend = tmp_path / "shot.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))
    out = tmp_path / "bake"
    tiny = ["--resolution", "16x12", "--samples", "4", "--render-samples", "1"]
    assert addon.operators.cli.main(["bake", str(blend), "-o", str(out), *tiny]) == 0
    (entry,) = json.loads((out / "bake.json").read_text())["frames"]
    assert entry["status"] == "done" and entry["stats"]["primitives"] == 2


def test_geometry_nodes_instances_of_a_primitive_are_exported(mods, scene):
    """Instance on Points of a capsule curve (Object Info, As Instance): one primitive per
    instance, each with its own matrix; the curve's own evaluated mesh is not an instance."""
    export = mods[0]
    rope = _rope(scene)
    rope.softshadow.kind = "SEGMENTS"
    host = bpy.data.objects.new("Host", bpy.data.meshes.new("Host"))
    scene.collection.objects.link(host)
    tree = bpy.data.node_groups.new("Scatter", "GeometryNodeTree")
    tree.interface.new_socket(name="Geometry", in_out="OUTPUT", socket_type="NodeSocketGeometry")
    line = tree.nodes.new("GeometryNodeMeshLine")
    line.inputs["Count"].default_value = 3
    line.inputs["Offset"].default_value = (0, 2, 0)
    info = tree.nodes.new("GeometryNodeObjectInfo")
    info.inputs["As Instance"].default_value = True
    info.inputs["Object"].default_value = rope
    scatter = tree.nodes.new("GeometryNodeInstanceOnPoints")
    tree.links.new(line.outputs["Mesh"], scatter.inputs["Points"])
    tree.links.new(info.outputs["Geometry"], scatter.inputs["Instance"])
    tree.links.new(scatter.outputs["Instances"], tree.nodes.new("NodeGroupOutput").inputs[0])
    host.modifiers.new("Scatter", "NODES").node_group = tree
    desc = export.scene_description(scene, require_lights=False)
    got = sorted((e["object"], round(e["p"][1], 4)) for e in desc["primitives"])
    assert [y for name, y in got if name != "Rope"] == [0.0, 2.0, 4.0]
    assert sorted(n for n, _ in got) == ["Host/Rope", "Host/Rope #2", "Host/Rope #3", "Rope"]
