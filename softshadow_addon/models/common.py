"""The machinery the paper, exact_tangent and smooth models share (paper sections 3.1 to 3.3).

A model here is a ``Spec``: how to place the umbra border d1 and the penumbra border d2 for a
sphere light (``sphere_borders``) and for a sun (``sun_borders``), and a ``profile`` that turns
the distance d of x from the light-occluder axis into a density between the borders. Everything
else is the same for the three models:

- sphere occluder (3.1): lambda = (x - p).(p - s) / |p - s|^2 (> 0 behind the occluder),
  d = |x - (p + lambda (p - s))|; lambda <= 0 casts nothing (f = 0);
- segment (3.2): reduce to one sphere of interpolated radius on pq (``segment_density``);
- triangle (3.3): the line s-x meets the plane; barycentric case table (``triangle_density``).

All computations are relative to the primitive (x - p, s - p), in float64, so translating the
whole scene changes nothing but rounding. Units: world units, radians. 0 = lit, 1 = umbra.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .. import vectors as vec
from .caps import edge_fraction

#: relative width under which the ramp between d1 and d2 is replaced by a step (lambda -> 0,
#: r_s = 0, sun angle 0): f = 1 for d <= (d1 + d2) / 2, else 0.
STEP_EPS = 1e-12
#: smallest cosine used by the exact borders (about 87.1 degrees): where the common tangent
#: does not exist (light touching or overlapping the occluder) the border is clamped to
#: d / COS_MIN instead of going to infinity.
COS_MIN = 0.05


@dataclass(frozen=True)
class Spec:
    """Borders and profile of a model.

    sphere_borders(lam, D, r, r2, rs) -> (d1, d2): lam as above, D = |p - s|, r the occluder
    radius (umbra border), r2 the radius for the penumbra border (r, or the falloff radius),
    rs the light radius. sun_borders(t, r, r2, theta) -> (d1, d2), t = (x - p).direction the
    depth behind the occluder centre along the light's travel, theta the half-angle.
    profile(d, d1, d2) -> f: 1 for d <= d1, 0 for d >= d2, decreasing in between.
    """

    name: str
    sphere_borders: Callable
    sun_borders: Callable
    profile: Callable
    #: triangle, two negative barycentrics: False = the vertex's sphere (the paper); True = the
    #: max of the vertex's two edge segments (the nearest-feature repair: the same as the vertex
    #: where its angle is acute, and right where it is obtuse)
    vertex_edges: bool = False


# ---- profiles ---------------------------------------------------------------------------------

def _step_or(ramp: Callable, d, d1, d2) -> np.ndarray:
    width = d2 - d1
    tol = STEP_EPS * (np.abs(d1) + np.abs(d2))
    wide = width > tol
    step = (d <= 0.5 * (d1 + d2)).astype(np.float64)
    u = vec.safe_divide(d - d1, width, 0.0, tol=tol)          # 0 at d1, 1 at d2
    return np.where(wide, ramp(np.clip(u, 0.0, 1.0)), step)


def linear_profile(d, d1, d2) -> np.ndarray:
    """The paper's linear ramp f = (d2 - d) / (d2 - d1), with a step where d2 - d1 -> 0."""
    return _step_or(lambda u: 1.0 - u, d, d1, d2)


def edge_coverage(u) -> np.ndarray:
    """Straight-edge coverage ``caps.edge_fraction(w)`` with w = 2u - 1, u in [0, 1].

    The occluded fraction of a unit disk cut by a straight edge at signed offset w (radii):
    1 at u = 0 (d = d1), 0.5 in the middle, 0 at u = 1 (d = d2).
    """
    return edge_fraction(2.0 * np.asarray(u, dtype=np.float64) - 1.0)


def coverage_profile(d, d1, d2) -> np.ndarray:
    """``edge_coverage`` mapped over [d1, d2], with a step where d2 - d1 -> 0."""
    return _step_or(edge_coverage, d, d1, d2)


# ---- borders ----------------------------------------------------------------------------------

def paper_sphere_borders(lam, D, r, r2, rs):
    """Paper 3.1 (errata applied): d1 = r + lam (r - rs), d2 = r2 + lam (r2 + rs)."""
    return r + lam * (r - rs), r2 + lam * (r2 + rs)


def paper_sun_borders(t, r, r2, theta):
    """Paper limit for a sun: d1 = r - t sin(theta), d2 = r2 + t sin(theta)."""
    s = np.sin(theta)
    return r - t * s, r2 + t * s


def _cos_from_sin(k) -> np.ndarray:
    return np.maximum(np.sqrt(np.maximum(1.0 - np.square(k), 0.0)), COS_MIN)


def exact_sphere_borders(lam, D, r, r2, rs):
    """Appendix's common tangents: d1* = d1 / sqrt(1 - ((rs - r)/D)^2), d2* likewise with rs + r2.

    The square roots are the cosines of the tangent cones' half-angles, clamped to >= COS_MIN
    where the tangent does not exist (the light touches, overlaps or contains the occluder).
    """
    d1, d2 = paper_sphere_borders(lam, D, r, r2, rs)
    k1 = vec.safe_divide(rs - r, D, 0.0)
    k2 = vec.safe_divide(rs + r2, D, 1.0)
    return d1 / _cos_from_sin(k1), d2 / _cos_from_sin(k2)


def exact_sun_borders(t, r, r2, theta):
    """Exact sun borders: d1 = r / cos(theta) - t tan(theta), d2 = r2 / cos(theta) + t tan."""
    c = max(np.cos(theta), COS_MIN)
    tn = np.sin(theta) / c
    return r / c - t * tn, r2 / c + t * tn


# ---- the sphere kernel --------------------------------------------------------------------------

def sphere_density(spec: Spec, c, r, r2, light, x) -> np.ndarray:
    """Density (N,) of spheres centred at c ((3,) or (N, 3)) with radii r, r2 ((N,) or scalar).

    r is the umbra-border radius, r2 the penumbra-border radius (r, or the falloff radius).
    Light centre at the occluder centre (|p - s| ~ 0): f = 1 where r > 0 (the light is inside).
    """
    x = vec.as_points(x)
    c = np.asarray(c, dtype=np.float64)
    r = np.broadcast_to(np.asarray(r, dtype=np.float64), (len(x),))
    r2 = np.broadcast_to(np.asarray(r2, dtype=np.float64), (len(x),))
    v = x - c                                       # x relative to the occluder centre
    if light.kind == "sun":
        t, dist = vec.project_on_line(v, light.direction)
        d1, d2 = spec.sun_borders(t, r, r2, light.theta)
        return np.where(t > 0, spec.profile(dist, d1, d2), 0.0)
    rs = float(light.radius)
    if c.ndim == 1:         # one occluder: its axis once, not per point (the same arithmetic)
        w1 = np.asarray(c - light.center, dtype=np.float64).reshape(3)
        d_one = float(vec.norm(w1))
        ww = float(vec.dot(w1, w1))
        if ww > 0 and spec.profile is linear_profile and d_one > 0:
            from .sphere_columns import one_sphere_linear  # the paper's hot path
            return one_sphere_linear(spec, x, c, w1, d_one, ww, r, r2, rs)
        lam = (v[:, 0] * w1[0] + v[:, 1] * w1[1] + v[:, 2] * w1[2]) / ww if ww > 0 \
            else np.zeros(len(x))
        dist = vec.norm(v - lam[:, None] * w1)
        big_d = np.full(len(x), d_one)
        # |v| <= sqrt(3) max |v_i|: where that bound already clears the test, |v| is not needed
        reach = float(np.max(r, initial=0.0)) + rs + 2.0 * float(np.max(np.abs(v), initial=0.0))
        coincident = None if d_one > vec.REL_EPS * reach else \
            big_d <= vec.REL_EPS * (r + rs + vec.norm(v))
    else:
        w = np.broadcast_to(c - light.center, x.shape)  # light centre -> occluder centre
        big_d = vec.norm(w)
        lam, dist = vec.project_on_line(v, w)
        coincident = big_d <= vec.REL_EPS * (r + rs + vec.norm(v))
    d1, d2 = spec.sphere_borders(lam, big_d, r, r2, rs)
    f = np.where(lam > 0, spec.profile(dist, d1, d2), 0.0)
    if coincident is None:
        return f
    return np.where(coincident, (r > 0).astype(np.float64), f)


# ---- segment (paper 3.2) --------------------------------------------------------------------

def segment_nu(light, p, q, x) -> np.ndarray:
    """Paper 3.2: parameter nu (N,) of the point of line pq that casts the shadow at x.

    Sphere light: project x on the plane p, q, s (lambda, mu by the A..F formulas), then solve
    H = nu J + eta G by cross products with G, using the component of J x G with the largest
    |value|. Sun: the plane through pq containing the travel direction, G = direction.
    Where J x G vanishes (the line from the light through x-bar parallel to pq, or x-bar at the
    light) nu falls back to the orthogonal projection of x on pq. The light on the line pq is
    handled by the caller (``segment_density``). Not clipped.
    """
    x = vec.as_points(x)
    j = q - p
    v = x - p
    if light.kind == "sun":
        g = np.broadcast_to(light.direction, x.shape)
        n = np.cross(light.direction, j)
        nn = vec.dot(n, n)
        h = v - vec.safe_divide(vec.dot(v, n), nn)[:, None] * n   # x-bar - p
    else:
        # A = (x-s).(p-s), B = (p-s).(p-s), C = E = (q-p).(p-s), D = (x-s).(q-p), F = (q-p).(q-p);
        # lambda = (AF - CD) / (BF - CE), mu = (AE - BD) / (CE - BF). The three combinations are
        # evaluated through the Binet-Cauchy identity (a x b).(c x d) = (a.c)(b.d) - (a.d)(b.c):
        # BF - CE = |w x J|^2, AF - CD = (w x J).(xs x J), AE - BD = -(w x J).(w x xs), the
        # same numbers without the cancellation of the plain products near a collinear light.
        w = p - light.center                       # p - s
        xs = v + w                                 # x - s
        wxj = np.cross(w, j)
        det = vec.dot(wxj, wxj)                    # BF - CE
        lam = vec.safe_divide(vec.dot(np.cross(xs, j), wxj), det)
        mu = vec.safe_divide(vec.dot(np.cross(w, xs), wxj), det)
        g = lam[:, None] * w + mu[:, None] * j      # x-bar - s
        h = g - w                                  # x-bar - p
    jxg = np.cross(j, g)
    hxg = np.cross(h, g)
    k = vec.largest_component(jxg)
    den = vec.take_component(jxg, k)
    num = vec.take_component(hxg, k)
    tol = vec.REL_EPS * vec.norm(j) * vec.norm(g)
    fallback = vec.safe_divide(vec.dot(v, j), vec.dot(j, j))
    return np.where(np.abs(den) > tol, vec.safe_divide(num, den, 0.0, tol=0.0), fallback)


def segment_density(spec: Spec, p, q, rp, rq, fp, fq, light, x) -> np.ndarray:
    """Density (N,) of the cone-sphere p, q with radii rp, rq (penumbra radii fp, fq), paper 3.2.

    nu < 0 -> sphere p, nu > 1 -> sphere q, else the sphere of radius (1 - nu) rp + nu rq at
    p + nu (q - p). A zero-length segment is the sphere of radius max(rp, rq). The light on the
    line pq (sphere light) or a sun along pq: the endpoint sphere closest to the light.
    """
    x = vec.as_points(x)
    p = np.asarray(p, dtype=np.float64)
    q = np.asarray(q, dtype=np.float64)
    j = q - p
    jj = vec.norm(j)
    size = max(float(rp), float(rq))
    if light.kind == "sphere":
        size = max(size, vec.norm(p - light.center))
    if jj == 0.0 or jj <= vec.REL_EPS * size:
        return sphere_density(spec, 0.5 * (p + q), max(rp, rq), max(fp, fq), light, x)
    if light.kind == "sun":
        along = vec.norm(np.cross(light.direction, j)) <= 1e-9 * jj
        p_first = vec.dot(j, light.direction) >= 0     # light meets p before q
    else:
        w = p - light.center
        wq = q - light.center
        along = vec.norm(np.cross(w, j)) <= 1e-9 * jj * max(vec.norm(w), 1e-300)
        p_first = vec.norm(w) <= vec.norm(wq)
    if along:
        if p_first:
            return sphere_density(spec, p, rp, fp, light, x)
        return sphere_density(spec, q, rq, fq, light, x)
    nu = np.clip(segment_nu(light, p, q, x), 0.0, 1.0)
    c = p + nu[:, None] * j
    r = (1.0 - nu) * rp + nu * rq
    r2 = (1.0 - nu) * fp + nu * fq
    return sphere_density(spec, c, r, r2, light, x)


# ---- triangle (paper 3.3) --------------------------------------------------------------------

def triangle_barycentrics(light, pts, x):
    """Barycentrics (N, 3) of x-bar, where the line light-x meets the triangle's plane, and
    ``behind`` (N,) bool: the plane separates x from the light (x is in the triangle's shadow
    side). Where that line is parallel to the plane, the barycentric *direction* of the line
    (coordinates summing to 0) is returned instead: only its signs are used, and behind is False.
    Requires a non-degenerate triangle.
    """
    x = vec.as_points(x)
    p0 = pts[0]
    e1 = pts[1] - p0
    e2 = pts[2] - p0
    n = np.cross(e1, e2)
    nn = vec.dot(n, n)
    nh = n / np.sqrt(nn)
    v = x - p0
    hx = vec.dot(v, nh)
    size = max(vec.norm(e1), vec.norm(e2), vec.norm(pts[2] - pts[1]))
    if light.kind == "sun":
        dn = float(vec.dot(light.direction, nh))
        parallel = np.full(len(x), abs(dn) <= 1e-12)
        tau = vec.safe_divide(-hx, dn)
        xbar = v + tau[:, None] * light.direction            # relative to p0
        direction = np.broadcast_to(light.direction, x.shape)
        behind = (tau < 0) & ~parallel
    else:
        sr = light.center - p0
        hs = float(vec.dot(sr, nh))
        den = hs - hx
        parallel = np.abs(den) <= vec.REL_EPS * (abs(hs) + np.abs(hx) + size)
        t = vec.safe_divide(hs, den)
        xbar = sr + t[:, None] * (v - sr)
        direction = v - sr
        behind = (hs * hx < 0) & ~parallel
    pos = np.where(parallel[:, None], direction, xbar)
    b1 = vec.dot(np.cross(pos, e2), n) / nn
    b2 = vec.dot(np.cross(e1, pos), n) / nn
    b0 = np.where(parallel, -b1 - b2, 1.0 - b1 - b2)
    return np.stack([b0, b1, b2], axis=1), behind


def _edge(spec, tri, a, b, light, x):
    pts, radii, fradii = tri
    return segment_density(spec, pts[a], pts[b], radii[a], radii[b], fradii[a], fradii[b],
                           light, x)


def _case_inside(spec, tri, light, x, bary, behind):
    """No negative barycentric: 1 behind the plane, 0 on the light's side."""
    return behind.astype(np.float64)


def _case_edge(spec, tri, light, x, bary, behind):
    """One negative barycentric (vertex i): the segment of the opposite edge."""
    out = np.zeros(len(x))
    neg = np.argmin(bary, axis=1)
    for i in range(3):
        sel = neg == i
        if sel.any():
            out[sel] = _edge(spec, tri, (i + 1) % 3, (i + 2) % 3, light, x[sel])
    return out


def _case_vertex(spec, tri, light, x, bary, behind):
    """Two negative barycentrics: the sphere of the remaining vertex i (``spec.vertex_edges``:
    the max of the segments of the two edges at i)."""
    pts, radii, fradii = tri
    out = np.zeros(len(x))
    keep = np.argmax(bary, axis=1)
    for i in range(3):
        sel = keep == i
        if not sel.any():
            continue
        if spec.vertex_edges:
            out[sel] = np.maximum(_edge(spec, tri, i, (i + 1) % 3, light, x[sel]),
                                  _edge(spec, tri, i, (i + 2) % 3, light, x[sel]))
        else:
            out[sel] = sphere_density(spec, pts[i], radii[i], fradii[i], light, x[sel])
    return out


#: number of negative barycentrics of x-bar -> what casts the shadow (paper 3.3). Three
#: negatives cannot happen (they sum to 1, or to 0 for a parallel line's direction).
TRIANGLE_CASES = {0: _case_inside, 1: _case_edge, 2: _case_vertex, 3: _case_vertex}


def triangle_density(spec: Spec, pts, radii, fradii, light, x) -> np.ndarray:
    """Density (N,) of the implicit triangle (paper 3.3), by ``TRIANGLE_CASES``.

    All barycentrics >= 0 and x behind the plane -> 1 (not behind -> 0); one negative ->
    the segment of the opposite edge; two negative -> the sphere of the remaining vertex
    (``spec.vertex_edges``: the max of that vertex's two edge segments instead).
    A collinear or zero-area triangle is the union (max) of its three edge segments.
    """
    x = vec.as_points(x)
    tri = (np.asarray(pts, dtype=np.float64), radii, fradii)
    pts = tri[0]
    e1 = pts[1] - pts[0]
    e2 = pts[2] - pts[0]
    size = max(vec.norm(e1), vec.norm(e2), vec.norm(pts[2] - pts[1]))
    if size == 0.0 or vec.norm(np.cross(e1, e2)) <= 1e-9 * size * size:
        return np.max([_edge(spec, tri, a, b, light, x) for a, b in ((0, 1), (1, 2), (2, 0))],
                      axis=0)
    bary, behind = triangle_barycentrics(light, pts, x)
    count = (bary < 0).sum(axis=1)
    out = np.zeros(len(x))
    for n_neg, case in TRIANGLE_CASES.items():
        sel = count == n_neg
        if sel.any():
            out[sel] = case(spec, tri, light, x[sel], bary[sel], behind[sel])
    return out


# ---- dispatch ------------------------------------------------------------------------------

def density(spec: Spec, prim, light, x, *, falloff: bool = False) -> np.ndarray:
    """Density (N,) in [0, 1] of one primitive under one ModelLight (the Model contract)."""
    x = vec.as_points(x)
    if len(x) == 0:
        return np.zeros(0)
    pts = np.asarray(prim.points, dtype=np.float64).reshape(-1, 3)
    radii = np.asarray(prim.radii, dtype=np.float64).reshape(-1)
    fradii = np.asarray(prim.falloff_radii if falloff else prim.radii,
                        dtype=np.float64).reshape(-1)
    if prim.type == "sphere":
        f = sphere_density(spec, pts[0], radii[0], fradii[0], light, x)
    elif prim.type == "segment":
        f = segment_density(spec, pts[0], pts[1], radii[0], radii[1], fradii[0], fradii[1],
                            light, x)
    elif prim.type == "triangle":
        f = triangle_density(spec, pts, radii, fradii, light, x)
    else:
        raise ValueError(f"primitive {prim.name!r}: unknown type {prim.type!r}")
    f = np.array(f, dtype=np.float64)       # NaN -> 0 (fmax drops it), clipped to [0, 1]
    return np.minimum(np.fmax(f, 0.0, out=f), 1.0, out=f)


def make_density_fn(spec: Spec):
    """A Model.density_fn for ``spec`` (``samples`` is ignored: these models are analytic)."""

    def density_fn(prim, light, x, *, samples: int = 0, falloff: bool = False):
        return density(spec, prim, light, x, falloff=falloff)

    density_fn.__doc__ = f"Density of the {spec.name!r} model (see models/common.py)."
    from .sphere_columns import make_density_many

    if spec.profile is linear_profile:      # the batched kernel's case (sphere_columns.py)
        density_fn.many = make_density_many(spec)
    return density_fn
