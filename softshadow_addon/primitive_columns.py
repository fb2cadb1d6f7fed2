"""Primitives of a scene description validated column-wise: the fast path of scene.parse_scene.

:func:`read_primitives` turns the decoded ``primitives`` list into :class:`types.Primitive`
objects: each field is fetched for all items at once (``map`` with ``operator`` getters, no
Python code per item), its types are checked as a set, and all numbers are checked with numpy.
It accepts only what the item-by-item reader of scene.py accepts and builds the same values
(float64, world units; ``falloff_radii`` default to 2 x radii); for anything else it returns
None and the item reader finds and names the problem, so the messages stay those of scene.py.
The arrays of each primitive are views of one array per primitive type.
"""

from __future__ import annotations

import itertools
from operator import itemgetter, methodcaller

import numpy as np

from .types import MAX_MAGNITUDE, Primitive

_MISSING = object()  # "no default" for _column
_ABSENT = object()  # a key not given
_NUMBERS = frozenset((int, float))
_chain = itertools.chain.from_iterable


class _Unusual(Exception):
    """Items the fast path leaves to the item reader."""


def _column(items: list, key: str, default=_MISSING) -> list:
    """``item[key]`` of every item (KeyError if one lacks it and no default is given)."""
    getter = itemgetter(key) if default is _MISSING else methodcaller("get", key, default)
    return list(map(getter, items))


def _lists(values: list, length: int) -> list:
    """``values`` if each is a list of ``length`` items, else _Unusual."""
    if set(map(type, values)) - {list} or set(map(len, values)) - {length}:
        raise _Unusual
    return values


def _numbers(values, shape) -> np.ndarray:
    """float64 array of ``shape`` from a flat iterable of JSON numbers; _Unusual for a bool,
    a string, None, a list, or a number beyond +-MAX_MAGNITUDE (or not finite)."""
    values = list(values)
    if set(map(type, values)) - _NUMBERS:
        raise _Unusual
    out = np.array(values, dtype=np.float64).reshape(shape)
    with np.errstate(invalid="ignore"):
        if not np.all(np.abs(out) <= MAX_MAGNITUDE):
            raise _Unusual
    return out


def _sphere(items: list):
    return (_lists(_column(items, "center"), 3),), (_column(items, "radius"),)


def _segment(items: list):
    return ((_lists(_column(items, "p"), 3), _lists(_column(items, "q"), 3)),
            (_column(items, "radius_p"), _column(items, "radius_q")))


def _triangle(items: list):
    verts = _lists(_column(items, "vertices"), 3)
    return (_lists(list(_chain(verts)), 3),), (list(_chain(_lists(_column(items, "radii"), 3))),)


# type -> (vertices k, reader of (coordinate columns, radius columns)): the columns are flat
# lists of an item's vertices (lists of 3) and radii, in the order of the item's fields
_GEOMETRY = {"sphere": (1, _sphere), "segment": (2, _segment), "triangle": (3, _triangle)}


def _interleave(columns) -> list:
    """The values of several per-item columns, item by item: [a0, b0, a1, b1, ...]."""
    return list(_chain(zip(*columns, strict=True))) if len(columns) > 1 else list(columns[0])


def _falloff(items: list, radii: np.ndarray, k: int) -> np.ndarray:
    """(n, k) falloff radii: the given number or k numbers, else 2 x radii; _Unusual unless
    each given one is > 0 and >= its radius."""
    given = _column(items, "falloff_radius", _ABSENT)
    out = 2.0 * radii
    has = np.array([v is not _ABSENT for v in given], dtype=bool)
    if not has.any():
        return out
    values = [v if type(v) is list else [v] * k for v in given if v is not _ABSENT]
    got = _numbers(_chain(_lists(values, k)), (-1, k))  # a number is the same for each vertex
    if not (np.all(got > 0.0) and np.all(got >= radii[has])):
        raise _Unusual
    out[has] = got
    return out


def _one_type(items: list, kind: str):
    """(n, k, 3) points, (n, k) radii and (n, k) falloff radii of the items of one type."""
    k, geometry = _GEOMETRY[kind]
    coords, radii = geometry(items)
    n = len(items)
    points = _numbers(_chain(_interleave(coords)), (n, k, 3))
    radii = _numbers(_interleave(radii), (n, k))
    if not np.all(radii > 0.0):
        raise _Unusual
    return points, radii, _falloff(items, radii, k)


def _common(items: list, groups: dict):
    """(types, groups, names) columns; _Unusual unless every item is an object with a known
    type, no group or a known one, no name or a string."""
    if set(map(type, items)) - {dict}:
        raise _Unusual
    kinds = _column(items, "type")
    if set(map(type, kinds)) - {str} or set(kinds) - set(_GEOMETRY):
        raise _Unusual
    given = _column(items, "group", _ABSENT)
    if None in given:  # "group": null, refused by the item reader
        raise _Unusual
    members = [None if g is _ABSENT else g for g in given]
    if set(map(type, members)) - {str, type(None)} or set(members) - {None} - set(groups):
        raise _Unusual  # not a string, or an unknown group
    names = _column(items, "name", "")
    if set(map(type, names)) - {str}:
        raise _Unusual
    return kinds, members, names


def read_primitives(items: list, groups: dict) -> tuple[Primitive, ...] | None:
    """The primitives of ``items`` (decoded JSON), or None when any item needs the item reader."""
    try:
        kinds, members, names = _common(items, groups)
        views, where = [], []
        for kind in _GEOMETRY:
            idx = [i for i, t in enumerate(kinds) if t == kind]
            if not idx:
                continue
            arrays = _one_type([items[i] for i in idx], kind)
            views.append(zip(*(list(a) for a in arrays), strict=True))  # per-row views, in C
            where.append(idx)
    except (_Unusual, KeyError, TypeError, ValueError, OverflowError):
        return None
    rows = list(_chain(views))
    if len(where) > 1:  # back to file order
        order = np.argsort(np.concatenate(where), kind="stable")
        rows = [rows[j] for j in order]
    return tuple(map(Primitive, kinds, *zip(*rows, strict=True), members, names)) if rows else ()
