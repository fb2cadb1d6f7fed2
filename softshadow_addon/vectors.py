"""Vector helpers, the one owner of dot, cross and length for the engine (numpy only, float64).

Conventions: vectors are the last axis of an array (``(..., 3)``); every function broadcasts over
the leading axes. ``dot``, ``cross`` and ``length`` are written out on the three components
(much faster than a reduction over an axis of 3, and the hot paths use them); ``length`` is the
plain square root of ``dot(v, v)``, safe for every coordinate the engine takes (at most
``types.MAX_MAGNITUDE`` = 1e12: squares stay far from overflow), while ``norm`` rescales first
and so holds for any finite input (1e200, 1e-200). "Safe" functions never divide by zero and
never emit numpy warnings: where a denominator is zero (or below a tolerance) they return the
stated fallback instead of inf/NaN.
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


def dot(a, b) -> np.ndarray:
    """Dot product over the last axis (broadcasting), written out on the three components."""
    a = np.asarray(a)
    b = np.asarray(b)
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def cross(a, b) -> np.ndarray:
    """Cross product over the last axis (broadcasting), written out (faster than np.cross)."""
    a = np.asarray(a)
    b = np.asarray(b)
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack(np.broadcast_arrays(a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0),
                    axis=-1)


def length(a) -> np.ndarray:
    """Euclidean length over the last axis, sqrt(dot(a, a)) (coordinates up to MAX_MAGNITUDE)."""
    return np.sqrt(dot(a, a))


def length_of(x, y, z) -> np.ndarray:
    """``length`` of the vectors given as their three component arrays (broadcasting)."""
    return np.sqrt(x * x + y * y + z * z)


def dot_of(a, b) -> np.ndarray:
    """``dot`` of vectors given as their three component arrays (or scalars), broadcasting."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross_of(a, b) -> tuple:
    """``cross`` of vectors given as component triples, as a component triple."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def cross_length_of(q, u) -> np.ndarray:
    """|q x u| for vectors given as component triples q, u (never by |q|^2 - (q.u)^2: that
    cancels where q and u are nearly parallel)."""
    return length_of(q[1] * u[2] - q[2] * u[1], q[2] * u[0] - q[0] * u[2],
                     q[0] * u[1] - q[1] * u[0])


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
