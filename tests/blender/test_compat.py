"""operators/compat.py, shared section: the version facts hold on the running Blender."""

import bpy
import pytest


@pytest.fixture
def compat(addon):
    return addon.operators.compat


@pytest.fixture
def render_layers(compat, scene):
    """A Cycles scene with many passes and a light group, and a Render Layers node."""
    scene.render.engine = "CYCLES"
    layer = scene.view_layers[0]
    for attr in ("use_pass_position", "use_pass_z", "use_pass_normal", "use_pass_object_index",
                 "use_pass_diffuse_direct", "use_pass_glossy_direct", "use_pass_emit",
                 "use_pass_environment", "use_pass_ambient_occlusion"):
        setattr(layer, attr, True)
    layer.lightgroups.add(name="key")
    tree = compat.compositor_tree(scene)
    return tree.nodes.new("CompositorNodeRLayers")


def test_running_version_is_supported(compat):
    assert compat.VERSION in compat.SUPPORTED_VERSIONS
    assert compat.version_label() == "%d.%d" % bpy.app.version[:2]


@pytest.mark.parametrize("name", ["Image", "Alpha", "Depth", "Position", "Normal",
                                  "Combined_key"])
def test_unchanged_passes_keep_their_names(compat, render_layers, name):
    assert compat.render_layer_socket_name(name) == name
    assert compat.render_layer_output(render_layers, name).name == name


@pytest.mark.parametrize("old, new", [("DiffDir", "Diffuse Direct"), ("GlossDir", "Glossy Direct"),
                                      ("Emit", "Emission"), ("Env", "Environment"),
                                      ("AO", "Ambient Occlusion"), ("IndexOB", "Object Index")])
def test_renamed_passes_found_by_either_spelling(compat, render_layers, old, new):
    expected = new if compat.VERSION >= (5, 0) else old
    assert compat.render_layer_output(render_layers, old).name == expected
    assert compat.render_layer_output(render_layers, new).name == expected


def test_missing_pass_is_named(compat, render_layers):
    with pytest.raises(KeyError, match="Mist"):
        compat.render_layer_output(render_layers, "Mist")


def test_engine_ids_are_accepted(compat, scene):
    for engine in ("CYCLES", "EEVEE"):
        scene.render.engine = compat.render_engine_id(engine)
        assert scene.render.engine == compat.render_engine_id(engine)


@pytest.fixture
def tree(compat, scene):
    return compat.compositor_tree(scene)


def test_math_node_sockets(compat, tree):
    node, a, b, out = compat.new_math_node(tree, "MULTIPLY")
    expected = "CompositorNodeMath" if compat.VERSION < (4, 5) else "ShaderNodeMath"
    assert node.bl_idname == expected
    assert node.operation == "MULTIPLY"
    assert a.node == node and b.node == node and a != b
    assert out.is_output and out.node == node


def test_mix_color_node_sockets(compat, tree):
    node, fac, a, b, out = compat.new_mix_color_node(tree, "MULTIPLY")
    expected = "CompositorNodeMixRGB" if compat.VERSION < (4, 5) else "ShaderNodeMix"
    assert node.bl_idname == expected
    assert fac.default_value == 1.0
    assert a.type == "RGBA" and b.type == "RGBA" and out.type == "RGBA"
    assert a != b and out.is_output


def test_file_output_slots(compat, tree, tmp_path):
    node, sockets = compat.new_file_output(tree, str(tmp_path), [("density", "RGBA"),
                                                                  ("position", "VECTOR")])
    assert node.bl_idname == "CompositorNodeOutputFile"
    assert set(sockets) == {"density", "position"}
    assert node.format.file_format == "OPEN_EXR" and node.format.color_depth == "32"


def test_output_node_kind(compat, tree):
    expected = "NodeGroupOutput" if compat.VERSION >= (5, 0) else "CompositorNodeComposite"
    assert compat.group_output_kind(tree) == expected
