"""The scene's world as the engine's ``world`` block (docs/world.md, "Blender: export").

Read: a world without a node tree (its ``color``, strength 1: a uniform block), and a node tree
whose active World Output's Surface comes from a Background node (reroutes followed) with its
Strength unlinked and its Color either

- unlinked: its ``default_value``, read exactly (a uniform block), or
- fed by an Environment Texture's Color, projection Equirectangular, its Vector unlinked or
  fed by a Texture Coordinate's Generated output, directly or through one Mapping node that
  does not change a direction (rotation 0, a uniform positive scale, location 0 unless the
  Mapping is of type Vector or Normal, none of them linked): the image's pixels
  (export/world_image.py) projected into SH order 3 (softshadow_addon/world_project.py), the
  Background Strength as the block's strength.

A Surface left unlinked, or no World Output, renders black: a black block. Everything else is
refused with ExportError naming the world and the node (``ENVIRONMENT_REFUSALS`` and the
checks below; the table of docs/world.md). No world: None (no block).
"""

from __future__ import annotations

from typing import NamedTuple

from ...softshadow_addon.world_project import project_equirect
from .. import compat
from .checks import ExportError
from .world_image import image_radiance

#: the version of the engine's world block this writes (softshadow_addon.scene_world)
WORLD_BLOCK_VERSION = 1
#: the SH order an Environment Texture is projected to
SH_ORDER = 3
#: what the export reads (docs/world.md)
READ = "a plain Background colour or an Equirectangular Environment Texture"
#: Mapping node types whose Location does not move a direction
LOCATION_FREE = ("VECTOR", "NORMAL")


class WorldReading(NamedTuple):
    """``block``: the world block (None without a world); ``source``: what it was read from
    ("colour", "black", "image 'Sky'"); ``negative``: an Environment Texture's SH goes below 0
    somewhere (the engine clamps it at 0: say so to the user)."""

    block: dict | None
    source: str
    negative: bool = False


def _uniform(color, strength) -> dict:
    return {"version": WORLD_BLOCK_VERSION, "type": "uniform",
            "color": [float(c) for c in color[:3]], "strength": float(strength), "enabled": True}


def _output(tree):
    outputs = [n for n in tree.nodes if n.type == "OUTPUT_WORLD"]
    active = [n for n in outputs if getattr(n, "is_active_output", False)]
    return (active or outputs or [None])[0]


def _where(world, node) -> str:
    return f"World '{world.name}': node '{node.name}' ({node.bl_idname})"


def _refuse(world, node, what):
    raise ExportError(f"{_where(world, node)} {what}; read are {READ} (docs/world.md)")


def _source(socket):
    """(node, output socket) feeding ``socket`` through reroutes, or (None, None) unlinked."""
    while socket.is_linked:
        link = socket.links[0]
        node = link.from_node
        if node.type != "REROUTE":
            return node, link.from_socket
        socket = node.inputs[0]
    return None, None


def _check_mapping(world, node):
    for name in ("Location", "Rotation", "Scale"):
        socket = node.inputs.get(name)
        if socket is not None and socket.is_linked:
            _refuse(world, node, f"has its {name} linked")
    values = {n: [float(v) for v in node.inputs[n].default_value]
              for n in ("Rotation", "Scale", "Location") if n in node.inputs}
    if any(values.get("Rotation", [0.0])):
        _refuse(world, node, f"rotates the environment (Rotation {values['Rotation']}); "
                             "only a Mapping that keeps directions is read")
    scale = values.get("Scale", [1.0])
    if min(scale) <= 0.0 or max(scale) != min(scale):
        _refuse(world, node, f"scales unevenly or flips (Scale {scale}); only a uniform "
                             "positive scale is read")
    if node.vector_type not in LOCATION_FREE and any(values.get("Location", [0.0])):
        _refuse(world, node, f"moves the coordinates (Location {values['Location']}, type "
                             f"{node.vector_type}); only location 0 is read")


def _check_vector(world, env):
    """The Environment Texture's Vector: unlinked, Generated, or one neutral Mapping of it."""
    node, out = _source(env.inputs["Vector"])
    if node is not None and node.type == "MAPPING":
        _check_mapping(world, node)
        mapping = node
        node, out = _source(node.inputs["Vector"])
        if node is None:
            _refuse(world, mapping, "has its Vector unlinked (one constant direction)")
    if node is None:
        return
    if node.type != "TEX_COORD":
        _refuse(world, node, "feeds the Environment Texture's Vector")
    if out.name != "Generated":
        _refuse(world, node, f"feeds its {out.name} output to the Environment Texture; only "
                             "Generated (the world direction) is read")


def _environment(world, env, strength) -> WorldReading:
    if env.projection != "EQUIRECTANGULAR":
        _refuse(world, env, f"has projection {env.projection}; only Equirectangular is read")
    _check_vector(world, env)
    where = _where(world, env)
    pixels = image_radiance(env.image, where)
    try:
        projection = project_equirect(pixels, order=SH_ORDER, strength=strength)
    except ValueError as exc:
        raise ExportError(f"{where}: image '{env.image.name}': {exc}") from None
    return WorldReading(projection.block, f"image '{env.image.name}'", projection.negative)


def read_world(scene) -> WorldReading:
    """The world block of ``scene.world`` and what it came from (module docstring)."""
    world = scene.world
    if world is None:
        return WorldReading(None, "no world")
    tree = compat.world_node_tree(world)
    if tree is None:
        return WorldReading(_uniform(world.color, 1.0), "colour")
    output = _output(tree)
    surface = None if output is None else output.inputs.get("Surface")
    node = None if surface is None else _source(surface)[0]
    if node is None:
        return WorldReading(_uniform((0.0, 0.0, 0.0), 0.0), "black")
    if node.type != "BACKGROUND":
        _refuse(world, node, "feeds the World Output's Surface")
    strength_from = _source(node.inputs["Strength"])[0]
    if strength_from is not None:
        _refuse(world, strength_from, "feeds the Background's Strength")
    strength = max(float(node.inputs["Strength"].default_value), 0.0)
    color_from, out = _source(node.inputs["Color"])
    if color_from is not None:
        if color_from.type != "TEX_ENVIRONMENT" or out.name != "Color":
            _refuse(world, color_from, "feeds the Background's Color")
        return _environment(world, color_from, strength)
    color = node.inputs["Color"].default_value
    if min(color[:3]) < 0.0:
        raise ExportError(f"World '{world.name}': node '{node.name}' has a negative Color "
                          f"{tuple(round(c, 4) for c in color[:3])}")
    return WorldReading(_uniform(color, strength), "colour")


def world_block(scene) -> dict | None:
    """The ``world`` block of ``scene.world`` (module docstring), or None without a world."""
    return read_world(scene).block
