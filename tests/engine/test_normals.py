"""Receiver normals: the plumbing of ``normals=`` and ``--normals`` (evaluate, planner, CLI)."""

import json

import numpy as np
import pytest

from softshadow_addon import evaluate, evaluate_detailed, parse_scene
from softshadow_addon.__main__ import main
from softshadow_addon.models import MODELS
from tests.engine.scenes_random import floor_image, random_normals

SCENE = {"format": "softshadow-scene", "version": 2,
         "lights": [{"name": "Key", "type": "sphere", "position": [1, 0, 6], "radius": 1.5},
                    {"name": "Sun", "type": "sun", "direction": [0.4, 0, -1], "angle": 0.3}],
         "primitives": [{"type": "sphere", "center": [0, 0, 1.5], "radius": 0.8},
                        {"type": "segment", "p": [-2, 1, 1], "q": [2, 1.5, 1.2],
                         "radius_p": 0.2, "radius_q": 0.3}]}
UP = np.array([0.0, 0.0, 1.0])
PAPER_FAMILY = ("paper", "exact_tangent", "smooth")


def _floor():
    return floor_image(12, 16, half=4.0, nan_rows=0)


def test_which_models_take_normals_and_what_they_compute():
    assert sorted(n for n, m in MODELS.items() if m.takes_normals) == ["physical", "reference"]
    for name in PAPER_FAMILY:
        assert not MODELS[name].takes_normals
        assert "normals ignored" in MODELS[name].quantity(True)
    for name in ("physical", "reference"):
        assert MODELS[name].quantity(True) == "irradiance fraction"
        assert MODELS[name].quantity(False) == "solid-angle fraction"


@pytest.mark.parametrize("model", PAPER_FAMILY)
def test_paper_family_ignores_normals(model):
    scene, pts = parse_scene(SCENE), _floor()
    a = evaluate(scene, pts, model=model)
    b = evaluate(scene, pts, model=model, normals=random_normals(pts.shape))
    np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("model", ["physical", "reference"])
def test_unusable_normals_give_the_solid_angle_fraction(model):
    scene, pts = parse_scene(SCENE), _floor()
    plain = evaluate(scene, pts, model=model, samples=16)
    for bad in ([0.0, 0.0, 0.0], [np.nan, 0.0, 1.0], [0.0, -np.inf, 0.0]):
        normals = np.broadcast_to(bad, pts.shape)
        np.testing.assert_array_equal(evaluate(scene, pts, model=model, samples=16,
                                               normals=normals), plain)


@pytest.mark.parametrize("model", ["physical", "reference"])
def test_normals_are_scaled_to_unit_length(model):
    scene, pts = parse_scene(SCENE), _floor()
    normals = random_normals(pts.shape, 3)
    normals[~np.isfinite(normals)] = 0.0
    a = evaluate(scene, pts, model=model, samples=16, normals=normals)
    b = evaluate(scene, pts, model=model, samples=16, normals=normals * 1e-3)
    np.testing.assert_allclose(a, b, atol=1e-12)


def test_reference_weighs_by_the_cosine():
    """A receiver whose horizon cuts the light: the cosine-weighted fraction differs from the
    solid-angle one, and a receiver facing away from the whole light gets 0."""
    scene, pts = parse_scene(SCENE), _floor()
    tilted = np.broadcast_to([0.9, 0.0, 0.45], pts.shape)
    a = evaluate(scene, pts, model="reference", samples=64)
    b = evaluate(scene, pts, model="reference", samples=64, normals=tilted)
    assert np.abs(a - b).max() > 0.05
    down = np.broadcast_to(-UP, pts.shape)
    np.testing.assert_array_equal(evaluate(scene, pts, model="reference", samples=16,
                                           normals=down), 0.0)


def test_normals_of_another_shape_are_refused():
    scene, pts = parse_scene(SCENE), _floor()
    with pytest.raises(ValueError, match=r"normals: must be a real array of the points' shape"):
        evaluate(scene, pts, normals=np.zeros((12 * 16, 3)))
    with pytest.raises(ValueError, match="normals"):
        evaluate(scene, pts, normals=np.zeros(pts.shape, dtype=complex))


def test_image_and_point_list_give_the_same_densities():
    scene, pts = parse_scene(SCENE), _floor()
    normals = random_normals(pts.shape, 5)
    img = evaluate_detailed(scene, pts, normals=normals).densities
    flat = evaluate_detailed(scene, pts.reshape(-1, 3), normals=normals.reshape(-1, 3)).densities
    np.testing.assert_allclose(img.reshape(2, -1), flat, atol=1e-12)


@pytest.fixture
def files(tmp_path):
    scene = tmp_path / "s.json"
    scene.write_text(json.dumps(SCENE))
    pts = _floor().astype(np.float32)
    points = tmp_path / "p.npy"
    np.save(points, pts)
    normals = tmp_path / "n.npy"
    np.save(normals, random_normals(pts.shape, 2).astype(np.float32))
    return scene, points, normals, tmp_path / "f.npy"


@pytest.mark.parametrize("model", ["physical", "reference"])
def test_cli_normals_match_the_python_call(files, model, monkeypatch):
    scene, points, normals, out = files
    from softshadow_addon import points_io
    monkeypatch.setattr(points_io, "POINTS_CHUNK", 50)    # several chunks of points and normals
    assert main(["evaluate", "--scene", str(scene), "--points", str(points), "--normals",
                 str(normals), "--out", str(out), "--model", model, "--samples", "16"]) == 0
    want = evaluate(parse_scene(SCENE), np.load(points).reshape(-1, 3), model=model, samples=16,
                    normals=np.load(normals).reshape(-1, 3)).astype(np.float32)
    np.testing.assert_allclose(np.load(out), want, atol=1e-6)


def test_cli_normals_of_another_shape_name_the_file(files, capsys):
    scene, points, normals, out = files
    np.save(normals, np.zeros((5, 3), dtype=np.float32))
    assert main(["evaluate", "--scene", str(scene), "--points", str(points), "--normals",
                 str(normals), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (f"{normals}: must hold one normal per point, the points' shape (12, 16, 3), "
                   "got (5, 3)")
    assert not out.exists()


def test_cli_normals_may_not_be_the_output(files, capsys):
    scene, points, normals, out = files
    assert main(["evaluate", "--scene", str(scene), "--points", str(points), "--normals",
                 str(normals), "--out", str(normals)]) == 2
    assert "cannot write: is the same file as" in capsys.readouterr().err
