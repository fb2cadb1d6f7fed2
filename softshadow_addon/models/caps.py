"""Exact occluded fraction of one spherical cap by another (docs/method.md, "physical").

From a receiver x the light is a cap of angular radius a about one direction, a ball occluder
a cap of angular radius b about another, c apart (radians, all in [0, pi]). The occluded
fraction of the light is F = Omega(a, b, c) / (2 pi (1 - cos a)), with Omega the area of the
intersection of the two caps (notes/method.md section 3, the float32-stable form):

- c >= a + b: 0;  c <= |a - b|: the smaller cap lies inside the larger one: 1 if b >= a, else
  the antumbra (1 - cos b) / (1 - cos a);
- otherwise, with s = (a + b + c) / 2, k = sqrt(sin(s-a) sin(s-b) sin(s-c) / sin s),
  alpha = 2 atan2(k, sin(s-b)), beta = 2 atan2(k, sin(s-a)),
  E = 4 atan(sqrt(tan(s/2) tan((s-a)/2) tan((s-b)/2) tan((s-c)/2))) (l'Huilier),
  Omega = 2 [alpha (1 - cos a) + beta (1 - cos b) - E].

The two branches are decided with a relative tolerance *before* the partial form is evaluated
(at tangency atan2(0, 0) would give a 2 pi error). Where a is tiny against b (a < 1e-6 b), the
partial form cancels; the light disk then sees the occluder's rim as a straight edge and the
straight-edge coverage F(u) = (acos u - u sqrt(1 - u^2)) / pi, u = (c - b) / a, is used (its
error is O(a / b) < 1e-6). a = 0 (a point light) is the hard step c < b.

0 = lit, 1 = umbra. Inputs broadcast; no warnings; the result is in [0, 1].
"""

from __future__ import annotations

import numpy as np

#: relative tolerance (of a + b) that decides the "disjoint" and "contained" branches
BRANCH_TOL = 1e-9
#: a / b below which the straight-edge limit replaces the partial form
SMALL_LIGHT = 1e-6


def edge_fraction(u) -> np.ndarray:
    """Straight-edge coverage of a unit disk: F(u) = (acos u - u sqrt(1 - u^2)) / pi.

    u is the signed distance (in disk radii) from the disk centre to the edge, positive when
    the centre is on the lit side: F(-1) = 1 (covered), F(0) = 0.5, F(1) = 0.
    """
    u = np.clip(np.asarray(u, dtype=np.float64), -1.0, 1.0)
    return np.clip((np.arccos(u) - u * np.sqrt(np.maximum(1.0 - u * u, 0.0))) / np.pi, 0.0, 1.0)


def one_minus_cos(k) -> np.ndarray:
    """1 - cos z without cancellation from k = sin z (0 <= z <= pi/2): k^2 / (1 + sqrt(1 - k^2))."""
    k = np.clip(np.asarray(k, dtype=np.float64), 0.0, 1.0)
    return k * k / (1.0 + np.sqrt(np.maximum(1.0 - k * k, 0.0)))


def cap_fraction(a, b, c, omc_a=None, omc_b=None) -> np.ndarray:
    """Occluded fraction of the light cap (radius a) by the occluder cap (radius b), axes c apart.

    a, b, c in radians (broadcast). ``omc_a``/``omc_b`` may pass 1 - cos a / 1 - cos b computed
    without cancellation by the caller (else 2 sin^2(z/2)). See the module docstring.
    """
    a, b, c = np.broadcast_arrays(*(np.asarray(v, dtype=np.float64) for v in (a, b, c)))
    shape = a.shape
    a, b, c = a.ravel(), b.ravel(), c.ravel()
    omc_a = 2.0 * np.sin(0.5 * a) ** 2 if omc_a is None else np.broadcast_to(omc_a, shape).ravel()
    omc_b = 2.0 * np.sin(0.5 * b) ** 2 if omc_b is None else np.broadcast_to(omc_b, shape).ravel()
    tol = BRANCH_TOL * (a + b)
    disjoint = c >= a + b - tol
    contained = c <= np.abs(a - b) + tol
    tiny = (a < SMALL_LIGHT * b) & ~disjoint
    partial = ~(disjoint | contained | tiny)
    out = np.zeros(a.shape)

    sel = np.nonzero(contained & ~tiny)[0]
    if len(sel):
        bs, oa = b[sel] >= a[sel], omc_a[sel]
        out[sel] = np.where(bs, 1.0, omc_b[sel] / np.where(oa > 0, oa, 1.0))

    sel = np.nonzero(tiny)[0]
    if len(sel):
        # straight-edge limit for a tiny light (a point light a = 0 is the step c < b)
        at = a[sel]
        u = (c[sel] - b[sel]) / np.where(at > 0, at, 1.0)
        out[sel] = np.where(at > 0, edge_fraction(u), (c[sel] < b[sel]).astype(np.float64))

    sel = np.nonzero(partial)[0]
    if len(sel):
        ap, bp, cp = a[sel], b[sel], c[sel]
        s = 0.5 * (ap + bp + cp)
        ssa = np.sin(s - ap)
        ssb = np.sin(s - bp)
        ssc = np.sin(s - cp)
        ss = np.sin(s)
        k = np.sqrt(np.maximum(ssa * ssb * ssc, 0.0) / np.maximum(ss, 1e-300))
        alpha = 2.0 * np.arctan2(k, ssb)
        beta = 2.0 * np.arctan2(k, ssa)
        prod = (np.tan(0.5 * s) * np.tan(0.5 * (s - ap)) * np.tan(0.5 * (s - bp))
                * np.tan(0.5 * (s - cp)))
        e = 4.0 * np.arctan(np.sqrt(np.maximum(prod, 0.0)))
        oa = omc_a[sel]
        omega = 2.0 * (alpha * oa + beta * omc_b[sel] - e)
        out[sel] = omega / (2.0 * np.pi * np.where(oa > 0, oa, 1.0))
    # NaN -> 0 (fmax drops it), +inf -> 1, -inf -> 0, clipped to [0, 1]: one pass each
    return np.minimum(np.fmax(out, 0.0, out=out), 1.0, out=out).reshape(shape)
