"""The bake's Normal pass (issue 11): the receivers' world normals of their visible side, per
engine and version, supersampled like the positions and handed to the engine; bake.json's
``quantity`` and ``normals``; resume across bakes with and without normals (real bpy; Cycles
CPU and headless EEVEE, tiny renders)."""

import importlib.util
import json
import math
from pathlib import Path

import bpy
import numpy as np
import pytest

_spec = importlib.util.spec_from_file_location(
    "scene_builders", Path(__file__).with_name("scene_builders.py"))
sb = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(sb)

MODEL = "physical"  # the default, which takes normals
TILT = math.radians(30.0)
#: the unit normals the planes show the camera (it looks down from -Y, +Z)
UP = (0.0, 0.0, 1.0)
TILTED = (math.sin(TILT), 0.0, math.cos(TILT))        # "Tilt": +Z turned 30 degrees about +Y
TILTED_BACK = (-math.sin(TILT), 0.0, math.cos(TILT))  # "Back": faces away, seen from above


@pytest.fixture
def mods(addon):
    from softshadow.operators import bake, compat, export, render

    return bake, render, export, compat


def _plane(scene, name, location, angle_y, flipped):
    """A 2 x 2 quad at ``location`` turned ``angle_y`` about +Y; ``flipped``: its face's
    normal points down (away from the camera)."""
    mesh = bpy.data.meshes.new(name)
    face = (3, 2, 1, 0) if flipped else (0, 1, 2, 3)
    mesh.from_pydata([(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0)], [], [face])
    obj = bpy.data.objects.new(name, mesh)
    obj.location = location
    obj.rotation_euler = (0.0, angle_y, 0.0)
    scene.collection.objects.link(obj)
    return obj


def planes_scene(width=40, height=30):
    """The floor, a tilted plane, a tilted plane seen from its back, a ball and a lamp low
    on one side (so that the cosine matters)."""
    scene = sb.base_scene(width, height)
    _plane(scene, "Tilt", (1.6, 0.8, 0.8), TILT, False)
    _plane(scene, "Back", (-1.6, 0.8, 0.8), -TILT, True)
    sb.add_sphere_primitive(scene, "Ball", (0.0, -0.6, 0.7), 0.45)
    sb.add_point_light(scene, "Lamp", (2.5, -2.0, 2.5), radius=0.7)
    return scene


def _interior(mask):
    """``mask`` without its edge pixels (4-neighbourhood)."""
    inner = mask.copy()
    inner[1:] &= mask[:-1]
    inner[:-1] &= mask[1:]
    inner[:, 1:] &= mask[:, :-1]
    inner[:, :-1] &= mask[:, 1:]
    return inner


def _on_plane(scene, pos, name):
    obj = scene.objects[name]
    n = np.array(obj.matrix_world.to_3x3().col[2], dtype=np.float64)
    p0 = np.array(obj.matrix_world.translation, dtype=np.float64)
    local = (pos - p0) @ np.array(obj.matrix_world.to_3x3(), dtype=np.float64)
    return (np.abs((pos - p0) @ n) < 2e-3) & (np.abs(local[..., :2]).max(axis=-1) < 1.0)


@pytest.mark.parametrize("engine, aa", [("CYCLES", 1), ("CYCLES", 2), ("EEVEE", 1)])
def test_baked_normals_are_the_visible_side_in_world_space(mods, scene, tmp_path, engine, aa):
    bake, render, export, _ = mods
    from softshadow.softshadow_addon import evaluate, parse_scene
    from softshadow.softshadow_addon.evaluate import resolve_model

    scene = planes_scene()
    before = bake.state_signature(scene)
    manifest = bake.bake_scene(scene, tmp_path, engine=engine, model=MODEL, frames=(1, 1),
                               aa=aa)
    assert bake.state_signature(scene) == before
    assert manifest["settings"]["normals"] is True
    (entry,) = manifest["frames"]
    pos = render.read_exr(tmp_path / entry["position"]).astype(np.float64)
    nrm = render.read_exr(tmp_path / entry["normal"]).astype(np.float64)
    assert nrm.shape == pos.shape == (30 * aa, 40 * aa, 4)   # the positions' pixels
    fg = pos[..., 3] > 0
    assert np.array_equal(nrm[..., 3] > 0, fg)                # a normal wherever a position
    assert np.all(nrm[~fg] == 0.0)                           # background: zero, A = 0
    assert np.abs(np.linalg.norm(nrm[..., :3][fg], axis=-1) - 1.0).max() < 1e-6

    xyz = pos[..., :3]
    tilt, back = _on_plane(scene, xyz, "Tilt") & fg, _on_plane(scene, xyz, "Back") & fg
    floor = fg & (np.abs(xyz[..., 2]) < 2e-3) & ~tilt & ~back
    for name, where, want in (("floor", floor, UP), ("tilt", tilt, TILTED),
                              ("back", back, TILTED_BACK)):
        inner = _interior(where)
        assert inner.sum() >= 4, name
        err = np.abs(nrm[..., :3][inner] - np.array(want)).max()
        assert err < 2e-3, (name, err)

    # the densities are the engine's with exactly these normals at these positions
    desc = export.scene_description(scene)
    dens = evaluate(parse_scene(desc), xyz[fg], model=MODEL, samples=scene.softshadow.samples,
                    normals=nrm[..., :3][fg])[0]
    full = np.zeros(fg.shape)
    full[fg] = dens
    baked = render.read_exr(tmp_path / entry["lights"]["Lamp"]["shadow_density"])[..., 0]
    if aa == 1 or engine == "EEVEE":
        assert np.abs(render.box_filter(full, aa) - baked).max() < 1e-5
    else:  # Cycles' sub-pixel composite: a light-weighted mean of the sub-pixels' densities
        h, w = baked.shape
        blocks = full.reshape(h, aa, w, aa).transpose(0, 2, 1, 3).reshape(h, w, aa * aa)
        assert np.all(baked >= blocks.min(axis=-1) - 1e-5)
        assert np.all(baked <= blocks.max(axis=-1) + 1e-5)
    light = entry["lights"]["Lamp"]
    assert light["normals"] is True
    assert light["quantity"] == resolve_model(MODEL).quantity(True)
    assert bake.light_density(light) == (light["quantity"], True)
    on_disk = json.loads((tmp_path / "bake.json").read_text())
    assert on_disk["version"] == bake.MANIFEST_VERSION == 2


def test_world_normals_unit_zero_or_rotated(mods, scene):
    _, render, _, compat = mods
    scene = sb.base_scene()
    cam = scene.camera
    bpy.context.view_layer.update()
    nan = float("nan")
    raw = np.array([[[0, 0, 2.0], [0, 0, 0.9996], [0, 0, 0], [nan, 0, 1], [0, 0, 1e-4],
                     [3.0, 4.0, 0.0]]], dtype=np.float32)
    out = render.world_normals(raw, "WORLD", cam)
    want = [[0, 0, 1], [0, 0, 1], [0, 0, 0], [0, 0, 0], [0, 0, 0], [0.6, 0.8, 0]]
    assert np.allclose(out[0], want) and out.dtype == np.float64
    masked = render.world_normals(raw, "WORLD", cam, mask=np.array([[False] + [True] * 5]))
    assert np.all(masked[0, 0] == 0) and np.allclose(masked[0, 5], [0.6, 0.8, 0])
    # camera space: the camera's -Z (its view axis) is the world direction it looks along
    view = render.world_normals(np.array([[[0, 0, -1.0]]]), "CAMERA", cam)[0, 0]
    assert np.allclose(view, [0, math.sqrt(0.5), -math.sqrt(0.5)], atol=1e-6)
    with pytest.raises(ValueError, match="space"):
        render.world_normals(raw, "VIEW", cam)
    # the measured space of every engine on this version
    assert {compat.normal_pass_space(e) for e in ("CYCLES", "EEVEE")} == {"WORLD"}


def test_a_bake_with_normals_is_not_the_same_as_one_without(mods, scene, tmp_path):
    """--resume keeps frames only when they were baked the same way: a bake without normals
    (solid-angle densities) is baked again with normals, and the other way round."""
    bake, render, _, _ = mods
    from softshadow.softshadow_addon.evaluate import resolve_model

    scene = sb.one_light_scene(16, 12)
    scene.view_layers[0].use_pass_normal = False
    before = bake.state_signature(scene)
    lines = []

    def run(**kw):
        lines.clear()
        return bake.bake_scene(scene, tmp_path, engine="CYCLES", model=MODEL, frames=(1, 1),
                               aa=1, resume=True, progress=lambda f, t: lines.append(t), **kw)

    plain = run(normals=False)
    (warning,) = plain["warnings"]                               # Soft Falloff is on (default)
    assert "'Lamp'" in warning and "Soft Falloff" in warning
    assert f"warning: {warning}" in lines[0]
    (entry,) = plain["frames"]
    assert plain["settings"]["normals"] is False and "normal" not in entry
    assert not list(tmp_path.glob("normal_*.exr"))
    assert bake.light_density(entry["lights"]["Lamp"]) == (
        resolve_model(MODEL).quantity(False), False)
    assert scene.view_layers[0].use_pass_normal is False        # the pass is switched off again
    assert bake.state_signature(scene) == before

    with_normals = run()                                        # default: the model takes them
    assert not any("done before" in t for t in lines)           # baked again, not kept
    (entry,) = with_normals["frames"]
    assert with_normals["settings"]["normals"] is True
    assert (tmp_path / entry["normal"]).is_file()
    scene.objects["Lamp"].data.use_soft_falloff = False         # a true sphere light
    kept = run()
    assert any("done before, skipped" in t for t in lines)      # the same way: kept
    assert kept["warnings"] == [] and "warning" not in lines[0]
    run(normals=False)
    assert not any("done before" in t for t in lines)
    assert bake.state_signature(scene) == before


def test_version_1_manifests_are_read_and_their_frames_baked_again(mods, scene, tmp_path):
    bake, _, _, _ = mods
    scene = sb.one_light_scene(8, 6)
    options = bake.resolve_options(scene, engine="CYCLES", model=MODEL, frames=(1, 1))
    old = {"format": bake.MANIFEST_FORMAT, "version": 1,
           "settings": {k: v for k, v in options.items() if k not in ("frames", "normals")},
           "frames": [{"frame": 1, "status": "done", "position": "p.exr",
                       "composite": {"exr": "c.exr", "png": "c.png"},
                       "lights": {"Lamp": {"shadow_density": "d.exr", "strength": 1.0}}}]}
    (tmp_path / "bake.json").write_text(json.dumps(old))
    read = bake.read_manifest(tmp_path)
    assert read == old
    assert bake.light_density(read["frames"][0]["lights"]["Lamp"]) == (
        "solid-angle fraction", False)
    assert bake.kept_frames(read, options, tmp_path) == {}   # made without normals
    for version in (3, True, "2"):
        (tmp_path / "bake.json").write_text(json.dumps({**old, "version": version}))
        assert bake.read_manifest(tmp_path) is None, version
    with pytest.raises(bake.BakeInputError, match="normals"):
        bake.resolve_options(scene, model="paper", normals=True)
    with pytest.raises(bake.BakeInputError, match="normals"):
        bake.resolve_options(scene, normals="yes")
