"""The world's export (issue 15): a uniform Background colour read exactly into the engine's
``world`` block, other node setups refused naming the node (real bpy)."""

import bpy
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


def test_an_environment_texture_is_refused_naming_the_node(export, scene):
    world, bg = _world(scene)
    env = world.node_tree.nodes.new("ShaderNodeTexEnvironment")
    env.name = "HDRI"
    world.node_tree.links.new(env.outputs["Color"], bg.inputs["Color"])
    with pytest.raises(export.ExportError, match=r"World 'Sky': node 'HDRI' "
                                                 r"\(ShaderNodeTexEnvironment\) feeds the "
                                                 r"Background's Color"):
        _describe(export, scene)
