"""Issue 12 item 6 on real bpy: compare from the UI. The modal operator ticks a
``compare_operator.ChildCompare`` once per timer tick (a child Blender process runs ``compare``
on a copy of the file); these tests tick it the same way. A tiny comparison (48x36, an 8-spp
truth, one model) finishes, loads its pictures as packed images and leaves the summary the
Compare panel draws; a second run replaces the images instead of adding more; Esc stops the
child and leaves the scene, the images and the disk as before."""

import importlib.util
import os
import tempfile
import time
from pathlib import Path

import bpy
import pytest

_spec = importlib.util.spec_from_file_location(
    "scene_builders", Path(__file__).with_name("scene_builders.py"))
sb = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(sb)

TIMER_S = 0.1       # the modal operator's timer
LIMIT_S = 600       # a stuck child fails the test instead of hanging it
TINY = {"resolution": (48, 36), "reference_spp": 8, "models": ["physical"], "spp": (2,),
        "render_samples": 1}


@pytest.fixture
def ops(addon):
    return addon.operators


def tick_to_end(job, stop_when=None):
    """Tick ``job`` as the modal operator does until it ends: the steps. ``stop_when(step)``
    true: ``job.cancel()`` (Esc) there, once."""
    steps, start = [], time.monotonic()
    while time.monotonic() - start < LIMIT_S:
        step = job.tick()
        if step is None:
            return steps
        steps.append(step)
        if stop_when is not None and not job.cancelled and stop_when(step):
            job.cancel()
        time.sleep(TIMER_S)
    job.close()
    raise AssertionError(f"the comparison did not end in {LIMIT_S} s")


@pytest.fixture(autouse=True)
def private_tmp(tmp_path, monkeypatch):
    """The operator's work folders go to a temporary folder of this test's own, so that
    ``leftovers`` sees only this test's (another test run at the same time shares /tmp)."""
    own = tmp_path / "tmp"
    own.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(own))
    return own


def leftovers() -> list:
    return sorted(p.name for p in Path(tempfile.gettempdir()).glob("softshadow-compare-*"))


def compare_images(ops):
    return sorted(i.name for i in bpy.data.images
                  if i.name.startswith(ops.compare_operator.IMAGE_PREFIX))


def test_compare_from_the_ui_loads_images_and_the_table_and_a_rerun_replaces_them(
        ops, scene, tmp_path, monkeypatch, happened):
    monkeypatch.chdir(tmp_path)
    scene = sb.one_light_scene(48, 36)
    before = ops.bake.state_signature(scene)
    names = sorted(o.name for o in bpy.data.objects)
    old_tmp = leftovers()
    job = ops.compare_operator.ChildCompare(scene, **TINY)
    steps = tick_to_end(job)
    assert [s for s in steps if s[0] < 1.0], "no progress reported while it ran"
    fractions = [f for f, _t in steps]
    assert fractions == sorted(fractions) and max(fractions) <= 1.0
    table = ops.compare_panel.compare_summary()
    assert table["resolution"] == [48, 36] and table["reference_spp"] == 8
    assert table["heading"][:2] == ["Method", "Setting"]
    methods = [(row[0], row[1]) for row in table["rows"]]
    assert methods == [("cycles", "spp=2"), ("bake", "physical aa=1 rs=1")]
    assert all(float(row[3]) >= 0.0 for row in table["rows"])  # shadow RMSE, readable
    first = compare_images(ops)
    prefix = ops.compare_operator.IMAGE_PREFIX
    assert prefix + "side by side" in first and prefix + "accuracy vs time" in first
    assert prefix + "error bake physical aa=1 rs=1" in first
    for name in first:
        img = bpy.data.images[name]
        assert img.packed_file is not None and img.size[0] > 0
    happened(f"48x36, 8-spp truth, physical: {len(steps)} ticks, table {methods}, "
             f"{len(first)} images")
    # the scene is as before; nothing of the run is left on disk
    assert ops.bake.state_signature(scene) == before
    assert sorted(o.name for o in bpy.data.objects) == names
    assert leftovers() == old_tmp and not job.root.exists()
    with pytest.raises(ProcessLookupError):
        os.kill(job.child.pid, 0)
    # a second run, through the operator (scripts: the same child, waited for), with another
    # Cycles count replaces the images: same names, no ".001"
    side = bpy.data.images[prefix + "side by side"]
    assert bpy.ops.softshadow.compare(resolution_percent=100, reference_spp=8,
                                      models={"physical"}, cycles_spp="1",
                                      render_samples=1) == {"FINISHED"}
    second = compare_images(ops)
    assert second == sorted((set(first) - {prefix + "error cycles spp=2"})
                            | {prefix + "error cycles spp=1"})
    assert not [i.name for i in bpy.data.images if i.name.startswith(prefix)
                and i.name[-4:-3] == "." and i.name[-3:].isdigit()]
    assert [row[1] for row in ops.compare_panel.compare_summary()["rows"]][0] == "spp=1"
    assert bpy.data.images.get(prefix + "side by side") is not None
    del side  # the old datablock is gone (removed after its users were remapped)
    assert ops.bake.state_signature(scene) == before and leftovers() == old_tmp


def test_esc_stops_the_comparison_and_leaves_everything_as_before(ops, scene, tmp_path,
                                                                  monkeypatch, happened):
    monkeypatch.chdir(tmp_path)
    scene = sb.one_light_scene(48, 36)
    path = tmp_path / "shot.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    saved = path.stat().st_mtime_ns
    before = ops.bake.state_signature(scene)
    images = sorted(i.name for i in bpy.data.images)
    summary = bpy.context.window_manager.softshadow_compare
    old_tmp = leftovers()
    job = ops.compare_operator.ChildCompare(scene, **TINY)
    # Esc once the child has printed its first line (it has opened the copy)
    with pytest.raises(ops.compare_operator.CompareCancelled):
        tick_to_end(job, stop_when=lambda step: step[0] > 0.0)
    happened(f"Esc mid-compare: child exit {job.child.returncode}")
    assert job.child.returncode is not None
    with pytest.raises(ProcessLookupError):
        os.kill(job.child.pid, 0)
    assert not job.root.exists() and leftovers() == old_tmp
    assert sorted(i.name for i in bpy.data.images) == images
    assert bpy.context.window_manager.softshadow_compare == summary
    assert ops.bake.state_signature(scene) == before and path.stat().st_mtime_ns == saved
    assert not ops.bake.child_bake.running()


def test_the_operator_refuses_bad_options_naming_them(ops, scene):
    with pytest.raises(ops.bake.BakeInputError, match="Cycles Samples"):
        ops.compare_operator.parse_counts("4,x", "Cycles Samples")
    assert ops.compare_operator.parse_counts(" 4, 16 ", "Cycles Samples") == (4, 16)
    assert ops.compare_operator.parse_counts("", "EEVEE Samples") == ()
    scene = sb.one_light_scene(48, 36)
    scene.render.resolution_percentage = 50
    assert ops.compare_operator.compare_resolution(scene, 25) == (8, 8)
    assert bpy.ops.softshadow.compare.poll()


def test_the_compare_panel_is_in_the_sidebar_and_draws_the_operator(ops):
    import ast
    import inspect

    panel = bpy.types.SOFTSHADOW_PT_view3d_compare
    assert (panel.bl_space_type, panel.bl_category, panel.bl_parent_id) == (
        "VIEW_3D", "Soft Shadows", "SOFTSHADOW_PT_view3d")
    drawn = {n.args[0].value for n in ast.walk(ast.parse(inspect.getsource(ops.compare_panel)))
             if isinstance(n, ast.Call) and isinstance(n.func, ast.Attribute)
             and n.func.attr == "operator" and n.args and isinstance(n.args[0], ast.Constant)}
    assert drawn == {"softshadow.compare"} and hasattr(bpy.types, "SOFTSHADOW_OT_compare")
