"""compare's World row (issue 15; operators/compare/world.py): a world that lights the scene is
one more row of the truth and of every contender that has a world density, with the truth's own
noise; a black or absent world gives no row. Tiny renders (<= 48 x 36 px, <= 8 samples)."""

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

_spec = importlib.util.spec_from_file_location(
    "scene_builders", Path(__file__).with_name("scene_builders.py"))
sb = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(sb)

W, H = 48, 36


def _set_world(scene, color, strength=1.0):
    """A uniform world of ``color`` x ``strength`` (None: no world at all)."""
    import bpy

    if color is None:
        scene.world = None
        return
    world = bpy.data.worlds.new("Sky")
    world.color = color[:3]
    tree = getattr(world, "node_tree", None)
    if tree is not None:                          # 5.0: a new world always has its nodes
        bg = next(n for n in tree.nodes if n.type == "BACKGROUND")
        bg.inputs["Color"].default_value = (*color[:3], 1.0)
        bg.inputs["Strength"].default_value = strength
    scene.world = world


def _world_scene(tmp_path, color, name="world.blend", toggle=True):
    """A tiny file with a sphere, a lamp and the world ``color``; World Shadows ``toggle``."""
    import bpy

    bpy.ops.wm.read_homefile(use_empty=True)
    scene = sb.base_scene(W, H)
    sb.add_sphere_primitive(scene, "Ball", (0.0, 0.0, 0.7), 0.5)
    sb.add_point_light(scene, "Lamp", (1.0, -1.0, 4.0), radius=0.5, energy=60.0)
    _set_world(scene, color)
    scene.softshadow.world_shadows = toggle
    blend = tmp_path / name
    bpy.ops.wm.save_as_mainfile(filepath=str(blend), copy=True)
    return blend


def _run(addon, blend, out, monkeypatch, **options):
    """compare_scene at tiny settings; returns (compare.json content, truth, pictures)."""
    compare = addon.operators.compare
    seen = {}
    real = compare.pipeline.write_pictures

    def keep(out_dir, setup, truth, rows, pictures):
        seen.update(truth=truth, pictures=pictures)
        return real(out_dir, setup, truth, rows, pictures)

    monkeypatch.setattr(compare.pipeline, "write_pictures", keep)
    settings = {"spp": (2,), "models": ("physical",), "aa": (2,), "reference_spp": 16,
                "reference_per_render": 8, "render_samples": 2, **options}
    result = compare.compare_scene(blend, out, log=lambda _t: None, **settings)
    return result, seen["truth"], seen["pictures"]


def test_a_lighting_world_is_a_row_with_its_truth_noise(addon, tmp_path, monkeypatch):
    blend = _world_scene(tmp_path, (0.5, 0.5, 0.5))
    result, truth, pictures = _run(addon, blend, tmp_path / "cmp", monkeypatch)
    world = addon.operators.compare.world
    assert result["world"]["type"] == "uniform" and result["world_truth"]
    assert result["rows_of_truth"] == ["Lamp", world.WORLD_ROW] == truth.names
    noise = {n["light"]: n for n in result["reference_noise"]["lights"]}
    assert math.isfinite(noise["World"]["rms"]) and noise["World"]["rms"] > 0.0  # measured
    assert truth.valid[-1].sum() > 0.5 * truth.receiver.sum()   # the sky reaches the floor
    for dens in [truth.density] + [p[0] for p in pictures.values()]:
        assert dens.shape[0] == 2 and np.all(np.isfinite(dens))
        assert dens.min() >= 0.0 and dens.max() <= 1.0
    # the contact shadow under the ball: the sky is blocked there, in truth and in the bake
    bake = next(p for s, p in pictures.items() if s.startswith("physical"))[0][-1]
    for dens in (truth.density[-1], bake):
        assert dens[truth.valid[-1]].max() > 0.2
    for row in result["rows"]:
        lights = {x["light"]: x for x in row["lights"]}
        assert set(lights) == {"Lamp", "World"}, row["setting"]
        assert row["world_seconds"] > 0.0
        assert all(math.isfinite(v) for v in (row["shadow_rmse"], row["max_error"]))
    bake_row = next(r for r in result["rows"] if r["method"] == "bake")
    rmse = float(np.sqrt(np.mean((bake - truth.density[-1])[truth.valid[-1]] ** 2)))
    assert rmse < 0.1                     # measured 5.0.1: a few hundredths at 16 spp
    assert (tmp_path / "cmp" / bake_row["heatmap"]).is_file()
    text = (tmp_path / "cmp" / "report.md").read_text()
    assert "## The world row" in text and f"{bake_row['lights'][-1]['rmse']:.4f}" in text


@pytest.mark.parametrize("color", [(0.0, 0.0, 0.0), None], ids=["black", "absent"])
def test_a_black_or_absent_world_has_no_row(addon, tmp_path, monkeypatch, color):
    blend = _world_scene(tmp_path, color)
    result, truth, _ = _run(addon, blend, tmp_path / "cmp", monkeypatch, reference_spp=2,
                            spp=(1,), aa=(1,), render_samples=1)
    assert result["world"] is None and result["world_truth"] is None
    assert truth.names == ["Lamp"] and truth.density.shape[0] == 1
    assert all([x["light"] for x in r["lights"]] == ["Lamp"] and "world_seconds" not in r
               for r in result["rows"])


def test_the_world_row_can_be_left_out(addon, tmp_path, monkeypatch):
    blend = _world_scene(tmp_path, (0.5, 0.5, 0.5))
    result, truth, _ = _run(addon, blend, tmp_path / "cmp", monkeypatch, reference_spp=2,
                            spp=(1,), aa=(1,), render_samples=1, world=False)
    assert result["world"] is None and truth.names == ["Lamp"]


def test_the_world_row_follows_the_scenes_world_shadows_toggle(addon, tmp_path, monkeypatch):
    """compare measures the bake the artist set up: with World Shadows off (the default of a new
    scene) a lighting world gives no row unless ``world=True`` asks for it."""
    blend = _world_scene(tmp_path, (0.5, 0.5, 0.5), toggle=False)
    result, truth, _ = _run(addon, blend, tmp_path / "off", monkeypatch, reference_spp=2,
                            spp=(1,), aa=(1,), render_samples=1)
    assert result["world"] is None and truth.names == ["Lamp"]
    result, truth, _ = _run(addon, blend, tmp_path / "asked", monkeypatch, reference_spp=2,
                            spp=(1,), aa=(1,), render_samples=1, world=True)
    assert result["world"]["type"] == "uniform" and truth.names[-1] == "World"


def test_a_bake_rows_world_is_the_bakes_own_pass_or_the_same_evaluation(addon, tmp_path,
                                                                       monkeypatch):
    """With World Shadows on, the bake row's World density is the bake's own density_world file
    (not evaluated twice); with them off and the row asked for, compare evaluates it on the
    bake's receivers. At aa 1 the two are the same image."""
    worlds = {}
    for toggle in (True, False):
        blend = _world_scene(tmp_path, (0.5, 0.5, 0.5), name=f"w{toggle}.blend", toggle=toggle)
        result, truth, pictures = _run(addon, blend, tmp_path / str(toggle), monkeypatch,
                                       reference_spp=2, spp=(1,), aa=(1,), render_samples=1,
                                       world=True)
        (bake,) = [p[0][-1] for s, p in pictures.items() if s.startswith("physical")]
        row = next(r for r in result["rows"] if r["method"] == "bake")
        assert row["world_seconds"] > 0.0
        worlds[toggle] = bake
    assert worlds[True][truth.valid[-1]].max() > 0.2          # the sky blocked under the ball
    assert np.allclose(worlds[True], worlds[False], atol=1e-4)
