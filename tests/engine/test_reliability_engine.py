"""Hardening (issue 7), engine side (no bpy): invalid scene files give only SceneError naming the
file or field; evaluate gives finite densities in [0, 1] for any positions; the engine's command
line refuses a points file too large for memory and never leaves a half-written output under its
final name (a full disk: the file-size limit, in a child process).

Each test records what happened (the ``happened`` fixture) in pytest's --junitxml output, which
``tests/reliability_table.py`` turns into docs/reliability.md.
"""

import json
import os
import resource
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from softshadow_addon import evaluate, load_scene, parse_scene
from softshadow_addon.scene import SceneError

REPO = Path(__file__).resolve().parents[2]
HEADER = '{"format": "softshadow-scene", "version": 1, '
SCENE = {
    "format": "softshadow-scene", "version": 1,
    "lights": [{"name": "Key", "type": "sphere", "position": [0, 0, 10], "radius": 1.0},
               {"name": "Sun", "type": "sun", "direction": [0.3, 0, -1], "angle": 0.05}],
    "primitives": [{"type": "sphere", "center": [0, 0, 5], "radius": 1.0},
                   {"type": "segment", "p": [0, 0, 3], "q": [1, 0, 3], "radius_p": 0.3,
                    "radius_q": 0.1},
                   {"type": "triangle", "vertices": [[0, 0, 2], [1, 0, 2], [0, 1, 2]],
                    "radii": [0.1, 0.1, 0.1]}],
}


@pytest.fixture
def happened(request, record_testsuite_property):
    """happened(text): what this case did, kept in the --junitxml output (see the module)."""
    def record(text):
        record_testsuite_property(f"happened {request.node.nodeid}", text)
    return record


# (case id, file bytes, text the one-line message must hold besides the file name when given)
BAD_FILES = [
    ("empty", b"", "invalid JSON at line 1 column 1"),
    ("truncated", (HEADER + '"lights": [').encode(), "invalid JSON at line 1"),
    ("not_utf8", (HEADER + '"lights": [], "primitives": [], "x": "').encode() + b'\xff"}',
     "cannot read"),
    ("byte_order_mark", b"\xef\xbb\xbf" + (HEADER + '"lights": [], "primitives": []}').encode(),
     "BOM"),
    ("nested_100000_deep", b"[" * 100_000 + b"]" * 100_000, "invalid JSON"),
    ("integer_of_5000_digits", (HEADER + '"lights": [{"type": "sphere", "position": [0, 0, '
                                + "9" * 5000 + '], "radius": 1}], "primitives": []}').encode(),
     "invalid JSON"),
    ("number_1e999", (HEADER + '"lights": [{"type": "sphere", "position": [0, 0, 1e999], '
                      '"radius": 1}], "primitives": []}').encode(),
     "lights[0].position[2]: must be finite"),
    ("nan_literal", (HEADER + '"lights": [{"type": "sphere", "position": [0, 0, NaN], '
                     '"radius": 1}], "primitives": []}').encode(), "invalid JSON"),
    ("duplicate_key", (HEADER + '"lights": [], "primitives": [], "primitives": 5}').encode(),
     'invalid JSON: key "primitives" appears twice in one object'),
    ("radius_negative", json.dumps({**SCENE, "primitives": [
        {"type": "sphere", "center": [0, 0, 1], "radius": -1}]}).encode(),
     "primitives[0].radius: must be > 0, got -1"),
]


@pytest.mark.parametrize("case, data, needle", BAD_FILES, ids=[c[0] for c in BAD_FILES])
def test_invalid_scene_json_gives_only_scene_error(tmp_path, happened, case, data, needle):
    path = tmp_path / "scene.json"
    path.write_bytes(data)
    with pytest.raises(SceneError) as info:
        load_scene(path)
    message = str(info.value)
    assert needle in message and "\n" not in message, message
    happened(f"SceneError: {message.replace(str(tmp_path) + '/', '')}")


def test_a_folder_or_missing_file_as_the_scene(tmp_path, happened):
    messages = []
    for path in (tmp_path, tmp_path / "none.json"):
        with pytest.raises(SceneError, match="cannot read") as info:
            load_scene(path)
        messages.append(str(info.value).replace(str(tmp_path), "TMP"))
    happened("SceneError: " + "; ".join(messages))


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # numpy overflow near 1e300 (cleaned)
@pytest.mark.parametrize("model", ["paper", "exact_tangent", "smooth", "physical"])
def test_positions_with_nan_inf_or_huge_values_give_finite_densities(happened, model):
    scene = parse_scene(SCENE)
    pts = np.array([[np.nan, 0, 0], [0, np.inf, 0], [0, 0, -np.inf], [1e300, 0, 0],
                    [0, -1e300, 0], [0, 0, 5.0], [0.2, 0.1, 0.0], [0, 0, 1e-300]])
    for plan in (True, False):
        dens = evaluate(scene, pts, model=model, plan=plan)
        assert dens.shape == (2, len(pts)) and np.all(np.isfinite(dens))
        assert dens.min() >= 0.0 and dens.max() <= 1.0
        assert np.all(dens[:, :3] == 0.0)                  # non-finite rows: 0, not evaluated
    empty = evaluate(scene, np.zeros((0, 3)), model=model)
    assert empty.shape == (2, 0)
    happened(f"{model}: NaN/inf rows give 0, +-1e300 and 1e-300 finite in [0, 1], "
             "0 points give (2, 0)")


def _cli(args, *, file_size=None):
    """``python -m softshadow_addon ARGS`` in a child, with an optional file-size limit."""
    def limit():
        if file_size is not None:
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
            resource.setrlimit(resource.RLIMIT_FSIZE, (file_size, file_size))
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    return subprocess.run([sys.executable, "-m", "softshadow_addon", *args], cwd=REPO, env=env,
                          capture_output=True, text=True, timeout=300, preexec_fn=limit)


@pytest.fixture
def cli_files(tmp_path):
    scene = tmp_path / "s.json"
    scene.write_text(json.dumps(SCENE))
    points = tmp_path / "p.npy"
    np.save(points, np.random.default_rng(0).uniform(-3, 3, (20_000, 3)))
    return scene, points


def test_cli_points_file_too_large_for_memory_is_refused(cli_files, tmp_path, happened):
    scene, _ = cli_files
    huge = tmp_path / "huge.npy"
    with open(huge, "wb") as fh:  # a header that claims 3e11 float64 (2.2 TiB), then 240 bytes
        np.lib.format.write_array_header_1_0(
            fh, {"descr": "<f8", "fortran_order": False, "shape": (10**11, 3)})
        fh.write(bytes(240))
    out = tmp_path / "f.npy"
    res = _cli(["evaluate", "--scene", str(scene), "--points", str(huge), "--out", str(out)])
    assert res.returncode == 2, res.stderr
    (line,) = res.stderr.strip().splitlines()
    assert line.startswith(f"{huge}: ") and ("too large for memory" in line
                                             or "cannot read" in line), line
    assert not out.exists()
    happened(f"exit 2: {line.replace(str(tmp_path) + '/', '')}")


def test_cli_full_disk_leaves_no_half_written_output(cli_files, tmp_path, happened):
    scene, points = cli_files
    out = tmp_path / "f.npy"
    out.write_bytes(b"the previous result")
    argv = ["evaluate", "--scene", str(scene), "--points", str(points), "--out", str(out)]
    res = _cli(argv, file_size=4096)        # the result is 160 kB: the write fails part way
    assert res.returncode == 2, res.stderr
    (line,) = res.stderr.strip().splitlines()
    assert line.startswith(f"{out}: cannot write"), line
    assert out.read_bytes() == b"the previous result"         # the old file is untouched
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.npy", "p.npy", "s.json"]
    res = _cli(argv)                                           # room again: written whole
    assert res.returncode == 0, res.stderr
    assert np.load(out).shape == (2, 20_000)
    happened(f"exit 2: {line.replace(str(tmp_path) + '/', '')}; the earlier f.npy untouched, "
             "no temporary left; the next run wrote it whole")


def test_every_test_the_reliability_table_names_exists():
    """tests/reliability_table.py names tests by node id: each must be a test function of its
    file (a renamed test would silently drop out of docs/reliability.md)."""
    import ast
    import importlib.util

    spec = importlib.util.spec_from_file_location("reliability_table",
                                                  REPO / "tests" / "reliability_table.py")
    table = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(table)
    functions = {}
    missing = []
    for _section, case, _expected, tests in table.ROWS:
        assert tests, case
        for selector in tests:
            path, _, name = selector.partition("::")
            if path not in functions:
                tree = ast.parse((REPO / path).read_text(encoding="utf-8"))
                functions[path] = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
            if name.split("[")[0] not in functions[path]:
                missing.append(selector)
    assert not missing, missing
    assert table.matches("a.py::t[x", "a.py::t[x-1]") and table.matches("a.py::t", "a.py::t[2]")
    assert not table.matches("a.py::t", "a.py::t_other")
    assert table._node_id("tests.engine.test_scene", "test_x[1]") == \
        "tests/engine/test_scene.py::test_x[1]"
