"""The area light's hot path on coordinate columns: its polygon seen from x and one cap's clip.

The same quantities as ``area.polygon`` + ``irradiance.polygon_arrays`` and
``irradiance.polygon_area`` (docs/method.md, "Area lights"), laid out as one (M, N) array per
coordinate (M corners or edges, N receivers; a receiver's own vectors as three (N,) arrays
that broadcast against them), so that every product and every sum over the edges runs on
contiguous rows: the (N, M, 3) arrays' strided components and their sums over the middle axis
took most of the time. Directions are unit vectors, angles radians.

``cap_area`` clips the polygon by one cap without sorting the pieces of its circle. Edge i's
part inside the cap is one span s in phi -+ h of its great circle (s the angle from v_i; as
``irradiance._clip_span``), cut to [0, length]. The cap's circle (axis c, radius a, t its angle
about c from any direction u across it, v = c x u) crosses that great circle where
axis_i . w = cos a (c . axis_i) + sin a rho_c cos(t - phi_c) is 0: it leaves the polygon at
t = phi_c + h_c (where the edge enters the cap, s = phi - h) and enters it at t = phi_c - h_c
(s = phi + h); a crossing counts where its s lies on the edge. The pieces of the circle inside
the polygon then total D = sum t_leave - sum t_enter (mod 2 pi), and since w x c = sin a
(sin t u - cos t v), their integral is

    n . integral of w x dw = sin^2 a (n . c) D - cos a (c x n) . (sum w_leave - sum w_enter)

(with w . (c x n) = sin a (cos t (u . (c x n)) + sin t (v . (c x n))), no point in 3D needed);
with no crossing the circle is wholly inside the polygon (2 pi) or outside it (0). Rows where
the crossings do not pair up (a circle through a corner, to rounding), where D is within
AMBIGUOUS_TURN of 0 or 2 pi (inside or outside left open), or that are degenerate (a cap's
axis on an edge's pole, an edge of length 0, a cap of radius 0) go to
``irradiance.polygon_area``, which sorts and tests each piece.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .irradiance import INSIDE_TOL, polygon_area

#: a turn D this close to 0 or 2 pi leaves open whether the circle is almost wholly outside or
#: almost wholly inside the polygon: such rows go to ``irradiance.polygon_area``
AMBIGUOUS_TURN = 1e-9


def columns(a, sel=None) -> tuple:
    """(N, 3) -> three contiguous (N,) coordinate arrays (of the rows ``sel`` only, indices)."""
    a = np.asarray(a, dtype=np.float64)
    if sel is None:
        return tuple(np.ascontiguousarray(a[:, k]) for k in range(3))
    return tuple(a[:, k].take(sel) for k in range(3))


def cdot(a, b):
    """The dot product of two vectors given as coordinate triples (any broadcast shapes)."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def ccross(a, b) -> tuple:
    """The cross product of two coordinate triples, as a triple."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


class Polygon(NamedTuple):
    """The convex spherical polygon of an emitter's M corners seen from N receivers, on
    columns: ``ring`` the unit corner directions, a triple of (M + 1, N) with the first corner
    again at the end (so that v_i+1 is a view of the next row), ``axes`` each edge's
    great-circle axis unit(v_i x v_i+1) (a triple of (M, N)), ``lengths`` the edges' angles
    (M, N), ``cos_len`` v_i . v_i+1 and ``sin_len`` |v_i x v_i+1| (1 where 0) (M, N)."""

    ring: tuple
    axes: tuple
    lengths: np.ndarray
    cos_len: np.ndarray
    sin_len: np.ndarray

    @property
    def verts(self) -> tuple:
        """The M corner directions v_i, a triple of (M, N) views."""
        return tuple(c[:-1] for c in self.ring)

    def frames(self) -> tuple:
        """ev_i = axis_i x v_i (a triple of (M, N)): with v_i the frame of edge i's circle."""
        return ccross(self.axes, self.verts)

    def take(self, keep) -> Polygon:
        """The receivers ``keep`` (indices) only (``take`` along axis 1: a fancy index there
        costs twice as much)."""
        return Polygon(*(tuple(c.take(keep, axis=1) for c in f) if isinstance(f, tuple)
                         else f.take(keep, axis=1) for f in self))


def polygon(corners, x) -> Polygon:
    """The emitter's polygon (``Polygon``) of its world ``corners`` (M, 3) seen from x (a triple
    of (N,)): the same numbers as ``area.polygon`` and ``irradiance.polygon_arrays``. Each
    (M + 1, N) coordinate row is filled in place, its last row a copy of the first."""
    m, size = len(corners), len(x[0])
    full = tuple(np.empty((m + 1, size)) for _ in range(3))
    r, t = np.empty((m, size)), np.empty((m, size))
    for k in range(3):                          # full = corner - x, r = |corner - x|^2
        np.subtract(corners[:, k:k + 1], x[k][None, :], out=full[k][:m])
        if k == 0:
            np.multiply(full[0][:m], full[0][:m], out=r)
        else:
            r += np.multiply(full[k][:m], full[k][:m], out=t)
    np.sqrt(r, out=r)
    for c in full:
        np.divide(c[:m], r, out=c[:m])
        c[m] = c[0]
    verts, nxt = tuple(c[:-1] for c in full), tuple(c[1:] for c in full)
    cr = ccross(verts, nxt)
    size = np.multiply(cr[0], cr[0], out=r)
    size += np.multiply(cr[1], cr[1], out=t)
    size += np.multiply(cr[2], cr[2], out=t)
    np.sqrt(size, out=size)
    safe = np.where(size > 0, size, 1.0)
    cos_len = cdot(verts, nxt)
    for c in cr:
        c /= safe
    return Polygon(full, cr, np.arctan2(size, cos_len), cos_len, safe)


def lambert(n, poly: Polygon, facing=None):
    """n . Phi(polygon) (N,): Lambert's formula, half the sum of (n . axis_i) length_i
    (``facing``: cdot(poly.axes, n) when the caller has it)."""
    facing = cdot(poly.axes, n) if facing is None else facing
    return 0.5 * np.sum(facing * poly.lengths, axis=0)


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


def cap_area(n, poly: Polygon, axis, sin_a, omc_a, facing=None, along=None) -> np.ndarray:
    """n . Phi(polygon & cap) (N,) for the cap (unit ``axis`` triple, sin a, 1 - cos a (N,),
    a <= pi/2), for unit normals n (a triple): ``irradiance.polygon_area(n, poly, [cap])``
    without the sort (module docstring). ``facing``: cdot(poly.axes, n), ``along``:
    (cdot(poly.ring, axis), cdot(poly.axes, axis)), when the caller has them."""
    axes, lengths = poly.axes, poly.lengths
    facing = cdot(axes, n) if facing is None else facing
    p_ring, d = (cdot(poly.ring, axis), cdot(axes, axis)) if along is None else along
    # c . ev_i with ev_i = axis_i x v_i = (v_i+1 - cos l_i v_i) / sin l_i (no ev needed)
    p = p_ring[:-1]
    q = (p_ring[1:] - poly.cos_len * p) / poly.sin_len
    cosk = 1.0 - omc_a
    # the edges inside the cap: on edge i's circle (angle s from v_i) the cap's inside is
    # s in phi -+ h, phi the azimuth of the axis, cos h = cos a / rho (irradiance._clip_span)
    rho = np.sqrt(p * p + q * q)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = cosk / rho                          # >= 0: the circles cross where < 1
    phi = np.arctan2(q, p)
    phi -= (2.0 * np.pi) * np.round((phi - 0.5 * lengths) * (0.5 / np.pi))
    half = np.arccos(np.minimum(ratio, 1.0))
    s_in, s_out = phi - half, phi + half            # the edge enters, leaves the cap
    inside = np.minimum(lengths, s_out) - np.maximum(0.0, s_in)
    total = 0.5 * np.sum(facing * np.maximum(inside, 0.0), axis=0)
    # the circle: the same crossings at t = phi_c +- h_c about the axis (u, v), where axis_i . w
    # = cos a d + sin a rho_c cos(t - phi_c) goes through 0: the circle leaves the polygon
    # (+) where the edge enters the cap, and enters it (-) where the edge leaves
    u, v = _frame(axis)
    au, av = cdot(axes, u), cdot(axes, v)
    rho_c = np.sqrt(au * au + av * av)
    low = cosk * d                                   # sin a rho_c cos h_c = -cos a d
    with np.errstate(divide="ignore", invalid="ignore"):    # rho_c = 0: odd rows below
        inv_c = 1.0 / rho_c
        ch = np.clip(-low * inv_c / sin_a, -1.0, 1.0)
        cph, sph = au * inv_c, av * inv_c
    phi_c = np.arctan2(av, au)
    half_c = np.arccos(ch)
    sh = np.sqrt(1.0 - ch * ch)
    cc, ss, sc, cs = cph * ch, sph * sh, sph * ch, cph * sh
    meets = ratio < 1.0
    tol = INSIDE_TOL
    leave = meets & (s_in >= -tol) & (s_in <= lengths + tol)
    enter = meets & (s_out >= -tol) & (s_out <= lengths + tol)
    turn = (np.sum(leave * (phi_c + half_c), axis=0)
            - np.sum(enter * (phi_c - half_c), axis=0))
    d_cos = np.sum(leave * (cc - ss), axis=0) - np.sum(enter * (cc + ss), axis=0)
    d_sin = np.sum(leave * (sc + cs), axis=0) - np.sum(enter * (sc - cs), axis=0)
    n_leave, n_enter = np.count_nonzero(leave, axis=0), np.count_nonzero(enter, axis=0)
    crossed = (n_leave + n_enter) > 0
    # no crossing: the circle is inside the polygon iff inside every edge's half-space
    whole = np.all(low - sin_a * rho_c >= -tol, axis=0)
    turn = np.where(crossed, np.mod(turn, 2.0 * np.pi), np.where(whole, 2.0 * np.pi, 0.0))
    # sum w_leave - w_enter against c x n: w . (c x n) = sin a (cos t (u . g) + sin t (v . g))
    g = ccross(axis, n)
    wg = sin_a * (cdot(u, g) * d_cos + cdot(v, g) * d_sin)
    arc = sin_a * sin_a * cdot(n, axis) * turn - cosk * wg
    total += 0.5 * np.where(sin_a > 0.0, arc, 0.0)
    odd = (n_leave != n_enter) | (crossed & ((turn < AMBIGUOUS_TURN)
                                             | (turn > 2.0 * np.pi - AMBIGUOUS_TURN)))
    odd |= ~np.all((rho > 0.0) & (rho_c > 0.0) & (lengths > 0.0), axis=0) | (cosk < 0.0) \
        | ~(sin_a > 0.0)
    odd = np.flatnonzero(odd)
    if odd.size:
        sub = poly.take(odd)
        total[odd] = polygon_area(rows(n, odd), tuple(rows(c, slice(None)) for c in (
            sub.axes, sub.verts, sub.frames(), sub.lengths)),
                                  [(rows(axis, odd), sin_a[odd], omc_a[odd])])
    return total


def rows(a, keep) -> np.ndarray:
    """A triple of (N,) or of (M, N) (or one (M, N) array) as the (len(keep), 3) or
    (len(keep), M, 3) (or (len(keep), M)) rows ``keep`` of the engine's usual layout."""
    if not isinstance(a, tuple):
        return a[..., keep].T if a.ndim == 2 else a[keep]
    return np.stack([c[..., keep].T for c in a], axis=-1)
