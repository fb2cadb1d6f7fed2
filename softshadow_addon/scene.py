"""Read, validate and write scene descriptions (format ``softshadow-scene``, version 2).

The reader accepts versions 1 and 2 (READ_VERSIONS); writers write VERSION (2). Version 2 adds
the optional area-light keys ``tangent`` and ``spread`` and the optional ``world`` block (the
world as a light, its own version: scene_world.py); a version-1 file reads as before.

The format is documented in docs/scene_format.md. Every error is a :class:`SceneError` whose
message is one line ``<json path>: <what is wrong>, got <value>``, e.g.
``primitives[3].radius: must be > 0, got -1``. Nothing else escapes :func:`parse_scene`.

Conventions: world units; a sun's ``direction`` is the way its light travels, a spot's or an
area light's ``direction`` the way it emits (all normalised here); angles in radians
(``angle`` = a sun's full angular diameter, ``spot_size`` = a spot's full cone angle).
Extra keys anywhere are allowed and ignored; a key given twice in one object is refused.

Limits (docs/scene_format.md): at most MAX_PRIMITIVES primitives and MAX_LIGHTS lights, refused
before any item is read. Primitives are validated column-wise (numpy) when every item is well
formed; the first problem is then found and named by the item-by-item reader, so the messages are
the same either way.
"""

from __future__ import annotations

import json
import math
import os
import stat
from pathlib import Path

import numpy as np

from .primitive_columns import read_primitives
from .scene_values import (  # noqa: F401  (SceneError and AREA_SHAPES are this module's API too)
    AREA_SHAPES,
    SceneError,
    _angle,
    _choice,
    _cone_angle,
    _direction,
    _fail,
    _field,
    _join,
    _list,
    _non_negative,
    _number,
    _object,
    _positive,
    _shape,
    _show,
    _string,
    _vec3,
)
from .scene_world import read_world, world_dict
from .types import (
    BLEND_MODES,
    COMBINES,
    LIGHT_TYPES,
    PRIMITIVE_TYPES,
    Group,
    Light,
    Primitive,
    Scene,
)
from .vectors import perpendicular_basis

FORMAT = "softshadow-scene"
VERSION = 2
#: the versions this reader accepts (1: no area-light tangent or spread; they take defaults)
READ_VERSIONS = (1, 2)
#: the budget of one scene: more is refused at once (the cost of evaluate grows with
#: primitives x lights x points; Blender's export stops at 20000 primitives)
MAX_PRIMITIVES = 100_000
MAX_LIGHTS = 1_000


# ---- lights -------------------------------------------------------------------------------------

# type -> ((key, reader, default or ... if required), ...)
_LIGHT_FIELDS = {
    "sphere": (("position", _vec3, ...), ("radius", _non_negative, 0.0)),
    "sun": (("direction", _direction, ...), ("angle", _angle, 0.0)),
    "spot": (("position", _vec3, ...), ("radius", _non_negative, 0.0),
             ("direction", _direction, ...), ("spot_size", _cone_angle, ...)),
    "area": (("position", _vec3, ...), ("direction", _direction, ...),
             ("shape", _shape, "SQUARE"), ("size", _non_negative, ...),
             ("size_y", _non_negative, None), ("tangent", _vec3, None),
             ("spread", _positive, math.pi)),
}
#: the smallest tangent, relative to its length, left after removing its part along direction
TANGENT_MIN = 1e-6
#: a spread within this of pi (radians) is pi: Blender stores 180 degrees as float32
SPREAD_TOL = 1e-6


def _tangent(values: dict, path: str, raw) -> np.ndarray:
    """An area light's tangent made unit and perpendicular to its direction (Gram-Schmidt);
    the default ``vectors.perpendicular_basis(direction)[0]`` where none is given."""
    d = values["direction"]
    t = values["tangent"]
    if t is None:
        return perpendicular_basis(d)[0]
    norm = float(np.sqrt(np.sum(t * t)))
    along = float(np.dot(t, d))
    if abs(norm - 1.0) <= 1e-15 and abs(along) <= 1e-15:
        return t          # already unit and perpendicular (to rounding): kept bit for bit
    perp = t - along * d
    left = float(np.sqrt(np.sum(perp * perp)))
    if not (norm > 0.0 and left > TANGENT_MIN * norm):
        raise _fail(_join(path, "tangent"), "must be a non-zero vector not parallel to "
                                            "direction", raw)
    return perp / left


def _spread(values: dict, path: str, name: str, raw) -> float:
    """pi (a Lambertian emitter), the only spread the engine models (within SPREAD_TOL, read
    as pi); more than pi is refused, and so is less, naming the light."""
    spread = values["spread"]
    if spread > math.pi + SPREAD_TOL:
        raise _fail(_join(path, "spread"), "must be <= pi (radians)", raw)
    if spread < math.pi - SPREAD_TOL:
        raise _fail(_join(path, "spread"), f"light {name!r}: a spread below pi (180 degrees) "
                                           "is not modelled by the engine; use pi", raw)
    return math.pi


#: keys a light reads only from files of version 2 on (version 1 ignores them, as extra keys)
_SINCE_V2 = ("tangent", "spread")


def _light(obj, path: str, index: int, version: int = VERSION) -> Light:
    obj = _object(obj, path)
    kind = _field(obj, "type", path, _choice(LIGHT_TYPES))
    name = _field(obj, "name", path, _string, f"Light.{index:03d}")
    values = {key: _field(obj if version >= 2 or key not in _SINCE_V2 else {}, key, path,
                          reader, default)
              for key, reader, default in _LIGHT_FIELDS[kind]}
    if kind == "area":
        if values["size_y"] is None:
            values["size_y"] = values["size"]
        values["tangent"] = _tangent(values, path, obj.get("tangent"))
        values["spread"] = _spread(values, path, name, obj.get("spread"))
    energy = _field(obj, "energy", path, _non_negative, 1.0)
    return Light(name=name, type=kind, energy=energy, **values)


# ---- primitives ---------------------------------------------------------------------------------

def _radii_list(value, path: str, count: int) -> np.ndarray:
    items = _list(value, path, count)
    return np.array([_positive(v, _join(path, i)) for i, v in enumerate(items)], dtype=np.float64)


def _sphere_geometry(obj: dict, path: str):
    return (_field(obj, "center", path, _vec3)[None, :],
            np.array([_field(obj, "radius", path, _positive)]))


def _segment_geometry(obj: dict, path: str):
    points = np.stack([_field(obj, "p", path, _vec3), _field(obj, "q", path, _vec3)])
    radii = np.array([_field(obj, "radius_p", path, _positive),
                      _field(obj, "radius_q", path, _positive)])
    return points, radii


def _triangle_geometry(obj: dict, path: str):
    vpath = _join(path, "vertices")
    verts = _list(_field(obj, "vertices", path, lambda v, p: v), vpath, 3)
    points = np.stack([_vec3(v, _join(vpath, i)) for i, v in enumerate(verts)])
    radii = _field(obj, "radii", path, lambda v, p: _radii_list(v, p, 3))
    return points, radii


_PRIMITIVE_GEOMETRY = {
    "sphere": _sphere_geometry,
    "segment": _segment_geometry,
    "triangle": _triangle_geometry,
}


def _falloff(obj: dict, path: str, radii: np.ndarray) -> np.ndarray:
    """``falloff_radius``: a number (every vertex) or one number per vertex; >= the radius."""
    if "falloff_radius" not in obj:
        return 2.0 * radii
    fpath = _join(path, "falloff_radius")
    value = obj["falloff_radius"]
    if isinstance(value, list):
        out = _radii_list(value, fpath, len(radii))
        paths = [_join(fpath, i) for i in range(len(radii))]
    else:
        out = np.full(len(radii), _positive(value, fpath))
        paths = [fpath] * len(radii)
    for got, radius, where in zip(out, radii, paths, strict=True):
        if got < radius:
            raise _fail(where, f"must be >= the radius {radius:g}", float(got))
    return out


def _primitive(obj, path: str, groups: dict) -> Primitive:
    obj = _object(obj, path)
    kind = _field(obj, "type", path, _choice(PRIMITIVE_TYPES))
    points, radii = _PRIMITIVE_GEOMETRY[kind](obj, path)
    group = _field(obj, "group", path, _string, None)
    if group is not None and group not in groups:
        known = ", ".join(sorted(groups)) or "none defined"
        raise _fail(_join(path, "group"), f"unknown group (groups: {known})", group)
    return Primitive(type=kind, points=points, radii=radii,
                     falloff_radii=_falloff(obj, path, radii), group=group,
                     name=_field(obj, "name", path, _string, ""))


# ---- the scene ----------------------------------------------------------------------------------

def _groups(value, path: str) -> dict[str, Group]:
    value = _object(value, path)
    out = {}
    for name, spec in value.items():
        gpath = _join(path, name)
        spec = _object(spec, gpath)
        blend = _field(spec, "blend", gpath, _choice(BLEND_MODES), "sum")
        out[name] = Group(name=name, blend=blend)
    return out


def parse_scene(obj) -> Scene:
    """Validate a decoded scene description (dicts and lists) and return a :class:`Scene`.

    Raises :class:`SceneError` (and only that) naming the JSON path and value of the first
    problem found.
    """
    obj = _object(obj, "")
    fmt = _field(obj, "format", "", lambda v, p: v)
    if fmt != FORMAT:
        raise _fail("format", f'must be "{FORMAT}"', fmt)
    version = _field(obj, "version", "", lambda v, p: v)
    if isinstance(version, bool) or version not in READ_VERSIONS:
        raise _fail("version", "must be 1 or 2 (the versions this engine reads)", version)
    groups = _field(obj, "groups", "", _groups, {})
    lights = _list(_field(obj, "lights", "", lambda v, p: v), "lights")
    prims = _list(_field(obj, "primitives", "", lambda v, p: v), "primitives")
    for key, items, limit in (("lights", lights, MAX_LIGHTS),
                              ("primitives", prims, MAX_PRIMITIVES)):
        if len(items) > limit:
            raise SceneError(key, f"has {len(items)} items, more than the limit of {limit} "
                                  "(docs/scene_format.md)")
    combine = _field(obj, "combine", "", _choice(COMBINES), "max")
    world = _field(obj if version >= 2 else {}, "world", "", read_world, None)
    lights = tuple(_light(item, f"lights[{i}]", i, int(version))
                   for i, item in enumerate(lights))
    primitives = read_primitives(prims, groups)
    if primitives is None:  # something is wrong (or unusual): the item reader names it
        primitives = tuple(_primitive(item, f"primitives[{i}]", groups)
                           for i, item in enumerate(prims))
    return Scene(
        lights=lights,
        primitives=primitives,
        groups=groups,
        combine=combine,
        version=VERSION,
        world=world,
    )


def _reject_constant(token: str):
    raise ValueError(f"{token} is not valid JSON")


class _DuplicateKey(Exception):
    """A JSON object gave ``key`` twice (raised by :func:`_unique_object`)."""

    def __init__(self, key: str):
        super().__init__(key)
        self.key = key


def _unique_object(pairs) -> dict:
    """``object_pairs_hook`` of the JSON reader: a dict, or _DuplicateKey for a repeated key."""
    obj = dict(pairs)
    if len(obj) != len(pairs):
        seen = set()
        for key, _value in pairs:
            if key in seen:
                raise _DuplicateKey(key)
            seen.add(key)
    return obj


_NOT_REGULAR = ((stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a device"), (stat.S_ISBLK, "a device"),
                (stat.S_ISSOCK, "a socket"))


def check_regular_file(name: str) -> None:
    """Refuse an input that is a FIFO, a device or a socket (reading it could block forever);
    SceneError ``name: cannot read: is a FIFO; ...``. A missing file or a folder is left to the
    reader's own message."""
    try:
        mode = os.stat(name).st_mode
    except (OSError, ValueError):
        return
    what = next((what for test, what in _NOT_REGULAR if test(mode)), None)
    if what is not None:
        raise SceneError(name, f"cannot read: is {what}; only regular files are read")


def load_scene(path) -> Scene:
    """Read and validate a scene file. Errors name the file (and line and column for bad JSON,
    the key for a key given twice in one object)."""
    name = str(path)
    check_regular_file(name)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise SceneError(name, f"cannot read: {getattr(exc, 'strerror', None) or exc}") from None
    try:
        obj = json.loads(text, parse_constant=_reject_constant, object_pairs_hook=_unique_object)
    except _DuplicateKey as exc:
        raise SceneError(name, f"invalid JSON: key {_show(exc.key)} appears twice in one "
                               "object") from None
    except json.JSONDecodeError as exc:
        raise SceneError(name, f"invalid JSON at line {exc.lineno} column {exc.colno}: "
                               f"{exc.msg}") from None
    except (ValueError, RecursionError) as exc:
        raise SceneError(name, f"invalid JSON: {exc}") from None
    return parse_scene(obj)


# ---- writing ------------------------------------------------------------------------------------

def _floats(arr) -> list:
    return [float(v) for v in np.asarray(arr, dtype=np.float64).ravel()]


def _light_dict(light: Light) -> dict:
    out = {"name": light.name, "type": light.type}
    for key, _reader, _default in _LIGHT_FIELDS[light.type]:
        value = getattr(light, key)
        if value is None:       # an area light made in code without a tangent: the default
            continue
        out[key] = _floats(value) if isinstance(value, np.ndarray) else value
    out["energy"] = float(light.energy)
    return out


def _primitive_dict(prim: Primitive) -> dict:
    pts, radii = prim.points, prim.radii
    table = {
        "sphere": lambda: {"center": _floats(pts[0]), "radius": float(radii[0])},
        "segment": lambda: {"p": _floats(pts[0]), "q": _floats(pts[1]),
                            "radius_p": float(radii[0]), "radius_q": float(radii[1])},
        "triangle": lambda: {"vertices": [_floats(v) for v in pts], "radii": _floats(radii)},
    }
    out = {"type": prim.type, **table[prim.type]()}
    out["falloff_radius"] = (float(prim.falloff_radii[0]) if prim.type == "sphere"
                             else _floats(prim.falloff_radii))
    if prim.group is not None:
        out["group"] = prim.group
    if prim.name:
        out["name"] = prim.name
    return out


def scene_to_dict(scene: Scene) -> dict:
    """The JSON-ready description of ``scene``; ``parse_scene(scene_to_dict(s))`` equals ``s``."""
    out = {
        "format": FORMAT,
        "version": VERSION,
        "combine": scene.combine,
        "lights": [_light_dict(light) for light in scene.lights],
        "primitives": [_primitive_dict(prim) for prim in scene.primitives],
        "groups": {name: {"blend": group.blend} for name, group in scene.groups.items()},
    }
    if scene.world is not None:          # no world: the file is what it was before
        out["world"] = world_dict(scene.world)
    return out
