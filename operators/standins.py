"""Stand-in objects: the empties and bevelled curves that stand for shadow primitives, and the
shadow proxies fitted to a mesh.

A stand-in is drawn as what its shadow is, never as a flat-capped tube: new capsule and
triangle curves display as wire (``DISPLAY_TYPE``), spheres are Sphere empties. The bake hides
stand-ins from the camera (``export.stand_ins_to_hide``) unless ``show_in_bake`` is on.

Proxies (``make_proxies``): a capsule, plus optional spheres, fitted to a mesh's evaluated
vertices (world units), parented to the mesh, ``shadow_of`` the mesh, in the collection
"<mesh> Shadow Proxies" (:func:`proxy_collection_name`). Making proxies again replaces that
mesh's earlier ones; :func:`remove_proxies` removes them and the emptied collection.
"""

import bpy
import numpy as np
from mathutils import Vector

from .export import ExportError, world_scale
from .export.checks import MIN_LENGTH, at_least

#: how a new capsule or triangle curve is drawn in the viewport (its bevel has flat caps)
DISPLAY_TYPE = "WIRE"
PROXY_SUFFIX = " Shadow Proxies"
#: names proxies had before the proxy collection (still recognised as earlier proxies)
_LEGACY_NAMES = (" Capsule Proxy", " Sphere Proxy")


def _link(obj, collection):
    collection.objects.link(obj)
    return obj


def _check_length(name, field, value):
    """ExportError naming ``name`` unless ``value`` (world units) is at least MIN_LENGTH."""
    if not value > 0:
        raise ExportError(f"Object '{name}': {field} must be > 0, got {value}")
    if not at_least(value, MIN_LENGTH):
        raise ExportError(f"Object '{name}': {field} must be at least {MIN_LENGTH:g} (world "
                          f"units), got {value}")


def new_sphere(name, center, radius, collection):
    """An empty of display type Sphere of world radius ``radius`` at ``center``, kind SPHERE."""
    _check_length(name, "radius", radius)
    obj = bpy.data.objects.new(name, None)
    obj.empty_display_type = "SPHERE"
    obj.empty_display_size = float(radius)
    obj.location = Vector(center)
    obj.softshadow.kind = "SPHERE"
    return _link(obj, collection)


def new_poly_curve(name, points, radius, collection, cyclic=False, kind="SEGMENTS"):
    """A poly curve through ``points`` (world), bevel depth ``radius``, of primitive ``kind``,
    drawn as wire."""
    _check_length(name, "radius", radius)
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
    obj.display_type = DISPLAY_TYPE
    return _link(obj, collection)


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


def proxy_collection_name(mesh_obj):
    """The name of the collection holding ``mesh_obj``'s proxies."""
    return mesh_obj.name + PROXY_SUFFIX


def proxy_collection(mesh_obj, create=False):
    """The collection "<mesh> Shadow Proxies" (made as a child of the mesh's first collection,
    or the scene's, when ``create``), or None."""
    coll = bpy.data.collections.get(proxy_collection_name(mesh_obj))
    if coll is not None or not create:
        return coll
    coll = bpy.data.collections.new(proxy_collection_name(mesh_obj))
    parents = [c for c in mesh_obj.users_collection if c.library is None]
    parent = parents[0] if parents else bpy.context.scene.collection
    parent.children.link(coll)
    return coll


def proxies_of(mesh_obj):
    """The proxies made for ``mesh_obj``: objects whose ``shadow_of`` is the mesh and that are
    in its proxy collection (or carry the names proxies had before it), sorted by name."""
    coll = proxy_collection(mesh_obj)
    in_coll = set(coll.objects) if coll is not None else set()
    legacy = tuple(mesh_obj.name + s for s in _LEGACY_NAMES)
    return sorted((o for o in bpy.data.objects if o.softshadow.shadow_of == mesh_obj
                   and (o in in_coll or o.name.startswith(legacy))), key=lambda o: o.name)


def remove_proxies(mesh_obj):
    """Remove ``mesh_obj``'s proxies (objects and their now unused data) and the emptied proxy
    collection. Returns the number of objects removed."""
    gone = proxies_of(mesh_obj)
    for obj in gone:
        data = obj.data
        bpy.data.objects.remove(obj, do_unlink=True)
        if isinstance(data, bpy.types.Curve) and data.users == 0:
            bpy.data.curves.remove(data)
    coll = proxy_collection(mesh_obj)
    if coll is not None and not coll.objects and not coll.children:
        bpy.data.collections.remove(coll)
    return len(gone)


def _mesh_points(mesh_obj, depsgraph):
    ev = mesh_obj.evaluated_get(depsgraph) if depsgraph is not None else mesh_obj
    mesh = ev.to_mesh()
    try:
        co = np.empty(len(mesh.vertices) * 3, dtype=np.float64)
        mesh.vertices.foreach_get("co", co)
    finally:
        ev.to_mesh_clear()
    m = np.array(ev.matrix_world, dtype=np.float64)
    return co.reshape(-1, 3) @ m[:3, :3].T + m[:3, 3], ev.matrix_world.copy()


def make_proxies(mesh_obj, spheres=0, collection=None, depsgraph=None):
    """Fit a capsule (plus ``spheres`` spheres) to ``mesh_obj``'s evaluated vertices and add
    them as primitives whose ``shadow_of`` is the mesh, parented to it (they follow it), in
    ``collection`` (default: "<mesh> Shadow Proxies"). The mesh's earlier proxies are removed
    first. Raises ExportError (nothing changed) for a non-mesh, a zero-scale mesh or fewer than
    two distinct vertices. Returns the new objects."""
    if mesh_obj.type != "MESH":
        raise ExportError(f"Object '{mesh_obj.name}': proxies are fitted to meshes, and this "
                          f"is a {mesh_obj.type.lower()} object")
    world_scale(mesh_obj)
    pts, matrix = _mesh_points(mesh_obj, depsgraph)
    if len(pts) < 2 or not np.isfinite(pts).all() or np.ptp(pts, axis=0).max() <= 1e-9:
        raise ExportError(f"Mesh '{mesh_obj.name}': needs at least two distinct, finite "
                          "vertices to fit proxies to")
    (p, q, r), balls = fit_proxies(pts, spheres)
    remove_proxies(mesh_obj)
    collection = collection or proxy_collection(mesh_obj, create=True)
    made = [new_poly_curve(f"{mesh_obj.name} Capsule Proxy", [p, q], r, collection)]
    made += [new_sphere(f"{mesh_obj.name} Sphere Proxy", c, rr, collection) for c, rr in balls]
    inv = matrix.inverted()
    for o in made:
        o.softshadow.shadow_of = mesh_obj
        o.parent = mesh_obj
        o.matrix_parent_inverse = inv
    return made
