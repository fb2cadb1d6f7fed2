"""The scene settings the bake changes, from one table: snapshot, restore, signature.

``SCENE_SETTINGS``, ``VIEW_LAYER_SETTINGS`` and ``OBJECT_SETTINGS`` list every setting the bake
may change. ``scene_state(scene)`` snapshots them and restores them at exit (success, error or
cancel); ``state_signature(scene)`` gives the same settings as plain values, plus the
compositor's nodes and links (which ``render.isolated_compositor`` restores), to compare before
and after a bake. Adding a setting to a table adds it to all three.
"""

from __future__ import annotations

from contextlib import contextmanager

import bpy

from .. import compat, signals

#: (group, the datablock of the scene holding the settings, setting names); restored in
#: reverse order (samples before the engine that reads them)
SCENE_SETTINGS = (
    ("render", lambda scene: scene.render,
     ("engine", "resolution_x", "resolution_y", "resolution_percentage", "use_compositing",
      "use_sequencer", "use_border", "use_crop_to_border", "filepath")),
    ("cycles", lambda scene: scene.cycles,
     ("samples", "use_denoising", "use_adaptive_sampling", "max_bounces")),
    ("eevee", lambda scene: scene.eevee, (compat.eevee_samples_attr(),)),
)
#: per view layer: its passes and whether it renders (its light groups are kept by name too)
VIEW_LAYER_SETTINGS = ("use_pass_position", "use_pass_z", "use_pass_normal", "use")
#: per object (``lightgroup`` where the object has one); the ray visibilities are the world
#: pass's (bake/world_pass.py HIDE_FROM_SKY)
OBJECT_SETTINGS = ("hide_render", "visible_shadow", "visible_camera", "lightgroup",
                   "visible_diffuse", "visible_glossy", "visible_transmission",
                   "visible_volume_scatter")
#: per world datablock (the scene's world): the world pass puts it in a light group
WORLD_SETTINGS = ("lightgroup",)
#: per light datablock of the scene's light objects: (settings group of the datablock, name)
LIGHT_SETTINGS = (("cycles", "use_multiple_importance_sampling"),)


def _scene_lights(scene) -> dict:
    """{light datablock name: datablock} of the scene's light objects."""
    return {obj.data.name: obj.data for obj in scene.objects if obj.type == "LIGHT"}


def snapshot(scene) -> dict:
    """The settings of the tables as they are now; ``world`` is the datablock (or None)."""
    return {
        **{group: {key: getattr(owner(scene), key) for key in keys}
           for group, owner, keys in SCENE_SETTINGS},
        "frame": (scene.frame_current, scene.frame_subframe),
        "world": scene.world,
        "world_settings": {} if scene.world is None else {
            scene.world.name: {key: getattr(scene.world, key) for key in WORLD_SETTINGS}},
        "view_layers": {vl.name: {**{key: getattr(vl, key) for key in VIEW_LAYER_SETTINGS},
                                  "lightgroups": [lg.name for lg in vl.lightgroups]}
                        for vl in scene.view_layers},
        "objects": {obj.name: {key: getattr(obj, key) for key in OBJECT_SETTINGS
                               if hasattr(obj, key)}
                    for obj in scene.objects},
        "lights": {name: {f"{group}.{key}": getattr(getattr(data, group), key)
                          for group, key in LIGHT_SETTINGS}
                   for name, data in _scene_lights(scene).items()},
    }


def restore(scene, snap: dict) -> None:
    """Put back what ``snapshot`` saw: settings changed since are set again, light groups added
    since are removed. View layers and objects removed since are skipped."""
    for name, values in snap["view_layers"].items():
        vl = scene.view_layers.get(name)
        if vl is None:
            continue
        for key in VIEW_LAYER_SETTINGS:
            setattr(vl, key, values[key])
        for lg in [lg.name for lg in vl.lightgroups if lg.name not in values["lightgroups"]]:
            compat.remove_lightgroup(scene, vl, lg)
    for name, values in snap["objects"].items():
        obj = scene.objects.get(name)
        if obj is not None:
            _set_changed(obj, values)
    lights = _scene_lights(scene)
    for name, values in snap["lights"].items():
        if name in lights:
            for group, key in LIGHT_SETTINGS:
                _set_changed(getattr(lights[name], group), {key: values[f"{group}.{key}"]})
    scene.world = snap["world"]
    for name, values in snap["world_settings"].items():
        world = bpy.data.worlds.get(name)
        if world is not None:
            _set_changed(world, values)
    for group, owner, _keys in reversed(SCENE_SETTINGS):
        _set_changed(owner(scene), snap[group])
    if (scene.frame_current, scene.frame_subframe) != snap["frame"]:
        scene.frame_set(snap["frame"][0], subframe=snap["frame"][1])


def _set_changed(owner, values: dict) -> None:
    for key, value in values.items():
        if getattr(owner, key) != value:
            setattr(owner, key, value)


@contextmanager
def scene_state(scene):
    """Snapshot what the bake may change; restore it at exit (success, error or cancel)."""
    snap = snapshot(scene)
    try:
        yield
    finally:
        with signals.held_during_blender():  # a Ctrl-C here cannot leave it half restored
            restore(scene, snap)


def _compositor_signature(scene) -> dict:
    if compat.VERSION >= (5, 0):
        tree = scene.compositing_node_group
        head = {"group": tree.name if tree is not None else None}
    else:
        tree = scene.node_tree
        head = {"use_nodes": scene.use_nodes}
    if tree is None or len(tree.nodes) == 0:  # 4.x: an empty tree left by use_nodes = no tree
        return head
    head["nodes"] = sorted((n.name, n.bl_idname, n.mute) for n in tree.nodes)
    head["links"] = sorted((lk.from_node.name, lk.from_socket.identifier, lk.to_node.name,
                            lk.to_socket.identifier) for lk in tree.links)
    return head


def state_signature(scene) -> dict:
    """Every setting the bake may change, as plain values (compare before and after a bake):
    the tables' settings (world by name, frame, view layers with their light groups, objects)
    and the compositor's nodes, mute flags and links."""
    signature = snapshot(scene)
    signature["world"] = scene.world.name if scene.world else None
    signature["compositor"] = _compositor_signature(scene)
    return signature
