"""The data-pass bake (``passes_only``): one render of the data passes only (one sample, no
lights, no world, no bounces), the densities written, no composite; the user's render
composites them through the linked compositor (Cycles light groups). Real bpy, 32x24."""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

_spec = importlib.util.spec_from_file_location(
    "scene_builders", Path(__file__).with_name("scene_builders.py"))
sb = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(sb)
_spec2 = importlib.util.spec_from_file_location(
    "test_compositor_link", Path(__file__).with_name("test_compositor_link.py"))
tl = importlib.util.module_from_spec(_spec2)
_spec2.loader.exec_module(tl)


@pytest.fixture
def mods(addon):
    from softshadow.operators import bake, compat, compositor_link, render

    return bake, compositor_link, render, compat


def test_passes_only_gives_the_full_bakes_positions_normals_and_densities(mods, scene,
                                                                         tmp_path):
    bake, link, render, compat = mods
    scene = sb.two_light_scene()
    full = bake.bake_scene(scene, tmp_path / "full", engine="CYCLES", model="physical",
                           render_samples=4)
    before = bake.state_signature(scene)
    data = bake.bake_scene(scene, tmp_path / "data", engine="CYCLES", model="physical",
                           render_samples=4, passes_only=True)
    assert bake.state_signature(scene) == before  # lights, world, bounces put back
    assert data["settings"]["passes_only"] is True and "passes_only" not in full["settings"]
    f_entry, d_entry = full["frames"][0], data["frames"][0]
    assert "composite" not in d_entry and "combined" not in d_entry
    assert not list((tmp_path / "data").glob("composite_*")) and not list(
        (tmp_path / "data").glob("light_*"))
    assert d_entry["normal"] and f_entry["normal"]
    for key in ("position", "normal"):
        a = render.read_exr(tmp_path / "full" / f_entry[key])
        b = render.read_exr(tmp_path / "data" / d_entry[key])
        assert np.array_equal(a, b), key
    for name, light in f_entry["lights"].items():
        a = render.read_exr(tmp_path / "full" / light["shadow_density"])
        b = render.read_exr(tmp_path / "data" / d_entry["lights"][name]["shadow_density"])
        assert np.array_equal(a, b), name
        assert "contribution" not in d_entry["lights"][name]
    # the user's own render, through the linked compositor, is the full bake's composite
    link.link(scene, tmp_path / "data", data)
    image = tl.f12(scene, render, compat, tmp_path / "f12")[scene.frame_current]
    expected = render.read_exr(tmp_path / "full" / f_entry["composite"]["exr"])
    assert np.abs(image - expected).max() <= tl.TOLERANCE
    link.unlink(scene)


def test_passes_only_resumes_its_own_frames(mods, scene, tmp_path):
    bake, _link, _render, _compat = mods
    scene = sb.one_light_scene()
    opts = {"engine": "CYCLES", "model": "physical", "passes_only": True}
    first = bake.bake_scene(scene, tmp_path, **opts)
    again = bake.bake_scene(scene, tmp_path, resume=True, **opts)
    assert again["frames"][0]["timings_s"] == first["frames"][0]["timings_s"]  # kept


def test_passes_only_with_eevee_is_refused_naming_the_option(mods, scene, tmp_path):
    bake, _link, _render, _compat = mods
    scene = sb.one_light_scene()
    with pytest.raises(bake.BakeInputError, match="passes_only: needs engine CYCLES"):
        bake.bake_scene(scene, tmp_path / "x", engine="EEVEE", passes_only=True)
    assert not (tmp_path / "x").exists()
    scene.softshadow.passes_only = True  # the scene's setting is the default
    assert bake.resolve_options(scene, engine="CYCLES")["passes_only"] is True


def test_batch_bake_passes_only_with_link_compositor_saves_a_linked_blend(mods, addon, scene,
                                                                          tmp_path):
    import bpy

    bake, link, render, compat = mods
    cli = addon.operators.cli
    scene = sb.one_light_scene()
    blend = tmp_path / "shot.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))
    out = tmp_path / "bake"
    assert cli.main(["bake", str(blend), "-o", str(out), "--passes-only",
                     "--link-compositor"]) == 0
    bpy.ops.wm.read_homefile(use_empty=True)
    bpy.ops.wm.open_mainfile(filepath=str(blend), load_ui=False, use_scripts=False)
    scene = bpy.context.scene
    assert link.is_linked(scene) and link.record_of(scene)["directory"] == str(out.resolve())
    assert bake.read_manifest(out)["settings"]["passes_only"] is True
    assert link.unlink(scene) and not link.is_linked(scene)
    # a resolution the scene does not render at is refused before anything is baked
    assert cli.main(["bake", str(blend), "-o", str(tmp_path / "b2"), "--link-compositor",
                     "--resolution", "16x12"]) == 2
    assert not (tmp_path / "b2").exists()
