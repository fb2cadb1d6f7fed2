"""The world's radiance as one number per direction, and its unoccluded irradiance.

Directions w are unit world vectors (z up), *towards* the sky (the way a receiver looks).
Radiance is linear; the world's density is a ratio, so only its shape matters. Colour becomes a
number by luminance (Rec. 709 weights ``LUMA``) of the per-channel radiance clamped at 0:

    L(w) = strength * sum_c LUMA_c * max(0, L_c(w)),
    L_c(w) = color_c (uniform) or sum_lm coefficients[lm][c] Y_lm(w) (SH).

Real SH (``sh_basis``), the usual graphics order and constants: Y00 = 0.282095; Y1-1 = 0.488603 y,
Y10 = 0.488603 z, Y11 = 0.488603 x; Y2-2 = 1.092548 xy, Y2-1 = 1.092548 yz,
Y20 = 0.315392 (3 z^2 - 1), Y21 = 1.092548 xz, Y22 = 0.546274 (x^2 - y^2).

A projected environment can go negative (ringing): **the clamp at 0 is applied** (a negative
radiance is no light, not a light that un-shadows). ``clamps`` says whether it bites.

Unoccluded irradiance of a receiver with unit normal n, E0(n) = integral over n's hemisphere of
L(w) n.w dw: pi L for a uniform world; for an SH world that never clamps, the closed form of
Ramamoorthi & Hanrahan, sum_lm A_l c_lm Y_lm(n) with A = (pi, 2 pi / 3, pi / 4); where it
clamps, a quadrature over ``SPHERE_POINTS`` Fibonacci directions (per distinct normal).
"""

from __future__ import annotations

import numpy as np

LUMA = np.array([0.2126, 0.7152, 0.0722])
#: directions of the sphere used to find the radiance's extremes and the clamped irradiance
SPHERE_POINTS = 8192
_BAND_GAIN = np.array([np.pi] + [2.0 * np.pi / 3.0] * 3 + [np.pi / 4.0] * 5)


def fibonacci_sphere(count: int = SPHERE_POINTS) -> np.ndarray:
    """(count, 3) unit directions spread evenly over the sphere (each 4 pi / count sr)."""
    i = np.arange(count) + 0.5
    z = 1.0 - 2.0 * i / count
    phi = np.pi * (3.0 - np.sqrt(5.0)) * i
    s = np.sqrt(np.maximum(1.0 - z * z, 0.0))
    return np.stack([s * np.cos(phi), s * np.sin(phi), z], axis=-1)


def sh_basis(order: int, w) -> np.ndarray:
    """(..., order**2) real SH of unit directions w (..., 3) (module docstring)."""
    x, y, z = w[..., 0], w[..., 1], w[..., 2]
    cols = [np.full(x.shape, 0.282095)]
    if order >= 2:
        cols += [0.488603 * y, 0.488603 * z, 0.488603 * x]
    if order >= 3:
        cols += [1.092548 * x * y, 1.092548 * y * z, 0.315392 * (3.0 * z * z - 1.0),
                 1.092548 * x * z, 0.546274 * (x * x - y * y)]
    return np.stack(cols, axis=-1)


def _coefficients(world) -> np.ndarray:
    return np.asarray(world.coefficients, dtype=np.float64).reshape(-1, 3)


def channels(world, w) -> np.ndarray:
    """(..., 3) per-channel radiance before the clamp and strength (uniform: the colour)."""
    w = np.asarray(w, dtype=np.float64)
    if world.type == "uniform":
        return np.broadcast_to(np.asarray(world.color, dtype=np.float64), w.shape)
    return sh_basis(world.order, w) @ _coefficients(world)


def radiance(world, w) -> np.ndarray:
    """L(w) (...) >= 0: the clamped luminance radiance times strength (module docstring)."""
    return float(world.strength) * (np.maximum(channels(world, w), 0.0) @ LUMA)


def clamps(world) -> bool:
    """True when some channel of an SH world goes below 0 somewhere (the clamp bites)."""
    if world.type == "uniform":
        return False
    return bool(np.min(channels(world, fibonacci_sphere())) < 0.0)


def is_dark(world) -> bool:
    """True when the world sheds no light: None, disabled, strength 0, or radiance 0 everywhere
    (black colour; an SH world that is <= 0 on every direction of the Fibonacci sphere)."""
    if world is None or not world.enabled or world.strength <= 0.0:
        return True
    if world.type == "uniform":
        return float(np.asarray(world.color) @ LUMA) <= 0.0
    return float(np.max(radiance(world, fibonacci_sphere()))) <= 0.0


def radiance_bound(world) -> float:
    """An upper bound of L(w) over every direction: the colour's luminance (uniform), else
    strength * sum_c LUMA_c sum_lm |c_lm,c| max|Y_lm| (each |Y_lm| <= its constant, 2x for Y20)."""
    if world.type == "uniform":
        return float(world.strength) * float(np.asarray(world.color) @ LUMA)
    peak = np.array([0.282095, 0.488603, 0.488603, 0.488603, 1.092548, 1.092548,
                     0.630784, 1.092548, 0.546274])[: world.order ** 2]
    return float(world.strength) * float((peak @ np.abs(_coefficients(world))) @ LUMA)


def irradiance(world, n) -> np.ndarray:
    """E0(n) (N,) >= 0 for unit normals n (N, 3) (module docstring)."""
    n = np.asarray(n, dtype=np.float64)
    if world.type == "uniform":
        return np.full(len(n), np.pi * radiance(world, np.array([0.0, 0.0, 1.0])))
    if not clamps(world):
        k = world.order ** 2
        per = (sh_basis(world.order, n) * _BAND_GAIN[:k]) @ _coefficients(world)
        return float(world.strength) * np.maximum(per @ LUMA, 0.0)
    dirs = fibonacci_sphere()
    lum = radiance(world, dirs) * (4.0 * np.pi / len(dirs))
    uniq, inverse = np.unique(n, axis=0, return_inverse=True)
    out = np.empty(len(uniq))
    for a in range(0, len(uniq), 256):
        out[a:a + 256] = np.maximum(uniq[a:a + 256] @ dirs.T, 0.0) @ lum
    return out[np.asarray(inverse).reshape(-1)]
