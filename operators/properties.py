"""Settings stored in the .blend: per object, per light (on the light *data*) and per scene.

- ``Object.softshadow`` (:class:`SOFTSHADOW_PG_object`): what kind of shadow primitive the object
  stands for, how its radii are scaled, its blend group, and the mesh whose own engine shadow it
  replaces (the capsule-shadow proxy workflow). Radii are *derived* from the object (empty display
  size, curve bevel depth and point radius, metaball element radius) times ``radius_scale``.
- ``Light.softshadow`` (:class:`SOFTSHADOW_PG_light`): whether the light casts primitive soft
  shadows, and how strongly (0 = no shadow, 1 = full density).
- ``Scene.softshadow`` (:class:`SOFTSHADOW_PG_scene`): model, samples, output folder,
  anti-aliasing, render engine, union combine, and per-group blend settings.

Nothing here has update callbacks with side effects: geometry follows edits through the
depsgraph handler in ``generated.py``.
"""

import bpy
from bpy.props import (
    BoolProperty,
    CollectionProperty,
    EnumProperty,
    FloatProperty,
    IntProperty,
    PointerProperty,
    StringProperty,
)

from . import kinds
from .bake.options import MAX_AA
from .compat import blend_relative_path_options
from .export.checks import MIN_FALLOFF_SCALE, MIN_LENGTH, MIN_RADIUS_SCALE

KIND_ITEMS = kinds.ENUM_ITEMS  # the table of kinds lives in kinds.py
#: what a library override may change: every per-object and per-light setting
OVERRIDE = {"LIBRARY_OVERRIDABLE"}

MODEL_ITEMS = (
    ("paper", "Paper", "The 1999 paper's formulas as written (with the errata fixed)"),
    ("exact_tangent", "Exact Tangent", "Exact common-tangent penumbra borders, linear ramp"),
    ("smooth", "Smooth", "Exact borders with a physically shaped profile"),
    ("physical", "Physical", "Occluded fraction of the light's solid angle (recommended)"),
    ("reference", "Reference", "Numerical integration over the light (slow; the yardstick)"),
)

ENGINE_ITEMS = (
    ("CYCLES", "Cycles", "Render passes with Cycles"),
    ("EEVEE", "EEVEE", "Render passes with EEVEE"),
)

COMBINE_ITEMS = (
    ("max", "Max", "Union of occluders: the largest density"),
    ("multiply", "Multiply", "Union of occluders: 1 - product of (1 - density)"),
)

BLEND_ITEMS = (
    ("sum", "Sum", "Soft-object blend: densities added, then clamped to 1"),
    ("smooth", "Smooth", "Max plus a term that decreases with the difference of the densities"),
    ("union", "Union", "No blending: treated like the scene's union"),
)


def _poll_mesh(_self, obj):
    return obj.type == "MESH"


def _select_listed_primitive(self, context):
    """Selecting a row of the primitives list selects and activates that object."""
    scene = self.id_data
    if not 0 <= self.primitives_index < len(scene.objects):
        return
    obj = scene.objects[self.primitives_index]
    view_layer = context.view_layer
    if view_layer is None or obj.name not in view_layer.objects:
        return
    for other in context.selected_objects:
        other.select_set(False)
    obj.select_set(True)
    view_layer.objects.active = obj


class SOFTSHADOW_PG_group(bpy.types.PropertyGroup):
    """Settings of one blend group (``name`` as in ``Object.softshadow.group``)."""

    blend: EnumProperty(name="Blend", items=BLEND_ITEMS, default="sum",
                        description="How the densities of this group's primitives combine")


class SOFTSHADOW_PG_object(bpy.types.PropertyGroup):
    """Per-object primitive settings. Units: world units; scales are plain factors. Minimums
    are the export's own (``export.checks``): every value the UI allows exports."""

    enabled: BoolProperty(name="Enabled", default=True, override=OVERRIDE,
                          description="Cast primitive soft shadows from this object")
    kind: EnumProperty(name="Primitive", items=KIND_ITEMS, default="NONE", override=OVERRIDE,
                       description="Which kind of shadow primitive this object stands for")
    radius_scale: FloatProperty(
        name="Radius Scale", default=1.0, min=MIN_RADIUS_SCALE, soft_max=10.0, override=OVERRIDE,
        description="Multiplies the radii derived from the object")
    falloff_scale: FloatProperty(
        name="Falloff Scale", default=2.0, min=MIN_FALLOFF_SCALE, soft_max=10.0,
        override=OVERRIDE,
        description="Falloff radius (the paper's r_ss, used inside blend groups) = falloff "
                    "scale x radius")
    mesh_radius: FloatProperty(
        name="Mesh Radius", default=0.05, min=MIN_LENGTH, soft_max=1.0, unit="LENGTH",
        subtype="DISTANCE", override=OVERRIDE,
        description="Radius (world units, before Radius Scale) of the rounded triangles made "
                    "from a mesh's faces")
    group: StringProperty(
        name="Group", default="", override=OVERRIDE, options=set(),
        description="Blend group name; empty = the scene's union (a metaball's elements always "
                    "form one group named after the object)")
    shadow_of: PointerProperty(
        name="Shadow Of", type=bpy.types.Object, poll=_poll_mesh, override=OVERRIDE,
        options=set(),
        description="A mesh whose own shadow this primitive replaces: the bake turns that mesh's "
                    "engine shadow off")
    show_in_bake: BoolProperty(
        name="Show in Bake", default=False, override=OVERRIDE, options=set(),
        description="Let the camera see this stand-in during bakes (off: the bake hides "
                    "primitives, proxies and generated geometry from the camera)")
    generated: BoolProperty(
        name="Generated", default=False, options={"HIDDEN"},
        description="Made by Soft Shadows' geometry generator; ignored by export")
    source: PointerProperty(
        name="Source", type=bpy.types.Object, options={"HIDDEN"},
        description="For generated geometry: the primitive object it was made from")
    source_key: StringProperty(
        name="Source Key", default="", options={"HIDDEN"},
        description="For generated geometry: the primitive or group it was made for")
    signature: StringProperty(
        name="Signature", default="", options={"HIDDEN"},
        description="For generated geometry: a digest of the primitives it was built from")


class SOFTSHADOW_PG_light(bpy.types.PropertyGroup):
    """Per-light settings (stored on the light data, shared by its instances)."""

    enabled: BoolProperty(name="Casts Primitive Soft Shadows", default=False, override=OVERRIDE,
                          description="This light casts primitive soft shadows")
    strength: FloatProperty(name="Strength", default=1.0, min=0.0, max=1.0, subtype="FACTOR",
                            override=OVERRIDE,
                            description="Scales this light's shadow density: 0 = none, 1 = full")


class SOFTSHADOW_PG_scene(bpy.types.PropertyGroup):
    """Per-scene settings of the bake."""

    model: EnumProperty(name="Model", items=MODEL_ITEMS, default="physical",
                        description="The penumbra model the engine evaluates")
    samples: IntProperty(name="Light Samples", default=64, min=1, soft_max=1024,
                         description="Light samples of the reference model")
    output_dir: StringProperty(name="Output Folder", default="//softshadow/", subtype="DIR_PATH",
                               options=blend_relative_path_options(),
                               description="Where the bake writes its passes and composites "
                                           "('//' = the .blend's folder)")
    aa: IntProperty(name="Anti-Aliasing", default=1, min=1, max=MAX_AA,
                    description="Sub-pixels per axis (1 = none). Cycles shades each of "
                                "the k x k sub-pixels with its own shadow, sharing the "
                                "render samples out over them")
    engine: EnumProperty(name="Engine", items=ENGINE_ITEMS, default="CYCLES",
                         description="Render engine of the position and lighting passes")
    render_samples: IntProperty(name="Render Samples", default=16, min=1, soft_max=4096,
                                description="Samples of the pass renders (command line, and "
                                            "the UI bake when Scene Samples is off)")
    use_scene_samples: BoolProperty(
        name="Scene Samples", default=True, options=set(),
        description="The UI bake renders its passes with the scene's own render samples")
    use_scene_frames: BoolProperty(
        name="Scene Frame Range", default=True, options=set(),
        description="The UI bake bakes the scene's frame range (off: Frame Start to Frame End)")
    frame_start: IntProperty(name="Frame Start", default=1, options=set(),
                             description="First frame the UI bake bakes (Scene Frame Range off)")
    frame_end: IntProperty(name="Frame End", default=1, options=set(),
                           description="Last frame the UI bake bakes (Scene Frame Range off)")
    link_compositor: BoolProperty(
        name="Link Compositor", default=True, options=set(),
        description="After a UI bake, put the Soft Shadows group into the scene's compositor so "
                    "that F12 and Render Animation give the shadowed image")
    passes_only: BoolProperty(
        name="Data Passes Only", default=False, options=set(),
        description="Render only Position, Depth and Normal (one sample, no lighting) and "
                    "write the densities; the linked compositor composites them (Cycles)")
    world_shadows: BoolProperty(
        name="World Shadows", default=False, options=set(),
        description="Bake the world's (sky's) occlusion by the primitives as one more density "
                    "pass and take it out of the world's light in the composite (a uniform "
                    "Background colour; off: the world is left as it renders)")
    world_strength: FloatProperty(
        name="World Strength", default=1.0, min=0.0, max=1.0, subtype="FACTOR", options=set(),
        description="Scales the world's shadow density in the composite: 0 = none, 1 = full")
    combine: EnumProperty(name="Combine", items=COMBINE_ITEMS, default="max",
                          description="How densities of separate occluders combine")
    groups: CollectionProperty(type=SOFTSHADOW_PG_group, name="Groups",
                               description="Blend settings per blend group (default: sum)")
    groups_index: IntProperty(name="Active Group", default=0, options={"HIDDEN"})
    primitives_index: IntProperty(name="Active Primitive", default=0, options={"HIDDEN"},
                                  update=_select_listed_primitive)
    auto_geometry: BoolProperty(
        name="Update Geometry", default=True,
        description="Rebuild generated geometry when primitives change")


classes = (
    SOFTSHADOW_PG_group,
    SOFTSHADOW_PG_object,
    SOFTSHADOW_PG_light,
    SOFTSHADOW_PG_scene,
)


def register():
    bpy.types.Object.softshadow = PointerProperty(type=SOFTSHADOW_PG_object, override=OVERRIDE)
    bpy.types.Light.softshadow = PointerProperty(type=SOFTSHADOW_PG_light, override=OVERRIDE)
    bpy.types.Scene.softshadow = PointerProperty(type=SOFTSHADOW_PG_scene)


def unregister():
    for owner in (bpy.types.Scene, bpy.types.Light, bpy.types.Object):
        if hasattr(owner, "softshadow"):
            del owner.softshadow
