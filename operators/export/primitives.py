"""Shadow-primitive objects as scene-format primitive entries (world coordinates, world units).

One builder per kind (``Object.softshadow.kind``, the table in operators/kinds.py); see the
package docstring for what becomes what. Every radius is multiplied by ``radius_scale``; the
falloff radius is ``falloff_scale x radius`` except for metaballs (:func:`metaball_radii`).
"""

import math
from contextlib import contextmanager
from dataclasses import dataclass

from mathutils import Vector
from mathutils.geometry import interpolate_bezier

from .. import kinds
from .checks import (
    MIN_FALLOFF_SCALE,
    MIN_RADIUS_SCALE,
    ExportError,
    a_word,
    at_least,
    check_radius,
    evaluated,
    finite_vec,
    world_scale,
)

MAX_MESH_TRIANGLES = 2000  # a "low-poly" mesh: more faces than this is refused with a message
MAX_PRIMITIVES = 20000  # a scene description with more primitives is refused with a message


@dataclass(frozen=True)
class Seen:
    """One primitive object as the render sees it: ``obj`` the original object (its settings),
    ``ev`` the evaluated object (its geometry: modifiers, hooks, armatures, shape keys),
    ``matrix`` its world matrix (an instance's own), ``name`` the object's name or, for an
    instance, "<instancer>/<object>"; ``depsgraph`` the one it was evaluated in (or None)."""

    obj: object
    ev: object
    matrix: object
    name: str
    depsgraph: object = None


def seen_object(obj, depsgraph=None):
    """``obj`` itself (not an instance) as ``depsgraph`` evaluates it."""
    ev = evaluated(obj, depsgraph)
    return Seen(obj, ev, ev.matrix_world.copy(), obj.name, depsgraph)


#: modifiers that move a curve's points; Blender applies them to the spline points (what the
#: export reads) only with "Apply on Spline" on, except hooks (and soft bodies, mesh deform)
#: which always are
SPLINE_DEFORMERS = ("ARMATURE", "LATTICE", "CURVE", "CAST", "SIMPLE_DEFORM", "WARP", "WAVE",
                    "SHRINKWRAP", "SMOOTH", "DISPLACE")


def deformers_off_spline(obj):
    """The render-enabled modifiers of curve ``obj`` that deform its surface but not its spline
    points (``use_apply_on_spline`` off): the shadow would not follow them."""
    return [m for m in getattr(obj, "modifiers", ())
            if m.type in SPLINE_DEFORMERS and m.show_render and not m.use_apply_on_spline]


def _check_deformers(obj):
    off = deformers_off_spline(obj)
    if off:
        names = ", ".join(f"'{m.name}'" for m in off)
        raise ExportError(f"Curve '{obj.name}': modifier {names} deforms the surface but not "
                          "the spline points the shadow is read from; turn on its Apply on "
                          "Spline, or convert the curve again (the converters do)")


@contextmanager
def curve_data(seen):
    """The curve data the render sees: the evaluated curve with its deform modifiers (hooks,
    armatures) and shape keys applied (``Object.to_curve``), in object space; the original
    data without a depsgraph."""
    if seen.depsgraph is None or seen.ev is seen.obj:
        yield seen.obj.data
        return
    try:
        data = seen.ev.to_curve(seen.depsgraph, apply_modifiers=True)
    except RuntimeError:  # not a curve the depsgraph can give (e.g. no geometry)
        yield seen.ev.data
        return
    try:
        yield data
    finally:
        seen.ev.to_curve_clear()


def metaball_radii(element_radius, stiffness, threshold):
    """Surface radius and falloff radius of one metaball element, in the element's own units.

    Blender's field of an element is ``s (1 - d^2/r^2)^3`` for d < r (r = element radius,
    s = stiffness) and the surface lies where the field equals the metaball's threshold t. Alone,
    an element's surface is at ``d = r sqrt(1 - (t/s)^(1/3))``: that is the primitive's radius.
    The field vanishes at d = r: that is its falloff radius (the paper's r_ss). Returns
    (radius, falloff_radius); radius is 0 when s <= t (the element has no surface of its own).
    """
    r, s, t = float(element_radius), float(stiffness), float(threshold)
    if s <= 0.0 or t >= s:
        return 0.0, r
    return r * math.sqrt(max(0.0, 1.0 - (t / s) ** (1.0 / 3.0))), r


# --------------------------------------------------------------------------- curves


def curve_polylines(obj, matrix=None, data=None):
    """Per spline: a list of (world point, radius factor) with Bezier spans sampled at the
    curve's ``resolution_u`` and cyclic splines closed (first point repeated at the end).

    The radius factor is the point's ``radius`` (not yet times bevel depth and scale). NURBS
    splines are taken as their control polygon. Raises ExportError for a spline with fewer than
    two points, or for more than MAX_PRIMITIVES segments (checked before sampling). ``data``:
    the curve data to read (default ``obj.data``; see :func:`curve_data`).
    """
    m = obj.matrix_world if matrix is None else matrix
    data = obj.data if data is None else data
    res_u = max(1, int(data.resolution_u))
    estimate = sum((len(s.bezier_points) * res_u if s.type == "BEZIER" else len(s.points))
                   for s in data.splines)
    if estimate > MAX_PRIMITIVES:
        raise ExportError(f"Curve '{obj.name}': about {estimate} segments is more than the "
                          f"limit of {MAX_PRIMITIVES} primitives (lower the curve's resolution "
                          "or use fewer points)")
    out = []
    for i, spline in enumerate(data.splines):
        if spline.type == "BEZIER":
            pts = list(spline.bezier_points)
            knots = [(p.co.copy(), p.handle_left.copy(), p.handle_right.copy(), p.radius)
                     for p in pts]
        else:
            pts = list(spline.points)
            knots = [(Vector(p.co[:3]), None, None, p.radius) for p in pts]
        if len(knots) < 2:
            raise ExportError(f"Curve '{obj.name}': spline {i} has {len(knots)} point(s); "
                              "a segment needs at least two")
        pairs = list(zip(knots[:-1], knots[1:], strict=True))
        if spline.use_cyclic_u:
            pairs.append((knots[-1], knots[0]))
        line = [(knots[0][0], knots[0][3])]
        res = res_u if spline.type == "BEZIER" else 1
        for a, b in pairs:
            if spline.type == "BEZIER" and res > 1:
                pts_ab = interpolate_bezier(a[0], a[2], b[1], b[0], res + 1)
                for k in range(1, res + 1):
                    t = k / res
                    line.append((pts_ab[k], (1 - t) * a[3] + t * b[3]))
            else:
                line.append((b[0], b[3]))
        out.append([(m @ p, r) for p, r in line])
    return out


def _curve_radius(obj, data, scale):
    ss = obj.softshadow
    bevel = float(data.bevel_depth)
    return bevel * scale * ss.radius_scale, (
        f"point radius x bevel depth {bevel:g} x scale {scale:g} x radius scale "
        f"{ss.radius_scale:g}")


def _segments(obj, seen):
    _check_deformers(obj)
    scale = world_scale(obj, seen.matrix)
    with curve_data(seen) as data:
        factor, how = _curve_radius(obj, data, scale)
        lines = curve_polylines(obj, seen.matrix, data)
    out = []
    for i, line in enumerate(lines):
        for j, ((p, rp), (q, rq)) in enumerate(zip(line[:-1], line[1:], strict=True)):
            field = f"spline {i} point {j} radius ({how})"
            radius_p = check_radius(rp * factor, obj, field)
            field = f"spline {i} point {j + 1} radius ({how})"
            radius_q = check_radius(rq * factor, obj, field)
            out.append({"type": "segment",
                        "p": finite_vec(p, obj, "location"),
                        "q": finite_vec(q, obj, "location"),
                        "radius_p": radius_p, "radius_q": radius_q})
    if not out:
        raise ExportError(f"Curve '{obj.name}': has no splines; a segment needs a spline of at "
                          "least two points")
    return out


def _curve_triangles(obj, seen):
    _check_deformers(obj)
    scale = world_scale(obj, seen.matrix)
    m = seen.matrix
    with curve_data(seen) as data:
        factor, how = _curve_radius(obj, data, scale)
        splines = [[(p.co.copy(), p.radius) for p in s.bezier_points] if s.type == "BEZIER"
                   else [(Vector(p.co[:3]), p.radius) for p in s.points] for s in data.splines]
    out = []
    for i, pts in enumerate(splines):
        if len(pts) != 3:
            raise ExportError(f"Curve '{obj.name}': spline {i} has {len(pts)} point(s); "
                              "a triangle needs a spline of exactly three")
        out.append({"type": "triangle",
                    "vertices": [finite_vec(m @ p, obj, "location") for p, _ in pts],
                    "radii": [check_radius(r * factor, obj,
                                            f"spline {i} point {k} radius ({how})")
                              for k, (_, r) in enumerate(pts)]})
    if not out:
        raise ExportError(f"Curve '{obj.name}': has no splines")
    return out


def _mesh_triangles(obj, seen):
    ev = seen.ev
    world_scale(obj, seen.matrix)
    ss = obj.softshadow
    r = check_radius(ss.mesh_radius * ss.radius_scale, obj,
                      f"mesh radius ({ss.mesh_radius:g} x radius scale {ss.radius_scale:g})")
    mesh = ev.to_mesh()
    try:
        mesh.calc_loop_triangles()
        tris = mesh.loop_triangles
        if len(tris) == 0:
            raise ExportError(f"Mesh '{obj.name}': has no faces to make triangles of")
        if len(tris) > MAX_MESH_TRIANGLES:
            raise ExportError(f"Mesh '{obj.name}': {len(tris)} triangles is more than the "
                              f"limit of {MAX_MESH_TRIANGLES} for primitive triangles; "
                              "use a low-poly proxy")
        m = seen.matrix
        verts = [m @ v.co for v in mesh.vertices]
        return [{"type": "triangle",
                 "vertices": [finite_vec(verts[k], obj, "vertex") for k in t.vertices],
                 "radii": [r, r, r]} for t in tris]
    finally:
        ev.to_mesh_clear()


def _triangles(obj, seen):
    if obj.type == "CURVE":
        return _curve_triangles(obj, seen)
    if obj.type == "MESH":
        return _mesh_triangles(obj, seen)
    raise ExportError(f"Object '{obj.name}': kind TRIANGLES needs a curve or a mesh, "
                      f"and this is {a_word(obj.type.lower())}")


def _sphere(obj, seen):
    if obj.type != "EMPTY" or obj.empty_display_type != "SPHERE":
        what = obj.type.lower() if obj.type != "EMPTY" else (
            f"empty of display type {obj.empty_display_type}")
        raise ExportError(f"Object '{obj.name}': kind SPHERE needs an empty of display type "
                          f"Sphere, and this is {a_word(what)}")
    scale = world_scale(obj, seen.matrix)
    ss = obj.softshadow
    size = float(obj.empty_display_size)
    r = check_radius(size * scale * ss.radius_scale, obj,
                      f"radius (display size {size:g} x scale {scale:g} x radius scale "
                      f"{ss.radius_scale:g})")
    return [{"type": "sphere",
             "center": finite_vec(seen.matrix.translation, obj, "location"),
             "radius": r}]


def _metaball(obj, seen):
    scale = world_scale(obj, seen.matrix)
    mb = obj.data
    ss = obj.softshadow
    m = seen.matrix
    out = []
    for i, el in enumerate(mb.elements):
        if el.hide:
            continue
        if el.type not in ("BALL", "CAPSULE"):
            raise ExportError(f"Metaball '{obj.name}': element {i} is {el.type}; only BALL "
                              "and CAPSULE elements become primitives")
        if el.use_negative:
            raise ExportError(f"Metaball '{obj.name}': element {i} is negative; negative "
                              "elements have no primitive")
        r, fr = metaball_radii(el.radius, el.stiffness, mb.threshold)
        if r <= 0.0:
            raise ExportError(f"Metaball '{obj.name}': element {i} has stiffness "
                              f"{el.stiffness:g} <= threshold {mb.threshold:g}, so it has no "
                              "surface of its own (raise its stiffness)")
        f = scale * ss.radius_scale
        r = check_radius(r * f, obj, f"element {i} radius (radius {el.radius:g}, stiffness "
                          f"{el.stiffness:g}, threshold {mb.threshold:g}, scale {scale:g}, "
                          f"radius scale {ss.radius_scale:g})")
        fr = max(fr * f, r)
        centre = Vector(el.co)
        if el.type == "BALL":
            out.append({"type": "sphere", "center": finite_vec(m @ centre, obj, "location"),
                        "radius": r, "falloff_radius": fr})
        else:
            axis = el.rotation @ Vector((float(el.size_x), 0.0, 0.0))
            out.append({"type": "segment",
                        "p": finite_vec(m @ (centre - axis), obj, "location"),
                        "q": finite_vec(m @ (centre + axis), obj, "location"),
                        "radius_p": r, "radius_q": r, "falloff_radius": [fr, fr]})
    if not out:
        raise ExportError(f"Metaball '{obj.name}': has no visible elements")
    for e in out:
        e["group"] = seen.name
    return out


_PRIMITIVE_BUILDERS = {
    "SPHERE": _sphere,
    "SEGMENTS": _segments,
    "TRIANGLES": _triangles,
    "METABALL": _metaball,
}

def _radii_of(entry):
    """The radii of an entry, one per point (sphere 1, segment 2, triangle 3)."""
    return [r for _, r in kinds.entry_balls(entry)]


def primitive_entries(obj, depsgraph=None, kind=None, seen=None):
    """The scene-format primitive entries of one object (kind != NONE), world coordinates.

    Each entry has its type's keys, ``"falloff_radius"`` (a number for a sphere, one per point
    otherwise), ``"group"`` (absent for the scene's
    union) and ``"object"``. ``kind`` overrides ``obj.softshadow.kind`` (to check an object
    before converting it); ``seen`` (a :class:`Seen`) gives an instance's matrix and name
    (default: the object itself, :func:`seen_object`). Raises ExportError naming the object
    and field for bad input.
    """
    ss = obj.softshadow
    kind = ss.kind if kind is None else kind
    build = _PRIMITIVE_BUILDERS.get(kind)
    if build is None:
        raise ExportError(f"Object '{obj.name}': kind {kind} is not a primitive")
    why = kinds.mismatch(kind, obj.type)
    if why:
        raise ExportError(f"Object '{obj.name}': {why}")
    if not at_least(ss.radius_scale, MIN_RADIUS_SCALE):
        raise ExportError(f"Object '{obj.name}': radius scale must be at least "
                          f"{MIN_RADIUS_SCALE:g}, got {ss.radius_scale:g}")
    if not at_least(ss.falloff_scale, MIN_FALLOFF_SCALE):
        raise ExportError(f"Object '{obj.name}': falloff scale must be at least "
                          f"{MIN_FALLOFF_SCALE:g}, got {ss.falloff_scale:g}")
    target = ss.shadow_of
    if target is not None and target.type != "MESH":
        raise ExportError(f"Object '{obj.name}': shadow_of '{target.name}' is "
                          f"{a_word(target.type.lower())}, not a mesh")
    seen = seen_object(obj, depsgraph) if seen is None else seen
    entries = build(obj, seen)
    group = ss.group.strip()
    for e in entries:
        radii = _radii_of(e)
        if "falloff_radius" not in e:
            falloff = [r * ss.falloff_scale for r in radii]
            e["falloff_radius"] = falloff[0] if e["type"] == "sphere" else falloff
        falloff = e["falloff_radius"]
        falloff = falloff if isinstance(falloff, list) else [falloff]
        for f, r in zip(falloff, radii, strict=True):
            if not math.isfinite(f) or f < r:
                raise ExportError(f"Object '{obj.name}': falloff radius {f:g} must be at "
                                  f"least the radius {r:g} (falloff scale "
                                  f"{ss.falloff_scale:g} must be >= 1)")
        if "group" not in e and group:
            e["group"] = group
        e["object"] = seen.name
        e["name"] = seen.name
    return entries
