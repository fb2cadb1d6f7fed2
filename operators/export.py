"""The Blender scene as the engine's scene description (format "softshadow-scene", version 1).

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
returned; this module never changes the scene.
"""

import math
import re

import bpy
from mathutils import Vector
from mathutils.geometry import interpolate_bezier

FORMAT = "softshadow-scene"
VERSION = 1
MAX_MESH_TRIANGLES = 2000  # a "low-poly" mesh: more faces than this is refused with a message
MAX_PRIMITIVES = 20000  # a scene description with more primitives is refused with a message


class ExportError(ValueError):
    """Bad input in the Blender scene; the message names the object and the field."""


# --------------------------------------------------------------------------- helpers


def _finite_vec(v, obj, field):
    out = [float(c) for c in v]
    if not all(math.isfinite(c) for c in out):
        raise ExportError(f"Object '{obj.name}': {field} is not finite: {out}")
    return out


def world_scale(obj, matrix=None):
    """Largest absolute world scale factor of ``obj`` (> 0); raises ExportError for zero scale."""
    m = obj.matrix_world if matrix is None else matrix
    scale = [abs(float(s)) for s in m.to_scale()]
    if not all(math.isfinite(s) for s in scale):
        raise ExportError(f"Object '{obj.name}': scale is not finite: {scale}")
    if max(scale) <= 1e-12 or abs(m.to_3x3().determinant()) <= 1e-30:
        raise ExportError(f"Object '{obj.name}': scale is zero ({scale}); "
                          "a zero-scale object has no size")
    return max(scale)


def _check_radius(r, obj, field):
    r = float(r)
    if not math.isfinite(r) or r <= 0.0:
        raise ExportError(f"Object '{obj.name}': {field} must be > 0, got {r}")
    return r


def _evaluated(obj, depsgraph):
    if depsgraph is None:
        return obj
    try:
        return obj.evaluated_get(depsgraph)
    except (RuntimeError, ReferenceError):  # not in this depsgraph
        return obj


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


def curve_polylines(obj, matrix=None):
    """Per spline: a list of (world point, radius factor) with Bezier spans sampled at the
    curve's ``resolution_u`` and cyclic splines closed (first point repeated at the end).

    The radius factor is the point's ``radius`` (not yet times bevel depth and scale). NURBS
    splines are taken as their control polygon. Raises ExportError for a spline with fewer than
    two points, or for more than MAX_PRIMITIVES segments (checked before sampling).
    """
    m = obj.matrix_world if matrix is None else matrix
    res_u = max(1, int(obj.data.resolution_u))
    estimate = sum((len(s.bezier_points) * res_u if s.type == "BEZIER" else len(s.points))
                   for s in obj.data.splines)
    if estimate > MAX_PRIMITIVES:
        raise ExportError(f"Curve '{obj.name}': about {estimate} segments is more than the "
                          f"limit of {MAX_PRIMITIVES} primitives (lower the curve's resolution "
                          "or use fewer points)")
    out = []
    for i, spline in enumerate(obj.data.splines):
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


def _curve_radius(obj, scale):
    ss = obj.softshadow
    bevel = float(obj.data.bevel_depth)
    return bevel * scale * ss.radius_scale, (
        f"point radius x bevel depth {bevel:g} x scale {scale:g} x radius scale "
        f"{ss.radius_scale:g}")


def _segments(obj, ev):
    scale = world_scale(obj, ev.matrix_world)
    factor, how = _curve_radius(obj, scale)
    out = []
    for i, line in enumerate(curve_polylines(obj, ev.matrix_world)):
        for j, ((p, rp), (q, rq)) in enumerate(zip(line[:-1], line[1:], strict=True)):
            field = f"spline {i} point {j} radius ({how})"
            radius_p = _check_radius(rp * factor, obj, field)
            field = f"spline {i} point {j + 1} radius ({how})"
            radius_q = _check_radius(rq * factor, obj, field)
            out.append({"type": "segment",
                        "p": _finite_vec(p, obj, "location"),
                        "q": _finite_vec(q, obj, "location"),
                        "radius_p": radius_p, "radius_q": radius_q})
    if not out:
        raise ExportError(f"Curve '{obj.name}': has no splines; a segment needs a spline of at "
                          "least two points")
    return out


def _curve_triangles(obj, ev):
    scale = world_scale(obj, ev.matrix_world)
    factor, how = _curve_radius(obj, scale)
    m = ev.matrix_world
    out = []
    for i, spline in enumerate(obj.data.splines):
        if spline.type == "BEZIER":
            pts = [(p.co, p.radius) for p in spline.bezier_points]
        else:
            pts = [(Vector(p.co[:3]), p.radius) for p in spline.points]
        if len(pts) != 3:
            raise ExportError(f"Curve '{obj.name}': spline {i} has {len(pts)} point(s); "
                              "a triangle needs a spline of exactly three")
        out.append({"type": "triangle",
                    "vertices": [_finite_vec(m @ p, obj, "location") for p, _ in pts],
                    "radii": [_check_radius(r * factor, obj,
                                            f"spline {i} point {k} radius ({how})")
                              for k, (_, r) in enumerate(pts)]})
    if not out:
        raise ExportError(f"Curve '{obj.name}': has no splines")
    return out


def _mesh_triangles(obj, ev):
    world_scale(obj, ev.matrix_world)
    ss = obj.softshadow
    r = _check_radius(ss.mesh_radius * ss.radius_scale, obj,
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
        m = ev.matrix_world
        verts = [m @ v.co for v in mesh.vertices]
        return [{"type": "triangle",
                 "vertices": [_finite_vec(verts[k], obj, "vertex") for k in t.vertices],
                 "radii": [r, r, r]} for t in tris]
    finally:
        ev.to_mesh_clear()


def _triangles(obj, ev):
    if obj.type == "CURVE":
        return _curve_triangles(obj, ev)
    if obj.type == "MESH":
        return _mesh_triangles(obj, ev)
    raise ExportError(f"Object '{obj.name}': kind TRIANGLES needs a curve or a mesh, "
                      f"and this is {_a(obj.type.lower())}")


# --------------------------------------------------------------------------- others


def _a(word):
    return ("an " if word[:1].lower() in "aeiou" else "a ") + word


def _sphere(obj, ev):
    if obj.type != "EMPTY" or obj.empty_display_type != "SPHERE":
        what = obj.type.lower() if obj.type != "EMPTY" else (
            f"empty of display type {obj.empty_display_type}")
        raise ExportError(f"Object '{obj.name}': kind SPHERE needs an empty of display type "
                          f"Sphere, and this is {_a(what)}")
    scale = world_scale(obj, ev.matrix_world)
    ss = obj.softshadow
    size = float(obj.empty_display_size)
    r = _check_radius(size * scale * ss.radius_scale, obj,
                      f"radius (display size {size:g} x scale {scale:g} x radius scale "
                      f"{ss.radius_scale:g})")
    return [{"type": "sphere",
             "center": _finite_vec(ev.matrix_world.translation, obj, "location"),
             "radius": r}]


def _metaball(obj, ev):
    scale = world_scale(obj, ev.matrix_world)
    mb = obj.data
    ss = obj.softshadow
    m = ev.matrix_world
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
        r = _check_radius(r * f, obj, f"element {i} radius (radius {el.radius:g}, stiffness "
                          f"{el.stiffness:g}, threshold {mb.threshold:g}, scale {scale:g}, "
                          f"radius scale {ss.radius_scale:g})")
        fr = max(fr * f, r)
        centre = Vector(el.co)
        if el.type == "BALL":
            out.append({"type": "sphere", "center": _finite_vec(m @ centre, obj, "location"),
                        "radius": r, "falloff_radius": fr})
        else:
            axis = el.rotation @ Vector((float(el.size_x), 0.0, 0.0))
            out.append({"type": "segment",
                        "p": _finite_vec(m @ (centre - axis), obj, "location"),
                        "q": _finite_vec(m @ (centre + axis), obj, "location"),
                        "radius_p": r, "radius_q": r, "falloff_radius": [fr, fr]})
    if not out:
        raise ExportError(f"Metaball '{obj.name}': has no visible elements")
    for e in out:
        e["group"] = obj.name
    return out


_PRIMITIVE_BUILDERS = {
    "SPHERE": _sphere,
    "SEGMENTS": _segments,
    "TRIANGLES": _triangles,
    "METABALL": _metaball,
}

def _radii_of(entry):
    """The radii of an entry, one per point (sphere 1, segment 2, triangle 3)."""
    t = entry["type"]
    if t == "sphere":
        return [entry["radius"]]
    if t == "segment":
        return [entry["radius_p"], entry["radius_q"]]
    return list(entry["radii"])


def primitive_entries(obj, depsgraph=None, kind=None):
    """The scene-format primitive entries of one object (kind != NONE), world coordinates.

    Each entry has its type's keys, ``"falloff_radius"`` (a number for a sphere, one per point
    otherwise), ``"group"`` (absent for the scene's
    union) and ``"object"``. ``kind`` overrides ``obj.softshadow.kind`` (to check an object
    before converting it). Raises ExportError naming the object and field for bad input.
    """
    ss = obj.softshadow
    kind = ss.kind if kind is None else kind
    build = _PRIMITIVE_BUILDERS.get(kind)
    if build is None:
        raise ExportError(f"Object '{obj.name}': kind {kind} is not a primitive")
    target = ss.shadow_of
    if target is not None and target.type != "MESH":
        raise ExportError(f"Object '{obj.name}': shadow_of '{target.name}' is "
                          f"{_a(target.type.lower())}, not a mesh")
    entries = build(obj, _evaluated(obj, depsgraph))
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
        e["object"] = obj.name
        e["name"] = obj.name
    return entries


# --------------------------------------------------------------------------- lights


def _direction(obj, m):
    d = m.to_3x3() @ Vector((0.0, 0.0, -1.0))
    if not all(math.isfinite(c) for c in d) or d.length <= 1e-12:
        raise ExportError(f"Light '{obj.name}': direction (-Z of its world matrix) is zero or "
                          "not finite (zero scale?)")
    return list(d.normalized())


def _light_point(obj, m):
    return {"type": "sphere", "position": _finite_vec(m.translation, obj, "location"),
            "radius": _light_radius(obj)}


def _light_radius(obj):
    """The light's shadow_soft_size; NaN/inf is refused naming the light (max() would hide it)."""
    r = float(obj.data.shadow_soft_size)
    if not math.isfinite(r):
        raise ExportError(f"Light '{obj.name}': radius (shadow_soft_size) is not finite: {r}")
    return max(0.0, r)


def _light_spot(obj, m):
    e = _light_point(obj, m)
    e.update(type="spot", direction=_direction(obj, m), spot_size=float(obj.data.spot_size))
    return e


def _light_sun(obj, m):
    return {"type": "sun", "direction": _direction(obj, m), "angle": float(obj.data.angle)}


def _light_area(obj, m):
    sx, sy, _ = (abs(float(s)) for s in m.to_scale())
    data = obj.data
    return {"type": "area", "position": _finite_vec(m.translation, obj, "location"),
            "direction": _direction(obj, m), "shape": data.shape,
            "size": float(data.size) * sx, "size_y": float(data.size_y) * sy}


_LIGHT_BUILDERS = {
    "POINT": _light_point,
    "SPOT": _light_spot,
    "SUN": _light_sun,
    "AREA": _light_area,
}


def light_entry(obj, depsgraph=None):
    """The scene-format entry of one light object (any type in _LIGHT_BUILDERS)."""
    build = _LIGHT_BUILDERS.get(obj.data.type)
    if build is None:
        raise ExportError(f"Light '{obj.name}': light type {obj.data.type} is not supported "
                          f"(supported: {', '.join(_LIGHT_BUILDERS)})")
    cycles = getattr(obj.data, "cycles", None)
    if obj.data.type == "AREA" and getattr(cycles, "is_portal", False):
        raise ExportError(f"Light '{obj.name}': a light portal emits no light, so it cannot "
                          "cast soft shadows (turn off Portal or 'Casts Primitive Soft Shadows')")
    e = build(obj, _evaluated(obj, depsgraph).matrix_world)
    e.update(name=obj.name, object=obj.name, energy=float(obj.data.energy),
             strength=float(obj.data.softshadow.strength))
    return e


# --------------------------------------------------------------------------- scene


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
    """Run the engine's own validation (when the engine has it), naming the object."""
    try:
        from ..softshadow_addon import scene as engine_scene
    except ImportError:
        return
    parse = getattr(engine_scene, "parse_scene", None)
    if parse is None:
        return
    try:
        parse(desc)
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
