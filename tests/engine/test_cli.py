"""The command line: exit codes, output dtype and shape, one-line errors."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from softshadow_addon.__main__ import main
from softshadow_addon.bench import floor_points, visible_scene
from softshadow_addon.models import MODELS
from softshadow_addon.scene import parse_scene

REPO = Path(__file__).resolve().parents[2]
SCENE = {
    "format": "softshadow-scene", "version": 1,
    "lights": [{"name": "Key", "type": "sphere", "position": [0, 0, 10], "radius": 1.0},
               {"name": "Sun", "type": "sun", "direction": [0.3, 0, -1], "angle": 0.05}],
    "primitives": [{"type": "sphere", "center": [0, 0, 5], "radius": 1.0, "group": "blob"},
                   {"type": "segment", "p": [0, 0, 3], "q": [1, 0, 3], "radius_p": 0.3,
                    "radius_q": 0.1},
                   {"type": "triangle", "vertices": [[0, 0, 2], [1, 0, 2], [0, 1, 2]],
                    "radii": [0.1, 0.1, 0.1]}],
    "groups": {"blob": {"blend": "sum"}},
}
MODEL = "physical" if "physical" in MODELS else sorted(MODELS)[0]


@pytest.fixture
def files(tmp_path):
    scene = tmp_path / "s.json"
    scene.write_text(json.dumps(SCENE))
    pts = np.random.default_rng(1).uniform(-3, 3, (50, 3)).astype(np.float32)
    pts[:, 2] = 0.0
    pts[7] = [np.nan, 0, 0]
    pts[9] = [0, np.inf, 0]
    points = tmp_path / "p.npy"
    np.save(points, pts)
    return scene, points, tmp_path / "f.npy"


def _run(*args):
    return subprocess.run([sys.executable, "-m", "softshadow_addon", *args], cwd=REPO,
                          capture_output=True, text=True, timeout=300)


def test_evaluate_writes_float32_rows_per_light(files):
    scene, points, out = files
    res = _run("evaluate", "--scene", str(scene), "--points", str(points), "--out", str(out),
               "--model", MODEL)
    assert res.returncode == 0, res.stderr
    arr = np.load(out)
    assert arr.dtype == np.float32 and arr.shape == (2, 50)
    assert np.isfinite(arr).all() and arr.min() >= 0 and arr.max() <= 1
    assert arr[:, 7].tolist() == [0, 0] and arr[:, 9].tolist() == [0, 0]
    assert "non-finite points: 2" in res.stderr


def test_evaluate_default_model_and_stats(files, capsys):
    scene, points, out = files
    stats = out.with_suffix(".json")
    assert main(["evaluate", "--scene", str(scene), "--points", str(points), "--out", str(out),
                 "--stats", str(stats)]) == 0
    report = json.loads(stats.read_text())
    assert report["points"] == 50 and report["non_finite_points"] == 2
    assert "non-finite points: 2" in capsys.readouterr().err


def _one_line_error(capsys, argv):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err
    return err


def test_invalid_scene_exits_2_with_path(files, capsys):
    scene, points, out = files
    bad = dict(SCENE, primitives=[*SCENE["primitives"], {"type": "sphere", "center": [0, 0, 1],
                                                         "radius": -1}])
    scene.write_text(json.dumps(bad))
    err = _one_line_error(capsys, ["evaluate", "--scene", str(scene), "--points", str(points),
                                   "--out", str(out)])
    assert err == "primitives[3].radius: must be > 0, got -1"
    assert not out.exists()


def test_malformed_json_exits_2(files, capsys):
    scene, points, out = files
    scene.write_text("{\n  \"format\": ")
    err = _one_line_error(capsys, ["validate", "--scene", str(scene)])
    assert err.startswith(f"{scene}: invalid JSON at line 2 column")


def test_bad_points_file_exits_2(files, capsys):
    scene, points, out = files
    np.save(points, np.zeros((4, 2)))
    err = _one_line_error(capsys, ["evaluate", "--scene", str(scene), "--points", str(points),
                                   "--out", str(out)])
    assert err.startswith(f"{points}: must hold an (N, 3) float array")
    points.write_text("not numpy")
    err = _one_line_error(capsys, ["evaluate", "--scene", str(scene), "--points", str(points),
                                   "--out", str(out)])
    assert err.startswith(f"{points}: cannot read")


def test_unknown_model_and_bad_samples_exit_2(files, capsys):
    scene, points, out = files
    base = ["evaluate", "--scene", str(scene), "--points", str(points), "--out", str(out)]
    assert _one_line_error(capsys, [*base, "--model", "nope"]).startswith("--model: must be one")
    assert _one_line_error(capsys, [*base, "--samples", "0"]) == "--samples: must be >= 1, got 0"


def test_usage_error_exits_2():
    res = _run("evaluate", "--scene")
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1


def test_validate_ok(files):
    scene, _points, _out = files
    res = _run("validate", "--scene", str(scene))
    assert res.returncode == 0
    assert "2 lights, 3 primitives, 1 groups" in res.stdout


def test_bench_workloads_are_valid():
    pts = floor_points(64, 36)
    assert pts.shape == (36, 64, 3) and np.isfinite(pts).all()
    np.testing.assert_allclose(pts[..., 2], 0.0, atol=1e-9)
    for kind in ("sphere", "segment", "triangle"):
        assert len(parse_scene(visible_scene(kind, 10, hidden=5)).primitives) == 15
