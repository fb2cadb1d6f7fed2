"""Generated geometry: real surfaces for the shadow primitives, so Cycles can render and shadow
them (the comparison renders).

What is made, in the scene's collection "SoftShadow Geometry" (one per scene):

| primitives                              | generated object                                       |
| --------------------------------------- | ------------------------------------------------------ |
| an object's primitives in the union     | one mesh: per primitive the convex hull of its balls   |
| (group '')                              | (sphere; capsule / cone-sphere; rounded triangle)      |
| the primitives of blend group G         | one metaball "SoftShadow Blend G": BALL per sphere,    |
| (non-metaball objects)                  | CAPSULE per segment (mean radius), a triangle as its   |
|                                         | three edge capsules plus a BALL at its centroid        |
| a METABALL object                       | nothing: the metaball is its own blended isosurface    |

Meshes are in world coordinates (object matrix identity). A metaball element for a surface
radius r gets the element radius r / sqrt(1 - (t/s)^(1/3)) (see ``export.metaball_radii``), with
stiffness s = 2 and threshold t = 0.6, so that a lone element's surface is at r.

Every generated object has ``softshadow.generated = True`` (export ignores it),
``source_key`` (the object or group it stands for) and ``signature`` (a digest of the
primitives it was built from: unchanged primitives are not rebuilt). :func:`update_geometry`
rebuilds what changed; a ``depsgraph_update_post`` handler calls it after edits, in scenes that
already have the collection and ``Scene.softshadow.auto_geometry`` on. :func:`remove_geometry`
removes every generated object, its data and the collection.
"""

import hashlib
import json
import math

import bmesh
import bpy
import numpy as np
from bpy.app.handlers import persistent
from bpy.app.translations import pgettext_tip as tip_
from mathutils import Vector

from . import compat, kinds
from .export import ExportError, primitive_entries, primitive_objects

COLLECTION = "SoftShadow Geometry"
MESH_PREFIX = "SoftShadow Mesh "
BLEND_PREFIX = "SoftShadow Blend "
BALL_POINTS = 96  # points per ball on the hulls
STIFFNESS = 2.0
THRESHOLD = 0.6
_SURFACE_FACTOR = math.sqrt(1.0 - (THRESHOLD / STIFFNESS) ** (1.0 / 3.0))


def sphere_points(n=BALL_POINTS):
    """(n, 3) unit vectors spread evenly (Fibonacci spiral); deterministic."""
    k = np.arange(n, dtype=np.float64) + 0.5
    z = 1.0 - 2.0 * k / n
    phi = k * math.pi * (3.0 - math.sqrt(5.0))
    r = np.sqrt(np.clip(1.0 - z * z, 0.0, 1.0))
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def entry_balls(entry):
    """The balls (centre (3,), radius) whose convex hull is the primitive's surface."""
    return [(np.asarray(c, float), float(r)) for c, r in kinds.entry_balls(entry)]


def hull_points(entry, n=BALL_POINTS):
    """Points on the primitive's balls, (k n, 3), world units."""
    unit = sphere_points(n)
    return np.concatenate([c + r * unit for c, r in entry_balls(entry)])


def _signature(entries):
    text = json.dumps(entries, sort_keys=True, default=float)
    return hashlib.sha1(text.encode()).hexdigest()


def build_hull_mesh(name, entries):
    """A new mesh datablock: the convex hull of each entry's balls, all in one mesh."""
    bm = bmesh.new()
    try:
        for e in entries:
            verts = [bm.verts.new(p) for p in hull_points(e)]
            res = bmesh.ops.convex_hull(bm, input=verts)
            drop = list({g for g in res["geom_interior"] + res["geom_unused"]
                         if isinstance(g, bmesh.types.BMVert)})
            if drop:
                bmesh.ops.delete(bm, geom=drop, context="VERTS")
        bmesh.ops.recalc_face_normals(bm, faces=bm.faces)
        mesh = bpy.data.meshes.new(name)
        bm.to_mesh(mesh)
    finally:
        bm.free()
    for poly in mesh.polygons:
        poly.use_smooth = True
    return mesh


def metaball_elements(entry):
    """Metaball elements for one primitive: dicts of type, co, radius, and for capsules
    size_x and the rotation (a quaternion taking +X to the segment's direction)."""
    def ball(c, r):
        return {"type": "BALL", "co": Vector(c), "radius": r / _SURFACE_FACTOR}

    def capsule(p, q, r):
        p, q = Vector(p), Vector(q)
        d = q - p
        if d.length <= 1e-9:
            return ball(p, r)
        return {"type": "CAPSULE", "co": (p + q) / 2, "radius": r / _SURFACE_FACTOR,
                "size_x": d.length / 2, "rotation": Vector((1, 0, 0)).rotation_difference(d)}

    t = entry["type"]
    if t == "sphere":
        return [ball(entry["center"], entry["radius"])]
    if t == "segment":
        return [capsule(entry["p"], entry["q"], 0.5 * (entry["radius_p"] + entry["radius_q"]))]
    v, r = entry["vertices"], entry["radii"]
    out = [capsule(v[i], v[(i + 1) % 3], 0.5 * (r[i] + r[(i + 1) % 3])) for i in range(3)]
    out.append(ball(np.mean(v, axis=0), float(np.mean(r))))
    return out


def _fill_metaball(mb, entries):
    mb.elements.clear()
    mb.threshold = THRESHOLD
    smallest = min(min(b[1] for b in entry_balls(e)) for e in entries)
    mb.resolution = max(0.01, smallest / 4)
    mb.render_resolution = max(0.005, smallest / 8)
    for e in entries:
        for spec in metaball_elements(e):
            el = mb.elements.new(type=spec["type"])
            el.co = spec["co"]
            el.radius = spec["radius"]
            el.stiffness = STIFFNESS
            if spec["type"] == "CAPSULE":
                el.size_x = spec["size_x"]
                el.rotation = spec["rotation"]


# --------------------------------------------------------------------------- scene level


def geometry_collection(scene, create=False):
    """The scene's "SoftShadow Geometry" collection (a child of the scene collection)."""
    for c in scene.collection.children:
        if c.name == COLLECTION or c.name.startswith(COLLECTION + "."):
            return c
    if not create:
        return None
    coll = bpy.data.collections.new(COLLECTION)
    scene.collection.children.link(coll)
    return coll


def wanted_geometry(scene, depsgraph=None):
    """What should exist: ({key: (object type 'MESH'|'META', name, entries, source)},
    {object: error}). The object type is the generated object's Blender ``obj.type``: a hull
    mesh for an object's union primitives, a metaball for a blend group.

    Objects whose export fails are left out and their message is returned instead."""
    want, errors, groups = {}, {}, {}
    for obj in primitive_objects(scene):
        if obj.softshadow.kind == "METABALL" and obj.type == "META":
            continue  # its own isosurface (any other object type: the export's message)
        try:
            entries = primitive_entries(obj, depsgraph)
        except ExportError as exc:
            errors[obj.name] = str(exc)
            continue
        union = [e for e in entries if not e.get("group")]
        if union:
            want[obj.name] = ("MESH", MESH_PREFIX + obj.name, union, obj)
        for e in entries:
            if e.get("group"):
                groups.setdefault(e["group"], []).append(e)
    for g, entries in groups.items():
        want["group:" + g] = ("META", BLEND_PREFIX + g.replace(".", "_"), entries, None)
    return want, errors


def _remove_object(obj):
    data = obj.data
    bpy.data.objects.remove(obj, do_unlink=True)
    if data is not None and data.users == 0:
        if isinstance(data, bpy.types.Mesh):
            bpy.data.meshes.remove(data)
        elif isinstance(data, bpy.types.MetaBall):
            bpy.data.metaballs.remove(data)


def _new_generated(name, data, key, source, coll):
    obj = bpy.data.objects.new(name, data)
    obj.softshadow.generated = True
    obj.softshadow.source_key = key
    obj.softshadow.source = source
    coll.objects.link(obj)
    return obj


def update_geometry(scene, depsgraph=None):
    """Make the generated geometry match the scene's primitives. Returns
    ``{"built": [keys rebuilt], "removed": [keys], "errors": {object: message}}``."""
    want, errors = wanted_geometry(scene, depsgraph)
    coll = geometry_collection(scene, create=True)
    have = {o.softshadow.source_key: o for o in coll.objects if o.softshadow.generated}
    built, removed = [], []
    for key, obj in list(have.items()):
        if key not in want or (obj.type == "MESH") != (want[key][0] == "MESH"):
            _remove_object(obj)
            del have[key]
            removed.append(key)
    for key, (object_type, name, entries, source) in want.items():
        sig = _signature(entries)
        obj = have.get(key)
        if obj is not None and obj.softshadow.signature == sig:
            continue
        if object_type == "MESH":
            mesh = build_hull_mesh(name, entries)
            if obj is None:
                obj = _new_generated(name, mesh, key, source, coll)
            else:
                old, obj.data = obj.data, mesh
                if old.users == 0:
                    bpy.data.meshes.remove(old)
        else:
            if obj is None:
                obj = _new_generated(name, bpy.data.metaballs.new(name), key, None, coll)
            _fill_metaball(obj.data, entries)
        obj.softshadow.signature = sig
        built.append(key)
    return {"built": built, "removed": removed, "errors": errors}


def remove_geometry(scene):
    """Remove every generated object of ``scene``, its data and the collection. Returns the
    number of objects removed."""
    coll = geometry_collection(scene)
    gen = [o for o in scene.objects if o.softshadow.generated]
    for o in gen:
        _remove_object(o)
    if coll is not None and len(coll.objects) == 0 and len(coll.children) == 0:
        bpy.data.collections.remove(coll)
    return len(gen)


def _is_primitive_update(update):
    idb = update.id
    if not isinstance(idb, bpy.types.Object):
        return isinstance(idb, (bpy.types.Curve, bpy.types.Mesh, bpy.types.Scene))
    orig = idb.original
    return orig.softshadow.kind != "NONE" and not orig.softshadow.generated


@persistent
def on_depsgraph_update(scene, depsgraph):
    """Follow edits: rebuild changed geometry in scenes that already have it (viewport
    depsgraphs only: a render's depsgraph never changes data)."""
    if getattr(depsgraph, "mode", "VIEWPORT") != "VIEWPORT":
        return
    if not scene.softshadow.auto_geometry or geometry_collection(scene) is None:
        return
    if not any(_is_primitive_update(u) for u in depsgraph.updates):
        return
    update_geometry(scene, depsgraph)


# --------------------------------------------------------------------------- operators


class SOFTSHADOW_OT_generate_geometry(bpy.types.Operator):
    """Make meshes and metaballs of the shadow primitives, so that Cycles renders them"""

    bl_idname = "softshadow.generate_geometry"
    bl_label = "Generate Geometry"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        if context.scene is not None:
            return True
        return compat.poll_refused(cls, tip_("Needs a scene"))

    def execute(self, context):
        res = update_geometry(context.scene, context.evaluated_depsgraph_get())
        for name, msg in res["errors"].items():
            self.report({"WARNING"}, f"Skipped '{name}': {msg}")
        self.report({"INFO"}, f"Geometry: {len(res['built'])} built, "
                              f"{len(res['removed'])} removed")
        return {"FINISHED"}


class SOFTSHADOW_OT_remove_geometry(bpy.types.Operator):
    """Remove the generated geometry (the collection "SoftShadow Geometry" and its objects)"""

    bl_idname = "softshadow.remove_geometry"
    bl_label = "Remove Geometry"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        if context.scene is not None and geometry_collection(context.scene) is not None:
            return True
        return compat.poll_refused(cls, tip_("The scene has no generated geometry"))

    def execute(self, context):
        n = remove_geometry(context.scene)
        self.report({"INFO"}, f"Removed {n} generated object(s)")
        return {"FINISHED"}


classes = (SOFTSHADOW_OT_generate_geometry, SOFTSHADOW_OT_remove_geometry)


def register():
    if on_depsgraph_update not in bpy.app.handlers.depsgraph_update_post:
        bpy.app.handlers.depsgraph_update_post.append(on_depsgraph_update)


def unregister():
    handlers = bpy.app.handlers.depsgraph_update_post
    for h in [h for h in handlers if getattr(h, "__name__", "") == "on_depsgraph_update"
              and getattr(h, "__module__", "") == __name__]:
        handlers.remove(h)
