"""Exact Cycles geometry for compare's truth: the primitives as Cycles intersects them exactly.

What the truth renders per primitive kind (the union primitives; :data:`MADE_WITH` says it in
the report's words):

| kind       | exact geometry                                                               |
| ---------- | ---------------------------------------------------------------------------- |
| sphere     | a point cloud: a mesh of vertices with a float point attribute ``r`` and a    |
|            | Geometry Nodes modifier Mesh to Points (Radius = Named Attribute ``r``)       |
|            | then Set Material: Cycles intersects each point as a true sphere              |
| segment    | a hair Curves object of POLY curves (``position``, ``radius``): a round       |
|            | linear segment, the hull of its two end balls; and the two end balls as       |
|            | points (no end caps on 4.2, 4.5: ``compat.curves_have_end_caps``; a ray along |
|            | the axis misses the curve on every version)                                   |
| triangle   | the union of its three edge capsules (as segments) and the solid between the  |
|            | two planes tangent to its three balls (a 6-vertex mesh, flat faces)           |
| blend group| the generated metaball (``generated.py``): no exact geometry; bias measured   |

A segment whose bigger ball holds the other is that ball alone; a triangle whose radii change
faster than its edges (|grad r| >= 1, no tangent planes) is its three edge capsules, as in
``softshadow_addon.models.hull.point_phi``. Everything is in world coordinates (object matrix
identity), in the "SoftShadow Geometry" collection, marked ``softshadow.generated`` so that the
export ignores it and the bake turns its Cycles shadows off (``export.shadow_casters_to_hide``).
"""

from __future__ import annotations

import math

import bpy
import numpy as np

from .. import compat, generated

EXACT_PREFIX = "SoftShadow Exact "
RADIUS_ATTRIBUTE = "r"
KINDS = ("sphere", "segment", "triangle")

#: How the truth renders each kind (the report's words); "segment" depends on the version.
MADE_WITH = {
    "sphere": "point cloud (Geometry Nodes Mesh to Points, radius attribute): exact spheres",
    "segment": {True: "Cycles POLY hair curve (a round linear segment with its end caps) and its "
                      "two end balls as points (a ray along the axis misses the curve)",
                False: "Cycles hair curve (no end caps in this version) and its two end balls "
                       "as points"},
    "triangle": "its three edge capsules (as segments) and the 6-vertex solid between the two "
                "planes tangent to its balls",
    "group": "the generated metaball of the blend group (no exact Cycles geometry)",
}


def made_with(kind: str) -> str:
    """How the truth renders primitives of ``kind`` ('sphere', 'segment', 'triangle', 'group')."""
    text = MADE_WITH[kind]
    return text[compat.curves_have_end_caps()] if isinstance(text, dict) else text


# ------------------------------------------------------------------------- the shapes (numpy)


def segment_parts(p, rp, q, rq):
    """What renders a cone-sphere: ``(balls, curves)``; balls [(c, r)], curves [(p, rp, q, rq)].
    A segment whose bigger ball holds the smaller is one ball; otherwise one curve and its two
    end balls: 4.2 and 4.5 draw no end caps, and on every version a ray exactly along the
    curve's axis misses it (an orthographic view down a capsule's axis showed nothing on 5.0.1),
    where the balls show the hull's exact outline (the bigger end's disc)."""
    p, q = np.asarray(p, float), np.asarray(q, float)
    if float(np.linalg.norm(q - p)) <= abs(rp - rq) + 1e-12:
        return ([(p, rp)] if rp >= rq else [(q, rq)]), []
    return [(p, rp), (q, rq)], [(p, float(rp), q, float(rq))]


def triangle_slab(vertices, radii):
    """The 6 points where the two planes tangent to three balls touch them, ``(6, 3)`` (the
    side of +n first, then of -n; n the triangle's unit normal), or None where no such planes
    exist (degenerate triangle, or |grad r| >= 1 in the triangle's plane).

    With e1 = c1 - c0, e2 = c2 - c0 and g the in-plane gradient of r (g.e1 = r1 - r0,
    g.e2 = r2 - r0), the planes' unit normals are -g +- n sqrt(1 - |g|^2), and ball i touches
    the plane of normal m at c_i + r_i m."""
    c = np.asarray(vertices, float)
    r = np.asarray(radii, float)
    e1, e2 = c[1] - c[0], c[2] - c[0]
    n = np.cross(e1, e2)
    nn = float(n @ n)
    if nn <= 1e-24 * max(float(e1 @ e1) * float(e2 @ e2), 1e-300):
        return None
    gram = np.array([[e1 @ e1, e1 @ e2], [e1 @ e2, e2 @ e2]])
    a, b = np.linalg.solve(gram, [r[1] - r[0], r[2] - r[0]])
    g = a * e1 + b * e2
    gg = float(g @ g)
    if gg >= 1.0 - 1e-9:
        return None
    nh = n / math.sqrt(nn)
    normals = [-g + s * nh * math.sqrt(1.0 - gg) for s in (1.0, -1.0)]
    return np.array([c[i] + r[i] * m for m in normals for i in range(3)])


def exact_parts(entries):
    """The exact geometry of union primitive entries, per kind:
    ``{kind: {"balls": [(c, r)], "curves": [(p, rp, q, rq)], "slabs": [(6, 3) array]}}``."""
    parts = {}
    for e in entries:
        kind = e["type"]
        got = parts.setdefault(kind, {"balls": [], "curves": [], "slabs": []})
        if kind == "sphere":
            got["balls"].append((np.asarray(e["center"], float), float(e["radius"])))
            continue
        if kind == "segment":
            edges = [(e["p"], e["radius_p"], e["q"], e["radius_q"])]
        else:
            v, rr = e["vertices"], e["radii"]
            edges = [(v[i], rr[i], v[(i + 1) % 3], rr[(i + 1) % 3]) for i in range(3)]
            slab = triangle_slab(v, rr)
            if slab is not None:
                got["slabs"].append(slab)
        for p, rp, q, rq in edges:
            balls, curves = segment_parts(p, float(rp), q, float(rq))
            got["balls"] += balls
            got["curves"] += curves
    return parts


# ------------------------------------------------------------------------- Blender objects


def _points_group():
    """The node group: the mesh's vertices as points of radius ``r``, then Set Material."""
    name = "SoftShadow Exact Points"
    ng = bpy.data.node_groups.get(name)
    if ng is not None:
        return ng
    ng = bpy.data.node_groups.new(name, "GeometryNodeTree")
    ng.interface.new_socket("Geometry", in_out="INPUT", socket_type="NodeSocketGeometry")
    ng.interface.new_socket("Geometry", in_out="OUTPUT", socket_type="NodeSocketGeometry")
    nodes, links = ng.nodes, ng.links
    gin, gout = nodes.new("NodeGroupInput"), nodes.new("NodeGroupOutput")
    to_points = nodes.new("GeometryNodeMeshToPoints")
    attr = nodes.new("GeometryNodeInputNamedAttribute")
    attr.data_type = "FLOAT"
    attr.inputs["Name"].default_value = RADIUS_ATTRIBUTE
    material = nodes.new("GeometryNodeSetMaterial")
    links.new(gin.outputs[0], to_points.inputs["Mesh"])
    links.new(attr.outputs["Attribute"], to_points.inputs["Radius"])
    links.new(to_points.outputs[0], material.inputs["Geometry"])
    links.new(material.outputs[0], gout.inputs[0])
    return ng


def points_object(name, balls, material=None):
    """A point cloud of true spheres (Mesh to Points): ``balls`` [(centre, radius)]."""
    mesh = bpy.data.meshes.new(name)
    mesh.vertices.add(len(balls))
    mesh.vertices.foreach_set("co", np.concatenate([c for c, _ in balls]).astype(np.float32))
    attr = mesh.attributes.new(RADIUS_ATTRIBUTE, "FLOAT", "POINT")
    attr.data.foreach_set("value", np.array([r for _, r in balls], np.float32))
    obj = bpy.data.objects.new(name, mesh)
    mod = obj.modifiers.new("Mesh to Points", "NODES")
    mod.node_group = _points_group()
    for node in mod.node_group.nodes:
        if node.bl_idname == "GeometryNodeSetMaterial":
            node.inputs["Material"].default_value = material
    return obj


def curves_object(name, curves, material=None):
    """A hair Curves object of POLY two-point curves: ``curves`` [(p, rp, q, rq)]."""
    data = bpy.data.hair_curves.new(name)
    data.add_curves([2] * len(curves))
    compat.set_curves_poly(data)
    pos = np.array([[p, q] for p, _, q, _ in curves], np.float32).reshape(-1)
    data.attributes["position"].data.foreach_set("vector", pos)
    if "radius" not in data.attributes:
        data.attributes.new("radius", "FLOAT", "POINT")
    rad = np.array([[rp, rq] for _, rp, _, rq in curves], np.float32).reshape(-1)
    data.attributes["radius"].data.foreach_set("value", rad)
    if material is not None:
        data.materials.append(material)
    return bpy.data.objects.new(name, data)


def slab_object(name, slabs, material=None):
    """A mesh of the 6-vertex solids between tangent planes (flat shaded, outward faces)."""
    verts, faces = [], []
    for s in slabs:
        k = len(verts)
        verts += [tuple(map(float, p)) for p in s]
        faces += [(k, k + 1, k + 2), (k + 3, k + 5, k + 4)]
        for i in range(3):
            j = (i + 1) % 3
            faces += [(k + i, k + 3 + i, k + 3 + j, k + j)]
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(verts, [], faces)
    mesh.validate()
    mesh.update()
    # outward faces: each solid is convex, so a face must point away from its centroid
    co = np.array(verts)
    for poly in mesh.polygons:
        first = (poly.vertices[0] // 6) * 6         # the solid this face belongs to
        centre = co[first:first + 6].mean(axis=0)
        if np.dot(np.array(poly.normal), np.array(poly.center) - centre) < 0:
            poly.flip()
    mesh.update()
    if material is not None:
        mesh.materials.append(material)
    return bpy.data.objects.new(name, mesh)


def build_exact_geometry(scene, description, material=None) -> dict:
    """Replace the generated hull meshes of ``scene``'s union primitives by exact geometry.

    ``description``: the scene description (its union primitives are built). The hull meshes
    that ``generated.update_geometry`` made are removed; blend groups keep their metaballs.
    Returns ``{kind: [object names]}`` for 'sphere', 'segment', 'triangle' present."""
    coll = generated.geometry_collection(scene, create=True)
    for obj in [o for o in coll.objects if o.softshadow.generated and o.type == "MESH"]:
        mesh = obj.data
        bpy.data.objects.remove(obj, do_unlink=True)
        if mesh.users == 0:
            bpy.data.meshes.remove(mesh)
    entries = [e for e in description["primitives"] if not e.get("group")]
    made = {}
    for kind, got in exact_parts(entries).items():
        objs = []
        if got["balls"]:
            objs.append(points_object(f"{EXACT_PREFIX}{kind} balls", got["balls"], material))
        if got["curves"]:
            objs.append(curves_object(f"{EXACT_PREFIX}{kind} curves", got["curves"], material))
        if got["slabs"]:
            objs.append(slab_object(f"{EXACT_PREFIX}{kind} slabs", got["slabs"], material))
        for obj in objs:
            obj.softshadow.generated = True
            obj.softshadow.source_key = f"exact:{kind}"
            coll.objects.link(obj)
        made[kind] = [o.name for o in objs]
    scene.cycles_curves.shape = "THICK"
    return made
