"""Operators that make shadow primitives from what a scene already has.

Every conversion is all-or-nothing: the plain functions (``convert``, ``add_primitive``,
``make_proxies``, ``clear``) check every object first, through the same code as the export
(:func:`export.primitive_entries`), and raise :class:`export.ExportError` naming the first bad
object and field before they change anything. Operators are thin wrappers that turn that error
into an ERROR report and CANCELLED.

Conversions (``KIND_OF``): empties -> SPHERE, curves -> SEGMENTS, curves (three-point splines)
or low-poly meshes -> TRIANGLES, metaballs -> METABALL. Radii come from the objects themselves:
see ``export`` (for metaballs, :func:`export.metaball_radii`).
"""

import bpy
import numpy as np
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty
from mathutils import Vector

from . import kinds
from .export import ExportError, primitive_entries, world_scale

# target kind -> object types it applies to (from the table of kinds)
KIND_OF = kinds.OBJECT_TYPES


def candidates(objects, kind, use_meshes=False):
    """The objects among ``objects`` that a conversion to ``kind`` applies to (by type)."""
    types = KIND_OF[kind]
    if kind == "TRIANGLES" and not use_meshes:
        types = ("CURVE",)
    return [o for o in objects if o.type in types]


def convert(objects, kind, depsgraph=None, use_meshes=False, default_bevel=0.0):
    """Make every applicable object in ``objects`` a primitive of ``kind``; all or nothing.

    ``default_bevel`` > 0 gives curves without a bevel (bevel depth 0) that bevel depth first,
    so that they have a radius. Returns the converted objects. Raises ExportError (naming the
    object and field) when one object would not export, or when none applies; then nothing has
    changed (bevels set here are put back).
    """
    targets = candidates(objects, kind, use_meshes)
    if not targets:
        types = " or ".join(t.lower() for t in KIND_OF[kind] if use_meshes or t != "MESH")
        raise ExportError(f"No {types} object selected to make {kind} primitives of")
    bevelled = []
    if default_bevel > 0:
        bevelled = list({o.data for o in targets
                         if o.type == "CURVE" and o.data.bevel_depth == 0.0})
    for data in bevelled:
        data.bevel_depth = default_bevel
    try:
        for obj in targets:
            primitive_entries(obj, depsgraph, kind=kind)  # raises for bad input
    except ExportError:
        for data in bevelled:
            data.bevel_depth = 0.0
        raise
    for obj in targets:
        obj.softshadow.kind = kind
        obj.softshadow.enabled = True
    return targets


def clear(objects):
    """Make ``objects`` plain objects again (kind NONE, no shadow_of). Returns those changed."""
    changed = [o for o in objects if o.softshadow.kind != "NONE" or o.softshadow.shadow_of]
    for o in changed:
        o.softshadow.kind = "NONE"
        o.softshadow.shadow_of = None
    return changed


# --------------------------------------------------------------------------- new objects


def _link(obj, collection):
    collection.objects.link(obj)
    return obj


def new_sphere(name, center, radius, collection):
    """An empty of display type Sphere of world radius ``radius`` at ``center``, kind SPHERE."""
    if not radius > 0:
        raise ExportError(f"Object '{name}': radius must be > 0, got {radius}")
    obj = bpy.data.objects.new(name, None)
    obj.empty_display_type = "SPHERE"
    obj.empty_display_size = float(radius)
    obj.location = Vector(center)
    obj.softshadow.kind = "SPHERE"
    return _link(obj, collection)


def new_poly_curve(name, points, radius, collection, cyclic=False, kind="SEGMENTS"):
    """A poly curve through ``points`` (world), bevel depth ``radius``, of primitive ``kind``."""
    if not radius > 0:
        raise ExportError(f"Object '{name}': radius must be > 0, got {radius}")
    data = bpy.data.curves.new(name, "CURVE")
    data.dimensions = "3D"
    data.bevel_depth = float(radius)
    data.use_fill_caps = True
    spline = data.splines.new("POLY")
    spline.points.add(len(points) - 1)
    for p, co in zip(spline.points, points, strict=True):
        p.co = (*co, 1.0)
    spline.use_cyclic_u = cyclic
    obj = bpy.data.objects.new(name, data)
    obj.softshadow.kind = kind
    return _link(obj, collection)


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


# --------------------------------------------------------------------------- proxies


def fit_proxies(points, spheres=0, quantile=0.9):
    """Fit a capsule (and optionally spheres) to a point cloud (n, 3) in world units.

    The capsule lies on the first principal axis; its radius is the ``quantile`` of the
    points' distances to that axis; its ends are the extreme projections pulled in by the
    radius (a capsule shorter than that becomes a zero-length segment at the centre).
    ``spheres`` > 0 adds that many spheres, one per equal slice along the axis, centred on the
    slice's centroid, radius the ``quantile`` of its points' distances to that centroid.
    Returns (capsule (p, q, radius), [(centre, radius), ...]), all plain floats.
    """
    pts = np.asarray(points, dtype=np.float64)
    centre = pts.mean(axis=0)
    rel = pts - centre
    _, _, vt = np.linalg.svd(rel, full_matrices=False)
    axis = vt[0]
    t = rel @ axis
    perp = np.linalg.norm(rel - np.outer(t, axis), axis=1)
    r = float(max(np.quantile(perp, quantile), 1e-6 * max(1.0, float(np.ptp(t)))))
    lo, hi = float(t.min()) + r, float(t.max()) - r
    if lo > hi:
        lo = hi = 0.5 * (lo + hi)
    capsule = (centre + lo * axis, centre + hi * axis, r)
    out = []
    if spheres > 0:
        edges = np.linspace(t.min(), t.max(), spheres + 1)
        for k in range(spheres):
            sel = (t >= edges[k]) & (t <= edges[k + 1])
            if not sel.any():
                continue
            c = pts[sel].mean(axis=0)
            rr = float(np.quantile(np.linalg.norm(pts[sel] - c, axis=1), quantile))
            out.append((c, max(rr, r * 0.25)))
    return capsule, out


def make_proxies(mesh_obj, spheres=0, collection=None, depsgraph=None):
    """Fit a capsule (plus ``spheres`` spheres) to ``mesh_obj``'s evaluated vertices and add
    them as primitives whose ``shadow_of`` is the mesh, parented to it (they follow it).
    Raises ExportError for a non-mesh, a zero-scale mesh or fewer than two distinct vertices.
    Returns the new objects."""
    if mesh_obj.type != "MESH":
        raise ExportError(f"Object '{mesh_obj.name}': proxies are fitted to meshes, and this "
                          f"is a {mesh_obj.type.lower()} object")
    world_scale(mesh_obj)
    ev = mesh_obj.evaluated_get(depsgraph) if depsgraph is not None else mesh_obj
    mesh = ev.to_mesh()
    try:
        co = np.empty(len(mesh.vertices) * 3, dtype=np.float64)
        mesh.vertices.foreach_get("co", co)
    finally:
        ev.to_mesh_clear()
    co = co.reshape(-1, 3)
    m = np.array(ev.matrix_world, dtype=np.float64)
    pts = co @ m[:3, :3].T + m[:3, 3]
    if len(pts) < 2 or not np.isfinite(pts).all() or np.ptp(pts, axis=0).max() <= 1e-9:
        raise ExportError(f"Mesh '{mesh_obj.name}': needs at least two distinct, finite "
                          "vertices to fit proxies to")
    (p, q, r), balls = fit_proxies(pts, spheres)
    collection = collection or mesh_obj.users_collection[0]
    made = [new_poly_curve(f"{mesh_obj.name} Capsule Proxy", [p, q], r, collection)]
    made += [new_sphere(f"{mesh_obj.name} Sphere Proxy", c, rr, collection) for c, rr in balls]
    inv = ev.matrix_world.inverted()
    for o in made:
        o.softshadow.shadow_of = mesh_obj
        o.parent = mesh_obj
        o.matrix_parent_inverse = inv
    return made


# --------------------------------------------------------------------------- operators


def _selected(context):
    """The selected objects, or () where the context has none (e.g. some editors)."""
    return getattr(context, "selected_objects", None) or ()


def _report_error(op, exc):
    op.report({"ERROR"}, str(exc))
    return {"CANCELLED"}


class _Convert:
    bl_options = {"REGISTER", "UNDO"}
    kind = ""

    @classmethod
    def poll(cls, context):
        types = KIND_OF[cls.kind]
        return any(o.type in types for o in _selected(context))

    def _use_meshes(self):
        return False

    def _default_bevel(self):
        return 0.0

    def execute(self, context):
        try:
            done = convert(_selected(context), self.kind, context.evaluated_depsgraph_get(),
                           self._use_meshes(), self._default_bevel())
        except ExportError as exc:
            return _report_error(self, exc)
        names = ", ".join(o.name for o in done)
        self.report({"INFO"}, f"{len(done)} object(s) now {self.kind} primitives: {names}")
        return {"FINISHED"}


class SOFTSHADOW_OT_empties_to_spheres(_Convert, bpy.types.Operator):
    """Make the selected Sphere empties spherical shadow primitives (radius = display size x
    largest world scale)"""

    bl_idname = "softshadow.empties_to_spheres"
    bl_label = "Empties to Spheres"
    kind = "SPHERE"


class SOFTSHADOW_OT_curves_to_segments(_Convert, bpy.types.Operator):
    """Make the selected curves chains of capsule shadow primitives, one per pair of
    consecutive points (radius = point radius x bevel depth x largest world scale)"""

    bl_idname = "softshadow.curves_to_segments"
    bl_label = "Curves to Segments"
    kind = "SEGMENTS"

    bevel: FloatProperty(name="Bevel Depth", default=0.0, min=0.0, unit="LENGTH",
                         description="Bevel depth given to curves that have none (0: such "
                                     "curves are refused, having no radius)")

    def _default_bevel(self):
        return self.bevel


class SOFTSHADOW_OT_curves_to_triangles(_Convert, bpy.types.Operator):
    """Make the selected curves of three-point splines (and, as an option, low-poly meshes'
    faces) rounded-triangle shadow primitives"""

    bl_idname = "softshadow.curves_to_triangles"
    bl_label = "Curves to Triangles"
    kind = "TRIANGLES"

    use_meshes: BoolProperty(name="Mesh Faces", default=False,
                             description="Also make the faces (triangulated) of selected "
                                         "low-poly meshes triangles")

    @classmethod
    def poll(cls, context):
        return any(o.type in ("CURVE", "MESH") for o in _selected(context))

    bevel: FloatProperty(name="Bevel Depth", default=0.0, min=0.0, unit="LENGTH",
                         description="Bevel depth given to curves that have none (0: such "
                                     "curves are refused, having no radius)")

    def _use_meshes(self):
        return self.use_meshes

    def _default_bevel(self):
        return self.bevel


class SOFTSHADOW_OT_metaballs_to_primitives(_Convert, bpy.types.Operator):
    """Make the selected metaballs' BALL and CAPSULE elements sphere and segment shadow
    primitives, one blend group per metaball object"""

    bl_idname = "softshadow.metaballs_to_primitives"
    bl_label = "Metaballs to Primitives"
    kind = "METABALL"


class SOFTSHADOW_OT_add_primitive(bpy.types.Operator):
    """Add a shadow primitive (sphere, capsule or triangle) at the 3D cursor"""

    bl_idname = "softshadow.add_primitive"
    bl_label = "Add Shadow Primitive"
    bl_options = {"REGISTER", "UNDO"}

    kind: EnumProperty(name="Kind", items=ADD_ITEMS, default="SPHERE")
    radius: FloatProperty(name="Radius", default=0.5, min=0.0, soft_min=0.001, unit="LENGTH",
                          description="World radius of the primitive")
    size: FloatProperty(name="Size", default=1.0, min=0.0, unit="LENGTH",
                        description="Capsule length / triangle side")

    @classmethod
    def poll(cls, context):
        return context.scene is not None and context.collection is not None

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
        self.report({"INFO"}, f"Added '{obj.name}'")
        return {"FINISHED"}


class SOFTSHADOW_OT_make_proxies(bpy.types.Operator):
    """Fit a capsule (and optionally spheres) to the active mesh; they replace its shadow"""

    bl_idname = "softshadow.make_proxies"
    bl_label = "Make Shadow Proxies"
    bl_options = {"REGISTER", "UNDO"}

    spheres: IntProperty(name="Spheres", default=0, min=0, max=16,
                         description="Spheres along the principal axis, besides the capsule")

    @classmethod
    def poll(cls, context):
        return context.active_object is not None and context.active_object.type == "MESH"

    def execute(self, context):
        try:
            made = make_proxies(context.active_object, self.spheres,
                                depsgraph=context.evaluated_depsgraph_get())
        except ExportError as exc:
            return _report_error(self, exc)
        self.report({"INFO"}, f"{len(made)} proxy primitive(s) for "
                              f"'{context.active_object.name}'")
        return {"FINISHED"}


class SOFTSHADOW_OT_clear(bpy.types.Operator):
    """Make the selected objects plain objects again (no shadow primitive, no Shadow Of)"""

    bl_idname = "softshadow.clear"
    bl_label = "Clear Primitives"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return any(o.softshadow.kind != "NONE" for o in _selected(context))

    def execute(self, context):
        done = clear(_selected(context))
        self.report({"INFO"}, f"Cleared {len(done)} object(s)")
        return {"FINISHED"}


classes = (
    SOFTSHADOW_OT_empties_to_spheres,
    SOFTSHADOW_OT_curves_to_segments,
    SOFTSHADOW_OT_curves_to_triangles,
    SOFTSHADOW_OT_metaballs_to_primitives,
    SOFTSHADOW_OT_add_primitive,
    SOFTSHADOW_OT_make_proxies,
    SOFTSHADOW_OT_clear,
)
