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


def test_accuracy_plot_draws_with_and_without_matplotlib(tmp_path, monkeypatch):
    rows = [
        {"method": "cycles", "setting": "spp=1", "spp": 1, "seconds": 0.5, "shadow_rmse": 0.2},
        {"method": "cycles", "setting": "spp=8", "spp": 8, "seconds": 2.0, "shadow_rmse": 0.05},
        {"method": "bake", "setting": "paper aa=1", "model": "paper", "aa": 1,
         "seconds": 0.8, "shadow_rmse": 0.0},
    ]
    import builtins

    real_import = builtins.__import__

    def no_matplotlib(name, *args, **kwargs):
        if name.startswith("matplotlib"):
            raise ImportError("No module named 'matplotlib'")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_matplotlib)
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
