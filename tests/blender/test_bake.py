"""The bake pipeline end to end on tiny scenes built here (real bpy; Cycles CPU 32x24, 4 samples;
a few EEVEE bakes). Densities are checked against the engine's evaluate at the written Position
pass, the composite against each light's contribution, and the scene's settings before and
after."""

import importlib.util
import json
import os
from pathlib import Path

import bpy
import numpy as np
import pytest

_spec = importlib.util.spec_from_file_location(
    "scene_builders", Path(__file__).with_name("scene_builders.py"))
sb = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(sb)
_spec = importlib.util.spec_from_file_location(
    "exr_header", Path(__file__).with_name("exr_header.py"))
exr_header = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(exr_header)

MODEL = "physical"


@pytest.fixture
def mods(addon):
    from softshadow.operators import bake, compat, compositor, export, render

    return bake, render, export, compositor, compat


def _user_setup(scene, compat):
    """Settings a user might have that the bake must give back untouched."""
    tree = compat.compositor_tree(scene)
    rl = tree.nodes.new("CompositorNodeRLayers")
    rl.name = "UserRL"
    blur = tree.nodes.new("CompositorNodeBlur")
    blur.name = "UserBlur"
    blur.mute = True
    tree.links.new(rl.outputs["Image"], blur.inputs["Image"])
    vl = scene.view_layers[0]
    vl.lightgroups.add(name="user_group")
    lamp = next(o for o in scene.objects if o.type == "LIGHT")
    lamp.lightgroup = "user_group"
    scene.render.resolution_percentage = 50
    scene.render.resolution_x, scene.render.resolution_y = 2 * sb.WIDTH, 2 * sb.HEIGHT
    scene.frame_current = 3


def _diff(a, b, path=""):
    if isinstance(a, dict) and isinstance(b, dict):
        return [d for k in sorted(set(a) | set(b), key=str)
                for d in _diff(a.get(k), b.get(k), f"{path}/{k}")]
    return [] if a == b else [f"{path}: {a!r} -> {b!r}"]


def _reference(scene, frame, out_dir, entry, export, render, samples):
    """The engine's densities at the frame's written Position pass: {light: (H, W)}."""
    from softshadow.softshadow_addon import evaluate, parse_scene

    current = scene.frame_current
    scene.frame_set(frame)
    desc = export.scene_description(scene)
    scene.frame_set(current)
    pos = render.read_exr(out_dir / entry["position"]).astype(np.float64)
    mask = pos[..., 3] > 0
    normals = None  # the frame's Normal pass, when the bake used one (issue 11)
    if "normal" in entry:
        normals = render.read_exr(out_dir / entry["normal"]).astype(np.float64)[..., :3][mask]
    dens = evaluate(parse_scene(desc), pos[..., :3][mask], model=MODEL, samples=samples,
                    normals=normals)
    out = {}
    for i, light in enumerate(desc["lights"]):
        full = np.zeros(mask.shape)
        full[mask] = dens[i]
        out[light["object"]] = full
    return out


def test_bake_two_lights_densities_and_composite(mods, scene, tmp_path):
    bake, render, export, _, compat = mods
    scene = sb.two_light_scene()
    _user_setup(scene, compat)
    before = bake.state_signature(scene)
    lines = []
    manifest = bake.bake_scene(scene, tmp_path, engine="CYCLES", model=MODEL,
                               resolution=(sb.WIDTH, sb.HEIGHT), frames=(1, 1), aa=1,
                               progress=lambda f, t: lines.append((f, t)))
    assert _diff(before, bake.state_signature(scene)) == []
    assert lines[-1][0] == 1.0 and all(0.0 <= f <= 1.0 for f, _ in lines)

    on_disk = json.loads((tmp_path / "bake.json").read_text())
    assert on_disk == manifest
    assert manifest["format"] == "softshadow-bake"
    assert manifest["version"] == bake.MANIFEST_VERSION
    assert set(manifest["timings_s"]) == {"render", "bake", "composite"}
    assert {"pixels", "evaluations", "primitives", "lights", "skipped"} <= set(manifest["stats"])
    assert manifest["stats"]["pixels"] == sb.WIDTH * sb.HEIGHT
    assert manifest["stats"]["primitives"] == 2 and manifest["stats"]["lights"] == 2
    (entry,) = manifest["frames"]
    assert entry["frame"] == 1 and entry["status"] == "done"
    assert set(entry["lights"]) == {"LampA", "LampB"}
    for rel in [entry["composite"]["exr"], entry["composite"]["png"], entry["position"]] + [
            v["shadow_density"] for v in entry["lights"].values()]:
        assert not os.path.isabs(rel) and (tmp_path / rel).is_file()
    assert not [p for p in os.listdir(tmp_path) if p.startswith(".softshadow-tmp")]

    # each shadow-density image is the engine's evaluate at the frame's Position pass
    ref = _reference(scene, 1, tmp_path, entry, export, render, scene.softshadow.samples)
    dens = {}
    for name, light in entry["lights"].items():
        img = render.read_exr(tmp_path / light["shadow_density"])
        assert img.shape == (sb.HEIGHT, sb.WIDTH, 4)
        dens[name] = img[..., 0].astype(np.float64)
        assert np.abs(dens[name] - ref[name]).max() < 1e-6
        assert dens[name].max() > 0.5                     # each light casts a real shadow

    # composite = combined - sum of strength x contribution x f_sd, per light
    combined = render.read_exr(tmp_path / entry["combined"]).astype(np.float64)[..., :3]
    comp = render.read_exr(tmp_path / entry["composite"]["exr"]).astype(np.float64)[..., :3]
    shade = np.zeros_like(combined)
    for name, light in entry["lights"].items():
        contrib = render.read_exr(tmp_path / light["contribution"]).astype(np.float64)[..., :3]
        shade += light["strength"] * contrib * dens[name][..., None]
    assert entry["lights"]["LampB"]["strength"] == pytest.approx(0.6)
    assert np.abs(comp - (combined - shade)).max() < 1e-4
    unshadowed = np.all([d == 0 for d in dens.values()], axis=0)
    assert unshadowed.any() and np.array_equal(comp[unshadowed], combined[unshadowed])
    darker = shade.sum(axis=-1) > 1e-3
    assert darker.any() and np.all(comp.sum(axis=-1)[darker] < combined.sum(axis=-1)[darker])


def test_frame_range_failure_keeps_done_frames_and_resume_skips_them(mods, scene, tmp_path,
                                                                     monkeypatch):
    bake, render, export, compositor, compat = mods
    scene = sb.one_light_scene(16, 12)
    ball = scene.objects["Ball"]
    for frame, x in ((1, -1.0), (3, 1.0)):
        ball.location.x = x
        ball.keyframe_insert("location", frame=frame)
    _user_setup(scene, compat)
    before = bake.state_signature(scene)
    real = compositor.composite
    calls = []

    def failing(*args, **kwargs):
        calls.append(1)
        if len(calls) == 2:
            raise RuntimeError("injected fault")
        return real(*args, **kwargs)

    monkeypatch.setattr(compositor, "composite", failing)
    opts = {"engine": "CYCLES", "model": MODEL, "resolution": (16, 12), "frames": (1, 3), "aa": 1}
    with pytest.raises(RuntimeError, match="injected fault"):
        bake.bake_scene(scene, tmp_path, **opts)
    assert _diff(before, bake.state_signature(scene)) == []
    manifest = json.loads((tmp_path / "bake.json").read_text())
    status = {e["frame"]: e["status"] for e in manifest["frames"]}
    assert status == {1: "done", 2: "failed"}
    assert "injected fault" in manifest["frames"][1]["error"]
    assert sorted(p for p in os.listdir(tmp_path) if "_0002" in p) == []  # nothing half-written
    assert not [p for p in os.listdir(tmp_path) if p.startswith(".softshadow-tmp")]
    first = tmp_path / manifest["frames"][0]["composite"]["exr"]
    stamp = first.stat().st_mtime_ns

    monkeypatch.setattr(compositor, "composite", real)
    lines = []
    manifest = bake.bake_scene(scene, tmp_path, resume=True, progress=lambda f, t: lines.append(t),
                               **opts)
    assert [e["status"] for e in manifest["frames"]] == ["done"] * 3
    assert first.stat().st_mtime_ns == stamp                       # frame 1 was not redone
    assert any("frame 1: done before, skipped" in t for t in lines)
    assert _diff(before, bake.state_signature(scene)) == []
    # frames differ (the ball moves) and each matches the engine at its own frame
    d1, d3 = (render.read_exr(tmp_path / manifest["frames"][i]["lights"]["Lamp"]
                              ["shadow_density"])[..., 0] for i in (0, 2))
    assert np.abs(d1 - d3).max() > 0.5
    for entry in manifest["frames"]:
        ref = _reference(scene, entry["frame"], tmp_path, entry, export, render,
                         scene.softshadow.samples)
        got = render.read_exr(tmp_path / entry["lights"]["Lamp"]["shadow_density"])[..., 0]
        assert np.abs(got - ref["Lamp"]).max() < 1e-6


def test_an_error_in_the_progress_callback_restores_settings_at_once(mods, scene, tmp_path):
    bake, _, _, _, compat = mods
    scene = sb.one_light_scene(16, 12)
    _user_setup(scene, compat)
    before = bake.state_signature(scene)

    def progress(fraction, text):
        if fraction > 0.2:
            raise RuntimeError("the caller failed")

    with pytest.raises(RuntimeError, match="the caller failed"):
        bake.bake_scene(scene, tmp_path, engine="CYCLES", model=MODEL, resolution=(16, 12),
                        progress=progress)
    # restored before bake_scene returned, not whenever the step generator is collected
    assert _diff(before, bake.state_signature(scene)) == []
    assert not [p for p in os.listdir(tmp_path) if p.startswith(".softshadow-tmp")]


@pytest.mark.parametrize("after_steps", [1, 2, 3])
def test_cancel_restores_settings(mods, scene, tmp_path, after_steps):
    bake, _, _, _, compat = mods
    scene = sb.one_light_scene(16, 12)
    _user_setup(scene, compat)
    before = bake.state_signature(scene)
    steps = []
    with pytest.raises(bake.BakeCancelled):
        bake.bake_scene(scene, tmp_path, engine="CYCLES", model=MODEL, resolution=(16, 12),
                        frames=(1, 2), progress=lambda f, t: steps.append(t),
                        cancel=lambda: len(steps) >= after_steps)
    assert _diff(before, bake.state_signature(scene)) == []
    assert not [p for p in os.listdir(tmp_path) if p.startswith(".softshadow-tmp")]
    assert not [p for p in os.listdir(tmp_path) if p.endswith(".exr")]  # frame 1 unfinished


def test_closing_the_step_generator_mid_frame_cancels_cleanly(mods, scene, tmp_path):
    bake, _, _, _, compat = mods
    scene = sb.one_light_scene(16, 12)
    _user_setup(scene, compat)
    before = bake.state_signature(scene)
    steps = bake.bake_steps(scene, tmp_path, engine="CYCLES", model=MODEL, resolution=(16, 12))
    texts = [next(steps)[1] for _ in range(3)]            # start, render, evaluate
    assert texts[-1].endswith("evaluate")
    assert _diff(before, bake.state_signature(scene)) != []   # mid-bake: settings changed
    steps.close()
    assert _diff(before, bake.state_signature(scene)) == []


def test_the_driver_steps_the_bake_a_step_at_a_time(mods, scene, tmp_path):
    bake, _, _, _, _ = mods
    scene = sb.one_light_scene(16, 12)
    steps = bake.bake_steps(scene, tmp_path, engine="CYCLES", model=MODEL, resolution=(16, 12))
    seen = []
    for _ in range(1 + bake.STEPS_PER_FRAME):  # the start, then render ... done of frame 1
        assert bake.drive(steps, progress=lambda f, t: seen.append((f, t)), count=1) is None
    manifest = bake.drive(steps, progress=lambda f, t: seen.append((f, t)), count=1)
    assert manifest == bake.read_manifest(tmp_path)
    assert [e["status"] for e in manifest["frames"]] == ["done"]
    assert len(seen) == 2 + bake.STEPS_PER_FRAME and seen[-1] == (1.0, "bake finished")
    assert [f for f, _t in seen] == sorted(f for f, _t in seen)


@pytest.mark.parametrize("case, match", [
    ({"resolution": (0, 12)}, "resolution"),
    ({"aa": 0}, "aa"),
    ({"frames": (5, 2)}, "frames"),
    ({"engine": "LUXCORE"}, "engine"),
    ({"model": "nope"}, "model"),
    ({"samples": 0}, "samples"),
])
def test_bad_options_are_refused_and_change_nothing(mods, scene, tmp_path, case, match):
    bake, _, _, _, _ = mods
    scene = sb.one_light_scene(16, 12)
    before = bake.state_signature(scene)
    with pytest.raises(bake.BakeInputError, match=match):
        bake.bake_scene(scene, tmp_path / "out", **case)
    assert _diff(before, bake.state_signature(scene)) == []
    assert not (tmp_path / "out").exists()


def test_too_large_a_bake_is_refused_with_the_limit(mods, scene, tmp_path):
    bake, _, _, _, _ = mods
    scene = sb.one_light_scene(16, 12)
    with pytest.raises(bake.BakeInputError, match=str(bake.MAX_POINTS)):
        bake.bake_scene(scene, tmp_path, resolution=(20000, 20000), aa=bake.MAX_AA)


def test_no_camera_no_light_and_unwritable_folder_are_refused(mods, scene, tmp_path):
    bake, _, _, _, _ = mods
    scene = sb.one_light_scene(16, 12)
    before = bake.state_signature(scene)
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    with pytest.raises(bake.BakeInputError, match="a_file"):
        bake.bake_scene(scene, blocker / "out")
    scene.objects["Lamp"].data.softshadow.enabled = False
    with pytest.raises(bake.BakeInputError, match="no light"):
        bake.bake_scene(scene, tmp_path / "nolight")
    assert not (tmp_path / "nolight").exists()
    assert _diff(before, bake.state_signature(scene)) == []
    scene.camera = None
    with pytest.raises(bake.BakeInputError, match="camera"):
        bake.bake_scene(scene, tmp_path / "nocam")
    assert not (tmp_path / "nocam").exists()


def test_anti_aliasing_filters_a_finer_position_pass(mods, scene, tmp_path):
    """aa 2: positions at 2 x the resolution; each pixel's density is a mean of its 2 x 2
    sub-pixels' (weighted by their light, tests/blender/test_subpixel.py), so it lies within
    theirs, and equals them where they agree."""
    bake, render, export, _, _ = mods
    scene = sb.one_light_scene(16, 12)
    manifest = bake.bake_scene(scene, tmp_path, engine="CYCLES", model=MODEL,
                               resolution=(16, 12), aa=2)
    (entry,) = manifest["frames"]
    pos = render.read_exr(tmp_path / entry["position"])
    assert pos.shape[:2] == (24, 32)                       # k x resolution
    ref = _reference(scene, entry["frame"], tmp_path, entry, export, render,
                     scene.softshadow.samples)["Lamp"]
    got = render.read_exr(tmp_path / entry["lights"]["Lamp"]["shadow_density"])[..., 0]
    assert got.shape == (12, 16)
    blocks = ref.reshape(12, 2, 16, 2).transpose(0, 2, 1, 3).reshape(12, 16, 4)
    lo, hi = blocks.min(axis=-1), blocks.max(axis=-1)
    assert np.all(got >= lo - 1e-6) and np.all(got <= hi + 1e-6)
    same = hi - lo < 1e-9
    assert same.any() and np.abs(got - lo)[same].max() < 1e-6
    assert 0 < ((got > 0.01) & (got < 0.99)).sum()         # fractional edge pixels exist


@pytest.mark.parametrize(("engine", "aa"), [("CYCLES", 1), ("CYCLES", 2), ("EEVEE", 1)])
def test_every_exr_a_bake_writes_is_zip_compressed(mods, scene, tmp_path, engine, aa):
    """The bake's scratch renders are written uncompressed (render.SCRATCH_CODEC); what it
    leaves in its folder, taken from them or written anew, is compressed."""
    bake, _, _, _, _ = mods
    scene = sb.two_light_scene()
    bake.bake_scene(scene, tmp_path, engine=engine, model=MODEL, resolution=(16, 12), aa=aa)
    exrs = sorted(tmp_path.glob("*.exr"))
    assert {p.name.split("_")[0] for p in exrs} >= {"combined", "composite", "light",
                                                      "position", "shadow"}
    assert {p.name: exr_header.exr_compression(p) for p in exrs} == {p.name: "ZIP" for p in exrs}


def test_operator_bakes_synchronously_in_background(mods, scene, tmp_path, capsys):
    bake, _, _, _, _ = mods
    scene = sb.one_light_scene(16, 12)
    scene.softshadow.output_dir = str(tmp_path / "op")
    assert bpy.ops.softshadow.bake() == {"FINISHED"}
    out = capsys.readouterr().out
    assert "softshadow: [100%] bake finished" in out
    manifest = json.loads((tmp_path / "op" / "bake.json").read_text())
    comp = manifest["frames"][0]["composite"]["exr"]
    assert any(Path(bpy.path.abspath(im.filepath)).name == comp for im in bpy.data.images)


def test_eevee_gives_the_same_densities_as_cycles(mods, scene, tmp_path):
    bake, render, _, _, _ = mods
    scene = sb.one_light_scene(16, 12)
    dens = {}
    for engine in ("CYCLES", "EEVEE"):
        out = tmp_path / engine
        manifest = bake.bake_scene(scene, out, engine=engine, model=MODEL, resolution=(16, 12),
                                   render_samples=1)
        entry = manifest["frames"][0]
        assert manifest["settings"]["engine"] == engine and entry["status"] == "done"
        light = entry["lights"]["Lamp"]
        dens[engine] = render.read_exr(out / light["shadow_density"])[..., 0]
        assert (out / entry["composite"]["png"]).is_file()
        combined, contrib, comp = (render.read_exr(out / p)[..., :3].astype(np.float64) for p in
                                   (entry["combined"], light["contribution"],
                                    entry["composite"]["exr"]))
        assert contrib.max() > 0                           # the light-only render saw the lamp
        expected = combined - light["strength"] * contrib * dens[engine][..., None]
        assert np.abs(comp - expected).max() < 1e-4
    assert dens["CYCLES"].max() > 0.5
    assert np.abs(dens["CYCLES"] - dens["EEVEE"]).max() < 0.02


def test_full_disk_mid_range_keeps_finished_frames(mods, scene, tmp_path, monkeypatch):
    import errno

    bake, render, _, _, compat = mods
    scene = sb.one_light_scene(16, 12)
    _user_setup(scene, compat)
    before = bake.state_signature(scene)
    real = render.write_exrs
    calls = []

    def full_disk(*args, **kwargs):
        calls.append(1)
        if len(calls) == 2:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(*args, **kwargs)

    monkeypatch.setattr(render, "write_exrs", full_disk)
    with pytest.raises(OSError, match="No space left"):
        bake.bake_scene(scene, tmp_path, engine="CYCLES", model=MODEL, resolution=(16, 12),
                        frames=(1, 3))
    assert _diff(before, bake.state_signature(scene)) == []
    manifest = bake.read_manifest(tmp_path)
    assert [(e["frame"], e["status"]) for e in manifest["frames"]] == [(1, "done"),
                                                                       (2, "failed")]
    assert "No space left" in manifest["frames"][1]["error"]
    assert not [p for p in os.listdir(tmp_path) if "_0002" in p or "_0003" in p]


_KILLED_BAKE = """
import importlib.util, sys
sys.path.insert(0, {links!r})
import bpy
import softshadow
softshadow.register()
spec = importlib.util.spec_from_file_location("scene_builders", {builders!r})
sb = importlib.util.module_from_spec(spec); spec.loader.exec_module(sb)
bpy.ops.wm.read_homefile(use_empty=True)
scene = sb.one_light_scene(16, 12)
from softshadow.operators import bake
bake.bake_scene(scene, {out!r}, engine="CYCLES", model="physical", resolution=(16, 12),
                frames=(1, 3), progress=lambda f, t: print("STEP", t, flush=True))
"""


def test_killed_bake_leaves_nothing_half_written_and_resumes(mods, tmp_path):
    import signal
    import subprocess
    import sys

    import softshadow

    bake = mods[0]
    out = tmp_path / "out"
    code = _KILLED_BAKE.format(links=str(Path(softshadow.__path__[0]).parent),
                               builders=str(Path(__file__).with_name("scene_builders.py")),
                               out=str(out))
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, text=True)
    try:
        for line in proc.stdout:
            if line.startswith("STEP frame 2: composite"):   # frame 2 half done: kill it
                proc.send_signal(signal.SIGKILL)
                break
    finally:
        proc.wait()
    assert proc.returncode == -signal.SIGKILL
    manifest = bake.read_manifest(out)
    assert [(e["frame"], e["status"]) for e in manifest["frames"]] == [(1, "done")]
    finals = [p for p in os.listdir(out) if not p.startswith(".")]
    assert not [p for p in finals if "_0002" in p or "_0003" in p]
    assert [p for p in os.listdir(out) if p.startswith(".softshadow-tmp-")]  # the dead work
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = sb.one_light_scene(16, 12)
    manifest = bake.bake_scene(scene, out, engine="CYCLES", model=MODEL, resolution=(16, 12),
                               frames=(1, 3), resume=True)
    assert [e["status"] for e in manifest["frames"]] == ["done"] * 3
    assert not [p for p in os.listdir(out) if p.startswith(".softshadow-tmp-")]


def test_nan_and_inf_positions_are_masked_and_reported(mods, scene, tmp_path, monkeypatch):
    bake, render, _, _, _ = mods
    scene = sb.one_light_scene(16, 12)
    real = render.read_exr

    def poisoned(path):
        arr = real(path)
        if Path(path).name.startswith("position"):
            arr[2, 3, 0] = np.nan
            arr[4, 5, 1] = np.inf
        return arr

    monkeypatch.setattr(render, "read_exr", poisoned)
    manifest = bake.bake_scene(scene, tmp_path, engine="CYCLES", model=MODEL,
                               resolution=(16, 12))
    monkeypatch.setattr(render, "read_exr", real)
    (entry,) = manifest["frames"]
    assert {"reason": "non-finite positions", "count": 2} in entry["stats"]["skipped"]
    dens = real(tmp_path / entry["lights"]["Lamp"]["shadow_density"])
    assert np.all(np.isfinite(dens)) and dens[2, 3, 0] == 0 and dens[4, 5, 0] == 0
    pos = real(tmp_path / entry["position"])
    assert pos[2, 3, 3] == 0 and pos[4, 5, 3] == 0                  # not evaluated there


def test_resume_over_split_ranges_lists_every_done_frame(mods, scene, tmp_path):
    bake = mods[0]
    scene = sb.one_light_scene(16, 12)
    opts = {"engine": "CYCLES", "model": MODEL, "resolution": (16, 12)}
    bake.bake_scene(scene, tmp_path, frames=(1, 1), **opts)
    manifest = bake.bake_scene(scene, tmp_path, frames=(2, 2), resume=True, **opts)
    assert [(e["frame"], e["status"]) for e in manifest["frames"]] == [(1, "done"), (2, "done")]
    assert manifest["frame_range"] == [2, 2]
    manifest = bake.bake_scene(scene, tmp_path, frames=(2, 2), **opts)   # no resume: this run
    assert [e["frame"] for e in manifest["frames"]] == [2]


def test_ctrl_c_is_a_cancel_that_keeps_finished_frames(mods, scene, tmp_path, monkeypatch):
    bake, _, _, compositor, compat = mods
    scene = sb.one_light_scene(16, 12)
    _user_setup(scene, compat)
    before = bake.state_signature(scene)
    real = compositor.composite
    calls = []

    def interrupted(*args, **kwargs):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(compositor, "composite", interrupted)
    with pytest.raises(bake.BakeCancelled):
        bake.bake_scene(scene, tmp_path, engine="CYCLES", model=MODEL, resolution=(16, 12),
                        frames=(1, 2))
    assert _diff(before, bake.state_signature(scene)) == []
    manifest = bake.read_manifest(tmp_path)
    assert [(e["frame"], e["status"]) for e in manifest["frames"]] == [(1, "done")]


def test_ctrl_c_while_a_frame_is_put_in_place_lists_it_with_all_its_files(mods, scene,
                                                                         tmp_path, monkeypatch):
    """A real SIGINT that comes while frame 1's files are being renamed into place (the UI's
    Esc sends its child bake one) waits until the frame is listed: bake.json and the folder
    agree, and frame 2 is not begun. Python's own handler is set first, as in a terminal: a
    process started in the background by a shell without job control (``cmd &``) inherits
    SIGINT ignored, and then Ctrl-C rightly does nothing (so the suite, run that way, failed
    here on 4.5 and 5.0 while it passed in the foreground)."""
    import signal

    from softshadow.operators.bake import frame as frame_mod

    bake = mods[0]
    scene = sb.one_light_scene(16, 12)
    real = frame_mod._move_into_place

    def signalled(final, out_dir):
        os.kill(os.getpid(), signal.SIGINT)   # handled at once by Python, unless held
        real(final, out_dir)

    monkeypatch.setattr(frame_mod, "_move_into_place", signalled)
    steps = []
    outer = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(bake.BakeCancelled):
            bake.bake_scene(scene, tmp_path, engine="CYCLES", model=MODEL, resolution=(16, 12),
                            frames=(1, 2), progress=lambda _f, text: steps.append(text))
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # put back
    finally:
        signal.signal(signal.SIGINT, outer)
    manifest = bake.read_manifest(tmp_path)
    (entry,) = manifest["frames"]
    assert (entry["frame"], entry["status"]) == (1, "done")
    assert (tmp_path / entry["composite"]["png"]).is_file()
    assert (tmp_path / entry["lights"]["Lamp"]["shadow_density"]).is_file()
    assert not [p for p in os.listdir(tmp_path) if "_0002" in p or p.startswith(".")]
    assert "frame 2: render" not in steps


def test_a_ctrl_c_that_blender_drops_still_stops_the_batch_bake_at_the_next_step(
        mods, scene, tmp_path, monkeypatch, swallowed_ctrl_c):
    """A KeyboardInterrupt raised inside a callback that Blender calls (the add-on's depsgraph
    handler) is printed and dropped by Blender; the batch bake's ``sigint_noted`` still stops
    it at its next step (stood in for here by a step of frame 1 that swallows the interrupt of
    a real SIGINT)."""
    import signal

    from softshadow.operators.bake import frame as frame_mod
    from softshadow.operators.bake.interrupts import sigint_noted

    bake = mods[0]
    scene = sb.one_light_scene(16, 12)
    real = frame_mod._light_objects

    def dropped(*args, **kwargs):
        swallowed_ctrl_c()
        return real(*args, **kwargs)

    monkeypatch.setattr(frame_mod, "_light_objects", dropped)
    steps = []
    with sigint_noted() as came, pytest.raises(bake.BakeCancelled):
        bake.bake_scene(scene, tmp_path, engine="CYCLES", model=MODEL, resolution=(16, 12),
                        frames=(1, 2), progress=lambda _f, text: steps.append(text),
                        cancel=came)
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # put back
    assert came()
    assert "frame 2: render" not in steps
    assert bake.read_manifest(tmp_path) is None or not bake.done_entries(
        bake.read_manifest(tmp_path))


def test_shadow_of_mesh_casts_no_engine_shadow_during_the_bake(mods, scene, tmp_path):
    bake, render, _, _, _ = mods
    scene = sb.one_light_scene()
    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.6, location=(0.0, 0.0, 1.0))
    mesh = bpy.context.active_object
    ball = scene.objects["Ball"]
    combined = {}
    for use in (True, False):
        ball.softshadow.shadow_of = mesh if use else None
        out = tmp_path / str(use)
        manifest = bake.bake_scene(scene, out, engine="CYCLES", model=MODEL, render_samples=8)
        entry = manifest["frames"][0]
        combined[use] = render.read_exr(out / entry["combined"])[..., :3].sum(axis=-1)
        dens = render.read_exr(out / entry["lights"]["Lamp"]["shadow_density"])[..., 0]
        pos = render.read_exr(out / entry["position"])
        assert mesh.visible_shadow                          # restored after the bake
    umbra_on_floor = (dens > 0.99) & (np.abs(pos[..., 2]) < 1e-3) & (pos[..., 3] > 0)
    assert umbra_on_floor.sum() >= 3
    # with shadow_of the floor in the primitive's umbra is lit in the render (no double shadow)
    assert np.all(combined[True][umbra_on_floor] > 2 * combined[False][umbra_on_floor] + 1e-3)


def test_a_view_of_only_sky_bakes_zero_density(mods, scene, tmp_path):
    bake, render, _, _, _ = mods
    scene = sb.one_light_scene(16, 12)
    scene.camera.rotation_euler = (3.0, 0.0, 0.0)           # looking up, away from the floor
    manifest = bake.bake_scene(scene, tmp_path, engine="CYCLES", model=MODEL,
                               resolution=(16, 12))
    entry = manifest["frames"][0]
    assert entry["stats"]["evaluated"] == 0
    dens = render.read_exr(tmp_path / entry["lights"]["Lamp"]["shadow_density"])[..., 0]
    assert not dens.any()
    comp = render.read_exr(tmp_path / entry["composite"]["exr"])
    assert np.array_equal(comp[..., :3], render.read_exr(tmp_path / entry["combined"])[..., :3])


def _emissive_patch(scene):
    """A small self-lit quad on the floor inside the ball's shadow (Emission shader, white, 2)."""
    mesh = bpy.data.meshes.new("Patch")
    mesh.from_pydata([(-0.6, -0.6, 0.005), (0.3, -0.6, 0.005), (0.3, 0.3, 0.005),
                      (-0.6, 0.3, 0.005)], [], [(0, 1, 2, 3)])
    mat = bpy.data.materials.new("Glow")
    mat.use_nodes = True
    nodes = mat.node_tree.nodes
    for n in list(nodes):
        if n.type != "OUTPUT_MATERIAL":
            nodes.remove(n)
    emit = nodes.new("ShaderNodeEmission")
    emit.inputs["Strength"].default_value = 2.0
    out = next(n for n in nodes if n.type == "OUTPUT_MATERIAL")
    mat.node_tree.links.new(emit.outputs["Emission"], out.inputs["Surface"])
    mesh.materials.append(mat)
    obj = bpy.data.objects.new("Patch", mesh)
    scene.collection.objects.link(obj)
    return obj


def test_eevee_bake_leaves_emission_out_of_the_shadowed_light(mods, scene, tmp_path):
    """EEVEE has no light groups: each light's render alone also holds every emissive surface.
    The bake takes that emission out, so a baked shadow darkens only the light."""
    bake, render, _, _, _ = mods
    scene = sb.one_light_scene(16, 12)
    assert not bake.has_emission(scene)
    _emissive_patch(scene)
    assert bake.has_emission(scene)
    manifest = bake.bake_scene(scene, tmp_path, engine="EEVEE", model=MODEL,
                               resolution=(16, 12), render_samples=1)
    entry = manifest["frames"][0]
    light = entry["lights"]["Lamp"]
    combined, contrib, comp = (render.read_exr(tmp_path / p)[..., :3].astype(np.float64)
                               for p in (entry["combined"], light["contribution"],
                                         entry["composite"]["exr"]))
    dens = render.read_exr(tmp_path / light["shadow_density"])[..., 0]
    emission = combined - contrib                  # what stays when the lamp is gone
    glowing = emission.mean(axis=-1) > 0.5         # the patch's pixels
    assert glowing.any() and (glowing & (dens > 0.5)).any()
    # the lamp's own share on the patch is small next to the patch's glow ...
    assert contrib[glowing].mean() < 0.5 * emission[glowing].mean()
    # ... and the composite keeps the glow where the patch is in the primitive's shadow
    shade = glowing & (dens > 0.5)
    assert np.all(comp[shade] >= emission[shade] - 1e-3)
