"""The scene's world as the engine's ``world`` block (docs/world.md, "Blender").

Read exactly: a world without a node tree (its ``color``, strength 1), and a node tree whose
active World Output's Surface comes from a Background node with its Color and Strength unlinked
(``default_value``). A Surface left unlinked, or no World Output, renders black: a black block.
Refused with ExportError naming the world and the node: any other shader on the Surface, and
anything linked into the Background's Color or Strength (an Environment Texture, a Sky Texture,
a ramp ...): projecting an image into SH is not implemented. No world: None (no block).
"""

from __future__ import annotations

from .. import compat
from .checks import ExportError

#: the version of the engine's world block this writes (softshadow_addon.scene_world)
WORLD_BLOCK_VERSION = 1


def _block(color, strength) -> dict:
    return {"version": WORLD_BLOCK_VERSION, "type": "uniform",
            "color": [float(c) for c in color[:3]], "strength": float(strength), "enabled": True}


def _output(tree):
    outputs = [n for n in tree.nodes if n.type == "OUTPUT_WORLD"]
    active = [n for n in outputs if getattr(n, "is_active_output", False)]
    return (active or outputs or [None])[0]


def _refuse(world, node, what):
    raise ExportError(f"World '{world.name}': node '{node.name}' ({node.bl_idname}) {what}; "
                      "only a plain Background colour is read (docs/world.md)")


def world_block(scene) -> dict | None:
    """The ``world`` block of ``scene.world`` (module docstring), or None without a world."""
    world = scene.world
    if world is None:
        return None
    tree = compat.world_node_tree(world)
    if tree is None:
        return _block(world.color, 1.0)
    output = _output(tree)
    surface = None if output is None else output.inputs.get("Surface")
    if surface is None or not surface.is_linked:
        return _block((0.0, 0.0, 0.0), 0.0)
    node = surface.links[0].from_node
    if node.type != "BACKGROUND":
        _refuse(world, node, "feeds the World Output's Surface")
    for name in ("Color", "Strength"):
        socket = node.inputs[name]
        if socket.is_linked:
            _refuse(world, socket.links[0].from_node, f"feeds the Background's {name}")
    color = node.inputs["Color"].default_value
    if min(color[:3]) < 0.0:
        raise ExportError(f"World '{world.name}': node '{node.name}' has a negative Color "
                          f"{tuple(round(c, 4) for c in color[:3])}")
    return _block(color, max(float(node.inputs["Strength"].default_value), 0.0))
