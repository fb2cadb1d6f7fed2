"""The area light's hot path on coordinate columns: its polygon seen from x and one cap's clip.

The same quantities as ``area.polygon`` + ``irradiance.polygon_arrays`` and
``irradiance.polygon_area`` (docs/method.md, "Area lights"), laid out as one (M, N) array per
coordinate (M corners or edges, N receivers; a receiver's own vectors as three (N,) arrays
that broadcast against them), so that every product and every sum over the edges runs on
contiguous rows: the (N, M, 3) arrays' strided components and their sums over the middle axis
took most of the time. Directions are unit vectors, angles radians.

``cap_area`` clips the polygon by one cap without sorting the pieces of its circle. Where the
circle crosses an edge's great circle, the two crossings w(s) = cos s u_i + sin s v_i at
s = phi -+ h (u_i the edge's first corner, v_i = axis_i x u_i; ``irradiance._clip_span``) are
where the edge enters and leaves the cap, that is where the circle leaves and enters the
polygon; those with s on the edge ([0, length]) bound the circle's pieces inside it. With t
each crossing's angle about the cap's axis c (in [0, 2 pi), from any direction across c), the
pieces' total angle is D = sum t_leave - sum t_enter, plus 2 pi when D < 0 (a piece runs over
t = 0), and as w x c = sin a (sin t u - cos t v) their integral is

    n . integral of w x dw = sin^2 a (n . c) D - cos a (c x n) . (sum w_leave - sum w_enter);

with no crossing the circle is wholly inside the polygon (2 pi) or outside it (0). Rows where
the crossings do not pair up (a circle through a corner, to rounding) or |D| < AMBIGUOUS_TURN
(inside or outside left open) are handed to ``irradiance.polygon_area``, which sorts.
"""

from __future__ import annotations

import numpy as np

from .irradiance import INSIDE_TOL, polygon_area

#: a turn |D| this close to 0 leaves open whether the circle is almost wholly inside or
#: almost wholly outside the polygon: such rows go to ``irradiance.polygon_area``
AMBIGUOUS_TURN = 1e-9


def columns(a) -> tuple:
    """(N, 3) -> three contiguous (N,) coordinate arrays."""
    a = np.asarray(a, dtype=np.float64)
    return tuple(np.ascontiguousarray(a[:, k]) for k in range(3))


def cdot(a, b):
    """The dot product of two vectors given as coordinate triples (any broadcast shapes)."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def ccross(a, b) -> tuple:
    """The cross product of two coordinate triples, as a triple."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def polygon(corners, x) -> tuple:
    """The convex spherical polygon of the world ``corners`` (M, 3) seen from x (a triple of
    (N,)): (verts, axes, ev, lengths), verts / axes / ev triples of (M, N) (the unit corner
    directions; each edge's great-circle axis unit(v_i x v_i+1); axis x v_i) and the edges'
    lengths (M, N) (the angle from v_i to v_i+1), as ``irradiance.polygon_arrays``."""
    ring = np.concatenate([corners, corners[:1]])   # v_i+1 as a view of the next row
    rel = tuple(ring[:, k:k + 1] - x[k][None, :] for k in range(3))
    r = np.sqrt(cdot(rel, rel))
    full = tuple(c / r for c in rel)
    verts, nxt = tuple(c[:-1] for c in full), tuple(c[1:] for c in full)
    cr = ccross(verts, nxt)
    size = np.sqrt(cdot(cr, cr))
    safe = np.where(size > 0, size, 1.0)
    axes = tuple(c / safe for c in cr)
    return verts, axes, ccross(axes, verts), np.arctan2(size, cdot(verts, nxt))


def take(poly, keep) -> tuple:
    """``polygon`` output restricted to the receivers ``keep`` (indices)."""
    verts, axes, ev, lengths = poly
    return (tuple(c[:, keep] for c in verts), tuple(c[:, keep] for c in axes),
            tuple(c[:, keep] for c in ev), lengths[:, keep])


def lambert(n, poly):
    """n . Phi(polygon) (N,): Lambert's formula, half the sum of (n . axis_i) length_i."""
    return 0.5 * np.sum(cdot(poly[1], n) * poly[3], axis=0)


def _frame(c) -> tuple:
    """A unit direction u across the unit axis c (triples of (N,)) and v = c x u (as
    ``irradiance._frame``)."""
    first = np.abs(c[0]) < 0.9          # helper x: u = x x c; else y: u = y x c
    zero = np.zeros_like(c[0])
    u = (np.where(first, zero, c[2]), np.where(first, -c[2], zero),
         np.where(first, c[1], -c[0]))
    size = np.sqrt(cdot(u, u))
    u = tuple(a / size for a in u)
    return u, ccross(c, u)


def cap_area(n, poly, axis, sin_a, omc_a, facing=None) -> np.ndarray:
    """n . Phi(polygon & cap) (N,) for the cap (unit ``axis`` triple, sin a, 1 - cos a (N,),
    a <= pi/2), for unit normals n (a triple): ``irradiance.polygon_area(n, poly, [cap])``
    without the sort (module docstring). ``poly``: ``polygon``; ``facing``: cdot(axes, n)
    when the caller has it."""
    verts, axes, ev, lengths = poly
    facing = cdot(axes, n) if facing is None else facing
    cosk = 1.0 - omc_a
    p, q = cdot(verts, axis), cdot(ev, axis)
    rho = np.sqrt(p * p + q * q)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / rho
    ratio = cosk * inv                      # >= 0: the circle meets the edge's where < 1
    clipped = np.minimum(ratio, 1.0)
    phi = np.arctan2(q, p)
    phi -= (2.0 * np.pi) * np.round((phi - 0.5 * lengths) * (0.5 / np.pi))
    half = np.arccos(clipped)
    s_in, s_out = phi - half, phi + half            # the edge enters, leaves the cap
    inside = np.minimum(lengths, s_out) - np.maximum(0.0, s_in)
    total = 0.5 * np.sum(facing * np.maximum(inside, 0.0), axis=0)
    # the crossings w = cos s v_i + sin s ev_i, from cos and sin of phi and h
    meets = ratio < 1.0
    cphi, sphi = p * inv, q * inv
    sh = np.sqrt(1.0 - clipped * clipped)
    cc, ss, sc, cs = cphi * clipped, sphi * sh, sphi * clipped, cphi * sh
    u, v = _frame(axis)
    g = ccross(axis, n)
    va, ea = (cdot(verts, u), cdot(verts, v), cdot(verts, g)), (cdot(ev, u), cdot(ev, v),
                                                                  cdot(ev, g))
    turn = np.zeros(len(cosk))
    wg = np.zeros(len(cosk))
    count = np.zeros(len(cosk))
    crossed = np.zeros(len(cosk), dtype=bool)
    for s, cos_s, sin_s, sign in ((s_in, cc + ss, sc - cs, 1.0), (s_out, cc - ss, sc + cs, -1.0)):
        # the circle leaves the polygon at s_in (+), enters it at s_out (-)
        on = meets & (s >= -INSIDE_TOL) & (s <= lengths + INSIDE_TOL)
        t = np.arctan2(cos_s * va[1] + sin_s * ea[1], cos_s * va[0] + sin_s * ea[0])
        turn += sign * np.sum(on * t, axis=0)
        wg += sign * np.sum(on * (cos_s * va[2] + sin_s * ea[2]), axis=0)
        hits = np.count_nonzero(on, axis=0)
        count += sign * hits
        crossed |= hits > 0
    far = tuple(cosk * c - sin_a * b for c, b in zip(axis, u, strict=True))   # t = pi
    whole = np.all(cdot(axes, far) >= -INSIDE_TOL, axis=0)
    turn = np.where(crossed, np.mod(turn, 2.0 * np.pi), np.where(whole, 2.0 * np.pi, 0.0))
    arc = sin_a * sin_a * cdot(n, axis) * turn - cosk * wg
    total += 0.5 * np.where(sin_a > 0.0, arc, 0.0)
    odd = (count != 0.0) | (crossed & ((turn < AMBIGUOUS_TURN)
                                       | (turn > 2.0 * np.pi - AMBIGUOUS_TURN)))
    odd |= ~np.all(rho > 0.0, axis=0) | (cosk < 0.0)
    odd = np.flatnonzero(odd)
    if odd.size:
        total[odd] = polygon_area(rows(n, odd), tuple(rows(c, odd) for c in (axes, verts, ev,
                                                                              lengths)),
                                  [(rows(axis, odd), sin_a[odd], omc_a[odd])])
    return total


def rows(a, keep) -> np.ndarray:
    """A triple of (N,) or of (M, N) (or one (M, N) array) as the (len(keep), 3) or
    (len(keep), M, 3) (or (len(keep), M)) rows ``keep`` of the engine's usual layout."""
    if not isinstance(a, tuple):
        return a[..., keep].T if a.ndim == 2 else a[keep]
    return np.stack([c[..., keep].T for c in a], axis=-1)
