"""The accuracy scenes of issue 11 (sample_blends/accuracy/): they are what the generator makes,
the truth and the bake show the same casters, and the "Done when" criterion at tiny size.

The criterion (issue 11), per soft-shadowed light, for the default model (``physical``, --aa 4):

    penumbra RMSE          <= max(0.006, 1.5 x the truth's penumbra noise)
    |mean penumbra bias|   <= 0.003 + the truth's own standard error of that mean

(the standard error is the truth's penumbra noise / sqrt(penumbra pixels), ``report.light_noise``).
Tiny size: 96 x 72 pixels, every render at most 8 samples; the truth's two halves are each the
mean of 32 renders of 8 samples with their own seeds (512 spp in all), the bake's own render 8.

The world scenes of issue 15 (``WORLD_NAMES``) are checked the same way against issue 15's
bound on the World row's RMSE over its receivers (compare's Cycles world-only truth):
0.01 for spheres, 0.02 for capsules and triangles under a uniform world, 0.03 for an SH world;
the bake at ``--aa 4`` for the spheres and 2 for the others (``WORLD_AA``).
"""

import json
import math
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
ACCURACY = REPO / "sample_blends" / "accuracy"
NAMES = ("accuracy_sphere_light", "accuracy_big_light", "accuracy_low_light",
         "accuracy_rectangle", "accuracy_disk", "accuracy_capsule", "accuracy_triangle")
WORLD_BOUNDS = {"accuracy_world_sphere": 0.01, "accuracy_world_capsule": 0.02,
                "accuracy_world_triangle": 0.02, "accuracy_world_sh": 0.03}
WORLD_NAMES = tuple(WORLD_BOUNDS)
# the bake's sub-pixels per scene at tiny size: the hulls' world quadrature at 4 x 4 was most of
# those cases' time (the triangles 216 s on 5.0), and their figures sit far inside the bounds
WORLD_AA = {"accuracy_world_sphere": 4, "accuracy_world_capsule": 2,
            "accuracy_world_triangle": 2, "accuracy_world_sh": 2}
TINY = {"resolution": (96, 72), "reference_per_render": 8, "render_samples": 8}


def _open(name):
    import bpy

    bpy.ops.wm.open_mainfile(filepath=str(ACCURACY / f"{name}.blend"), load_ui=False,
                             use_scripts=False)
    return bpy.context.scene


def test_generator_lists_every_committed_accuracy_scene(make_samples):
    assert tuple(make_samples.ACCURACY) == NAMES + WORLD_NAMES
    assert sorted(p.stem for p in ACCURACY.glob("*.blend")) == sorted(NAMES + WORLD_NAMES)


@pytest.mark.parametrize("name", NAMES + WORLD_NAMES)
def test_accuracy_scene_is_what_the_generator_makes(addon, make_samples, name):
    import bpy

    export = addon.operators.export
    committed = export.scene_description(_open(name), bpy.context.evaluated_depsgraph_get())
    scene = make_samples.build(name)
    made = export.scene_description(scene, bpy.context.evaluated_depsgraph_get())
    assert json.dumps(committed, sort_keys=True) == json.dumps(made, sort_keys=True) or \
        committed == pytest.approx(made)
    uniform = {"accuracy_world_sh": None}.get(name, (0.5, 0.5, 0.5) if name in WORLD_NAMES
                                               else (0.0, 0.0, 0.0))  # black: direct light only
    lamp = scene.objects["Lamp"].data
    if lamp.type == "POINT":
        assert lamp.use_soft_falloff is False                       # a true sphere light
    r = scene.render
    assert (r.resolution_x, r.resolution_y) == (96, 72) and scene.cycles.samples <= 8
    world = addon.operators.export.world.world_block       # the world the render sees
    made = world(scene)
    committed = world(_open(name))
    assert made["type"] == committed["type"] == ("uniform" if uniform else "sh")
    if uniform:
        assert made == committed and made["strength"] == 1.0
        assert made["color"] == pytest.approx(list(uniform))
    else:                      # the packed image's pixels, projected (export/world.py)
        assert np.allclose(made["coefficients"], committed["coefficients"], atol=1e-3)


def test_the_accuracy_lights_are_the_issues(addon):
    """The scenes hold the lights the issue names."""
    def lamp(name):
        return _open(name).objects["Lamp"]

    sphere = lamp("accuracy_sphere_light")
    assert sphere.data.shadow_soft_size == pytest.approx(1.2)
    assert sphere.location.z == pytest.approx(6.0)
    big = lamp("accuracy_big_light")
    assert 26.0 <= math.degrees(math.asin(big.data.shadow_soft_size / big.location.z)) <= 30.0
    low = lamp("accuracy_low_light")
    assert math.degrees(math.atan2(low.location.z, math.hypot(*low.location.xy))) < 15.0
    rect = lamp("accuracy_rectangle")
    assert (rect.data.shape, rect.data.size, rect.data.size_y) == ("RECTANGLE", pytest.approx(2.4),
                                                                   pytest.approx(0.6))
    assert rect.rotation_euler.x != 0.0 and rect.rotation_euler.z != 0.0   # tilted, spun
    disk = lamp("accuracy_disk")
    assert (disk.data.shape, disk.data.size) == ("DISK", pytest.approx(1.6))


def _compare(addon, name, out, **options):
    settings = {**TINY, "spp": (1,), "models": ("physical",), "aa": (4,),
                "reference_spp": 512, **options}
    return addon.operators.compare.compare_scene(ACCURACY / f"{name}.blend", out,
                                                 log=lambda _t: None, **settings)


def test_the_truth_and_the_bake_show_the_same_casters(addon, tmp_path):
    """Like with like: the bake's image shows the truth's exact geometry (its Cycles shadows
    off, the stand-ins hidden), so on the casters' own pixels the two images agree up to the
    bake's 8-spp render noise, and the floor is not shadowed twice."""
    result = _compare(addon, "accuracy_sphere_light", tmp_path / "cmp", reference_spp=32)
    bake = next(r for r in result["rows"] if r["method"] == "bake")
    geometry = result["truth_geometry"]
    assert set(geometry) == {"sphere"} and geometry["sphere"]["coverage"]["fraction"] < 0.02
    assert all(name.startswith("SoftShadow Exact") for name in result["casters"])
    # measured on 5.0.1: 0.022 on the casters, 0.009 on the receivers
    assert bake["image_rmse_casters"] is not None and bake["image_rmse_casters"] < 0.06
    assert bake["image_rmse_receivers"] < 0.05


def _engine_takes_normals() -> bool:
    from softshadow.softshadow_addon.models import MODELS

    return bool(getattr(MODELS["physical"], "takes_normals", False))


def _engine_models_area_lights() -> bool:
    """Whether the engine reads area lights as their real shapes with normals (its module
    ``models/area.py``; before it, an area light was an equal-area sphere light)."""
    import importlib.util

    return importlib.util.find_spec("softshadow.softshadow_addon.models.area") is not None


def _criterion(result):
    """Per light: (penumbra RMSE, its bound, |mean penumbra bias|, its bound) of the bake."""
    noise = {n["light"]: n for n in result["reference_noise"]["lights"]}
    bake = next(r for r in result["rows"] if r["method"] == "bake")
    out = []
    for x in bake["lights"]:
        n = noise[x["light"]]
        out.append((x["penumbra_rmse"], max(0.006, 1.5 * n["penumbra_rms"]),
                    abs(x["penumbra_bias"]), 0.003 + n["penumbra_mean_se"]))
    return out


NEEDS = {
    "accuracy_sphere_light": (_engine_takes_normals(),
                              "needs the engine's irradiance with normals (branch irradiance) "
                              "and the bake handing them over (branch bake-normals)"),
    "accuracy_rectangle": (_engine_takes_normals() and _engine_models_area_lights(),
                           "needs area lights as their real shapes in the engine (issue 11 "
                           "item 3) besides the normals"),
}


@pytest.mark.parametrize("name", [
    pytest.param(name, marks=pytest.mark.xfail(not ready, strict=True, reason=why))
    for name, (ready, why) in NEEDS.items()])
def test_done_when_criterion_at_tiny_size(addon, tmp_path, name):
    """Issue 11's "Done when" on the sphere-light and the rectangle scenes (bounds above); an
    expected failure while the engine lacks what the scene needs (strict: a pass then fails)."""
    result = _compare(addon, name, tmp_path / name)
    failures = []
    for rmse, rmse_max, bias, bias_max in _criterion(result):
        print(f"{name}: penumbra RMSE {rmse:.4f} (<= {rmse_max:.4f}), |bias| {bias:.4f} "
              f"(<= {bias_max:.4f})")
        if rmse > rmse_max or bias > bias_max:
            failures.append((rmse, rmse_max, bias, bias_max))
    assert not failures, failures


@pytest.mark.parametrize("name", WORLD_NAMES)
def test_world_done_when_at_tiny_size(addon, tmp_path, name):
    """Issue 15's "Done when" on the world scenes: the bake's World row (evaluate_world at its
    receivers) against Cycles world-only with and without the casters, RMSE over the receivers
    within the scene's bound; the truth's own noise is reported beside it."""
    result = _compare(addon, name, tmp_path / name, aa=(WORLD_AA[name],))
    noise = next(n for n in result["reference_noise"]["lights"] if n["light"] == "World")
    bake = next(r for r in result["rows"] if r["method"] == "bake")
    world = next(x for x in bake["lights"] if x["light"] == "World")
    print(f"{name}: World RMSE {world['rmse']:.4f} (<= {WORLD_BOUNDS[name]}), bias "
          f"{world['bias']:+.4f}, truth noise {noise['rms']:.4f} ({result['reference_spp']} spp)")
    assert 0.0 < noise["rms"] < WORLD_BOUNDS[name]      # measured, and fine enough to judge by
    assert world["rmse"] <= WORLD_BOUNDS[name], (world, noise)
