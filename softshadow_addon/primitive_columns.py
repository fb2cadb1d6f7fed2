"""Primitives of a scene description validated column-wise: the fast path of scene.parse_scene.

:func:`read_primitives` turns the decoded ``primitives`` list into :class:`types.Primitive`
objects with one pass of plain Python over the items (fetching fields) and numpy checks over
all their numbers at once. It accepts only what the item-by-item reader of scene.py accepts and
builds the same values (float64, world units; ``falloff_radii`` default to 2 x radii); for
anything it does not accept it returns None and the item reader finds and names the problem, so
the messages stay those of scene.py. The arrays of each primitive are views of one array per
primitive type.
"""

from __future__ import annotations

import itertools

import numpy as np

from .types import MAX_MAGNITUDE, Primitive

_NUMBER_TYPES = frozenset((int, float))


class _Unusual(Exception):
    """An item the fast path leaves to the item reader."""


def _vec(value) -> list:
    if type(value) is not list or len(value) != 3:
        raise _Unusual
    return value


def _sphere(obj: dict):
    return _vec(obj["center"]), [obj["radius"]]


def _segment(obj: dict):
    return _vec(obj["p"]) + _vec(obj["q"]), [obj["radius_p"], obj["radius_q"]]


def _triangle(obj: dict):
    verts = obj["vertices"]
    radii = obj["radii"]
    if type(verts) is not list or len(verts) != 3 or type(radii) is not list or len(radii) != 3:
        raise _Unusual
    return _vec(verts[0]) + _vec(verts[1]) + _vec(verts[2]), radii


# type -> (vertices k, reader of (flat coordinates (3k,), radii (k,)))
_GEOMETRY = {"sphere": (1, _sphere), "segment": (2, _segment), "triangle": (3, _triangle)}


def _falloff(obj: dict, k: int):
    """The given falloff radii as k numbers, or None for the default."""
    if "falloff_radius" not in obj:
        return None
    value = obj["falloff_radius"]
    if type(value) is list:
        if len(value) != k:
            raise _Unusual
        return value
    return [value] * k


def _columns(items: list, k: int):
    """float64 (n, 3k) coordinates, (n, k) radii and (n, k) falloff radii (default 2 x radii) of
    the rows of one primitive type; _Unusual if a number is not a finite, small enough int or
    float, a radius is not > 0 or a falloff radius is below its radius."""
    coords = [row[0] for row in items]
    radii = [row[1] for row in items]
    given = [row[2] for row in items if row[2] is not None]
    values = itertools.chain(itertools.chain.from_iterable(coords),
                             itertools.chain.from_iterable(radii),
                             itertools.chain.from_iterable(given))
    if not set(map(type, values)) <= _NUMBER_TYPES:  # bool, str, None, lists: not numbers
        raise _Unusual
    pts = np.array(coords, dtype=np.float64).reshape(len(items), 3 * k)
    rad = np.array(radii, dtype=np.float64).reshape(len(items), k)
    has = np.array([row[2] is not None for row in items], dtype=bool)
    fall = 2.0 * rad
    if given:
        fall[has] = np.array(given, dtype=np.float64).reshape(-1, k)
    with np.errstate(invalid="ignore"):
        ok = (np.all(np.abs(pts) <= MAX_MAGNITUDE) and np.all(np.abs(rad) <= MAX_MAGNITUDE)
              and np.all(rad > 0.0) and np.all(np.abs(fall[has]) <= MAX_MAGNITUDE)
              and np.all(fall[has] > 0.0) and np.all(fall[has] >= rad[has]))
    if not ok:
        raise _Unusual
    return pts.reshape(len(items), k, 3), rad, fall


def _common(obj, groups: dict):
    """(type, group, name) of one item, or _Unusual."""
    if type(obj) is not dict:
        raise _Unusual
    kind = obj["type"]
    if type(kind) is not str or kind not in _GEOMETRY:
        raise _Unusual
    group = obj.get("group")
    if ("group" in obj and type(group) is not str) or (group is not None and group not in groups):
        raise _Unusual
    name = obj.get("name", "")
    if type(name) is not str:
        raise _Unusual
    return kind, group, name


def read_primitives(items: list, groups: dict) -> tuple[Primitive, ...] | None:
    """The primitives of ``items`` (decoded JSON), or None when any item needs the item reader."""
    try:
        rows = {kind: [] for kind in _GEOMETRY}
        where = []  # (type, row in that type's columns, group, name) in file order
        for obj in items:
            kind, group, name = _common(obj, groups)
            k, geometry = _GEOMETRY[kind]
            coords, radii = geometry(obj)
            where.append((kind, len(rows[kind]), group, name))
            rows[kind].append((coords, radii, _falloff(obj, k)))
        columns = {kind: _columns(found, _GEOMETRY[kind][0])
                   for kind, found in rows.items() if found}
    except (_Unusual, KeyError, TypeError, ValueError, OverflowError):
        return None
    return tuple(Primitive(type=kind, points=columns[kind][0][i], radii=columns[kind][1][i],
                           falloff_radii=columns[kind][2][i], group=group, name=name)
                 for kind, i, group, name in where)
