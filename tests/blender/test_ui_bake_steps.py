"""Issue 16 item 4 on real bpy: the UI bake's steps. The evaluation of a 1000-primitive scene
runs in a thread and is polled in short steps (every step's duration recorded through the
step generator and printed); Esc (closing the generator) during the evaluation cancels at
once with the scene restored. The render and the composite are still one step each (printed,
not asserted: see docs/primitives.md)."""

import importlib.util
import time
from pathlib import Path

import numpy as np
import pytest

_spec = importlib.util.spec_from_file_location(
    "scene_builders", Path(__file__).with_name("scene_builders.py"))
sb = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(sb)

STEP_LIMIT_S = 0.2  # the issue's own rule for a step of the UI bake


@pytest.fixture
def bake(addon):
    return addon.operators.bake


def _thousand_primitives():
    scene = sb.base_scene(96, 72)
    sb.add_point_light(scene, "Lamp", (0.3, 0.2, 5.0), radius=0.6)
    scene.softshadow.render_samples = 1
    xs = np.linspace(-3.0, 3.0, 40)
    ys = np.linspace(-2.5, 2.5, 25)
    for i, x in enumerate(xs):
        for j, y in enumerate(ys):
            sb.add_sphere_primitive(scene, f"P{i:02d}_{j:02d}", (x, y, 1.0 + 0.1 * (i % 3)),
                                    0.06)
    assert len([o for o in scene.objects if o.softshadow.kind == "SPHERE"]) == 1000
    return scene


def _timed_steps(steps):
    """[(seconds, text)] of every step of the generator, to its end; and its return value."""
    out = []
    while True:
        t0 = time.perf_counter()
        try:
            _fraction, text = next(steps)
        except StopIteration as stop:
            return out, stop.value
        out.append((time.perf_counter() - t0, text))


def test_the_ui_bake_polls_the_evaluation_in_short_steps(bake, scene, tmp_path):
    scene = _thousand_primitives()
    steps = bake.bake_steps(scene, tmp_path / "ui", frames=(1, 1), evaluate_in_steps=True)
    timed, manifest = _timed_steps(steps)
    for seconds, text in timed:
        print(f"step {seconds * 1000:8.1f} ms  {text}")
    (entry,) = manifest["frames"]
    assert entry["status"] == "done" and entry["stats"]["primitives"] == 1000
    evaluate = [s for s, t in timed if t.endswith(": evaluate")]
    # the first evaluate step holds the render; the others poll the engine's thread
    polls = evaluate[1:]
    assert len(polls) >= 2, "the evaluation was not spread over several steps"
    print(f"evaluation: {len(polls)} polls, longest {max(polls) * 1000:.1f} ms, engine "
          f"{entry['timings_s']['bake']:.2f} s in all; render step {evaluate[0]:.2f} s")
    assert max(polls) < STEP_LIMIT_S


def test_esc_during_the_evaluation_cancels_at_once(bake, scene, tmp_path):
    scene = _thousand_primitives()
    before = bake.state_signature(scene)
    steps = bake.bake_steps(scene, tmp_path / "esc", frames=(1, 1), evaluate_in_steps=True)
    seen = 0
    for _fraction, text in steps:
        if text.endswith(": evaluate"):
            seen += 1
            if seen == 2:  # polling the engine's thread
                break
    assert seen == 2
    t0 = time.perf_counter()
    steps.close()  # what Esc does in the modal operator
    print(f"cancel took {(time.perf_counter() - t0) * 1000:.1f} ms")
    assert bake.state_signature(scene) == before
    manifest = bake.read_manifest(tmp_path / "esc")
    assert not [f for f in manifest["frames"] if f["status"] == "done"]
