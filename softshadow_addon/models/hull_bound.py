"""Receivers where a segment's or triangle's quadrature is exactly 0 or exactly 1, per point.

``physical``'s hulls (hull_cover.py) cost 32 cells of closed forms per point; most of the points
the planner hands them are lit (the primitive's bounding ball reaches them, its shadow does
not) or in umbra. ``classify`` proves, from a few per-point quantities and no cells, that every
cell's coverage would be exactly 0 (``zero``) or exactly 1 with a depth weight of 1 (``one``),
so hull_cover.hull_density gives those points 0 or 1 without building their cells: the value
the quadrature gives there, bit for bit (tests/engine/test_hull_bound.py).

Seen from x the light is the cap of angular radius a about ``axis`` (hull_cells.cap_cells);
every cell's centre w lies within a of the axis, and its antialiasing half-widths satisfy
p1 + p2 <= P = ``SAFETY`` K sin(a/2) / sqrt(1 - sin^2(a/2)), K read off the ring table
(``_cell_constant``: p1 <= max(|A|, sqrt(pi / 8) h), p2 likewise with |B|). A cell is wholly
uncovered where its ball's near angle is >= P, wholly covered where near <= -P and far >= P.

With phi the clearance of the axis line from the hull (hull.capsule_min along the axis, world
units), L the largest |c_i|, r_min the smallest radius, and each ball of the hull b (centre c_b,
radius r_b, |c_b| <= L): theta_b - beta_b >= (dp_b - r_b) / |c_b| (asin has slope >= 1), and
the line clearance moves by at most L delta when the line turns by delta. Hence

- ``zero``: phi / L - a >= asin(P): every cell's ray misses the hull by more than its cell
  (triangles also: no vertex behind the cells' rays and the axis clear of the triangle of
  centres, so no cell's ray crosses it);
- ``one`` (segment, or a triangle's edges): every vertex in front of every cell's ray
  (c_i . axis > |c_i| a), phi / L + a <= -asin(P), r_min / L >= P (the far side), every ball
  wholly nearer than the light (the depth weight g = 1: |c_i| + r_i <= |s - x| - r_s); a
  triangle also where the whole cap lies inside the cone over the triangle of centres (every
  cell's ray crosses it, at more than a from each edge's great circle). With normals the whole
  light must lie above the horizon (n . axis > a: every cell weighs, so the point is lit).

Receivers with a light of sin(a/2) < 1e-5 (the cells' rounding), a > 0.5 rad, or an area light
seen with normals (its emitter's own cells) are not classified (both False).
"""

from __future__ import annotations

import numpy as np

from ..vectors import cross_of, dot_of
from .area import is_emitter
from .hull import line_minimiser
from .hull_cells import _TABLE, QUAD_POINTS

#: factor on the cells' half-width bound P (p1, p2 floored at 1e-4 of the larger, rounding)
SAFETY = 1.01
#: squared-length floor of the clearance's line problem (hull.py's)
_TINY = 1e-300
#: relative slack of the comparisons
SLACK = 1e-7
#: a triangle's cone from x has volume where |c_k . (c_i x c_j)| exceeds this times
#: |c_i| |c_j| |c_k| (far above the triple product's rounding, a few 1e-16 of it)
VOLUME_SLACK = 1e-10
#: lights classified: sin(a/2) in [SMALLEST, sin(0.25)]
SMALLEST = 1e-5
_LARGEST = float(np.sin(0.25))


def _ring_constants():
    """Per ring of the table (centre first): (t_mid, C) with the ring's cell centres at the
    angle 2 asin(t_mid sin(a/2)) from the axis and p1 + p2 <= C sin(a/2) / sqrt(1 - sin^2(a/2))
    for each of its cells (module docstring): the largest over phi and lambda in [0, 1] of
    sqrt(lambda A^2 cos^2 phi + (1 - lambda) k^2) + sqrt(lambda B^2 sin^2 phi + (1 - lambda) k^2),
    A, B the cell's half-axes and k^2 = pi h^2 / 8 in units of sin(a/2), read on a grid and
    widened by 1 %."""
    t_in, t_out, _phi, count = _TABLE
    m = QUAD_POINTS
    kappa2 = (np.pi / 8.0) * 4.0 / m
    phi = np.linspace(0.0, 0.5 * np.pi, 181)[:, None]
    lam = np.linspace(0.0, 1.0, 101)[None, :]
    out, done = [], set()
    for i in range(len(count)):
        key = (float(t_in[i]), float(t_out[i]))
        if key in done:
            continue
        done.add(key)
        if count[i] > 0:
            t_mid = float(np.sqrt(0.5 * (t_in[i] ** 2 + t_out[i] ** 2)))
            big_a, big_b = float(t_out[i] - t_in[i]), 2.0 * t_mid * np.pi / float(count[i])
        else:
            t_mid, big_a = 0.0, float(np.sqrt(np.pi / m))
            big_b = big_a
        total = (np.sqrt(lam * big_a ** 2 * np.cos(phi) ** 2 + (1.0 - lam) * kappa2)
                 + np.sqrt(lam * big_b ** 2 * np.sin(phi) ** 2 + (1.0 - lam) * kappa2))
        out.append((t_mid, 1.01 * float(total.max())))
    return tuple(out)


_RINGS = _ring_constants()
_C_MAX = max(c for _t, c in _RINGS)
#: the rings no other ring dominates (a larger or equal t_mid and C): the largest reach over
#: all rings is the largest over these (each ring's reach grows with both), the same number
_REACH_RINGS = tuple(ring for ring in _RINGS
                     if not any(o != ring and o[0] >= ring[0] and o[1] >= ring[1]
                                for o in _RINGS))


def cell_reach(sin_half):
    """The largest p1 + p2 (...) of any cap cell of a light with sin(a/2) = ``sin_half``
    (module docstring), SAFETY included."""
    return _C_MAX * SAFETY * sin_half / np.sqrt(1.0 - sin_half * sin_half)


def _light(light, x):
    """(axis (3 columns (n,)) unit, a (n,), sin(a/2) (n,), |s - x| (n,) or None, r_s) as
    cap_cells."""
    n = len(x)
    if light.kind == "sun":
        axis = tuple(np.full(n, -float(v)) for v in np.asarray(light.direction).reshape(3))
        sin_half = np.full(n, np.sin(0.5 * float(light.theta)))
        return axis, 2.0 * np.arcsin(sin_half), sin_half, None, 0.0
    s = np.asarray(light.center, dtype=np.float64).reshape(3)
    sx = (s[0] - x[:, 0], s[1] - x[:, 1], s[2] - x[:, 2])
    ls = np.sqrt(dot_of(sx, sx))
    rs = float(light.radius)
    k = np.where(ls > rs, rs / np.where(ls > 0, ls, 1.0), 1.0)
    sin_half = np.sqrt(0.5 * k * k / (1.0 + np.sqrt(np.maximum(1.0 - k * k, 0.0))))
    inv = 1.0 / np.where(ls > 0, ls, 1.0)
    return tuple(v * inv for v in sx), 2.0 * np.arcsin(sin_half), sin_half, ls, rs


def _edges(kind):
    """The (i, j) vertex pairs whose cone-spheres make the hull."""
    return ((0, 1),) if kind == "segment" else ((1, 2), (2, 0), (0, 1))


def _line_clearance(ci, cj, ri, rj, w):
    """hull.capsule_min(ci, cj, ri, rj, w)[1] on coordinate columns (its dot products formed
    without (n, 3) arrays, its minimiser hull.line_minimiser): the clearance (n,) of the line
    through the receiver along w from the cone-sphere of the balls (ci, ri), (cj, rj) (centres
    relative to the receiver)."""
    d = [cj[k] - ci[k] for k in range(3)]
    ciw, dw = dot_of(ci, w), dot_of(d, w)
    u = [ci[k] - ciw * w[k] for k in range(3)]
    v = [d[k] - dw * w[k] for k in range(3)]
    a, b, cc = dot_of(v, v), dot_of(u, v), dot_of(u, u)
    dr = float(rj) - float(ri)
    t = line_minimiser(a, b, cc, dr)
    pc = [u[k] + t * v[k] for k in range(3)]
    return np.sqrt(dot_of(pc, pc)) - (float(ri) + t * dr)


def _crossing(c, w):
    """Where the line through the receiver along w crosses the triangle of centres c (3
    vertices as coordinate columns): hull.triangle_barycentric_line's Moeller-Trumbore, with
    its barycentrics >= -1e-9 and the crossing in front (s > 0)."""
    e1 = [c[1][k] - c[0][k] for k in range(3)]
    e2 = [c[2][k] - c[0][k] for k in range(3)]
    pv = cross_of(w, e2)
    det = dot_of(e1, pv)
    scale = np.sqrt(dot_of(e1, e1) * dot_of(e2, e2))
    ok = np.abs(det) > 1e-12 * np.maximum(scale, _TINY)
    inv = np.where(ok, 1.0, 0.0) / np.where(ok, det, 1.0)
    tv = [-v for v in c[0]]
    b1 = dot_of(tv, pv) * inv
    qv = cross_of(tv, e1)
    b2 = dot_of(w, qv) * inv
    s = dot_of(e2, qv) * inv
    return ok & (s > 0) & (b1 >= -1e-9) & (b2 >= -1e-9) & (1.0 - b1 - b2 >= -1e-9)


def _inside_cone(c, norms, axis, margin):
    """Whether the cap of angular radius ``margin`` (n,) about ``axis`` lies inside the cone
    from x over the triangle of centres ``c`` (3 vertices as coordinate columns, relative to
    x; ``norms`` (3, n) their lengths), at more than the margin from each edge's great circle.
    A cone of no volume (x in the centres' plane, or a collinear or zero-area triangle: the
    third vertex within the rounding of the edge's plane, where the sign of its side is
    noise) holds no cap."""
    ok = np.ones(len(margin), dtype=bool)
    sin_m = np.sin(np.minimum(margin, 0.5 * np.pi)) * (1.0 + SLACK)
    for i, j, k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
        nrm = cross_of(c[i], c[j])
        nn = np.sqrt(dot_of(nrm, nrm))
        side = dot_of(c[k], nrm)
        into = np.sign(side) * dot_of(axis, nrm)
        solid = np.abs(side) > VOLUME_SLACK * norms[i] * norms[j] * norms[k]
        ok &= solid & (nn > 0) & (into > sin_m * nn + 1e-12 * nn)
    return ok


def classify(kind, rel, r, light, x, normals=None):
    """(zero, one) (n,) bool for a segment or triangle (centres ``rel`` (k, n, 3) relative to
    the receivers x (n, 3), radii ``r`` (k,)) under ``light``: True where the quadrature is
    exactly 0, exactly 1 (module docstring); both False where it must be computed. Written on
    coordinate columns (no (n, 3) reductions): every point the planner hands a hull comes
    through here."""
    n = rel.shape[1]
    none = np.zeros(n, dtype=bool)
    if n == 0 or (normals is not None and is_emitter(light)):
        return none, none
    axis, a, sin_half, ls, rs = _light(light, x)
    usable = (sin_half >= SMALLEST) & (sin_half <= _LARGEST)
    if not usable.any():
        return none, none
    scale_p = SAFETY * sin_half / np.sqrt(1.0 - sin_half * sin_half)
    p = cell_reach(sin_half)                              # the largest p1 + p2 of any cell
    reach = np.zeros(n)          # the largest angle from the axis a cell's support reaches
    for t_mid, c in _REACH_RINGS:
        reach = np.maximum(reach, 2.0 * np.arcsin(np.minimum(t_mid * sin_half, 1.0))
                           + np.arcsin(np.minimum(c * scale_p * (1.0 + SLACK), 1.0)))
    reach += 1e-12
    cols = np.ascontiguousarray(np.moveaxis(rel, 2, 1))       # (k, 3, n): coordinate columns
    norms = np.array([np.sqrt(dot_of(v, v)) for v in cols])            # (k, n)
    big = norms.max(axis=0)
    r = np.asarray(r, dtype=np.float64)
    phi = np.full(n, np.inf)
    for i, j in _edges(kind):
        phi = np.minimum(phi, _line_clearance(cols[i], cols[j], r[i], r[j], axis))
    scale = np.where(big > 0, big, 1.0)
    ang_lo = phi / scale - 1e-9                                 # rounding of the clearance
    ang_hi = phi / scale + 1e-9
    lead = a * (1.0 + SLACK)
    front = np.ones(n, dtype=bool)
    for v, nv in zip(cols, norms, strict=True):
        front &= dot_of(v, axis) > nv * lead + 1e-12 * big
    zero = usable & (ang_lo >= reach)
    one_edges = front & (ang_hi <= -reach)
    if kind == "triangle":
        zero &= front & ~_crossing(cols, axis)
        one_edges |= _inside_cone(cols, norms, axis, a)
    one = usable & one_edges & (float(r.min()) / np.where(big > 0, big, np.inf)
                                >= p * (1.0 + SLACK))
    if ls is not None:
        one &= np.max(norms + r[:, None], axis=0) <= (ls - rs) * (1.0 - SLACK)
    if normals is not None:
        one &= dot_of((normals[:, 0], normals[:, 1], normals[:, 2]), axis) > (
            a * (1.0 + SLACK) + 1e-12)
    return zero, one & ~zero



def maybe_inside(kind, rel, r, y):
    """(n,) bool: False where the receivers y (n, 3) provably lie outside the segment or triangle
    of centres ``rel`` (k, 3) and radii ``r`` (k,) (both relative to one origin), so that their
    clearance need not be computed. Outside the bounding ball (centre b the vertices' mean, radius
    R = max |c_i - b| + r_i: every ball of the hull lies in it, by convexity) and, for a
    triangle, farther from the centres' plane than the largest radius."""
    rel = np.asarray(rel, dtype=np.float64)
    r = np.asarray(r, dtype=np.float64)
    mid = rel.mean(axis=0)
    big = float(np.max(np.sqrt(np.sum((rel - mid) ** 2, axis=1)) + r))
    yc = (y[:, 0], y[:, 1], y[:, 2])
    d = [yc[k] - mid[k] for k in range(3)]
    out = dot_of(d, d) > (big * (1.0 + 1e-9) + 1e-12) ** 2
    if kind == "triangle":
        nrm = np.array(cross_of(rel[1] - rel[0], rel[2] - rel[0]))   # np.cross, cheaper
        nn = float(np.sqrt(nrm @ nrm))
        if nn > 0:      # in columns, not (n, 3) @ (3,): a threaded BLAS call on a shared CPU
            unit = nrm / nn
            height = np.abs(dot_of([yc[k] - rel[0][k] for k in range(3)], unit))
            out |= height > float(r.max()) * (1.0 + 1e-9) + 1e-12 * big
    return ~out
