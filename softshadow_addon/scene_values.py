"""The scene reader's value readers and its one error type (used by scene.py).

``SceneError`` (a ValueError with ``.path``) is one line ``<json path>: <what is wrong>, got
<value>``. Each reader takes (value, JSON path) and returns the converted value or raises
SceneError: numbers (finite, within +-MAX_MAGNITUDE), signs, angles (radians), lists, 3-vectors,
directions (normalised), strings, choices, area-light shapes, objects.
"""

from __future__ import annotations

import json
import math

import numpy as np

from .types import MAX_MAGNITUDE

AREA_SHAPES = ("SQUARE", "RECTANGLE", "DISK", "ELLIPSE")

class SceneError(ValueError):
    """An invalid scene: ``path`` is the JSON path (or the file name), ``str()`` is one line."""

    def __init__(self, path: str, message: str):
        self.path = path or "scene"
        self.message = message
        super().__init__(f"{self.path}: {message}")


def _show(value) -> str:
    """A short JSON-like rendering of an offending value for messages."""
    try:
        text = json.dumps(value, allow_nan=True)
    except (TypeError, ValueError):
        text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _fail(path: str, what: str, value) -> SceneError:
    return SceneError(path, f"{what}, got {_show(value)}")


def _join(path: str, key) -> str:
    if isinstance(key, int):
        return f"{path}[{key}]"
    return f"{path}.{key}" if path else str(key)


# ---- value readers: (value, path) -> converted value, or raise SceneError ----------------------

def _number(value, path: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise _fail(path, "must be a number", value)
    try:
        out = float(value)
    except OverflowError:  # an integer beyond float64
        raise _fail(path, f"must be within +-{MAX_MAGNITUDE:g}", value) from None
    if not math.isfinite(out):
        raise _fail(path, "must be finite", value)
    if abs(out) > MAX_MAGNITUDE:
        raise _fail(path, f"must be within +-{MAX_MAGNITUDE:g}", value)
    return out


def _positive(value, path: str) -> float:
    if isinstance(value, float) and math.isnan(value):
        raise _fail(path, "must be > 0", value)
    out = _number(value, path)
    if out <= 0.0:
        raise _fail(path, "must be > 0", value)
    return out


def _non_negative(value, path: str) -> float:
    if isinstance(value, float) and math.isnan(value):
        raise _fail(path, "must be >= 0", value)
    out = _number(value, path)
    if out < 0.0:
        raise _fail(path, "must be >= 0", value)
    return out


def _angle(value, path: str) -> float:
    out = _non_negative(value, path)
    if out > math.pi:
        raise _fail(path, "must be <= pi (radians)", value)
    return out


def _cone_angle(value, path: str) -> float:
    out = _positive(value, path)
    if out > math.pi:
        raise _fail(path, "must be <= pi (radians)", value)
    return out


def _list(value, path: str, length: int | None = None) -> list:
    if not isinstance(value, list):
        raise _fail(path, "must be a list", value)
    if length is not None and len(value) != length:
        raise _fail(path, f"must have {length} items, has {len(value)}", value)
    return value


def _vec3(value, path: str) -> np.ndarray:
    items = _list(value, path, 3)
    return np.array([_number(v, _join(path, i)) for i, v in enumerate(items)], dtype=np.float64)


def _direction(value, path: str) -> np.ndarray:
    vec = _vec3(value, path)
    norm = float(np.sqrt(np.sum(vec * vec)))
    if not (norm > 0.0 and math.isfinite(norm)):
        raise _fail(path, "must be a non-zero vector", value)
    # a vector that is already unit (to rounding) is kept bit for bit, so files round-trip
    return vec if abs(norm - 1.0) <= 1e-15 else vec / norm


def _string(value, path: str) -> str:
    if not isinstance(value, str):
        raise _fail(path, "must be a string", value)
    return value


def _choice(choices):
    def read(value, path: str) -> str:
        if not isinstance(value, str) or value not in choices:
            raise _fail(path, f"must be one of {', '.join(choices)}", value)
        return value

    return read


def _shape(value, path: str) -> str:
    if isinstance(value, str) and value.upper() in AREA_SHAPES:
        return value.upper()
    raise _fail(path, f"must be one of {', '.join(AREA_SHAPES)}", value)


def _object(value, path: str) -> dict:
    if not isinstance(value, dict):
        raise _fail(path, "must be an object", value)
    return value


def _field(obj: dict, key: str, path: str, reader, default=...):
    """Read ``obj[key]`` with ``reader``; a missing key is an error unless a default is given."""
    if key not in obj:
        if default is ...:
            raise SceneError(_join(path, key), "missing")
        return default
    return reader(obj[key], _join(path, key))
