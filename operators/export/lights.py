"""Light objects as scene-format light entries (world coordinates; a direction is -Z of the
light's world matrix, normalised: the way its light travels; angles in radians).

Area lights (scene format 2) also carry ``tangent``, the light's world +X axis (normalised: the
axis along ``size``, so a rotation about the light's normal is kept), and ``spread`` (Cycles'
``light.spread``, radians; pi is a Lambertian emitter). The engine's reader refuses a spread
below pi unless it models it; the export passes that refusal on naming the light.

``light_warnings(obj)``: what a light does in Cycles that the engine does not model, as lines
naming the light (the bake lists them in bake.json's ``warnings``). A point or spot light with
a radius and Cycles' Soft Falloff on is not a true sphere light: measured with Cycles (48 x 48,
2 x 1024 samples, a ball of radius 0.6 under a light of radius 0.8 about 4 radii away), its
shadow densities differ from the same light's with Soft Falloff off by an RMSE of 0.0063 in the
penumbra beyond the truth's noise, up to 0.03 at a pixel; 0.0038 at 5 radii (docs/bake.md).
"""

import math

from mathutils import Vector

from .checks import ExportError, evaluated, finite_vec

#: a spread this close to pi is pi (Blender stores radians(180) as the float32 3.1415927)
SPREAD_TOLERANCE = 1e-6


def _axis(obj, m, local, what):
    d = m.to_3x3() @ Vector(local)
    if not all(math.isfinite(c) for c in d) or d.length <= 1e-12:
        raise ExportError(f"Light '{obj.name}': {what} is zero or not finite (zero scale?)")
    return list(d.normalized())


def _direction(obj, m):
    return _axis(obj, m, (0.0, 0.0, -1.0), "direction (-Z of its world matrix)")


def _tangent(m):
    """The world +X axis, normalised, or None when the matrix flattens it (a zero X scale: the
    light then has no size along it; the reader's default tangent stands in)."""
    t = m.to_3x3() @ Vector((1.0, 0.0, 0.0))
    if not all(math.isfinite(c) for c in t) or t.length <= 1e-12:
        return None
    return list(t.normalized())


def _spread(obj):
    spread = float(obj.data.spread)
    if not math.isfinite(spread):
        raise ExportError(f"Light '{obj.name}': spread is not finite: {spread}")
    return math.pi if abs(spread - math.pi) <= SPREAD_TOLERANCE else spread


def _light_point(obj, m):
    return {"type": "sphere", "position": finite_vec(m.translation, obj, "location"),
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
    e = {"type": "area", "position": finite_vec(m.translation, obj, "location"),
         "direction": _direction(obj, m), "shape": data.shape,
         "size": float(data.size) * sx, "size_y": float(data.size_y) * sy,
         "spread": _spread(obj)}
    tangent = _tangent(m)
    if tangent is not None:
        e["tangent"] = tangent
    return e


SOFT_FALLOFF_WARNING = (
    "Light '{name}': Soft Falloff is on, so Cycles does not render it as a true sphere light; "
    "its penumbrae differ from the baked ones by up to about 0.03 (turn Soft Falloff off in "
    "the light's settings for shadows that match Cycles)")


def light_warnings(obj) -> list[str]:
    """Lines naming what light ``obj`` does in Cycles that the engine does not model: Soft
    Falloff on a point or spot light with a radius (see the module docstring)."""
    data = obj.data
    if (data.type in ("POINT", "SPOT") and getattr(data, "use_soft_falloff", False)
            and float(data.shadow_soft_size) > 0.0):
        return [SOFT_FALLOFF_WARNING.format(name=obj.name)]
    return []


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
    e = build(obj, evaluated(obj, depsgraph).matrix_world)
    e.update(name=obj.name, object=obj.name, energy=float(obj.data.energy),
             strength=float(obj.data.softshadow.strength))
    return e
