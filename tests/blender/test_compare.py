"""The comparison with Cycles: metrics on synthetic arrays, the true-density formula on hand-made
cases, the pictures, and (tiny) whole runs of ``compare_scene`` whose rows must be measurements."""

import json
import math

import numpy as np
import pytest
from softshadow.operators import report

# ------------------------------------------------------------------ true density, hand-made


def test_true_density_of_hand_made_passes():
    # 2x3 receiver: fully lit, half shadowed, umbra; a background pixel; a pixel facing away.
    unlit = np.array([[2.0, 2.0, 2.0], [2.0, 0.0, 4.0]])
    lit = np.array([[2.0, 1.0, 0.0], [1.5, 0.0, 1.0]])
    receiver = np.array([[True, True, True], [True, True, False]])
    d, valid = report.true_density(lit, unlit, receiver)
    assert valid.tolist() == [[True, True, True], [True, False, False]]
    np.testing.assert_allclose(d, [[0.0, 0.5, 1.0], [0.25, 0.0, 0.0]])


def test_true_density_uses_luminance_of_rgb_and_clips_noise():
    unlit = np.zeros((1, 3, 4))
    unlit[..., :3] = [1.0, 0.5, 0.25]
    lit = unlit.copy()
    lit[0, 0, :3] *= 0.2            # density 0.8 in every channel
    lit[0, 1, :3] *= 1.1            # noise brighter than unshadowed -> clipped to 0
    lit[0, 2, :3] = -0.5            # negative noise -> clipped to 1
    d, valid = report.true_density(lit, unlit)
    assert valid.all()
    np.testing.assert_allclose(d[0], [0.8, 0.0, 1.0])


def test_true_density_ignores_pixels_out_of_the_lights_reach():
    unlit = np.full((4, 4), 10.0)
    unlit[0, 0] = 1e-6              # grazing: below 1e-3 of the light's level
    lit = unlit * 0.5
    lit[0, 0] = 0.0
    d, valid = report.true_density(lit, unlit)
    assert not valid[0, 0] and valid.sum() == 15
    assert d[0, 0] == 0.0 and np.allclose(d[valid], 0.5)


def test_true_density_never_returns_nan():
    lit = np.array([[np.nan, np.inf, 1.0]])
    unlit = np.array([[1.0, 1.0, np.nan]])
    d, valid = report.true_density(lit, unlit)
    assert np.isfinite(d).all() and ((d >= 0) & (d <= 1)).all()
    assert not valid[0, 2]


# -------------------------------------------------------------------- metrics, synthetic


def test_density_metrics_on_synthetic_arrays():
    truth = np.array([[0.0, 0.5, 1.0, 0.3]])
    est = np.array([[0.1, 0.4, 1.0, 0.9]])
    valid = np.array([[True, True, True, False]])
    m = report.density_metrics(truth, est, valid)
    assert m["pixels"] == 3 and m["penumbra_pixels"] == 1
    assert m["shadow_rmse"] == pytest.approx(math.sqrt((0.01 + 0.01 + 0) / 3))
    assert m["max_error"] == pytest.approx(0.1)
    assert m["penumbra_rmse"] == pytest.approx(0.1)
    assert m["mean_error"] == pytest.approx(0.0)


def test_density_metrics_over_several_lights_and_empty_masks():
    truth = np.zeros((2, 2, 2))
    est = np.ones((2, 2, 2))
    valid = np.zeros((2, 2, 2), bool)
    valid[1, 0, 0] = True
    m = report.density_metrics(truth, est, valid)
    assert m["pixels"] == 1 and m["shadow_rmse"] == 1.0 and m["penumbra_pixels"] == 0
    assert m["penumbra_rmse"] == 0.0
    empty = report.density_metrics(truth, est, np.zeros_like(valid))
    assert empty["shadow_rmse"] == 0.0 and empty["max_error"] == 0.0


def test_image_rmse_is_relative_to_the_mean():
    truth = np.full((4, 4, 4), 2.0)
    est = truth.copy()
    est[..., :3] += 0.2             # alpha is ignored
    assert report.image_rmse(truth, est) == pytest.approx(0.1)
    mask = np.zeros((4, 4), bool)
    mask[0, 0] = True
    est[1:, :, :3] = 100.0
    assert report.image_rmse(truth, est, mask) == pytest.approx(0.1)
    assert report.image_rmse(np.zeros((2, 2)), np.ones((2, 2))) == 0.0


def test_reference_noise_of_two_halves():
    rng = np.random.default_rng(1)
    truth = np.full((200, 200), 0.5)
    sigma = 0.04
    a = truth + rng.normal(0, sigma, truth.shape)
    b = truth + rng.normal(0, sigma, truth.shape)
    noise = report.reference_noise(a, b, np.ones(truth.shape, bool))
    # the mean of the halves has sigma / sqrt(2)
    assert noise["rms"] == pytest.approx(sigma / math.sqrt(2), rel=0.05)
    assert noise["penumbra_rms"] == pytest.approx(noise["rms"], rel=0.01)


def test_equal_error_ratios_interpolate_the_cycles_curve_log_log():
    rows = [
        {"method": "cycles", "setting": "spp=4", "spp": 4, "seconds": 1.0, "shadow_rmse": 0.1},
        {"method": "cycles", "setting": "spp=64", "spp": 64, "seconds": 100.0,
         "shadow_rmse": 0.001},
        {"method": "bake", "setting": "paper", "seconds": 2.0, "shadow_rmse": 0.01},
        {"method": "bake", "setting": "bad", "seconds": 2.0, "shadow_rmse": 0.5},
    ]
    q = report.equal_error_ratios(rows)
    assert q[0]["cycles_seconds"] == pytest.approx(10.0)
    assert q[0]["time_ratio"] == pytest.approx(5.0)
    assert q[1]["cycles_seconds"] is None and "less accurate" in q[1]["note"]


# ------------------------------------------------------------------------------ pictures


def test_png_round_trip_and_labels(tmp_path):
    img = np.zeros((5, 7, 3), np.uint8)
    img[1, 2] = (255, 10, 20)
    back = report.read_png(report.write_png(tmp_path / "a.png", img))
    np.testing.assert_array_equal(back, img)
    labelled = report.label(report.density_image(np.linspace(0, 1, 40).reshape(4, 10)), "SPP=16")
    assert labelled.shape[0] > 4 and (labelled[:13] == 0).any()  # ink in the label strip
    heat = report.heatmap(np.array([[0.0, 1.0]]), np.array([[True, False]]))
    assert tuple(heat[0, 0]) == (0, 0, 4) and tuple(heat[0, 1]) == (128, 128, 128)
    assert report.text_mask("ab?").shape == (7, 18)


def test_accuracy_plot_draws_with_and_without_matplotlib(tmp_path, without_matplotlib):
    rows = [
        {"method": "cycles", "setting": "spp=1", "spp": 1, "seconds": 0.5, "shadow_rmse": 0.2},
        {"method": "cycles", "setting": "spp=8", "spp": 8, "seconds": 2.0, "shadow_rmse": 0.05},
        {"method": "bake", "setting": "paper aa=1", "model": "paper", "aa": 1,
         "seconds": 0.8, "shadow_rmse": 0.0},
    ]
    path, how = report.plot_accuracy_vs_time(rows, tmp_path / "plot.png", noise=0.01)
    assert "matplotlib is not importable" in how and path.exists()
    assert report.read_png(path).shape == (440, 640, 3)


def test_report_and_json_are_written(tmp_path):
    rows = [{"method": "cycles", "setting": "spp=4", "spp": 4, "seconds": 1.0,
             "shadow_rmse": 0.1, "max_error": 0.5, "penumbra_rmse": 0.2, "image_rmse": 0.03,
             "bake_seconds": None}]
    path = report.write_report(tmp_path, {"scene": "x.blend", "reference_spp": 8,
                                          "reference_noise": {"rms": 0.01}}, rows,
                               {"side by side": "side_by_side.png"})
    text = path.read_text()
    assert "| cycles | spp=4 | 1.000 | - | 0.1000 |" in text and "side_by_side.png" in text
    out = report.write_json(tmp_path / "c.json", {"a": np.float64(1.5), "b": float("nan")})
    assert json.loads(out.read_text()) == {"a": 1.5, "b": None}


# ------------------------------------------------------------- real Cycles, hand-made scene

W, H = 48, 36              # pixels; the ortho camera shows x in [-4, 4], y in [-3, 3]


def _hand_made_scene(scene, light_radius=0.3, light_at=(4.0, 0.0, 4.0)):
    """Floor at z = 0, a sphere primitive r = 0.5 at (0, 0, 1), a sphere light r = 0.3 at
    (4, 0, 4), an orthographic camera looking straight down. The umbra lies around
    (-1.33, 0, 0); the sphere itself covers the image centre."""
    import bpy

    mesh = bpy.data.meshes.new("Floor")
    mesh.from_pydata([(-6, -6, 0), (6, -6, 0), (6, 6, 0), (-6, 6, 0)], [], [(0, 1, 2, 3)])
    scene.collection.objects.link(bpy.data.objects.new("Floor", mesh))
    cam = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    cam.data.type = "ORTHO"
    cam.data.ortho_scale = 8.0
    cam.location = (0.0, 0.0, 10.0)
    scene.collection.objects.link(cam)
    scene.camera = cam
    ball = bpy.data.objects.new("Ball", None)
    ball.empty_display_type = "SPHERE"
    ball.empty_display_size = 0.5
    ball.location = (0.0, 0.0, 1.0)
    ball.softshadow.kind = "SPHERE"
    scene.collection.objects.link(ball)
    data = bpy.data.lights.new("Lamp", "POINT")
    data.energy = 2000.0
    data.shadow_soft_size = light_radius
    data.softshadow.enabled = True
    lamp = bpy.data.objects.new("Lamp", data)
    lamp.location = light_at
    scene.collection.objects.link(lamp)
    scene.render.resolution_x, scene.render.resolution_y = W, H
    scene.render.resolution_percentage = 100
    scene.softshadow.render_samples = 2
    scene.softshadow.samples = 8
    return scene


def _pixel(x, y):
    """(row from the top, column) of the pixel showing floor point (x, y)."""
    return int((3.0 - y) / 6.0 * H), int((x + 4.0) / 8.0 * W)


def test_ground_truth_on_a_hand_made_scene(addon, scene, tmp_path):
    compare = addon.operators.compare
    _hand_made_scene(scene)
    setup = compare.prepare_scene(scene)
    assert setup.resolution == (W, H) and setup.lights == ["Lamp"]
    assert len(setup.casters) == 1 and scene.objects[setup.casters[0]].softshadow.generated
    assert scene.objects["Lamp"].data.use_soft_falloff is False
    truth = compare.ground_truth(scene, setup, tmp_path, reference_spp=8, log=lambda _t: None)
    d, valid = truth.density[0], truth.valid[0]
    assert d.shape == (H, W) and np.isfinite(d).all()
    assert not valid[_pixel(0.0, 0.0)]            # the sphere's own pixel is not a receiver
    assert d[_pixel(-1.4, 0.0)] == 1.0            # umbra: no light at all
    # fully lit pixels are exact: shadowed and shadowless renders share their seed
    lit = valid.copy()
    lit[:, : W // 2 + 6] = False
    assert lit.sum() > 100 and np.abs(d[lit]).max() < 1e-6
    pen = report.penumbra_mask(d, valid)
    assert pen.sum() > 5                          # a soft edge between the two
    assert truth.noise["penumbra_rms"] > 0.0 and truth.noise["rms"] < 0.2
    assert truth.spp == 8


ROW_KEYS = ("method", "setting", "seconds", "shadow_rmse", "max_error", "penumbra_rmse",
            "image_rmse")


def test_compare_scene_writes_measured_rows_and_pictures(addon, scene, tmp_path):
    import bpy

    compare = addon.operators.compare
    _hand_made_scene(scene)
    blend = tmp_path / "hand.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend), copy=True)
    out = tmp_path / "cmp"
    lines = []
    compare.compare_scene(blend, out, spp=(1, 4), models=("paper", "physical"),
                          reference_spp=8, aa=(1, 2), render_samples=2, repeat=2,
                          log=lines.append)
    assert any("reference noise" in ln for ln in lines)       # printed
    saved = json.loads((out / "compare.json").read_text())
    rows = saved["rows"]
    assert [r["setting"] for r in rows] == ["spp=1", "spp=4", "paper aa=1", "paper aa=2",
                                            "physical aa=1", "physical aa=2"]
    assert saved["resolution"] == [W, H] and saved["reference_spp"] == 8 and saved["repeat"] == 2
    assert saved["render_samples"] == 2                        # the bake's name
    assert all(r["render_samples"] == 2 and r["samples"] == 8 for r in rows[2:])
    assert saved["reference_noise"]["penumbra_rms"] > 0.0
    for r in rows:
        assert all(r[k] is not None for k in ROW_KEYS), r
        assert r["seconds"] > 0.0 and 0.0 <= r["shadow_rmse"] <= r["max_error"] <= 1.0
        assert r["pixels"] == saved["receiver_pixels"]
        png = report.read_png(out / r["heatmap"])
        assert png.shape[1] >= 2 * W                           # light + colour bar
    for r in rows[2:]:
        assert 0.0 < r["bake_seconds"] < r["seconds"]          # evaluation is part of the total
        assert set(r["timings_s"]) == {"render", "bake", "composite"}
    # a 1-spp Cycles render is noisy: its error is measured, not zero
    assert rows[0]["shadow_rmse"] > 0.0 and rows[0]["image_rmse"] > 0.0
    # the bake's umbra is exact, so the physical model's error is finite and small on this scene
    assert rows[4]["shadow_rmse"] < 0.2
    for name in ("side_by_side.png", "accuracy_vs_time.png", "report.md"):
        assert (out / name).stat().st_size > 0
    text = (out / "report.md").read_text()
    assert all(f"| {r['method']} | {r['setting']} |" in text for r in rows)
    assert report.read_png(out / "side_by_side.png").shape[1] > 4 * W
    assert not list(out.glob(".compare-work-*"))               # the work folder is gone


def test_compare_refuses_bad_options_with_a_message(addon, scene, tmp_path):
    compare = addon.operators.compare
    with pytest.raises(compare.CompareError, match="--models: unknown model"):
        compare.compare_scene(tmp_path / "x.blend", tmp_path, models=("nope",))
    with pytest.raises(compare.CompareError, match="--reference-spp"):
        compare.compare_scene(tmp_path / "x.blend", tmp_path, reference_spp=1)
    assert not list(tmp_path.iterdir())                       # nothing written


def test_cli_has_compare_and_demo(addon):
    from softshadow.operators import cli

    parser = cli.build_parser()
    args = parser.parse_args(["compare", "f.blend", "-o", "d", "--spp", "1,4", "--models",
                              "paper", "--aa", "1", "--resolution", "32x24",
                              "--reference-spp", "8"])
    assert args.spp == (1, 4) and args.models == ("paper",) and args.resolution == (32, 24)
    assert parser.parse_args(["demo"]).output == "out/demo"
    assert cli.main(["compare", "missing.blend", "-o", "d"]) == 2
    args = parser.parse_args(["compare", "f.blend", "-o", "d", "--render-samples", "3",
                              "--samples", "5"])
    assert (args.render_samples, args.samples) == ((3,), 5)  # the bake's names
    args = parser.parse_args(["compare", "f.blend", "-o", "d"])
    assert args.render_samples == (1, 4, 16, 64) and not args.point_lights   # the sweep
    args = parser.parse_args(["compare", "f.blend", "-o", "d", "--render-samples", "1,8",
                              "--point-lights"])
    assert args.render_samples == (1, 8) and args.point_lights


def test_demo_is_offered_only_where_its_sample_exists(addon, tmp_path):
    """The installed zip has no sample_blends/: there ``demo`` is not offered, ``compare`` is."""
    compare = addon.operators.compare
    assert set(compare.cli_commands()) == {"compare", "demo"}    # a checkout
    assert set(compare.cli_commands(tmp_path / "spheres.blend")) == {"compare"}


def test_demo_compares_the_default_sample_and_says_where_the_pictures_are(
        addon, scene, tmp_path, monkeypatch, capsys):
    from softshadow.operators import cli

    compare = addon.operators.compare
    assert compare.DEMO_SAMPLE.name == "spheres.blend" and compare.DEMO_SAMPLE.exists()
    assert compare.DEMO["render_samples"] == (1, 4, 16, 64)      # the demo sweeps: curves
    monkeypatch.setattr(compare.commands, "DEMO", {"resolution": (32, 24), "spp": (1, 2),
                                                   "reference_spp": 4, "models": ("paper",),
                                                   "aa": (1,), "render_samples": (1, 2),
                                                   "point_lights": (False, True)})
    assert cli.main(["demo", "-o", str(tmp_path / "demo")]) == 0
    out = capsys.readouterr().out
    assert str(tmp_path / "demo" / "side_by_side.png") in out
    assert str(tmp_path / "demo" / "accuracy_vs_time.png") in out
    # the curves: a time-to-error line per curve, and the fastest bake per target
    assert out.count("softshadow: time to image RMSE: ") == 3
    assert out.count("softshadow: image RMSE 0.02: ") == 1
    rows = json.loads((tmp_path / "demo" / "compare.json").read_text())["rows"]
    assert [r["setting"] for r in rows] == ["spp=1", "spp=2", "paper aa=1 rs=1",
                                            "paper aa=1 rs=2", "paper aa=1 point rs=1",
                                            "paper aa=1 point rs=2"]


def test_compare_on_primitives_made_by_the_operators(addon, scene, tmp_path):
    """A capsule and a sphere from Add Shadow Primitive, proxies fitted to a mesh: compare
    hides what the primitives stand in for and measures every row."""
    import bpy

    compare = addon.operators.compare
    _hand_made_scene(scene)
    bpy.data.objects.remove(scene.objects["Ball"])
    scene.cursor.location = (-0.5, 0.8, 1.0)
    added = bpy.ops.softshadow.add_primitive(kind="SEGMENT", radius=0.25, size=1.5)
    assert added == {"FINISHED"}
    scene.cursor.location = (0.5, -1.0, 0.8)
    assert bpy.ops.softshadow.add_primitive(kind="SPHERE", radius=0.4) == {"FINISHED"}
    bpy.ops.mesh.primitive_cylinder_add(radius=0.3, depth=1.2, location=(1.0, 1.5, 0.8))
    mesh = bpy.context.object.name
    addon.operators.primitives.make_proxies(bpy.context.object)
    blend = tmp_path / "made.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend), copy=True)
    out = tmp_path / "cmp"
    result = compare.compare_scene(blend, out, spp=(2,), models=("paper",), reference_spp=4,
                                   aa=(1,), render_samples=1, log=lambda _t: None)
    assert mesh in result["hidden"]                            # its own shadow is replaced
    # exact geometry per primitive kind (compare/exact.py), its coverage bias measured
    assert {"sphere", "segment"} <= set(result["truth_geometry"])
    assert all(result["truth_geometry"][k]["coverage"]["fraction"] < 0.05
               for k in ("sphere", "segment"))
    assert len(result["casters"]) >= 2
    assert [r["setting"] for r in result["rows"]] == ["spp=2", "paper aa=1"]
    assert result["penumbra_pixels"] > 0
    assert all(r["seconds"] > 0 and r["pixels"] > 0 for r in result["rows"])


def test_ground_truth_agrees_with_the_exact_occluded_fraction(addon, scene, tmp_path):
    """On the hand-made scene the truth from light-group passes matches the engine's exact
    sphere-sphere occluded fraction (physical model), box-filtered over each pixel like the
    render: the formula, the masks and the pixel mapping are right."""
    from softshadow import softshadow_addon as engine

    compare = addon.operators.compare
    _hand_made_scene(scene)
    setup = compare.prepare_scene(scene)
    truth = compare.ground_truth(scene, setup, tmp_path, reference_spp=64, log=lambda _t: None)
    k = 4                                                    # 4 x 4 points per pixel
    xs = -4.0 + (np.arange(W * k) + 0.5) * 8.0 / (W * k)
    ys = 3.0 - (np.arange(H * k) + 0.5) * 6.0 / (H * k)      # row 0 at the top
    pts = np.stack(np.broadcast_arrays(xs[None, :], ys[:, None], 0.0), axis=-1)
    exact = engine.evaluate(engine.parse_scene(setup.description), pts, model="physical")[0]
    exact = exact.reshape(H, k, W, k).mean(axis=(1, 3))
    pen = report.penumbra_mask(truth.density[0], truth.valid[0])
    err = np.abs(truth.density[0] - exact)[truth.valid[0]]
    assert pen.sum() > 5
    # measured on 5.0: RMS 0.012, mean |error| in penumbrae 0.047 (hull facets, 64-spp noise)
    assert np.sqrt(np.mean(err ** 2)) < 0.03
    assert np.abs(truth.density[0] - exact)[pen].mean() < 0.08


def test_shadowless_truth_render_is_the_render_without_the_casters(addon, scene, tmp_path):
    """The truth's shadowless render lights the receivers exactly as if the casters were gone,
    also under a big sphere light (27 degrees half-angle). Regression: it used to switch off
    only the casters' shadow rays; Cycles' MIS then still lost the light that BSDF-sampled rays
    carry through the casters, and the truth's penumbrae came out about 2 % too light under big
    lights (measured on 5.0 on accuracy_big_light: penumbra bias of the bake +0.0043 -> 0.0000
    on a one-ball scene)."""
    compare = addon.operators.compare
    _hand_made_scene(scene, light_radius=2.1, light_at=(0.7, 0.0, 4.4))
    setup = compare.prepare_scene(scene)
    off = compare.render_frame(scene, setup, tmp_path, spp=16, seed=3, shadows=False)
    for name in setup.casters:
        scene.objects[name].hide_render = True
    gone = compare.render_frame(scene, setup, tmp_path, spp=16, seed=3, shadows=False)
    floor = ~compare.dilate(off.index == compare.CASTER_INDEX, 1)
    a, b = off.lights[0][..., :3][floor], gone.lights[0][..., :3][floor]
    assert floor.sum() > 1000 and b.min() > 0
    assert np.abs(a / b - 1.0).max() < 1e-4
