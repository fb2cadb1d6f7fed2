"""The scene's ``world`` block (the world as a light): read, validated and written back.

Read from scene files of version 2 on (a version-1 file's ``world`` is an ignored extra key).
The block carries its own ``version`` (WORLD_VERSIONS; writers write WORLD_VERSION):

    {"version": 1, "type": "uniform", "color": [r, g, b], "strength": 1.0, "enabled": true}
    {"version": 1, "type": "sh", "order": 3, "coefficients": [[r, g, b], ... 9 items],
     "strength": 1.0}

``color`` and ``strength`` >= 0 (linear radiance, Blender's Background colour and strength);
``coefficients``: order**2 (r, g, b) items of real SH (types.World for their order), any sign
(the radiance they give is clamped at 0 per channel, docs/world.md). Errors are SceneErrors
naming the JSON path, e.g. ``world.coefficients: must have 9 items, has 4, got [...]``.
"""

from __future__ import annotations

from .scene_values import (
    _choice,
    _fail,
    _field,
    _join,
    _list,
    _non_negative,
    _number,
    _object,
)
from .types import WORLD_TYPES, World

#: the versions of the world block this reader accepts, and the one writers write
WORLD_VERSIONS = (1,)
WORLD_VERSION = 1
#: SH orders (bands) the engine reads: 2 (l <= 1) and 3 (l <= 2)
SH_ORDERS = (2, 3)


def _bool(value, path: str) -> bool:
    if not isinstance(value, bool):
        raise _fail(path, "must be true or false", value)
    return value


def _rgb(value, path: str, reader) -> tuple:
    items = _list(value, path, 3)
    return tuple(reader(v, _join(path, i)) for i, v in enumerate(items))


def _version(value, path: str) -> int:
    if isinstance(value, bool) or value not in WORLD_VERSIONS:
        raise _fail(path, "must be 1 (the world block versions this engine reads)", value)
    return int(value)


def _order(value, path: str) -> int:
    if isinstance(value, bool) or value not in SH_ORDERS:
        raise _fail(path, "must be 2 or 3 (SH bands: 4 or 9 coefficients)", value)
    return int(value)


def read_world(obj, path: str = "world") -> World:
    """The :class:`types.World` of a decoded ``world`` block (SceneError naming the path)."""
    obj = _object(obj, path)
    version = _field(obj, "version", path, _version)
    kind = _field(obj, "type", path, _choice(WORLD_TYPES))
    strength = _field(obj, "strength", path, _non_negative, 1.0)
    enabled = _field(obj, "enabled", path, _bool, True)
    if kind == "uniform":
        color = _field(obj, "color", path, lambda v, p: _rgb(v, p, _non_negative))
        return World(type=kind, color=color, strength=strength, enabled=enabled,
                     version=version)
    order = _field(obj, "order", path, _order)
    cpath = _join(path, "coefficients")
    items = _list(_field(obj, "coefficients", path, lambda v, p: v), cpath, order * order)
    coefficients = tuple(_rgb(v, _join(cpath, i), _number) for i, v in enumerate(items))
    return World(type=kind, order=order, coefficients=coefficients, strength=strength,
                 enabled=enabled, version=version)


def world_dict(world: World) -> dict:
    """The JSON-ready block of ``world``; ``read_world(world_dict(w)) == w``."""
    out = {"version": WORLD_VERSION, "type": world.type}
    if world.type == "uniform":
        out["color"] = [float(v) for v in world.color]
    else:
        out["order"] = int(world.order)
        out["coefficients"] = [[float(v) for v in rgb] for rgb in world.coefficients]
    out["strength"] = float(world.strength)
    out["enabled"] = bool(world.enabled)
    return out
