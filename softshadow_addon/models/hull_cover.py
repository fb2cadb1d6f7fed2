"""Antialiased cell coverage of balls, segments and triangles, and their union over a light.

``physical``'s segments and triangles (docs/method.md, "Segments and triangles"). The light is
cut into cells (hull_cells.py: centre direction w, half-axes A, B). Along w the primitive's
ball closest to the ray is found in closed form (hull.capsule_min's arithmetic, written on
scalars: every dot product with w, A or B is one of a vertex's c_i . w, c_i . A, c_i . B). Its
silhouette near the cell is the circle of angular radius beta = asin(r / |c|) about the ball's
centre c, at angle theta from w: the signed angular distance of the cell's centre to it is
delta = theta - beta (negative inside), the gradient g the unit vector across w away from c.
Seen across the cell, the silhouette is a straight edge, and the covered part of the cell
(parallelogram w + s A + t B, s, t uniform in [-1, 1]) is exactly P(s p1 + t p2 <= -delta),
p1 = |g . A|, p2 = |g . B|: the CDF of the sum of two uniform variables (``box_fraction``, a
piecewise quadratic). A ball or a segment is a strip: cov = P(<= -near) - P(<= -far), near =
theta - beta, far = theta + beta (a thin capsule covers only part of a cell). A triangle: near
= min over its edges of theta_k - beta_k, or -(beta_face + min theta_k) where w crosses the
triangle of centres; far the second smallest theta_k + beta_k; p1, p2 of the edge that gives
each. Angles are read as s(x) = sin x for cos x >= 0, 2 - sin x beyond (monotone, no acos).

The density is sum_j weight_j cov_j (times each cell's depth weight g of the ball it sees, as
physical.depth_weight). The union of several primitives is hull_union.py's (per cell the
largest coverage, these cells' coverages reused).
"""

from __future__ import annotations

import numpy as np

from ..vectors import cross_of
from . import hull_cells
from .hull import point_phi
from .hull_bound import SMALLEST, cell_reach, classify
from .hull_kernels import (
    _TINY,
    _ball,
    _capsule,
    _closest,
    _depth,
    _dots,
    _flat,
    _h2,
    _needs_depth,
    _sx_dot,
    box_fraction,
    strip,
)

#: receivers per chunk: the (cells, chunk) working arrays stay in cache; 1024 measured fastest
#: on the bench's hulls (512: +12 %, 2048: +5 %; the per-call cost of numpy matters at 512)
CHUNK = 1024
__all__ = ["box_fraction", "cover", "hull_density", "hull_solve"]


def sphere_cover(cells, c, r):
    """(m, n) coverage of the cells by a ball (centre c (n, 3) relative to x, radius r)."""
    cw, ca, cb = _dots(cells, c)
    c2 = np.sum(c * c, axis=1)
    near, far, _theta, p1, p2 = _ball(cw, ca, cb, c2, c2 - cw * cw, r, _h2(cells), False)
    cov = strip(near, far, p1, p2)
    g = _depth(cells, c2, r, _sx_dot(cells, c)) if _needs_depth(cells, [c], [r]) else None
    return cov if g is None else cov * g


def segment_cover(cells, c, r):
    """(m, n) coverage of the cells by a cone-sphere: end centres c (2, n, 3) relative to x,
    end radii r (2,)."""
    p0, a0, b0 = _dots(cells, c[0])
    p1, a1, b1 = _dots(cells, c[1])
    c00 = np.sum(c[0] * c[0], axis=1)
    c01 = np.sum(c[0] * c[1], axis=1)
    c11 = np.sum(c[1] * c[1], axis=1)
    depth = _needs_depth(cells, c, r)
    if not depth and cells.cap:
        return _open_segment(cells, p0, a0, b0, p1, a1, b1, c00, c01, c11, r)
    (near, far, _th, q1, q2), t, rb = _capsule(p0, p1, a0, a1, b0, b1, c00, c01, c11,
                                              float(r[0]), float(r[1]), _h2(cells), False)
    cov = strip(near, far, q1, q2)
    if depth:
        s0, s1 = _sx_dot(cells, c[0]), _sx_dot(cells, c[1])
        cov = cov * _depth(cells, c00 + t * (2.0 * (c01 - c00) + t * (c11 - 2.0 * c01 + c00)),
                           rb, s0 + t * (s1 - s0))
    # Where a cell's ray runs (nearly) along the axis, the closest ball jumps from one end to
    # the other (t0 is ill-posed there); each end ball lies inside the capsule, so the larger of
    # the three coverages is still a lower bound, and it is continuous across that jump.
    h2 = _h2(cells)
    for pe, ae, be, ce, re, se in ((p0, a0, b0, c00, float(r[0]), 0),
                                   (p1, a1, b1, c11, float(r[1]), 1)):
        n_e, f_e, _t, e1, e2 = _ball(pe, ae, be, ce, ce - pe * pe, re, h2, False)
        cov_e = strip(n_e, f_e, e1, e2)
        if depth:
            cov_e = cov_e * _depth(cells, ce, re, s0 if se == 0 else s1)
        cov = np.maximum(cov, cov_e)
    return cov


def _open_segment(cells, p0, a0, b0, p1, a1, b1, c00, c01, c11, r):
    """segment_cover under a cap light with every depth weight 1, its balls and strips computed
    only in the cells the capsule may touch: elsewhere the closest ball's clearance along the
    ray (world units) over the farthest end's distance L exceeds asin of the cells' largest
    p1 + p2, so every ball of the capsule misses the cell (hull_bound.py's argument, per cell)
    and all three coverages are exactly 0. The end balls are computed only where the closest
    ball leaves the cell less than wholly covered: a coverage is at most 1, so the larger of the
    three is 1 there whatever they give (bit for bit)."""
    (cw, ca, cb, c2, dp2, rb), _t = _closest(p0, p1, a0, a1, b0, b1, c00, c01, c11,
                                             float(r[0]), float(r[1]))
    reach = _reach(cells)
    big = np.sqrt(np.maximum(c00, c11))
    lim = big * (reach + 1e-9) + 1e-12 * big
    clear = np.sqrt(np.maximum(dp2, 0.0))
    clear -= rb
    cov = np.zeros(clear.shape)
    flat = cov.reshape(-1)
    idx = np.flatnonzero((clear < lim).reshape(-1))
    if idx.size == 0:
        return cov
    cols = idx % clear.shape[1]
    h2 = np.square(cells.h[0])[cols]

    def sub(a, at=idx):
        return np.take(_flat(np.asarray(a), clear.shape), at)

    near, far, _th, q1, q2 = _ball(sub(cw), sub(ca), sub(cb), sub(c2), sub(dp2), sub(rb), h2,
                                   False)
    best = strip(near, far, q1, q2)
    # each end ball by itself, in the cells not wholly covered yet: exactly 0 where its own
    # clearance from the ray is beyond the same bound (|c_e| <= L), so only the cells it may
    # touch are computed
    live = np.flatnonzero(best < 1.0)
    if live.size == 0:
        flat[idx] = best
        return cov
    at, cols, h2 = idx[live], cols[live], h2[live]
    lim = lim[cols]
    for pe, ae, be, ce, re in ((p0, a0, b0, c00, float(r[0])), (p1, a1, b1, c11, float(r[1]))):
        pe, ce = sub(pe, at), ce[cols]
        dpe = ce - pe * pe
        near_e = np.sqrt(np.maximum(dpe, 0.0))
        near_e -= re
        hit = np.flatnonzero(near_e < lim)
        if hit.size == 0:
            continue
        n_e, f_e, _t, e1, e2 = _ball(pe[hit], sub(ae, at[hit]), sub(be, at[hit]), ce[hit],
                                     dpe[hit], re, h2[hit], False)
        rows = live[hit]
        best[rows] = np.maximum(best[rows], strip(n_e, f_e, e1, e2))
    flat[idx] = best
    return cov


def _plane(c):
    """The centres' plane (constant across receivers): normal N = e1 x e2 and the dual vectors
    d1, d2 (b1 = (y - c0) . d1, b2 = (y - c0) . d2 for y in the plane), or None if degenerate."""
    e1 = c[1][0] - c[0][0]
    e2 = c[2][0] - c[0][0]
    nrm = np.array(cross_of(e1, e2))      # np.cross's arithmetic, without its 30 us per call
    nn = float(nrm @ nrm)
    if nn <= 1e-24 * max(float(e1 @ e1) * float(e2 @ e2), _TINY):
        return None
    return nrm, np.array(cross_of(e2, nrm)) / nn, np.array(cross_of(nrm, e1)) / nn


def triangle_cover(cells, c, r):
    """(m, n) coverage of the cells by the hull of three balls: centres c (3, n, 3) relative to
    x, radii r (3,) (module docstring)."""
    dots = [_dots(cells, ci) for ci in c]
    gram = [[np.sum(c[i] * c[j], axis=1) for j in range(3)] for i in range(3)]
    need = _needs_depth(cells, c, r)
    if not need and cells.cap:
        return _open_triangle(cells, c, r, dots, gram)
    h2 = _h2(cells)
    near, far, theta, q1, q2, g = [], [], [], [], [], None
    for i, j in _EDGES:
        (n_k, f_k, th_k, p1_k, p2_k), t, rb = _capsule(*_edge_args(dots, gram, r, i, j), h2)
        near.append(n_k)
        far.append(f_k)
        theta.append(th_k)
        q1.append(p1_k)
        q2.append(p2_k)
        if need:
            si, sj = _sx_dot(cells, c[i]), _sx_dot(cells, c[j])
            c2 = gram[i][i] + t * (2.0 * (gram[i][j] - gram[i][i])
                                   + t * (gram[j][j] - 2.0 * gram[i][j] + gram[i][i]))
            gk = _depth(cells, c2, rb, si + t * (sj - si))
            g = gk if g is None else np.maximum(g, gk)
    face = _face(cells, c)
    cov, rf = _combine(near, far, theta, q1, q2, face, r)
    if need and rf is not None:
        inside, s = face[0], face[1]
        sw = cells.along(cells.sx)
        gf = _depth(cells, s * s, rf, s * sw)
        g = np.where(inside, np.maximum(g, gf), g)
    return cov if g is None else cov * g


_EDGES = ((1, 2), (2, 0), (0, 1))          # edge k joins the two vertices other than k


def _edge_args(dots, gram, r, i, j):
    """_closest's arguments for the edge (i, j)."""
    return (dots[i][0], dots[j][0], dots[i][1], dots[j][1], dots[i][2], dots[j][2],
            gram[i][i], gram[i][j], gram[j][j], float(r[i]), float(r[j]))


def _face(cells, c):
    """(inside, s, b1, b2) (m, n): where the cell's ray crosses the triangle of centres, at
    distance s, barycentrics b1, b2; None for a degenerate triangle."""
    plane = _plane(c)
    if plane is None:
        return None
    nrm, d1, d2 = plane
    wn = cells.along(nrm)
    c0n = np.sum(c[0] * nrm, axis=1)
    ok = np.abs(wn) > 1e-12 * np.sqrt(float(nrm @ nrm))
    s = np.where(ok, c0n / np.where(ok, wn, 1.0), -1.0)
    b1 = s * cells.along(d1) - np.sum(c[0] * d1, axis=1)
    b2 = s * cells.along(d2) - np.sum(c[0] * d2, axis=1)
    return ok & (s > 0) & (b1 >= 0) & (b2 >= 0) & (b1 + b2 <= 1), s, b1, b2


def _combine(near, far, theta, q1, q2, face, r):
    """The triangle's coverage (clipped to [0, 1]) from its edges' (near, far, theta, p1, p2)
    and the face crossing (module docstring); and the face ball's radius rf where some cell's
    ray crosses the triangle of centres (else None)."""
    k_near = _arg3(near, np.less)
    k_far = (3 - _arg3(far, np.less) - _arg3(far, np.greater)) % 3      # the second smallest
    d_near, n1, n2 = pick(near, k_near), pick(q1, k_near), pick(q2, k_near)
    d_far, f1, f2 = pick(far, k_far), pick(q1, k_far), pick(q2, k_far)
    rf = None
    if face is not None and np.any(face[0]):
        inside, s, b1, b2 = face
        rf = np.maximum(r[0] + b1 * (r[1] - r[0]) + b2 * (r[2] - r[0]), 0.0)
        beta = np.minimum(rf / np.where(inside, s, 1.0), 1.0)
        k_th = _arg3(theta, np.less)
        d_near = np.where(inside, -(beta + pick(theta, k_th)), d_near)
        n1 = np.where(inside, pick(q1, k_th), n1)
        n2 = np.where(inside, pick(q2, k_th), n2)
    cov = np.clip(box_fraction(-d_near, n1, n2) - box_fraction(-d_far, f1, f2), 0.0, 1.0)
    return cov, rf


def _open_triangle(cells, c, r, dots, gram):
    """triangle_cover under a cap light with every depth weight 1, computed only in the cells
    the triangle may touch: the ray crosses the triangle of centres, or some edge's closest
    ball is nearer the ray than L asin(max p1 + p2) (as _open_segment); elsewhere every
    edge's near side is beyond the cell and the coverage is exactly 0."""
    big = np.sqrt(np.maximum(np.maximum(gram[0][0], gram[1][1]), gram[2][2]))
    lim = big * (_reach(cells) + 1e-9) + 1e-12 * big
    edges = []
    face = _face(cells, c)
    touch = None if face is None else face[0].copy()
    for i, j in _EDGES:
        args, _t = _closest(*_edge_args(dots, gram, r, i, j))
        clear = np.sqrt(np.maximum(args[4], 0.0))
        clear -= args[5]
        near_edge = clear < lim
        touch = near_edge if touch is None else np.logical_or(touch, near_edge, out=touch)
        edges.append(args)
    shape = touch.shape
    cov = np.zeros(shape)
    idx = np.flatnonzero(touch.reshape(-1))
    if idx.size == 0:
        return cov
    cols = idx % shape[1]
    h2 = np.square(cells.h[0])[cols]

    def sub(a):
        return np.take(_flat(np.asarray(a), shape), idx)

    balls = [_ball(*(sub(a) for a in args), h2, True) for args in edges]
    near, far, theta, q1, q2 = ([b[k] for b in balls] for k in range(5))
    cov.reshape(-1)[idx] = _combine(near, far, theta, q1, q2,
                                    None if face is None else tuple(sub(a) for a in face), r)[0]
    return cov


def _reach(cells):
    """Per receiver (n,): asin of the largest p1 + p2 of its cap cells (hull_bound.cell_reach);
    inf below the cells' rounding (every cell is then computed)."""
    sin_half = cells.h[0] * (0.5 * np.sqrt(cells.h.shape[0]))          # h = 2 sin(a/2) / sqrt(m)
    reach = np.arcsin(np.minimum(cell_reach(sin_half), 1.0))
    reach[sin_half < SMALLEST] = np.inf
    return reach


def _arg3(v, better):
    """The index (m, n) int8 of the first best of three arrays ``v`` (a list of 3 (m, n)) under
    ``better`` (np.less: argmin, np.greater: argmax), pairwise (an argmin across a stacked
    first axis is slow)."""
    take = better(v[1], v[0])
    k = take.astype(np.int8)
    k[better(v[2], np.where(take, v[1], v[0]))] = 2
    return k


def pick(a, k):
    """a[k] per element (a a list of 3 (m, n) arrays, k (m, n) in 0..2)."""
    return np.where(k == 0, a[0], np.where(k == 1, a[1], a[2]))


def cover(kind, cells, c, r):
    """(m, n) coverage of the cells by a primitive of ``kind`` (centres c (k, n, 3) relative to
    x, radii r (k,))."""
    if kind == "sphere":
        return sphere_cover(cells, c[0], float(r[0]))
    if kind == "segment":
        return segment_cover(cells, c, r)
    return triangle_cover(cells, c, r)


def _fraction(cells, cov):
    """The weighted coverage (n,): exactly 1 where every cell is covered, 0 where unlit."""
    f = np.minimum(np.sum(cov * cells.weight, axis=0), 1.0)
    f = np.where(np.min(cov, axis=0) >= 1.0, 1.0, f)
    return np.where(cells.lit, f, 0.0)


def hull_density(kind, c, r, light, x, normals=None):
    """Density (N,) of a segment (c (2, 3)) or triangle (c (3, 3)) with radii r at x (N, 3): the
    cells' weighted coverage (module docstring); 1 where x is inside the primitive (physical
    reads those on the surface)."""
    return hull_solve(kind, c, r, light, x, normals)[0]


def hull_solve(kind, c, r, light, x, normals=None, inside=None, bounded=False):
    """(hull_density (N,), (rows, cov)): ``cov`` (m, len(rows)) the cells' coverage at the
    receivers ``rows`` (indices into x) whose cells were computed (hull_union.py reuses them
    for the per-cell union). ``inside`` (N,) bool, the receivers known to lie in the primitive
    or on it (physical.py reads those on the surface): 1 there, no cells; None: tested here
    (the clearance <= 0). ``bounded``: x are points that ``classify`` (with these ``normals``)
    already left undecided, so it is not run again."""
    c = np.asarray(c, dtype=np.float64)
    r = np.asarray(r, dtype=np.float64)
    x = np.asarray(x, dtype=np.float64)
    out = np.empty(len(x))
    if bounded:
        zero = one = np.zeros(len(x), dtype=bool)
    else:
        zero, one = classify(kind, c[:, None, :] - x[None], r, light, x, normals)
    out[zero] = 0.0
    out[one] = 1.0
    if inside is not None:
        out[inside] = 1.0
        zero = zero | inside
    rest = np.flatnonzero(~(zero | one))
    covs = []
    for lo in range(0, len(rest), CHUNK):
        sel = rest[lo:lo + CHUNK]
        xs = x[sel]
        rel = c[:, None, :] - xs[None, :, :]                      # (k, n, 3)
        cells = hull_cells.light_cells(light, xs, None if normals is None else normals[sel])
        cov = cover(kind, cells, rel, r)
        f = _fraction(cells, cov)
        if inside is None:
            hit = point_phi(kind, rel[:, :, None, :], r)[:, 0] <= 0
            f = np.where(hit, 1.0, f)
        out[sel] = f
        covs.append(cov)
    cov = covs[0] if len(covs) == 1 else (np.concatenate(covs, axis=1) if covs else None)
    return out, (rest, cov)
