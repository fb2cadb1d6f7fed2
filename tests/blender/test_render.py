"""Render passes, EXR reading and writing, the Soft Shadows node group (real bpy, tiny Cycles)."""

import importlib.util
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
exr_compression = exr_header.exr_compression


@pytest.fixture
def mods(addon):
    ops = addon.operators
    from softshadow.operators import compat, compositor, render

    return ops, render, compositor, compat


def _cycles_passes(render, scene, tmp_path):
    vl = scene.view_layers[0]
    render.enable_passes(vl, position=True, depth=True)
    return render.render_passes(scene, tmp_path / "r", [render.POSITION, render.DEPTH,
                                                        render.IMAGE])


def test_render_passes_are_read_back_as_float_images(mods, scene, tmp_path):
    _, render, _, _ = mods
    scene = sb.one_light_scene()
    files = _cycles_passes(render, scene, tmp_path)
    pos = render.read_exr(files["position"])
    depth = render.read_exr(files["depth"])[..., 0]
    assert pos.shape == (sb.HEIGHT, sb.WIDTH, 4) and pos.dtype == np.float32
    mask = render.foreground_mask(depth, scene.camera, pos[..., :3])
    # the floor fills the lower part of the view; the top rows (row 0 = bottom) see the sky
    assert mask[0].all() and not mask[-1].all()
    assert np.abs(pos[..., 2][mask]).max() < 1e-4          # every hit is on the floor z = 0
    assert np.all(depth[~mask] > 1e9)                      # Cycles background depth 1e10


def test_kept_passes_are_zip_compressed_and_scratch_passes_uncompressed(mods, scene, tmp_path):
    """Scratch files (read back once and deleted) skip ZIP's cost; kept ones stay small."""
    _, render, _, _ = mods
    scene = sb.one_light_scene()
    render.enable_passes(scene.view_layers[0], position=True, depth=True)
    files = render.render_passes(scene, tmp_path / "r", [render.POSITION, render.DEPTH,
                                                         render.IMAGE], kept={"image"})
    assert exr_compression(files["image"]) == "ZIP"
    assert exr_compression(files["position"]) == exr_compression(files["depth"]) == "NONE"
    scratch = render.read_exr(files["position"])
    files = render.render_passes(scene, tmp_path / "k", [render.POSITION],
                                 kept={"position"})
    assert exr_compression(files["position"]) == "ZIP"
    assert np.array_equal(render.read_exr(files["position"]), scratch)   # both lossless
    written = render.write_exrs(scene, tmp_path / "w", {"density": np.zeros((4, 6))})
    assert exr_compression(written["density"]) == "ZIP"


@pytest.mark.parametrize("camera", ["PERSP", "PERSP_SHIFT", "ORTHO"])
def test_positions_rebuilt_from_depth_match_the_position_pass(mods, scene, tmp_path, camera):
    _, render, _, _ = mods
    scene = sb.one_light_scene()
    cam = scene.camera.data
    if camera == "PERSP_SHIFT":
        cam.shift_x, cam.shift_y = 0.1, -0.05
    elif camera == "ORTHO":
        cam.type, cam.ortho_scale = "ORTHO", 8.0
    files = _cycles_passes(render, scene, tmp_path)
    pos = render.read_exr(files["position"])[..., :3].astype(np.float64)
    depth = render.read_exr(files["depth"])[..., 0]
    mask = render.foreground_mask(depth, scene.camera, pos)
    rebuilt = render.positions_from_depth(scene, scene.camera, depth)
    assert np.abs(rebuilt - pos)[mask].max() < 1e-3
    dx, dy = render.sample_offset(scene, scene.camera, pos, mask)
    assert abs(dx) < 0.01 and abs(dy) < 0.01             # Cycles samples pixel centres


def test_write_exrs_round_trips_exactly_and_leaves_nothing(mods, scene, tmp_path):
    _, render, _, compat = mods
    scene = sb.base_scene()
    rng = np.random.default_rng(3)
    grey = rng.random((sb.HEIGHT, sb.WIDTH)).astype(np.float32)
    rgb = (rng.random((sb.HEIGHT, sb.WIDTH, 3)) * 20 - 10).astype(np.float32)
    images_before = {im.name for im in bpy.data.images}
    files = render.write_exrs(scene, tmp_path, {"grey": grey, "rgb": rgb})
    back = render.read_exr(files["grey"])
    assert np.array_equal(back[..., 0], grey) and np.array_equal(back[..., 2], grey)
    assert np.array_equal(render.read_exr(files["rgb"])[..., :3], rgb)
    left = {im.name for im in bpy.data.images
            if im.type not in ("RENDER_RESULT", "COMPOSITING")} - images_before
    assert left == set()                                   # only Blender's own result images


def test_isolated_compositor_keeps_the_users_nodes(mods, scene, tmp_path):
    _, render, _, compat = mods
    scene = sb.one_light_scene()
    tree = compat.compositor_tree(scene)
    blur = tree.nodes.new("CompositorNodeBlur")
    blur.name = "UserBlur"
    rl = tree.nodes.new("CompositorNodeRLayers")
    rl.name = "UserRL"
    tree.links.new(rl.outputs["Image"], blur.inputs["Image"])
    before = sorted((n.name, n.mute) for n in tree.nodes)
    links = len(tree.links)
    _cycles_passes(render, scene, tmp_path)
    assert sorted((n.name, n.mute) for n in tree.nodes) == before
    assert len(tree.links) == links


def test_soft_shadows_group_composites_each_light(mods, scene, tmp_path):
    _, render, compositor, _ = mods
    scene = sb.base_scene()
    rng = np.random.default_rng(1)
    h, w = sb.HEIGHT, sb.WIDTH
    combined = rng.random((h, w, 4)).astype(np.float32) * 2
    combined[..., 3] = rng.random((h, w))
    c1, c2 = (rng.random((2, h, w, 4)) * 0.5).astype(np.float32)
    d1, d2 = rng.random((2, h, w)).astype(np.float32)
    exr, png = compositor.composite(scene, tmp_path, combined, [
        {"name": "A", "contribution": c1, "density": d1, "strength": 1.0},
        {"name": "B.001 x", "contribution": c2, "density": d2, "strength": 0.6}],
        compose="nodes")  # the node group itself (the bake composes in numpy by default)
    out = render.read_exr(exr)
    expected = combined[..., :3] - c1[..., :3] * d1[..., None] - 0.6 * c2[..., :3] * d2[..., None]
    assert np.abs(out[..., :3] - expected).max() < 1e-5
    assert np.abs(out[..., 3] - combined[..., 3]).max() < 1e-6
    assert png.suffix == ".png" and png.stat().st_size > 0
    group = bpy.data.node_groups[compositor.GROUP_NAME]
    names = [s.name for s in group.interface.items_tree if s.in_out == "INPUT"]
    assert names == ["Image", "A Light", "A Density", "A Strength",
                     "B.001 x Light", "B.001 x Density", "B.001 x Strength"]


def test_box_filter_averages_blocks(mods):
    _, render, _, _ = mods
    a = np.arange(16, dtype=float).reshape(4, 4)
    assert np.array_equal(render.box_filter(a, 2), [[2.5, 4.5], [10.5, 12.5]])
    assert render.box_filter(a, 1) is a


def test_effective_resolution_applies_the_percentage_rounding_down(mods, scene):
    _, render, _, _ = mods
    r = scene.render
    r.resolution_x, r.resolution_y, r.resolution_percentage = 101, 75, 50
    assert render.effective_resolution(scene) == (50, 37)
    r.resolution_percentage = 1
    assert render.effective_resolution(scene) == (1, 0)


def test_light_groups_put_each_light_alone_in_its_group(mods, scene):
    _, render, _, _ = mods
    scene = sb.one_light_scene()
    second = bpy.data.objects.new("Second", bpy.data.lights.new("Second", "POINT"))
    scene.collection.objects.link(second)
    lights = [o for o in scene.objects if o.type == "LIGHT"]
    vl = scene.view_layers[0]
    names = render.add_light_groups(vl, lights, "test_")
    assert names == [f"test_{i}" for i in range(len(lights))]
    assert [o.lightgroup for o in lights] == names
    assert render.add_light_groups(vl, lights, "test_") == names   # made once
    assert sorted(lg.name for lg in vl.lightgroups) == names
