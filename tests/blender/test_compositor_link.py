"""The bake linked into the scene's own compositor (operators/compositor_link.py), real bpy:
F12 (``render.render(write_still=True)``) and Render Animation give the bake's composite within
1e-3 (Cycles through light groups, EEVEE through the per-light renders), and unlink gives the
user's tree back node for node (nodes, links, values) and every setting the link changed.
Tiny renders: 32x24, 4 samples."""

import importlib.util
from pathlib import Path

import bpy
import numpy as np
import pytest

_spec = importlib.util.spec_from_file_location(
    "scene_builders", Path(__file__).with_name("scene_builders.py"))
sb = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(sb)

TOLERANCE = 1e-3


@pytest.fixture
def mods(addon):
    from softshadow.operators import bake, compat, compositor_link, render

    return bake, compositor_link, render, compat


def f12(scene, render, compat, path, *, animation=False):
    """Render the current frame (or the frame range) through the scene's compositor, as F12
    does, into 32-bit EXRs; returns {frame: (H, W, 4) array}."""
    compat.set_image_format(scene.render.image_settings, "OPEN_EXR", "32", "RGBA")
    if animation:
        scene.render.filepath = str(path) + "_####"
        bpy.ops.render.render(animation=True)
        return {f: render.read_exr(scene.render.frame_path(frame=f))
                for f in range(scene.frame_start, scene.frame_end + 1)}
    scene.render.filepath = str(path)  # a still: the path as given, plus its extension
    bpy.ops.render.render(write_still=True)
    return {scene.frame_current: render.read_exr(str(path) + ".exr")}


def composite_of(render, out_dir, entry):
    return render.read_exr(Path(out_dir) / entry["composite"]["exr"])


def tree_signature(scene, compat):
    """Every node (name, type, label, mute, location, parent, input values) and link of the
    scene's compositor, and the scene settings a link may change, as plain values."""
    tree = compat.scene_compositor(scene)
    nodes, links = {}, []
    if tree is not None:
        for n in tree.nodes:
            values = {}
            for s in n.inputs:
                value = getattr(s, "default_value", None)
                if value is not None:
                    values[s.identifier] = (tuple(value) if hasattr(value, "__len__")
                                            else value)
            nodes[n.name] = (n.bl_idname, n.label, n.mute, tuple(n.location),
                             n.parent.name if n.parent else None, values)
        links = sorted((lk.from_node.name, lk.from_socket.identifier, lk.to_node.name,
                        lk.to_socket.identifier) for lk in tree.links)
    vl = scene.view_layers[0]
    return {"tree": tree.name if tree is not None else None, "nodes": nodes, "links": links,
            "state": compat.compositor_link_state(scene),
            "engine": scene.render.engine, "use_compositing": scene.render.use_compositing,
            "lightgroups": [lg.name for lg in vl.lightgroups],
            "objects": {o.name: (o.visible_shadow, o.visible_camera, o.lightgroup)
                        for o in scene.objects},
            "images": sorted(i.name for i in bpy.data.images)}


def user_tree(scene, compat):
    """A user's compositor: Render Layers -> Glare -> Hue/Saturation -> output, a muted
    Blur fed from the Render Layers too, values off their defaults."""
    tree, _made = compat.linked_compositor_tree(scene)
    for node in list(tree.nodes):
        tree.nodes.remove(node)
    rl = tree.nodes.new("CompositorNodeRLayers")
    rl.name = "UserRL"
    glare = tree.nodes.new("CompositorNodeGlare")
    glare.name, glare.location = "UserGlare", (300, 0)
    hue = tree.nodes.new("CompositorNodeHueSat")
    hue.name, hue.location = "UserHue", (600, 0)
    blur = tree.nodes.new("CompositorNodeBlur")
    blur.name, blur.mute = "UserBlur", True
    tree.links.new(rl.outputs["Image"], glare.inputs["Image"])
    tree.links.new(glare.outputs["Image"], hue.inputs["Image"])
    tree.links.new(rl.outputs["Image"], blur.inputs["Image"])
    socket, _nodes, _iface = compat.compositor_output_socket(tree)
    tree.links.new(hue.outputs["Image"], socket)
    for s in hue.inputs:
        if s.name == "Saturation" and hasattr(s, "default_value"):
            s.default_value = 1.3
    return tree


@pytest.mark.parametrize("engine", ["CYCLES", "EEVEE"])
def test_f12_through_the_linked_compositor_gives_the_bakes_composite(mods, scene, tmp_path,
                                                                     engine):
    bake, link, render, compat = mods
    scene = sb.two_light_scene()
    scene.render.engine = compat.render_engine_id(engine)
    manifest = bake.bake_scene(scene, tmp_path / "bake", engine=engine, model="physical",
                               render_samples=4)
    entry = manifest["frames"][0]
    link.link(scene, tmp_path / "bake", bake.read_manifest(tmp_path / "bake"))
    assert link.is_linked(scene)
    image = f12(scene, render, compat, tmp_path / "f12")[scene.frame_current]
    expected = composite_of(render, tmp_path / "bake", entry)
    assert image.shape == expected.shape
    assert np.abs(image - expected).max() <= TOLERANCE
    # the shadows are really there: the render without the link is brighter somewhere
    link.unlink(scene)
    plain = f12(scene, render, compat, tmp_path / "plain")[scene.frame_current]
    assert (plain[..., :3] - image[..., :3]).max() > 0.01


def test_render_animation_reads_each_frames_densities(mods, scene, tmp_path):
    bake, link, render, compat = mods
    scene = sb.one_light_scene()
    ball = scene.objects["Ball"]
    for frame, x in ((2, -1.0), (4, 1.0)):  # a range not starting at 1: file F for frame F
        ball.location.x = x
        ball.keyframe_insert("location", frame=frame)
    scene.frame_start, scene.frame_end = 2, 4
    manifest = bake.bake_scene(scene, tmp_path / "bake", engine="CYCLES", model="physical",
                               frames=(2, 4), render_samples=4)
    link.link(scene, tmp_path / "bake", manifest)
    images = f12(scene, render, compat, tmp_path / "anim", animation=True)
    composites = [composite_of(render, tmp_path / "bake", e) for e in manifest["frames"]]
    for (frame, image), expected in zip(sorted(images.items()), composites, strict=True):
        assert np.abs(image - expected).max() <= TOLERANCE, frame
    assert np.abs(composites[0] - composites[2]).max() > 0.01  # the frames really differ
    # after the baked range: the last baked frame's densities (the ball stays at frame 4's
    # place); before it, no file is found and the frame renders without the baked shadows
    scene.frame_set(6)
    image = f12(scene, render, compat, tmp_path / "after")[6]
    assert np.abs(image - composites[2]).max() <= TOLERANCE
    scene.frame_set(1)
    before = f12(scene, render, compat, tmp_path / "before")[1]
    lamp = scene.objects["Lamp"].data
    assert lamp.cycles.use_multiple_importance_sampling is False  # light-sampled, as baked
    link.unlink(scene)
    assert lamp.cycles.use_multiple_importance_sampling is True   # the user's setting back
    lamp.cycles.use_multiple_importance_sampling = False  # the same light sampling as linked
    plain = f12(scene, render, compat, tmp_path / "plain")[1]
    assert np.abs(before - plain).max() <= TOLERANCE


def test_unlink_restores_the_users_tree_node_for_node(mods, scene, tmp_path):
    bake, link, render, compat = mods
    scene = sb.one_light_scene()
    user_tree(scene, compat)
    lamp = scene.objects["Lamp"]
    scene.view_layers[0].lightgroups.add(name="user_group")
    lamp.lightgroup = "user_group"
    manifest = bake.bake_scene(scene, tmp_path / "bake", engine="CYCLES", model="physical")
    before = tree_signature(scene, compat)
    link.link(scene, tmp_path / "bake", manifest)
    linked = tree_signature(scene, compat)
    assert linked != before
    tree = compat.scene_compositor(scene)
    group_node = next(n for n in tree.nodes if n.bl_idname == "CompositorNodeGroup")
    # the group sits between the Render Layers' Image and both of its users
    fed = {lk.to_node.name for lk in tree.links if lk.from_node == group_node}
    assert fed == {"UserGlare", "UserBlur"}
    assert lamp.lightgroup.startswith(link.LIGHTGROUP_PREFIX)
    assert link.unlink(scene) is True
    assert tree_signature(scene, compat) == before
    assert link.unlink(scene) is False  # nothing left to undo


def test_link_and_unlink_without_a_compositor_of_the_users(mods, scene, tmp_path):
    """4.x: no node tree (use_nodes off); 5.0: no compositing node group: link makes one, and
    unlink takes it away again."""
    bake, link, render, compat = mods
    scene = sb.one_light_scene()
    manifest = bake.bake_scene(scene, tmp_path / "bake", engine="CYCLES", model="physical",
                               render_samples=4)
    before = tree_signature(scene, compat)
    link.link(scene, tmp_path / "bake", manifest)
    assert compat.scene_compositor(scene) is not None
    image = f12(scene, render, compat, tmp_path / "f12")[scene.frame_current]
    expected = composite_of(render, tmp_path / "bake", manifest["frames"][0])
    assert np.abs(image - expected).max() <= TOLERANCE
    link.unlink(scene)
    assert tree_signature(scene, compat) == before


def test_link_refuses_what_it_cannot_match_and_changes_nothing(mods, scene, tmp_path):
    bake, link, render, compat = mods
    scene = sb.one_light_scene()
    manifest = bake.bake_scene(scene, tmp_path / "bake", engine="CYCLES", model="physical")
    before = tree_signature(scene, compat)
    scene.render.resolution_percentage = 50
    with pytest.raises(link.LinkError, match="baked at 32x24"):
        link.link(scene, tmp_path / "bake", manifest)
    scene.render.resolution_percentage = 100
    with pytest.raises(link.LinkError, match="no readable bake.json"):
        link.link(scene, tmp_path / "empty", None)
    scene.objects["Lamp"].name = "Renamed"
    with pytest.raises(link.LinkError, match="baked light 'Lamp'"):
        link.link(scene, tmp_path / "bake", manifest)
    scene.objects["Renamed"].name = "Lamp"
    assert tree_signature(scene, compat) == before and not link.is_linked(scene)


def test_link_and_unlink_operators_on_an_existing_bake_folder(mods, scene, tmp_path):
    bake, link, render, compat = mods
    scene = sb.one_light_scene()
    bake.bake_scene(scene, tmp_path / "bake", engine="CYCLES", model="physical")
    before = tree_signature(scene, compat)
    with pytest.raises(RuntimeError, match="not linked"):
        bpy.ops.softshadow.unlink_compositor()
    with pytest.raises(RuntimeError, match="no readable bake.json"):
        bpy.ops.softshadow.link_compositor(directory=str(tmp_path / "nothing"))
    scene.softshadow.output_dir = str(tmp_path / "bake")
    assert bpy.ops.softshadow.link_compositor() == {"FINISHED"}  # the scene's output folder
    assert link.record_of(scene)["directory"] == str((tmp_path / "bake").resolve())
    assert bpy.ops.softshadow.unlink_compositor() == {"FINISHED"}
    assert tree_signature(scene, compat) == before


@pytest.mark.parametrize("on", [True, False])
def test_the_ui_bake_links_the_compositor_when_its_setting_is_on(mods, scene, tmp_path, on):
    bake, link, render, compat = mods
    scene = sb.one_light_scene(16, 12)
    scene.softshadow.output_dir = str(tmp_path / "op")
    assert type(scene.softshadow).bl_rna.properties["link_compositor"].default is True
    scene.softshadow.link_compositor = on
    scene.softshadow.passes_only = True  # a data-pass bake: no composite of its own
    assert bpy.ops.softshadow.bake() == {"FINISHED"}
    assert link.is_linked(scene) is on
    if on:
        assert link.record_of(scene)["directory"] == str((tmp_path / "op").resolve())
