"""The paper family's sphere kernel on coordinate columns (models/common.py's hot path).

``one_sphere_linear``: ``common.sphere_density`` of one sphere under a sphere light with the
linear profile (``paper``, ``exact_tangent``), the same arithmetic on (N,) columns and in
place; ``sphere_density_many``: the same for a sphere per point, so that the planner evaluates
a chunk's spheres in one call (``Model.density_many``). Units and conventions as common.py:
world units, 0 = lit, 1 = umbra.
"""

from __future__ import annotations

import numpy as np

from .. import vectors as vec
from . import common
from .common import Spec

#: points per slice of ``sphere_density_many`` (its temporaries: about 30 arrays of a slice)
SLICE = 65536

def _norm_of(e0, e1, e2) -> np.ndarray:
    """``vec.norm`` of the vectors given as their component columns, the same arithmetic
    (scaled by the largest |component|, summed in the same order), without (N, 3) temporaries."""
    scale = np.maximum(np.maximum(np.abs(e0), np.abs(e1)), np.abs(e2))
    safe = np.where(scale > 0, scale, 1.0)
    e0 = e0 / safe
    e1 = e1 / safe
    e2 = e2 / safe
    e0 *= e0
    e1 *= e1
    e2 *= e2
    e0 += e1
    e0 += e2
    np.sqrt(e0, out=e0)
    e0 *= scale
    return e0


def _linear_core(spec, x, c, w, d_one, ww, r, r2, rs):
    """(f, v) of ``sphere_density`` with ``linear_profile`` under a sphere light, before the
    light-at-the-centre check: x (N, 3), the sphere centres c and axes w = c - s as three
    columns or three floats each, |w| = d_one > 0 and ww = w.w (floats or (N,)), radii r, r2
    (N,); v the columns of x - c. The same arithmetic as the generic path, on coordinate
    columns and in place."""
    v0, v1, v2 = x[:, 0] - c[0], x[:, 1] - c[1], x[:, 2] - c[2]
    lam = (v0 * w[0] + v1 * w[1] + v2 * w[2]) / ww
    dist = _norm_of(v0 - lam * w[0], v1 - lam * w[1], v2 - lam * w[2])
    d1, d2 = spec.sphere_borders(lam, np.broadcast_to(d_one, lam.shape), r, r2, rs)
    # linear_profile's values: 1 - clip((d - d1) / (d2 - d1), 0, 1) where the ramp is wide,
    # the step where it is not (computed only there), 0 where lambda <= 0
    width = d2 - d1
    tol = np.abs(d1)
    tol += np.abs(d2)
    tol *= common.STEP_EPS
    wide = width > tol
    with np.errstate(divide="ignore", invalid="ignore"):
        f = np.subtract(dist, d1)
        f /= np.where(wide, width, 1.0)
    np.clip(f, 0.0, 1.0, out=f)
    np.subtract(1.0, f, out=f)
    narrow = np.flatnonzero(~wide)
    if narrow.size:
        f[narrow] = (dist[narrow] <= 0.5 * (d1[narrow] + d2[narrow])).astype(np.float64)
    f[~(lam > 0)] = 0.0
    return f, (v0, v1, v2)


def _top(v) -> float:
    """max |v_i| over the columns v (0 for none)."""
    return max(float(np.max(np.abs(c), initial=0.0)) for c in v)


def one_sphere_linear(spec, x, c, w1, d_one, ww, r, r2, rs) -> np.ndarray:
    """``sphere_density`` of one sphere (centre c (3,), axis w1 = c - s, |w1| = d_one > 0) under
    a sphere light with ``linear_profile``: the same values, on coordinate columns and in
    place (the paper's hot path; r, r2 (N,) broadcast views of one radius each)."""
    f, v = _linear_core(spec, x, c, w1, d_one, ww, r, r2, rs)
    # |v| <= sqrt(3) max |v_i|: where that bound already clears the test, |v| is not needed
    reach = float(np.max(r, initial=0.0)) + rs + 2.0 * _top(v)
    if d_one > vec.REL_EPS * reach:
        return f
    coincident = d_one <= vec.REL_EPS * (r + rs + _norm_of(*v))
    return np.where(coincident, (r > 0).astype(np.float64), f)


def sphere_density_many(spec: Spec, prims, which, light, x, falloff):
    """``density`` of sphere ``prims[which[k]]`` at x[k] (x (n, 3), ``falloff`` (P,) bool per
    primitive), for every k in one call, or None where this kernel does not apply (a sun, a
    non-sphere, another profile than ``linear_profile``, a light near a sphere's centre): the
    same values as one primitive at a time, so the planner may evaluate a chunk's spheres in
    one pass instead of one call each."""
    from .umbra import sphere_table

    if light.kind == "sun" or spec.profile is not common.linear_profile:
        return None
    sphere, centers, radii, outer = sphere_table(prims)
    which = np.asarray(which, dtype=np.int64)
    if not np.all(sphere[which]):
        return None
    x = vec.as_points(x)
    s = np.asarray(light.center, dtype=np.float64).reshape(3)
    rs = float(light.radius)
    w_all = [centers[:, i] - s[i] for i in range(3)]            # per primitive: c - s
    d_all = _norm_of(*(c.copy() for c in w_all))
    ww_all = w_all[0] * w_all[0] + w_all[1] * w_all[1] + w_all[2] * w_all[2]
    d_one = d_all[which]
    r = radii[which]
    r2 = np.where(np.asarray(falloff, dtype=bool)[which], outer[which], r)
    # the one-sphere path's light-at-the-centre check, bounded over all of them at once
    if not (np.all(ww_all[which] > 0) and np.all(d_one > 0)):
        return None
    c = [centers[:, i][which] for i in range(3)]
    w = [a[which] for a in w_all]
    ww = ww_all[which]
    f = np.empty(len(x))
    top = 0.0
    for lo in range(0, len(x), SLICE):       # the temporaries stay within a slice
        s = slice(lo, lo + SLICE)
        f[s], v = _linear_core(spec, x[s], [a[s] for a in c], [a[s] for a in w], d_one[s],
                               ww[s], r[s], r2[s], rs)
        top = max(top, _top(v))
    reach = float(np.max(r, initial=0.0)) + rs + 2.0 * top
    if not np.all(d_one > vec.REL_EPS * reach):
        return None
    return np.minimum(np.fmax(f, 0.0, out=f), 1.0, out=f)


def make_density_many(spec: Spec):
    """A ``Model.density_many`` for ``spec`` (``sphere_density_many``)."""

    def density_many(prims, which, light, x, falloff):
        return sphere_density_many(spec, prims, which, light, x, falloff)

    return density_many
