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

from ..vectors import cross, dot

#: a midpoint this far outside a cap (in cosine) still counts as inside (tangent circles)
INSIDE_TOL = 1e-12
#: two circles closer than this (axes and 1 - cos) are one circle
SAME_TOL = 1e-12


def _frame(c):
    """(u, v) (N, 3) with (u, v, c) right-handed orthonormal, for unit c (N, 3)."""
    helper = np.where((np.abs(c[:, 0]) < 0.9)[:, None], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    u = cross(helper, c)
    u = u / np.sqrt(dot(u, u))[:, None]
    return u, cross(c, u)


def cap(axis, sin_a, omc_a):
    """One cap per receiver as (axis (N, 3) unit, sin a (N,), 1 - cos a (N,)) broadcast."""
    axis = np.asarray(axis, dtype=np.float64)
    n = len(axis)
    return axis, np.broadcast_to(np.asarray(sin_a, dtype=np.float64), (n,)), \
        np.broadcast_to(np.asarray(omc_a, dtype=np.float64), (n,))


def _crossings(ck, sk, ok, u, v, cj, omc_j):
    """Where circle k (axis ck, sin sk, 1 - cos ok, frame u, v) meets the circle of cap j:
    (t-, t+) (N,) each, NaN where they do not cross, and whether they are one circle."""
    p, q = dot(cj, u), dot(cj, v)
    rho = np.hypot(p, q)
    diff = cj - ck
    one_minus_d = 0.5 * dot(diff, diff)
    d = 1.0 - one_minus_d
    same = (one_minus_d <= SAME_TOL) & (np.abs(omc_j - ok) <= SAME_TOL)
    num = one_minus_d - omc_j + ok * d              # cos a_j - cos a_k d
    den = sk * rho
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = num / den
    cross = (den > 0) & (np.abs(ratio) < 1.0)
    phi = np.arctan2(q, p)
    half = np.arccos(np.clip(ratio, -1.0, 1.0))
    return np.where(cross, phi - half, np.nan), np.where(cross, phi + half, np.nan), same


def _arcs(n, circle, others, live, span=None):
    """The contribution (N,) to n . Phi of the pieces of one circle inside every cap of
    ``others``. ``circle``: (axis, sin, 1 - cos, u, v); ``span``: None for the whole circle,
    else (N,) lengths: only t in [0, span] (a polygon's edge from its first vertex)."""
    ck, sk, ok, u, v = circle
    cosk = 1.0 - ok
    breaks = []
    for cj, _sj, omc_j in others:
        lo, hi, _same = _crossings(ck, sk, ok, u, v, cj, omc_j)
        breaks += [lo, hi]
    if not breaks:
        breaks = [np.full(len(n), np.nan)]
    ts = np.mod(np.stack(breaks, axis=1), 2.0 * np.pi)
    if span is not None:
        ts = np.where(ts < span[:, None], ts, np.nan)
    ts = np.sort(ts, axis=1)                                # NaN last
    valid = np.isfinite(ts)
    m = valid.sum(axis=1)
    if span is None:
        start = np.where(m > 0, ts[:, 0], 0.0)
        end = start + 2.0 * np.pi
    else:
        start, end = np.zeros(len(n)), span
    cols = ts.shape[1]
    idx = np.arange(cols)[None, :]
    body = np.where(idx < m[:, None], np.where(valid, ts, 0.0), end[:, None])
    if span is None:
        ext = np.concatenate([body, end[:, None]], axis=1)
        ext[:, 0] = start                            # no crossing: the whole circle from 0
    else:
        ext = np.concatenate([start[:, None], body, end[:, None]], axis=1)
    t0, t1 = ext[:, :-1], ext[:, 1:]
    mid = 0.5 * (t0 + t1)
    half_span = 0.5 * (t1 - t0)
    cm, sm = np.cos(mid), np.sin(mid)
    # the midpoints w = cos a c + sin a (cos t u + sin t v), tested against every other cap
    keep = (half_span > 0) & live[:, None]
    for cj, _sj, omc_j in others:
        along = (cosk * dot(cj, ck))[:, None] + sk[:, None] * (
            cm * dot(cj, u)[:, None] + sm * dot(cj, v)[:, None])
        keep &= along >= (1.0 - omc_j)[:, None] - INSIDE_TOL
    nc, nu, nv = dot(n, ck), dot(n, u), dot(n, v)
    two_sin = 2.0 * np.sin(half_span)
    d_sin = cm * two_sin                            # sin t1 - sin t0
    d_cos = -sm * two_sin                           # cos t1 - cos t0
    arc = (sk * sk)[:, None] * (t1 - t0) * nc[:, None] - (cosk * sk)[:, None] * (
        d_sin * nu[:, None] - d_cos * nv[:, None])
    return 0.5 * np.sum(np.where(keep, arc, 0.0), axis=1)


def polygon_edges(verts):
    """The great-circle caps (one per edge) whose intersection is the convex spherical polygon
    of unit vertex directions ``verts`` (N, M, 3), counter-clockwise about the polygon seen from
    outside the sphere: axis unit(v_i x v_i+1), radius pi/2. Also each edge's frame (u = v_i,
    v = axis x v_i) and length (the angle from v_i to v_i+1), as (caps, frames, lengths)."""
    nxt = np.roll(verts, -1, axis=1)
    cr = cross(verts, nxt)
    size = np.sqrt(dot(cr, cr))
    axes = cr / np.where(size > 0, size, 1.0)[..., None]
    lengths = np.arctan2(size, dot(verts, nxt))
    ones = np.ones(verts.shape[:2])
    caps = [(axes[:, i], ones[:, i], ones[:, i]) for i in range(verts.shape[1])]
    frames = [(verts[:, i], cross(axes[:, i], verts[:, i])) for i in range(verts.shape[1])]
    return caps, frames, lengths


def weighted_area(n, caps, polygon=None, edges=None) -> np.ndarray:
    """n . Phi(intersection of ``caps``) (N,): the cosine-weighted solid angle of the region
    common to every cap, for unit normals n (N, 3). ``caps``: a list of (axis (N, 3), sin a
    (N,), 1 - cos a (N,)) (``cap``). ``polygon``: optional (N, M, 3) unit vertex directions of
    a convex spherical polygon (counter-clockwise seen from outside) that the region is also cut
    to; its edges are arcs of great circles between its vertices (``polygon_edges``). Not
    clipped: it is >= 0 only where the region lies above n's horizon (callers put the horizon
    among the caps when it cuts the region). ``edges``: ``polygon_edges(polygon)`` when the
    caller has it."""
    if edges is None:
        edges = ([], [], None) if polygon is None else polygon_edges(polygon)
    edge_caps, frames, lengths = edges
    total = np.zeros(len(n))
    for k, (ck, sk, ok) in enumerate(caps):
        u, v = _frame(ck)
        live = sk > 0.0
        for j in range(k):                              # the same cap twice: counted once
            live &= ~_crossings(ck, sk, ok, u, v, caps[j][0], caps[j][2])[2]
        others = [c for j, c in enumerate(caps) if j != k] + edge_caps
        total += _arcs(n, (ck, sk, ok, u, v), others, live)
    for i, (ci, _si, _oi) in enumerate(edge_caps):
        total += 0.5 * dot(n, ci) * _edge_inside(frames[i], lengths[:, i], caps)
    return total


def _edge_inside(frame, length, caps) -> np.ndarray:
    """(N,) length of the polygon edge (great arc from u over ``length`` < pi, frame (u, v))
    inside every cap. On the edge's great circle a cap's inside is one arc about the direction
    towards its axis, of half-width h <= pi/2 where cos h = cos a_j / rho (rho: the axis' part
    in the circle's plane) or the whole circle or nothing; taken at its turn nearest the edge's
    middle, it meets [0, length] in one interval (h + length / 2 < pi), so the part inside every
    cap is [max of starts, min of ends]."""
    u, v = frame
    lo = np.zeros(len(length))
    hi = length.copy()
    for cj, _sj, omc_j in caps:
        lo, hi = _clip_span(dot(cj, u), dot(cj, v), 1.0 - omc_j, length, lo, hi)
    return np.maximum(hi - lo, 0.0)


def _clip_span(p, q, cos_j, length, lo, hi):
    """(lo, hi): the span [lo, hi] of a great arc's angle t in [0, length] cut to the part
    inside one cap, for the arc w(t) = cos t u + sin t v with p = c_j . u, q = c_j . v (the
    cap's axis c_j) and cos_j its cosine; lo >= hi where nothing is left."""
    rho = np.hypot(p, q)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(rho > 0, cos_j / np.where(rho > 0, rho, 1.0),
                         np.where(cos_j <= 0, -2.0, 2.0))
    half = np.arccos(np.clip(ratio, -1.0, 1.0))
    phi = np.arctan2(q, p)
    phi = phi - 2.0 * np.pi * np.round((phi - 0.5 * length) / (2.0 * np.pi))
    whole = ratio <= -1.0
    lo = np.where(whole, lo, np.maximum(lo, phi - half))
    hi = np.where(whole, hi, np.where(ratio >= 1.0, lo, np.minimum(hi, phi + half)))
    return lo, hi


def _arc_inside(n, ck, sk, ok, cj, omc_j):
    """(contribution (N,), crosses (N,) bool): twice the integral of n . (w x dw) / 2 over the
    arc of circle k inside cap j, in closed form where the two circles cross: the arc is
    centred on e, the unit direction towards c_j in circle k's plane, with half-width h,
    cos h = (cos a_j - cos a_k d) / (sin a_k rho), so its integral is
    2 h sin^2 a_k (n . c_k) - 2 cos a_k sin a_k sin h (n . e)."""
    diff = cj - ck
    one_minus_d = 0.5 * dot(diff, diff)
    d = 1.0 - one_minus_d
    perp = cj - d[:, None] * ck
    rho = np.sqrt(dot(perp, perp))
    num = one_minus_d - omc_j + ok * d
    den = sk * rho
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(den > 0, num / np.where(den > 0, den, 1.0), 2.0)
    crosses = np.abs(ratio) < 1.0
    h = np.arccos(np.clip(ratio, -1.0, 1.0))
    ne = dot(n, perp) / np.where(rho > 0, rho, 1.0)
    return 2.0 * h * sk * sk * dot(n, ck) - 2.0 * (1.0 - ok) * sk * np.sin(h) * ne, crosses


def two_caps(n, first, second) -> np.ndarray:
    """n . Phi(A & B) (N,) of two caps in closed form (``weighted_area`` of [A, B], faster):
    where the circles cross, the two arcs of ``_arc_inside``; where they do not, the smaller
    cap if its axis lies in the larger (nested), else 0 (disjoint).

    Written on (N,) columns: with d = c_a . c_b (from 1 - d = |c_a - c_b|^2 / 2, exact for close
    axes), rho = |c_b - d c_a| = |c_a - d c_b| = sqrt((1 - d)(1 + d)) and n . e_a =
    (n . c_b - d n . c_a) / rho, so each arc needs only n . c_a, n . c_b and d."""
    (ca, sa, oa), (cb, sb, ob) = first, second
    diff = ca - cb
    omd = 0.5 * dot(diff, diff)                 # 1 - d
    d = 1.0 - omd
    rho = np.sqrt(np.maximum(omd * (2.0 - omd), 0.0))
    na, nb = dot(n, ca), dot(n, cb)
    safe = np.where(rho > 0, rho, 1.0)

    def arc(s_k, o_k, o_j, n_k, n_j):           # _arc_inside of circle k inside cap j
        den = s_k * rho
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(den > 0, (omd - o_j + o_k * d) / np.where(den > 0, den, 1.0), 2.0)
        r = np.clip(ratio, -1.0, 1.0)
        h = np.arccos(r)
        ne = (n_j - d * n_k) / safe
        return (2.0 * h * s_k * s_k * n_k - 2.0 * (1.0 - o_k) * s_k
                * np.sqrt(np.maximum(1.0 - r * r, 0.0)) * ne), np.abs(ratio) < 1.0

    arc_a, crosses = arc(sa, oa, ob, na, nb)
    arc_b, _ = arc(sb, ob, oa, nb, na)
    out = 0.5 * (arc_a + arc_b)
    apart = np.flatnonzero(~crosses)
    if apart.size:
        a_small = oa[apart] <= ob[apart]
        ss = np.where(a_small, sa[apart], sb[apart])
        ol = np.where(a_small, ob[apart], oa[apart])
        nested = d[apart] >= 1.0 - ol
        out[apart] = np.where(nested, np.pi * ss * ss * np.where(a_small, na[apart], nb[apart]),
                              0.0)
    return out


def horizon_cap(n):
    """The receiver's horizon as a cap: axis n, radius pi/2 (sin 1, 1 - cos 1)."""
    return cap(n, 1.0, 1.0)


def light_above(n, light_axis, sin_a) -> np.ndarray:
    """(N,) bool: the light's cap (axis, radius a) lies wholly above the horizon of n
    (angle(n, axis) + a <= pi/2, i.e. n . axis >= sin a)."""
    return dot(n, light_axis) >= sin_a


def cosine_fraction(n, light, occluders, above=None) -> np.ndarray:
    """Occluded cosine-weighted fraction (N,) in [0, 1]: n.Phi(L & H & O...) / n.Phi(L & H),
    L = ``light`` (a ``cap``), H the horizon of n, O... the ``occluders`` (caps), for unit
    normals n (N, 3). Where the light lies wholly above the horizon, H is left out (it changes
    nothing); where nothing of it is above (a zero denominator), 0. ``above``: ``light_above``
    when the caller has it."""
    axis, sin_a, omc_a = light
    above = light_above(n, axis, sin_a) if above is None else above
    out = np.zeros(len(n))
    every = np.arange(len(n))
    groups = (((every, False),) if np.all(above) else
              ((np.flatnonzero(above), False), (np.flatnonzero(~above), True)))
    for sel, with_h in groups:
        if sel.size == 0:
            continue
        whole = sel is every
        ns = n if whole else n[sel]
        lc = light if whole else (axis[sel], sin_a[sel], omc_a[sel])
        occ = occluders if whole else [(c[0][sel], c[1][sel], c[2][sel]) for c in occluders]
        base = [lc, horizon_cap(ns)] if with_h else [lc]
        if with_h:
            den = weighted_area(ns, base)
        else:
            den = np.pi * lc[1] ** 2 * dot(ns, lc[0])
        if not with_h and len(occ) == 1:
            num = two_caps(ns, lc, occ[0])
        else:
            num = weighted_area(ns, base + occ)
        with np.errstate(divide="ignore", invalid="ignore"):
            f = np.where(den > 0, num / np.where(den > 0, den, 1.0), 0.0)
        out[sel] = f
    return np.clip(np.nan_to_num(out, nan=0.0), 0.0, 1.0)


def polygon_arrays(verts):
    """A convex spherical polygon's edges as arrays: (axes (N, M, 3), u (N, M, 3) = v_i,
    v (N, M, 3) = axis x v_i, lengths (N, M)) (as ``polygon_edges``, without the lists)."""
    nxt = np.roll(verts, -1, axis=1)
    cr = cross(verts, nxt)
    size = np.sqrt(dot(cr, cr))
    axes = cr / np.where(size > 0, size, 1.0)[..., None]
    return axes, verts, cross(axes, verts), np.arctan2(size, dot(verts, nxt))


def polygon_area(n, poly, caps) -> np.ndarray:
    """n . Phi(polygon & caps) (N,), as ``weighted_area(n, caps, polygon)`` but vectorised over
    the polygon's M edges (``poly``: ``polygon_arrays``), for few caps (the occluder, the
    horizon): the edges clipped in closed form (``_edge_inside``), each cap's circle cut at its
    crossings with the edges' great circles and the other caps', its pieces kept inside every
    edge's half-space and every other cap."""
    axes, eu, ev, lengths = poly
    lo = np.zeros(lengths.shape)
    hi = lengths.copy()
    for cj, _sj, omc_j in caps:                         # the edges, every cap at once
        c3 = cj[:, None, :]
        lo, hi = _clip_span(dot(eu, c3), dot(ev, c3), (1.0 - omc_j)[:, None], lengths, lo, hi)
    total = 0.5 * np.sum(dot(axes, n[:, None, :]) * np.maximum(hi - lo, 0.0), axis=1)
    for k, (ck, sk, ok) in enumerate(caps):             # each cap's circle, every edge at once
        u, v = _frame(ck)
        cosk = 1.0 - ok
        # crossings with the edges' great circles (cos a_j = 0):
        # cos(t - phi) = -cos a_k d / (sin a_k rho)
        d = dot(axes, ck[:, None, :])
        p, q = dot(axes, u[:, None, :]), dot(axes, v[:, None, :])
        rho = np.hypot(p, q)
        den = sk[:, None] * rho
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(den > 0, -cosk[:, None] * d / np.where(den > 0, den, 1.0), 2.0)
        cross_ = np.abs(ratio) < 1.0
        phi = np.arctan2(q, p)
        half = np.arccos(np.clip(ratio, -1.0, 1.0))
        breaks = [np.where(cross_, phi - half, np.nan), np.where(cross_, phi + half, np.nan)]
        others = [c for j, c in enumerate(caps) if j != k]
        for cj, _sj, omc_j in others:
            b0, b1, _same = _crossings(ck, sk, ok, u, v, cj, omc_j)
            breaks += [b0[:, None], b1[:, None]]
        ts = np.sort(np.mod(np.concatenate(breaks, axis=1), 2.0 * np.pi), axis=1)
        valid = np.isfinite(ts)
        m = valid.sum(axis=1)
        start = np.where(m > 0, ts[:, 0], 0.0)
        end = start + 2.0 * np.pi
        idx = np.arange(ts.shape[1])[None, :]
        ext = np.concatenate([np.where(idx < m[:, None], np.where(valid, ts, 0.0), end[:, None]),
                              end[:, None]], axis=1)
        ext[:, 0] = start
        t0, t1 = ext[:, :-1], ext[:, 1:]
        mid = 0.5 * (t0 + t1)
        half_span = 0.5 * (t1 - t0)
        cm, sm = np.cos(mid), np.sin(mid)
        # midpoints against every edge's half-space: axes . w >= 0
        along = (cosk[:, None, None] * d[:, None, :] + sk[:, None, None]
                 * (cm[:, :, None] * p[:, None, :] + sm[:, :, None] * q[:, None, :]))
        keep = (half_span > 0) & (sk > 0)[:, None] & np.all(along >= -INSIDE_TOL, axis=2)
        for cj, _sj, omc_j in others:
            a2 = (cosk * dot(cj, ck))[:, None] + sk[:, None] * (
                cm * dot(cj, u)[:, None] + sm * dot(cj, v)[:, None])
            keep &= a2 >= (1.0 - omc_j)[:, None] - INSIDE_TOL
        nc, nu, nv = dot(n, ck), dot(n, u), dot(n, v)
        two_sin = 2.0 * np.sin(half_span)
        arc = (sk * sk)[:, None] * (t1 - t0) * nc[:, None] - (cosk * sk)[:, None] * (
            cm * two_sin * nu[:, None] + sm * two_sin * nv[:, None])
        total += 0.5 * np.sum(np.where(keep, arc, 0.0), axis=1)
    return total
