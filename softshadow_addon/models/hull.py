"""Closed forms for the hulls of balls that the primitives are (numpy only, float64, no warnings).

Every primitive is the union of *interpolated balls*: a sphere is one ball; a segment (cone-sphere)
is the union over t in [0, 1] of B(c0 + t (c1 - c0), r0 + t (r1 - r0)), which is exactly the
convex hull of its two end balls; a triangle is the union over barycentric q of B(c(q), r(q)),
exactly the convex hull of its three vertex balls. So "does a point / a line meet the primitive"
is the sign of

    phi = min over the skeleton of |P (c - y)| - r

with P = I (a point y) or P = I - w w^T (a line through y with unit direction w). phi is the
signed clearance in world units (<= 0: inside / hit); it is convex in the skeleton parameter,
and has closed-form minimisers, given here.

Conventions: vectors are the last axis; leading axes broadcast. ``y`` and the centres are given
*relative to the receiver* by the callers, so translating a scene changes nothing but rounding.
"""

from __future__ import annotations

import numpy as np

from ..vectors import cross, dot, length

_TINY = 1e-300


def _proj(v, w):
    """P v = v - (v.w) w for unit w (w None: identity)."""
    if w is None:
        return v
    return v - dot(v, w)[..., None] * w


def capsule_min(c0, c1, r0, r1, w=None):
    """Minimiser of |P(c(t))| - r(t) over t in [0, 1] (origin = the point / a point of the line).

    c0, c1 (..., 3) are the end centres relative to the origin, r0, r1 the end radii; w (..., 3)
    unit line direction or None for the point problem. Returns (t, phi): t (...) in [0, 1] and
    the clearance phi = |P c(t)| - r(t) (world units, < 0 inside).

    With A = |Pv|^2, B = Pu.Pv, C = |Pu|^2 (u = c0, v = c1 - c0, dr = r1 - r0):
    |P c(t)| = sqrt(A (t - t0)^2 + m^2), t0 = -B / A, m^2 = C - B^2 / A; the stationary point is
    t0 + dr m / sqrt(A (A - dr^2)) when A > dr^2, clipped to [0, 1] (convexity); otherwise
    phi is monotone and the end with the larger radius is the minimiser.
    """
    u = _proj(c0, w)
    v = _proj(c1 - c0, w)
    dr = np.asarray(r1, dtype=np.float64) - r0
    t = line_minimiser(dot(v, v), dot(u, v), dot(u, u), dr)
    pc = u + t[..., None] * v
    phi = length(pc) - (r0 + t * dr)
    return t, phi


def line_minimiser(a, b, cc, dr):
    """``capsule_min``'s t (...) in [0, 1] from its A = |Pv|^2, B = Pu.Pv, C = |Pu|^2 (...) and
    dr = r1 - r0 (a number): the one minimiser of every clearance of a cone-sphere, however its
    dot products were formed (here from (..., 3) arrays, in hull_bound.py from coordinate
    columns). The selections that change nothing where every A > 0, or where dr = 0, are left
    out there (the same numbers)."""
    ok = a > _TINY
    if np.all(ok):
        a_safe, t0, m2 = a, -b / a, np.maximum(cc - b * b / a, 0.0)
    else:
        a_safe = np.where(ok, a, 1.0)
        t0 = np.where(ok, -b / a_safe, 0.0)
        m2 = np.maximum(cc - np.where(ok, b * b / a_safe, 0.0), 0.0)
    if dr == 0.0:                   # equal radii: tau = 0, steep only where A = 0 (t0 = 0)
        return np.clip(t0, 0.0, 1.0)
    dr2 = dr * dr
    steep = a <= dr2 * (1.0 + 1e-12)
    den = np.where(steep | ~ok, 1.0, a_safe * (a_safe - dr2))
    tau = np.where(steep | ~ok, 0.0, dr * np.sqrt(m2) / np.sqrt(np.maximum(den, _TINY)))
    return np.where(steep, 1.0 if dr > 0 else 0.0, np.clip(t0 + tau, 0.0, 1.0))


def _gram_solve(e1, e2, d1, d2):
    """g = alpha e1 + beta e2 with g.e1 = d1, g.e2 = d2 (3D, per primitive). Zero if degenerate."""
    g11, g12, g22 = float(e1 @ e1), float(e1 @ e2), float(e2 @ e2)
    det = g11 * g22 - g12 * g12
    if det <= 1e-24 * max(g11 * g22, _TINY):
        return np.zeros(3)
    alpha = (d1 * g22 - d2 * g12) / det
    beta = (d2 * g11 - d1 * g12) / det
    return alpha * e1 + beta * e2


def triangle_barycentric_line(c, w):
    """Where the line through the origin with unit direction w (..., 3) meets the plane of the
    centres c (3, ..., 3) (relative to the origin): (q (..., 3) barycentrics, s (...) the line
    parameter, ok (...) bool: not parallel). Moeller-Trumbore; q = (1 - b1 - b2, b1, b2)."""
    e1 = c[1] - c[0]
    e2 = c[2] - c[0]
    pv = cross(w, e2)
    det = dot(e1, pv)
    scale = np.sqrt(dot(e1, e1) * dot(e2, e2))
    ok = np.abs(det) > 1e-12 * np.maximum(scale, _TINY)
    inv = np.where(ok, 1.0, 0.0) / np.where(ok, det, 1.0)
    tv = -c[0]
    b1 = dot(tv, pv) * inv
    qv = cross(tv, e1)
    b2 = dot(w, qv) * inv
    s = dot(e2, qv) * inv
    q = np.stack([1.0 - b1 - b2, b1, b2], axis=-1)
    return q, s, ok


def triangle_line_candidates(c, r, w):
    """Candidates of the line problem for the hull of three balls.

    c (3, ..., 3) centres relative to a point of the line, r (3,) radii, w (..., 3) unit.
    Returns a list of (ball_centre (..., 3), ball_radius (...), phi (...)) for the three edges
    (the cone-spheres) and the face (the line crosses the centres' triangle: the ball at the
    crossing, phi = -r(q); +inf elsewhere). The line problem's minimum is their minimum.
    """
    out = []
    for i in range(3):
        a, b = (i + 1) % 3, (i + 2) % 3
        t, phi = capsule_min(c[a], c[b], r[a], r[b], w)
        out.append((c[a] + t[..., None] * (c[b] - c[a]), r[a] + t * (r[b] - r[a]), phi))
    q, _s, ok = triangle_barycentric_line(c, w)
    inside = ok & np.all(q >= 0.0, axis=-1)
    cf = q[..., 0, None] * c[0] + q[..., 1, None] * c[1] + q[..., 2, None] * c[2]
    rf = q[..., 0] * r[0] + q[..., 1] * r[1] + q[..., 2] * r[2]
    out.append((cf, rf, np.where(inside, -rf, np.inf)))
    return out


def triangle_point_phi(c, r):
    """Clearance (...) of the origin from the hull of three balls, centres c (3, ..., 3) relative
    to the point, radii r (3,) (< 0 inside). Edges by ``capsule_min``; the face by its closed
    form: with h the distance to the plane, y' the foot and g the in-plane gradient of r
    (|g| < 1), the interior minimiser is y' + g h / sqrt(1 - |g|^2) with value
    h sqrt(1 - |g|^2) - r(y'), used where that minimiser lies in the triangle."""
    phi = np.full(np.shape(c[0])[:-1], np.inf)
    for i in range(3):
        a, b = (i + 1) % 3, (i + 2) % 3
        phi = np.minimum(phi, capsule_min(c[a], c[b], r[a], r[b])[1])
    e1 = c[1] - c[0]
    e2 = c[2] - c[0]
    # e1, e2 are the same for every point (a difference of centres); take one row
    e1r = np.asarray(e1).reshape(-1, 3)[0]
    e2r = np.asarray(e2).reshape(-1, 3)[0]
    n = np.cross(e1r, e2r)
    nn = float(n @ n)
    if nn <= 1e-24 * max(float(e1r @ e1r) * float(e2r @ e2r), _TINY):
        return phi
    nh = n / np.sqrt(nn)
    g = _gram_solve(e1r, e2r, r[1] - r[0], r[2] - r[0])
    gg = float(g @ g)
    if gg >= 1.0:
        return phi
    hs = -dot(c[0], nh)                               # signed height of the point over the plane
    h = np.abs(hs)
    foot = -hs[..., None] * nh                         # the foot y' relative to the point
    z = foot + g * (h / np.sqrt(1.0 - gg))[..., None]
    rel = z - c[0]
    b1 = dot(np.cross(rel, e2r), n) / nn
    b2 = dot(np.cross(e1r, rel), n) / nn
    inside = (b1 >= 0) & (b2 >= 0) & (b1 + b2 <= 1)
    relf = foot - c[0]
    f1 = dot(np.cross(relf, e2r), n) / nn
    f2 = dot(np.cross(e1r, relf), n) / nn
    r_foot = r[0] + f1 * (r[1] - r[0]) + f2 * (r[2] - r[0])
    face = h * np.sqrt(1.0 - gg) - r_foot
    return np.minimum(phi, np.where(inside, face, np.inf))


def point_phi(prim_type, c, r):
    """Clearance (...) of the origin from a primitive: c (k, ..., 3) centres relative to the
    point, r (k,) radii; < 0 inside (world units)."""
    if prim_type == "sphere":
        return length(c[0]) - r[0]
    if prim_type == "segment":
        return capsule_min(c[0], c[1], r[0], r[1])[1]
    return triangle_point_phi(c, r)



def _edge_hit(cw_a, cw_b, c_a, c_b, r_a, r_b):
    """(n, S) bool: the ray from the origin along w meets the cone-sphere of balls a and b;
    ``cw_*`` (n, S) = c_* . w, c_* (n, 3). ``capsule_min``'s minimiser in scalars: with
    u = c_a, v = c_b - c_a, |P u|^2 = |u|^2 - (u.w)^2, P u . P v = u.v - (u.w)(v.w),
    |P v|^2 = |v|^2 - (v.w)^2, so no (n, S, 3) array is made."""
    v = c_b - c_a
    vw = cw_b - cw_a
    a = dot(v, v)[:, None] - vw * vw
    b = dot(c_a, v)[:, None] - cw_a * vw
    cc = dot(c_a, c_a)[:, None] - cw_a * cw_a
    dr = float(r_b - r_a)
    dr2 = dr * dr
    ok = a > _TINY
    a_safe = np.where(ok, a, 1.0)
    t = -b / a_safe                                    # t0 where ok
    m2 = np.maximum(cc + t * b, 0.0)                   # C - B^2 / A
    steep = a <= dr2 * (1.0 + 1e-12)
    if dr != 0.0:
        den = np.where(steep | ~ok, 1.0, a_safe * (a_safe - dr2))
        t += dr * np.sqrt(m2 / np.maximum(den, _TINY))
    np.clip(t, 0.0, 1.0, out=t)
    t[~ok] = 0.0
    t[steep] = 1.0 if dr > 0 else 0.0
    reach = r_a + t * dr
    # |P c(t)|^2 = |P u|^2 + 2 t (P u . P v) + t^2 |P v|^2 against r(t)^2 (r(t) >= 0)
    return (np.maximum(cc + t * (2.0 * b + t * a), 0.0) <= reach * reach) & (cw_a + t * vw >= 0)


def ray_meets(prim_type, c, r, w) -> np.ndarray:
    """(n, S) bool: the ray from the receiver along unit w (n, S, 3), to infinity, meets the
    primitive; c (k, n, 1, 3) centres relative to the receiver, r (k,) radii. The same test as
    ``reference.ray_blocked`` with no far end (the world's rays), written in the (n, S) dot
    products of w with a few vectors per receiver (one batched matmul): ball b is met where
    |c|^2 - (c.w)^2 <= r^2 and c.w >= 0; an edge by ``capsule_min``'s minimiser
    (``_edge_hit``); a triangle's face where the line crosses the centres' triangle
    (Moeller-Trumbore in scalars) at a point ahead of the receiver."""
    cs = [np.asarray(ci, dtype=np.float64).reshape(-1, 3) for ci in c]     # (n, 3) each
    vecs = list(cs)
    if prim_type == "triangle":
        e1, e2 = cs[1] - cs[0], cs[2] - cs[0]
        vecs += [cross(e2, e1), cross(e2, -cs[0]), cross(-cs[0], e1)]
    d = np.matmul(np.stack(vecs, axis=1), np.swapaxes(w, 1, 2))          # (n, m, S)
    cw = [d[:, i] for i in range(len(cs))]
    if prim_type == "sphere":
        return ((dot(cs[0], cs[0])[:, None] - cw[0] * cw[0] <= r[0] * r[0])
                & (cw[0] >= 0))
    if prim_type == "segment":
        return _edge_hit(cw[0], cw[1], cs[0], cs[1], r[0], r[1])
    hit = np.zeros(cw[0].shape, dtype=bool)
    for i in range(3):
        a, b = (i + 1) % 3, (i + 2) % 3
        hit |= _edge_hit(cw[a], cw[b], cs[a], cs[b], r[a], r[b])
    det = d[:, 3]                                       # e1 . (w x e2) = w . (e2 x e1)
    scale = np.sqrt(dot(e1, e1) * dot(e2, e2))[:, None]
    ok = np.abs(det) > 1e-12 * np.maximum(scale, _TINY)
    inv = np.where(ok, 1.0, 0.0) / np.where(ok, det, 1.0)
    b1 = d[:, 4] * inv                                  # (-c0) . (w x e2)
    b2 = d[:, 5] * inv                                  # w . ((-c0) x e1)
    q0 = 1.0 - b1 - b2
    face = ok & (q0 >= 0) & (b1 >= 0) & (b2 >= 0)
    ahead = q0 * cw[0] + b1 * cw[1] + b2 * cw[2] >= 0  # the crossing ball's centre . w
    return hit | (face & ahead)
