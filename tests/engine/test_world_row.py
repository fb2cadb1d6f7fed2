"""The world as a row of the engine's output (issue 15): ``evaluate(..., world=True)`` and the
command line's ``--world`` append the world's density after the lights' rows."""

import json

import numpy as np
import pytest

from softshadow_addon import evaluate, evaluate_detailed, parse_scene, points_io
from softshadow_addon.__main__ import main
from softshadow_addon.world_eval import evaluate_world

WORLD = {"version": 1, "type": "uniform", "color": [0.8, 0.9, 1.0]}
SCENE = {"format": "softshadow-scene", "version": 2,
         "lights": [{"name": "Key", "type": "sphere", "position": [0, 0, 10], "radius": 1.0},
                    {"name": "Sun", "type": "sun", "direction": [0.3, 0, -1], "angle": 0.05}],
         "primitives": [{"type": "sphere", "center": [0, 0, 1.5], "radius": 0.6},
                        {"type": "segment", "p": [0.5, 0, 1], "q": [1, 0.5, 1],
                         "radius_p": 0.3, "radius_q": 0.1}],
         "world": WORLD}


def receivers():
    x = np.random.default_rng(2).uniform(-3, 3, (60, 3))
    x[:, 2] = 0.0
    n = np.tile([0.0, 0.0, 1.0], (60, 1))
    n[::4] = [0.5, 0.0, 0.8]
    return x, n


def test_the_world_row_follows_the_lights():
    x, n = receivers()
    scene = parse_scene(SCENE)
    lights = evaluate(scene, x, normals=n)
    result = evaluate_detailed(scene, x, normals=n, world=True)
    assert result.densities.shape == (3, 60)
    assert np.array_equal(result.densities[:2], lights)
    assert np.array_equal(result.densities[2], evaluate_world(scene, x, n).density)
    assert result.densities[2].max() > 0
    assert result.stats["world_row"] == 2 and result.stats["world"]["world"] == "uniform"
    assert "world_row" not in evaluate_detailed(scene, x, normals=n).stats
    image = evaluate(scene, x.reshape(6, 10, 3), normals=n.reshape(6, 10, 3), world=True)
    assert image.shape == (3, 6, 10)


def test_no_row_without_a_world_or_normals():
    x, n = receivers()
    bare = parse_scene({k: v for k, v in SCENE.items() if k != "world"})
    for scene, normals in ((bare, n), (parse_scene(SCENE), None)):
        result = evaluate_detailed(scene, x, normals=normals, world=True)
        assert result.densities.shape == (2, 60) and result.stats["world_row"] is None
    off = parse_scene({**SCENE, "world": {**WORLD, "enabled": False}})
    result = evaluate_detailed(off, x, normals=n, world=True)
    assert result.densities.shape == (3, 60) and np.all(result.densities[2] == 0.0)
    assert result.stats["world"]["skipped"] == "disabled"


@pytest.fixture
def files(tmp_path):
    x, n = receivers()
    paths = {name: tmp_path / name for name in ("s.json", "p.npy", "n.npy", "f.npy", "r.json")}
    paths["s.json"].write_text(json.dumps(SCENE))
    np.save(paths["p.npy"], x)
    np.save(paths["n.npy"], n)
    return paths


def test_cli_world_writes_the_last_row(files, monkeypatch):
    args = ["evaluate", "--scene", str(files["s.json"]), "--points", str(files["p.npy"]),
            "--normals", str(files["n.npy"]), "--out", str(files["f.npy"]),
            "--stats", str(files["r.json"])]
    monkeypatch.setattr(points_io, "POINTS_CHUNK", 25)       # three chunks, stats merged
    assert main(args + ["--world"]) == 0
    rows = np.load(files["f.npy"])
    x, n = receivers()
    assert rows.shape == (3, 60) and rows.dtype == np.float32
    want = evaluate_world(parse_scene(SCENE), x, n).density
    np.testing.assert_allclose(rows[2], want, atol=1e-7)
    stats = json.loads(files["r.json"].read_text())
    assert stats["world_row"] == 2 and stats["world"]["points"] == 60
    assert main(args) == 0
    assert np.load(files["f.npy"]).shape == (2, 60)


def test_cli_world_needs_normals(files, capsys):
    code = main(["evaluate", "--scene", str(files["s.json"]), "--points", str(files["p.npy"]),
                 "--out", str(files["f.npy"]), "--world"])
    assert code == 2
    assert "--world: needs --normals" in capsys.readouterr().err
    assert not files["f.npy"].exists()
