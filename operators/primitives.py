"""Operators that make shadow primitives from what a scene already has, add new ones, and fit
shadow proxies to meshes (the objects themselves: ``standins.py``).

Conversions check each object through the same code as the export
(:func:`export.primitive_entries`): an object that would not export is skipped with a warning
naming it and the field, the others are converted (``convert`` returns both). Only when no
object converts is it an error (:class:`export.ExportError`), and then nothing has changed.

Conversions (``KIND_OF``): empties -> SPHERE, curves -> SEGMENTS, curves (three-point splines)
or low-poly meshes -> TRIANGLES, metaballs -> METABALL. Radii come from the objects themselves:
see ``export`` (for metaballs, :func:`export.metaball_radii`). A mesh made TRIANGLES shadows
its own lit side where its triangles' rounded radius reaches past the faces: the conversion
warns (docs/primitives.md); proxies (shadow_of) avoid it.

Every operator that can be greyed out says why (``compat.poll_refused``).
"""

import bpy
import numpy as np
from bpy.app.translations import pgettext_tip as tip_
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty
from mathutils import Vector

from . import compat, kinds
from .export import ExportError, primitive_entries
from .export.checks import MIN_LENGTH
from .export.primitives import deformers_off_spline
from .standins import (  # noqa: F401  (fit_proxies: part of this module's API)
    fit_proxies,
    make_proxies,
    new_poly_curve,
    new_sphere,
    proxies_of,
    remove_proxies,
)

# target kind -> object types it applies to (from the table of kinds)
KIND_OF = kinds.OBJECT_TYPES
#: the bevel depth the dialog offers for curves that have none (world units)
SUGGESTED_BEVEL = 0.05
SELF_SHADOW_WARNING = ("its own triangles also shadow its lit side where their radius reaches "
                       "past the faces; keep Mesh Radius small, or use Make Shadow Proxies")


def candidates(objects, kind, use_meshes=False):
    """The objects among ``objects`` that a conversion to ``kind`` applies to (by type)."""
    types = KIND_OF[kind]
    if kind == "TRIANGLES" and not use_meshes:
        types = ("CURVE",)
    return [o for o in objects if o.type in types]


def unbevelled(objects):
    """The curves among ``objects`` with no bevel (bevel depth 0: no radius)."""
    return [o for o in objects if o.type == "CURVE" and o.data.bevel_depth == 0.0]


def _try(obj, kind, depsgraph, bevel):
    """The export's message for ``obj`` as ``kind`` (None when it exports); a bevel given to
    a curve without one is kept only when it exports."""
    given = bevel > 0 and obj.type == "CURVE" and obj.data.bevel_depth == 0.0
    deformers = deformers_off_spline(obj) if obj.type == "CURVE" else []
    if given:
        obj.data.bevel_depth = bevel
    for m in deformers:  # the shadow follows what deforms the curve (docs/primitives.md)
        m.use_apply_on_spline = True
    if (given or deformers) and depsgraph is not None:
        depsgraph.update()  # the export reads the evaluated curve
    try:
        primitive_entries(obj, depsgraph, kind=kind)
    except ExportError as exc:
        if given:
            obj.data.bevel_depth = 0.0
        for m in deformers:
            m.use_apply_on_spline = False
        return str(exc)
    return None


def convert(objects, kind, depsgraph=None, use_meshes=False, default_bevel=0.0):
    """Make every applicable object in ``objects`` that exports a primitive of ``kind``.

    ``default_bevel`` > 0 gives curves without a bevel that bevel depth first, so that they
    have a radius; a curve's deform modifiers (armature, lattice, ...) get "Apply on Spline",
    so that the shadow follows them (``export.primitives.deformers_off_spline``). Returns
    (converted objects, {skipped object name: the export's message});
    skipped objects are left as they were. Raises ExportError (naming the objects and fields)
    when none applies or none converts; then nothing has changed.
    """
    targets = candidates(objects, kind, use_meshes)
    if not targets:
        types = " or ".join(t.lower() for t in KIND_OF[kind] if use_meshes or t != "MESH")
        raise ExportError(f"No {types} object selected to make {kind} primitives of")
    skipped = {}
    for obj in targets:
        why = _try(obj, kind, depsgraph, default_bevel)
        if why:
            skipped[obj.name] = why
    done = [o for o in targets if o.name not in skipped]
    if not done:
        raise ExportError("; ".join(skipped.values()))
    for obj in done:
        obj.softshadow.kind = kind
        obj.softshadow.enabled = True
    return done, skipped


def clear(objects):
    """Make ``objects`` plain objects again (kind NONE, no shadow_of). Returns those changed."""
    changed = [o for o in objects if o.softshadow.kind != "NONE" or o.softshadow.shadow_of]
    for o in changed:
        o.softshadow.kind = "NONE"
        o.softshadow.shadow_of = None
    return changed


# --------------------------------------------------------------------------- new objects


ADD_ITEMS = kinds.ADD_ITEMS  # (value, label, description); kinds.ADD_KIND: its kind


def add_primitive(kind, location, radius, size, collection):
    """Add one primitive at ``location`` (world): ``kind`` from ADD_ITEMS, ``radius`` its
    (world) radius, ``size`` the length of a capsule / the side of a triangle."""
    loc = Vector(location)
    if kind not in _ADDERS:
        raise ExportError(f"Unknown primitive kind {kind!r}")
    return _ADDERS[kind](loc, radius, size, collection)


def _add_sphere(loc, radius, _size, collection):
    return new_sphere("Shadow Sphere", loc, radius, collection)


def _add_capsule(loc, radius, size, collection):
    h = Vector((size / 2, 0, 0))
    return new_poly_curve("Shadow Capsule", [loc - h, loc + h], radius, collection,
                          kind=kinds.ADD_KIND["SEGMENT"])


def _add_triangle(loc, radius, size, collection):
    pts = [loc + size * Vector((np.cos(a), np.sin(a), 0)) / np.sqrt(3)
           for a in (np.pi / 2, np.pi * 7 / 6, np.pi * 11 / 6)]
    return new_poly_curve("Shadow Triangle", pts, radius, collection, cyclic=True,
                          kind=kinds.ADD_KIND["TRIANGLE"])


# Add Shadow Primitive's choice (kinds.ADDABLE) -> how the object is made
_ADDERS = {"SPHERE": _add_sphere, "SEGMENT": _add_capsule, "TRIANGLE": _add_triangle}


# --------------------------------------------------------------------------- operators


def _selected(context):
    """The selected objects, or () where the context has none (e.g. some editors)."""
    return getattr(context, "selected_objects", None) or ()


def _report_error(op, exc):
    op.report({"ERROR"}, str(exc))
    return {"CANCELLED"}


def _type_words(types):
    return " or ".join(kinds.OBJECT_TYPE_NAMES.get(t, t.lower()) for t in types)


class _Convert:
    bl_options = {"REGISTER", "UNDO"}
    kind = ""
    types: tuple = ()  # what the selection needs (default: the kind's object types)

    @classmethod
    def poll(cls, context):
        types = cls.types or KIND_OF[cls.kind]
        if any(o.type in types for o in _selected(context)):
            return True
        return compat.poll_refused(cls, tip_("Select at least one {} object").format(
            _type_words(types)))

    def _use_meshes(self):
        return False

    def _default_bevel(self):
        return 0.0

    def execute(self, context):
        try:
            done, skipped = convert(_selected(context), self.kind,
                                    context.evaluated_depsgraph_get(), self._use_meshes(),
                                    self._default_bevel())
        except ExportError as exc:
            return _report_error(self, exc)
        for name, why in skipped.items():
            self.report({"WARNING"}, tip_("Skipped '{}': {}").format(name, why))
        for obj in done:
            if obj.type == "MESH":
                self.report({"WARNING"}, f"Mesh '{obj.name}': {tip_(SELF_SHADOW_WARNING)}")
        names = ", ".join(o.name for o in done)
        self.report({"INFO"}, tip_("{} object(s) now {} primitives: {}").format(
            len(done), kinds.LABELS[self.kind], names))
        return {"FINISHED"}


class _Bevelled(_Convert):
    """Curve conversions: a dialog asks for a bevel depth when a selected curve has none."""

    bevel: FloatProperty(name="Bevel Depth", default=0.0, min=0.0, unit="LENGTH",
                         subtype="DISTANCE",
                         description="Bevel depth given to curves that have none (0: such "
                                     "curves are skipped, having no radius)")

    def _default_bevel(self):
        return self.bevel if self.bevel == 0.0 else max(self.bevel, MIN_LENGTH)

    def invoke(self, context, _event):
        if self.bevel == 0.0 and unbevelled(_selected(context)) and context.window is not None:
            self.bevel = SUGGESTED_BEVEL
            return context.window_manager.invoke_props_dialog(self)
        return self.execute(context)


class SOFTSHADOW_OT_empties_to_spheres(_Convert, bpy.types.Operator):
    """Make the selected Sphere empties sphere shadow primitives"""

    bl_idname = "softshadow.empties_to_spheres"
    bl_label = "Empties to Spheres"
    kind = "SPHERE"


class SOFTSHADOW_OT_curves_to_segments(_Bevelled, bpy.types.Operator):
    """Make the selected curves chains of capsule shadow primitives"""

    bl_idname = "softshadow.curves_to_segments"
    bl_label = "Curves to Segments"
    kind = "SEGMENTS"


class SOFTSHADOW_OT_curves_to_triangles(_Bevelled, bpy.types.Operator):
    """Make the selected three-point curves, or low-poly meshes' faces, triangle primitives"""

    bl_idname = "softshadow.curves_to_triangles"
    bl_label = "Curves to Triangles"
    kind = "TRIANGLES"
    types = ("CURVE", "MESH")

    use_meshes: BoolProperty(name="Mesh Faces", default=False, options=set(),
                             description="Also make the faces of selected low-poly meshes "
                                         "triangles")

    def _use_meshes(self):
        return self.use_meshes


class SOFTSHADOW_OT_metaballs_to_primitives(_Convert, bpy.types.Operator):
    """Make the selected metaballs' elements shadow primitives, one blend group per metaball"""

    bl_idname = "softshadow.metaballs_to_primitives"
    bl_label = "Metaballs to Primitives"
    kind = "METABALL"


class SOFTSHADOW_OT_add_primitive(bpy.types.Operator):
    """Add a shadow primitive (sphere, capsule or triangle) at the 3D cursor"""

    bl_idname = "softshadow.add_primitive"
    bl_label = "Add Shadow Primitive"
    bl_options = {"REGISTER", "UNDO"}

    kind: EnumProperty(name="Kind", items=ADD_ITEMS, default="SPHERE",
                       description="Which shadow primitive to add")
    radius: FloatProperty(name="Radius", default=0.5, min=MIN_LENGTH, unit="LENGTH",
                          subtype="DISTANCE", description="World radius of the primitive")
    size: FloatProperty(name="Size", default=1.0, min=MIN_LENGTH, unit="LENGTH",
                        subtype="DISTANCE", description="Capsule length, or triangle side")

    @classmethod
    def poll(cls, context):
        if context.scene is not None and context.collection is not None:
            return True
        return compat.poll_refused(cls, tip_("Needs a scene and an active collection"))

    def execute(self, context):
        try:
            obj = add_primitive(self.kind, context.scene.cursor.location, self.radius,
                                self.size, context.collection)
        except ExportError as exc:
            return _report_error(self, exc)
        for o in _selected(context):
            o.select_set(False)
        obj.select_set(True)
        context.view_layer.objects.active = obj
        self.report({"INFO"}, tip_("Added '{}'").format(obj.name))
        return {"FINISHED"}


def _active_mesh(cls, context):
    obj = context.active_object
    if obj is not None and obj.type == "MESH":
        return True
    return compat.poll_refused(cls, tip_("Make a mesh the active object"))


class SOFTSHADOW_OT_make_proxies(bpy.types.Operator):
    """Fit a capsule (and optionally spheres) to the active mesh to replace its shadow"""

    bl_idname = "softshadow.make_proxies"
    bl_label = "Make Shadow Proxies"
    bl_options = {"REGISTER", "UNDO"}

    spheres: IntProperty(name="Spheres", default=0, min=0, max=16,
                         description="Spheres along the principal axis, besides the capsule")

    @classmethod
    def poll(cls, context):
        return _active_mesh(cls, context)

    def execute(self, context):
        try:
            made = make_proxies(context.active_object, self.spheres,
                                depsgraph=context.evaluated_depsgraph_get())
        except ExportError as exc:
            return _report_error(self, exc)
        self.report({"INFO"}, tip_("{} proxy primitive(s) for '{}' in '{}'").format(
            len(made), context.active_object.name, made[0].users_collection[0].name))
        return {"FINISHED"}


class SOFTSHADOW_OT_remove_proxies(bpy.types.Operator):
    """Remove the shadow proxies made for the active mesh"""

    bl_idname = "softshadow.remove_proxies"
    bl_label = "Remove Shadow Proxies"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        if not _active_mesh(cls, context):
            return False
        if proxies_of(context.active_object):
            return True
        return compat.poll_refused(cls, tip_("The active mesh has no shadow proxies"))

    def execute(self, context):
        n = remove_proxies(context.active_object)
        self.report({"INFO"}, tip_("Removed {} proxy primitive(s) of '{}'").format(
            n, context.active_object.name))
        return {"FINISHED"}


class SOFTSHADOW_OT_clear(bpy.types.Operator):
    """Make the selected objects plain objects again (no shadow primitive, no Shadow Of)"""

    bl_idname = "softshadow.clear"
    bl_label = "Clear Primitives"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        if any(o.softshadow.kind != "NONE" for o in _selected(context)):
            return True
        return compat.poll_refused(cls, tip_("Select at least one shadow primitive"))

    def execute(self, context):
        done = clear(_selected(context))
        self.report({"INFO"}, tip_("Cleared {} object(s)").format(len(done)))
        return {"FINISHED"}


classes = (
    SOFTSHADOW_OT_empties_to_spheres,
    SOFTSHADOW_OT_curves_to_segments,
    SOFTSHADOW_OT_curves_to_triangles,
    SOFTSHADOW_OT_metaballs_to_primitives,
    SOFTSHADOW_OT_add_primitive,
    SOFTSHADOW_OT_make_proxies,
    SOFTSHADOW_OT_remove_proxies,
    SOFTSHADOW_OT_clear,
)
