"""Checks shared by the primitive and light export: finite vectors, positive radii, a
non-zero world scale, the evaluated object. Each raises :class:`ExportError` naming the object
and the field; world units.
"""

import math

#: The smallest values the export accepts; properties.py and the operators take them as their
#: minimums, so that every value the UI allows exports (one source for both).
MIN_RADIUS_SCALE = 1e-3   # Object.softshadow.radius_scale (a factor)
MIN_FALLOFF_SCALE = 1.0   # Object.softshadow.falloff_scale: the falloff radius is >= the radius
MIN_LENGTH = 1e-4         # world units: radii, mesh radius, bevel depth, sizes of new primitives


def at_least(value, minimum) -> bool:
    """``value >= minimum`` as Blender stores it: a float property holds 32 bits, so its own
    minimum reads back up to one part in 10^7 below (NaN: False)."""
    return float(value) >= minimum * (1.0 - 1e-6)


class ExportError(ValueError):
    """Bad input in the Blender scene; the message names the object and the field."""


def finite_vec(v, obj, field):
    """``v`` as a list of floats; ExportError naming ``obj`` and ``field`` if one is not finite."""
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


def check_radius(r, obj, field):
    """``r`` as a float > 0 (world units); ExportError naming ``obj`` and ``field`` otherwise."""
    r = float(r)
    if not math.isfinite(r) or r <= 0.0:
        raise ExportError(f"Object '{obj.name}': {field} must be > 0, got {r}")
    return r


def evaluated(obj, depsgraph):
    """``obj`` as evaluated in ``depsgraph`` (itself without one, or when not in it)."""
    if depsgraph is None:
        return obj
    try:
        return obj.evaluated_get(depsgraph)
    except (RuntimeError, ReferenceError):  # not in this depsgraph
        return obj


def a_word(word):
    """``word`` with its article, for messages: "an empty", "a curve"."""
    return ("an " if word[:1].lower() in "aeiou" else "a ") + word
