"""What the export (and the bake's render) cannot read as the file means it: missing libraries,
missing linked data, missing world images and failed (blocked) drivers, each by name.

``missing_inputs(scene)`` lists them as plain dicts (JSON-ready; bake.json's ``dropped``):

| kind          | keys                                  | what it is                               |
| ------------- | ------------------------------------- | ---------------------------------------- |
| ``library``   | ``name``, ``path`` (absolute)         | a linked .blend that could not be read   |
| ``linked``    | ``type``, ``name``, ``library``       | a linked datablock the scene uses, left  |
|               |                                       | as an empty stand-in (``is_missing``)    |
| ``image``     | ``name``, ``path``, ``world``         | an image file the world's nodes use,     |
|               |                                       | neither on disk nor packed (the render)  |
| ``driver``    | ``owner``, ``name``, ``data_path``,   | a driver on something the export reads   |
|               | ``index``, ``expression``             | (a light, a primitive, their data, their |
|               |                                       | parents) that failed: a Python           |
|               |                                       | expression Blender blocks when scripts   |
|               |                                       | do not auto-run, or one that errors      |

Each dict also has ``message``: the case in words. ``missing_line(items)`` is them all on one
line. A driver counts when Blender marked it invalid (``Driver.is_valid`` False) once the scene
was evaluated: expressions Blender evaluates without Python (``is_simple_expression``) or in its
restricted mode (``max([frame, 2])``) are valid and not reported; a blocked one evaluates to 0.
The same on 4.2, 4.5 and 5.0 (``Library.is_missing``, ``ID.is_missing``, ``Driver.is_valid``).
The scene is read only.
"""

import os

import bpy

from .. import compat
from .scene import _depsgraph_for, light_objects, primitive_objects


def _library_path(lib) -> str:
    """A library's absolute path ('//' is relative to the file that links it)."""
    return bpy.path.abspath(lib.filepath, library=lib.parent)


def _libraries():
    return [{"kind": "library", "name": lib.name, "path": _library_path(lib),
             "message": f"library '{_library_path(lib)}' is missing"}
            for lib in bpy.data.libraries if lib.is_missing]


def _scene_ids(scene):
    """(type word, ID) of what the scene uses: its collections, objects and their data."""
    for coll in scene.collection.children_recursive:
        yield "collection", coll
    for obj in scene.objects:
        yield "object", obj
        if obj.data is not None:
            yield "object data", obj.data
    if scene.world is not None:
        yield "world", scene.world


def _linked(scene):
    out, seen = [], set()
    for word, idb in _scene_ids(scene):
        if idb.is_missing and (word, idb.name) not in seen:
            seen.add((word, idb.name))
            lib = idb.library.name if idb.library is not None else None
            out.append({"kind": "linked", "type": word, "name": idb.name, "library": lib,
                        "message": f"linked {word} '{idb.name}' is missing (library "
                                   f"'{lib}')"})
    return out


def _node_images(tree, seen):
    """The images of ``tree``'s nodes, node groups included (each group once)."""
    for node in tree.nodes:
        group = getattr(node, "node_tree", None)
        if group is not None and group.name not in seen:
            seen.add(group.name)
            yield from _node_images(group, seen)
        image = getattr(node, "image", None)
        if image is not None:
            yield image


def _world_images(scene):
    world = scene.world
    tree = compat.world_node_tree(world)
    out, seen = [], set()
    for image in (_node_images(tree, set()) if tree is not None else ()):
        if image.name in seen or image.packed_file is not None or image.source not in (
                "FILE", "MOVIE"):
            continue
        seen.add(image.name)
        path = bpy.path.abspath(image.filepath, library=image.library)
        if not os.path.isfile(path):
            out.append({"kind": "image", "name": image.name, "path": path, "world": world.name,
                        "message": f"image '{image.name}' of world '{world.name}' is missing: "
                                   f"{path}"})
    return out


def _read_ids(scene, view_layer):
    """(owner word, ID) the export reads: lights, primitives, their data and parents."""
    seen = set()
    for obj in [*light_objects(scene, view_layer), *primitive_objects(scene, view_layer)]:
        chain, parent = [], obj
        while parent is not None:
            chain.append(("Object", parent))
            parent = parent.parent
        if obj.data is not None:
            chain.append(("Light" if obj.type == "LIGHT" else "Object data", obj.data))
        for word, idb in chain:
            if idb.as_pointer() not in seen:
                seen.add(idb.as_pointer())
                yield word, idb


def _drivers(scene, view_layer):
    out = []
    for word, idb in _read_ids(scene, view_layer):
        anim = idb.animation_data
        for fcurve in (anim.drivers if anim is not None else ()):
            driver = fcurve.driver
            if driver.is_valid:
                continue
            where = f"{fcurve.data_path}[{fcurve.array_index}]" if _is_array(idb, fcurve) \
                else fcurve.data_path
            out.append({"kind": "driver", "owner": word, "name": idb.name,
                        "data_path": fcurve.data_path, "index": fcurve.array_index,
                        "expression": driver.expression,
                        "message": f"{word} '{idb.name}': driver on {where} failed "
                                   f"({driver.expression!r}: a Python expression, blocked "
                                   "when scripts do not auto-run, or an error); it gives 0"})
    return out


def _is_array(idb, fcurve) -> bool:
    try:
        return len(idb.path_resolve(fcurve.data_path)) > 0
    except (TypeError, ValueError):
        return False


def missing_inputs(scene, depsgraph=None, *, render=True) -> list[dict]:
    """Missing libraries, missing linked data the scene uses, missing images of the world
    (only with ``render``: the bake renders it, the export does not read it) and failed drivers
    on what the export reads (see the module docstring), in that order; [] when the file is
    whole. Evaluates the depsgraph (as the export does) so that drivers have run."""
    depsgraph = _depsgraph_for(scene, depsgraph)
    view_layer = getattr(depsgraph, "view_layer", None)
    images = _world_images(scene) if render else []
    return [*_libraries(), *_linked(scene), *images, *_drivers(scene, view_layer)]


def missing_line(items) -> str:
    """``items`` (from missing_inputs) as one line: how many, then each message."""
    return (f"{len(items)} input(s) missing or blocked: "
            + "; ".join(item["message"] for item in items))
