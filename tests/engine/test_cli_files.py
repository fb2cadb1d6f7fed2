"""The engine CLI's files (issue 17, item 5): only regular files are written, never over an
input, every output is checked before computing, .npz and FIFOs are refused with one line,
a key given twice in a scene JSON is refused naming the file and the key."""

import json
import os
import resource
import signal
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import softshadow_addon.__main__ as cli
from softshadow_addon.__main__ import main

REPO = Path(__file__).resolve().parents[2]
SCENE = {
    "format": "softshadow-scene", "version": 1,
    "lights": [{"name": "Key", "type": "sphere", "position": [0, 0, 10], "radius": 1.0},
               {"name": "Sun", "type": "sun", "direction": [0.3, 0, -1], "angle": 0.05}],
    "primitives": [{"type": "sphere", "center": [0, 0, 5], "radius": 1.0},
                   {"type": "segment", "p": [0, 0, 3], "q": [1, 0, 3], "radius_p": 0.3,
                    "radius_q": 0.1}],
}


@pytest.fixture
def files(tmp_path):
    scene = tmp_path / "s.json"
    scene.write_text(json.dumps(SCENE))
    pts = np.random.default_rng(3).uniform(-3, 3, (40, 3))
    pts[:, 2] = 0.0
    points = tmp_path / "p.npy"
    np.save(points, pts)
    return scene, points, tmp_path / "f.npy"


def _refused(capsys, argv) -> str:
    assert main([str(a) for a in argv]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err, err
    return err


def _evaluate(scene, points, out, *extra):
    return ["evaluate", "--scene", scene, "--points", points, "--out", out, *extra]


@pytest.fixture
def no_compute(monkeypatch):
    """Make any evaluation fail the test: the refusal must come before computing."""

    def refuse(*_args, **_kwargs):
        raise AssertionError("evaluated before the outputs were checked")

    monkeypatch.setattr(cli, "evaluate_detailed", refuse)


def _leftovers(folder: Path) -> list:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith(".softshadow-tmp-"))


# ----------------------------------------------------------------- only regular files written

def test_out_fifo_is_refused_and_stays_a_fifo(files, capsys, no_compute):
    scene, points, _out = files
    fifo = scene.parent / "pipe.npy"
    os.mkfifo(fifo)
    err = _refused(capsys, _evaluate(scene, points, fifo))
    assert err == f"{fifo}: cannot write: is a FIFO; only regular files are written"
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)
    assert _leftovers(scene.parent) == []


@pytest.mark.skipif(os.geteuid() != 0, reason="making a device node needs root")
def test_out_device_is_refused_and_stays_a_device(files, capsys, no_compute):
    """As /dev/full as root: a character device node (made here, so the old code replacing it
    harms nothing) is never replaced by a regular file."""
    scene, points, _out = files
    node = scene.parent / "full"
    try:
        os.mknod(node, stat.S_IFCHR | 0o666, os.makedev(1, 7))
    except OSError as exc:
        pytest.skip(f"cannot make a device node here: {exc}")
    err = _refused(capsys, _evaluate(scene, points, node))
    assert err == f"{node}: cannot write: is a device; only regular files are written"
    assert stat.S_ISCHR(os.stat(node).st_mode)


def test_out_folder_is_refused(files, capsys, no_compute):
    scene, points, _out = files
    folder = scene.parent / "dir.npy"
    folder.mkdir()
    assert "is a folder" in _refused(capsys, _evaluate(scene, points, folder))


# ------------------------------------------------------------------------ never over an input

def _same_file_paths(points: Path) -> dict:
    """The points file named four ways: itself, another spelling, a symbolic and a hard link."""
    folder = points.parent
    (folder / "sub").mkdir()
    (folder / "link.npy").symlink_to(points)
    os.link(points, folder / "hard.npy")
    return {"same": points, "spelled": folder / "sub" / ".." / points.name,
            "symlink": folder / "link.npy", "hardlink": folder / "hard.npy"}


@pytest.mark.parametrize("case", ["same", "spelled", "symlink", "hardlink"])
def test_out_equal_to_points_is_refused(files, capsys, no_compute, case):
    scene, points, _out = files
    before = points.read_bytes()
    out = _same_file_paths(points)[case]
    err = _refused(capsys, _evaluate(scene, points, out))
    assert err == f"{out}: cannot write: is the same file as {points}"
    assert points.read_bytes() == before


def test_outputs_equal_to_the_scene_or_each_other_are_refused(files, capsys, no_compute):
    scene, points, out = files
    before = scene.read_bytes()
    assert _refused(capsys, _evaluate(scene, points, scene)).endswith(f"same file as {scene}")
    err = _refused(capsys, _evaluate(scene, points, out, "--stats", points))
    assert err == f"{points}: cannot write: is the same file as {points}"
    err = _refused(capsys, _evaluate(scene, points, out, "--stats", out))
    assert err == f"{out}: cannot write: given for two outputs"
    assert scene.read_bytes() == before and not out.exists()


# ------------------------------------------------------------- outputs checked before computing

def test_stats_folder_fails_before_out_is_written(files, capsys, no_compute):
    scene, points, out = files
    folder = scene.parent / "stats"
    folder.mkdir()
    err = _refused(capsys, _evaluate(scene, points, out, "--stats", folder))
    assert err == f"{folder}: cannot write: is a folder; only regular files are written"
    assert not out.exists() and _leftovers(scene.parent) == []


def test_missing_output_folders_fail_before_computing(files, capsys, no_compute):
    scene, points, out = files
    missing = scene.parent / "nope" / "f.npy"
    assert _refused(capsys, _evaluate(scene, points, missing)) == \
        f"{missing}: cannot write: no folder {missing.parent}"
    err = _refused(capsys, _evaluate(scene, points, out, "--stats", missing.with_suffix(".json")))
    assert "cannot write: no folder" in err and not out.exists()


def test_full_disk_fails_before_computing_and_leaves_nothing(files, capsys, no_compute):
    """The output's size is reserved first: a file-size limit (as a full disk) stops it."""
    scene, points, out = files
    np.save(points, np.zeros((5000, 3)))  # 2 x 5000 float32: 40 kB of output
    old_limit = resource.getrlimit(resource.RLIMIT_FSIZE)
    old_handler = signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (16 * 1024, old_limit[1]))
    try:
        err = _refused(capsys, _evaluate(scene, points, out))
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, old_limit)
        signal.signal(signal.SIGXFSZ, old_handler)
    assert err == f"{out}: cannot write: File too large"
    assert not out.exists() and _leftovers(scene.parent) == []


def test_unknown_model_fails_before_anything_is_written(files, capsys, no_compute):
    scene, points, out = files
    assert _refused(capsys, _evaluate(scene, points, out, "--model", "nope")).startswith(
        "--model: must be one of")
    assert not out.exists() and _leftovers(scene.parent) == []


def test_stats_and_out_are_written_together(files):
    scene, points, out = files
    stats = scene.parent / "stats.json"
    assert main([str(a) for a in _evaluate(scene, points, out, "--stats", stats)]) == 0
    assert np.load(out).shape == (2, 40) and json.loads(stats.read_text())["points"] == 40
    assert _leftovers(scene.parent) == []


# ------------------------------------------------------------------- inputs: .npz and FIFOs

def _run(*args, timeout=60):
    return subprocess.run([sys.executable, "-m", "softshadow_addon", *map(str, args)], cwd=REPO,
                          capture_output=True, text=True, timeout=timeout)


def test_npz_points_are_refused_with_one_line(files):
    scene, points, out = files
    npz = scene.parent / "p.npz"
    np.savez(npz, points=np.zeros((4, 3)))
    res = _run(*_evaluate(scene, npz, out))
    assert res.returncode == 2 and res.stderr.strip().splitlines() == [
        f"{npz}: is an .npz archive; give one .npy array of (N, 3) positions (numpy.save)"]
    assert not out.exists()


@pytest.mark.parametrize("which", ["points", "scene"])
def test_fifo_inputs_are_refused_at_once(files, which):
    """A FIFO nobody writes to would block the reader forever; it is refused instead."""
    scene, points, out = files
    fifo = scene.parent / f"{which}.fifo"
    os.mkfifo(fifo)
    argv = _evaluate(fifo if which == "scene" else scene, fifo if which == "points" else points,
                     out)
    try:
        res = _run(*argv, timeout=20)
    except subprocess.TimeoutExpired:
        pytest.fail(f"a FIFO as --{which} hangs")
    assert res.returncode == 2 and res.stderr.strip().splitlines() == [
        f"{fifo}: cannot read: is a FIFO; only regular files are read"]


# ----------------------------------------------------------------------------- duplicate keys

@pytest.mark.parametrize("text, key", [
    ('{"format": "softshadow-scene", "version": 1, "version": 1, "lights": [], '
     '"primitives": []}', "version"),
    ('{"format": "softshadow-scene", "version": 1, "lights": [], "primitives": '
     '[{"type": "sphere", "center": [0, 0, 0], "radius": 1, "radius": -1}]}', "radius"),
])
def test_duplicate_keys_are_refused_naming_file_and_key(tmp_path, capsys, text, key):
    scene = tmp_path / "dup.json"
    scene.write_text(text)
    err = _refused(capsys, ["validate", "--scene", scene])
    assert err == f'{scene}: invalid JSON: key "{key}" appears twice in one object'
