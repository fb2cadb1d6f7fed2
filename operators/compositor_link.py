"""The bake linked into the scene's own compositor, so that F12 and Render Animation give the
shadowed image through the user's whole node chain; and the unlink that gives it all back.

``link(scene, out_dir, manifest)`` puts the "Soft Shadows" group (``compositor.build_group``)
between each Render Layers node of the baked view layer and everything the user fed from its
Image output. The group is fed by

- Cycles: the Render Layers' light-group passes ``Combined_<LIGHTGROUP_PREFIX><i>`` (one light
  group per baked light, kept on the view layer while linked), for each light's contribution;
- EEVEE (no light groups): Image nodes reading the bake's per-light renders
  (``light_<light>_####.exr``, each light alone, emission taken out), as an image sequence;
- both: Image nodes reading the baked densities ``shadow_density_<light>_####.exr`` as image
  sequences (frame F reads file F), non-colour; each light's strength from bake.json;
- a bake with the world pass (bake.json frames' ``world``): the world is one more entry of the
  group (``compositor.world_label``), its density ``density_world_####.exr``, its light the
  world's own light group ``Combined_<LIGHTGROUP_PREFIX>world`` (Cycles; ``World.lightgroup``
  recorded and put back) or the bake's world-only renders ``world_####.exr`` (EEVEE), its
  strength the baked ``world_strength``; the casters' ray visibilities
  (``compositor.HIDE_FROM_SKY``) are off, as in the bake's render, so they hide no sky.

What F12 needs to match the bake's own render is applied and recorded too: the bake's engine,
compositing on, the casters' own engine shadows off (``visible_shadow``), the stand-ins hidden
from the camera (``visible_camera``), the lights in their light groups. The render samples,
denoising and the rest stay the user's: with the bake's render samples, F12 gives the bake's
composite (a data-pass bake renders one sample; the user's render is the real one).

Everything is recorded in the scene (``scene[RECORD_KEY]``, JSON: it is saved with the .blend):
the nodes made, the user's links taken out, the settings changed with their old values, the
images loaded. ``unlink(scene)`` removes what was made and puts every link and setting back, so
the user's tree is as it was node for node (nodes, links, values). The bake's own composite is
not touched (data still flows one way: the bake's files are only read).
"""

from __future__ import annotations

import json
from pathlib import Path

import bpy

from . import compat, compositor, export, render

RECORD_KEY = "softshadow_link"
LIGHTGROUP_PREFIX = "softshadow_link_"
NODE_PREFIX = "Soft Shadows"
#: the engines a link has a path for, and what feeds each light's contribution there
CONTRIBUTION_SOURCE = {"CYCLES": "light group", "EEVEE": "per-light render"}


class LinkError(ValueError):
    """A bake folder that cannot be linked (named in the message); nothing was changed."""


def is_linked(scene) -> bool:
    """Is ``scene``'s compositor linked to a bake (a record is stored)?"""
    return RECORD_KEY in scene.keys()


def record_of(scene) -> dict | None:
    """The stored link record of ``scene`` (see the module docstring), or None."""
    if not is_linked(scene):
        return None
    return json.loads(scene[RECORD_KEY])


def _view_layer(scene, name=None):
    if name is not None:
        vl = scene.view_layers.get(name)
        if vl is None:
            raise LinkError(f"Scene '{scene.name}': has no view layer '{name}'")
        return vl
    vl = bpy.context.view_layer
    if vl is not None and scene.view_layers.get(vl.name) == vl:
        return vl
    return scene.view_layers[0]


# ------------------------------------------------------------------------- the bake's files

def baked_lights(manifest, out_dir) -> tuple[str, list[dict], list[int]]:
    """(engine, lights, frames) of a bake.json dict: per light ``name``, ``strength`` and the
    files {frame: path} of its ``density`` and (when the bake rendered them) ``contribution``;
    the done frames in order. LinkError naming the folder when there is nothing to link."""
    out_dir = Path(out_dir)
    if not isinstance(manifest, dict):
        raise LinkError(f"{out_dir}: no readable bake.json (bake into it first)")
    engine = str(manifest.get("settings", {}).get("engine", "CYCLES"))
    if engine not in CONTRIBUTION_SOURCE:
        raise LinkError(f"{out_dir}: bake.json's engine {engine!r} cannot be linked")
    done = sorted((e for e in manifest.get("frames", []) if isinstance(e, dict)
                   and e.get("status") == "done"), key=lambda e: e["frame"])
    if not done:
        raise LinkError(f"{out_dir}: bake.json lists no finished frame")
    lights = {}
    for entry in done:
        for name, light in entry["lights"].items():
            got = lights.setdefault(name, {"name": name, "strength": light.get("strength", 1.0),
                                           "density": {}, "contribution": {}})
            got["density"][entry["frame"]] = str(out_dir / light["shadow_density"])
            if light.get("contribution"):
                got["contribution"][entry["frame"]] = str(out_dir / light["contribution"])
    frames = [int(e["frame"]) for e in done]
    for light in lights.values():
        missing = [p for p in light["density"].values() if not Path(p).is_file()]
        if engine == "EEVEE" and len(light["contribution"]) < len(frames):
            raise LinkError(f"{out_dir}: light '{light['name']}' has no per-light renders (an "
                            "EEVEE link reads them; a data-pass bake needs Cycles)")
        missing += [p for p in light["contribution"].values() if not Path(p).is_file()]
        if missing:
            raise LinkError(f"{out_dir}: light '{light['name']}': missing {missing[0]}")
    return engine, list(lights.values()), frames


def _sequence_node(tree, record, label, files: dict, frames):
    """An Image node reading ``files`` ({frame: path}) as an image sequence, frame F -> file F
    (after the baked range: the last file; before it Blender finds none: no shadow),
    non-colour."""
    first = frames[0]
    image = bpy.data.images.load(files[first], check_existing=False)
    image.name = f"{NODE_PREFIX}: {label}"
    image.source = "SEQUENCE" if len(frames) > 1 else "FILE"
    image.colorspace_settings.is_data = True
    record["images"].append(image.name)
    node = _new_node(tree, record, "CompositorNodeImage", label)
    node.image = image
    if len(frames) > 1:
        node.frame_start = first
        node.frame_offset = first - 1
        node.frame_duration = frames[-1] - first + 1
        node.use_auto_refresh = True
    return node


def _new_node(tree, record, kind, label):
    node = tree.nodes.new(kind)
    node.label = f"{NODE_PREFIX}: {label}" if label else NODE_PREFIX
    record["nodes"].append(node.name)
    return node


# ------------------------------------------------------------------------- settings applied

def _set(record, owner_key, owner, attr, value):
    """Set ``owner.attr`` to ``value``, recording the old value once under ``owner_key``."""
    old = getattr(owner, attr)
    if old == value:
        return
    record["settings"].setdefault(owner_key, {}).setdefault(attr, old)
    setattr(owner, attr, value)


def _owner(scene, key):
    """The datablock a settings key of the record names: 'render', 'object:<name>'."""
    kind, _, name = key.partition(":")
    if kind == "render":
        return scene.render
    if kind == "object":
        return scene.objects.get(name)
    if kind == "light":  # a light datablock's Cycles settings
        data = bpy.data.lights.get(name)
        return data.cycles if data is not None else None
    if kind == "world":
        return bpy.data.worlds.get(name)
    return None


def baked_world(manifest, out_dir, engine, light_names) -> dict | None:
    """The world entry of a bake with the world pass, as ``baked_lights``' lights (``name``:
    ``compositor.world_label``, ``strength``, ``density`` and ``contribution`` {frame: path},
    ``frames``: the frames that have it), or None when no done frame has one. LinkError naming
    the folder for a missing file."""
    out_dir = Path(out_dir)
    world = {"name": compositor.world_label(light_names), "strength": 1.0, "density": {},
             "contribution": {}, "frames": []}
    for entry in manifest.get("frames", []):
        got = entry.get("world") if isinstance(entry, dict) and entry.get(
            "status") == "done" else None
        if not isinstance(got, dict) or "shadow_density" not in got:
            continue
        world["strength"] = got.get("strength", 1.0)
        world["density"][entry["frame"]] = str(out_dir / got["shadow_density"])
        if got.get("contribution"):
            world["contribution"][entry["frame"]] = str(out_dir / got["contribution"])
        world["frames"].append(int(entry["frame"]))
    if not world["frames"]:
        return None
    world["frames"].sort()
    if engine == "EEVEE" and len(world["contribution"]) < len(world["frames"]):
        raise LinkError(f"{out_dir}: the world has no world-only renders (an EEVEE link reads "
                        "them)")
    paths = list(world["density"].values()) + list(world["contribution"].values())
    missing = [p for p in paths if not Path(p).is_file()]
    if missing:
        raise LinkError(f"{out_dir}: the world: missing {missing[0]}")
    return world


def _apply_world_settings(scene, record, engine, view_layer):
    """The world pass's settings: the casters hide no sky; Cycles: the world alone in the light
    group ``<LIGHTGROUP_PREFIX>world``. Returns that group's name (EEVEE: None)."""
    for obj in export.shadow_casters_to_hide(scene):
        for attr in compositor.HIDE_FROM_SKY:
            _set(record, f"object:{obj.name}", obj, attr, False)
    if engine != "CYCLES":
        return None
    name = f"{LIGHTGROUP_PREFIX}world"
    if view_layer.lightgroups.get(name) is None:
        view_layer.lightgroups.add(name=name)
        record["lightgroups"].append(name)
    _set(record, f"world:{scene.world.name}", scene.world, "lightgroup", name)
    return name


def _apply_render_settings(scene, record, engine, light_objs, view_layer):
    _set(record, "render", scene.render, "engine", compat.render_engine_id(engine))
    _set(record, "render", scene.render, "use_compositing", True)
    for obj in export.shadow_casters_to_hide(scene):
        _set(record, f"object:{obj.name}", obj, "visible_shadow", False)
    for obj in export.stand_ins_to_hide(scene):
        _set(record, f"object:{obj.name}", obj, "visible_camera", False)
    groups = []
    if engine == "CYCLES":
        for i, obj in enumerate(light_objs):
            name = f"{LIGHTGROUP_PREFIX}{i}"
            if view_layer.lightgroups.get(name) is None:
                view_layer.lightgroups.add(name=name)
                record["lightgroups"].append(name)
            _set(record, f"object:{obj.name}", obj, "lightgroup", name)
            # light-sampled only, as in the bake's own render (operators/bake/passes.py): the
            # casters would still stop the light's BSDF-sampled (MIS) rays
            _set(record, f"light:{obj.data.name}", obj.data.cycles,
                 "use_multiple_importance_sampling", False)
            groups.append(name)
    return groups


# ------------------------------------------------------------------------- link / unlink

def _links_from(tree, socket):
    return [lk for lk in tree.links if lk.from_socket == socket]


def _link_key(lk) -> list:
    return [lk.from_node.name, lk.from_socket.identifier, lk.to_node.name,
            lk.to_socket.identifier]


def _render_layers(tree, scene, record, view_layer):
    nodes = [n for n in tree.nodes if n.bl_idname == "CompositorNodeRLayers"
             and n.layer == view_layer.name and n.scene in (None, scene) and not n.mute]
    if nodes:
        return nodes
    rl = _new_node(tree, record, "CompositorNodeRLayers", "Render Layers")
    rl.scene = scene
    rl.layer = view_layer.name
    return [rl]


def _insert_group(tree, scene, record, rl, group, lights, groups, frames):
    """The group node between ``rl``'s Image and what it fed (or the composite output);
    returns it."""
    node = _new_node(tree, record, "CompositorNodeGroup", "")
    node.node_tree = group
    node.location = (rl.location.x + 300, rl.location.y - 200)
    image_out = rl.outputs["Image"]
    targets = []
    for lk in _links_from(tree, image_out):
        record["links"].append(_link_key(lk))
        targets.append(lk.to_socket)
        tree.links.remove(lk)
    if not targets:
        socket, made, iface = compat.compositor_output_socket(tree)
        record["nodes"].extend(made)
        if iface is not None:
            record["interface"].append(iface)
        for lk in list(socket.links):
            record["links"].append(_link_key(lk))
            tree.links.remove(lk)
        targets.append(socket)
    tree.links.new(image_out, node.inputs["Image"])
    for socket in targets:
        tree.links.new(node.outputs["Image"], socket)
    for i, light in enumerate(lights):
        light_in, density_in, strength_in = compositor.socket_names(light["name"])
        dens = _sequence_node(tree, record, f"{light['name']} density", light["density"],
                              frames)
        tree.links.new(dens.outputs["Image"], node.inputs[density_in])
        if groups:
            out = compat.render_layer_output(rl, f"Combined_{groups[i]}")
        else:
            out = _sequence_node(tree, record, f"{light['name']} light",
                                 light["contribution"], frames).outputs["Image"]
        tree.links.new(out, node.inputs[light_in])
        node.inputs[strength_in].default_value = float(light["strength"])
    return node


def _insert_world(tree, record, rl, node, world, lightgroup):
    """Feed the group ``node`` of ``rl`` the world's density sequence, its light
    (``lightgroup``'s pass of ``rl``, or the world-only renders) and its strength."""
    light_in, density_in, strength_in = compositor.socket_names(world["name"])
    dens = _sequence_node(tree, record, f"{world['name']} density", world["density"],
                          world["frames"])
    tree.links.new(dens.outputs["Image"], node.inputs[density_in])
    if lightgroup is not None:
        out = compat.render_layer_output(rl, f"Combined_{lightgroup}")
    else:
        out = _sequence_node(tree, record, f"{world['name']} light", world["contribution"],
                             world["frames"]).outputs["Image"]
    tree.links.new(out, node.inputs[light_in])
    node.inputs[strength_in].default_value = float(world["strength"])


def link(scene, out_dir, manifest, *, view_layer=None) -> dict:
    """Link the bake in ``out_dir`` (its bake.json dict ``manifest``, from
    ``bake.read_manifest``) into ``scene``'s compositor; a scene already linked is unlinked
    first. ``view_layer``: the view layer's name (default: the context's). Returns the record
    (what ``unlink`` undoes). LinkError naming the folder, light or setting when it cannot be
    linked; nothing is changed then."""
    engine, lights, frames = baked_lights(manifest, out_dir)
    world = baked_world(manifest, out_dir, engine, [light["name"] for light in lights])
    if world is not None and scene.world is None:
        raise LinkError(f"{out_dir}: baked with the world pass, but scene '{scene.name}' has "
                        "no world")
    vl = _view_layer(scene, view_layer)
    light_objs = []
    for light in lights:
        obj = scene.objects.get(light["name"])
        if obj is None or obj.type != "LIGHT":
            raise LinkError(f"{out_dir}: baked light '{light['name']}' is not a light of scene "
                            f"'{scene.name}'")
        light_objs.append(obj)
    size = list(manifest["settings"].get("resolution", render.effective_resolution(scene)))
    if list(render.effective_resolution(scene)) != size:
        w, h = render.effective_resolution(scene)
        raise LinkError(f"{out_dir}: baked at {size[0]}x{size[1]} pixels, but scene "
                        f"'{scene.name}' renders at {w}x{h}: set the resolution to the bake's")
    unlink(scene)
    record = {"directory": str(Path(out_dir).resolve()), "engine": engine,
              "view_layer": vl.name, "tree_state": compat.compositor_link_state(scene),
              "nodes": [], "links": [], "interface": [], "images": [], "lightgroups": [],
              "settings": {}}
    tree, made = compat.linked_compositor_tree(scene)
    record["nodes"].extend(made)
    try:
        groups = _apply_render_settings(scene, record, engine, light_objs, vl)
        group = compositor.build_group([light["name"] for light in lights]
                                       + ([world["name"]] if world is not None else []))
        world_group = None if world is None else _apply_world_settings(scene, record, engine,
                                                                       vl)
        for rl in _render_layers(tree, scene, record, vl):
            node = _insert_group(tree, scene, record, rl, group, lights, groups, frames)
            if world is not None:
                _insert_world(tree, record, rl, node, world, world_group)
    except Exception:
        scene[RECORD_KEY] = json.dumps(record)
        unlink(scene)
        raise
    scene[RECORD_KEY] = json.dumps(record)
    return record


def unlink(scene) -> bool:
    """Undo ``link``: remove the nodes, images and light groups it made, put the user's links
    and every setting it changed back. Returns False when ``scene`` was not linked."""
    record = record_of(scene)
    if record is None:
        return False
    tree = compat.scene_compositor(scene)
    if tree is not None:
        for name in record["nodes"]:
            node = tree.nodes.get(name)
            if node is not None:
                tree.nodes.remove(node)
        for from_node, from_id, to_node, to_id in record["links"]:
            a, b = tree.nodes.get(from_node), tree.nodes.get(to_node)
            if a is None or b is None:
                continue
            out = next((s for s in a.outputs if s.identifier == from_id), None)
            inp = next((s for s in b.inputs if s.identifier == to_id), None)
            if out is not None and inp is not None:
                tree.links.new(out, inp)
        for identifier in record["interface"]:
            compat.remove_interface_socket(tree, identifier)
    for name in record["images"]:
        image = bpy.data.images.get(name)
        if image is not None and image.users == 0:
            bpy.data.images.remove(image)
    for key, values in record["settings"].items():
        owner = _owner(scene, key)
        for attr, value in ([] if owner is None else values.items()):
            setattr(owner, attr, value)
    vl = scene.view_layers.get(record["view_layer"])
    for name in record["lightgroups"] if vl is not None else ():
        compat.remove_lightgroup(scene, vl, name)
    compat.restore_compositor_link_state(scene, record["tree_state"])
    del scene[RECORD_KEY]
    return True


def link_after_bake(scene, out_dir, manifest) -> str | None:
    """What the UI bake calls once it has finished: link ``out_dir`` (its bake.json dict
    ``manifest``) when ``scene.softshadow.link_compositor`` is on. Returns None when off, else
    a line for the bake's report: where it is linked, or why it could not be (LinkError; the
    bake's files stay as they are)."""
    settings = getattr(scene, "softshadow", None)
    if settings is None or not settings.link_compositor:
        return None
    try:
        link(scene, out_dir, manifest)
    except LinkError as exc:
        return f"compositor not linked: {exc}"
    return f"compositor linked to {out_dir}"
