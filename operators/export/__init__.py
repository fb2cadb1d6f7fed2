"""The Blender scene as the engine's scene description (the engine's format and version:
``softshadow_addon.scene.FORMAT`` and ``VERSION``).

Conventions: world coordinates (evaluated, depsgraph positions: animation, constraints and
parents applied), world units, radians. A direction of a sun, spot or area light is -Z of the
light's world matrix, normalised: the way its light travels. Every light and primitive entry also
carries ``"object"``: the Blender object's name (extra keys are allowed by the format).

What becomes what (``Object.softshadow.kind``):

| kind      | object        | entries                                                           |
| --------- | ------------- | ----------------------------------------------------------------- |
| SPHERE    | empty, SPHERE | one sphere: centre = origin, r = display size x max world scale   |
| SEGMENTS  | curve         | one segment per consecutive point pair (Bezier sampled, cyclic    |
|           |               | closed); r = point radius x bevel depth x max world scale         |
| TRIANGLES | curve         | one triangle per three-point spline; radii as for SEGMENTS        |
| TRIANGLES | mesh          | one triangle per face triangle; r = mesh_radius (world units)     |
| METABALL  | metaball      | BALL -> sphere, CAPSULE -> segment; one group named after object  |

Every radius is then multiplied by ``radius_scale``; the falloff radius (the paper's r_ss) is
``falloff_scale x radius``, except for metaballs, see :func:`metaball_radii`.

Bad input raises :class:`ExportError` naming the object and the field, before anything is
returned; this package never changes the scene.

| module           | what it holds                                                           |
| ---------------- | ----------------------------------------------------------------------- |
| ``checks``       | :class:`ExportError`, finite vectors, positive radii, world scale       |
| ``primitives``   | one builder per kind: an object's primitive entries                     |
| ``lights``       | one builder per light type: a light's entry                             |
| ``scene``        | what the render sees (objects, instances), :func:`scene_description`,   |
|                  | the bake's pre-check, the casters and stand-ins the bake hides          |
| ``missing``      | missing libraries, missing linked data, failed (blocked) drivers        |
| ``world``        | the scene's world as the engine's ``world`` block (uniform Background)  |
"""

from .checks import ExportError, world_scale
from .lights import light_entry, light_warnings
from .missing import missing_inputs, missing_line
from .primitives import (
    MAX_MESH_TRIANGLES,
    MAX_PRIMITIVES,
    Seen,
    curve_polylines,
    metaball_radii,
    primitive_entries,
)
from .scene import (
    FORMAT,
    RENDERED_TYPES,
    VERSION,
    bake_blockers,
    has_instanced_primitive,
    is_generated,
    light_objects,
    primitive_instances,
    primitive_objects,
    rendered_collections,
    scene_description,
    seen_primitives,
    shadow_casters_to_hide,
    stand_ins_to_hide,
)

__all__ = [
    "FORMAT", "MAX_MESH_TRIANGLES", "MAX_PRIMITIVES", "RENDERED_TYPES", "VERSION",
    "ExportError", "Seen", "bake_blockers", "curve_polylines", "has_instanced_primitive",
    "is_generated", "light_entry", "light_objects", "light_warnings", "metaball_radii",
    "missing_inputs", "missing_line", "primitive_entries", "primitive_instances",
    "primitive_objects", "rendered_collections", "scene_description", "seen_primitives",
    "shadow_casters_to_hide", "stand_ins_to_hide", "world_scale",
]
