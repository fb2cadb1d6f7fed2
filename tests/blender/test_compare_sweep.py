"""compare's sweep of the bake's render samples: curves, the time to reach an image error, the
two-panel plot, and a tiny whole run with the shadowless render's lights as points."""

import importlib.util
import json
import math
from pathlib import Path

import pytest
from softshadow.operators import report

_spec = importlib.util.spec_from_file_location(
    "compare_scenes", Path(__file__).with_name("test_compare.py"))
_cmp = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_cmp)
W, H, _hand_made_scene = _cmp.W, _cmp.H, _cmp._hand_made_scene


def _row(method, setting, seconds, image, shadow=0.1, **extra):
    return {"method": method, "setting": setting, "seconds": seconds, "image_rmse": image,
            "shadow_rmse": shadow, **extra}


CURVE_ROWS = [
    _row("cycles", "spp=1", 1.0, 0.04, spp=1),
    _row("cycles", "spp=4", 4.0, 0.01, spp=4),
    _row("cycles", "spp=16", 16.0, 0.004, spp=16),
    _row("bake", "paper aa=1 rs=1", 0.5, 0.03, curve="paper aa=1", model="paper", aa=1,
         render_samples=1),
    _row("bake", "paper aa=1 rs=4", 1.0, 0.0075, curve="paper aa=1", model="paper", aa=1,
         render_samples=4),
    _row("bake", "physical aa=1 rs=1", 0.6, 0.003, curve="physical aa=1", model="physical",
         aa=1, render_samples=1),
]


def test_rows_group_into_curves_by_setting_without_the_samples():
    got = report.curves(CURVE_ROWS)
    assert list(got) == ["Cycles", "paper aa=1", "physical aa=1"]
    assert [r["setting"] for r in got["paper aa=1"]] == ["paper aa=1 rs=1", "paper aa=1 rs=4"]
    # a row of a run without a sweep (no "curve") is a curve of its own
    assert report.curve_name({"method": "bake", "setting": "paper aa=1"}) == "paper aa=1"


def test_time_to_error_interpolates_log_log_and_says_when_not_reached():
    cyc = report.curves(CURVE_ROWS)["Cycles"]
    t = report.time_to_error(cyc, 0.02, "image_rmse")
    # log-log between (1 s, 0.04) and (4 s, 0.01): error ~ t^-1, so 0.02 at 2 s
    assert t["how"] == "interpolated" and t["seconds"] == pytest.approx(2.0)
    assert report.time_to_error(cyc, 0.01, "image_rmse") == {"seconds": 4.0, "how": "measured"}
    assert report.time_to_error(cyc, 0.001, "image_rmse") == {"seconds": None,
                                                              "how": "not reached"}
    best = report.curves(CURVE_ROWS)["physical aa=1"]
    assert report.time_to_error(best, 0.005, "image_rmse") == {"seconds": 0.6,
                                                               "how": "at its first point"}


def test_times_to_error_give_cycles_ratio_and_lines_and_table():
    entries = report.times_to_error(CURVE_ROWS, (0.02, 0.005))
    by = {e["curve"]: e for e in entries}
    paper = by["paper aa=1"]["times"]
    # paper: log-log between (0.5, 0.03) and (1.0, 0.0075): 0.02 at 0.5 * 2^(log(1.5)/log(4))
    assert paper[0.02]["seconds"] == pytest.approx(0.5 * 2 ** (math.log(1.5) / math.log(4)))
    assert paper[0.02]["cycles_ratio"] == pytest.approx(2.0 / paper[0.02]["seconds"])
    assert paper[0.005]["seconds"] is None
    lines = report.time_lines(entries, (0.02, 0.005))
    assert any(ln.startswith("time to image RMSE: paper aa=1: image RMSE 0.02: ")
               and "image RMSE 0.005: not reached" in ln for ln in lines)
    assert any("physical aa=1" in ln and "<= 0.6 s" in ln for ln in lines)
    table = "\n".join(report.time_table(entries, (0.02, 0.005)))
    assert "| physical aa=1 | 1 | 0.0030 | <= 0.6 (3.33x) |" in table


def test_the_plot_has_a_panel_per_error_and_a_line_per_curve(tmp_path, without_matplotlib):
    path, _how = report.plot_accuracy_vs_time(CURVE_ROWS, tmp_path / "p.png",
                                              keys=("shadow_rmse", "image_rmse"))
    img = report.read_png(path)
    assert img.shape == (440, 1280, 3)
    # the paper curve (second colour) is a line: many pixels of its colour in the image panel
    colour = report.plots.PALETTE[1]
    right = img[:, 640:]
    assert ((right == colour).all(-1)).sum() > 60


def test_report_lists_the_time_to_image_error_per_curve(tmp_path):
    path = report.write_report(tmp_path, {"scene": "x.blend"}, CURVE_ROWS, {})
    text = path.read_text()
    assert "## Time to reach an image RMSE, per curve" in text
    assert "| Cycles | 3 |" in text and "| paper aa=1 | 2 |" in text
    assert "## Equal whole-frame image error" in text


def test_compare_sweeps_render_samples_and_bakes_with_point_lights(addon, scene, tmp_path):
    """Each (model, aa, lights' form) a curve over the render samples; the point-light bake's
    lights are put back; its 1-sample image has no light-sampling noise on the diffuse floor."""
    import bpy

    compare = addon.operators.compare
    _hand_made_scene(scene)
    blend = tmp_path / "hand.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend), copy=True)
    out = tmp_path / "cmp"
    lines = []
    result = compare.compare_scene(blend, out, spp=(1, 4), models=("physical",),
                                   reference_spp=8, aa=(1,), render_samples=(1, 4),
                                   point_lights=(False, True), log=lines.append)
    rows = result["rows"]
    assert [r["setting"] for r in rows] == [
        "spp=1", "spp=4", "physical aa=1 rs=1", "physical aa=1 rs=4",
        "physical aa=1 point rs=1", "physical aa=1 point rs=4"]
    assert [r["render_samples"] for r in rows[2:]] == [1, 4, 1, 4]
    assert [r["curve"] for r in rows[2:]] == ["physical aa=1"] * 2 + ["physical aa=1 point"] * 2
    saved = json.loads((out / "compare.json").read_text())
    assert saved["render_samples"] == [1, 4] and saved["point_lights"] == [False, True]
    curves = [e["curve"] for e in saved["time_to_image"]]
    assert curves == ["Cycles", "physical aa=1", "physical aa=1 point"]
    assert [t["image_rmse"] for t in saved["time_to_image"][0]["times"]] == [0.02, 0.01, 0.005]
    assert sum(ln.startswith("time to image RMSE: ") for ln in lines) == 3     # printed
    assert "## Time to reach an image RMSE, per curve" in (out / "report.md").read_text()
    width = int.from_bytes((out / "accuracy_vs_time.png").read_bytes()[16:20], "big")
    assert width >= 1280                                  # two panels (raster or matplotlib)
    # the point light: same shadow, far less noise in the 1-sample image on the floor
    normal, point = rows[2], rows[4]
    assert point["image_rmse_receivers"] < 0.5 * normal["image_rmse_receivers"]
    assert abs(point["shadow_rmse"] - normal["shadow_rmse"]) < 0.05
    # the reopened file's lamp keeps its radius (the bake put it back)
    assert bpy.data.lights["Lamp"].shadow_soft_size == pytest.approx(0.3)
    assert result["resolution"] == [W, H]


def test_point_lights_bake_records_the_setting_and_restores_the_light(addon, scene, tmp_path):
    import bpy

    _hand_made_scene(scene)
    manifest = addon.operators.bake.bake_scene(scene, str(tmp_path / "b"), engine="CYCLES",
                                               model="physical", render_samples=1,
                                               resolution=(W // 2, H // 2), point_lights=True)
    assert manifest["settings"]["point_lights"] is True
    assert bpy.data.lights["Lamp"].shadow_soft_size == pytest.approx(0.3)
    plain = addon.operators.bake.bake_scene(scene, str(tmp_path / "c"), engine="CYCLES",
                                            model="physical", render_samples=1,
                                            resolution=(W // 2, H // 2))
    assert "point_lights" not in plain["settings"]                  # as before


def test_compare_bakes_each_samples_per_subpixel_once(addon, scene, tmp_path):
    """At aa 2 the bake shares its render samples out over 2 x 2 sub-pixels (bake.subpixel):
    1 and 4 samples are both one sample per sub-pixel, the same bake, so 4 is not baked again;
    8 (two per sub-pixel) is."""
    import bpy

    compare = addon.operators.compare
    _hand_made_scene(scene)
    blend = tmp_path / "hand.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend), copy=True)
    lines = []
    result = compare.compare_scene(blend, tmp_path / "cmp", spp=(1,), models=("physical",),
                                   reference_spp=8, aa=(2,), render_samples=(1, 4, 8),
                                   log=lines.append)
    assert [r["setting"] for r in result["rows"]] == [
        "spp=1", "physical aa=2 rs=1", "physical aa=2 rs=8"]
    assert any("physical aa=2 rs=4: 1 sample(s) per sub-pixel" in ln for ln in lines)
