"""Size limits of the engine (issue 17, item 6): points are read and evaluated in chunks (the
output is the same as one call), the primitive and light counts have a stated budget refused
at once, and primitives are validated column-wise with the item reader's values and messages."""

import copy
import json

import numpy as np
import pytest

import softshadow_addon.__main__ as cli
from softshadow_addon import points_io
from softshadow_addon.__main__ import main
from softshadow_addon.evaluate import evaluate_detailed
from softshadow_addon.models import MODELS
from softshadow_addon.primitive_columns import read_primitives
from softshadow_addon.scene import (
    MAX_LIGHTS,
    MAX_PRIMITIVES,
    SceneError,
    _primitive,
    parse_scene,
)

from .scenes_random import random_scene, scattered_points


def _write(tmp_path, scene: dict, pts: np.ndarray):
    (tmp_path / "s.json").write_text(json.dumps(scene))
    np.save(tmp_path / "p.npy", pts)
    return tmp_path / "s.json", tmp_path / "p.npy"


# ------------------------------------------------------------------------------ chunked points

@pytest.mark.parametrize("model, plan", [("physical", True), ("physical", False),
                                         (sorted(MODELS)[0], True), ("reference", True)])
def test_chunked_evaluation_equals_one_call(tmp_path, monkeypatch, model, plan):
    if model not in MODELS:
        pytest.skip(f"no model {model}")
    scene = random_scene(11, max_prims=5)
    pts = scattered_points(203, seed=4)
    pts[[5, 77, 150]] = [np.nan, 0.0, 0.0]
    scene_path, points_path = _write(tmp_path, scene, pts)
    whole = evaluate_detailed(parse_scene(scene), pts, model=model, samples=8, plan=plan)
    monkeypatch.setattr(points_io, "POINTS_CHUNK", 50)
    out, stats = tmp_path / "f.npy", tmp_path / "stats.json"
    argv = ["evaluate", "--scene", str(scene_path), "--points", str(points_path), "--out",
            str(out), "--model", model, "--samples", "8", "--stats", str(stats)]
    assert main(argv + ([] if plan else ["--no-plan"])) == 0
    got = np.load(out)
    assert got.dtype == np.float32 and got.shape == whole.densities.shape
    assert np.array_equal(got, whole.densities.astype(np.float32))
    report = json.loads(stats.read_text())
    assert report["chunks"] == 5 and report["points"] == 203
    assert report["non_finite_points"] == whole.non_finite
    for key in ("evaluations_naive", "lights", "primitives", "model", "planned", "hard_lights"):
        assert report[key] == whole.stats[key], key
    lights = [r["light"] for r in whole.stats["per_light"]]
    assert [r["light"] for r in report["per_light"]] == lights


def test_points_are_mapped_and_evaluated_a_chunk_at_a_time(tmp_path, monkeypatch):
    """Memory follows the chunk: the input is opened as a memory map (its header only) and no
    call sees more than a chunk."""
    scene_path, points_path = _write(tmp_path, random_scene(3), scattered_points(120, seed=1))
    seen = []

    def spy(scene, points, **kwargs):
        seen.append(len(points))
        return evaluate_detailed(scene, points, **kwargs)

    monkeypatch.setattr(cli, "evaluate_detailed", spy)
    monkeypatch.setattr(points_io, "POINTS_CHUNK", 32)
    assert isinstance(points_io.open_points(points_path).array, np.memmap)
    assert main(["evaluate", "--scene", str(scene_path), "--points", str(points_path),
                 "--out", str(tmp_path / "f.npy")]) == 0
    assert seen == [32, 32, 32, 24]


def test_empty_points_and_no_lights(tmp_path):
    scene = dict(random_scene(5), lights=[])
    scene_path, points_path = _write(tmp_path, scene, np.zeros((0, 3)))
    assert main(["evaluate", "--scene", str(scene_path), "--points", str(points_path),
                 "--out", str(tmp_path / "f.npy")]) == 0
    assert np.load(tmp_path / "f.npy").shape == (0, 0)


def test_output_header_is_numpys(tmp_path):
    """The rows file is byte for byte what numpy.save writes for the same array."""
    rows = np.random.default_rng(0).random((3, 1000)).astype(np.float32)
    with points_io.RowsFile(tmp_path / "a.npy", 3, 1000) as out:
        out.write(0, rows[:, :400])
        out.write(400, rows[:, 400:])
        out.commit()
    np.save(tmp_path / "b.npy", rows)
    assert (tmp_path / "a.npy").read_bytes() == (tmp_path / "b.npy").read_bytes()


# ---------------------------------------------------------------------------------- the budget

@pytest.mark.parametrize("key, limit", [("primitives", MAX_PRIMITIVES), ("lights", MAX_LIGHTS)])
def test_counts_over_the_budget_are_refused_at_once(tmp_path, capsys, key, limit):
    scene = {"format": "softshadow-scene", "version": 1, "lights": [], "primitives": []}
    scene[key] = [{}] * (limit + 1)  # refused before any item is read
    (tmp_path / "big.json").write_text(json.dumps(scene))
    assert main(["validate", "--scene", str(tmp_path / "big.json")]) == 2
    assert capsys.readouterr().err.strip() == (
        f"{key}: has {limit + 1} items, more than the limit of {limit} (docs/scene_format.md)")


def test_the_budget_itself_validates(tmp_path, capsys):
    prims = [{"type": "sphere", "center": [i % 300, i // 300, 2.0], "radius": 0.25}
             for i in range(MAX_PRIMITIVES)]
    scene = {"format": "softshadow-scene", "version": 1, "lights": [], "primitives": prims}
    (tmp_path / "big.json").write_text(json.dumps(scene))
    assert main(["validate", "--scene", str(tmp_path / "big.json")]) == 0
    assert f"{MAX_PRIMITIVES} primitives" in capsys.readouterr().out


# --------------------------------------------------------------------- column-wise validation

def _item_reader(prims, groups):
    return tuple(_primitive(item, f"primitives[{i}]", groups) for i, item in enumerate(prims))


def _same(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        assert (x.type, x.group, x.name) == (y.type, y.group, y.name)
        for field in ("points", "radii", "falloff_radii"):
            u, v = getattr(x, field), getattr(y, field)
            assert u.dtype == v.dtype == np.float64 and u.shape == v.shape
            assert np.array_equal(u, v), field


@pytest.mark.parametrize("seed", range(30))
def test_columns_give_the_item_readers_values(seed):
    scene = random_scene(seed, max_prims=12)
    rng = np.random.default_rng(seed)
    for i, prim in enumerate(scene["primitives"]):  # the optional fields, in all their forms
        k = {"sphere": 1, "segment": 2, "triangle": 3}[prim["type"]]
        choice = rng.integers(4)
        if choice == 1:
            prim["falloff_radius"] = 5
        elif choice == 2:
            prim["falloff_radius"] = [4.0 + j for j in range(k)]
        if rng.random() < 0.5:
            prim["name"] = f"P{i}"
    groups = parse_scene(scene).groups
    fast = read_primitives(scene["primitives"], groups)
    assert fast is not None
    _same(fast, _item_reader(scene["primitives"], groups))


_BAD_VALUES = [True, None, "1", float("nan"), float("inf"), 1e13, -1.0, 0.0, [1.0], {}]


def _mutations(prim: dict):
    """Every field of ``prim`` (and each number inside) replaced by each bad value, plus bad
    optional fields: (description, mutated copy)."""
    def paths(value, path):
        if isinstance(value, list):
            yield path
            for i, item in enumerate(value):
                yield from paths(item, (*path, i))
        else:
            yield path

    for key in prim:
        for path in paths(prim[key], (key,)):
            for bad in _BAD_VALUES:
                copy_ = copy.deepcopy(prim)
                target = copy_
                for step in path[:-1]:
                    target = target[step]
                target[path[-1]] = bad
                yield f"{path}={bad!r}", copy_
        copy_ = copy.deepcopy(prim)
        del copy_[key]
        yield f"no {key}", copy_
    for extra in ({"group": "nope"}, {"group": None}, {"name": 3}, {"name": None},
                  {"falloff_radius": 0.01}, {"falloff_radius": [9.0] * 4},
                  {"falloff_radius": "2"}, {"falloff_radius": None}, {"falloff_radius": True},
                  {"falloff_radius": [[9.0]] * len(prim.get("radii", [0]))}):
        yield repr(extra), {**prim, **extra}


@pytest.mark.parametrize("kind, falloff", [(kind, falloff) for kind in ("sphere", "segment",
                                                                         "triangle")
                                            for falloff in ("none", "number", "list")])
def test_columns_never_accept_what_the_item_reader_refuses(kind, falloff):
    base = next(p for seed in range(50) for p in random_scene(seed)["primitives"]
                if p["type"] == kind)
    k = {"sphere": 1, "segment": 2, "triangle": 3}[kind]
    base.update({"none": {}, "number": {"falloff_radius": 3.0},
                 "list": {"falloff_radius": [3.0] * k}}[falloff])
    good = {"type": "sphere", "center": [0, 0, 1], "radius": 0.5}
    for what, bad in _mutations(base):
        try:
            expected = _item_reader([good, bad], {})
        except SceneError:
            expected = None
        got = read_primitives([good, bad], {})
        if expected is None:
            assert got is None, what
        elif got is not None:
            _same(got, expected)


@pytest.mark.parametrize("layout", ["float32", "fortran", "image", "big_endian", "int32"])
def test_every_layout_of_the_points_file_reads_the_same(tmp_path, monkeypatch, layout):
    pts = scattered_points(120, seed=2)
    pts = pts[np.isfinite(pts).all(axis=1)][:96]
    arrays = {"float32": pts.astype(np.float32), "fortran": np.asfortranarray(pts),
              "image": pts.reshape(8, 12, 3), "big_endian": pts.astype(">f8"),
              "int32": np.round(pts).astype(np.int32)}
    arr = arrays[layout]
    scene_path, points_path = _write(tmp_path, random_scene(8), arr)
    monkeypatch.setattr(points_io, "POINTS_CHUNK", 25)
    assert main(["evaluate", "--scene", str(scene_path), "--points", str(points_path),
                 "--out", str(tmp_path / "f.npy")]) == 0
    whole = evaluate_detailed(parse_scene(random_scene(8)), np.load(points_path).reshape(-1, 3))
    assert np.array_equal(np.load(tmp_path / "f.npy"), whole.densities.astype(np.float32))


def test_a_truncated_points_file_is_refused(tmp_path, capsys):
    scene_path, points_path = _write(tmp_path, random_scene(1), np.zeros((1000, 3)))
    points_path.write_bytes(points_path.read_bytes()[:4000])
    assert main(["evaluate", "--scene", str(scene_path), "--points", str(points_path),
                 "--out", str(tmp_path / "f.npy")]) == 2
    assert capsys.readouterr().err.startswith(f"{points_path}: cannot read a .npy array")
    assert not (tmp_path / "f.npy").exists()
