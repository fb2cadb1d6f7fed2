"""Every difference between Blender 4.2, 4.5 and 5.0 that the extension depends on, in one place.

The shims are grouped in sections headed with the modules that use them. Nothing outside this
file compares ``bpy.app.version``.
"""

import bpy

VERSION = bpy.app.version[:2]


# =========================================================================== shared
# Facts every module may need. Versions: 4.2 LTS, 4.5 LTS and 5.0, checked on the bpy wheels
# 4.2.23, 4.5.15 and 5.0.1.

SUPPORTED_VERSIONS = ((4, 2), (4, 5), (5, 0))

# Render Layers outputs that 5.0 renamed: 4.x name -> 5.0 name. Passes not listed (Image,
# Alpha, Depth, Mist, Position, Normal, Vector, UV, Shadow, Shadow Catcher, Combined_<group>,
# Crypto*, Denoising *) keep their names on all three versions.
RENDER_LAYER_RENAMES_5_0 = {
    "IndexOB": "Object Index",
    "IndexMA": "Material Index",
    "DiffDir": "Diffuse Direct",
    "DiffInd": "Diffuse Indirect",
    "DiffCol": "Diffuse Color",
    "GlossDir": "Glossy Direct",
    "GlossInd": "Glossy Indirect",
    "GlossCol": "Glossy Color",
    "TransDir": "Transmission Direct",
    "TransInd": "Transmission Indirect",
    "TransCol": "Transmission Color",
    "VolumeDir": "Volume Direct",
    "VolumeInd": "Volume Indirect",
    "Emit": "Emission",
    "Env": "Environment",
    "AO": "Ambient Occlusion",
    "GreasePencil": "Grease Pencil",
}
_RENDER_LAYER_NAMES_4X = {new: old for old, new in RENDER_LAYER_RENAMES_5_0.items()}


def version_label() -> str:
    """The running Blender's 'X.Y' (e.g. '4.2'), as the launcher's ``--blender`` spells it."""
    return "%d.%d" % VERSION


def render_layer_socket_name(name: str) -> str:
    """The Render Layers output name of a pass on the running version.

    ``name`` may be spelled the 4.x way ('DiffDir') or the 5.0 way ('Diffuse Direct'); names
    that never changed ('Position', 'Depth', 'Combined_key') come back as given."""
    if VERSION >= (5, 0):
        return RENDER_LAYER_RENAMES_5_0.get(name, name)
    return _RENDER_LAYER_NAMES_4X.get(name, name)


def render_layer_output(node, name: str):
    """The output socket of Render Layers ``node`` for pass ``name`` (either spelling).

    Outputs are found by name, never by position. Raises KeyError naming the pass, the node
    and the outputs it has when the pass is missing (often: the pass is not enabled on the view
    layer, or the engine does not produce it)."""
    wanted = render_layer_socket_name(name)
    for socket in node.outputs:
        if socket.name == wanted and socket.enabled:
            return socket
    have = ", ".join(s.name for s in node.outputs if s.enabled)
    raise KeyError(f"Render Layers node {node.name!r} has no enabled output {wanted!r} "
                   f"(asked for {name!r}); enabled outputs: {have}")


# =========================================================================== render/compositor/bake

def eevee_engine_id() -> str:
    """``scene.render.engine`` of EEVEE: BLENDER_EEVEE_NEXT in 4.2/4.5, BLENDER_EEVEE in 5.0."""
    return "BLENDER_EEVEE" if VERSION >= (5, 0) else "BLENDER_EEVEE_NEXT"


def render_engine_id(engine: str) -> str:
    """``scene.render.engine`` for the bake's engine name 'CYCLES' or 'EEVEE'."""
    return {"CYCLES": "CYCLES", "EEVEE": eevee_engine_id()}[engine]


def compositor_snapshot(scene) -> dict:
    """What ``compositor_tree`` may change on ``scene``: restore with ``compositor_restore``."""
    if VERSION >= (5, 0):
        return {"group": scene.compositing_node_group}
    return {"use_nodes": scene.use_nodes, "had_tree": scene.node_tree is not None}


def compositor_tree(scene):
    """The scene's compositor node tree, made (and switched on) when it has none.

    4.x: ``scene.use_nodes = True`` and the embedded ``scene.node_tree`` (a new tree gets
    Blender's default Render Layers + Composite nodes, which the caller may remove).
    5.0: ``scene.compositing_node_group``, a new CompositorNodeTree when unset.
    """
    if VERSION >= (5, 0):
        tree = scene.compositing_node_group
        if tree is None:
            tree = bpy.data.node_groups.new("Soft Shadows Bake", "CompositorNodeTree")
            scene.compositing_node_group = tree
        return tree
    if not scene.use_nodes:
        scene.use_nodes = True
    return scene.node_tree


def compositor_restore(scene, snap: dict, made_nodes=()) -> None:
    """Undo ``compositor_tree``: 5.0 puts the old group back (removing the one it made);
    4.x restores ``use_nodes`` and, for a tree it made, removes Blender's default nodes
    (``made_nodes``: names of nodes to remove)."""
    if VERSION >= (5, 0):
        made = scene.compositing_node_group
        scene.compositing_node_group = snap["group"]
        if made is not None and made is not snap["group"] and made.users == 0:
            bpy.data.node_groups.remove(made)
        return
    tree = scene.node_tree
    if tree is not None:
        for name in made_nodes:
            node = tree.nodes.get(name)
            if node is not None:
                tree.nodes.remove(node)
    scene.use_nodes = snap["use_nodes"]


def compositor_link_state(scene) -> dict:
    """What the compositor's existence is before a link, as JSON values (the link's record):
    5.0 ``{"group": name or None}``; 4.x ``{"use_nodes": bool, "had_tree": bool}``."""
    if VERSION >= (5, 0):
        group = scene.compositing_node_group
        return {"group": group.name if group is not None else None}
    return {"use_nodes": bool(scene.use_nodes), "had_tree": scene.node_tree is not None}


def new_linked_tree_name() -> str:
    """The name of a compositing node group the link makes on 5.0 (the scene had none)."""
    return "Soft Shadows Compositor"


def restore_compositor_link_state(scene, state: dict) -> None:
    """Undo what ``compositor_tree`` did for a link recorded as ``state``
    (``compositor_link_state``): 5.0 unsets and removes a group the link made (no other user);
    4.x puts ``use_nodes`` back. The nodes themselves are the caller's."""
    if VERSION >= (5, 0):
        if state.get("group") is None:
            made = scene.compositing_node_group
            scene.compositing_node_group = None
            if made is not None and made.users == 0:
                bpy.data.node_groups.remove(made)
        return
    scene.use_nodes = bool(state.get("use_nodes", True))


def linked_compositor_tree(scene):
    """The scene's compositor tree for a link, made when missing, and the names of the nodes
    made with it: 5.0 a new group named ``new_linked_tree_name()`` (no nodes); 4.x
    ``use_nodes`` on, and a new tree's Blender default nodes."""
    if VERSION >= (5, 0):
        if scene.compositing_node_group is None:
            tree = bpy.data.node_groups.new(new_linked_tree_name(), "CompositorNodeTree")
            scene.compositing_node_group = tree
        return scene.compositing_node_group, []
    had_tree = scene.node_tree is not None
    tree = compositor_tree(scene)
    return tree, ([] if had_tree else [n.name for n in tree.nodes])


def scene_compositor(scene):
    """The scene's compositor tree, or None (never makes one)."""
    if VERSION >= (5, 0):
        return scene.compositing_node_group
    return scene.node_tree


def compositor_output_socket(tree):
    """The input that shows the final composite, made when missing: 4.x a Composite node's
    Image; 5.0 the Group Output's first Color output of the interface (an ``Image`` output is
    added to an interface without one). Returns (socket, names of nodes made, interface
    socket made or None)."""
    kind = group_output_kind(tree)
    made_nodes, made_iface = [], None
    node = next((n for n in tree.nodes if n.bl_idname == kind), None)
    if VERSION >= (5, 0):
        outputs = [s for s in tree.interface.items_tree
                   if getattr(s, "in_out", None) == "OUTPUT"
                   and getattr(s, "socket_type", "") == "NodeSocketColor"]
        if not outputs:
            item = tree.interface.new_socket(name="Image", in_out="OUTPUT",
                                             socket_type="NodeSocketColor")
            made_iface = item.identifier
            outputs = [item]
        if node is None:
            node = tree.nodes.new(kind)
            made_nodes.append(node.name)
        socket = next(s for s in node.inputs if s.identifier == outputs[0].identifier)
        return socket, made_nodes, made_iface
    if node is None:
        node = tree.nodes.new(kind)
        made_nodes.append(node.name)
    return node.inputs["Image"], made_nodes, made_iface


def remove_interface_socket(tree, identifier: str) -> None:
    """Remove the interface socket ``identifier`` from ``tree`` (5.0; nothing on 4.x)."""
    iface = getattr(tree, "interface", None)
    if iface is None:
        return
    for item in list(iface.items_tree):
        if getattr(item, "identifier", None) == identifier:
            iface.remove(item)


def set_image_format(fmt, file_format: str, color_depth: str, color_mode: str,
                     exr_codec: str = "ZIP") -> None:
    """Set an ImageFormatSettings (render or File Output ``format``); 5.0 needs
    ``media_type = 'IMAGE'`` first. ``color_depth`` '32' (EXR float) or '8' (PNG);
    ``exr_codec``: the EXR compression, 'ZIP' (lossless, smallest) or 'NONE' (fastest)."""
    if VERSION >= (5, 0):
        fmt.media_type = "IMAGE"
    fmt.file_format = file_format
    fmt.color_mode = color_mode
    fmt.color_depth = color_depth
    if file_format == "OPEN_EXR":
        fmt.exr_codec = exr_codec


def new_file_output(tree, directory: str, slots, *, file_format="OPEN_EXR", color_depth="32",
                    color_mode="RGBA", exr_codec="ZIP"):
    """A File Output node writing one single-layer file per slot into ``directory``
    (EXRs compressed with ``exr_codec``, see ``set_image_format``).

    ``slots``: sequence of (name, kind) with kind 'RGBA' | 'VECTOR' | 'FLOAT'. Returns
    (node, {name: input socket}). Find the files written with ``written_file``.
    4.x: ``base_path`` + ``file_slots`` (``<name>####.ext``); 5.0: ``directory`` + ``file_name``
    + ``file_output_items`` (``<name>.ext`` for a still).
    """
    node = tree.nodes.new("CompositorNodeOutputFile")
    set_image_format(node.format, file_format, color_depth, color_mode, exr_codec)
    sockets = {}
    if VERSION >= (5, 0):
        node.directory = directory
        node.file_name = ""
        node.file_output_items.clear()
        for name, kind in slots:
            node.file_output_items.new(kind, name)
    else:
        node.base_path = directory
        node.file_slots.clear()
        for name, _kind in slots:
            node.file_slots.new(name)
    for name, _kind in slots:
        sockets[name] = node.inputs[name]
    return node, sockets


def new_math_node(tree, operation: str):
    """A float Math node (``operation`` as in Blender, e.g. 'MULTIPLY'); returns
    (node, input_a, input_b, output). 5.0 (and 4.5) ShaderNodeMath, 4.2 CompositorNodeMath."""
    if VERSION >= (4, 5):
        node = tree.nodes.new("ShaderNodeMath")
    else:
        node = tree.nodes.new("CompositorNodeMath")
    node.operation = operation
    node.use_clamp = False
    return node, node.inputs[0], node.inputs[1], node.outputs[0]


def new_mix_color_node(tree, blend_type: str):
    """A colour Mix node (``blend_type`` 'MULTIPLY' | 'SUBTRACT' | ...), factor 1, no clamp;
    returns (node, factor, input_a, input_b, output). 4.5/5.0 ShaderNodeMix (RGBA, sockets
    picked by identifier), 4.2 CompositorNodeMixRGB."""
    if VERSION >= (4, 5):
        node = tree.nodes.new("ShaderNodeMix")
        node.data_type = "RGBA"
        node.blend_type = blend_type
        node.clamp_result = False
        node.clamp_factor = True

        def pick(sockets, ident):
            return next(s for s in sockets if s.identifier == ident)

        fac = pick(node.inputs, "Factor_Float")
        a = pick(node.inputs, "A_Color")
        b = pick(node.inputs, "B_Color")
        out = pick(node.outputs, "Result_Color")
    else:
        node = tree.nodes.new("CompositorNodeMixRGB")
        node.blend_type = blend_type
        node.use_clamp = False
        node.use_alpha = False
        fac, a, b = node.inputs[0], node.inputs[1], node.inputs[2]
        out = node.outputs[0]
    fac.default_value = 1.0
    return node, fac, a, b, out


def group_output_kind(tree) -> str:
    """The node that shows the final composite: 'CompositorNodeComposite' (4.x) or
    'NodeGroupOutput' (5.0)."""
    return "NodeGroupOutput" if VERSION >= (5, 0) else "CompositorNodeComposite"


def remove_lightgroup(scene, view_layer, name: str) -> None:
    """Remove the light group ``name`` from ``view_layer`` (4.5+: ``lightgroups.remove``; 4.2 has
    no remove: the view-layer operator on the active light group)."""
    lg = view_layer.lightgroups.get(name)
    if lg is None:
        return
    if hasattr(view_layer.lightgroups, "remove"):
        view_layer.lightgroups.remove(lg)
        return
    view_layer.active_lightgroup_index = view_layer.lightgroups.find(name)
    with bpy.context.temp_override(scene=scene, view_layer=view_layer):
        bpy.ops.scene.view_layer_remove_lightgroup()


#: The space and side of the Normal render pass, per bake engine (the one place they are named;
#: ``render.world_normals`` converts). Measured on 4.2.23, 4.5.15 and 5.0.1 with a floor, a tilted
#: plane and a tilted plane whose faces point away from the camera, seen by a camera not along any
#: axis (``tests/blender/test_normals.py``): on all three versions and both engines the pass holds
#: world-space normals of the side the camera sees (a back face's normal comes flipped), and
#: (0, 0, 0) on the background. Cycles' are unit length and, unlike Position, averaged over the
#: render samples (a pixel on an edge holds the mean of what it covers); EEVEE's are encoded with
#: |n| = 0.9996. 'CAMERA' would mean camera-space normals (rotated by the camera's world matrix).
NORMAL_PASS_SPACE = {
    (engine, version): "WORLD"
    for engine in ("CYCLES", "EEVEE") for version in SUPPORTED_VERSIONS
}


def normal_pass_space(engine: str) -> str:
    """'WORLD' or 'CAMERA': the space of the Normal pass of ``engine`` ('CYCLES' | 'EEVEE') on
    the running version (see NORMAL_PASS_SPACE); a newer version is taken as 5.0."""
    known = [v for v in SUPPORTED_VERSIONS if v <= VERSION] or [SUPPORTED_VERSIONS[0]]
    return NORMAL_PASS_SPACE[(engine, known[-1])]


def eevee_samples_attr() -> str:
    """The ``scene.eevee`` attribute holding EEVEE's render samples (same on 4.2 to 5.0)."""
    return "taa_render_samples"


# =========================================================================== export

def world_node_tree(world):
    """The node tree ``world`` renders with, or None: 4.x uses it only with ``use_nodes`` on;
    5.0 always does (``World.use_nodes`` is deprecated there and warns when read)."""
    if world is None:
        return None
    if VERSION >= (5, 0):
        return world.node_tree
    return world.node_tree if world.use_nodes else None


# =========================================================================== properties

def blend_relative_path_options() -> set:
    """``options`` for a file/folder StringProperty that holds '//'-relative paths: 4.5 and 5.0
    need 'PATH_SUPPORTS_BLEND_RELATIVE' (else they warn on '//'), 4.2 does not know it."""
    return {"PATH_SUPPORTS_BLEND_RELATIVE"} if VERSION >= (4, 5) else set()


# =========================================================================== compare

def object_index_socket() -> str:
    """The Render Layers output of the Object Index pass: 'IndexOB' in 4.x, 'Object Index' in
    5.0 (checked on 4.2.23, 4.5.15 and 5.0.1)."""
    return "Object Index" if VERSION >= (5, 0) else "IndexOB"


def curves_have_end_caps() -> bool:
    """Whether Cycles renders a POLY hair curve as a round linear segment *with* its end caps
    (the whole hull of its two end balls): yes on 5.0.1; 4.2.23 and 4.5.15 render the cone part
    only, so compare's truth adds the two end balls as points there."""
    return VERSION >= (5, 0)


def set_curves_poly(curves) -> None:
    """Make every curve of a hair ``Curves`` datablock a POLY curve where Python can: with
    ``set_types`` on 4.5 and 5.0. 4.2 has no such method, and writing the built-in
    ``curve_type`` attribute directly corrupts memory there (Blender aborts in a later render);
    its curves stay CATMULL_ROM, which for two points is the same straight segment with the
    radius linear along it (position and radius share the basis) and, like POLY on 4.2, no end
    caps."""
    if hasattr(curves, "set_types"):
        curves.set_types(type="POLY")


# =========================================================================== operators (poll)

def poll_refused(cls, message: str) -> bool:
    """False, after telling Blender why the operator ``cls`` is greyed out: the message shows in
    its tooltip and in the RuntimeError of a refused ``bpy.ops`` call. ``poll_message_set``
    exists on 4.2, 4.5 and 5.0; this one place would absorb a version without it."""
    setter = getattr(cls, "poll_message_set", None)
    if setter is not None:
        setter(message)
    return False
