"""Issue 17, items 1-3, on real bpy: a bake folder belongs to one source (``--resume`` refuses
another .blend, scene or version of the file unless ``--force``); missing libraries, missing
linked data, missing world images and blocked Python drivers are named (exit 2 in batch,
``--allow-missing`` goes on and bake.json lists them under ``dropped``, a WARNING report in the
UI).

The broken files are made here: a library .blend linked into a main .blend and then deleted; a
driver with a Python expression Blender blocks when scripts do not auto-run. Renders are tiny
(16x12 or 32x24, 2 render samples).
"""

import importlib.util
import json
import os
import shutil
from pathlib import Path

import bpy
import pytest

_spec = importlib.util.spec_from_file_location(
    "scene_builders", Path(__file__).with_name("scene_builders.py"))
sb = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(sb)

REPO = Path(__file__).resolve().parents[2]
SAMPLES = REPO / "sample_blends"
TINY = ["--resolution", "32x24", "--samples", "4", "--render-samples", "2", "--engine", "cycles"]
SMALL = ["--resolution", "16x12", "--samples", "4", "--render-samples", "2", "--engine", "cycles"]
# blocked when scripts do not auto-run (``__import__`` is outside Blender's restricted names)
BLOCKED = "__import__('math').sqrt(250000.0)"


@pytest.fixture
def cli(addon, scene):
    return addon.operators.cli


def _ours(err: str) -> list[str]:
    return [line for line in err.splitlines() if line.startswith("softshadow")]


def _report(out: Path) -> dict:
    return json.loads((out / "bake.json").read_text())


def _save(path: Path) -> Path:
    bpy.ops.wm.save_as_mainfile(filepath=str(path), copy=True)
    return path


# ------------------------------------------------------------------ 1. a folder, one source

def test_bake_json_records_the_source(cli, tmp_path):
    out = tmp_path / "bake"
    blend = SAMPLES / "spheres.blend"
    assert cli.main(["bake", str(blend), "-o", str(out), *TINY]) == 0
    source = _report(out)["source"]
    st = blend.stat()
    assert source == {"blend_path": str(blend.resolve()), "size": st.st_size,
                      "mtime_ns": st.st_mtime_ns, "scene": bpy.context.scene.name}


def test_resume_from_another_blend_is_refused_naming_both(cli, tmp_path, capsys, happened):
    out = tmp_path / "bake"
    spheres, stick = SAMPLES / "spheres.blend", SAMPLES / "stick_figure.blend"
    assert cli.main(["bake", str(spheres), "-o", str(out), *TINY, "--frames", "1-2"]) == 0
    capsys.readouterr()
    before = {p.name: p.stat().st_mtime_ns for p in out.iterdir()}
    assert cli.main(["bake", str(stick), "-o", str(out), *TINY, "--frames", "1-2",
                     "--resume"]) == 2
    captured = capsys.readouterr()
    (line,) = _ours(captured.err)
    assert str(spheres.resolve()) in line and str(stick.resolve()) in line, line
    assert "--force" in line and "skipped" not in captured.out
    assert {p.name: p.stat().st_mtime_ns for p in out.iterdir()} == before  # nothing touched
    happened(f"exit 2: {line.replace(str(REPO) + '/', '')}")

    # --force: the user says the frames are good for this file; they are kept
    assert cli.main(["bake", str(stick), "-o", str(out), *TINY, "--frames", "1-2",
                     "--resume", "--force"]) == 0
    assert "frame 1: done before, skipped" in capsys.readouterr().out
    assert _report(out)["source"]["blend_path"] == str(stick.resolve())


def test_resume_after_the_blend_changed_or_another_scene_is_refused(cli, tmp_path, capsys):
    blend = tmp_path / "copy.blend"
    shutil.copy2(SAMPLES / "spheres.blend", blend)
    out = tmp_path / "bake"
    assert cli.main(["bake", str(blend), "-o", str(out), *SMALL]) == 0
    scene_name = _report(out)["scene"]
    os.utime(blend, ns=(blend.stat().st_atime_ns, blend.stat().st_mtime_ns + 10**9))
    capsys.readouterr()
    assert cli.main(["bake", str(blend), "-o", str(out), *SMALL, "--resume"]) == 2
    (line,) = _ours(capsys.readouterr().err)
    assert line.count(str(blend.resolve())) >= 2 and line.count("modified") == 2, line

    # the same, unchanged file's other scene
    bpy.ops.wm.open_mainfile(filepath=str(SAMPLES / "spheres.blend"), load_ui=False,
                             use_scripts=False)
    old = bpy.context.scene
    other = bpy.data.scenes.new("Other")  # the same objects, camera and world
    for obj in old.collection.objects:
        other.collection.objects.link(obj)
    for child in old.collection.children:
        other.collection.children.link(child)
    other.camera, other.world = old.camera, old.world
    two = _save(tmp_path / "two.blend")
    out2 = tmp_path / "bake2"
    assert cli.main(["bake", str(two), "-o", str(out2), *SMALL, "--scene", scene_name]) == 0
    capsys.readouterr()
    assert cli.main(["bake", str(two), "-o", str(out2), *SMALL, "--scene", "Other",
                     "--resume"]) == 2
    (line,) = _ours(capsys.readouterr().err)
    assert f"scene {scene_name!r}" in line and "scene 'Other'" in line, line


def test_resume_over_a_bake_json_without_source_judges_by_file_name(cli, tmp_path, capsys):
    """A bake.json from before ``source`` names the .blend by file name only."""
    out = tmp_path / "bake"
    spheres = SAMPLES / "spheres.blend"
    assert cli.main(["bake", str(spheres), "-o", str(out), *SMALL]) == 0
    manifest = _report(out)
    del manifest["source"]
    (out / "bake.json").write_text(json.dumps(manifest))
    capsys.readouterr()
    assert cli.main(["bake", str(spheres), "-o", str(out), *SMALL, "--resume"]) == 0
    assert "done before, skipped" in capsys.readouterr().out
    (out / "bake.json").write_text(json.dumps(manifest))  # again without source
    assert cli.main(["bake", str(SAMPLES / "stick_figure.blend"), "-o", str(out), *SMALL,
                     "--resume"]) == 2
    (line,) = _ours(capsys.readouterr().err)
    assert "spheres.blend" in line and "stick_figure.blend" in line, line


# ------------------------------------------------------ 2. missing libraries and linked data

def _library(tmp_path: Path) -> Path:
    """lib.blend: a collection 'Balls' holding the sphere primitive 'LinkedBall', and the
    sphere primitive 'DirectBall' outside it."""
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    balls = bpy.data.collections.new("Balls")
    scene.collection.children.link(balls)
    sb.add_sphere_primitive(scene, "LinkedBall", (-1.0, 0.0, 1.0), 0.5)
    linked = scene.objects["LinkedBall"]
    scene.collection.objects.unlink(linked)
    balls.objects.link(linked)
    sb.add_sphere_primitive(scene, "DirectBall", (1.0, 0.0, 1.0), 0.4)
    return _save(tmp_path / "lib.blend")


def _linking_blend(tmp_path: Path, local_ball=True, name="main.blend") -> tuple[Path, Path]:
    """main.blend: camera, light (and a local ball) with lib.blend's 'Balls' collection and
    'DirectBall' linked in; then lib.blend is deleted. Returns (main, the deleted library)."""
    lib = _library(tmp_path)
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = sb.base_scene(16, 12)
    if local_ball:
        sb.add_sphere_primitive(scene, "Ball", (0.0, 0.5, 1.0), 0.5)
    sb.add_point_light(scene, "Lamp", (0.5, 0.5, 4.0), radius=0.6)
    with bpy.data.libraries.load(str(lib), link=True) as (_src, dst):
        dst.collections = ["Balls"]
        dst.objects = ["DirectBall"]
    scene.collection.children.link(dst.collections[0])
    scene.collection.objects.link(dst.objects[0])
    main = _save(tmp_path / name)
    lib.unlink()
    return main, lib


def test_missing_library_refuses_the_bake_naming_it(cli, tmp_path, capsys, happened):
    main, lib = _linking_blend(tmp_path)
    out = tmp_path / "bake"
    assert cli.main(["bake", str(main), "-o", str(out), *SMALL]) == 2
    (line,) = _ours(capsys.readouterr().err)
    assert str(lib) in line and "'Balls'" in line and "'DirectBall'" in line, line
    assert "--allow-missing" in line
    assert not out.exists()
    happened(f"exit 2: {line.replace(str(tmp_path) + '/', '')}")
    assert cli.main(["export-scene", str(main), "-o", str(tmp_path / "s.json")]) == 2
    (line,) = _ours(capsys.readouterr().err)
    assert str(lib) in line and not (tmp_path / "s.json").exists()


def test_allow_missing_bakes_on_and_lists_what_was_dropped(cli, tmp_path, capsys, happened):
    main, lib = _linking_blend(tmp_path)
    out = tmp_path / "bake"
    assert cli.main(["bake", str(main), "-o", str(out), *SMALL, "--allow-missing"]) == 0
    report = _report(out)
    dropped = report["dropped"]
    assert {"kind": "library", "name": "lib.blend", "path": str(lib)} in [
        {k: d[k] for k in ("kind", "name", "path")} for d in dropped if d["kind"] == "library"]
    linked = {(d["type"], d["name"]) for d in dropped if d["kind"] == "linked"}
    assert {("collection", "Balls"), ("object", "DirectBall")} <= linked
    assert report["frames"][0]["stats"]["primitives"] == 1   # the local ball only
    warn = [ln for ln in _ours(capsys.readouterr().err) if "warning" in ln]
    assert len(warn) == 1 and str(lib) in warn[0]
    happened(f"exit 0, bake.json dropped: {sorted(linked)} and library lib.blend")
    assert cli.main(["export-scene", str(main), "-o", str(tmp_path / "s.json"),
                     "--allow-missing"]) == 0


def test_only_caster_linked_names_the_library_not_a_missing_caster(cli, tmp_path, capsys):
    main, lib = _linking_blend(tmp_path, local_ball=False)
    out = tmp_path / "bake"
    assert cli.main(["bake", str(main), "-o", str(out), *SMALL]) == 2
    (line,) = _ours(capsys.readouterr().err)
    assert str(lib) in line and "no soft-shadow caster" not in line, line
    assert cli.main(["bake", str(main), "-o", str(out), *SMALL, "--allow-missing"]) == 2
    line = [ln for ln in _ours(capsys.readouterr().err) if "error" in ln][0]
    assert "no soft-shadow caster" in line and str(lib) in line, line
    assert not out.exists()


def test_a_whole_file_reports_nothing_missing(addon, scene):
    from softshadow.operators import export

    sb.one_light_scene(16, 12)
    assert export.missing_inputs(bpy.context.scene) == []


def _world_image_blend(tmp_path: Path) -> tuple[Path, Path]:
    """A one-light scene whose world shows an environment image (a file, not packed), saved;
    then the image file is deleted. Returns (the .blend, the deleted image)."""
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = sb.one_light_scene(16, 12)
    env = tmp_path / "env.png"
    sb.add_image_world(scene, env)
    blend = _save(tmp_path / "sky.blend")
    env.unlink()
    return blend, env


def test_missing_world_image_refuses_the_bake_naming_it(cli, tmp_path, capsys, happened):
    blend, env = _world_image_blend(tmp_path)
    out = tmp_path / "bake"
    assert cli.main(["bake", str(blend), "-o", str(out), *SMALL]) == 2
    (line,) = _ours(capsys.readouterr().err)
    assert "image 'env'" in line and "world 'Sky'" in line and str(env) in line, line
    assert not out.exists()
    happened(f"exit 2: {line.replace(str(tmp_path) + '/', '')}")
    # the export does not read the world: export-scene goes on
    assert cli.main(["export-scene", str(blend), "-o", str(tmp_path / "s.json")]) == 0
    assert cli.main(["bake", str(blend), "-o", str(out), *SMALL, "--allow-missing"]) == 0
    assert [(d["kind"], d["name"]) for d in _report(out)["dropped"]] == [("image", "env")]


# ------------------------------------------------------------------ 3. blocked Python drivers

def _driven_blend(tmp_path: Path, target: str, expression: str) -> Path:
    """A one-light scene whose light energy, ball radius or ball height is driven by
    ``expression``, saved with the driver not yet evaluated (marked valid)."""
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = sb.one_light_scene(16, 12)
    owner, path, index = {
        "light_energy": (scene.objects["Lamp"].data, "energy", -1),
        "primitive_radius": (scene.objects["Ball"], "empty_display_size", -1),
        "transform": (scene.objects["Ball"], "location", 2),
    }[target]
    fcurve = owner.driver_add(path, index) if index >= 0 else owner.driver_add(path)
    fcurve.driver.type = "SCRIPTED"
    fcurve.driver.expression = expression  # set last: its invalid flag is cleared on save
    return _save(tmp_path / f"{target}.blend")


DRIVER_CASES = {  # target: (what the message names)
    "light_energy": ("Light 'Lamp'", "energy"),
    "primitive_radius": ("Object 'Ball'", "empty_display_size"),
    "transform": ("Object 'Ball'", "location[2]"),
}


@pytest.mark.parametrize("target", sorted(DRIVER_CASES))
def test_blocked_python_driver_is_refused_naming_it(cli, tmp_path, capsys, happened, target):
    blend = _driven_blend(tmp_path, target, BLOCKED)
    out = tmp_path / "bake"
    assert cli.main(["bake", str(blend), "-o", str(out), *SMALL]) == 2
    (line,) = _ours(capsys.readouterr().err)
    owner, where = DRIVER_CASES[target]
    assert owner in line and f"driver on {where}" in line and BLOCKED in line, line
    assert not out.exists()
    happened(f"exit 2: {line.replace(str(tmp_path) + '/', '')}")


def test_allow_missing_bakes_with_the_blocked_driver_listed(cli, tmp_path, capsys):
    blend = _driven_blend(tmp_path, "light_energy", BLOCKED)
    out = tmp_path / "bake"
    assert cli.main(["bake", str(blend), "-o", str(out), *SMALL, "--allow-missing"]) == 0
    (driver,) = _report(out)["dropped"]
    assert (driver["kind"], driver["owner"], driver["name"], driver["data_path"],
            driver["expression"]) == ("driver", "Light", "Lamp", "energy", BLOCKED)


@pytest.mark.parametrize("expression", ["frame * 0 + 300", "max([300.0, frame])"])
def test_drivers_that_evaluate_are_not_reported(cli, tmp_path, expression):
    """Simple expressions (no Python) and ones Blender's restricted mode allows evaluate."""
    blend = _driven_blend(tmp_path, "light_energy", expression)
    assert cli.main(["export-scene", str(blend), "-o", str(tmp_path / "s.json")]) == 0
    (light,) = json.loads((tmp_path / "s.json").read_text())["lights"]
    assert light["energy"] == 300.0


# ------------------------------------------------------------------------------- the UI

def test_the_bake_operator_warns_and_goes_on(addon, tmp_path, capfd, happened):
    main, lib = _linking_blend(tmp_path)
    bpy.ops.wm.open_mainfile(filepath=str(main), load_ui=False, use_scripts=False)
    scene = bpy.context.scene
    out = tmp_path / "op"
    scene.softshadow.output_dir = str(out)
    scene.softshadow.render_samples = 2
    capfd.readouterr()
    assert bpy.ops.softshadow.bake() == {"FINISHED"}
    printed = capfd.readouterr()
    text = printed.out + printed.err
    warning = [ln for ln in text.splitlines() if "goes on without" in ln]
    assert len(warning) == 1 and "Warning" in warning[0] and str(lib) in warning[0], text[-2000:]
    assert {d["kind"] for d in _report(out)["dropped"]} == {"library", "linked"}
    happened(f"WARNING report: {warning[0].replace(str(tmp_path) + '/', '')}")
