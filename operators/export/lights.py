"""Light objects as scene-format light entries (world coordinates; a direction is -Z of the
light's world matrix, normalised: the way its light travels; angles in radians).
"""

import math

from mathutils import Vector

from .checks import ExportError, evaluated, finite_vec


def _direction(obj, m):
    d = m.to_3x3() @ Vector((0.0, 0.0, -1.0))
    if not all(math.isfinite(c) for c in d) or d.length <= 1e-12:
        raise ExportError(f"Light '{obj.name}': direction (-Z of its world matrix) is zero or "
                          "not finite (zero scale?)")
    return list(d.normalized())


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
    return {"type": "area", "position": finite_vec(m.translation, obj, "location"),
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
    e = build(obj, evaluated(obj, depsgraph).matrix_world)
    e.update(name=obj.name, object=obj.name, energy=float(obj.data.energy),
             strength=float(obj.data.softshadow.strength))
    return e
