"""The sample .blend files (sample_blends/): they open on this Blender version, hold what their
generator says, are what the generator makes, and bake end to end through the command line
with Cycles and with EEVEE at a tiny resolution.
"""

import json
import math
import os
from pathlib import Path

import bpy
import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
SAMPLES = REPO / "sample_blends"
NAMES = ("spheres", "stick_figure", "canopy", "blends", "crowd", "hard_cases", "sky")
# EEVEE renders headless through software GL: about 9 s per 32x24 render here (2 cores, loaded),
# and a bake renders once plus once per light. Every sample is baked with both engines (the
# bake issue's "done when"; about three minutes of EEVEE per Blender version);
# SOFTSHADOW_EEVEE_QUICK=1 limits the EEVEE bakes to the default sample for quick local runs.
EEVEE_SAMPLES = ("spheres",) if os.environ.get("SOFTSHADOW_EEVEE_QUICK") == "1" else NAMES



def _open(name):
    bpy.ops.wm.open_mainfile(filepath=str(SAMPLES / f"{name}.blend"), load_ui=False,
                             use_scripts=False)
    return bpy.context.scene


def _describe(addon, scene):
    return addon.operators.export.scene_description(scene, bpy.context.evaluated_depsgraph_get())


def test_generator_lists_every_committed_sample(make_samples):
    assert tuple(make_samples.SAMPLES) == NAMES
    assert make_samples.DEFAULT_SAMPLE == "spheres"
    assert sorted(p.stem for p in SAMPLES.glob("*.blend")) == sorted(NAMES)


@pytest.mark.parametrize("name", NAMES)
def test_sample_opens_with_camera_floor_lights_and_tiny_settings(addon, name):
    scene = _open(name)
    assert scene.name == name
    assert scene.camera is not None and scene.camera.type == "CAMERA"
    assert scene.objects["Floor"].type == "MESH"
    render = scene.render
    assert render.resolution_x * render.resolution_percentage // 100 <= 96
    assert render.resolution_y * render.resolution_percentage // 100 <= 72
    assert scene.cycles.samples <= 8 and scene.cycles.device == "CPU"
    assert not scene.cycles.use_denoising and not scene.cycles.use_adaptive_sampling
    assert scene.eevee.taa_render_samples <= 8
    assert scene.softshadow.render_samples <= 8
    desc = _describe(addon, scene)
    assert desc["lights"] and desc["primitives"]
    # the engine reads what the export wrote
    from softshadow.softshadow_addon.scene import parse_scene

    parsed = parse_scene(json.loads(json.dumps(desc)))
    assert len(parsed.lights) == len(desc["lights"])


def _approx_equal(a, b, path="scene"):
    """Descriptions equal up to float rounding (different builds may round the last bit)."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and set(a) == set(b), path
        for key in a:
            _approx_equal(a[key], b[key], f"{path}.{key}")
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), path
        for k, (x, y) in enumerate(zip(a, b, strict=True)):
            _approx_equal(x, y, f"{path}[{k}]")
    elif isinstance(a, float):
        assert b == pytest.approx(a, rel=1e-6, abs=1e-9), path
    else:
        assert a == b, path


@pytest.mark.parametrize("name", NAMES)
def test_committed_file_is_what_the_generator_makes(addon, make_samples, name):
    committed = _describe(addon, _open(name))
    made = _describe(addon, make_samples.build(name))
    _approx_equal(committed, made)


def _by_object(desc, key):
    out = {}
    for entry in desc[key]:
        out.setdefault(entry["object"], []).append(entry)
    return out


def test_each_sample_holds_its_kind_of_primitive(addon):
    types = {}
    for name in NAMES:
        desc = _describe(addon, _open(name))
        types[name] = ({p["type"] for p in desc["primitives"]},
                       sorted(light["type"] for light in desc["lights"]), desc)
    assert types["spheres"][:2] == ({"sphere"}, ["sphere"])
    assert types["stick_figure"][:2] == ({"segment", "sphere"}, ["sphere", "sun"])
    assert types["canopy"][:2] == ({"triangle"}, ["spot"])
    canopy = _by_object(types["canopy"][2], "primitives")
    assert len(canopy["Canopy"]) == 4 and len(canopy["Leaves"]) == 3  # mesh and curve triangles
    assert "Roof" not in canopy  # what the camera sees of the canopy is not a primitive
    blends = types["blends"][2]
    assert set(blends["groups"]) == {"Blob", "pair"}
    assert {p["type"] for p in blends["primitives"] if p.get("group") == "Blob"} == {
        "sphere", "segment"}
    assert sum(1 for p in blends["primitives"] if not p.get("group")) == 2  # the union pair
    assert len(types["crowd"][2]["primitives"]) >= 100


@pytest.mark.parametrize("name", NAMES)
def test_no_visible_surface_lies_inside_its_own_primitive(addon, name):
    """A pixel inside an occluder is umbra: a proxy as large as its mesh would black out the
    mesh's lit side. Every face centre and vertex of a shadow_of mesh lies outside the sphere
    primitives standing in for it; curves and metaballs render inscribed primitives."""
    scene = _open(name)
    for obj in scene.objects:
        if obj.softshadow.kind in ("SEGMENTS", "METABALL") or (
                obj.softshadow.kind == "TRIANGLES" and obj.type == "CURVE"):
            assert obj.softshadow.radius_scale < 1.0, obj.name
        if obj.softshadow.kind == "TRIANGLES" and obj.type == "MESH":
            assert not obj.visible_camera, obj.name
    spheres = [o for o in scene.objects
               if o.softshadow.kind == "SPHERE" and o.softshadow.shadow_of is not None]
    meshes = {o.softshadow.shadow_of.name for o in spheres}
    for mesh_name in meshes:
        mesh_obj = scene.objects[mesh_name]
        m = np.array(mesh_obj.matrix_world)
        pts = [np.array(p.center) for p in mesh_obj.data.polygons]
        pts += [np.array(v.co) for v in mesh_obj.data.vertices]
        world = np.array(pts) @ m[:3, :3].T + m[:3, 3]
        for prim in (o for o in spheres if o.softshadow.shadow_of.name == mesh_name):
            entry = addon.operators.export.primitive_entries(prim)[0]
            dist = np.linalg.norm(world - np.array(entry["center"]), axis=1)
            assert dist.min() > entry["radius"], (prim.name, dist.min(), entry["radius"])


def test_hard_cases_are_hard(addon):
    desc = _describe(addon, _open("hard_cases"))
    prims = _by_object(desc, "primitives")
    lights = {light["object"]: light for light in desc["lights"]}
    assert set(lights) == {"Inside", "Close", "OnLine", "Sun"}

    shell = prims["Shell"][0]
    inside = np.array(lights["Inside"]["position"])
    assert np.linalg.norm(inside - shell["center"]) + lights["Inside"]["radius"] < shell["radius"]

    near = prims["Near"][0]
    gap = (np.linalg.norm(np.array(lights["Close"]["position"]) - near["center"])
           - near["radius"] - lights["Close"]["radius"])
    assert 0.0 < gap <= 0.02

    rod = prims["Rod"][0]
    p, q, s = (np.array(v) for v in (rod["p"], rod["q"], lights["OnLine"]["position"]))
    assert np.linalg.norm(np.cross(q - p, s - p)) < 1e-6 * np.linalg.norm(q - p) ** 2

    scene = bpy.context.scene
    assert max(scene.objects["Huge"].scale) == pytest.approx(100.0)
    assert max(scene.objects["Tiny"].scale) == pytest.approx(1e-4)
    radii = [e["radius"] for e in desc["primitives"] if e["type"] == "sphere"]
    assert min(radii) == pytest.approx(1e-3) and max(radii) == pytest.approx(400.0)
    assert all(math.isfinite(r) and r > 0 for r in radii)


# --------------------------------------------------------------------------- end to end bake

@pytest.mark.parametrize("engine", ["cycles", "eevee"])
@pytest.mark.parametrize("name", NAMES)
def test_sample_bakes_through_the_command_line(addon, tmp_path, name, engine):
    if engine == "eevee" and name not in EEVEE_SAMPLES:
        pytest.skip("SOFTSHADOW_EEVEE_QUICK=1: EEVEE bakes the default sample only")
    lights = sorted(light["object"] for light in _describe(addon, _open(name))["lights"])
    out = tmp_path / "bake"
    argv = ["bake", str(SAMPLES / f"{name}.blend"), "-o", str(out), "--engine", engine,
            "--resolution", "32x24", "--samples", "4", "--render-samples", "2"]
    assert addon.operators.cli.main(argv) == 0
    report = json.loads((out / "bake.json").read_text())
    check_bake_json(report, out, lights=lights, frames=[1])
    assert report["settings"]["engine"] == engine.upper()
    assert report["settings"]["resolution"] == [32, 24]


def check_bake_json(report, out, *, lights, frames):
    """bake.json as docs/bake.md has it: versioned; per frame the paths (relative to DIR, files
    present) of the composite EXR and PNG, the position pass and each light's shadow density;
    timings and stats; nothing temporary left in DIR."""
    assert report["format"] == "softshadow-bake" and isinstance(report["version"], int)
    assert [entry["frame"] for entry in report["frames"]] == frames
    for entry in report["frames"]:
        assert entry["status"] == "done"
        assert sorted(entry["lights"]) == lights
        paths = [entry["composite"]["exr"], entry["composite"]["png"], entry["position"]]
        paths += [light["shadow_density"] for light in entry["lights"].values()]
        for rel in paths:
            assert not Path(rel).is_absolute() and ".." not in Path(rel).parts, rel
            assert (out / rel).is_file(), rel
        assert set(entry["timings_s"]) >= {"render", "bake", "composite"}
    for key in ("render", "bake", "composite"):
        assert report["timings_s"][key] >= 0.0
    stats = report["stats"]
    for key in ("pixels", "evaluations", "primitives", "lights", "skipped"):
        assert key in stats, key
    assert stats["lights"] == len(lights)
    assert [p.name for p in out.iterdir() if p.name.startswith(".")] == []
