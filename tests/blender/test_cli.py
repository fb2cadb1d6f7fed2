"""The batch command line (operators/cli.py) on real bpy: arguments, bad input, export-scene,
files opened without running their scripts, and the bake through the command line.

Bad input must give exit code 2 and one line on stderr naming the file, object or field, and
must change nothing: the .blend is byte-for-byte the same and the output folder is not made.
"""

import hashlib
import json
import os
from pathlib import Path

import bpy
import pytest

REPO = Path(__file__).resolve().parents[2]
SAMPLES = REPO / "sample_blends"



@pytest.fixture
def cli(addon, scene):
    return addon.operators.cli


def _save(path):
    bpy.ops.wm.save_as_mainfile(filepath=str(path), copy=True)
    return path


def _digest(path):
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _error_line(capsys):
    err = capsys.readouterr().err.strip().splitlines()
    ours = [line for line in err if line.startswith("softshadow")]
    assert len(ours) == 1, err
    return ours[0]


@pytest.fixture
def sample_file(make_samples, tmp_path, addon):
    """A copy of the spheres sample made in this session, and a function making variants."""

    def make(edit=None, name="scene.blend"):
        make_samples.build("spheres")
        if edit is not None:
            edit(bpy.context.scene)
        return _save(tmp_path / name)

    return make


# ------------------------------------------------------------------------------- arguments

def test_bake_arguments_parse_into_values(cli):
    args = cli.build_parser().parse_args(
        ["bake", "f.blend", "-o", "out", "--engine", "eevee", "--model", "paper",
         "--samples", "8", "--resolution", "64x48", "--frames", "3-7", "--aa", "2", "--resume"])
    assert (args.file, args.output, args.engine, args.model) == ("f.blend", "out", "eevee",
                                                                 "paper")
    assert (args.samples, args.resolution, args.frames, args.aa) == (8, (64, 48), (3, 7), 2)
    assert args.resume is True
    one = cli.build_parser().parse_args(["bake", "f.blend", "-o", "o", "--frames=-4--2"])
    assert one.frames == (-4, -2)
    export = cli.build_parser().parse_args(["export-scene", "f.blend", "-o", "s.json",
                                            "--frame", "12"])
    assert (export.file, export.output, export.frame) == ("f.blend", "s.json", 12)


BAD_ARGUMENTS = [
    # (arguments after "bake FILE -o DIR", what the message must name)
    (["--resolution", "0x48"], "--resolution"),
    (["--resolution", "64x0"], "--resolution"),
    (["--resolution", "64"], "--resolution"),
    (["--resolution", "-64x48"], "--resolution"),
    (["--frames", "9-3"], "--frames"),
    (["--frames", "a-b"], "--frames"),
    (["--aa", "0"], "--aa"),
    (["--aa", "5"], "--aa"),
    (["--samples", "0"], "--samples"),
    (["--samples", "many"], "--samples"),
    (["--engine", "vray"], "--engine"),
    (["--model", "nope"], "--model"),
    (["--colour"], "--colour"),
]


@pytest.mark.parametrize("extra, field", BAD_ARGUMENTS)
def test_invalid_arguments_exit_2_naming_the_field(cli, sample_file, tmp_path, capsys,
                                                   extra, field):
    blend = sample_file()
    before = _digest(blend)
    out = tmp_path / "out"
    assert cli.main(["bake", str(blend), "-o", str(out), *extra]) == 2
    line = _error_line(capsys)
    assert field in line and "error" in line
    assert not out.exists()
    assert _digest(blend) == before


@pytest.mark.parametrize("argv, needle", [
    ([], "COMMAND"),
    (["frobnicate"], "frobnicate"),
    (["bake"], "FILE.blend"),
    (["bake", "x.blend"], "--output"),
    (["export-scene", "x.blend"], "--output"),
    (["export-scene", "x.blend", "-o", "s.json", "--frame", "ten"], "--frame"),
])
def test_missing_or_unknown_arguments(cli, capsys, argv, needle):
    assert cli.main(argv) == 2
    assert needle in _error_line(capsys)


def test_other_modules_add_subcommands_through_the_hook(cli, addon, capsys):
    for module_name in cli.COMMAND_MODULES:
        module = getattr(addon.operators, module_name, None)
        for name in getattr(module, "CLI_COMMANDS", {}):
            assert cli.main([name, "--help"]) == 0
            assert f"softshadow {name}" in capsys.readouterr().out


def test_help_returns_0(cli, capsys):
    assert cli.main(["--help"]) == 0
    assert cli.main(["bake", "--help"]) == 0
    out = capsys.readouterr().out
    assert "export-scene" in out and "--resolution" in out and "--resume" in out


# ------------------------------------------------------------------------------- bad files

def _bad_files(tmp_path, good):
    data = Path(good).read_bytes()
    cases = {
        "missing": tmp_path / "missing.blend",
        "folder": tmp_path / "folder.blend",
        "empty": tmp_path / "empty.blend",
        "text": tmp_path / "text.blend",
        "png": tmp_path / "image.blend",
        "truncated": tmp_path / "truncated.blend",
        "bad_body": tmp_path / "bad_body.blend",
    }
    cases["folder"].mkdir()
    cases["empty"].write_bytes(b"")
    cases["text"].write_text("this is not a blend file\n")
    cases["png"].write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(64))
    cases["truncated"].write_bytes(data[: len(data) // 2])
    cases["bad_body"].write_bytes(b"BLENDER-v402REND" + bytes(200))
    packed = (SAMPLES / "spheres.blend").read_bytes()  # zstd-compressed
    cases["truncated_zstd"] = tmp_path / "truncated_zstd.blend"
    cases["truncated_zstd"].write_bytes(packed[: len(packed) // 3])
    flipped = bytearray(packed)
    for i in range(2000, len(flipped), 997):
        flipped[i] ^= 0x5A
    cases["flipped_zstd"] = tmp_path / "flipped_zstd.blend"
    cases["flipped_zstd"].write_bytes(bytes(flipped))
    return cases


@pytest.mark.parametrize("command", ["bake", "export-scene"])
def test_missing_corrupt_or_not_blend_files(cli, scene, tmp_path, capsys, command):
    good = _save(tmp_path / "good.blend")
    expected = {"missing": "no such file", "folder": "folder", "empty": "empty",
                "text": "not a .blend", "png": "not a .blend", "truncated": "cannot be opened",
                "bad_body": "cannot be opened", "truncated_zstd": "cannot be opened",
                "flipped_zstd": "cannot be opened"}
    for case, path in _bad_files(tmp_path, good).items():
        before = _digest(path) if path.is_file() else None
        out = tmp_path / f"out_{case}" / ("scene.json" if command == "export-scene" else "")
        assert cli.main([command, str(path), "-o", str(out)]) == 2, case
        line = _error_line(capsys)
        assert str(path) in line and expected[case] in line, (case, line)
        assert not (tmp_path / f"out_{case}").exists(), case
        if before is not None:
            assert _digest(path) == before, case


@pytest.mark.parametrize("command", ["bake", "export-scene"])
def test_fifo_as_blend_is_refused_at_once(cli, tmp_path, capsys, command):
    """A FIFO nobody writes to would block the header read forever (issue 17)."""
    import signal

    fifo = tmp_path / "pipe.blend"
    os.mkfifo(fifo)

    def hung(*_args):
        raise AssertionError("a FIFO as the .blend hangs")

    old = signal.signal(signal.SIGALRM, hung)
    signal.alarm(20)
    try:
        code = cli.main([command, str(fifo), "-o", str(tmp_path / "out" / "scene.json")])
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
    assert code == 2
    assert _error_line(capsys).endswith(f"{fifo}: is not a regular file, not a .blend file")
    assert not (tmp_path / "out").exists()


# --------------------------------------------------------------------------- bad scenes

def _no_camera(scene):
    bpy.data.objects.remove(scene.camera)


def _no_soft_light(scene):
    for obj in scene.objects:
        if obj.type == "LIGHT":
            obj.data.softshadow.enabled = False


def _soft_light_not_rendered(scene):
    scene.objects["Lamp"].hide_render = True


def _caster_not_rendered(scene):
    for obj in scene.objects:
        if obj.softshadow.kind != "NONE":
            obj.hide_render = True


def _no_caster(scene):
    for obj in scene.objects:
        obj.softshadow.kind = "NONE"


def _zero_size(scene):  # radius scale 0 can no longer be entered (issue 16): zero scale
    scene.objects["Ball.prim"].scale = (0.0, 0.0, 0.0)


def _camera_is_empty(scene):
    empty = bpy.data.objects.new("NotACamera", None)
    scene.collection.objects.link(empty)
    scene.camera = empty


@pytest.mark.parametrize("edit, needles", [
    (_no_camera, ["scene 'spheres'", "no camera"]),
    (_camera_is_empty, ["'NotACamera'", "not a camera"]),
    (_no_soft_light, ["scene 'spheres'", "no soft-shadowed light"]),
    (_soft_light_not_rendered, ["scene 'spheres'", "no soft-shadowed light"]),
    (_no_caster, ["scene 'spheres'", "no soft-shadow caster"]),
    (_caster_not_rendered, ["scene 'spheres'", "no soft-shadow caster"]),
    (_zero_size, ["'Ball.prim'", "scale is zero"]),
])
def test_bake_refuses_bad_scenes_before_writing(cli, sample_file, tmp_path, capsys, edit,
                                                needles):
    blend = sample_file(edit)
    before = _digest(blend)
    out = tmp_path / "out"
    assert cli.main(["bake", str(blend), "-o", str(out), "--resolution", "8x6"]) == 2
    line = _error_line(capsys)
    assert str(blend) in line
    for needle in needles:
        assert needle in line, line
    assert not out.exists()
    assert _digest(blend) == before


def test_unknown_scene_name(cli, sample_file, tmp_path, capsys):
    blend = sample_file()
    assert cli.main(["export-scene", str(blend), "-o", str(tmp_path / "s.json"),
                     "--scene", "Nope"]) == 2
    line = _error_line(capsys)
    assert "'Nope'" in line and "'spheres'" in line


# -------------------------------------------------------------------------- bad outputs

def test_output_folder_that_cannot_be_written(cli, sample_file, tmp_path, capsys):
    blend = sample_file()
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    for out, needle in ((a_file, "is a file"), (a_file / "sub", "is a file"),
                        (Path("/proc/softshadow-out"), "cannot be made")):
        assert cli.main(["bake", str(blend), "-o", str(out)]) == 2
        line = _error_line(capsys)
        assert f"output folder {out}" in line and needle in line, line
    assert a_file.read_text() == "x"
    out = tmp_path / "s.json"
    out.mkdir()
    assert cli.main(["export-scene", str(blend), "-o", str(out)]) == 2
    assert "is a folder" in _error_line(capsys)
    # an existing folder that even root cannot write into
    assert cli.main(["bake", str(blend), "-o", "/proc/self"]) == 2
    assert "output folder /proc/self: cannot be written" in _error_line(capsys)
    # a device is never replaced by the output
    assert cli.main(["export-scene", str(blend), "-o", "/dev/null"]) == 2
    assert "/dev/null: is not a regular file" in _error_line(capsys)
    assert Path("/dev/null").is_char_device()


def test_full_disk_during_export_leaves_no_file(cli, tmp_path, capsys):
    """A real write failure (the file size limit stands in for a full disk: EFBIG)."""
    import resource
    import signal

    out = tmp_path / "scene.json"
    old_limit = resource.getrlimit(resource.RLIMIT_FSIZE)
    old_handler = signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (16 * 1024, old_limit[1]))
    try:
        code = cli.main(["export-scene", str(SAMPLES / "crowd.blend"), "-o", str(out)])
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, old_limit)
        signal.signal(signal.SIGXFSZ, old_handler)
    assert code == 1
    assert f"{out}: cannot be written" in _error_line(capsys)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_read_only_output_folder(cli, sample_file, tmp_path, capsys):
    blend = sample_file()
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        assert cli.main(["bake", str(blend), "-o", str(locked)]) == 2
        assert "cannot be written" in _error_line(capsys)
        assert cli.main(["bake", str(blend), "-o", str(locked / "new")]) == 2
        assert "cannot be made" in _error_line(capsys)
        assert list(locked.iterdir()) == []
    finally:
        locked.chmod(0o700)


def test_output_checks_leave_nothing_behind(cli, tmp_path):
    cli.check_output_dir(tmp_path)
    cli.check_output_dir(tmp_path / "new" / "deeper")
    cli.check_output_file(tmp_path / "new2" / "scene.json")
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------------------ export-scene

def test_export_scene_writes_the_engines_view(cli, addon, sample_file, tmp_path, capsys):
    blend = sample_file()
    before = _digest(blend)
    out = tmp_path / "json" / "scene.json"
    assert cli.main(["export-scene", str(blend), "-o", str(out)]) == 0
    written = json.loads(out.read_text())
    assert [p.name for p in out.parent.iterdir()] == ["scene.json"]  # no temporary left
    bpy.ops.wm.open_mainfile(filepath=str(blend), load_ui=False, use_scripts=False)
    expected = addon.operators.export.scene_description(bpy.context.scene)
    assert written == json.loads(json.dumps(expected))
    assert written["format"] == "softshadow-scene"
    assert [light["object"] for light in written["lights"]] == ["Lamp"]
    assert {p["object"] for p in written["primitives"]} == {"Ball.prim", "Ball.Small.prim",
                                                            "Ball.High.prim"}
    assert _digest(blend) == before
    assert "wrote" in capsys.readouterr().out


@pytest.fixture
def linear_keys():
    """New keyframes interpolate linearly (the preference, restored afterwards)."""
    edit = bpy.context.preferences.edit
    old = edit.keyframe_new_interpolation_type
    edit.keyframe_new_interpolation_type = "LINEAR"
    yield
    edit.keyframe_new_interpolation_type = old


def test_export_scene_at_a_frame(cli, sample_file, tmp_path, linear_keys):
    def animate(scene):
        ball = scene.objects["Ball.prim"]
        ball.location = (0.0, 0.0, 1.0)
        ball.keyframe_insert("location", frame=1)
        ball.location = (0.0, 0.0, 3.0)
        ball.keyframe_insert("location", frame=11)

    blend = sample_file(animate)
    centers = {}
    for frame in (1, 6, 11):
        out = tmp_path / f"f{frame}.json"
        assert cli.main(["export-scene", str(blend), "-o", str(out), "--frame", str(frame)]) == 0
        prims = json.loads(out.read_text())["primitives"]
        centers[frame] = next(p for p in prims if p["object"] == "Ball.prim")["center"]
    assert centers[1] == pytest.approx([0.0, 0.0, 1.0])
    assert centers[6] == pytest.approx([0.0, 0.0, 2.0])
    assert centers[11] == pytest.approx([0.0, 0.0, 3.0])


def test_export_scene_replaces_an_existing_file(cli, sample_file, tmp_path):
    blend = sample_file()
    out = tmp_path / "scene.json"
    out.write_text("old")
    assert cli.main(["export-scene", str(blend), "-o", str(out)]) == 0
    assert json.loads(out.read_text())["format"] == "softshadow-scene"


def test_export_scene_bad_primitive_names_the_object(cli, sample_file, tmp_path, capsys):
    blend = sample_file(_zero_size)
    out = tmp_path / "scene.json"
    assert cli.main(["export-scene", str(blend), "-o", str(out)]) == 2
    line = _error_line(capsys)
    assert "'Ball.prim'" in line and str(blend) in line
    assert not out.exists()


# ------------------------------------------------------------------------- scripts never run

@pytest.fixture
def script_blend(sample_file, tmp_path):
    """A sample holding a registered text block that writes a marker file when it runs, with
    Blender's auto-run of scripts switched on (restored afterwards)."""
    marker = tmp_path / "script_ran"

    def add_script(_scene):
        text = bpy.data.texts.new("payload.py")
        text.write(f"import pathlib\npathlib.Path({str(marker)!r}).write_text('ran')\n")
        text.use_module = True

    blend = sample_file(add_script, name="with_script.blend")
    prefs = bpy.context.preferences.filepaths
    old = prefs.use_scripts_auto_execute
    prefs.use_scripts_auto_execute = True
    yield blend, marker
    prefs.use_scripts_auto_execute = old


def test_files_are_opened_without_running_their_scripts(cli, script_blend, tmp_path):
    blend, marker = script_blend
    # control: opened the ordinary way, the script does run
    bpy.ops.wm.open_mainfile(filepath=str(blend), load_ui=False, use_scripts=True)
    assert marker.exists()
    marker.unlink()
    assert cli.main(["export-scene", str(blend), "-o", str(tmp_path / "s.json")]) == 0
    assert not marker.exists()
    # a bake stopped by bad input has opened the file too
    assert cli.main(["bake", str(blend), "-o", str(tmp_path / "o"), "--scene", "Nope"]) == 2
    assert not marker.exists()


# ---------------------------------------------------------------------------- blender -c

def test_registered_as_a_blender_command(cli):
    assert len(cli._cli_handles) == 1  # registered by the add-on's register()
    cli.unregister()
    assert cli._cli_handles == []
    cli.register()
    assert len(cli._cli_handles) == 1
    assert cli._blender_command(["--help"]) == 0


# ------------------------------------------------------------------------------- the bake

TINY = ["--resolution", "32x24", "--samples", "4", "--render-samples", "2", "--engine", "cycles"]


def _report(out):
    return json.loads((out / "bake.json").read_text())


def _frame_files(out, entry):
    rels = [entry["composite"]["exr"], entry["composite"]["png"], entry["position"]]
    rels += [light["shadow_density"] for light in entry["lights"].values()]
    return [out / rel for rel in rels]


def test_bake_through_the_command_line(cli, tmp_path, capsys):
    blend = SAMPLES / "spheres.blend"
    before = _digest(blend)
    out = tmp_path / "bake"
    assert cli.main(["bake", str(blend), "-o", str(out), *TINY, "--frames", "1-2"]) == 0
    report = _report(out)
    assert [e["frame"] for e in report["frames"]] == [1, 2]
    assert all(e["status"] == "done" for e in report["frames"])
    assert report["settings"]["resolution"] == [32, 24]
    assert _digest(blend) == before  # the .blend is never saved
    lines = capsys.readouterr().out.splitlines()
    progress = [line for line in lines if line.startswith("softshadow: [")]
    assert len(progress) >= 2 * 3 and any("frame 2" in line for line in progress)
    assert "bake.json" in lines[-1]


@pytest.fixture
def constant_keys():
    """New keyframes hold their value until the next key (the preference, restored after)."""
    edit = bpy.context.preferences.edit
    old = edit.keyframe_new_interpolation_type
    edit.keyframe_new_interpolation_type = "CONSTANT"
    yield
    edit.keyframe_new_interpolation_type = old


def test_failure_mid_range_keeps_finished_frames_and_resume_skips_them(
        cli, sample_file, tmp_path, capsys, constant_keys):
    def bad_at_frame_2(scene):  # scale 0 from frame 2 on: frame 1 bakes, frame 2 fails
        ball = scene.objects["Ball.prim"]
        ball.keyframe_insert("scale", frame=1)
        ball.scale = (0.0, 0.0, 0.0)
        ball.keyframe_insert("scale", frame=2)
        scene.frame_set(1)

    bad = sample_file(bad_at_frame_2, name="bad.blend")
    out = tmp_path / "bake"
    assert cli.main(["bake", str(bad), "-o", str(out), *TINY, "--frames", "1-3"]) == 2
    err = capsys.readouterr().err
    assert "'Ball.prim'" in err and "--resume" in err
    report = _report(out)
    status = {e["frame"]: e["status"] for e in report["frames"]}
    assert status == {1: "done", 2: "failed"}
    first = next(e for e in report["frames"] if e["frame"] == 1)
    kept = {p: p.stat().st_mtime_ns for p in _frame_files(out, first)}
    assert all(p.is_file() for p in kept)

    good = sample_file(name="good.blend")  # the same scene without the bad keys: another
    assert cli.main(["bake", str(good), "-o", str(out), *TINY, "--frames", "1-3",  # file,
                     "--resume", "--force"]) == 0  # so --force keeps frame 1 (issue 17)
    printed = capsys.readouterr().out
    assert "frame 1: done before, skipped" in printed
    report = _report(out)
    assert [(e["frame"], e["status"]) for e in report["frames"]] == [
        (1, "done"), (2, "done"), (3, "done")]
    assert {p: p.stat().st_mtime_ns for p in kept} == kept  # frame 1 was not baked again
    assert [p.name for p in out.iterdir() if p.name.startswith(".")] == []


def test_scene_too_large_is_refused_with_the_limit(cli, tmp_path, capsys):
    out = tmp_path / "bake"
    argv = ["bake", str(SAMPLES / "spheres.blend"), "-o", str(out), "--resolution",
            "20000x20000", "--aa", "4"]
    assert cli.main(argv) == 2
    line = _error_line(capsys)
    assert "20000x20000" in line and "limit" in line
    assert not out.exists()


def test_resume_with_other_settings_bakes_again(cli, tmp_path, capsys):
    blend = SAMPLES / "spheres.blend"
    out = tmp_path / "bake"
    assert cli.main(["bake", str(blend), "-o", str(out), *TINY]) == 0
    capsys.readouterr()
    assert cli.main(["bake", str(blend), "-o", str(out), *TINY, "--resume", "--aa", "2"]) == 0
    assert "skipped" not in capsys.readouterr().out
    assert _report(out)["settings"]["aa"] == 2


def test_an_error_that_follows_a_ctrl_c_blender_dropped_exits_130_as_the_interrupt(
        cli, tmp_path, capsys, monkeypatch, swallowed_ctrl_c):
    """Blender prints and drops a KeyboardInterrupt raised in Python that it calls itself (a
    render engine's code, met when a Render Layers node lists its passes); the step then fails
    for want of what that code should have made (found: 'render pass Normal is not
    available'). The bake reports the Ctrl-C (130, the UI's Esc), not that failure."""
    from softshadow.operators import render

    def dropped_then_failed(*args, **kwargs):
        swallowed_ctrl_c()
        raise RuntimeError("View layer 'ViewLayer': render pass 'Normal' is not available")

    monkeypatch.setattr(render, "render_passes", dropped_then_failed)
    out = tmp_path / "bake"
    argv = ["bake", str(SAMPLES / "spheres.blend"), "-o", str(out), *TINY, "--frames", "1-2"]
    assert cli.main(argv) == 130
    err = capsys.readouterr().err
    assert "bake interrupted" in err and "render pass 'Normal'" in err and "error:" not in err


def test_ctrl_c_while_the_blend_opens_is_one_line_after_its_load_handlers(
        cli, tmp_path, capfd, swallowed_ctrl_c):
    """A Ctrl-C in a handler Blender runs as the file opens (CI met one in Cycles'
    ``version_update``) is held until the file is open: no handler's traceback, exit 130 with
    the one line, and nothing made in the output folder."""
    import signal

    came = []

    @bpy.app.handlers.persistent
    def ctrl_c_on_load(*_args):
        os.kill(os.getpid(), signal.SIGINT)
        for _ in range(1000):           # Python would act on it here, were it not held
            pass
        came.append(bpy.data.filepath)

    bpy.app.handlers.load_post.append(ctrl_c_on_load)
    out = tmp_path / "bake"
    try:
        code = cli.main(["bake", str(SAMPLES / "spheres.blend"), "-o", str(out), *TINY])
    finally:
        bpy.app.handlers.load_post.remove(ctrl_c_on_load)
    err = capfd.readouterr().err
    assert code == 130, err
    assert came == [str(SAMPLES / "spheres.blend")]  # the handler ran to its end
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    assert [line for line in err.splitlines() if "interrupted" in line] == [
        "softshadow: interrupted"], err
    assert not (out / "bake.json").exists()


def test_interrupt_mid_range_exits_130_and_keeps_finished_frames(cli, tmp_path, capsys,
                                                                 monkeypatch):
    from softshadow.operators import cli_commands

    real = cli_commands._print_progress

    def interrupt_at_frame_2(fraction, text):
        real(fraction, text)
        if text.startswith("frame 2: evaluate"):
            raise KeyboardInterrupt

    monkeypatch.setattr(cli_commands, "_print_progress", interrupt_at_frame_2)
    out = tmp_path / "bake"
    argv = ["bake", str(SAMPLES / "spheres.blend"), "-o", str(out), *TINY, "--frames", "1-3"]
    assert cli.main(argv) == 130
    assert "--resume" in capsys.readouterr().err
    report = _report(out)
    assert [e["frame"] for e in report["frames"] if e["status"] == "done"] == [1]
    assert [p.name for p in out.iterdir() if p.name.startswith(".")] == []
    final_names = {p.name for p in out.iterdir()}
    assert not any(name.endswith("_0002.exr") or name.endswith("_0002.png")
                   for name in final_names)
