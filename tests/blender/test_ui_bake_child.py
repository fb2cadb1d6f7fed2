"""Issue 16 item 4 on real bpy: what the UI bake's child process bakes and reports
(``bake/child_bake.py``, ticked as the modal operator ticks it). It bakes the file as it is in
memory (unsaved edits included, relative paths still found from the copy), names the user's
file in bake.json so that ``--resume`` from that file keeps its frames, turns a failure of the
child into one error line naming the user's file (never the copy), and leaves nothing behind
when cancelled before it starts or closed while it runs; while one runs the bake button is
greyed out."""

import importlib.util
import os
import sys
import time
from pathlib import Path

import bpy
import pytest

_spec = importlib.util.spec_from_file_location(
    "scene_builders", Path(__file__).with_name("scene_builders.py"))
sb = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(sb)

BAKE_LIMIT_S = 600


def run_ticks(job):
    """Tick ``job`` to its end as the modal operator does (its errors propagate)."""
    start = time.monotonic()
    while time.monotonic() - start < BAKE_LIMIT_S:
        if job.tick() is None:
            return job.manifest
        time.sleep(0.02)
    job.close()
    raise AssertionError(f"the UI bake did not end in {BAKE_LIMIT_S} s")


def saved_scene(path: Path, width=32, height=24):
    scene = sb.one_light_scene(width, height)
    path.parent.mkdir(parents=True, exist_ok=True)
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    return scene


def test_a_failing_child_is_one_error_line_naming_the_users_file(child_bake, scene, tmp_path,
                                                                 happened):
    scene = saved_scene(tmp_path / "shot.blend")
    empty = bpy.data.objects.new("NotACamera", None)
    scene.collection.objects.link(empty)
    scene.camera = empty  # the UI's poll lets it through; the child's input check refuses it
    job = child_bake.ChildBake(scene, tmp_path / "out", frames=(1, 1), render_samples=1)
    with pytest.raises(child_bake.ChildBakeError) as caught:
        run_ticks(job)
    message = str(caught.value)
    happened(f"exit {job.child.returncode}: {message.replace(str(tmp_path) + '/', '')}")
    assert job.child.returncode == 2
    assert "error:" in message and "'NotACamera'" in message and "not a camera" in message
    assert str((tmp_path / "shot.blend").resolve()) in message
    assert str(job.copy) not in message and "\n" not in message
    assert not job.work.exists() and not (tmp_path / "out" / "bake.json").exists()


def test_resume_from_the_users_file_keeps_the_frames_of_a_ui_bake(bake, child_bake, scene,
                                                                 tmp_path):
    path = tmp_path / "shot.blend"
    scene = saved_scene(path)
    out = tmp_path / "out"
    ui = run_ticks(child_bake.ChildBake(scene, out, frames=(1, 2), render_samples=2))
    assert [f["status"] for f in ui["frames"]] == ["done", "done"]
    assert ui["source"] == bake.source_of(scene) and ui["blend_file"] == "shot.blend"
    stamps = {p.name: p.stat().st_mtime_ns for p in out.glob("composite_*.exr")}
    resumed = bake.bake_scene(scene, out, frames=(1, 2), render_samples=2, resume=True)
    assert resumed["frames"] == ui["frames"]  # kept as they were, not baked again
    assert {p.name: p.stat().st_mtime_ns for p in out.glob("composite_*.exr")} == stamps


def test_the_ui_bake_bakes_unsaved_edits_and_finds_relative_paths(child_bake, scene, tmp_path):
    path = tmp_path / "project" / "shot.blend"
    scene = saved_scene(path)
    # relative to the user's file; the copy lives elsewhere
    image = sb.add_image_world(scene, path.parent / "env.png", "//env.png")
    sb.add_sphere_primitive(scene, "Unsaved", (1.0, 0.5, 1.0), 0.3)  # after the save
    job = child_bake.ChildBake(scene, tmp_path / "out", frames=(1, 1), render_samples=1)
    manifest = run_ticks(job)
    assert manifest["frames"][0]["stats"]["primitives"] == 2
    assert manifest["dropped"] == []  # the world's image was found from the copy
    assert image.filepath == "//env.png" and bpy.data.filepath == str(path)


def test_esc_before_the_child_starts_and_close_while_it_runs_leave_nothing(
        bake, child_bake, scene, tmp_path):
    scene = saved_scene(tmp_path / "shot.blend")
    early = child_bake.ChildBake(scene, tmp_path / "out", frames=(1, 1), render_samples=1)
    early.cancel()
    with pytest.raises(bake.BakeCancelled):
        early.tick()
    assert early.child is None and not early.work.exists()
    job = child_bake.ChildBake(scene, tmp_path / "out", frames=(1, 1), render_samples=1)
    assert bpy.ops.softshadow.bake.poll()
    while job.phase != "run":
        job.tick()
    assert child_bake.running() and not bpy.ops.softshadow.bake.poll()  # one at a time
    job.close()  # the operator gone (a file loaded, Blender closing): killed at once
    assert job.child.returncode is not None and not job.work.exists()
    assert not child_bake.running() and bpy.ops.softshadow.bake.poll()
    with pytest.raises(ProcessLookupError):
        os.kill(job.child.pid, 0)


def test_the_child_runs_the_add_on_of_this_folder_with_this_python(addon):
    child = addon.operators.bake.child
    argv = child.command(["bake", "x.blend", "-o", "out"])
    assert bpy.app.binary_path == ""  # the bpy module: its python, not a Blender binary
    assert argv[:3] == [sys.executable, "-P", str(child.BOOT)]
    assert Path(argv[3]) == Path(addon.__file__).resolve().parent
    assert argv[4:] == ["bake", "x.blend", "-o", "out"]


def test_the_source_flag_is_hidden_and_checked(addon, capsys):
    cli = addon.operators.cli
    assert cli.main(["bake", "--help"]) == 0
    assert "--source" not in capsys.readouterr().out
    assert cli.main(["bake", "x.blend", "-o", "out", "--source", '{"scene": 1}']) == 2
    assert "--source" in capsys.readouterr().err
