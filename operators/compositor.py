"""The "Soft Shadows" compositor node group and the composite it makes.

The group (a CompositorNodeTree named GROUP_NAME, rebuilt for the bake's lights) has inputs

- ``Image``: the full render (Combined), scene-linear colour;
- per soft-shadowed light L: ``L Light`` (L's own direct contribution, colour), ``L Density``
  (the shadow density f_sd as grey colour: 0 lit, 1 umbra) and ``L Strength`` (0..1);

and one output ``Image`` = Image - sum over L of Strength x Light x Density, which is each
light's contribution x (1 - strength x f_sd) plus everything else (the other lights, the world,
emission). Alpha is the input Image's. The mix nodes never clamp: the composite stays linear.
The bake's world pass (bake/world_pass.py) is one more such entry, named ``world_label``: the
world's own light, its density, ``Scene.softshadow.world_strength``.

``composite(...)`` writes the bake's composite as a 32-bit EXR and a PNG (the PNG goes through
the scene's view transform). With ``COMPOSE = "numpy"`` (the default since issue 12) the same
sum is computed in numpy (``composite_array``, float64) and one Image node hands it to the
File Outputs: equal to the node group's result within 1e-6 (tested), without loading 1 + 2L
images into the compositor and running the group. With ``"nodes"`` the group is added to the
scene's compositor next to the user's nodes (which are kept, muted for the run), fed by Image
nodes. Everything added is removed afterwards. The linked compositor (compositor_link.py)
always uses the group.
"""

from __future__ import annotations

import bpy
import numpy as np

from . import compat, render

GROUP_NAME = "Soft Shadows"
#: the world's entry in the group (``world_label``) and in bake.json's frames (``world``)
WORLD_NAME = "World"
#: the ray visibilities a world pass turns off on the casters (the bake's render and a linked
#: compositor's): ``visible_shadow = False`` alone leaves a mesh blocking the sky in Cycles,
#: whose world light comes through BSDF-sampled rays too (docs/world.md "Blender: the bake")
HIDE_FROM_SKY = ("visible_diffuse", "visible_glossy", "visible_transmission",
                 "visible_volume_scatter")
#: how ``composite`` computes the sum: "numpy" (composite_array) or "nodes" (the node group)
COMPOSE = "numpy"


def world_label(light_names) -> str:
    """The world's name in the group: WORLD_NAME, or ``WORLD_NAME (world)`` when a light of
    ``light_names`` is called WORLD_NAME."""
    return WORLD_NAME if WORLD_NAME not in set(light_names) else f"{WORLD_NAME} (world)"


def socket_names(light_name: str) -> tuple[str, str, str]:
    """The group's (contribution, density, strength) input names for one light."""
    return f"{light_name} Light", f"{light_name} Density", f"{light_name} Strength"


def build_group(light_names, name: str = GROUP_NAME):
    """The node group for ``light_names`` (in order), made or rebuilt in place; returns it."""
    group = bpy.data.node_groups.get(name)
    if group is None or group.bl_idname != "CompositorNodeTree":
        group = bpy.data.node_groups.new(name, "CompositorNodeTree")
    group.nodes.clear()
    group.interface.clear()
    iface = group.interface
    iface.new_socket(name="Image", in_out="INPUT", socket_type="NodeSocketColor")
    for light in light_names:
        light_in, density_in, strength_in = socket_names(light)
        iface.new_socket(name=light_in, in_out="INPUT", socket_type="NodeSocketColor")
        iface.new_socket(name=density_in, in_out="INPUT", socket_type="NodeSocketColor")
        sock = iface.new_socket(name=strength_in, in_out="INPUT", socket_type="NodeSocketFloat")
        sock.min_value, sock.max_value, sock.default_value = 0.0, 1.0, 1.0
    iface.new_socket(name="Image", in_out="OUTPUT", socket_type="NodeSocketColor")

    nodes, links = group.nodes, group.links
    g_in = nodes.new("NodeGroupInput")
    g_out = nodes.new("NodeGroupOutput")
    g_in.location, g_out.location = (-600, 0), (200 + 400 * len(light_names), 0)
    running = g_in.outputs["Image"]
    for i, light in enumerate(light_names):
        light_in, density_in, strength_in = socket_names(light)
        shade, _fac, a, b, out = compat.new_mix_color_node(group, "MULTIPLY")
        shade.label = f"{light}: light x density"
        shade.location = (-200 + 400 * i, -200)
        links.new(g_in.outputs[light_in], a)
        links.new(g_in.outputs[density_in], b)
        sub, fac, a2, b2, out2 = compat.new_mix_color_node(group, "SUBTRACT")
        sub.label = f"{light}: minus strength x shade"
        sub.location = (0 + 400 * i, 0)
        links.new(running, a2)
        links.new(out, b2)
        links.new(g_in.outputs[strength_in], fac)
        running = out2
    links.new(running, g_out.inputs["Image"])
    return group


def composite_array(combined, lights) -> np.ndarray:
    """The group's output in numpy: (H, W, 4) float32 = ``combined`` - sum over lights of
    strength x contribution x density in R, G and B (float64 inside, never clamped); alpha is
    ``combined``'s. ``lights`` as in ``composite``."""
    out = np.array(combined, dtype=np.float64)
    for light in lights:
        shade = np.asarray(light["contribution"], dtype=np.float64)[..., :3] * np.asarray(
            light["density"], dtype=np.float64)[..., None]
        out[..., :3] -= float(light["strength"]) * shade
    return out.astype(np.float32)


def write_image(scene, directory, image, *, exr_name="composite", png_name="composite"):
    """Write ``image`` ((H, W, 4) float, scene linear, row 0 at the bottom) as a 32-bit RGBA
    EXR in ``directory`` and an 8-bit RGBA PNG (the scene's view transform) in
    ``directory/png``, in one compositor run. Returns (exr path, png path)."""
    with render.temporary_images({"image": image}) as images, \
            render.isolated_compositor(scene) as tree:
        img = tree.nodes.new("CompositorNodeImage")
        img.image = images["image"]
        return _write_exr_and_png(scene, tree, img.outputs["Image"], directory, exr_name,
                                  png_name)


def _write_exr_and_png(scene, tree, socket, directory, exr_name, png_name):
    """Run ``tree`` with ``socket`` written as a 32-bit RGBA EXR ``exr_name`` in ``directory``
    and an 8-bit RGBA PNG ``png_name`` in ``directory/png``; returns (exr path, png path)."""
    png_dir = str(directory) + "/png"
    _exr, exr_inputs = compat.new_file_output(tree, str(directory), [(exr_name, "RGBA")],
                                              exr_codec=render.KEPT_CODEC)
    _png, png_inputs = compat.new_file_output(tree, png_dir, [(png_name, "RGBA")],
                                              file_format="PNG", color_depth="8")
    tree.links.new(socket, exr_inputs[exr_name])
    tree.links.new(socket, png_inputs[png_name])
    render.run_compositor(scene)
    return (render.written_file(directory, exr_name),
            render.written_file(png_dir, png_name, "png"))


def composite(scene, directory, combined, lights, *, exr_name="composite",
              png_name="composite", compose=None, also=None):
    """Write the soft-shadow composite of one frame into ``directory``.

    ``combined``: (H, W, 4) float array (the full render, scene linear); ``lights``: sequence of
    dicts with ``name``, ``contribution`` ((H, W, 4) array), ``density`` ((H, W) f_sd in [0, 1])
    and ``strength`` (0..1); ``compose``: "numpy" or "nodes" (default COMPOSE). Returns (exr
    path, png path): a 32-bit RGBA EXR and an 8-bit RGBA PNG through the scene's view
    transform. ``also`` (numpy only): {file name: array} written as 32-bit EXRs in the same
    compositor run (``render.write_exrs``); the return is then (exr, png, {file name: path}).
    """
    if (compose or COMPOSE) == "numpy" and also is not None:
        if exr_name in also:
            raise ValueError(f"composite: {exr_name!r} is both the composite and an array")
        written = render.write_exrs(scene, directory,
                                    {**also, exr_name: composite_array(combined, lights)},
                                    png=(exr_name,))
        return written[exr_name], written[f"{exr_name}.png"], written
    if also is not None:
        raise ValueError("composite: also= needs compose='numpy'")
    if (compose or COMPOSE) == "numpy":
        return write_image(scene, directory, composite_array(combined, lights),
                           exr_name=exr_name, png_name=png_name)
    names = [light["name"] for light in lights]
    group = build_group(names)
    arrays = {"combined": combined}
    for i, light in enumerate(lights):
        arrays[f"light{i}"] = light["contribution"]
        arrays[f"density{i}"] = light["density"]
    with render.temporary_images(arrays) as images, render.isolated_compositor(scene) as tree:
        node = tree.nodes.new("CompositorNodeGroup")
        node.node_tree = group
        node.label = GROUP_NAME

        def feed(key, socket_name):
            img = tree.nodes.new("CompositorNodeImage")
            img.image = images[key]
            tree.links.new(img.outputs["Image"], node.inputs[socket_name])

        feed("combined", "Image")
        for i, light in enumerate(lights):
            light_in, density_in, strength_in = socket_names(light["name"])
            feed(f"light{i}", light_in)
            feed(f"density{i}", density_in)
            node.inputs[strength_in].default_value = float(light["strength"])
        return _write_exr_and_png(scene, tree, node.outputs["Image"], directory, exr_name,
                                  png_name)
