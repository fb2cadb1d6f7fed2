"""Cosine-weighted solid angles of intersections of spherical caps, exactly (docs/method.md).

A Lambertian receiver at x with unit normal n sees a region R of directions (unit vectors w)
with the weight n . w. For R inside its horizon, the cosine-weighted solid angle is
n . Phi(R), with Phi(R) = integral over R of w dw (the "vector irradiance"). By Stokes,

    Phi(R) = 1/2 * contour integral of w x dw along the boundary of R,

counter-clockwise seen from outside the sphere (R on the left). Every boundary here is made of
arcs of circles: a cap of axis c and angular radius a (any a in [0, pi]: the horizon and a
tangent plane are caps of radius pi/2) has the circle w(t) = cos a c + sin a (cos t u + sin t v),
(u, v, c) right-handed, traversed with growing t with the cap on its left, and

    integral of w x dw over [t0, t1] = sin^2 a (t1 - t0) c
        - cos a sin a ((sin t1 - sin t0) u - (cos t1 - cos t0) v),

so a whole circle gives 2 pi sin^2 a c and Phi(cap) = pi sin^2 a c. The boundary of an
intersection of caps is, for each circle, the arcs of it inside all the other caps: the circle
is cut at its crossings with the others (closed form: cos(t - phi) = (cos a_j - cos a_k d) /
(sin a_k rho), d and rho the cosine and sine between the axes, phi the azimuth of c_j), the
pieces sorted, and each piece kept when its midpoint lies in every other cap. Coincident
circles (the same cap twice) count once; opposite ones (a cap and its complement) cancel, as
they must. Everything is written with 1 - cos (``omc``) and sines so that small caps keep their
digits: cos a_j - cos a_k d = (1 - d) - omc_j + omc_k d, 1 - d from |c_j - c_k|^2 / 2.

The functions work on N receivers at once with K caps each (K small: the light, the horizon,
the occluder, a tangent plane): arrays (N, K, 3) of unit axes and (N, K) of sines and 1 - cos.
"""

from __future__ import annotations

import numpy as np

from ..vectors import dot

#: a midpoint this far outside a cap (in cosine) still counts as inside (tangent circles)
INSIDE_TOL = 1e-12
#: two circles closer than this (axes and 1 - cos) are one circle
SAME_TOL = 1e-12


def _frame(c):
    """(u, v) (N, 3) with (u, v, c) right-handed orthonormal, for unit c (N, 3)."""
    helper = np.where((np.abs(c[:, 0]) < 0.9)[:, None], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    u = np.cross(helper, c)
    u = u / np.sqrt(dot(u, u))[:, None]
    return u, np.cross(c, u)


def cap(axis, sin_a, omc_a):
    """One cap per receiver as (axis (N, 3) unit, sin a (N,), 1 - cos a (N,)) broadcast."""
    axis = np.asarray(axis, dtype=np.float64)
    n = len(axis)
    return axis, np.broadcast_to(np.asarray(sin_a, dtype=np.float64), (n,)), \
        np.broadcast_to(np.asarray(omc_a, dtype=np.float64), (n,))


def weighted_area(n, caps) -> np.ndarray:
    """n . Phi(intersection of ``caps``) (N,): the cosine-weighted solid angle of the region
    common to every cap, for unit normals n (N, 3). ``caps``: a list of (axis (N, 3), sin a
    (N,), 1 - cos a (N,)) (``cap``). Not clipped: it is >= 0 only where the region lies above
    n's horizon (callers put the horizon among the caps when it cuts the region)."""
    k_count = len(caps)
    axes = [c[0] for c in caps]
    sins = [c[1] for c in caps]
    omcs = [c[2] for c in caps]
    coss = [1.0 - o for o in omcs]
    total = np.zeros(len(n))
    for k in range(k_count):
        ck, sk, ok, cosk = axes[k], sins[k], omcs[k], coss[k]
        u, v = _frame(ck)
        live = sk > 0.0
        breaks = []
        for j in range(k_count):
            if j == k:
                continue
            cj = axes[j]
            p, q = dot(cj, u), dot(cj, v)
            rho = np.hypot(p, q)
            diff = cj - ck
            one_minus_d = 0.5 * dot(diff, diff)
            d = 1.0 - one_minus_d
            same = (one_minus_d <= SAME_TOL) & (np.abs(omcs[j] - ok) <= SAME_TOL)
            if j < k:
                live &= ~same                       # the same cap twice: counted once
            num = one_minus_d - omcs[j] + ok * d    # cos a_j - cos a_k d
            den = sk * rho
            with np.errstate(divide="ignore", invalid="ignore"):
                ratio = num / den
            cross = (den > 0) & (np.abs(ratio) < 1.0)
            phi = np.arctan2(q, p)
            half = np.arccos(np.clip(ratio, -1.0, 1.0))
            breaks.append(np.where(cross, phi - half, np.nan))
            breaks.append(np.where(cross, phi + half, np.nan))
        if not breaks:
            breaks = [np.full(len(n), np.nan)]
        ts = np.sort(np.mod(np.stack(breaks, axis=1), 2.0 * np.pi), axis=1)  # NaN last
        valid = np.isfinite(ts)
        m = valid.sum(axis=1)
        start = np.where(m > 0, ts[:, 0], 0.0)
        cols = ts.shape[1]
        ext = np.empty((len(n), cols + 1))
        idx = np.arange(cols)[None, :]
        ext[:, :cols] = np.where(idx < m[:, None], np.where(valid, ts, 0.0),
                                 (start + 2.0 * np.pi)[:, None])
        ext[:, 0] = start                           # no crossing: the whole circle from 0
        ext[:, cols] = start + 2.0 * np.pi
        t0, t1 = ext[:, :-1], ext[:, 1:]
        mid = 0.5 * (t0 + t1)
        half_span = 0.5 * (t1 - t0)
        cm, sm = np.cos(mid), np.sin(mid)
        # the midpoints w = cos a c + sin a (cos t u + sin t v), tested against every other cap
        keep = (half_span > 0) & live[:, None]
        for j in range(k_count):
            if j == k:
                continue
            cj = axes[j]
            along = (cosk * dot(cj, ck))[:, None] + sk[:, None] * (
                cm * dot(cj, u)[:, None] + sm * dot(cj, v)[:, None])
            keep &= along >= coss[j][:, None] - INSIDE_TOL
        nc, nu, nv = dot(n, ck), dot(n, u), dot(n, v)
        two_sin = 2.0 * np.sin(half_span)
        d_sin = cm * two_sin                        # sin t1 - sin t0
        d_cos = -sm * two_sin                       # cos t1 - cos t0
        arc = (sk * sk)[:, None] * (t1 - t0) * nc[:, None] - (cosk * sk)[:, None] * (
            d_sin * nu[:, None] - d_cos * nv[:, None])
        total += 0.5 * np.sum(np.where(keep, arc, 0.0), axis=1)
    return total


def horizon_cap(n):
    """The receiver's horizon as a cap: axis n, radius pi/2 (sin 1, 1 - cos 1)."""
    return cap(n, 1.0, 1.0)


def light_above(n, light_axis, sin_a) -> np.ndarray:
    """(N,) bool: the light's cap (axis, radius a) lies wholly above the horizon of n
    (angle(n, axis) + a <= pi/2, i.e. n . axis >= sin a)."""
    return dot(n, light_axis) >= sin_a


def cosine_fraction(n, light, occluders) -> np.ndarray:
    """Occluded cosine-weighted fraction (N,) in [0, 1]: n.Phi(L & H & O...) / n.Phi(L & H),
    L = ``light`` (a ``cap``), H the horizon of n, O... the ``occluders`` (caps), for unit
    normals n (N, 3). Where the light lies wholly above the horizon, H is left out (it changes
    nothing); where nothing of it is above (a zero denominator), 0."""
    axis, sin_a, omc_a = light
    above = light_above(n, axis, sin_a)
    out = np.zeros(len(n))
    for sel, with_h in ((np.flatnonzero(above), False), (np.flatnonzero(~above), True)):
        if sel.size == 0:
            continue
        ns = n[sel]
        lc = (axis[sel], sin_a[sel], omc_a[sel])
        occ = [(c[0][sel], c[1][sel], c[2][sel]) for c in occluders]
        base = [lc, horizon_cap(ns)] if with_h else [lc]
        if with_h:
            den = weighted_area(ns, base)
        else:
            den = np.pi * sin_a[sel] ** 2 * dot(ns, axis[sel])
        num = weighted_area(ns, base + occ)
        with np.errstate(divide="ignore", invalid="ignore"):
            f = np.where(den > 0, num / np.where(den > 0, den, 1.0), 0.0)
        out[sel] = f
    return np.clip(np.nan_to_num(out, nan=0.0), 0.0, 1.0)
