"""The whole scene as the engine's scene description: which objects export (what the render
sees), the engine's own validation of the result, the bake's cheap pre-check, and which
objects the bake hides (engine shadows it replaces, stand-ins the camera must not see).

What the render sees: an object renders when it is not hidden from render and one of its
collections renders in the view layer (no collection on the way from the scene's collection
is disabled in renders or excluded). Instances (collection instances, linked characters,
Geometry Nodes instances of objects) come from ``depsgraph.object_instances`` with their own
world matrix, named "<instancer>/<object>"; their instancer must render.
"""

import re

import bpy

from ...softshadow_addon.scene import FORMAT, VERSION, parse_scene
from .. import signals
from .checks import ExportError
from .lights import light_entry
from .primitives import MAX_PRIMITIVES, Seen, primitive_entries, seen_object
from .world import world_block


def is_generated(obj):
    """True for geometry made by Soft Shadows' generator (export ignores it)."""
    return bool(obj.softshadow.generated)


def rendered_collections(view_layer):
    """Pointers of the collections whose objects render in ``view_layer``: the scene's
    collection and every child reached without passing an excluded layer collection or a
    collection disabled in renders."""
    out, todo = set(), [view_layer.layer_collection]
    while todo:
        lc = todo.pop()
        if lc.exclude or lc.collection.hide_render:
            continue
        out.add(lc.collection.as_pointer())
        todo.extend(lc.children)
    return out


def _view_layer_of(scene, view_layer):
    return view_layer if view_layer is not None else (
        bpy.context.view_layer if bpy.context.scene == scene else scene.view_layers[0])


def _rendered_objects(view_layer):
    """Pointers of the objects linked to a collection of :func:`rendered_collections` (one
    walk over the collections: ``Object.users_collection`` scans them all for each object)."""
    out, todo = set(), [view_layer.layer_collection]
    while todo:
        lc = todo.pop()
        if lc.exclude or lc.collection.hide_render:
            continue
        out.update(o.as_pointer() for o in lc.collection.objects)
        todo.extend(lc.children)
    return out


def _render_test(scene, view_layer):
    """A function telling whether an object of ``scene`` renders in the view layer."""
    shown = _rendered_objects(_view_layer_of(scene, view_layer))

    def renders(obj):
        return not obj.hide_render and obj.as_pointer() in shown
    return renders


def _is_primitive(obj):
    ss = obj.softshadow
    return ss.kind != "NONE" and ss.enabled and not ss.generated


def primitive_objects(scene, view_layer=None):
    """Objects of ``scene`` that export as primitives: kind != NONE, enabled, rendered (see
    the module docstring), not generated; sorted by name so that the description is stable.
    Instances are not objects of the scene: see :func:`seen_primitives`."""
    renders = _render_test(scene, view_layer)
    return sorted((o for o in scene.objects if _is_primitive(o) and renders(o)),
                  key=lambda o: o.name)


def primitive_instances(scene, depsgraph, view_layer=None):
    """The primitives the render sees through instances (``depsgraph.object_instances``):
    a :class:`Seen` per instance, with its world matrix, sorted by name ("<instancer>/<object>",
    "#2", "#3" added to repeats)."""
    renders = _render_test(scene, view_layer)
    out, count = [], {}
    for inst in depsgraph.object_instances:
        if not inst.is_instance or inst.parent is None:
            continue
        orig = inst.object.original
        parent = inst.parent.original
        if orig == parent or inst.object.type != orig.type:
            continue  # an object's own evaluated geometry (a curve's mesh), not an instance
        if not _is_primitive(orig) or orig.hide_render or not renders(parent):
            continue
        name = f"{parent.name}/{orig.name}"
        count[name] = count.get(name, 0) + 1
        if count[name] > 1:
            name = f"{name} #{count[name]}"
        out.append(Seen(orig, orig.evaluated_get(depsgraph), inst.matrix_world.copy(), name,
                        depsgraph))
    return sorted(out, key=lambda s: s.name)


def seen_primitives(scene, depsgraph, view_layer=None):
    """Every primitive the render sees: the scene's own primitive objects (by name), then the
    instanced ones (:func:`primitive_instances`)."""
    own = [seen_object(o, depsgraph) for o in primitive_objects(scene, view_layer)]
    return own + primitive_instances(scene, depsgraph, view_layer)


def light_objects(scene, view_layer=None):
    """Light objects of ``scene`` whose data casts primitive soft shadows and that render (as
    for :func:`primitive_objects`), sorted by name."""
    renders = _render_test(scene, view_layer)
    return sorted((o for o in scene.objects
                   if o.type == "LIGHT" and o.data.softshadow.enabled and renders(o)),
                  key=lambda o: o.name)


def has_instanced_primitive(scene):
    """True when a collection instance in ``scene`` holds a primitive object (cheap: no
    depsgraph; an instance's own render visibility is not checked)."""
    for o in scene.objects:
        coll = o.instance_collection if o.instance_type == "COLLECTION" else None
        if coll is not None and any(_is_primitive(c) for c in coll.all_objects):
            return True
    return False


def bake_blockers(scene):
    """Why ``scene`` cannot be baked, cheaply (no export): no camera, no light casting primitive
    soft shadows, no shadow primitive; None when it can be tried. A sentence for the bake
    button's tooltip and the refused call's error."""
    if scene is None:
        return "No scene to bake"
    if scene.camera is None:
        return (f"Scene '{scene.name}' has no camera: add one and make it the scene's camera "
                "(Scene properties > Camera)")
    renders = _render_test(scene, None)  # (it runs at every redraw of the button: no sorting)
    if not any(o.type == "LIGHT" and o.data.softshadow.enabled and renders(o)
               for o in scene.objects):
        return (f"Scene '{scene.name}' has no light that casts primitive soft shadows: enable "
                "Casts Primitive Soft Shadows on a light (Light properties)")
    if (not any(_is_primitive(o) and renders(o) for o in scene.objects)
            and not has_instanced_primitive(scene)):
        return (f"Scene '{scene.name}' has no shadow primitive: make one (Add > Shadow "
                "Primitive, or the Soft Shadows tab's converters)")
    return None


def _depsgraph_for(scene, depsgraph):
    if depsgraph is not None:
        return depsgraph
    if bpy.context.scene == scene:
        with signals.held_during_blender():   # it runs the depsgraph handlers
            return bpy.context.evaluated_depsgraph_get()
    return scene.view_layers[0].depsgraph


def _engine_check(desc):
    """Run the engine's own validation; its message gains the name of the object at fault."""
    try:
        parse_scene(desc)
    except ValueError as exc:
        msg = str(exc)
        m = re.match(r"\s*(lights|primitives)\[(\d+)\]", msg)
        if m and int(m.group(2)) < len(desc[m.group(1)]):
            name = desc[m.group(1)][int(m.group(2))].get("object", "?")
            msg = f"Object '{name}': {msg}"
        raise ExportError(msg) from exc


def scene_description(scene, depsgraph=None, *, require_lights=True, with_world=False):
    """The engine's scene description of ``scene`` as a plain dict (JSON-ready).

    ``depsgraph`` gives evaluated positions (default: the context's evaluated depsgraph when
    ``scene`` is the context scene); only objects of its view layer are exported. Raises
    ExportError (naming object and field) for bad input, for more than MAX_PRIMITIVES
    primitives, and, with ``require_lights``, when no light casts primitive soft shadows.
    ``with_world``: also the world's block (export/world.py; docs/world.md), when it has one.
    """
    depsgraph = _depsgraph_for(scene, depsgraph)
    view_layer = getattr(depsgraph, "view_layer", None)
    lights = [light_entry(o, depsgraph) for o in light_objects(scene, view_layer)]
    if require_lights and not lights:
        raise ExportError(f"Scene '{scene.name}': no light casts primitive soft shadows; enable "
                          "'Casts Primitive Soft Shadows' on a light (Light properties)")
    prims = []
    for seen in seen_primitives(scene, depsgraph, view_layer):
        prims.extend(primitive_entries(seen.obj, depsgraph, seen=seen))
        if len(prims) > MAX_PRIMITIVES:
            raise ExportError(f"Object '{seen.name}': the scene has more than the limit of "
                              f"{MAX_PRIMITIVES} primitives with it (lower the curve "
                              "resolution or use fewer points)")
    settings = {g.name: g.blend for g in scene.softshadow.groups}
    names = sorted({p["group"] for p in prims if p.get("group")})
    desc = {
        "format": FORMAT,
        "version": VERSION,
        "lights": lights,
        "primitives": prims,
        "groups": {n: {"blend": settings.get(n, "sum")} for n in names},
        "combine": scene.softshadow.combine,
    }
    block = world_block(scene) if with_world else None
    if block is not None:
        desc["world"] = block
    _engine_check(desc)
    return desc


RENDERED_TYPES = ("MESH", "CURVE", "META")  # primitive objects that render surfaces themselves


def shadow_casters_to_hide(scene):
    """Objects whose engine (Cycles/EEVEE) shadows the bake turns off: generated geometry of
    primitives, primitive objects that render a surface themselves (bevelled curves, metaballs,
    meshes of kind TRIANGLES) and every ``shadow_of`` mesh of an enabled primitive. No
    duplicates, sorted by name."""
    out = {o.name: o for o in scene.objects if is_generated(o)}
    for o in primitive_objects(scene):
        if o.type in RENDERED_TYPES:
            out[o.name] = o
        target = o.softshadow.shadow_of
        if target is not None and target.name in scene.objects:
            out[target.name] = target
    return [out[k] for k in sorted(out)]


def _editable(obj):
    return obj.library is None or obj.override_library is not None


def stand_ins_to_hide(scene):
    """Objects the bake hides from the camera (``visible_camera`` off; the bake's state table
    restores it): generated geometry, primitive objects that render a surface themselves
    (bevelled curves, metaballs, meshes) and proxies (``shadow_of`` set), unless their
    ``show_in_bake`` is on; local or overridden objects only. Sorted by name."""
    return sorted((o for o in scene.objects
                   if not o.softshadow.show_in_bake and _editable(o)
                   and (is_generated(o) or o.softshadow.shadow_of is not None
                        or (o.softshadow.kind != "NONE" and o.type in RENDERED_TYPES))),
                  key=lambda o: o.name)
