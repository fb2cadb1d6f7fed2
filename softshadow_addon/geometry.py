"""Small vectorised geometry helpers shared by the models (numpy only, float64, no warnings).

Conventions: vectors are the last axis of an array (``(..., 3)``); every function broadcasts over
the leading axes. "Safe" functions never divide by zero and never emit numpy warnings: where a
denominator is zero (or below a tolerance) they return the stated fallback instead of inf/NaN.
All lengths are in the caller's world units; tolerances are *relative* so that scenes from 1e-6
to 1e4 units behave the same.
"""

from __future__ import annotations

import numpy as np

#: relative tolerance under which a length or denominator counts as zero
REL_EPS = 1e-12


def as_points(x) -> np.ndarray:
    """Return ``x`` as a C-contiguous (N, 3) float64 array (float32 input is promoted)."""
    arr = np.asarray(x, dtype=np.float64)
    return np.ascontiguousarray(arr.reshape(-1, 3))


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Dot product over the last axis (broadcasting)."""
    return np.sum(np.asarray(a) * np.asarray(b), axis=-1)


def norm(a: np.ndarray) -> np.ndarray:
    """Euclidean length over the last axis, without overflow for huge or tiny components."""
    a = np.asarray(a, dtype=np.float64)
    scale = np.max(np.abs(a), axis=-1)
    safe = np.where(scale > 0, scale, 1.0)
    return scale * np.sqrt(np.sum((a / safe[..., None]) ** 2, axis=-1))


def safe_divide(num, den, fallback=0.0, tol=0.0) -> np.ndarray:
    """``num / den`` where ``|den| > tol``, else ``fallback`` (no warnings, broadcasting)."""
    num = np.asarray(num, dtype=np.float64)
    den = np.asarray(den, dtype=np.float64)
    ok = np.abs(den) > tol
    out = np.divide(num, np.where(ok, den, 1.0))
    return np.where(ok, out, fallback)


def safe_normalize(a: np.ndarray, fallback=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Unit vectors along the last axis; zero-length vectors give ``fallback``."""
    a = np.asarray(a, dtype=np.float64)
    n = norm(a)
    ok = n > 0
    out = a / np.where(ok, n, 1.0)[..., None]
    return np.where(ok[..., None], out, np.asarray(fallback, dtype=np.float64))


def perpendicular_basis(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors (u, v) with (u, v, n) right-handed and orthonormal, for a unit (3,) n.

    Deterministic: u is the cross product of n with the world axis least aligned with n.
    """
    n = safe_normalize(np.asarray(n, dtype=np.float64).reshape(3), fallback=(0.0, 0.0, 1.0))
    axis = np.zeros(3)
    axis[int(np.argmin(np.abs(n)))] = 1.0
    u = safe_normalize(np.cross(axis, n))
    v = np.cross(n, u)
    return u, v


def project_on_line(v: np.ndarray, w: np.ndarray, tol: float = REL_EPS):
    """Split v into ``t * w + perpendicular``; returns (t, distance to the line).

    ``v`` (..., 3) is a position relative to a point of the line, ``w`` (..., 3) its direction
    (not necessarily unit). t = v.w / |w|^2 (0 where |w| is zero); distance = |v - t w| >= 0.
    """
    ww = dot(w, w)
    t = safe_divide(dot(v, w), ww, 0.0, tol=0.0)
    dist = norm(v - t[..., None] * np.asarray(w))
    return t, dist


def closest_on_segment(v: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Parameter in [0, 1] of the point of the segment 0..j closest to v (v relative to p)."""
    return np.clip(safe_divide(dot(v, j), dot(j, j), 0.0), 0.0, 1.0)


def largest_component(a: np.ndarray) -> np.ndarray:
    """Index (..., ) of the component of a (..., 3) with the largest absolute value."""
    return np.argmax(np.abs(a), axis=-1)


def take_component(a: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """a[..., idx] per row (a (N, 3), idx (N,))."""
    return np.take_along_axis(a, idx[..., None], axis=-1)[..., 0]
