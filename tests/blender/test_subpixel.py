"""The sub-pixel composite (operators/bake/subpixel.py): with aa k > 1 (Cycles) the bake
shadows each sub-pixel with its own light and density, then averages them.

A bake at aa 2 is therefore the box filter of a bake at aa 1 and twice the resolution with the
same samples per sub-pixel (the same camera rays, pixel seeds and positions), which the first
test checks file by file; the second checks what the written density pass means: the linked
compositor's "light - light x density" at the output resolution gives that composite again.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import bpy
import numpy as np
import pytest

_spec = importlib.util.spec_from_file_location(
    "scene_builders", Path(__file__).with_name("scene_builders.py"))
sb = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(sb)

MODEL = "physical"


@pytest.fixture
def mods(addon):
    from softshadow.operators import bake, compat, compositor, export, render

    return bake, render, export, compositor, compat


def _visible_ball(scene):
    """A mesh sphere where the scene's sphere primitive is, its own shadow left to the bake:
    edges between a lit caster and the shadowed floor behind it."""
    mesh = bpy.data.meshes.new("BallMesh")
    obj = bpy.data.objects.new("BallMesh", mesh)
    scene.collection.objects.link(obj)
    import bmesh

    bm = bmesh.new()
    bmesh.ops.create_uvsphere(bm, u_segments=16, v_segments=8, radius=0.55)
    bm.to_mesh(mesh)
    bm.free()
    obj.location = (0.0, 0.0, 1.0)
    scene.objects["Ball"].softshadow.shadow_of = obj
    return obj


def _read(render, folder, name):
    return render.read_exr(folder / name).astype(np.float64)


def test_aa2_is_the_box_filter_of_a_bake_at_twice_the_resolution(mods, scene, tmp_path):
    bake, render, _, _, _ = mods
    scene = sb.one_light_scene(16, 12)
    _visible_ball(scene)
    fine = bake.bake_scene(scene, tmp_path / "fine", engine="CYCLES", model=MODEL,
                           resolution=(32, 24), aa=1, render_samples=2)["frames"][0]
    coarse = bake.bake_scene(scene, tmp_path / "coarse", engine="CYCLES", model=MODEL,
                             resolution=(16, 12), aa=2, render_samples=8)["frames"][0]
    f, c = tmp_path / "fine", tmp_path / "coarse"
    for key in ("composite", "combined"):
        name_f = fine[key]["exr"] if key == "composite" else fine[key]
        name_c = coarse[key]["exr"] if key == "composite" else coarse[key]
        want = render.box_filter(_read(render, f, name_f), 2)
        got = _read(render, c, name_c)
        assert got.shape == (12, 16, 4)
        assert np.abs(got - want).max() < 1e-5, key
    light_f = _read(render, f, fine["lights"]["Lamp"]["contribution"])
    light_c = _read(render, c, coarse["lights"]["Lamp"]["contribution"])
    assert np.abs(light_c - render.box_filter(light_f, 2)).max() < 1e-5
    dens_f = _read(render, f, fine["lights"]["Lamp"]["shadow_density"])[..., 0]
    dens_c = _read(render, c, coarse["lights"]["Lamp"]["shadow_density"])[..., 0]
    w = np.clip(light_f[..., :3].mean(axis=-1), 0.0, None)
    num, den = render.box_filter(w * dens_f, 2), render.box_filter(w, 2)
    want = np.where(den > 1e-12, num / np.where(den > 1e-12, den, 1.0),
                    render.box_filter(dens_f, 2))
    assert np.abs(dens_c - want).max() < 1e-5
    # the point of it: edge pixels where the weighted density is not the plain mean
    assert np.abs(dens_c - render.box_filter(dens_f, 2)).max() > 0.05


def test_the_written_density_gives_the_composite_back(mods, scene, tmp_path):
    """combined - light x density at the output resolution (what the linked "Soft Shadows"
    group computes) equals the sub-pixel composite where the light is grey (a white lamp
    on grey surfaces: its R, G and B weigh the sub-pixels alike)."""
    bake, render, _, _, _ = mods
    scene = sb.one_light_scene(16, 12)
    _visible_ball(scene)
    entry = bake.bake_scene(scene, tmp_path, engine="CYCLES", model=MODEL,
                            resolution=(16, 12), aa=2, render_samples=4)["frames"][0]
    comp = _read(render, tmp_path, entry["composite"]["exr"])
    combined = _read(render, tmp_path, entry["combined"])
    light = _read(render, tmp_path, entry["lights"]["Lamp"]["contribution"])
    dens = _read(render, tmp_path, entry["lights"]["Lamp"]["shadow_density"])[..., 0]
    again = combined[..., :3] - light[..., :3] * dens[..., None]
    assert np.abs(comp[..., :3] - again).max() < 1e-4


def test_compose_in_bands_equals_compose_at_once(addon):
    """subpixel.compose works a band of output rows at a time (bounded temporaries): any
    band gives the same arrays; a pixel no light reaches gets the plain mean density."""
    from softshadow.operators.bake import subpixel

    rng = np.random.default_rng(3)
    k, h, w = 3, 7, 5
    combined = rng.random((h * k, w * k, 4)).astype(np.float32)
    light = rng.random((h * k, w * k, 4)).astype(np.float32)
    light[:k, :k] = 0.0                                  # pixel (0, 0): no light
    dens = rng.random((h * k, w * k))
    lights = [{"contribution": light, "density": dens, "strength": 0.7}]
    whole = subpixel.compose(combined, lights, k)
    banded = subpixel.compose(combined, lights, k, band=2)
    for key in ("composite", "combined"):
        assert np.array_equal(whole[key], banded[key])
    for a, b in zip(whole["lights"][0], banded["lights"][0], strict=True):
        assert np.array_equal(a, b)
    assert abs(whole["lights"][0][1][0, 0] - dens[:k, :k].mean()) < 1e-6
