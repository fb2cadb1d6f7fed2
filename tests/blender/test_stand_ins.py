"""Issue 16 item 2 on real bpy: stand-ins out of the picture. A bake's camera sees no primitive,
proxy or generated geometry (unless asked to), and they come back afterwards; capsules and
triangles draw as wire; Make Shadow Proxies replaces a mesh's earlier proxies in its own
collection, Remove Shadow Proxies removes them; a mesh made triangles is warned about."""

import importlib.util
from pathlib import Path

import bpy
import numpy as np
import pytest

_spec = importlib.util.spec_from_file_location(
    "scene_builders", Path(__file__).with_name("scene_builders.py"))
sb = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(sb)


@pytest.fixture
def mods(addon):
    ops = addon.operators
    return ops.primitives, ops.export, ops.bake, ops.render


def _stand_in_scene(prims):
    """The floor at z = 0 seen from above, a lamp, and stand-ins between: a capsule and a
    triangle (bevelled curves), a metaball, and the generated geometry of them all."""
    scene = sb.base_scene(24, 18)
    sb.add_point_light(scene, "Lamp", (0.5, 0.5, 4.0), radius=0.5)
    scene.softshadow.render_samples = 1
    coll = scene.collection
    capsule = prims.add_primitive("SEGMENT", (-0.8, 0, 1.0), 0.35, 1.5, coll)
    triangle = prims.add_primitive("TRIANGLE", (1.0, 0.5, 0.8), 0.2, 1.2, coll)
    mb = bpy.data.metaballs.new("Blob")
    mb.elements.new(type="BALL").radius = 0.8
    blob = bpy.data.objects.new("Blob", mb)
    blob.location = (0.3, -1.0, 0.9)
    coll.objects.link(blob)
    blob.softshadow.kind = "METABALL"
    bpy.context.view_layer.update()
    assert bpy.ops.softshadow.generate_geometry() == {"FINISHED"}
    return scene, [capsule, triangle, blob]


def _heights(mods, out, manifest):
    _, _, _, render = mods
    (entry,) = manifest["frames"]
    pos = render.read_exr(out / entry["position"]).astype(np.float64)
    return pos[..., 2][pos[..., 3] > 0.5]


@pytest.mark.parametrize("engine", ["CYCLES", "EEVEE"])
def test_a_bake_camera_sees_no_stand_in(mods, scene, tmp_path, engine):
    prims, export, bake, _ = mods
    scene, stand_ins = _stand_in_scene(prims)
    scene.softshadow.engine = engine
    hidden = export.stand_ins_to_hide(scene)
    generated = [o for o in scene.objects if o.softshadow.generated]
    assert generated and set(stand_ins + generated) <= set(hidden)
    assert all(o.visible_camera for o in hidden)
    before = bake.state_signature(scene)
    manifest = bake.bake_scene(scene, tmp_path / "hidden", frames=(1, 1))
    z = _heights(mods, tmp_path / "hidden", manifest)
    assert z.size and np.abs(z).max() < 1e-3  # the camera saw the floor only
    assert bake.state_signature(scene) == before  # visible_camera restored by the state table
    assert all(o.visible_camera for o in hidden)
    if engine == "EEVEE":  # (EEVEE bakes are slow on a CPU: the option once, with Cycles)
        return

    stand_ins[0].softshadow.show_in_bake = True  # the per-object option: the capsule is seen
    assert stand_ins[0] not in export.stand_ins_to_hide(scene)
    manifest = bake.bake_scene(scene, tmp_path / "shown", frames=(1, 1))
    assert _heights(mods, tmp_path / "shown", manifest).max() > 0.3


def test_capsules_and_triangles_draw_as_wire(mods, scene):
    prims = mods[0]
    for kind in ("SEGMENT", "TRIANGLE"):
        obj = prims.add_primitive(kind, (0, 0, 0), 0.1, 1.0, scene.collection)
        assert obj.display_type == "WIRE"


def _body(scene):
    bpy.ops.mesh.primitive_cylinder_add(radius=0.3, depth=4)
    body = bpy.context.active_object
    body.name = "Body"
    return body


def test_make_proxies_replaces_earlier_ones_in_their_collection(mods, scene):
    _body(scene)
    body = bpy.data.objects["Body"]
    for spheres in (2, 2, 1):
        assert bpy.ops.softshadow.make_proxies(spheres=spheres) == {"FINISHED"}
    coll = bpy.data.collections["Body Shadow Proxies"]
    names = sorted(o.name for o in coll.objects)
    assert names == ["Body Capsule Proxy", "Body Sphere Proxy"]  # no .001: replaced
    assert sorted(o.name for o in bpy.data.objects if o.softshadow.shadow_of == body) == names
    assert bpy.data.objects["Body Capsule Proxy"].display_type == "WIRE"
    assert bpy.ops.softshadow.remove_proxies() == {"FINISHED"}
    assert not [o for o in bpy.data.objects if o.softshadow.shadow_of == body]
    assert "Body Shadow Proxies" not in bpy.data.collections
    assert bpy.data.objects["Body"] == body  # the mesh itself stays


def test_proxies_made_before_the_collection_are_replaced_too(mods, scene):
    prims = mods[0]
    body = _body(scene)
    old = prims.new_poly_curve("Body Capsule Proxy", [(0, 0, -1), (0, 0, 1)], 0.3,
                               scene.collection)
    old.softshadow.shadow_of = body
    assert prims.proxies_of(body) == [old]
    prims.make_proxies(body)
    assert [o.name for o in prims.proxies_of(body)] == ["Body Capsule Proxy"]
    assert "Body Capsule Proxy.001" not in bpy.data.objects


def test_a_mesh_made_triangles_is_warned_about_its_own_shadow(mods, scene, capfd):
    bpy.ops.mesh.primitive_cube_add(size=1)
    cube = bpy.context.active_object
    assert bpy.ops.softshadow.curves_to_triangles(use_meshes=True) == {"FINISHED"}
    assert cube.softshadow.kind == "TRIANGLES"
    out = capfd.readouterr()
    assert "own triangles also shadow its lit side" in out.out + out.err
