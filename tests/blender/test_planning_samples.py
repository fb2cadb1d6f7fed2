"""Planning and culling never change a result on the sample scenes (the planner's contract).

For each sample: the engine's view of the scene (the export), evaluated at the positions of a
tiny bake's Position pass and at points scattered around every primitive (so that every
primitive's penumbra is probed, not only the few in view), with planning on and off."""

from pathlib import Path

import bpy
import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
SAMPLES = REPO / "sample_blends"
NAMES = ("spheres", "stick_figure", "canopy", "blends", "crowd", "hard_cases")
MODELS = ("paper", "exact_tangent", "smooth", "physical", "reference")


def _points(addon, name, tmp_path):
    bpy.ops.wm.open_mainfile(filepath=str(SAMPLES / f"{name}.blend"), load_ui=False,
                             use_scripts=False)
    scene = bpy.context.scene
    ops = addon.operators
    desc = ops.export.scene_description(scene, bpy.context.evaluated_depsgraph_get())
    report = ops.bake.bake_scene(scene, tmp_path, engine="CYCLES", resolution=(24, 18),
                                 render_samples=1)
    pos = ops.render.read_exr(tmp_path / report["frames"][0]["position"])
    seen = pos[pos[..., 3] > 0.5][:, :3]
    rng = np.random.default_rng(11)
    around = []
    for entry in desc["primitives"]:
        keys = {"sphere": ("center",), "segment": ("p", "q")}.get(entry["type"])
        pts = np.asarray([entry[k] for k in keys] if keys else entry["vertices"], dtype=float)
        radii = np.ravel([entry[k] for k in ("radius", "radius_p", "radius_q", "radii")
                          if k in entry]).astype(float)
        size = float(np.ptp(pts, axis=0).max()) + 4.0 * float(radii.max())
        around.append(pts.mean(axis=0) + rng.normal(0.0, size, (6, 3)))
    return desc, np.concatenate([seen] + around)


@pytest.mark.parametrize("name", NAMES)
def test_planned_equals_naive_on_every_sample(addon, tmp_path, name):
    from softshadow import softshadow_addon as engine

    desc, points = _points(addon, name, tmp_path)
    scene = engine.parse_scene(desc)
    assert len(points) > 0
    for model in MODELS:
        planned = engine.evaluate(scene, points, model=model, samples=16, plan=True)
        naive = engine.evaluate(scene, points, model=model, samples=16, plan=False)
        assert np.abs(planned - naive).max() <= 1e-6, (name, model)
