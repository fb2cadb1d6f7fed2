"""The world's export (issue 15): a uniform Background colour read exactly into the engine's
``world`` block, an Equirectangular Environment Texture projected into SH (its image packed,
on disk, 8-bit or float; the direction convention checked by a Cycles render), other node
setups refused naming the node (real bpy)."""

import math

import bpy
import numpy as np
import pytest


@pytest.fixture
def export(addon):
    return addon.operators.export


def _world(scene, colour=(0.2, 0.4, 0.8), strength=1.5):
    world = bpy.data.worlds.new("Sky")
    scene.world = world
    world.color = (0.1, 0.1, 0.1)
    if bpy.app.version < (5, 0):              # 5.0 always renders with the node tree
        world.use_nodes = True
    tree = world.node_tree
    if tree is None:
        pytest.skip("this Blender makes no world node tree")
    bg = next(n for n in tree.nodes if n.type == "BACKGROUND")
    bg.inputs["Color"].default_value = (*colour, 1.0)
    bg.inputs["Strength"].default_value = strength
    return world, bg


def _describe(export, scene):
    bpy.context.view_layer.update()
    return export.scene_description(scene, bpy.context.evaluated_depsgraph_get(),
                                    require_lights=False, with_world=True)


def test_a_background_colour_is_read_exactly(export, scene):
    from softshadow.softshadow_addon import parse_scene

    _world(scene)
    block = _describe(export, scene)["world"]
    assert block["type"] == "uniform" and block["version"] == 1
    assert block["color"] == pytest.approx([0.2, 0.4, 0.8], abs=1e-7)
    assert block["strength"] == pytest.approx(1.5)
    assert parse_scene(_describe(export, scene)).world.strength == pytest.approx(1.5)


def test_without_the_keyword_or_a_world_nothing_changes(export, scene):
    scene.world = None
    assert "world" not in _describe(export, scene)
    _world(scene)
    bpy.context.view_layer.update()
    desc = export.scene_description(scene, bpy.context.evaluated_depsgraph_get(),
                                    require_lights=False)
    assert "world" not in desc


def test_an_unlinked_surface_is_a_black_world(export, scene):
    world, bg = _world(scene)
    out = next(n for n in world.node_tree.nodes if n.type == "OUTPUT_WORLD")
    for link in list(out.inputs["Surface"].links):
        world.node_tree.links.remove(link)
    assert _describe(export, scene)["world"]["strength"] == 0.0


def _image(name, pixels, float_buffer=True):
    """A generated image holding ``pixels`` (H, W, 3|4), row 0 at the bottom (Image.pixels)."""
    height, width = pixels.shape[:2]
    rgba = np.ones((height, width, 4), dtype=np.float32)
    rgba[..., :pixels.shape[2]] = pixels
    image = bpy.data.images.new(name, width, height, float_buffer=float_buffer, alpha=False)
    image.pixels.foreach_set(rgba.ravel())
    return image


def _sky_pixels(height=32, width=64):
    """A smooth sky: brighter and bluer up, a warm lobe towards +X+Z, a dim ground."""
    from softshadow.softshadow_addon.world_project import equirect_directions

    w = equirect_directions(height, width)
    up = np.clip(w[..., 2], -1, 1)[..., None]
    sun = np.maximum(w @ np.array([0.6, 0.0, 0.8]), 0.0)[..., None] ** 2
    return (0.3 + 0.2 * up) * np.array([0.6, 0.8, 1.0]) + sun * np.array([1.0, 0.7, 0.4])


def _environment(scene, pixels=None, strength=2.0, image=None):
    world, bg = _world(scene, strength=strength)
    env = world.node_tree.nodes.new("ShaderNodeTexEnvironment")
    env.name = "HDRI"
    env.image = image if image is not None else _image("Sky.hdr", _sky_pixels()
                                                       if pixels is None else pixels)
    world.node_tree.links.new(env.outputs["Color"], bg.inputs["Color"])
    return world, bg, env


def _expected(pixels, strength):
    from softshadow.softshadow_addon.world_project import project_equirect

    return project_equirect(pixels.astype(np.float32), order=3, strength=strength)


def test_an_environment_texture_is_projected_into_sh(export, scene):
    from softshadow.softshadow_addon import parse_scene

    pixels = _sky_pixels()
    _environment(scene, pixels, strength=2.0)
    block = _describe(export, scene)["world"]
    expected = _expected(pixels, 2.0).block
    assert block["type"] == "sh" and block["order"] == 3 and block["version"] == 1
    assert block["strength"] == pytest.approx(2.0)
    assert np.array(block["coefficients"]) == pytest.approx(
        np.array(expected["coefficients"]), rel=1e-6, abs=1e-7)
    world = parse_scene(_describe(export, scene)).world
    assert world.type == "sh" and len(world.coefficients) == 9
    reading = export.world.read_world(scene)
    assert reading.source == "image 'Sky.hdr'" and not reading.negative


def test_a_neutral_mapping_and_texture_coordinate_read_the_same(export, scene):
    world, bg, env = _environment(scene)
    plain = _describe(export, scene)["world"]
    tree = world.node_tree
    coords = tree.nodes.new("ShaderNodeTexCoord")
    mapping = tree.nodes.new("ShaderNodeMapping")
    mapping.name = "Turn"
    tree.links.new(coords.outputs["Generated"], mapping.inputs["Vector"])
    tree.links.new(mapping.outputs["Vector"], env.inputs["Vector"])
    mapping.inputs["Scale"].default_value = (2.0, 2.0, 2.0)
    assert _describe(export, scene)["world"] == plain
    tree.links.new(coords.outputs["Generated"], env.inputs["Vector"])    # no Mapping
    assert _describe(export, scene)["world"] == plain
    tree.links.new(mapping.outputs["Vector"], env.inputs["Vector"])
    mapping.inputs["Rotation"].default_value = (0.0, 0.0, math.radians(90.0))
    with pytest.raises(export.ExportError, match=r"World 'Sky': node 'Turn' \(ShaderNodeMapping\) "
                                                 r"rotates the environment"):
        _describe(export, scene)
    mapping.inputs["Rotation"].default_value = (0.0, 0.0, 0.0)
    mapping.inputs["Scale"].default_value = (1.0, 1.0, -1.0)
    with pytest.raises(export.ExportError, match=r"node 'Turn' .* scales unevenly or flips"):
        _describe(export, scene)
    mapping.inputs["Scale"].default_value = (1.0, 1.0, 1.0)
    mapping.inputs["Location"].default_value = (0.0, 0.0, 0.5)
    with pytest.raises(export.ExportError, match=r"node 'Turn' .* moves the coordinates"):
        _describe(export, scene)
    mapping.vector_type = "VECTOR"                      # a Vector mapping ignores Location
    assert _describe(export, scene)["world"] == plain
    coords.name = "Coords"
    tree.links.new(coords.outputs["Normal"], mapping.inputs["Vector"])
    with pytest.raises(export.ExportError, match=r"node 'Coords' \(ShaderNodeTexCoord\) feeds "
                                                 r"its Normal output"):
        _describe(export, scene)


@pytest.mark.parametrize("setup, node, message", [
    ("sky", "Sky", r"\(ShaderNodeTexSky\) feeds the Background's Color"),
    ("strength", "Gain", r"\(ShaderNodeValue\) feeds the Background's Strength"),
    ("mirror", "HDRI", r"\(ShaderNodeTexEnvironment\) has projection MIRROR_BALL; only "
                       r"Equirectangular is read"),
    ("image", "Picture", r"\(ShaderNodeTexImage\) feeds the Background's Color"),
    ("vector", "Noise", r"\(ShaderNodeTexNoise\) feeds the Environment Texture's Vector"),
    ("shader", "Glow", r"\(ShaderNodeEmission\) feeds the World Output's Surface"),
])
def test_other_world_setups_are_refused_naming_the_node(export, scene, setup, node, message):
    world, bg, env = _environment(scene)
    tree = world.node_tree
    if setup == "sky":
        other = tree.nodes.new("ShaderNodeTexSky")
        tree.links.new(other.outputs["Color"], bg.inputs["Color"])
    elif setup == "strength":
        other = tree.nodes.new("ShaderNodeValue")
        tree.links.new(other.outputs[0], bg.inputs["Strength"])
    elif setup == "mirror":
        env.projection = "MIRROR_BALL"
        other = env
    elif setup == "image":
        other = tree.nodes.new("ShaderNodeTexImage")
        other.image = env.image
        tree.links.new(other.outputs["Color"], bg.inputs["Color"])
    elif setup == "vector":
        other = tree.nodes.new("ShaderNodeTexNoise")
        tree.links.new(other.outputs["Color"], env.inputs["Vector"])
    else:
        other = tree.nodes.new("ShaderNodeEmission")
        out = next(n for n in tree.nodes if n.type == "OUTPUT_WORLD")
        tree.links.new(other.outputs["Emission"], out.inputs["Surface"])
    other.name = node
    with pytest.raises(export.ExportError, match=rf"World 'Sky': node '{node}' {message}"):
        _describe(export, scene)


def test_a_reroute_is_followed(export, scene):
    world, bg, env = _environment(scene)
    plain = _describe(export, scene)["world"]
    tree = world.node_tree
    reroute = tree.nodes.new("NodeReroute")
    tree.links.new(env.outputs["Color"], reroute.inputs[0])
    tree.links.new(reroute.outputs[0], bg.inputs["Color"])
    assert _describe(export, scene)["world"] == plain


def test_an_image_on_disk_reads_like_the_packed_one_and_a_missing_one_is_named(export, scene,
                                                                           tmp_path):
    pixels = _sky_pixels()
    image = _image("Sky.exr", pixels)
    image.filepath_raw = str(tmp_path / "sky.exr")
    image.file_format = "OPEN_EXR"
    image.save()
    bpy.data.images.remove(image)
    loaded = bpy.data.images.load(str(tmp_path / "sky.exr"))
    _environment(scene, image=loaded, strength=1.0)
    block = _describe(export, scene)["world"]
    assert np.array(block["coefficients"]) == pytest.approx(       # EXR compression: 1e-4
        np.array(_expected(pixels, 1.0).block["coefficients"]), rel=1e-3, abs=1e-4)
    loaded.pack()
    assert _describe(export, scene)["world"] == block
    loaded.unpack(method="REMOVE")
    (tmp_path / "sky.exr").unlink()
    loaded.filepath = str(tmp_path / "sky.exr")
    loaded.reload()
    with pytest.raises(export.ExportError, match=r"World 'Sky': node 'HDRI' "
                                                 r"\(ShaderNodeTexEnvironment\): image 'sky.exr' "
                                                 r"has no pixels \(its file '.*sky.exr' is "
                                                 r"missing or unreadable; pack it"):
        _describe(export, scene)


def test_no_image_is_refused_naming_the_node(export, scene):
    world, bg, env = _environment(scene)
    env.image = None
    with pytest.raises(export.ExportError, match=r"node 'HDRI' \(ShaderNodeTexEnvironment\) has "
                                                 r"no image"):
        _describe(export, scene)


def test_an_8_bit_srgb_image_is_decoded_to_linear(export, scene):
    pixels = _sky_pixels() / 2.0
    image = _image("Sky.png", pixels, float_buffer=False)
    stored = np.empty(len(image.pixels), dtype=np.float32)
    image.pixels.foreach_get(stored)                     # the 8-bit values, sRGB encoded
    stored = stored.reshape(32, 64, 4)[..., :3]
    linear = np.where(stored <= 0.04045, stored / 12.92, ((stored + 0.055) / 1.055) ** 2.4)
    _environment(scene, image=image, strength=1.0)
    block = _describe(export, scene)["world"]
    assert np.array(block["coefficients"]) == pytest.approx(
        np.array(_expected(linear, 1.0).block["coefficients"]), rel=1e-5, abs=1e-6)


def test_a_bright_small_sun_rings_negative_and_says_so(export, scene):
    from softshadow.softshadow_addon.world_project import equirect_directions

    w = equirect_directions(32, 64)
    pixels = 0.05 + np.where(w @ np.array([0.0, 0.6, 0.8]) > 0.995, 2000.0, 0.0)[..., None] * \
        np.ones(3)
    _environment(scene, pixels)
    reading = export.world.read_world(scene)
    assert reading.negative and reading.block["type"] == "sh"


def test_negative_pixels_are_refused_naming_the_image(export, scene):
    pixels = _sky_pixels()
    pixels[5, 7, 2] = -1.0
    _environment(scene, pixels)
    with pytest.raises(export.ExportError, match=r"node 'HDRI' \(ShaderNodeTexEnvironment\): image "
                                                 r"'Sky.hdr': image: pixel \(row 5, column 7\) "
                                                 r"channel 2 is -1.0"):
        _describe(export, scene)


def test_cycles_looks_up_the_image_as_the_projection_assumes(export, scene, tmp_path):
    """The convention of world_project (centre column +X, row 0 at the nadir) against what
    Cycles renders: a 1-degree camera looking along a pixel centre's direction sees that pixel
    (Closest interpolation; every pixel of the image a colour of its own)."""
    from softshadow.softshadow_addon.world_project import equirect_directions

    height, width = 16, 32
    rows, cols = np.meshgrid(np.arange(height), np.arange(width), indexing="ij")
    pixels = np.stack([(cols + 0.5) / width, (rows + 0.5) / height,
                       np.full(rows.shape, 0.5)], axis=-1)
    world, bg, env = _environment(scene, pixels, strength=1.0)
    env.interpolation = "Closest"
    cam = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    scene.collection.objects.link(cam)
    cam.data.angle = math.radians(1.0)
    scene.camera = cam
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = 1
    scene.cycles.use_denoising = False
    scene.cycles.use_adaptive_sampling = False
    scene.render.resolution_x = scene.render.resolution_y = 4
    scene.view_settings.view_transform = "Standard"
    scene.render.image_settings.file_format = "OPEN_EXR"
    dirs = equirect_directions(height, width)
    for j, i in ((8, 16), (8, 8), (3, 27), (13, 2)):      # +X, +Y, below to -Y, above -X
        from mathutils import Vector

        cam.rotation_euler = Vector(dirs[j, i]).to_track_quat("-Z", "Y").to_euler()
        scene.render.filepath = str(tmp_path / f"look_{j}_{i}.exr")
        bpy.ops.render.render(write_still=True)
        seen = bpy.data.images.load(scene.render.filepath)
        seen.colorspace_settings.is_data = True
        flat = np.empty(len(seen.pixels), dtype=np.float32)
        seen.pixels.foreach_get(flat)
        assert flat.reshape(-1, 4)[:, :3].mean(axis=0) == pytest.approx(pixels[j, i], abs=1e-3)
        bpy.data.images.remove(seen)
