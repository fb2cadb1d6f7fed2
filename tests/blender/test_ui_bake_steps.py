"""Issue 16 item 4 on real bpy: the UI bake's ticks. The UI bake runs in a child process
(``bake/child_bake.py``); the modal operator calls ``ChildBake.tick()`` once per timer tick, and
these tests do the same (with the operator's 0.05 s timer between ticks), timing every tick.
On the 1000-primitive scene no tick is over the issue's 0.2 s (each one saves the copy, starts
the process, polls it or loads the results); Esc (``cancel()``) mid-bake stops the child, keeps
its finished frames, and neither the scene nor the output folder keeps anything of the copy."""

import importlib.util
import os
import re
import time
from pathlib import Path

import bpy
import numpy as np
import pytest

_spec = importlib.util.spec_from_file_location(
    "scene_builders", Path(__file__).with_name("scene_builders.py"))
sb = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(sb)

TICK_LIMIT_S = 0.2  # the issue's own rule for a step of the UI bake
TIMER_S = 0.05      # the modal operator's timer
BAKE_LIMIT_S = 600  # a stuck child fails the test instead of hanging it


def thousand_primitives(width=96, height=72):
    scene = sb.base_scene(width, height)
    sb.add_point_light(scene, "Lamp", (0.3, 0.2, 5.0), radius=0.6)
    xs = np.linspace(-3.0, 3.0, 40)
    ys = np.linspace(-2.5, 2.5, 25)
    for i, x in enumerate(xs):
        for j, y in enumerate(ys):
            sb.add_sphere_primitive(scene, f"P{i:02d}_{j:02d}", (x, y, 1.0 + 0.1 * (i % 3)),
                                    0.06)
    assert len([o for o in scene.objects if o.softshadow.kind == "SPHERE"]) == 1000
    return scene


def timed_ticks(job, stop_when=None):
    """Tick ``job`` as the modal operator does, to its end: [(seconds, phase, progress)].
    ``stop_when(progress)`` true: ``job.cancel()`` (Esc) there, once. Exceptions of the bake
    propagate with the ticks so far as ``exc.ticks``."""
    ticks, start = [], time.monotonic()
    while time.monotonic() - start < BAKE_LIMIT_S:
        phase = job.phase
        t0 = time.perf_counter()
        try:
            step = job.tick()
        except Exception as exc:
            ticks.append((time.perf_counter() - t0, phase, None))
            exc.ticks = ticks
            raise
        ticks.append((time.perf_counter() - t0, phase, step))
        if step is None:
            return ticks
        if stop_when is not None and not job.cancelled and stop_when(step):
            job.cancel()
        time.sleep(TIMER_S)
    job.close()
    raise AssertionError(f"the UI bake did not end in {BAKE_LIMIT_S} s")


def print_ticks(ticks) -> str:
    """Print the longest tick of each phase; returns the one-line summary."""
    seconds = [s for s, _phase, _step in ticks]
    for phase in dict.fromkeys(p for _s, p, _step in ticks):
        mine = [s for s, p, _step in ticks if p == phase]
        print(f"{phase:6s}: {len(mine):4d} tick(s), longest {max(mine) * 1000:7.1f} ms")
    line = f"{len(ticks)} ticks, longest {max(seconds) * 1000:.1f} ms"
    print(line)
    return line


def test_every_tick_of_a_ui_bake_of_1000_primitives_is_short(bake, child_bake, scene,
                                                             tmp_path, monkeypatch, happened):
    monkeypatch.chdir(tmp_path)  # an unsaved file: '//' is the working folder
    scene = thousand_primitives()
    bpy.context.view_layer.update()  # as in the UI, where every redraw evaluates the edits
    before = bake.state_signature(scene)
    names = sorted(o.name for o in bpy.data.objects)
    job = child_bake.ChildBake(scene, "//softshadow/", frames=(1, 1), render_samples=1)
    assert job.out_dir == (tmp_path / "softshadow").resolve()
    ticks = timed_ticks(job)
    happened(f"96x72, 1 frame: {print_ticks(ticks)}")
    (entry,) = job.manifest["frames"]
    assert entry["status"] == "done" and entry["stats"]["primitives"] == 1000
    assert [p for _s, p, _step in ticks][:2] == ["copy", "start"]
    assert sum(p == "run" for _s, p, _step in ticks) >= 10, "the bake was not polled"
    assert max(s for s, _p, _step in ticks) < TICK_LIMIT_S
    assert job.manifest["source"]["blend_path"] is None  # the user's file: unsaved
    assert bake.state_signature(scene) == before
    assert sorted(o.name for o in bpy.data.objects) == names
    assert not list(job.out_dir.glob(".softshadow-*")), "work folders left in the output"
    assert bpy.data.images.get(entry["composite"]["exr"]) is not None  # the result loaded


LAST = 6  # the Esc test's frames 1-LAST: the child runs on for some frames after Esc is due


def test_esc_mid_bake_stops_the_child_and_keeps_its_finished_frames(bake, child_bake, scene,
                                                                   tmp_path, happened):
    scene = sb.one_light_scene()
    path = tmp_path / "shot.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    saved = path.stat().st_mtime_ns
    before = bake.state_signature(scene)
    job = child_bake.ChildBake(scene, tmp_path / "out", frames=(1, LAST), render_samples=1)
    # Esc at the first progress line of frame 2 or later (frame 1 is then done and listed in
    # bake.json). A tick reads only the child's last line, so a parent that a loaded machine
    # holds back for a frame skips that frame's lines: a test that waited for 'frame 2:' alone
    # missed it and saw the bake finish (5 of 20 runs beside another bake)
    at = []

    def esc_when(step):
        m = re.match(r"frame (\d+):", step[1])
        if m and int(m.group(1)) >= 2:
            at.append(int(m.group(1)))
        return bool(at)

    with pytest.raises(bake.BakeCancelled) as caught:
        timed_ticks(job, stop_when=esc_when)
    ticks = caught.value.ticks
    manifest = bake.read_manifest(tmp_path / "out")
    done = [f["frame"] for f in bake.done_entries(manifest)]
    happened(f"Esc in frame {at[0]} of 1-{LAST}: child exit {job.child.returncode}, frames "
             f"{done} kept; {print_ticks(ticks)}")
    assert job.child.returncode == child_bake.CANCELLED  # SIGINT: it stopped by itself
    # Esc reaches the child in frame at[0] or a little later; a frame that was being put in
    # place when it came is finished and listed (its renames and bake.json hold Ctrl-C), any
    # other has none of its files in place: the finished frames are the first ones, the
    # folder always agrees with bake.json, and the bake did not run to its end
    assert done == list(range(1, len(done) + 1)) and at[0] - 1 <= len(done) < LAST
    assert manifest["source"]["blend_path"] == str(path.resolve())
    assert manifest["blend_file"] == "shot.blend"
    assert sorted((tmp_path / "out").glob("composite_*.png")) == [
        tmp_path / "out" / f"composite_{frame:04d}.png" for frame in done]
    assert not job.work.exists() and not list((tmp_path / "out").glob(".softshadow-*"))
    with pytest.raises(ProcessLookupError):
        os.kill(job.child.pid, 0)
    assert bake.state_signature(scene) == before and path.stat().st_mtime_ns == saved
