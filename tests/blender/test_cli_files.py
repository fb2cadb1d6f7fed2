"""export-scene's output file on real bpy (issue 17, item 5): the umask's permissions, also over
an existing file with others, and never written over the .blend it reads."""

import json
import os
import stat

import bpy
import pytest


@pytest.fixture
def cli(addon, scene):
    return addon.operators.cli


@pytest.fixture
def blend(make_samples, tmp_path, addon):
    make_samples.build("spheres")
    path = tmp_path / "scene.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path), copy=True)
    return path


def _error_line(capsys):
    ours = [line for line in capsys.readouterr().err.strip().splitlines()
            if line.startswith("softshadow")]
    assert len(ours) == 1, ours
    return ours[0]


@pytest.mark.parametrize("umask, existing", [(0o022, None), (0o022, 0o600), (0o027, 0o644),
                                             (0o002, 0o600)])
def test_export_scene_keeps_the_umasks_permissions(cli, blend, tmp_path, umask, existing):
    out = tmp_path / "scene.json"
    if existing is not None:
        out.write_text("old")
        out.chmod(existing)
    old = os.umask(umask)
    try:
        assert cli.main(["export-scene", str(blend), "-o", str(out)]) == 0
    finally:
        os.umask(old)
    assert stat.S_IMODE(out.stat().st_mode) == 0o666 & ~umask
    assert json.loads(out.read_text())["format"] == "softshadow-scene"


@pytest.mark.parametrize("how", ["same", "symlink", "hardlink"])
def test_export_scene_never_writes_over_the_blend(cli, blend, tmp_path, capsys, how):
    before = blend.read_bytes()
    out = {"same": blend, "symlink": tmp_path / "link.json", "hardlink": tmp_path / "hard.json"}
    if how == "symlink":
        out[how].symlink_to(blend)
    elif how == "hardlink":
        os.link(blend, out[how])
    assert cli.main(["export-scene", str(blend), "-o", str(out[how])]) == 2
    assert "is the .blend being read" in _error_line(capsys)
    assert blend.read_bytes() == before


def test_export_scene_refuses_a_fifo_output(cli, blend, tmp_path, capsys):
    fifo = tmp_path / "pipe.json"
    os.mkfifo(fifo)
    assert cli.main(["export-scene", str(blend), "-o", str(fifo)]) == 2
    assert "is not a regular file" in _error_line(capsys)
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)
