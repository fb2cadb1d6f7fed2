"""The whole scene as the engine's scene description: which objects export, the engine's own
validation of the result, and which objects' engine shadows the bake turns off.
"""

import re

import bpy

from ...softshadow_addon.scene import FORMAT, VERSION, parse_scene
from .checks import ExportError
from .lights import light_entry
from .primitives import MAX_PRIMITIVES, primitive_entries


def is_generated(obj):
    """True for geometry made by Soft Shadows' generator (export ignores it)."""
    return bool(obj.softshadow.generated)


def _renders(obj, view_layer):
    return not obj.hide_render and (view_layer is None or obj.name in view_layer.objects)


def primitive_objects(scene, view_layer=None):
    """Objects of ``scene`` that export as primitives: kind != NONE, enabled, rendered (not
    hidden from render; in ``view_layer``'s non-excluded collections when given), not
    generated; sorted by name so that the description is stable."""
    return sorted((o for o in scene.objects
                   if o.softshadow.kind != "NONE" and o.softshadow.enabled
                   and _renders(o, view_layer) and not is_generated(o)), key=lambda o: o.name)


def light_objects(scene, view_layer=None):
    """Light objects of ``scene`` whose data casts primitive soft shadows and that render (as
    for :func:`primitive_objects`), sorted by name."""
    return sorted((o for o in scene.objects
                   if o.type == "LIGHT" and o.data.softshadow.enabled
                   and _renders(o, view_layer)), key=lambda o: o.name)


def _depsgraph_for(scene, depsgraph):
    if depsgraph is not None:
        return depsgraph
    if bpy.context.scene == scene:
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


def scene_description(scene, depsgraph=None, *, require_lights=True):
    """The engine's scene description of ``scene`` as a plain dict (JSON-ready).

    ``depsgraph`` gives evaluated positions (default: the context's evaluated depsgraph when
    ``scene`` is the context scene); only objects of its view layer are exported. Raises
    ExportError (naming object and field) for bad input, for more than MAX_PRIMITIVES
    primitives, and, with ``require_lights``, when no light casts primitive soft shadows.
    """
    depsgraph = _depsgraph_for(scene, depsgraph)
    view_layer = getattr(depsgraph, "view_layer", None)
    lights = [light_entry(o, depsgraph) for o in light_objects(scene, view_layer)]
    if require_lights and not lights:
        raise ExportError(f"Scene '{scene.name}': no light casts primitive soft shadows; enable "
                          "'Casts Primitive Soft Shadows' on a light (Light properties)")
    prims = []
    for obj in primitive_objects(scene, view_layer):
        prims.extend(primitive_entries(obj, depsgraph))
        if len(prims) > MAX_PRIMITIVES:
            raise ExportError(f"Object '{obj.name}': the scene has more than the limit of "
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
