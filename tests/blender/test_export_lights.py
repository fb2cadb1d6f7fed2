"""Area lights in scene format 2 (issue 11): the exported ``tangent`` (the light's world +X, along
``size``) and ``spread``, the engine's refusal of a spread it does not model passed on naming the
light (export, bake before rendering, command line exit 2), the format version the engine's
(real bpy)."""

import importlib.util
import math
from pathlib import Path

import bpy
import pytest
from mathutils import Euler, Matrix, Vector

_spec = importlib.util.spec_from_file_location(
    "scene_builders", Path(__file__).with_name("scene_builders.py"))
sb = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(sb)


@pytest.fixture
def export(addon):
    return addon.operators.export


def _link(scene, name, data=None):
    obj = bpy.data.objects.new(name, data)
    scene.collection.objects.link(obj)
    return obj


def _ball(scene, name="Ball", loc=(0, 0, 0.5)):
    obj = _link(scene, name)
    obj.empty_display_type = "SPHERE"
    obj.empty_display_size = 0.4
    obj.location = loc
    obj.softshadow.kind = "SPHERE"
    return obj


def _area(scene, name, loc=(0, 0, 3), rot=(0, 0, 0), shape="RECTANGLE", size=(2.0, 0.5)):
    data = bpy.data.lights.new(name, "AREA")
    data.softshadow.enabled = True
    data.shape = shape
    data.size, data.size_y = size
    obj = _link(scene, name, data)
    obj.location = loc
    obj.rotation_euler = rot
    return obj


def _describe(export, scene):
    bpy.context.view_layer.update()
    return export.scene_description(scene, bpy.context.evaluated_depsgraph_get())


def _close(a, b, tol=1e-6):
    return all(abs(x - y) <= tol for x, y in zip(a, b, strict=True))


def test_rotated_rectangle_light_exports_its_tangent_and_spread(export, scene):
    from softshadow.softshadow_addon import parse_scene
    from softshadow.softshadow_addon.scene import VERSION

    _ball(scene)
    rot = (math.radians(20), math.radians(-35), math.radians(50))   # tilted and turned about Z
    _area(scene, "Strip", rot=rot)
    parent = _link(scene, "Rig")
    parent.rotation_euler = (0.0, 0.0, math.radians(15))
    parent.scale = (2.0, 2.0, 2.0)
    scene.objects["Strip"].parent = parent
    desc = _describe(export, scene)
    assert desc["version"] == VERSION == 2                    # the engine's constant, written
    (a,) = desc["lights"]
    world = Matrix.Rotation(math.radians(15), 3, "Z") @ Euler(rot).to_matrix()
    want_x, want_dir = world @ Vector((1, 0, 0)), world @ Vector((0, 0, -1))
    assert _close(a["tangent"], want_x) and _close(a["direction"], want_dir)
    assert abs(Vector(a["tangent"]).dot(Vector(a["direction"]))) < 1e-6   # float32 matrices
    assert a["size"] == pytest.approx(4.0) and a["size_y"] == pytest.approx(1.0)  # scale 2
    assert a["spread"] == math.pi                             # Blender's float32 180 degrees
    light = parse_scene(desc).lights[0]                       # the reader keeps the turn
    assert _close(light.tangent, want_x, 1e-6)
    # a light turned 90 degrees about its normal gives another tangent, the same direction
    scene.objects["Strip"].rotation_euler = (0, 0, math.radians(90))
    scene.objects["Strip"].parent = None
    (b,) = _describe(export, scene)["lights"]
    assert _close(b["tangent"], (0, 1, 0)) and _close(b["direction"], (0, 0, -1))


def test_every_area_shape_exports_a_tangent(export, scene):
    _ball(scene)
    for i, shape in enumerate(("SQUARE", "RECTANGLE", "DISK", "ELLIPSE")):
        _area(scene, f"A{i}", loc=(i, 0, 3), rot=(0, 0, math.radians(30)), shape=shape)
    for a in _describe(export, scene)["lights"]:
        assert _close(a["tangent"], (math.cos(math.radians(30)), math.sin(math.radians(30)), 0))
        assert a["spread"] == math.pi


def _narrow(scene):
    _area(scene, "Narrow", loc=(0.5, 0.5, 4.0)).data.spread = math.radians(60)


def test_a_spread_light_is_refused_naming_it(export, scene):
    _ball(scene)
    _narrow(scene)
    with pytest.raises(export.ExportError) as err:
        _describe(export, scene)
    msg = str(err.value)
    assert "'Narrow'" in msg and "spread" in msg, msg


def test_the_bake_refuses_a_spread_light_before_rendering(addon, scene, tmp_path, monkeypatch):
    from softshadow.operators import bake, render

    scene = sb.one_light_scene(8, 6)
    _narrow(scene)
    before = bake.state_signature(scene)
    renders = []
    monkeypatch.setattr(render, "run_compositor", lambda *a, **k: renders.append(a))
    out = tmp_path / "out"
    with pytest.raises(bake.BakeInputError) as err:
        bake.bake_scene(scene, out, engine="CYCLES", frames=(1, 1))
    assert "'Narrow'" in str(err.value) and "spread" in str(err.value)
    assert renders == [] and not out.exists()
    assert bake.state_signature(scene) == before


def test_the_command_line_refuses_a_spread_light_with_exit_2(addon, make_samples, tmp_path,
                                                             capsys):
    cli = addon.operators.cli
    make_samples.build("spheres")
    _narrow(bpy.context.scene)
    blend = tmp_path / "narrow.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend), copy=True)
    out = tmp_path / "out"
    assert cli.main(["bake", str(blend), "-o", str(out), "--resolution", "8x6"]) == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("softshadow")]
    assert len(err) == 1 and "'Narrow'" in err[0] and "spread" in err[0], err
    assert not out.exists()


def test_soft_falloff_is_warned_about_naming_the_light(export, scene):
    warn = {}
    for name, kind, soft, radius in (("Soft", "POINT", True, 0.5), ("SoftSpot", "SPOT", True, 0.2),
                                     ("True", "POINT", False, 0.5), ("Hard", "POINT", True, 0.0),
                                     ("Sun", "SUN", True, 0.0), ("Panel", "AREA", True, 0.0)):
        data = bpy.data.lights.new(name, kind)
        if hasattr(data, "use_soft_falloff"):
            data.use_soft_falloff = soft
        data.shadow_soft_size = radius
        warn[name] = export.light_warnings(_link(scene, name, data))
    assert [k for k, v in warn.items() if v] == ["Soft", "SoftSpot"]
    assert "'Soft'" in warn["Soft"][0] and "Soft Falloff" in warn["Soft"][0]
