"""Hardening (issue 7) on real bpy: bad input changes nothing and names what is wrong; a full disk
(a real write failure: the file-size limit) never leaves a frame marked done or a truncated file
under a final name; a damaged bake.json does not stop --resume; the hard-cases sample bakes.

Each test records what happened (the ``happened`` fixture: the message or outcome seen) in
pytest's --junitxml output; ``tests/reliability_table.py`` turns those runs into
docs/reliability.md. Renders are tiny (Cycles CPU, at most 32x24, 2-4 samples).
"""

import hashlib
import importlib.util
import json
import os
import resource
import signal
from contextlib import contextmanager
from pathlib import Path

import bpy
import numpy as np
import pytest

_spec = importlib.util.spec_from_file_location(
    "scene_builders", Path(__file__).with_name("scene_builders.py"))
sb = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(sb)

REPO = Path(__file__).resolve().parents[2]
SAMPLES = REPO / "sample_blends"
NAN = float("nan")
TINY = {"engine": "CYCLES", "model": "physical", "resolution": (16, 12), "render_samples": 2}


@pytest.fixture
def mods(addon):
    from softshadow.operators import bake, cli, export, files, render

    return bake, export, render, cli, files


def _digest(path):
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _finals(out):
    """File names in ``out`` that are not temporary (no leading dot)."""
    return sorted(p for p in os.listdir(out) if not p.startswith("."))


# ------------------------------------------------------------------------------- bad input

def _poly_curve(scene, name, points, kind="SEGMENTS"):
    data = bpy.data.curves.new(name, "CURVE")
    data.dimensions = "3D"
    data.bevel_depth = 0.1
    if points:
        spline = data.splines.new("POLY")
        spline.points.add(len(points) - 1)
        for p, co in zip(spline.points, points, strict=True):
            p.co = (*co, 1.0)
    obj = bpy.data.objects.new(name, data)
    scene.collection.objects.link(obj)
    obj.softshadow.kind = kind
    return obj


def _portal(scene):
    data = bpy.data.lights.new("Portal", "AREA")
    data.softshadow.enabled = True
    data.cycles.is_portal = True
    scene.collection.objects.link(bpy.data.objects.new("Portal", data))


def _zero_scale_parent(scene):
    parent = bpy.data.objects.new("Holder", None)
    scene.collection.objects.link(parent)
    parent.scale = (0.0, 0.0, 0.0)
    scene.objects["Ball"].parent = parent


def _set(path, value):
    """An edit setting ``scene.objects[name].<attr path>`` to value."""
    name, attrs = path.split(".", 1)

    def edit(scene):
        target = scene.objects[name]
        *head, last = attrs.split(".")
        for attr in head:
            target = getattr(target, attr)
        setattr(target, last, value)
    return edit


def _point_radius(value):
    """A capsule curve whose first point has radius ``value`` (Blender clamps it to >= 0); the
    radius scale can no longer be set below the export's minimum (issue 16)."""
    def edit(scene):
        rope = _poly_curve(scene, "Rope", [(0, 0, 1), (1, 0, 1)])
        rope.data.splines[0].points[0].radius = value
    return edit


def _no_camera(scene):
    scene.camera = None


def _scene_resolution_zero(scene):
    scene.render.resolution_x, scene.render.resolution_y = 4, 4
    scene.render.resolution_percentage = 1


# (case id, edit of the one-light scene, bake_scene options, text the message must hold)
BAD_INPUT = [
    ("no_camera", _no_camera, {}, ["Scene 'Scene'", "camera"]),
    ("no_soft_light", _set("Lamp.data.softshadow.enabled", False), {}, ["no light casts"]),
    ("unsupported_light_portal", _portal, {}, ["Light 'Portal'", "portal"]),
    ("light_radius_nan", _set("Lamp.data.shadow_soft_size", NAN), {},
     ["Light 'Lamp'", "radius", "not finite"]),
    ("radius_zero", _point_radius(0.0), {},
     ["Object 'Rope'", "radius", "must be > 0, got 0"]),
    ("radius_negative", _point_radius(-1.0), {},
     ["Object 'Rope'", "radius", "must be > 0"]),
    ("radius_nan", _set("Ball.softshadow.radius_scale", NAN), {},
     ["Object 'Ball'", "radius", "got nan"]),
    ("curve_one_point", lambda s: _poly_curve(s, "Rope", [(0, 0, 1)]), {},
     ["Curve 'Rope'", "1 point"]),
    ("curve_no_points", lambda s: _poly_curve(s, "Rope", []), {},
     ["Curve 'Rope'", "no splines"]),
    ("zero_scale", _set("Ball.scale", (0.0, 0.0, 0.0)), {}, ["Object 'Ball'", "scale is zero"]),
    ("zero_scale_one_axis", _set("Ball.scale", (1.0, 1.0, 0.0)), {},
     ["Object 'Ball'", "scale is zero"]),
    ("zero_scale_parent", _zero_scale_parent, {}, ["Object 'Ball'", "scale is zero"]),
    ("location_nan", _set("Ball.location", (NAN, 0.0, 0.0)), {},
     ["Object 'Ball'", "location is not finite"]),
    ("resolution_zero", None, {"resolution": (0, 12)}, ["resolution", "0x12"]),
    ("resolution_zero_from_scene", _scene_resolution_zero, {"resolution": None},
     ["resolution", "0x0"]),
    ("samples_zero", None, {"samples": 0}, ["samples", "got 0"]),
    ("frames_reversed", None, {"frames": (5, 2)}, ["frames", "5", "2"]),
    ("too_large_for_memory", None, {"resolution": (20000, 20000), "aa": 4},
     ["6400000000", "limit of 64000000"]),
]
BAD_FOLDERS = [
    ("folder_is_a_file", lambda tmp: tmp / "a_file" / "out", ["a_file", "cannot be written"]),
    ("folder_not_writable", lambda tmp: Path("/proc/self/out"), ["cannot be written"]),
    ("folder_with_hash", lambda tmp: tmp / "take#1", ["must not contain '#'"]),
]


@pytest.mark.parametrize("case, edit, options, needles", BAD_INPUT, ids=[c[0] for c in BAD_INPUT])
def test_bad_input_is_refused_naming_it_and_changes_nothing(mods, scene, tmp_path,
                                                            happened, case, edit,
                                                            options, needles):
    bake = mods[0]
    scene = sb.one_light_scene(16, 12)
    if edit is not None:
        edit(scene)
    before = bake.state_signature(scene), len(bpy.data.objects), scene.frame_current
    out = tmp_path / "out"
    with pytest.raises(bake.BakeInputError) as info:
        bake.bake_scene(scene, out, **{**TINY, **options})
    message = str(info.value)
    happened(f"refused: {message}")
    for needle in needles:
        assert needle in message, message
    assert (bake.state_signature(scene), len(bpy.data.objects), scene.frame_current) == before
    assert not out.exists()


@pytest.mark.parametrize("case, where, needles", BAD_FOLDERS, ids=[c[0] for c in BAD_FOLDERS])
def test_output_folder_that_cannot_be_written_is_refused(mods, scene, tmp_path, happened,
                                                         case, where, needles):
    bake = mods[0]
    scene = sb.one_light_scene(16, 12)
    (tmp_path / "a_file").write_text("x")
    before = bake.state_signature(scene)
    out = where(tmp_path)
    with pytest.raises(bake.BakeInputError) as info:
        bake.bake_scene(scene, out, **TINY)
    happened(f"refused: {str(info.value).replace(str(tmp_path), 'TMP')}")
    for needle in needles:
        assert needle in str(info.value)
    assert bake.state_signature(scene) == before
    assert (tmp_path / "a_file").read_text() == "x"
    assert not out.exists()


@pytest.mark.parametrize("case", ["no_camera", "folder_not_writable"])
def test_the_bake_operator_reports_bad_input_and_writes_nothing(mods, scene, tmp_path,
                                                                happened, case):
    bake = mods[0]
    scene = sb.one_light_scene(16, 12)
    out = tmp_path / "op"
    scene.softshadow.output_dir = str(out)
    if case == "no_camera":
        scene.camera = None
    else:
        scene.softshadow.output_dir = "/proc/self/out"
    before = bake.state_signature(scene)
    with pytest.raises(RuntimeError) as info:  # bpy.ops raises the operator's ERROR report
        bpy.ops.softshadow.bake()
    happened(f"operator cancelled, reported: {str(info.value).strip()}")
    assert ("camera" if case == "no_camera" else "cannot be written") in str(info.value)
    assert bake.state_signature(scene) == before
    assert not out.exists()


def test_bad_blend_files_through_the_command_line(mods, scene, tmp_path, capsys,
                                                  happened):
    cli = mods[3]
    good = tmp_path / "good.blend"
    sb.one_light_scene(8, 6)
    bpy.ops.wm.save_as_mainfile(filepath=str(good), copy=True)
    cases = {"missing": tmp_path / "missing.blend", "not_a_blend": tmp_path / "notes.blend",
             "corrupt": tmp_path / "cut.blend"}
    cases["not_a_blend"].write_text("hello\n")
    data = good.read_bytes()
    cases["corrupt"].write_bytes(data[: len(data) // 2])
    seen = []
    for case, path in cases.items():
        before = _digest(path) if path.exists() else None
        out = tmp_path / f"out_{case}"
        assert cli.main(["bake", str(path), "-o", str(out)]) == 2, case
        err = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("softshadow")]
        assert len(err) == 1 and str(path) in err[0], err
        seen.append(f"{case}: exit 2, {err[0].replace(str(tmp_path) + '/', '')}")
        assert not out.exists()
        assert before is None or _digest(path) == before
    happened("; ".join(seen))


# ------------------------------------------------------------------------------- full disk

@contextmanager
def _file_size_limit():
    """Yields set(limit): the process's file-size limit (RLIMIT_FSIZE: a write beyond it fails
    with EFBIG, as on a full disk), restored at exit. SIGXFSZ is ignored meanwhile."""
    old = resource.getrlimit(resource.RLIMIT_FSIZE)
    old_handler = signal.signal(signal.SIGXFSZ, signal.SIG_IGN)

    def set_limit(limit):
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, old[1]) if limit is not None else old)
    try:
        yield set_limit
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, old)
        signal.signal(signal.SIGXFSZ, old_handler)


@pytest.mark.parametrize("step", ["render", "composite"])
def test_full_disk_in_a_frame_keeps_it_from_being_done(mods, scene, tmp_path, happened,
                                                       step):
    """The disk fills during frame 2's render or composite step and has room again afterwards:
    Blender's image writers only print an error and leave truncated files; the frame must fail
    (not be listed done), no truncated file may get a final name, frame 1 stays, and --resume
    bakes frame 2."""
    bake, _export, _render, _cli, files = mods
    scene = sb.one_light_scene(32, 24)
    before = bake.state_signature(scene)
    out = tmp_path / "out"
    opts = {**TINY, "resolution": (32, 24), "frames": (1, 2)}
    next_step = {"render": "frame 2: evaluate", "composite": "frame 2: done"}[step]
    with _file_size_limit() as set_limit:
        def progress(_fraction, text):
            if text == f"frame 2: {step}":
                set_limit(600)            # every image file of this step is larger
            elif text == next_step:
                set_limit(None)
        with pytest.raises(OSError) as info:
            bake.bake_scene(scene, out, progress=progress, **opts)
    assert "incomplete" in str(info.value) and "disk full" in str(info.value)
    assert bake.state_signature(scene) == before
    status = [(e["frame"], e["status"]) for e in bake.read_manifest(out)["frames"]]
    # the disk is still full when the failure is recorded after the composite: bake.json then
    # keeps its last complete version (frame 1), which is fine: frame 2 is never "done"
    assert status == [(1, "done"), (2, "failed")] or (step == "composite"
                                                      and status == [(1, "done")])
    assert not [p for p in _finals(out) if "_0002" in p]
    assert not [p for p in os.listdir(out) if p.startswith(".")]
    for name in _finals(out):
        files.check_complete(out / name)     # frame 1's files are whole
    manifest = bake.bake_scene(scene, out, resume=True, **opts)
    assert [e["status"] for e in manifest["frames"]] == ["done", "done"]
    error = str(info.value).replace(str(out), "DIR")
    happened(f"frame 2 not done (bake.json: {', '.join(f'{f} {st}' for f, st in status)}), "
             f"error: {type(info.value).__name__}: {error}; nothing truncated under a final "
             "name; --resume baked frame 2")


def test_full_disk_while_writing_bake_json_leaves_no_temporary(mods, scene, tmp_path,
                                                               happened):
    bake = mods[0]
    scene = sb.one_light_scene(16, 12)
    out = tmp_path / "out"
    with _file_size_limit() as set_limit:
        def progress(_fraction, text):
            if text == "frame 1: done":
                set_limit(100)                # bake.json (over 1 kB) cannot be written
        with pytest.raises(OSError) as info:
            bake.bake_scene(scene, out, progress=progress, **TINY)
    happened(f"error raised: {info.value}; bake.json not written, "
                                "no temporary left")
    assert not (out / "bake.json").exists()
    assert not [p for p in os.listdir(out) if p.startswith(".")]


# ---------------------------------------------------------------- image completeness checks

def test_filecheck_refuses_every_truncation_of_blender_written_images(mods, scene, tmp_path,
                                                                      happened):
    bake, _export, render, _cli, files = mods
    scene = sb.one_light_scene(32, 24)
    manifest = bake.bake_scene(scene, tmp_path / "out", **{**TINY, "resolution": (32, 24)})
    entry = manifest["frames"][0]
    names = [entry["composite"]["exr"], entry["composite"]["png"], entry["position"]]
    names += [light["shadow_density"] for light in entry["lights"].values()]
    refused = 0
    for rel in names:
        path = tmp_path / "out" / rel
        files.check_complete(path)
        data = path.read_bytes()
        cut = tmp_path / f"cut{path.suffix}"
        for n in range(0, len(data), max(1, len(data) // 97)):
            cut.write_bytes(data[:n])
            with pytest.raises(files.IncompleteFile):
                files.check_complete(cut)
            refused += 1
        if path.suffix == ".png":        # one flipped bit in the pixel data: a wrong CRC
            flipped = bytearray(data)
            flipped[len(data) // 2] ^= 0x10
            cut.write_bytes(bytes(flipped))
            with pytest.raises(files.IncompleteFile, match="CRC"):
                files.check_complete(cut)
            refused += 1
        with pytest.raises(files.IncompleteFile):   # read_exr refuses it before bpy does
            cut.write_bytes(data[: len(data) // 2])
            render.read_exr(cut)
    happened(f"{len(names)} complete files accepted, {refused} truncated or "
                                "damaged copies refused")


# ----------------------------------------------------------------------- damaged bake.json

@pytest.mark.parametrize("content", ["[]", "\x00\xff not json", '{"format": "softshadow-bake", '
                                     '"settings": {}, "frames": 7}'],
                         ids=["a_list", "garbage", "frames_not_a_list"])
def test_resume_over_a_damaged_bake_json_bakes_again(mods, scene, tmp_path, happened,
                                                     content):
    bake = mods[0]
    scene = sb.one_light_scene(8, 6)
    out = tmp_path / "out"
    out.mkdir()
    (out / "bake.json").write_text(content, encoding="latin-1")
    manifest = bake.bake_scene(scene, out, resume=True, **{**TINY, "resolution": (8, 6)})
    assert [(e["frame"], e["status"]) for e in manifest["frames"]] == [(1, "done")]
    assert json.loads((out / "bake.json").read_text()) == manifest
    happened("ignored, the frame baked again, bake.json rewritten")


# ------------------------------------------------------------------------------ end to end

def test_hard_cases_sample_bakes_end_to_end(mods, tmp_path, capsys, happened):
    bake, _export, render, cli, files = mods
    blend = SAMPLES / "hard_cases.blend"
    before = _digest(blend)
    out = tmp_path / "bake"
    argv = ["bake", str(blend), "-o", str(out), "--engine", "cycles", "--resolution", "32x24",
            "--samples", "4", "--render-samples", "2"]
    assert cli.main(argv) == 0, capsys.readouterr().err
    assert _digest(blend) == before
    manifest = bake.read_manifest(out)
    (entry,) = manifest["frames"]
    assert entry["status"] == "done" and entry["lights"]
    for name in _finals(out):
        files.check_complete(out / name)
    shadowed = []
    for light, files in entry["lights"].items():
        dens = render.read_exr(out / files["shadow_density"])[..., 0]
        assert np.all(np.isfinite(dens)) and dens.min() >= 0.0 and dens.max() <= 1.0
        shadowed.append(f"{light} max {dens.max():.2f}")
    comp = render.read_exr(out / entry["composite"]["exr"])
    assert np.all(np.isfinite(comp))
    happened(f"{len(entry['lights'])} lights, {entry['stats']['primitives']} "
                                f"primitives: densities finite in [0, 1] ({', '.join(shadowed)}), "
                                "composite finite, .blend unchanged")


# ------------------------------------------------------------------------- faults, batch

def test_killed_batch_through_the_launcher_leaves_nothing_half_written(mods, tmp_path, happened):
    """A farm kills ``./softshadow bake`` (the launcher and its bpy child: SIGKILL to the process
    group) in frame 2's composite step; the folder holds frame 1 whole and nothing of frames 2-3
    under a final name; ``--resume`` finishes the range and removes the dead work folder."""
    import subprocess
    import time

    bake, _export, _render, _cli, files = mods
    out = tmp_path / "farm"
    argv = [str(REPO / "softshadow"), "bake", str(SAMPLES / "spheres.blend"), "-o", str(out),
            "--engine", "cycles", "--resolution", "16x12", "--samples", "4",
            "--render-samples", "2", "--frames", "1-3",
            "--blender", "{}.{}".format(*bpy.app.version[:2])]    # this test's Blender
    env = dict(os.environ)          # the harness's own Blender user folders, as for this test
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                            env=env, start_new_session=True)
    killed_at = None
    try:
        for line in proc.stdout:
            if "frame 2: composite" in line:
                killed_at = line.strip()
                os.killpg(proc.pid, signal.SIGKILL)
                break
    finally:
        if proc.poll() is None and killed_at is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    assert killed_at is not None and proc.returncode == -signal.SIGKILL
    deadline = time.monotonic() + 30          # the group's members are gone
    while time.monotonic() < deadline:
        try:
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            break
        time.sleep(0.1)
    manifest = bake.read_manifest(out)
    assert [(e["frame"], e["status"]) for e in manifest["frames"]] == [(1, "done")]
    assert not [p for p in _finals(out) if "_0002" in p or "_0003" in p]
    for name in _finals(out):
        files.check_complete(out / name)
    dead = [p for p in os.listdir(out) if p.startswith(".")]
    res = subprocess.run([*argv, "--resume"], capture_output=True, text=True, env=env,
                         timeout=600)
    assert res.returncode == 0, res.stderr
    assert "frame 1: done before, skipped" in res.stdout
    manifest = bake.read_manifest(out)
    assert [e["status"] for e in manifest["frames"]] == ["done"] * 3
    assert not [p for p in os.listdir(out) if p.startswith(".")]
    happened(f"killed at '{killed_at}': bake.json lists frame 1 done, frames 2-3 have no file "
             f"under a final name, {len(dead)} dead work folder(s); --resume skipped frame 1, "
             "baked 2-3 and removed the dead work")


def test_an_exception_in_the_operator_restores_the_scene(mods, scene, tmp_path, monkeypatch,
                                                         happened):
    from softshadow.operators import compositor

    bake = mods[0]
    scene = sb.one_light_scene(16, 12)
    scene.softshadow.output_dir = str(tmp_path / "op")
    scene.softshadow.render_samples = 2
    before = bake.state_signature(scene)

    def broken(*_args, **_kwargs):
        raise RuntimeError("injected fault in the composite")

    monkeypatch.setattr(compositor, "composite", broken)
    with pytest.raises(RuntimeError, match="injected fault") as info:
        bpy.ops.softshadow.bake()
    assert bake.state_signature(scene) == before
    manifest = bake.read_manifest(tmp_path / "op")
    (entry,) = manifest["frames"]
    assert entry["status"] == "failed" and "injected fault" in entry["error"]
    assert not [p for p in os.listdir(tmp_path / "op") if p.endswith((".exr", ".png"))]
    assert not [p for p in os.listdir(tmp_path / "op") if p.startswith(".")]
    last = str(info.value).strip().splitlines()[-1]
    happened(f"the operator raised ({last}); settings restored, frame marked failed in "
             "bake.json, no image and no temporary left")


def test_resume_bakes_again_a_done_frame_whose_file_was_damaged(mods, scene, tmp_path,
                                                                 happened):
    bake = mods[0]
    scene = sb.one_light_scene(16, 12)
    out = tmp_path / "out"
    opts = {**TINY, "frames": (1, 2)}
    manifest = bake.bake_scene(scene, out, **opts)
    png = out / manifest["frames"][0]["composite"]["png"]
    png.write_bytes(png.read_bytes()[:-20])              # frame 1's PNG lost its end
    kept = out / manifest["frames"][1]["composite"]["exr"]
    stamp = kept.stat().st_mtime_ns
    lines = []
    manifest = bake.bake_scene(scene, out, resume=True, progress=lambda f, t: lines.append(t),
                               **opts)
    assert [e["status"] for e in manifest["frames"]] == ["done", "done"]
    assert "frame 2: done before, skipped" in lines and "frame 1: render" in lines
    assert kept.stat().st_mtime_ns == stamp
    mods[4].check_complete(png)
    happened("frame 1 (a truncated PNG) baked again, frame 2 skipped; the PNG is whole again")


def test_a_killed_bake_not_yet_reaped_counts_as_gone(mods, tmp_path):
    """A SIGKILLed bake's process can stay a zombie for seconds (its new parent reaps it
    later): its work folder is swept all the same, a live bake's folder is kept."""
    import subprocess
    import time

    from softshadow.operators.bake import workdir

    live = subprocess.Popen(["sleep", "30"])
    dead = subprocess.Popen(["sleep", "30"])
    try:
        dead.kill()
        deadline = time.monotonic() + 10
        while (Path(f"/proc/{dead.pid}/stat").read_text().rsplit(")", 1)[-1].split()[0] != "Z"
               and time.monotonic() < deadline):
            time.sleep(0.05)
        for pid in (live.pid, dead.pid):
            (tmp_path / f".softshadow-tmp-{pid}").mkdir()
        assert workdir._pid_alive(live.pid) and not workdir._pid_alive(dead.pid)
        assert workdir.remove_stale_work(tmp_path) == [f".softshadow-tmp-{dead.pid}"]
        assert (tmp_path / f".softshadow-tmp-{live.pid}").is_dir()
    finally:
        live.kill()
        live.wait()
        dead.wait()
